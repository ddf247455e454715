"""The engine every study flies through: a study's landings, each under its content key, flown in
chunks on all cores, on a Dask cluster or inline, appended to its folder's record as they finish,
resumable after an interruption and interruptible at any landing; then its table written whole
under the folder's lock.

A study (the gain sweep, the envelope, robustness, the optimiser, the schedule comparison) gives
``fly`` its points, their keys, its table's columns, how a chunk is flown (``run(path, chunk)``, a
module-level function a worker process can import) and how its table is made; the engine knows
nothing of landings.
"""
from __future__ import annotations

import functools
import os
import pathlib
import signal
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator

from firmware_sim.studies.landing_table import LandingRecord, check_table_kind, write_table
from firmware_sim.run_folder import signals_held
from lander_rt.errors import CommandError


@functools.lru_cache(maxsize=1)
def package_version() -> str:
    """The installed lander_rt's version (part of every landing's key: a new release flies again)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("lander_rt")
    except PackageNotFoundError:
        return "source"


@dataclass
class StudyProgress:
    """What a study's flying did: landings reused from the folder's record, flown now, a torn row
    dropped; and, once the first landing to fly has flown (in this process, timed), what the rest
    will cost: ``on_estimate(text)`` is called with it before they fly."""

    total: int = 0
    reused: int = 0
    flown: int = 0
    torn_row: str | None = None
    first_landing_s: float | None = None
    estimate_s: float | None = None   # the rest, at the first landing's pace on the workers (None: a cluster)
    on_estimate: Callable[[str], None] | None = None


def _duration(seconds: float) -> str:
    if seconds < 90.0:
        return f"{seconds:.0f} s"
    if seconds < 5400.0:
        return f"{seconds / 60.0:.0f} min"
    return f"{seconds / 3600.0:.1f} h"


def estimate(report: StudyProgress, first_s: float, left: int, workers: int | None, scheduler: str | None) -> str:
    """What ``left`` more landings will cost at the first one's pace (``first_s``), on the local workers
    (or per landing, on a cluster whose size this process does not know); recorded in ``report``."""
    report.first_landing_s = first_s
    if scheduler:
        report.estimate_s = None
        return (f"the first landing took {first_s:.2f} s here; {left:,} more, about {_duration(first_s * left)} "
                f"of one core, spread over the cluster {scheduler}")
    n = max(1, min(workers or os.cpu_count() or 1, left))
    report.estimate_s = first_s * left / n
    return (f"the first landing took {first_s:.2f} s; {left:,} more on {n} worker{'s' if n > 1 else ''}: about "
            f"{_duration(report.estimate_s)} (landings differ: the progress bar says the time left; Ctrl-C stops, "
            f"and the same command resumes)")


def fly(outdir: pathlib.Path, path: str, points: list[tuple], keys: list[str], columns: tuple[str, ...],
        table: Callable[[dict[str, dict]], list[dict]], run: Callable, workers: int | None = None,
        scheduler: str | None = None, progress: bool = True, chunk_size: int | None = None,
        report: StudyProgress | None = None, finish: Callable[[list[dict]], object] | None = None) -> list[dict]:
    """The resumable, interruptible flying of any study's points (each (index, ...), its landing_key
    beside it) by ``run(path, chunk)`` into outdir's record of these columns;
    ``table(rows by key)`` makes landings.csv's rows, written with ``finish`` under the folder's lock."""
    report = report if report is not None else StudyProgress()
    report.total = len(points)
    if scheduler:  # before the folder is touched: a scheduler that cannot serve is one line, and nothing written
        probe_scheduler(scheduler)
    check_table_kind(pathlib.Path(outdir) / "landings.csv", columns)
    with LandingRecord(outdir, path, columns) as record:
        report.torn_row = record.torn
        known = {r["landing_key"]: r for r in record.rows}
        todo = [(p, k) for p, k in zip(points, keys) if k not in known]
        report.reused = len(points) - len(todo)
        key_of = {p[0]: k for p, k in todo}
        bar = None
        if progress:
            from tqdm import tqdm

            from lander_rt.outputs import ProgressStream
            bar = tqdm(total=len(points), initial=report.reused, unit="landing", desc=pathlib.Path(path).stem,
                       file=ProgressStream())
        def take(rows: list[dict]) -> None:
            rows = [{**r, "landing_key": key_of[r["index"]]} for r in rows]
            with signals_held():  # recorded and counted together: the count said on Ctrl-C is the record's
                record.append(rows)
                known.update((r["landing_key"], r) for r in rows)
                report.flown += len(rows)
            if bar is not None:
                bar.update(len(rows))

        try:
            resolved = str(pathlib.Path(path).resolve())
            pending = [p for p, _ in todo]
            if report.on_estimate is not None and len(pending) > 1:  # the first here, timed: what the rest cost
                started = time.perf_counter()
                take(run(resolved, pending[:1]))
                text = estimate(report, time.perf_counter() - started, len(pending) - 1, workers, scheduler)
                if bar is not None:
                    bar.clear()
                report.on_estimate(text)
                if bar is not None:
                    bar.refresh()
                pending = pending[1:]
            size = chunk_size or (4 if scheduler else 1)
            for rows in _execute(resolved, list(_chunks(pending, size)), workers, scheduler, run):
                take(rows)
        finally:
            if bar is not None:
                bar.close()
        rows = table(known)
        write_table(pathlib.Path(outdir) / "landings.csv", rows, columns)
        if finish is not None:
            finish(rows)
    return rows


def _chunks(items: list, size: int) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield items[i:i + size]


def _worker_start() -> None:
    """A local worker leaves Ctrl-C to the study, which stops the pool, and dies on the pool's
    SIGTERM as a process does (not with the command line's handler it was forked with): no traceback.
    A study killed outright (SIGKILL) takes its workers with it (Linux's parent-death signal), and a
    worker writing to a study that is gone dies as a Unix process does (SIGPIPE), silently: no
    BrokenPipeError tracebacks from orphans."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    try:
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the SIGPIPE rule alone
        pass


def _run_chunk_args(args: tuple) -> list[dict]:
    run, path, chunk = args
    return run(path, chunk)


def _execute(path: str, chunks: list, workers: int | None, scheduler: str | None,
             run: Callable) -> Iterable[list[dict]]:
    """Chunks' results (``run(path, chunk)``) as they complete: on a Dask cluster,
    a local process pool, or inline. Leaving early (an exception, Ctrl-C) stops the local workers at
    once and cancels the cluster's tasks."""
    if not chunks:
        return
    if scheduler is not None:
        yield from _execute_on_dask(path, chunks, scheduler, run)
        return
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        for c in chunks:
            yield run(path, c)
        return
    import multiprocessing

    # fork where there is one: workers start from this initialised process (spawn re-imports
    # numpy, pydantic and the modules in each, about half a second, per study).
    method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    pool = multiprocessing.get_context(method).Pool(min(workers, len(chunks)), initializer=_worker_start)
    try:
        yield from pool.imap_unordered(_run_chunk_args, [(run, path, c) for c in chunks])
        pool.close()
    finally:
        pool.terminate()  # at once: a finished landing is already recorded, one in flight is flown again
        pool.join()


SCHEDULER_TIMEOUT_S = 5.0


HANDSHAKE_MAX_BYTES = 1 << 20  # a Dask scheduler's handshake is a few hundred bytes


def probe_scheduler(address: str, timeout_s: float = SCHEDULER_TIMEOUT_S) -> None:
    """SchedulerUnreachable in one line unless a Dask scheduler answers at ``address`` within timeout_s:
    connected, and its handshake (distributed's TCP framing: an 8-byte length, then the frames) read
    whole with that deadline, no more than HANDSHAKE_MAX_BYTES, and well formed. A silent service, or
    one that sends anything else, is refused before distributed reads from it (distributed would wait
    without end, or allocate whatever length the bytes claim). The dask extra missing: one line too."""
    import socket
    import struct
    import time
    from urllib.parse import urlsplit

    try:
        import distributed  # noqa: F401
    except ImportError:
        raise SchedulerUnreachable(f"--scheduler {address}: needs Dask's distributed, which is not installed: "
                                   f"pip install 'lander_rt[sim,dask]'") from None
    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme != "tcp":  # tls://, inproc:// (a LocalCluster in this process): distributed's own timeout
        return
    if url.hostname is None or url.port is None:
        raise SchedulerUnreachable(f"--scheduler {address}: give tcp://HOST:PORT (a Dask scheduler's address)")

    def refuse(why: str) -> SchedulerUnreachable:
        return SchedulerUnreachable(f"--scheduler {address}: {why}")

    deadline = time.monotonic() + timeout_s
    try:
        with socket.create_connection((url.hostname, url.port), timeout=timeout_s) as s:
            def read(n: int) -> bytes:
                data = b""
                while len(data) < n:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        raise refuse(f"no Dask scheduler answered within {timeout_s:g} s (the service said nothing "
                                     f"a scheduler says)")
                    s.settimeout(left)
                    chunk = s.recv(n - len(data))
                    if not chunk:
                        raise refuse("the service closed the connection: not a Dask scheduler")
                    data += chunk
                return data

            (size,) = struct.unpack("<Q", read(8))
            if not 16 <= size <= HANDSHAKE_MAX_BYTES:
                raise refuse(f"what it sent is not a Dask scheduler's handshake (a message of {size} bytes)")
            body = read(size)
            (frames,) = struct.unpack_from("<Q", body)
            if not 1 <= frames <= 64 or 8 + 8 * frames > size or sum(
                    struct.unpack_from(f"<{frames}Q", body, 8)) > size - 8 - 8 * frames:
                raise refuse("what it sent is not a Dask scheduler's handshake")
    except SchedulerUnreachable:
        raise
    except (OSError, struct.error) as err:
        why = "no answer" if isinstance(err, TimeoutError) else (getattr(err, "strerror", None) or str(err))
        raise refuse(f"no Dask scheduler answered within {timeout_s:g} s ({why})") from None


def _execute_on_dask(path: str, chunks: list, scheduler: str, run: Callable) -> Iterable[list[dict]]:
    from distributed import Client, as_completed

    try:
        client = Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except Exception as err:  # distributed raises what its comms raise
        raise SchedulerUnreachable(f"--scheduler {scheduler}: no Dask scheduler answered within "
                                   f"{SCHEDULER_TIMEOUT_S:g} s ({type(err).__name__}: {str(err)[:80]})") from None
    futures = []
    try:
        futures = [client.submit(run, path, c, pure=False) for c in chunks]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.cancel(futures)
        client.close()


class SchedulerUnreachable(CommandError):
    """--scheduler names no Dask scheduler that answers: one line, exit 2."""
