"""SIGTERM during a command: the command stops, says so, and exits with 143.

``lander-rt``'s main installs :class:`Termination` for the run of a command: the signal raises
:class:`Terminated` where the command is (so a half-written output is removed as by Ctrl-C), and is
also recorded. Python swallows an exception raised inside a garbage collector's callback ("Exception
ignored in ..."), so a long loop calls :func:`check` between its steps, which raises the recorded
signal at the next one, and main ends a command that finished regardless with 143 too. Commands that
stop on a signal by themselves (the node, the plant: ``lander_rt.cli.stop_on_signals``) install their
own handlers.
"""
from __future__ import annotations

import signal


class Terminated(BaseException):
    """SIGTERM, where a subcommand does not stop on it by itself."""


class Termination:
    """SIGTERM handled for one command (a context manager; the main thread only, else nothing)."""

    active: "Termination | None" = None  # the running command's

    def __init__(self):
        self.caught = False
        self.armed = False
        self._previous = None

    def _handler(self, *_):
        self.caught = True
        if self.armed:
            raise Terminated

    def __enter__(self) -> "Termination":
        try:
            self._previous = signal.signal(signal.SIGTERM, self._handler)
        except ValueError:  # not the main thread (an embedding caller): its own handling stays
            return self
        self.armed = True
        Termination.active = self
        return self

    def disarm(self) -> None:
        """From here on the signal is only recorded: the command has ended, what remains is reporting."""
        self.armed = False

    def __exit__(self, *exc) -> None:
        self.armed = False
        if Termination.active is self:
            Termination.active = None
            signal.signal(signal.SIGTERM, self._previous if self._previous is not None else signal.SIG_DFL)


def check() -> None:
    """Raise Terminated if SIGTERM came while the running command was armed (a long loop, between steps)."""
    t = Termination.active
    if t is not None and t.armed and t.caught:
        raise Terminated
