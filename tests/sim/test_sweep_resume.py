"""A sweep's folder keeps its results honest: rows keyed by content, a torn row dropped, one sweep
at a time, and an interrupted sweep stops its workers at once and resumes where it stopped."""
from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest
import yaml

from firmware_sim.studies import engine

from firmware_sim.studies import landing_table

from firmware_sim.studies import sweep as sw

from firmware_sim.studies import sweep_figures
from lander_rt import cli

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
SWEEPS = CONFIGS / "sweeps"


def write_sweep(path: pathlib.Path, base: str = "figure2_map.yaml", **changes) -> pathlib.Path:
    """A shipped sweep, small (3 samples, 2 velocities, 5 s after touchdown), with changes ("section.key": value)."""
    data = yaml.safe_load((SWEEPS / base).read_text())
    data.update({"scenario": str((SWEEPS / data["scenario"]).resolve()), "samples": 3,
                 "descent_velocities": [-0.45, -0.9], "after_touchdown_s": 5.0})
    for key, value in changes.items():
        section, _, leaf = key.partition(".")
        if leaf:
            data[section] = {**data.get(section, {}), leaf: value}
        else:
            data[key] = value
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def flown(monkeypatch):
    """The (index, velocity) of every landing actually flown (in process: workers=1)."""
    out: list = []
    real = sw.run_landing
    monkeypatch.setattr(sw, "run_landing", lambda s, i, v, g, **k: out.append((i, v)) or real(s, i, v, g, **k))
    return out


def run(path: pathlib.Path, outdir: pathlib.Path) -> list[dict]:
    return sw.run_sweep(sw.load_sweep(path), outdir, workers=1, progress=False)


def edited_ground(tmp_path: pathlib.Path) -> dict:
    """A copy of the base scenario and its ground with the contact stiffness doubled."""
    base = yaml.safe_load((CONFIGS / "scenarios" / "short_drop_case_a.yaml").read_text())
    ground = yaml.safe_load((CONFIGS / "ground.yaml").read_text())
    ground["contact"]["stiffness_npm"] *= 2.0
    (tmp_path / "ground.yaml").write_text(yaml.safe_dump(ground))
    base.update(lander=str(CONFIGS / "lander.yaml"), gains=str(CONFIGS / "gains" / "case_a.yaml"),
                ground=str(tmp_path / "ground.yaml"))
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    return {"scenario": str(tmp_path / "base.yaml")}


# Each kind of edit of a Case A sweep (3 landings, all soft), and how many a rerun into the same folder must fly.
EDITS = {
    "nothing": ({}, 0),
    "a fixed gain": ({"gains.k_fy_npm": 12.0}, 3),
    "a criterion that only judges": ({"criteria.max_tau_knee_nm": 1.0, "criteria.max_settle_time_s": 1.0}, 0),
    "a criterion that ends landings early": ({"criteria.max_foot_lift_m": 0.01}, 3),
    "the time after touchdown": ({"after_touchdown_s": 31.0}, 3),
    "the early verdicts off": ({"early_verdict": False}, 3),
    "a longer velocity grid": ({"descent_velocities": [-0.3, -0.35, -0.45, -1.2]}, 1),
    "the ground file the base scenario names": ("ground", 3),
}
CASE_A = {"base": "case_a_velocities.yaml", "descent_velocities": [-0.3, -0.35, -0.45], "after_touchdown_s": 30.0}


@pytest.mark.parametrize("edit", list(EDITS))
def test_an_edited_sweep_rerun_into_its_folder_gives_the_fresh_table(tmp_path, flown, edit):
    changes, expect_flown = EDITS[edit]
    changes = edited_ground(tmp_path) if changes == "ground" else changes
    folder = tmp_path / "folder"
    before = run(write_sweep(tmp_path / "a.yaml", **CASE_A), folder)
    assert all(r["admissible"] for r in before)
    flown.clear()
    edited = write_sweep(tmp_path / "a.yaml", **{**CASE_A, **changes})
    rows = run(edited, folder)
    assert len(flown) == expect_flown
    fresh = run(edited, tmp_path / "fresh")
    assert (folder / "landings.csv").read_text() == (tmp_path / "fresh" / "landings.csv").read_text()
    sweep = sw.load_sweep(edited)
    assert sw.sweep_summary(sweep, rows, 0.0) == sw.sweep_summary(sweep, fresh, 0.0)
    if edit == "a criterion that only judges":  # re-judged without flying: the tighter limits turn rows inadmissible
        assert not any(r["admissible"] for r in rows)


