"""Output paths a user names (--stats, --record, export-gains -o, a run's folder), checked before a
run starts, by one rule: a wrong path is one line then, not a traceback or a lost run after it.

The rule: an output is a regular file (or a folder of them) that a run makes or replaces whole. It
is never written through: a symbolic link (to a file, a folder, or itself), a device (``/dev/null``,
``/dev/full``), a FIFO or a socket is refused, so nothing outside the named path is ever touched and
a device is never replaced by a file; an output that is also one of the run's inputs is refused (a
run never writes over what it reads); the folder it goes in must exist and take files; its name
must fit the file system's (255 bytes). Temporary names beside it are short and fixed
(``.lrt-*``), so any name that fits fits them too.
"""
from __future__ import annotations

import os
import pathlib
import stat
import tempfile

from lander_rt.errors import CommandError

NAME_MAX = 255  # bytes in one name (Linux file systems)
TEMP_PREFIX = ".lrt-"  # every temporary name a run makes beside an output


def _special(mode: int) -> str | None:
    """What a non-regular, non-folder file is, in words (None for a regular file or a folder)."""
    for test, what in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return None


def refuse_links_and_devices(path: pathlib.Path, option: str, what: str = "file", in_place: bool = False) -> None:
    """CommandError if ``path`` is a symbolic link (a loop included), a device, a FIFO or a socket; and,
    for a file written in place (appended to, truncated: a journal, a lock), one with other names (hard
    links), whose other names it would change too."""
    if path.is_symlink():
        raise CommandError(f"{option} {path}: is a symbolic link; an output is written as the {what} itself, never "
                           f"through a link: give the path it points to")
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):  # (a folder on the way that is a file: said by the caller)
        return
    except OSError as err:
        raise CommandError(f"{option} {path}: cannot look at it: {err.strerror}") from None
    mode = st.st_mode
    if in_place and stat.S_ISREG(mode) and st.st_nlink > 1:
        raise CommandError(f"{option} {path}: has {st.st_nlink} names (hard links); it is written in place, which "
                           f"would change the others: give it a file of its own")
    kind = _special(mode)
    if kind is not None:
        raise CommandError(f"{option} {path}: is {kind}, not a {what}; an output is a {what} a run writes whole "
                           f"(a device or a FIFO would be replaced, or written through: refused)")


def run_mark(folder: pathlib.Path) -> str | None:
    """The file that marks ``folder`` as one a run or a study wrote, by its content, or None: a
    summary.json with a verdict (simulate, demo), a plant.json whose plant report has ended_by (the
    plant emulator), a landings.csv whose first line names index and verdict (a study). Such a folder
    is written whole by its run; an output given into it must not replace a file of it."""
    import json

    for name in ("summary.json", "plant.json", "landings.csv"):
        f = folder / name
        try:
            if f.is_symlink() or not f.is_file() or f.stat().st_size > 1 << 24:
                continue
            if name == "landings.csv":
                with f.open(encoding="utf-8", errors="replace") as table:
                    header = table.readline(1 << 16).rstrip("\r\n").split(",")
                if "index" in header and "verdict" in header:
                    return name
                continue
            data = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(data, dict):
            continue
        if name == "summary.json" and "verdict" in data:
            return name
        if name == "plant.json" and isinstance(data.get("plant"), dict) and "ended_by" in data["plant"]:
            return name
    return None


def same_path(a: pathlib.Path, b: pathlib.Path) -> bool:
    """Whether two paths name one file: the same inode where both exist, else the same resolved path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def check_output_file(path: pathlib.Path, option: str, inputs: dict[str, pathlib.Path | None] | None = None
                      ) -> pathlib.Path:
    """An output file's path checked before the run: a regular file or none yet, not one of ``inputs``
    (option -> path), not a file of another run's folder (run_mark), in a folder that exists and takes
    files, its name short enough."""
    path = pathlib.Path(path)
    if len(os.fsencode(path.name)) > NAME_MAX:
        raise CommandError(f"{option} {path}: the file name is {len(os.fsencode(path.name))} bytes long; a name "
                           f"has at most {NAME_MAX}")
    refuse_links_and_devices(path, option)
    if path.is_dir():
        raise CommandError(f"{option} {path}: is a folder; give a file name")
    for other, given in (inputs or {}).items():
        if given is not None and pathlib.Path(given).exists() and same_path(path, pathlib.Path(given)):
            raise CommandError(f"{option} {path}: is also the input {other}; a run never writes over what it reads")
    parent = path.parent if str(path.parent) else pathlib.Path(".")
    if parent.exists() and not parent.is_dir():
        raise CommandError(f"{option} {path}: {parent} is a file, not a folder")
    if not parent.is_dir():
        raise CommandError(f"{option} {path}: folder {parent} does not exist")
    if path.exists() and (mark := run_mark(parent)) is not None:
        raise CommandError(f"{option} {path}: would replace a file of the run in {parent} (it holds that run's "
                           f"{mark}); give a file outside it")
    try:  # proven by doing it: root passes every access check, a read-only mount does not
        fd, probe = tempfile.mkstemp(dir=parent, prefix=TEMP_PREFIX, suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        raise CommandError(f"{option} {path}: cannot write in {parent}: {err.strerror}") from None
    return path


def write_atomically(path: pathlib.Path, text: str) -> None:
    """Replace ``path`` only once the whole text is written (an old file survives any failure). Refused
    (CommandError) if ``path`` has become a link, a device, a FIFO or a socket since it was checked."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    refuse_links_and_devices(path, "output")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=TEMP_PREFIX, suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp's 0600 is for its name, not the file we deliver
        with os.fdopen(fd, "w", encoding="utf-8", errors="surrogateescape") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())  # a full disk says so here, not after the rename
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def current_folder_gone() -> bool:
    """Whether the current folder was removed after this process entered it (a relative path then
    names nothing)."""
    try:
        os.getcwd()
    except FileNotFoundError:
        return True
    return False


def current_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class ProgressStream:
    """Where a progress bar writes (standard error): a bar is a courtesy, so a closed or failing stream
    (``2>&-``, ``2>/dev/full``) silences the bar and never the run."""

    def __init__(self):
        import sys

        self._stream = sys.stderr
        self.failed = self._stream is None

    def write(self, text: str) -> int:
        if not self.failed:
            try:
                return self._stream.write(text)
            except (OSError, ValueError):
                self.failed = True
        return len(text)

    def flush(self) -> None:
        if not self.failed:
            try:
                self._stream.flush()
            except (OSError, ValueError):
                self.failed = True
