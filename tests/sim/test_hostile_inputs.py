"""What a hostile user can give the ground side's commands (issue 21): output folders that are links;
files that ask for a billion landings; tables that are devices, FIFOs or another study's; a scheduler
that says nothing or junk; runs shorter than a tick; plants that are not a mismatch but another
lander; files of another kind; a full disk; a killed sweep. One line each, in bounded time and
memory, nothing replaced, no traceback."""
from __future__ import annotations

import os
import pathlib
import signal
import socket
import stat
import subprocess
import sys
import threading
import time

import pytest

from lander_rt import cli

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
CASE_A = CONFIGS / "scenarios" / "case_a.yaml"
SHORT = CONFIGS / "scenarios" / "short_drop_case_a.yaml"


def one_line(capsys, argv, code: int = cli.EXIT_CONFIG) -> str:
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def scenario_with(tmp_path: pathlib.Path, base: pathlib.Path, text: str = "", **replace) -> pathlib.Path:
    """A copy of a shipped scenario, its files named absolutely, with keys replaced and lines added."""
    body = base.read_text().replace("../", f"{CONFIGS}/")
    lines = []
    for line in body.splitlines():
        key = line.split(":", 1)[0]
        lines.append(f"{key}: {replace.pop(key)}" if key in replace and not line.startswith(" ") else line)
    path = tmp_path / f"s{len(list(tmp_path.glob('s*.yaml')))}.yaml"
    path.write_text("\n".join(lines) + "\n" + text)
    return path