def test_a_torn_last_row_is_dropped_said_and_flown_again(tmp_path, flown, capsys):
    path = write_sweep(tmp_path / "a.yaml")
    whole = tmp_path / "whole"
    run(path, whole)
    record = (whole / "landings.partial.csv").read_bytes()
    lines = record.splitlines(keepends=True)
    torn = tmp_path / "torn"
    torn.mkdir()
    (torn / "landings.partial.csv").write_bytes(b"".join(lines[:4]) + lines[4][:25])  # 3 rows, a 4th cut
    flown.clear()
    assert cli.main(["sweep", str(path), "-o", str(torn), "--workers", "1", "--no-progress", "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "the record's last row was cut short" in out and lines[4][:25].decode() in out
    assert len(flown) == 3
    assert (torn / "landings.csv").read_text() == (whole / "landings.csv").read_text()
    assert (torn / "landings.partial.csv").read_bytes().count(b"\n") == 7


def test_a_second_sweep_into_a_folder_in_use_refuses_naming_the_first(tmp_path, capsys):
    path = write_sweep(tmp_path / "a.yaml")
    with landing_table.LandingRecord(tmp_path / "f", "first.yaml"):
        assert cli.main(["sweep", str(path), "-o", str(tmp_path / "f"), "--workers", "1", "--no-progress",
                         "--no-figures"]) == cli.EXIT_CONFIG
        err = capsys.readouterr().err
        assert f"in use by a run of first.yaml (pid {os.getpid()}" in err
    assert not (tmp_path / "f" / "landings.csv").exists()
    assert cli.main(["sweep", str(path), "-o", str(tmp_path / "f"), "--workers", "1", "--no-progress",
                     "--no-figures"]) == 0  # the lock goes with its holder


def test_the_summary_and_figures_are_written_while_the_folder_is_still_locked(tmp_path, monkeypatch, capsys):
    # a second sweep into the folder while the first writes its summary and figures must be refused,
    # or the first one's summary would sit beside the second one's table
    path = write_sweep(tmp_path / "a.yaml")
    folder = tmp_path / "f"
    seen = []

    def second_sweep_meanwhile(rows, sweep, outdir):
        seen.append(cli.main(["sweep", str(path), "-o", str(folder), "--workers", "1", "--no-progress",
                              "--no-figures"]))
        assert (outdir / "summary.json").exists()  # the first's summary is already in place
        return []

    monkeypatch.setattr(sweep_figures, "write_sweep_figures", second_sweep_meanwhile)
    assert cli.main(["sweep", str(path), "-o", str(folder), "--workers", "1", "--no-progress"]) == 0
    assert seen == [cli.EXIT_CONFIG] and "in use by a run of" in capsys.readouterr().err


def test_a_rerun_without_figures_removes_the_figures_of_the_previous_table(tmp_path, capsys):
    path = write_sweep(tmp_path / "a.yaml")
    folder = tmp_path / "f"
    assert cli.main(["sweep", str(path), "-o", str(folder), "--workers", "1", "--no-progress"]) == 0
    pngs = sorted(p.name for p in folder.glob("*.png"))
    assert pngs == sorted(f"{k}.png" for k in sweep_figures.SWEEP_FIGURES)
    write_sweep(path, **{"gains.k_fy_npm": 12.0})  # another table
    assert cli.main(["sweep", str(path), "-o", str(folder), "--workers", "1", "--no-progress", "--no-figures"]) == 0
    assert list(folder.glob("*.png")) == [] and not list(folder.glob(".*.tmp"))
    assert "wrote " in capsys.readouterr().out


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_two_worker_sweep_stops_at_once_keeps_its_landings_and_resumes(tmp_path, signum, code):
    path = write_sweep(tmp_path / "big.yaml", samples=80, descent_velocities=[-0.45, -0.7, -0.9, -1.1, -1.3],
                       after_touchdown_s=20.0)
    folder = tmp_path / "f"
    record = folder / "landings.partial.csv"
    exe = str(pathlib.Path(sys.executable).parent / "lander-rt")
    proc = subprocess.Popen([exe, "sweep", str(path), "-o", str(folder), "--workers", "2", "--no-progress",
                             "--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while not (record.exists() and record.read_text().count("\n") > 20):
        assert proc.poll() is None and time.monotonic() < deadline, "the sweep ended before it could be interrupted"
        time.sleep(0.02)
    t0 = time.monotonic()
    os.kill(proc.pid, signum)
    out, _ = proc.communicate(timeout=30)
    stopped_s = time.monotonic() - t0
    assert proc.returncode == code, out
    print(f"stopped in {stopped_s:.2f} s")
    assert stopped_s < 3.0, f"took {stopped_s:.1f} s to stop"
    assert "Traceback" not in out and f"the same command resumes: lander-rt sweep {path}" in out
    left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert left == [], f"workers left running: {left}"
    kept = landing_table.read_table(record)
    assert f"{len(kept)} of 400 landings recorded" in out, out
    assert len({r["landing_key"] for r in kept}) == len(kept)  # no row twice
    resumed = subprocess.run([exe, "sweep", str(path), "-o", str(folder), "--workers", "2", "--no-progress",
                              "--no-figures"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert f"{len(kept)} landings reused" in resumed.stdout
    fresh = sw.run_sweep(sw.load_sweep(path), tmp_path / "fresh", workers=2, progress=False)
    assert (folder / "landings.csv").read_text() == (tmp_path / "fresh" / "landings.csv").read_text()
    assert len(fresh) == 400


@pytest.mark.parametrize("content, message", [
    (None, "no such file"), (b"", "empty, not a table"), (b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8"),
    (b"a,b\n1,2\n", "names no 'index' and 'verdict' columns"),
])
def test_sweep_query_on_a_file_that_is_no_table_says_so_in_one_line(tmp_path, capsys, content, message):
    p = tmp_path / "t.csv"
    if content is not None:
        p.write_bytes(content)
    assert cli.main(["sweep-query", str(p), "--v-min", "-1", "--v-max", "-0.5"]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_an_unreachable_scheduler_and_zero_workers_are_refused_in_one_line(tmp_path, capsys):
    path = write_sweep(tmp_path / "a.yaml")
    t0 = time.monotonic()
    assert cli.main(["sweep", str(path), "-o", str(tmp_path / "f"), "--no-progress", "--no-figures",
                     "--scheduler", "tcp://127.0.0.1:9"]) == cli.EXIT_CONFIG
    assert time.monotonic() - t0 < engine.SCHEDULER_TIMEOUT_S + 10
    err = capsys.readouterr().err
    assert err.startswith("lander-rt sweep: --scheduler tcp://127.0.0.1:9: no Dask scheduler answered within 5 s")
    assert err.count("\n") == 1
    with pytest.raises(SystemExit) as exit_:
        cli.main(["sweep", str(path), "--workers", "0"])
    assert exit_.value.code == 2 and "argument --workers: 0 is not at least 1" in capsys.readouterr().err


def test_signals_held_hold_a_signal_whichever_thread_receives_it():
    # the sweep records a landing and counts it under signals_held; a pool's helper threads may be
    # the ones the kernel hands a process-directed SIGINT to (a thread's mask would not hold that)
    import threading

    from firmware_sim.run_folder import signals_held

    done = []
    with pytest.raises(KeyboardInterrupt):
        with signals_held():
            sender = threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT))
            sender.start()
            sender.join()
            time.sleep(0.05)  # the handler has run by now, in this thread
            done.append("the whole block")
    assert done == ["the whole block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


@pytest.mark.parametrize("first_s, left, workers, scheduler, said, estimate_s", [
    (0.5, 99, 2, None, "99 more on 2 workers: about 25 s", 24.75),
    (0.5, 1, 8, None, "1 more on 1 worker: about 0 s", 0.5),        # no more workers than landings
    (2.0, 3600, 2, None, "about 60 min", 3600.0),
    (2.0, 36000, 1, None, "about 20.0 h", 72000.0),
    (0.5, 99, None, "tcp://x:8786", "about 50 s of one core, spread over the cluster tcp://x:8786", None),
])
def test_a_study_says_what_its_landings_will_cost_before_they_fly(first_s, left, workers, scheduler, said, estimate_s):
    """Issue 23: from the first landing's time, on the local workers (a cluster's size is not known here)."""
    report = engine.StudyProgress()
    text = engine.estimate(report, first_s, left, workers, scheduler)
    assert said in text and f"took {first_s:.2f} s" in text
    assert report.first_landing_s == first_s and report.estimate_s == estimate_s
