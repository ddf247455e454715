"""A sweep's table of landings on disk: the columns, reading, and the resumable record beside it.

``landings.partial.csv`` is the sweep folder's record of every landing flown there, one row
each, appended and synced as landings finish. Each row carries its ``landing_key``: a content
hash of everything that decides the landing's result (firmware_sim/studies/sweep.py ``landing_key``),
so a rerun reuses a row only where that landing would be flown exactly the same. A row cut short
by a crash or a full disk (the last line, without its newline) is dropped, and said so; the
record is locked while a sweep writes it, so two sweeps into one folder cannot interleave.
"""
from __future__ import annotations

import csv
import datetime
import fcntl
import io
import os
import pathlib
import socket
import stat
import tempfile
from typing import Iterable

from firmware_sim import verdicts
from lander_rt.errors import CommandError
from lander_rt.outputs import TEMP_PREFIX, current_umask, refuse_links_and_devices
from lander_rt.config import GainsConfig

GAIN_KEYS = tuple(GainsConfig.model_fields)  # every impedance parameter, in the schema's order

# The table's public column names (landings.csv).
RESULT_COLUMNS = (
    "index", "descent_velocity_mps", *GAIN_KEYS, "verdict", "admissible", "touchdown_time_s",
    "touchdown_velocity_mps", "max_body_rebound_m", "max_foot_lift_m", "peak_tau_hip_nm", "peak_tau_knee_nm",
    "settle_time_s", "max_airborne_com_velocity_mps", "escape_velocity_mps", "predicted_rise_m", "stop",
    "simulated_s", "landing_key",
)
TEXT_COLUMNS = ("verdict", "stop", "landing_key", "candidate")
BOOL_COLUMNS = ("admissible", "soft", "saturated")


class TableError(CommandError):
    """A table that cannot be read or a folder that cannot be used: one line, exit 2."""


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return "nan" if v != v else repr(v)
    return str(v)



def _row(record: dict, where: str) -> dict:
    row = {}
    for k, v in record.items():
        if v is None:
            raise TableError(f"{where}: fewer values than columns")
        try:
            if k == "verdict" and v not in verdicts.KNOWN:  # a row with another was not written by a run
                raise TableError(f"{where}: verdict {v[:40]!r} is not one a run gives ({', '.join(sorted(verdicts.KNOWN))})"
                                 f": not a table a run wrote")
            if k in TEXT_COLUMNS:
                row[k] = v
            elif k == "index":
                row[k] = int(v)
            elif k in BOOL_COLUMNS:
                if v not in ("0", "1"):
                    raise ValueError(v)
                row[k] = v == "1"
            else:
                row[k] = float(v)
        except ValueError:
            raise TableError(f"{where}: column {k!r} holds {v[:40]!r}, not a value of the table") from None
    return row


def _parse(text: str, path: pathlib.Path, columns: Iterable[str] | None = None) -> list[dict]:
    try:
        return _parse_rows(text.removeprefix("\ufeff"), path, columns)  # (a table saved by a spreadsheet: a BOM)
    except csv.Error as err:  # a value past the csv module's field limit (131072 characters), a NUL
        raise TableError(f"{path}: not a table a run wrote ({err}); move it away to start afresh") from None


def _parse_rows(text: str, path: pathlib.Path, columns: Iterable[str] | None) -> list[dict]:
    reader = csv.DictReader(io.StringIO(text), restkey="_extra")
    header = reader.fieldnames or []
    if columns is not None and tuple(header) != tuple(columns):
        missing = [c for c in columns if c not in header]
        raise TableError(f"{path}: not a table of this kind of run (missing columns: "
                         f"{', '.join(missing[:4]) or 'none; other order'}): another kind's (a sweep's, a single leg's "
                         f"or a tripod's study) or an earlier lander_rt's; write into a new folder")
    rows = []
    for n, record in enumerate(reader, start=2):
        if "_extra" in record:
            raise TableError(f"{path}:{n}: more values than columns")
        rows.append(_row(record, f"{path}:{n}"))
    return rows


