"""A run's output folder: checked before the run, written whole after it, never a mix of two runs.

``prepare`` is called before a run starts: the folder must be a folder (or not exist yet), its
parent writable, and it may hold only files a run of the same kind writes (so ``-o .`` or a
folder of the user's own files is refused, never emptied). ``write`` then fills a fresh staging
folder beside it and swaps it into place: an interrupted or failed write leaves the previous
run's folder as it was, a finished one leaves only this run's files. The swap is two renames
with SIGINT and SIGTERM held off between them; only a kill in those microseconds leaves the
folder absent (never mixed), with the previous run beside it as ``.lrt-HASH.old-PID-*``.

The folder follows the output rule (lander_rt/outputs.py): never a symbolic link, a device or a
FIFO. Staging folders are named ``.lrt-HASH.new-PID-*`` (HASH: the folder's name's CRC, so any name
that fits fits them; PID: their maker's): a run removes those beside its folder whose maker has
died (a SIGKILLed run's), never a live run's.
"""
from __future__ import annotations

import atexit
import contextlib
import fcntl
import os
import zlib
import pathlib
import shutil
import signal
import stat
import tempfile
import threading
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator

from lander_rt.outputs import TEMP_PREFIX, current_folder_gone, current_umask, refuse_links_and_devices, run_mark
from lander_rt.errors import CommandError


class OutputFolderError(CommandError):
    """An output folder a run cannot use (a file, foreign files, not writable): one line, exit 2."""


@dataclass(frozen=True)
class RunFolder:
    path: pathlib.Path
    names: frozenset[str]  # every file name a run of this kind may write

    def write(self, fill: Callable[[pathlib.Path], object]) -> object:
        """Call ``fill(staging)`` to write the run's files, then put them in place as ``path``."""
        try:
            staging = _staging_beside(self.path)
        except OSError as err:
            raise OutputFolderError(f"{self.path}: cannot write in {self.path.parent}: {err.strerror}") from None
        try:
            try:
                result = fill(staging)
            except OSError as err:  # a full disk, a quota: the previous run's folder stays as it was
                raise OutputFolderError(f"{self.path}: writing {err.filename or 'the run'} failed: {err.strerror}; "
                                        f"nothing was replaced") from None
            for left in staging.glob(f"{TEMP_PREFIX}*.lock"):  # a lock a killed run inside left (demo's plant)
                left.unlink()
            unknown = sorted(p.name for p in staging.iterdir() if p.name not in self.names)
            if unknown:
                raise RuntimeError(f"a run wrote files it does not declare: {', '.join(unknown)}")
            os.chmod(staging, 0o777 & ~current_umask())  # mkdtemp's 0700 is for its name, not the folder we deliver
            _swap_into_place(staging, self.path)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
            release(self.path)
        return result


def prepare(path: pathlib.Path, names: Iterable[str]) -> RunFolder:
    """The output folder of a run about to start (OutputFolderError, before any work, if unusable)."""
    path = pathlib.Path(path)
    names = frozenset(names)
    _check_the_folder_itself(path)
    try:
        here = pathlib.Path.cwd().resolve()
    except FileNotFoundError:
        here = None
    if here is not None and path.is_dir() and (here == path.resolve() or path.resolve() in here.parents):
        raise OutputFolderError(f"{path}: is the current folder or holds it; a run replaces its folder whole, so "
                                f"give one beside it")
    if path.is_dir():
        entries = list(path.iterdir())
        foreign = sorted(p.name for p in entries if p.name not in names)
        if foreign:
            shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
            raise OutputFolderError(f"{path}: holds files a run does not write ({shown}); a run replaces its folder "
                                    f"whole, so choose a new or empty folder")
        if entries and not _a_runs_folder(path):
            raise OutputFolderError(f"{path}: holds {', '.join(sorted(p.name for p in entries)[:5])} but no run's "
                                    f"summary.json or plant.json: not a folder a run wrote (it would be replaced "
                                    f"whole); choose a new or empty folder")
    try:  # proven by doing it (root passes every access check, a read-only mount does not)
        shutil.rmtree(_staging_beside(path))
    except OSError as err:
        raise OutputFolderError(f"{path}: cannot write in {path.parent}: {err.strerror}") from None
    _lock(path)
    remove_stale_staging(path)
    return RunFolder(path, names)


_LOCKS: dict[str, tuple[pathlib.Path, int]] = {}  # folder -> (lock file, its open descriptor) this run holds


def _lock(path: pathlib.Path) -> None:
    """One run at a time into a folder: an exclusive lock on ``.lrt-HASH.lock`` beside it, from the
    check before the run until its folder is written (or the process exits): a second run into it is
    refused, not raced (the last to finish would win). The file goes when the lock does; a lock taken on
    a file another run has just removed is taken again on the new one."""
    key = str(path.resolve())
    if key in _LOCKS:
        return
    lock = path.parent / f"{_tag(path)}.lock"
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666 & ~current_umask())
        except OSError as err:
            raise OutputFolderError(f"{path}: cannot lock it ({lock}: {err.strerror})") from None
        if os.fstat(fd).st_nlink > 1 or not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise OutputFolderError(f"{path}: its lock {lock} has other names (hard links) or is not a file: remove it")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "another run"
            os.close(fd)
            raise OutputFolderError(f"{path}: in use by {holder}; wait for it, or write into another folder") from None
        try:
            same = os.stat(lock, follow_symlinks=False).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # removed by the run that held it, between our open and our lock: again
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"a run (pid {os.getpid()})\n".encode(), 0)
    if not _LOCKS:
        atexit.register(_release_all)
    _LOCKS[key] = (lock, fd)