def test_an_output_folder_that_is_a_link_or_a_loop_is_refused_before_the_run(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    for name in ("link", "loop"):
        t0 = time.monotonic()
        assert "symbolic link" in one_line(capsys, ["simulate", str(SHORT), "--no-figures", "--no-progress",
                                                     "-o", str(tmp_path / name)])
        assert time.monotonic() - t0 < 1.0  # before the landing is flown
    assert (tmp_path / "link").is_symlink() and list(real.iterdir()) == [] and sorted(
        p.name for p in tmp_path.iterdir()) == ["link", "loop", "real"]


def test_a_long_folder_name_that_fits_is_written_and_a_killed_runs_staging_is_removed(tmp_path):
    from firmware_sim import run_folder

    out = tmp_path / ("o" * 250)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()  # a pid no process has now
    stale = tmp_path / f"{run_folder._tag(out)}.new-{dead.pid}-abcd1234"
    live = tmp_path / f"{run_folder._tag(out)}.new-1-abcd1234"  # init's: alive
    stale.mkdir()
    live.mkdir()
    (stale / "series.csv").write_text("half")
    assert cli.main(["simulate", str(SHORT), "--duration-s", "0.05", "--no-figures", "--no-progress",
                     "-o", str(out)]) == 0
    assert (out / "summary.json").is_file() and not stale.exists() and live.exists()


@pytest.mark.parametrize("body, said", [
    ("mode: grid\ngains:\n  b_fx_nspm: {min: 1.0, max: 3000.0, num: 10000}\n  k_fx_npm: {min: 1.0, max: 3000.0, num: "
     "10000}\n  k_fy_npm: {min: 1.0, max: 3000.0, num: 10000}\ndescent_velocities: [-0.5]\n",
     "1,000,000,000,000 gain sets x 1 velocities"),
    ("mode: random\nsamples: 10000000\ngains:\n  k_fy_npm: {min: 1.0, max: 3000.0}\ndescent_velocities: [-0.5]\n",
     "10,000,000 gain sets"),
    ("gains:\n  k_fy_npm: 8.0\ndescent_velocities: {start_mps: -0.3, stop_mps: -1.4, step_mps: 1.0e-9}\n",
     "1,100,000,000 velocities"),
])
def test_a_sweep_that_asks_for_a_billion_landings_is_refused_at_once(tmp_path, capsys, body, said):
    path = tmp_path / "big.yaml"
    path.write_text(f"scenario: {SHORT}\n{body}")
    for argv in (["check", "sweep", str(path)], ["sweep", str(path), "-o", str(tmp_path / "out"), "--no-figures"]):
        t0 = time.monotonic()
        line = one_line(capsys, argv)
        assert said in line and "at most 1,000,000" in line and time.monotonic() - t0 < 5.0
    assert not (tmp_path / "out").exists()


def test_a_table_that_is_a_device_a_fifo_or_another_studys_is_refused_without_reading_it(tmp_path, capsys):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    paths = [fifo]
    if os.geteuid() == 0:  # CI: a device like /dev/zero, which a plain read would never finish
        os.mknod(tmp_path / "zero", 0o666 | stat.S_IFCHR, os.makedev(1, 5))
        paths.append(tmp_path / "zero")
    for path in paths:
        t0 = time.monotonic()
        assert "not a regular file" in one_line(capsys, ["sweep-query", str(path), "--v-min", "-1", "--v-max", "-0.5"])
        assert time.monotonic() - t0 < 2.0
    env = tmp_path / "env.yaml"
    env.write_text(f"tripod_scenario: {CONFIGS / 'scenarios' / 'tripod_tilt10.yaml'}\nx: {{key: tilt_deg, values: "
                   f"[0.0]}}\ny: {{key: descent_velocity_mps, values: [-0.4]}}\nafter_touchdown_s: 1.0\n")
    assert cli.main(["sweep", str(env), "-o", str(tmp_path / "env"), "--no-figures", "--no-progress",
                     "--workers", "1"]) == 0
    capsys.readouterr()
    assert "a tripod envelope's table, not a gain sweep's" in one_line(
        capsys, ["sweep-query", str(tmp_path / "env" / "landings.csv"), "--v-min", "-1", "--v-max", "-0.3"])


def _listener(reply: bytes | None) -> tuple[int, threading.Event]:
    """A TCP service on localhost: silent (reply None) or sending reply on each connection."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    done = threading.Event()

    def serve():
        server.settimeout(0.2)
        conns = []
        while not done.is_set():
            try:
                conn, _ = server.accept()
                conns.append(conn)
                if reply is not None:
                    conn.sendall(reply)
            except OSError:
                continue
        for c in conns:
            c.close()
        server.close()

    threading.Thread(target=serve, daemon=True).start()
    return server.getsockname()[1], done


@pytest.mark.parametrize("reply, said", [(None, "no Dask scheduler answered within 5 s"),
                                         (os.urandom(4096), "not a Dask scheduler's handshake")])
def test_a_scheduler_that_is_silent_or_talks_junk_is_refused_within_its_deadline(tmp_path, capsys, reply, said):
    port, done = _listener(reply)
    sweep = tmp_path / "small.yaml"
    sweep.write_text(f"scenario: {SHORT}\ngains:\n  k_fy_npm: 8.0\ndescent_velocities: [-0.5]\n")
    try:
        t0 = time.monotonic()
        assert said in one_line(capsys, ["sweep", str(sweep), "-o", str(tmp_path / "out"), "--no-figures",
                                         "--no-progress", "--scheduler", f"tcp://127.0.0.1:{port}"])
        assert time.monotonic() - t0 < 7.0 and not (tmp_path / "out").exists()
    finally:
        done.set()


@pytest.mark.parametrize("scenario", [CASE_A, CONFIGS / "scenarios" / "tripod_short_drop_case_a.yaml"],
                         ids=["single_leg", "tripod"])
def test_a_run_of_one_tick_flies_and_draws_and_a_shorter_one_is_refused(tmp_path, capsys, scenario):
    assert cli.main(["simulate", str(scenario), "--duration-s", "0.001", "--no-progress", "-o",
                     str(tmp_path / "one")]) == 0  # with its figures
    capsys.readouterr()
    assert "at least one control tick" in one_line(capsys, ["simulate", str(scenario), "--duration-s", "0.0001",
                                                            "--no-figures", "--no-progress", "-o", str(tmp_path / "x")])


@pytest.mark.parametrize("key, value", [("body_mass_scale", 100.0), ("segment_mass_scale", 1e-300),
                                        ("inertia_scale", 0.0)])
def test_a_plant_that_is_another_lander_not_a_mismatch_is_refused(tmp_path, capsys, key, value):
    path = scenario_with(tmp_path, CASE_A, f"plant:\n  {key}: {value!r}\n")
    assert "[0.1, 10]" in one_line(capsys, ["check", "scenario", str(path)])


def test_a_body_that_goes_through_the_ground_is_judged_so(tmp_path, capsys):
    mud = tmp_path / "mud.yaml"
    mud.write_text("contact: {stiffness_npm: 1.0, damping_nspm: 1.0}\n"
                   "friction: {coefficient: 0.5, stiffness_npm: 10000.0, damping_nspm: 100.0}\n")
    path = scenario_with(tmp_path, SHORT, ground=str(mud), gravity_mps2="9.81", duration_s="5.0")
    assert cli.main(["simulate", str(path), "--no-figures", "--no-progress", "-o", str(tmp_path / "out")]) == 0
    assert "THROUGH_GROUND" in capsys.readouterr().out


def test_an_optimisation_whose_range_excludes_its_start_is_refused(tmp_path, capsys):
    path = tmp_path / "opt.yaml"
    path.write_text(f"study: {CONFIGS / 'robustness' / 'case_a.yaml'}\nstart: {CONFIGS / 'gains' / 'case_a.yaml'}\n"
                    "samples: 4\nseed: 1\nparameters:\n  k_fy_npm: {min: 100.0, max: 3000.0}\n"
                    "objective: {maximize: p_soft}\noptimizer: {evaluations: 4, population: 4, seed: 0}\n")
    assert "lies outside the range [100, 3000]" in one_line(capsys, ["check", "optimize", str(path)])


@pytest.mark.parametrize("argv, said", [
    (["sweep", str(CASE_A)], "not a sweep file: it looks like a scenario file (lander-rt simulate FILE takes it)"),
    (["simulate", str(CONFIGS / "sweeps" / "figure2_map.yaml")], "it looks like a sweep file"),
    (["robustness", str(CASE_A)], "it looks like a scenario file"),
    (["simulate", str(CONFIGS / "robustness" / "case_a.yaml")], "it looks like a robustness file"),
    (["optimize", str(CASE_A)], "not an optimize file"),
])
def test_a_file_given_to_another_command_is_named_for_what_it_is_in_one_line(tmp_path, capsys, argv, said):
    assert said in one_line(capsys, [*argv, "-o", str(tmp_path / "out")])


@pytest.mark.parametrize("value, said", [("DIR", "key 'gains' (DIR): not a regular file"),
                                         ('""', "key 'gains': empty"),
                                         (str(CONFIGS / "lander.yaml"), "key 'gains' (")])
def test_a_referenced_file_that_cannot_be_one_is_named_by_the_key_that_names_it(tmp_path, capsys, value, said):
    (tmp_path / "DIR").mkdir()
    value = str(tmp_path / "DIR") if value == "DIR" else value
    path = scenario_with(tmp_path, CASE_A, gains=value)
    line = one_line(capsys, ["check", "scenario", str(path)])
    assert line.startswith(str(path)) and said.replace("DIR", str(tmp_path / "DIR")) in line


def test_a_boolean_key_says_true_or_false(tmp_path, capsys):
    path = tmp_path / "b.yaml"
    path.write_text(f"scenario: {SHORT}\ngains:\n  k_fy_npm: 8.0\ndescent_velocities: [-0.5]\nearly_verdict: maybe\n")
    assert "expected true or false" in one_line(capsys, ["check", "sweep", str(path)])


def test_a_full_disk_names_the_table_what_is_kept_and_how_to_go_on(tmp_path, monkeypatch):
    import errno

    from firmware_sim.studies import landing_table

    real = os.fsync

    def full(fd):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".csv") and ".lrt-" in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)

    monkeypatch.setattr(landing_table.os, "fsync", full)
    with pytest.raises(landing_table.TableError) as err:
        landing_table.write_table(tmp_path / "landings.csv", [], ("index",))
    assert "landings.csv: could not be written: No space left on device" in str(err.value)
    assert "landings.partial.csv" in str(err.value) and "run the same command again" in str(err.value)
    assert list(tmp_path.iterdir()) == []  # no temporary left


def test_a_sweep_killed_outright_leaves_no_traceback_and_no_orphan(tmp_path):
    proc = subprocess.Popen([str(pathlib.Path(sys.executable).parent / "lander-rt"), "sweep",
                             str(CONFIGS / "sweeps" / "figure2_map.yaml"), "-o", str(tmp_path / "out"), "--workers",
                             "2", "--no-figures", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not (tmp_path / "out" / "landings.partial.csv").exists():
        time.sleep(0.2)
    time.sleep(1.0)
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert children  # its workers
    os.kill(proc.pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=30)
    time.sleep(1.0)
    assert "Traceback" not in err and "BrokenPipeError" not in err
    assert not [c for c in children if _running(c)]  # the workers died with it (a zombie waits for init only)


def _running(pid: str) -> bool:
    try:
        return pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


# ---------------------------------------------------------------- the second hostile trial (issue 21)
def tiny_sweep(folder: pathlib.Path) -> pathlib.Path:
    """Two landings (one gain set, two velocities), seconds to fly."""
    path = folder / "tiny.yaml"
    path.write_text(f"scenario: {SHORT}\ngains:\n  k_fy_npm: 8.0\ndescent_velocities: [-0.5, -0.4]\n")
    return path


def sweep_argv(sweep: pathlib.Path, out: pathlib.Path) -> list[str]:
    return ["sweep", str(sweep), "-o", str(out), "--workers", "1", "--no-progress", "--no-figures"]


def sweep_refused_and_kept(tmp_path: pathlib.Path, capsys, files: dict[str, str], said: str) -> pathlib.Path:
    """A sweep into a folder of the user's own files, named as a sweep's outputs are: refused, every file
    kept. Returns the sweep."""
    sweep = tiny_sweep(tmp_path)
    mine = tmp_path / "mine"
    mine.mkdir()
    for name, text in files.items():
        (mine / name).write_text(text)
    assert said in one_line(capsys, sweep_argv(sweep, mine))
    assert sorted(p.read_text() for p in mine.iterdir()) == sorted(files.values())
    return sweep


def test_a_study_never_writes_into_a_folder_it_did_not_make_nor_beside_its_input(tmp_path, capsys):
    sweep = sweep_refused_and_kept(tmp_path, capsys, {"summary.json": "my notes\n", "figure3.png": "my picture\n"},
                                   "not a folder this kind of run wrote")
    sim = tmp_path / "sim"
    assert cli.main(["simulate", str(SHORT), "--no-figures", "--no-progress", "-o", str(sim)]) == 0
    capsys.readouterr()
    assert "holds files this kind of run does not write" in one_line(capsys, sweep_argv(sweep, sim))
    assert "holds this run's input" in one_line(capsys, sweep_argv(sweep, tmp_path))  # beside tiny.yaml
    opt = tmp_path / "opt"
    opt.mkdir()
    (opt / "gains.yaml").write_text("mine\n")
    assert "not a folder this kind of run wrote" in one_line(capsys, [
        "optimize", str(CONFIGS / "robustness" / "optimize_case_a.yaml"), "-o", str(opt), "--no-progress"])
    assert (opt / "gains.yaml").read_text() == "mine\n"
    # its own folder: flown, then flown again (resumed, nothing flown twice)
    out = tmp_path / "out"
    assert cli.main(sweep_argv(sweep, out)) == 0 and cli.main(sweep_argv(sweep, out)) == 0


@pytest.mark.parametrize("name", ["sweep.lock", "landings.partial.csv"])
def test_a_link_planted_in_a_study_folder_is_refused_and_its_target_kept(tmp_path, capsys, name):
    sweep = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    assert cli.main(sweep_argv(sweep, out)) == 0
    capsys.readouterr()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    (out / name).unlink(missing_ok=True)
    (out / name).symlink_to(victim)
    assert "symbolic link" in one_line(capsys, sweep_argv(sweep, out))
    assert victim.read_text() == "precious\n"


def test_yaml_and_tables_past_pythons_limits_are_one_line(tmp_path, capsys):
    gains = (CONFIGS / "gains" / "case_a.yaml").read_text()
    for i, big in enumerate(("1" + "0" * 4300, "0x1" + "0" * 3700)):
        path = tmp_path / f"g{i}.yaml"
        path.write_text(gains.replace("k_fx_npm: 8.0", f"k_fx_npm: {big}"))
        assert "key 'k_fx_npm'" in one_line(capsys, ["check", "gains", str(path)])
    table = tmp_path / "t.csv"
    table.write_text("index,descent_velocity_mps,verdict\n" + "1" * 140000 + "\n")
    assert "not a table a run wrote" in one_line(capsys, ["sweep-query", "--v-min=-0.6", "--v-max=-0.4", str(table)])
    loop = tmp_path / "l1.yaml"
    loop.symlink_to(tmp_path / "l2.yaml")
    (tmp_path / "l2.yaml").symlink_to(loop)
    path = scenario_with(tmp_path, SHORT, gains=str(loop))
    assert "symbolic link that leads to no file" in one_line(capsys, ["check", "scenario", str(path)])


def test_a_header_from_any_file_name_compiles_and_says_the_name(tmp_path):
    import shutil

    folder = tmp_path / 'q"x*'
    folder.mkdir()
    gains = folder / ' int evil = 1; ?\n.yaml'
    shutil.copy(CONFIGS / "gains" / "case_a.yaml", gains)
    header = tmp_path / "g.h"
    assert cli.main(["export-gains", str(gains), "-o", str(header)]) == 0
    (tmp_path / "t.c").write_text('#include "g.h"\nstatic const char *s = LRT_GAINS_SOURCE;\n'
                                  'int main(void) { return s[0] != 32; }\n')
    subprocess.run(["gcc", "-Wall", "-Werror", f"-I{ROOT / 'csrc'}", f"-I{tmp_path}", str(tmp_path / "t.c"),
                    "-o", str(tmp_path / "t")], check=True)
    assert subprocess.run([str(tmp_path / "t")]).returncode == 0
    assert "int evil" not in header.read_text().split("*/")[1]  # the comment holds the whole name


def test_a_closed_or_full_standard_error_silences_the_bar_not_the_run(tmp_path):
    out = tmp_path / "sim"
    lrt = str(pathlib.Path(sys.executable).parent / "lander-rt")
    with open("/dev/full", "w") if os.path.exists("/dev/full") else open(os.devnull, "w") as full:
        proc = subprocess.run([lrt, "simulate", str(SHORT), "--no-figures", "-o", str(out)], stderr=full,
                              stdout=subprocess.DEVNULL)
    assert proc.returncode == 0 and (out / "summary.json").exists()
    proc = subprocess.run([lrt, "simulate", str(SHORT), "--no-figures", "-o", str(tmp_path / "s2")],
                          stdout=subprocess.DEVNULL, preexec_fn=lambda: os.close(2))
    assert proc.returncode == 0 and (tmp_path / "s2" / "summary.json").exists()


def test_a_query_is_answered_only_inside_the_velocities_a_table_swept_from_a_table_a_sweep_wrote(tmp_path, capsys):
    sweep = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    assert cli.main(sweep_argv(sweep, out)) == 0
    capsys.readouterr()
    table = out / "landings.csv"
    query = ["sweep-query", str(table)]
    assert "reaches beyond the velocities the table swept" in one_line(capsys, [*query, "--v-min=-100", "--v-max=100"])
    assert "holds none of the table's swept velocities" in one_line(capsys, [*query, "--v-min=-0.46",
                                                                            "--v-max=-0.44"])
    text = table.read_text()
    twice = tmp_path / "twice.csv"
    twice.write_text(text + text.split("\n", 1)[1])
    assert "are the same landing" in one_line(capsys, ["sweep-query", str(twice), "--v-min=-0.5", "--v-max=-0.4"])
    cli.main([*query, "--v-min=-0.5", "--v-max=-0.4"])
    assert "swept velocities in [-0.5, -0.4] m/s: -0.5, -0.4" in capsys.readouterr().out
    assert oct(table.stat().st_mode & 0o777) == oct(0o666 & ~_umask())  # the table follows the umask


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("edit, said", [
    ({"descent_velocities": "{start_mps: -0.40, stop_mps: -0.60, step_mps: 0.07}"}, "does not divide"),
])
def test_a_sweeps_inclusive_stop_is_flown_or_refused(tmp_path, capsys, edit, said):
    path = tmp_path / "s.yaml"
    path.write_text(f"scenario: {SHORT}\ngains:\n  k_fy_npm: 8.0\n"
                    + "".join(f"{k}: {v}\n" for k, v in edit.items()))
    assert said in one_line(capsys, ["check", "sweep", str(path)])


def test_repeated_error_fractions_and_a_pose_beyond_the_joint_limits_are_refused(tmp_path, capsys):
    body = (CONFIGS / "schedules" / "compare_case_a.yaml").read_text().replace("../", f"{CONFIGS}/")
    lines = [("error_fractions: [0.1, 0.1]" if line.startswith("error_fractions") else line)
             for line in body.splitlines()]
    path = tmp_path / "c.yaml"
    path.write_text("\n".join(lines) + "\n")
    assert "error_fractions[1] = 0.1 repeats [0]" in one_line(capsys, ["check", "compare-schedule",
                                                                                      str(path)])
    text = (CONFIGS / "scenarios" / "short_drop_case_a.yaml").read_text().replace("../", f"{CONFIGS}/")
    assert "knee_rad:" in text
    import re

    path = tmp_path / "pose.yaml"
    path.write_text(re.sub(r"knee_rad: *[-0-9.e]+", "knee_rad: 3.0", text))
    assert "initial.knee_rad: value 3 is beyond the lander's joint_limits" in one_line(capsys, ["check", "scenario",
                                                                                                str(path)])


def test_two_runs_into_one_folder_one_is_refused_and_the_summary_says_the_ticks_flown(tmp_path, capsys):
    import json

    from firmware_sim.cli import report

    from firmware_sim import run_folder

    out = tmp_path / "sim"
    run_folder.prepare(out, report.SIMULATION_FILES)  # this process holds the folder, as a run does until it ends
    lrt = str(pathlib.Path(sys.executable).parent / "lander-rt")
    second = subprocess.run([lrt, "simulate", str(SHORT), "--no-figures", "--no-progress", "-o", str(out)],
                            capture_output=True, text=True)
    assert second.returncode == cli.EXIT_CONFIG and "in use by a run (pid" in second.stderr and not out.exists()
    assert cli.main(["simulate", str(SHORT), "--no-figures", "--no-progress", "--duration-s", "0.0025", "-o",
                     str(tmp_path / "d")]) == 0
    assert json.loads((tmp_path / "d" / "summary.json").read_text())["duration_s"] == 0.002  # two ticks flown


def test_an_output_folder_under_a_file_or_holding_the_current_folder_is_named_so(tmp_path, capsys, monkeypatch):
    (tmp_path / "afile").write_text("x")
    argv = ["simulate", str(SHORT), "--no-figures", "--no-progress", "-o"]
    assert "afile is a file, not a folder" in one_line(capsys, [*argv, str(tmp_path / "afile" / "sub")])
    (tmp_path / "here").mkdir()
    monkeypatch.chdir(tmp_path / "here")
    assert "is the current folder or holds it" in one_line(capsys, [*argv, "."])
    assert "is the current folder or holds it" in one_line(capsys, [*argv, str(tmp_path)])


# ---------------------------------------------------------------- the second round (issue 21)
def test_a_folder_is_judged_by_what_is_in_it_not_only_by_its_names(tmp_path, capsys):
    sweep = sweep_refused_and_kept(tmp_path, capsys, {"landings.csv": "my data\n", "summary.json": "my notes\n"},
                                   "not this kind of study's table")
    sim = tmp_path / "sim"
    sim.mkdir()
    (sim / "summary.txt").write_text("mine\n")
    assert "not a folder a run wrote" in one_line(capsys, ["simulate", str(SHORT), "--no-figures", "--no-progress",
                                                           "-o", str(sim)])
    assert (sim / "summary.txt").read_text() == "mine\n"
    out = tmp_path / "out"
    assert cli.main(sweep_argv(sweep, out)) == 0
    (out / "landings.partial.csv").unlink()  # its journal moved away: the table still says whose folder it is
    capsys.readouterr()
    env = tmp_path / "env.yaml"
    env.write_text((CONFIGS / "sweeps" / "tripod_tilt_envelope.yaml").read_text().replace("../", f"{CONFIGS}/"))
    assert "not this kind of study's table" in one_line(capsys, ["sweep", str(env), "-o", str(out), "--workers", "1",
                                                                 "--no-progress", "--no-figures"])


def test_a_hard_link_under_a_name_written_in_place_is_refused(tmp_path, capsys):
    sweep = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    os.link(victim, out / "sweep.lock")
    assert "has 2 names (hard links)" in one_line(capsys, sweep_argv(sweep, out))
    assert victim.read_text() == "precious\n"


def test_a_name_a_study_writes_as_a_file_that_is_a_folder_is_refused_before_flying(tmp_path, capsys):
    sweep = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.lock").write_text("")
    (out / "summary.json").mkdir()
    assert "is a folder where this kind of run writes a file" in one_line(capsys, sweep_argv(sweep, out))
    assert not (out / "landings.partial.csv").exists()


def test_repeated_points_and_edited_journals_and_queries_of_a_journal_are_refused(tmp_path, capsys):
    path = tmp_path / "v.yaml"
    path.write_text(f"scenario: {SHORT}\ngains:\n  k_fy_npm: 8.0\ndescent_velocities: [-0.5, -0.5, -0.4]\n")
    assert "[1] = -0.5 repeats [0]" in one_line(capsys, ["check", "sweep", str(path)])
    path.write_text(f"scenario: {SHORT}\ngains:\n  k_fy_npm: {{min: 5, max: 5, num: 3}}\n"
                    f"descent_velocities: [-0.5]\n")
    assert "3 identical points" in one_line(capsys, ["check", "sweep", str(path)])
    sweep = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    assert cli.main(sweep_argv(sweep, out)) == 0
    capsys.readouterr()
    assert "a sweep's journal" in one_line(capsys, ["sweep-query", str(out / "landings.partial.csv"), "--v-min=-0.5",
                                                   "--v-max=-0.4"])
    journal = out / "landings.partial.csv"
    text = journal.read_text()
    verdict = next(v for v in ("soft", "bounce", "escape", "no_touchdown") if f",{v}," in text)
    journal.write_text(text.replace(f",{verdict},", ",splendid,", 1))
    (out / "landings.csv").unlink()
    assert "verdict 'splendid' is not one a run gives" in one_line(capsys, sweep_argv(sweep, out))


def test_a_schedules_band_paths_are_escaped_in_its_header(tmp_path):
    import shutil

    folder = tmp_path / "q*"
    (folder / "schedules").mkdir(parents=True)
    shutil.copytree(CONFIGS / "gains", folder / "gains")
    shutil.copy(CONFIGS / "schedules" / "case_a_bands.yaml", folder / "schedules" / "s.yaml")
    header = tmp_path / "s.h"
    assert cli.main(["export-schedule", str(folder / "schedules" / "s.yaml"), "-o", str(header)]) == 0
    (tmp_path / "t.c").write_text('#include "s.h"\nint main(void) { return 0; }\n')
    subprocess.run(["gcc", "-Wall", "-Werror", "-fsyntax-only", f"-I{ROOT / 'csrc'}", f"-I{tmp_path}",
                    str(tmp_path / "t.c")], check=True)


def test_a_plant_may_write_again_into_the_folder_of_its_own_earlier_run(tmp_path):
    """Issue 21's third hostile round (#24): a plant given its own earlier run's folder was refused, "no
    run's summary.json or plant.json", because plant.json keeps ended_by under "plant"."""
    import numpy as np

    from firmware_sim import run_folder
    from firmware_sim.cli import report
    from firmware_sim.emulator.bus_plant import PlantReport
    from firmware_sim.leg.landing import N_COLUMNS

    earlier = tmp_path / "p"
    report.write_plant_run(None, np.zeros((0, N_COLUMNS)), PlantReport(ended_by="peer_limit").as_dict(), earlier)
    folder = run_folder.prepare(earlier, report.PLANT_FILES)
    run_folder.release(folder.path)
    (earlier / "plant.json").write_text('{"ended_by": "end"}')  # only looks like one: still refused
    with pytest.raises(run_folder.OutputFolderError, match="no run's summary.json or plant.json"):
        run_folder.prepare(earlier, report.PLANT_FILES)


def test_a_lockstep_plant_is_not_kept_waiting_by_a_node_that_only_says_it_is_here(lander, case_a):
    """Issue 21's third hostile round (#19, #20): after its node died, a new node's ControllerStatus (or a
    forged one every 0.5 s) kept a lockstep plant's peer clock fresh, and both waited until killed. Once
    commands flow only the tick's command, or an ask for it, shows the node alive."""
    import time

    from firmware_sim.emulator.bus_plant import PlantEmulator, PlantSettings
    from firmware_sim.leg.scenario import load_scenario
    from lander_rt.bus import Frame
    from lander_rt.core import Controller
    from lander_rt.node import ControllerNode
    from lander_rt.protocol.codec import default_protocol

    p = default_protocol()
    node = ControllerNode(Controller(lander, case_a), p)
    node.lockstep = True
    sent = []

    class Capture:
        def send_on(self, bus, frame_id, data):
            sent.append((frame_id, data))

    node.send_status(Capture())
    node.send_tick(Capture(), 0, node.update(0), False)  # the first node's tick-0 command: then it dies
    script = [f for f in sent if f[0] in (p["ControllerStatus"].frame_id, p["TorqueCommand"].frame_id)]

    class DeadNodesBus:
        def send_on(self, bus, frame_id, data):
            pass

        def recv_any(self, timeout):
            if script:
                return 0, Frame(*script.pop(0), 0.0)
            if not timeout:  # nothing already here
                return None
            time.sleep(0.05)  # then a node that only says it is here, every 50 ms
            return 0, Frame(p["ControllerStatus"].frame_id, node.status_frame(0, 0), 0.0)

    scenarios = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
    plant = PlantEmulator(load_scenario(scenarios / "short_drop_case_a.yaml"), DeadNodesBus(), p,
                          PlantSettings(peer_limit_s=0.5))
    started = time.monotonic()
    rep = plant.run_lockstep(stop=lambda: time.monotonic() - started > 8.0)
    assert rep.ended_by == "peer_limit" and rep.commands == 1 and time.monotonic() - started < 3.0