MAX_TABLE_BYTES = 1 << 30  # a gain sweep's table read whole: a million landings is about 0.6 GB


def read_table(path: pathlib.Path) -> list[dict]:
    """A gain sweep's landings.csv (or its record), each row typed; TableError in one line if it is not
    one: a FIFO, a device or a file over MAX_TABLE_BYTES is refused before it is read, and another
    study's table (an envelope's, a robustness study's) is named for what it is."""
    path = pathlib.Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    except OSError as err:
        raise TableError(f"{path}: cannot read: {err.strerror}") from None
    if stat.S_ISDIR(mode):
        raise TableError(f"{path}: is a folder, not a table (a sweep's table is its folder's landings.csv)")
    if not stat.S_ISREG(mode):
        raise TableError(f"{path}: not a regular file (a FIFO or a device): a table is a file")
    size = os.stat(path).st_size
    if size > MAX_TABLE_BYTES:
        raise TableError(f"{path}: {size / 2**30:.1f} GiB; a table of at most {MAX_TABLE_BYTES >> 30} GiB is read "
                         f"(about a million landings)")
    try:
        text = path.read_text(encoding="utf-8").removeprefix("\ufeff")  # a spreadsheet's BOM
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise TableError(f"{path}: is a folder, not a table") from None
    except UnicodeDecodeError:
        raise TableError(f"{path}: not a CSV table (not UTF-8 text)") from None
    except OSError as err:
        raise TableError(f"{path}: cannot read: {err.strerror}") from None
    if not text.strip():
        raise TableError(f"{path}: empty, not a table")
    header = text.split("\n", 1)[0].rstrip("\r").split(",")
    if "index" not in header or "verdict" not in header:
        raise TableError(f"{path}: not a sweep's table (its first line names no 'index' and 'verdict' columns)")
    return _parse(text, path)


def read_gain_sweep_table(path: pathlib.Path) -> list[dict]:
    """A gain sweep's landings.csv (what sweep-query reads); another study's table is named for what it is."""
    rows = read_table(path)
    header = set(rows[0]) if rows else set()
    for column, kind in (("x", "a tripod envelope's"), ("draw", "a robustness study's"),
                         ("error_fraction", "a schedule comparison's")):
        if column in header and "admissible" not in header:
            raise TableError(f"{path}: {kind} table, not a gain sweep's: sweep-query looks for gain sets admissible "
                             f"over velocities (lander-rt sweep FILE with gains: writes one); this one's "
                             f"summary.json and figures say what it found")
    missing = [c for c in RESULT_COLUMNS if rows and c not in header]
    if missing:
        raise TableError(f"{path}: not a gain sweep's table (no column {missing[0]!r})")
    return rows


def check_table_kind(path: pathlib.Path, columns: tuple[str, ...]) -> None:
    """A study's landings.csv already in its folder must be this kind's (its header these columns), or the
    study would replace another kind's table, or a file of the user's (TableError before anything is flown)."""
    try:
        with open(path, "rb") as f:
            first = f.readline(1 << 16)
    except FileNotFoundError:
        return
    except OSError as err:
        raise TableError(f"{path}: cannot read it: {err.strerror}") from None
    header = first.decode("utf-8", "replace").removeprefix("\ufeff").rstrip("\r\n").split(",")
    if tuple(header) != tuple(columns):
        raise TableError(f"{path}: not this kind of study's table (another kind's, or a file of your own): its "
                         f"folder is another run's; choose a new or empty folder")


