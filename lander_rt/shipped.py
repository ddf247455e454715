"""The configuration files shipped with lander_rt: the repository's configs/, installed as the
package data ``lander_rt/configs`` (pyproject.toml), and the command line's defaults.

Installed, they are read from the package, so ``lander-rt torque`` works from any folder; run
from a source checkout without installing, from the checkout's configs/. Either way one copy
of each file exists in the repository.
"""
from __future__ import annotations

import pathlib

_PACKAGE = pathlib.Path(__file__).resolve().parent


def configs_dir() -> pathlib.Path:
    """The folder of the shipped configuration files (lander.yaml, gains/, scenarios/, ...)."""
    installed = _PACKAGE / "configs"
    return installed if (installed / "lander.yaml").is_file() else _PACKAGE.parent / "configs"


def shipped_config(relative: str) -> pathlib.Path:
    """A shipped configuration file, e.g. ``shipped_config("gains/case_a.yaml")``."""
    return configs_dir() / relative
