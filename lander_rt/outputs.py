"""Output files a user names (--stats, --record, export-gains -o), checked before a run starts:
a wrong path is one line then, not a traceback or a lost run after it."""
from __future__ import annotations

import os
import pathlib

from lander_rt.errors import CommandError


def check_output_file(path: pathlib.Path, option: str) -> pathlib.Path:
    """An output file's path checked before the run: not a folder, in a folder that exists and takes files."""
    path = pathlib.Path(path)
    if path.is_dir():
        raise CommandError(f"{option} {path}: is a folder; give a file name")
    parent = path.parent if str(path.parent) else pathlib.Path(".")
    if parent.exists() and not parent.is_dir():
        raise CommandError(f"{option} {path}: {parent} is a file, not a folder")
    if not parent.is_dir():
        raise CommandError(f"{option} {path}: folder {parent} does not exist")
    probe = parent / f".{path.name}.probe-{os.getpid()}"
    try:  # proven by doing it: root passes every access check, a read-only mount does not
        probe.touch()
        probe.unlink()
    except OSError as err:
        raise CommandError(f"{option} {path}: cannot write in {parent}: {err.strerror}") from None
    return path