def release(path: pathlib.Path) -> None:
    """This run's lock on ``path``'s folder let go, its file removed (the folder is written)."""
    held = _LOCKS.pop(str(pathlib.Path(path).resolve()), None)
    if held is not None:
        lock, fd = held
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)


def _release_all() -> None:
    for key in list(_LOCKS):
        release(pathlib.Path(key))


def check_study_folder(path: pathlib.Path, names: Iterable[str], markers: Iterable[str],
                       inputs: Iterable[pathlib.Path] = (), folders: Iterable[str] = ()) -> None:
    """A study's folder (a sweep's, a robustness study's, an optimisation's: written in place, so that an
    interrupted study resumes), checked before anything is written (OutputFolderError): it does not
    exist, or is empty, or is one such a study wrote: it holds one of ``markers`` (its journal, its
    lock, its table) and nothing but ``names``, none of them a symbolic link, a device or a FIFO (a
    file in it is never written through); and no input of the run lies in it."""
    path = pathlib.Path(path)
    names, markers = frozenset(names), frozenset(markers)
    _check_the_folder_itself(path)
    if not path.is_dir():
        return
    resolved = path.resolve()
    for given in inputs:
        if given is not None and pathlib.Path(given).resolve().parent == resolved:
            raise OutputFolderError(f"{path}: holds this run's input {given}; a run never writes beside what it "
                                    f"reads: choose another folder")
    entries = sorted(path.iterdir())
    if not entries:
        return
    foreign = [p.name for p in entries if p.name not in names]
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise OutputFolderError(f"{path}: holds files this kind of run does not write ({shown}); choose a new or "
                                f"empty folder")
    if not any(p.name in markers for p in entries):
        raise OutputFolderError(f"{path}: holds {', '.join(p.name for p in entries[:5])} but no "
                                f"{' or '.join(sorted(markers))}: not a folder this kind of run wrote (its files "
                                f"would be replaced); choose a new or empty folder")
    folders = frozenset(folders)
    for p in entries:
        try:
            refuse_links_and_devices(p, "output", what="folder" if p.is_dir() else "file")
        except CommandError as err:
            raise OutputFolderError(str(err).removeprefix("output ")) from None
        if p.is_dir() != (p.name in folders):
            raise OutputFolderError(f"{p}: is {'a folder' if p.is_dir() else 'a file'} where this kind of run "
                                    f"writes {'a file' if p.is_dir() else 'a folder'}; choose a new or empty folder")


def _a_runs_folder(path: pathlib.Path) -> bool:
    """Whether a folder holds a run's summary.json or plant.json, by its content (lander_rt.outputs.run_mark)."""
    return run_mark(path) in ("summary.json", "plant.json")


def _check_the_folder_itself(path: pathlib.Path) -> None:
    """An output folder's path (OutputFolderError if not one): reachable from the current folder, not a
    link, a device or a FIFO, not a file, not under a file."""
    if not path.is_absolute() and current_folder_gone():
        raise OutputFolderError(f"{path}: the current folder no longer exists (removed after the shell entered it): "
                                f"cd to one first, or give an absolute path")
    try:
        refuse_links_and_devices(path, "output", what="folder")
    except CommandError as err:
        raise OutputFolderError(str(err).removeprefix("output ")) from None
    if path.exists() and not path.is_dir():
        raise OutputFolderError(f"{path}: is not a folder (the output is a folder of files)")
    for above in path.parents:  # the first that exists must be a folder
        if above.exists() or above.is_symlink():
            if not above.is_dir():
                raise OutputFolderError(f"{path}: {above} is a file, not a folder")
            break


def _tag(path: pathlib.Path) -> str:
    return f"{TEMP_PREFIX}{zlib.crc32(os.fsencode(path.name)):08x}"


def _staging_beside(path: pathlib.Path, kind: str = "new") -> pathlib.Path:
    """A fresh, empty folder on the same file system as path (its parent made if need be)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return pathlib.Path(tempfile.mkdtemp(dir=path.parent, prefix=f"{_tag(path)}.{kind}-{os.getpid()}-"))


def remove_stale_staging(path: pathlib.Path) -> list[pathlib.Path]:
    """Remove the staging folders beside ``path`` whose maker has died (a run killed with SIGKILL); a
    live run's stay. Returns those removed."""
    removed = []
    parent = path.parent if str(path.parent) else pathlib.Path(".")
    for entry in parent.glob(f"{_tag(path)}.*-*-*"):
        try:
            pid = int(entry.name.split(".", 2)[2].split("-")[1])
        except (IndexError, ValueError):
            continue
        if pid == os.getpid() or _alive(pid):
            continue
        shutil.rmtree(entry, ignore_errors=True)
        removed.append(entry)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held off (delivered on leaving): the block inside is done whole or not begun.

    The process's handlers are swapped for ones that only note the signal, then restored and the
    noted signals raised again: unlike a thread's signal mask, this holds whichever thread the
    kernel hands the signal to (a multiprocessing pool's helper threads). Main thread only."""
    if threading.current_thread() is not threading.main_thread():  # handlers are the main thread's
        yield
        return
    caught: list[int] = []
    previous = {s: signal.signal(s, lambda number, _frame: caught.append(number))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        for number in caught:
            signal.raise_signal(number)


def _swap_into_place(staging: pathlib.Path, path: pathlib.Path) -> None:
    old = None
    with signals_held():
        if path.exists():
            old = _staging_beside(path, "old")
            os.rmdir(old)
            os.rename(path, old)
        os.rename(staging, path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
