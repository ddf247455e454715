"""Recordings of bus traffic: read one whole for a replay, saying what could not be read, and
check a path to record into before a run starts.

python-can reads and writes every format (candump .log, .blf, .asc, ...: chosen by extension).
Its readers stop quietly at a truncated file, so the checks here say so: a text recording whose
last line has no newline, a .blf with fewer objects than its header counts, a reader that fails
part way (the frames before it are kept).
"""
from __future__ import annotations

import os
import pathlib
from dataclasses import dataclass, field

import can
from can.io.logger import MESSAGE_WRITERS
from can.io.player import MESSAGE_READERS

from lander_rt.errors import CommandError
from lander_rt.outputs import check_output_file

TEXT_FORMATS = (".log", ".asc", ".csv", ".trc")


class RecordingError(CommandError):
    """A recording that cannot be replayed or a path that cannot be recorded to: one line, exit 2."""


@dataclass
class Recording:
    """The frames of a recording (error frames left out) and what could not be read."""

    path: pathlib.Path
    messages: list[can.Message]
    warnings: list[str] = field(default_factory=list)


def _suffix(path: pathlib.Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    return suffixes[-2] if suffixes[-1:] == [".gz"] and len(suffixes) > 1 else (suffixes[-1] if suffixes else "")


def read_recording(path: str | pathlib.Path) -> Recording:
    """Every readable frame of a recording; RecordingError if there is none to replay."""
    path = pathlib.Path(path)
    kind = _suffix(path)
    if path.is_dir():
        raise RecordingError(f"{path}: is a folder, not a recording ({', '.join(sorted(MESSAGE_READERS))})")
    if path.exists() and not path.is_file():
        raise RecordingError(f"{path}: not a regular file (a FIFO or a device), not a recording")
    readable = sorted(k for k in MESSAGE_READERS if k not in _MISSING_DEPENDENCY or not _MISSING_DEPENDENCY[k]())
    if kind in _NEEDS and kind not in readable:
        raise RecordingError(f"{path}: python-can cannot read a {kind} file here (it needs the {_NEEDS[kind]} "
                             f"package, not installed); recordings are {', '.join(readable)}")
    if kind not in MESSAGE_READERS:
        raise RecordingError(f"{path}: cannot replay a {kind or 'suffix-less'} file; recordings are "
                             f"{', '.join(readable)}")
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    if not path.is_file():
        raise RecordingError(f"{path}: not a regular file")
    if path.stat().st_size == 0:
        raise RecordingError(f"{path}: empty, no frames to replay")
    messages: list[can.Message] = []
    warnings: list[str] = []
    reader = None
    try:
        reader = can.LogReader(str(path))
        for msg in reader:
            if not msg.is_error_frame:
                messages.append(msg)
    except Exception as err:  # python-can's readers raise what their parsers raise: any is a bad file
        what = f"{type(err).__name__}: {str(err)[:80]}"
        if not messages:
            raise RecordingError(f"{path}: not a readable {kind} recording ({what})") from None
        warnings.append(f"unreadable after frame {len(messages)} ({what}): the rest is not replayed")
    finally:
        stop = getattr(reader, "stop", None)
        if stop is not None:
            stop()
    if kind in TEXT_FORMATS and not path.name.endswith(".gz"):
        with open(path, "rb") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) != b"\n":
                warnings.append("the last line is cut short (a truncated file): its frame may be missing or short")
    expected = getattr(reader, "object_count", None)
    if kind == ".blf" and expected and len(messages) < expected:
        warnings.append(f"truncated: {len(messages)} of the {expected} objects its header counts could be read")
    if not messages:
        raise RecordingError(f"{path}: no frames to replay")
    channels = {m.channel for m in messages}
    if len(channels) > 1:
        raise RecordingError(f"{path}: holds frames of {len(channels)} buses ({', '.join(sorted(map(str, channels)))}: "
                             f"a tripod's recording); --replay drives a single leg's node from one bus")
    return Recording(path, messages, warnings)


def check_record_path(text: str, inputs: dict | None = None) -> str:
    """--record's path: a format python-can writes, by the output rule (lander_rt/outputs.py), none of
    ``inputs``."""
    path = pathlib.Path(text)
    try:  # what the path is first (a device, a link, a folder), then what python-can makes of its suffix
        check_output_file(path, "--record", inputs)
    except CommandError as err:
        raise RecordingError(str(err)) from None
    kind = _suffix(path)
    writable = sorted(k for k in MESSAGE_WRITERS if k not in _MISSING_DEPENDENCY or not _MISSING_DEPENDENCY[k]())
    if kind not in writable:
        missing = f" (it needs the {_NEEDS[kind]} package, not installed)" if kind in _NEEDS else ""
        raise RecordingError(f"--record {text}: python-can cannot write a {kind or 'suffix-less'} file here{missing}; "
                             f"use {', '.join(writable)} (.log is candump's)")
    return text


def _lacks(module: str):
    import importlib.util

    return lambda: importlib.util.find_spec(module) is None


_NEEDS = {".mf4": "asammdf"}  # writers python-can lists whose optional dependency may be missing
_MISSING_DEPENDENCY = {suffix: _lacks(module) for suffix, module in _NEEDS.items()}
