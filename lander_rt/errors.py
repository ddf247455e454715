"""The one kind of error a user is shown as one line and exit status 2 (``lander-rt``'s main).

Any module may raise it for a user's mistake (a bad option, file, folder or recording); a
configuration file's problems are :class:`lander_rt.config.ConfigError`, shown the same way.
"""


class CommandError(Exception):
    """A user error a subcommand reports in one line (exit status 2)."""
