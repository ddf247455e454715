"""`lander-rt demo`: node and plant as two processes on one machine, over python-can's
udp_multicast (no kernel CAN needed), with figures; it claims only what it wrote."""
from __future__ import annotations

import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from firmware_sim.cli import report

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
EXE = str(pathlib.Path(sys.executable).parent / "lander-rt")


def short_scenario(tmp_path: pathlib.Path, name: str = "s.yaml") -> pathlib.Path:
    text = (SCENARIOS / "short_drop_case_a.yaml").read_text().replace("../", str(SCENARIOS.parent) + "/")
    p = tmp_path / name
    p.write_text(text.replace("duration_s: 60.0", "duration_s: 0.5"))
    return p


def demo(*args: str) -> subprocess.Popen:
    return subprocess.Popen([EXE, "demo", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_two_demos_at_once_each_land_between_two_processes_and_write_what_they_say(tmp_path):
    scenario = short_scenario(tmp_path)
    runs = {name: demo(str(scenario), "--lockstep", "--output", str(tmp_path / name)) for name in ("a", "b")}
    outs = {name: p.communicate(timeout=240)[0] for name, p in runs.items()}
    for name, p in runs.items():
        assert p.returncode == 0, outs[name]
        out = tmp_path / name
        written = sorted(q.name for q in out.iterdir())
        assert f"demo: wrote {out}/: {', '.join(written)}" in outs[name]  # the files that exist, no other
        assert set(written) == {"log.npy", "node.json", "plant.json", "series.csv", "summary.txt",
                                *(f"{k}.png" for k in report.FIGURES)}
        assert "plant: 500 ticks, 500 commands, 0 command timeouts" in outs[name]
        node = json.loads((out / "node.json").read_text())
        assert node["ticks"] == 500 and node["ended_by"] == "end_of_run" and node["final_state"] == "ACTIVE"
        for fig in report.FIGURES:
            assert (out / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # each on its own port: neither heard the other (lockstep runs are exact, so equal)
    assert np.array_equal(np.load(tmp_path / "a" / "log.npy"), np.load(tmp_path / "b" / "log.npy"))


def test_a_tripod_demo_flies_node_and_plant_on_three_buses_and_equals_simulate(tmp_path):
    from firmware_sim.tripod.landing import COLUMNS, simulate_tripod
    from firmware_sim.tripod.scenario import load_tripod_scenario
    from dbc_reference import dbc_quantized

    scenario = SCENARIOS / "tripod_tilt10.yaml"  # 60 s, flown for 1 s (--duration-s, passed to the plant)
    out = tmp_path / "o"
    p = demo(str(scenario), "--lockstep", "--leg-fault-policy", "isolate", "--duration-s", "1", "--output", str(out))
    text = p.communicate(timeout=240)[0]
    assert p.returncode == 0, text
    figures = ("tripod_body", "tripod_feet", "tripod_torques")
    assert sorted(q.name for q in out.iterdir()) == sorted(["log.npy", "node.json", "plant.json", "series.csv",
                                                            "summary.txt", *(f"{k}.png" for k in figures)])
    assert "plant: 1000 ticks, 3000 commands, 0 command timeouts" in text
    node = json.loads((out / "node.json").read_text())
    assert node["leg_fault_policy"] == "isolate" and [leg["channel"] for leg in node["legs"]] == [
        "239.74.163.2", "239.74.163.3", "239.74.163.4"]
    summary = (out / "summary.txt").read_text()
    assert "leg fault policy isolate" in summary  # the node's, as it said
    assert "end (not at rest)" in summary  # 1 s: still moving (a NaN settle time read back from JSON as null)
    ref = simulate_tripod(dbc_quantized(load_tripod_scenario(scenario).with_duration(1.0))).series
    log = np.load(out / "log.npy")
    for name, col in COLUMNS:
        if not name.endswith(("status", "lifecycle", "fault")):
            np.testing.assert_array_equal(log[:, col], ref[name], err_msg=name)
    for fig in figures:
        assert (out / f"{fig}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_demo_without_figures_still_writes_its_summary_and_passes_the_arming_option_on(tmp_path):
    out = tmp_path / "o"
    p = demo(str(short_scenario(tmp_path)), "--lockstep", "--no-figures", "--arm-fresh", "3", "--output", str(out))
    text = p.communicate(timeout=240)[0]
    assert p.returncode == 0, text
    assert sorted(q.name for q in out.iterdir()) == ["log.npy", "node.json", "plant.json", "series.csv", "summary.txt"]
    assert "verdict" in (out / "summary.txt").read_text()
    assert json.loads((out / "node.json").read_text())["activation_tick"] == 2  # three fresh ticks: 0, 1, 2


@pytest.mark.parametrize("args, message", [
    (["--interface", "virtual"], "argument --interface: invalid choice: 'virtual'"),  # one process's bus
    (["--gains", "/nonexistent/gains.yaml"], "/nonexistent/gains.yaml: cannot read"),
    (["--channels", "239.1.1.1,239.1.1.2,239.1.1.3"], "--channels is a tripod's"),
])
def test_demo_refuses_what_cannot_work_in_one_line_and_writes_nothing(tmp_path, args, message):
    p = demo(str(short_scenario(tmp_path)), "--lockstep", "--output", str(tmp_path / "o"), *args)
    out = p.communicate(timeout=60)[0]
    assert p.returncode == 2 and message in out and "Traceback" not in out
    assert not (tmp_path / "o").exists()


def _wait_for_line(proc: subprocess.Popen, text: str, timeout_s: float = 60.0) -> list[str]:
    lines: list[str] = []
    deadline = time.monotonic() + timeout_s
    for line in proc.stdout:
        lines.append(line)
        if text in line:
            return lines
        assert time.monotonic() < deadline, "".join(lines)
    raise AssertionError("".join(lines))


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("side", ["node", "plant"])
def test_a_node_or_plant_stopped_by_a_signal_writes_its_outputs_and_says_so(tmp_path, side, signum, code):
    from firmware_sim.cli.commands import DEMO_GROUP, _free_udp_port

    bus = ["--interface", "udp_multicast", "--channel", DEMO_GROUP, "--bus-option", f"port={_free_udp_port()}",
           "--lockstep"]
    out = {"node": ["--stats", str(tmp_path / "node.json")], "plant": ["--output", str(tmp_path / "plant")]}[side]
    first = {"node": [], "plant": [str(short_scenario(tmp_path))]}[side]
    proc = subprocess.Popen([EXE, side, *first, *bus, *out], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        lines = _wait_for_line(proc, f"{side}: ready")  # waiting for its peer, which never comes
        proc.send_signal(signum)
        rest, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    text = "".join(lines) + rest
    assert proc.returncode == code, text
    assert f"{side}: stopped by {signal.Signals(signum).name}" in text and "Traceback" not in text
    if side == "node":
        assert json.loads((tmp_path / "node.json").read_text())["ended_by"] == "stop"
    else:
        assert json.loads((tmp_path / "plant" / "plant.json").read_text())["plant"]["ended_by"] == "stop"


def test_ctrl_c_on_a_demo_stops_both_processes_and_leaves_no_half_folder(tmp_path):
    scenario = tmp_path / "long.yaml"
    scenario.write_text(short_scenario(tmp_path).read_text().replace("duration_s: 0.5", "duration_s: 60.0"))
    out = tmp_path / "o"
    proc = subprocess.Popen([EXE, "demo", str(scenario), "--lockstep", "--output", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        lines = _wait_for_line(proc, "plant: ready")
        time.sleep(0.5)  # flying
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the terminal's whole process group
        rest, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = "".join(lines) + rest
    assert proc.returncode == 130, text
    assert "Traceback" not in text and "lander-rt demo: interrupted" in text
    assert not out.exists() and not list(tmp_path.glob(".o.*"))  # no folder, no staging left behind
    left = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert left == [], f"processes left running: {left}"