def write_table(path: pathlib.Path, rows: list[dict], columns: tuple[str, ...] = RESULT_COLUMNS) -> None:
    """landings.csv: rows in order, written to a temporary name and renamed into place. On a full disk
    (or any failure) no temporary is left, and the error says what is kept and how to go on."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=TEMP_PREFIX, suffix=".csv")
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp's 0600 is for its name, not the table we deliver
        with os.fdopen(fd, "w", newline="") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(columns)
            for r in rows:
                writer.writerow([_fmt(r[k]) for k in columns])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as err:
        os.unlink(tmp)
        raise TableError(f"{path}: could not be written: {err.strerror}; every landing flown is kept in "
                         f"{path.parent / LandingRecord.NAME}: free some room and run the same command again, "
                         f"it writes the table from there without flying them again") from None


class LandingRecord:
    """The folder's landings.partial.csv, open for appending under an exclusive lock (a context manager).

    ``rows``: the rows recorded so far (a torn last row dropped: ``torn`` says so); ``append``
    adds finished landings and syncs them to disk."""

    NAME = "landings.partial.csv"
    LOCK = "sweep.lock"

    def __init__(self, folder: pathlib.Path, what: str, columns: tuple[str, ...] = RESULT_COLUMNS):
        self.folder = pathlib.Path(folder)
        self.columns = columns
        self.path = self.folder / self.NAME
        self.what = what  # who holds the lock, for the message a second sweep gets
        self.torn: str | None = None
        self.rows: list[dict] = []
        self._lock = self._file = None

    def __enter__(self) -> "LandingRecord":
        try:
            refuse_links_and_devices(self.folder, "output", what="folder")
        except CommandError as err:
            raise TableError(str(err).removeprefix("output ")) from None
        if self.folder.exists() and not self.folder.is_dir():
            raise TableError(f"{self.folder}: is a file, not a sweep's folder")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            for name in (self.LOCK, self.NAME):  # never written through (a link planted in the folder)
                refuse_links_and_devices(self.folder / name, "output", in_place=True)
            self._lock = os.fdopen(os.open(self.folder / self.LOCK, os.O_RDWR | os.O_CREAT | os.O_APPEND
                                           | os.O_NOFOLLOW, 0o666), "a+")
        except CommandError as err:
            raise TableError(str(err).removeprefix("output ")) from None
        except OSError as err:
            raise TableError(f"{self.folder}: cannot write there: {err.strerror}") from None
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.seek(0)
            holder = self._lock.read().strip() or "another process"
            self._lock.close()
            raise TableError(f"{self.folder}: in use by {holder}; wait for it, or write into another folder") from None
        self._lock.seek(0)
        self._lock.truncate()
        self._lock.write(f"a run of {self.what} (pid {os.getpid()} on {socket.gethostname()}, since "
                         f"{datetime.datetime.now().isoformat(timespec='seconds')})\n")
        self._lock.flush()
        try:
            self._read()
            new = not self.path.exists()
            self._file = open(self.path, "a", newline="")
        except BaseException:
            self._release()
            raise
        if new:
            csv.writer(self._file, lineterminator="\n").writerow(self.columns)
            self._sync()
        return self

    def _read(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):  # the last row cut short: drop it, keep the rest
            cut = data.rfind(b"\n") + 1
            self.torn = data[cut:cut + 60].decode("utf-8", "replace")
            with open(self.path, "r+b") as f:
                f.truncate(cut)
                os.fsync(f.fileno())
            data = data[:cut]
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise TableError(f"{self.path}: not a CSV table (not UTF-8 text); move it away to start afresh") from None
        if not text:
            self.path.unlink()
            return
        self.rows = _parse(text, self.path, self.columns)

    def append(self, rows: list[dict]) -> None:
        writer = csv.writer(self._file, lineterminator="\n")
        try:
            for r in rows:
                writer.writerow([_fmt(r[k]) for k in self.columns])
            self._sync()
        except OSError as err:
            raise TableError(f"{self.path}: could not record more landings: {err.strerror}; the {len(self.rows)} "
                             f"recorded before are kept (a row cut short is dropped when the record is read again): "
                             f"free some room and run the same command again to go on from there") from None
        self.rows.extend(rows)

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def _release(self) -> None:
        if self._file is not None:
            self._file.close()
        if self._lock is not None:
            self._lock.seek(0)
            self._lock.truncate()
            self._lock.close()  # closing releases the lock; a killed process releases it too

    def __exit__(self, *exc) -> None:
        self._release()
