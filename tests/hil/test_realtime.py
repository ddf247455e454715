"""Real time at 1 kHz: the Case A short drop with the node and the plant on the wall clock, and
the tripod's tilted landing on three buses.

On python-can's virtual bus both loops are threads of this process; on native vcan they
are two processes (a Linux machine with vcan: the emulated VM is far too slow for 1 kHz,
so there these tests are reported as not run). The foot is in the air from about 0.5 s to
17.7 s, so a run lasts about 25 s; the tripod's impact, 3 s. Timing is reported, never a
pass/fail criterion.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
import sys

import pytest

from firmware_sim.leg.scenario import load_scenario
from firmware_sim.tripod.landing import simulate_tripod
from firmware_sim.tripod.scenario import load_tripod_scenario
from harness import run_realtime_pair
from dbc_reference import dbc_quantized
from lander_rt.node import NodeSettings

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"
# This machine is shared, 2 cores, and both loops share one interpreter here: the stale
# budget is widened from 3 to 13 ticks, the most the 4-bit E2E counter allows, so that a
# scheduling hiccup is counted, not a fault (10 ticks faulted once on a 10.0 ms wake-up while
# another test suite ran beside it).
SETTINGS = NodeSettings(stale_budget_ticks=13, watchdog_s=0.5)


def check_landing(summary: dict, node: dict) -> None:
    assert summary["verdict"] == "soft", summary
    # In real time a command reaches the plant a tick or more after the state it answers
    # (more under load), which changes the rebound speed by a few per cent, and the flight
    # time under 1 mm/s^2 with it: "about 0.5 s to 17.7 s" (lockstep: 0.496 s to 17.752 s).
    assert summary["first_liftoff_time_s"] == pytest.approx(0.5, abs=0.1)
    assert summary["last_touchdown_time_s"] == pytest.approx(17.7, abs=1.5)
    timing = node["timing"]
    assert timing["ticks"] > 20_000 and isinstance(timing["misses"], int) and timing["misses"] >= 0
    for phase in ("wake_late", "read", "update", "write"):
        assert 0.0 <= timing[phase]["p50_us"] <= timing[phase]["p99_us"] <= timing[phase]["max_us"]
    assert node["final_state"] == "ACTIVE" or node["final_fault"] == "PEER_TIMEOUT"


@pytest.mark.realtime
def test_realtime_short_drop_lands_softly_on_virtual_bus(tmp_path):
    sys.setswitchinterval(1e-4)  # two 1 kHz loops in one interpreter
    sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=25.0)
    node, plant, _ = undisturbed(lambda attempt: run_realtime_pair(sc, SETTINGS),
                                 lambda r: (r[0].report.timing["misses"], r[0].report.timing["ticks"]))
    assert node.report.ended_by == "end_of_run"  # the plant's EndOfRun stopped the node
    report = {**node.report.as_dict(), "final_state": node.state.name, "final_fault": node.fault.name}
    (tmp_path / "node.json").write_text(json.dumps(report, indent=2))
    print(json.dumps({"plant": plant.report.as_dict(), "node_timing": report["timing"],
                      "rejected": report["rejected"]}, indent=1))
    check_landing(plant.landing().summary, report)


@pytest.mark.vcan
@pytest.mark.native_realtime
def test_realtime_short_drop_lands_softly_on_native_vcan(tmp_path):
    from harness import VcanTransport

    t = VcanTransport()
    try:
        sc = load_scenario(SCENARIOS / "short_drop_case_a.yaml").with_overrides(duration_s=25.0)
        stats = tmp_path / "node.json"
        node = t._spawn("node", "--arm", "--channel", t.channel, "--stale-budget", "10", "--watchdog", "0.5",
                        "--lander", str(sc.path.parent / sc.scenario.lander), "--gains",
                        str(sc.path.parent / sc.scenario.gains), "--stats", str(stats), "--allow-fault")
        node.wait_for("node: ready")
        plant = t._spawn("plant", str(t._scenario_file(sc, tmp_path)), "--channel", t.channel,
                         "--stale-budget", "10", "--output", str(tmp_path / "plant"))
        assert plant.finish(120) == 0, "\n".join(plant.lines)
        node.proc.terminate()
        assert node.finish(30) == 143  # stopped by SIGTERM, its statistics written first
        summary = json.loads((tmp_path / "plant" / "plant.json").read_text())["summary"]
        check_landing(summary, json.loads(stats.read_text()))
    finally:
        t.close()


TRIPOD_S = 3.0  # the tilted tripod's touchdown (0.236 s), its impact and its first rebound
# In real time the plant releases the lander as it starts; the node arms arm_fresh_ticks after every
# input has a valid sample (docs/supervisor.md, "Arming, bounded in ticks"; before issue 21 it took
# 0.05 to 0.86 s over three buses, once more than 3 s). This test still releases with 0.1 m of air
# under the first foot (touchdown at 0.236 s, not the scenario's 0.024 s) and arms on one tick
# (--arm-fresh 1, and the lockstep reference alike), as it did before; the arming test below keeps
# the default.
CLEARANCE_M = 0.1
ARM_FRESH_TICKS = 1


def tripod_reference() -> dict:
    sc = load_tripod_scenario(SCENARIOS / "tripod_tilt10.yaml").with_duration(TRIPOD_S)
    sc = sc.with_overrides(initial={"first_foot_clearance_m": CLEARANCE_M})
    supervisor = sc.lander.supervisor.model_copy(update={"arm_fresh_ticks": ARM_FRESH_TICKS})
    sc = dataclasses.replace(sc, lander=sc.lander.model_copy(update={"supervisor": supervisor}))
    return sc, simulate_tripod(dbc_quantized(sc)).summary


def check_tripod_landing(summary: dict, node: dict, ref: dict) -> None:
    """Real time against lockstep: a command reaches the plant a tick or more after the state it
    answers (more when a loop misses its deadline: a held command, up to the stale budget). In 24
    runs here (2026-12-16) the feet touched down at lockstep's ticks to 1 ms (0.236 s; legs 1 and 2
    at 1.110-1.111 s), the final body height was within 0.5 mm and the final tilt within 0.07 deg
    of lockstep's, the contact forces within 4 % and the peak torques within 10 % (legs 1 and 2's
    hip once 449 N m against 498: a peak is the tick a foot strikes). Held here to 10 ms, 2 mm,
    0.2 deg, 10 % and 20 %. No leg faults, the lander was active before the first touchdown, and
    every leg's law acted."""
    assert summary["first_leg_down"] == ref["first_leg_down"] == 0
    assert summary["foot_touchdown_time_s"] == pytest.approx(ref["foot_touchdown_time_s"], abs=0.01)
    assert summary["peak_normal_force_n"] == pytest.approx(ref["peak_normal_force_n"], rel=0.1)
    for key in ("peak_tau_knee_nm", "peak_tau_hip_nm"):
        assert summary[key] == pytest.approx(ref[key], rel=0.2), key
    assert summary["final_body_height_m"] == pytest.approx(ref["final_body_height_m"], abs=0.002)
    assert summary["max_foot_lift_m"] == pytest.approx(ref["max_foot_lift_m"], abs=0.002)
    for key in ("max_tilt_deg", "final_tilt_deg"):
        assert summary[key] == pytest.approx(ref[key], abs=0.2), key
    assert min(summary["peak_tau_knee_nm"]) > 100.0
    assert summary["first_fault"] == "NONE"
    assert node["final_state"] == "ACTIVE" and [leg["final_state"] for leg in node["legs"]] == ["ACTIVE"] * 3
    assert summary["activation_time_s"] < summary["touchdown_time_s"]  # as the plant heard it (10 Hz)
    assert node["ended_by"] == "end_of_run"  # the node ran until the plant's end


def fly_tripod_in_real_time(tmp_path, bus_args: list[str], sc=None, arm_fresh: int = ARM_FRESH_TICKS
                            ) -> tuple[dict, dict]:
    """The node and the plant as two processes in real time (each with its own interpreter), on the
    buses bus_args names. Returns (the plant's summary, the node's --stats)."""
    from harness import LineReader, cli, scenario_file

    sc = sc or tripod_reference()[0]
    root = pathlib.Path(__file__).resolve().parents[2]
    stats = tmp_path / "node.json"
    node = LineReader(cli("node", "--arm", *bus_args, "--stale-budget", "10", "--watchdog", "0.5",
                          "--arm-fresh", str(arm_fresh),
                          "--lander", str(sc.path.parent / sc.scenario.lander), "--gains",
                          str(sc.path.parent / sc.scenario.gains), "--stats", str(stats), "--allow-fault"), root)
    plant = None
    try:
        node.wait_for("node: ready")
        scenario = scenario_file(sc, tmp_path)
        plant = LineReader(cli("plant", str(scenario), *bus_args, "--stale-budget", "10", "--output",
                               str(tmp_path / "plant")), root)
        assert plant.finish(120) == 0, "\n".join(plant.lines)
        assert node.finish(30) == 0, "\n".join(node.lines)  # the plant's EndOfRun ended it
    finally:
        for p in (node, plant):
            if p is not None and p.proc.poll() is None:
                p.proc.kill()
    print("\n".join(node.lines + plant.lines))
    return json.loads((tmp_path / "plant" / "plant.json").read_text())["summary"], json.loads(stats.read_text())


# A real-time run whose node missed more deadlines than this share of its ticks was disturbed by the
# machine (2 shared cores: a CI run once missed 688 of 3195 with SCHED_FIFO granted), not flown in
# real time: it is flown again, at most three runs in all, and the last is judged whatever it is.
DISTURBED_MISS_SHARE = 0.05


def undisturbed(fly, misses_of, attempts: int = 3):
    """fly() again while its run missed more than DISTURBED_MISS_SHARE of its deadlines, at most
    ``attempts`` runs in all; the last run's result. Each disturbed run is printed, not hidden."""
    for attempt in range(1, attempts + 1):
        result = fly(attempt)
        misses, ticks = misses_of(result)
        if misses <= DISTURBED_MISS_SHARE * ticks or attempt == attempts:
            return result
        print(f"run {attempt} disturbed by the machine: {misses} of {ticks} deadlines missed; flown again")


@pytest.mark.realtime
def test_realtime_tilted_tripod_lands_over_udp_multicast_as_two_processes(tmp_path):
    from lander_rt.bus import free_udp_base_port

    groups = "239.74.163.22,239.74.163.23,239.74.163.24"

    def fly(attempt):
        (tmp_path / f"run{attempt}").mkdir()
        return fly_tripod_in_real_time(tmp_path / f"run{attempt}",
                                       ["--interface", "udp_multicast", "--channels", groups,
                                        "--bus-option", f"port={free_udp_base_port(3)}"])

    summary, node = undisturbed(fly, lambda r: (r[1]["timing"]["misses"], r[1]["timing"]["ticks"]))
    check_tripod_landing(summary, node, tripod_reference()[1])


@pytest.mark.vcan
@pytest.mark.native_realtime
def test_realtime_tilted_tripod_lands_on_native_vcan0_to_vcan2(tmp_path):
    summary, node = fly_tripod_in_real_time(tmp_path, ["--channels", "vcan0,vcan1,vcan2"])
    check_tripod_landing(summary, node, tripod_reference()[1])


@pytest.mark.realtime
def test_a_tripod_arms_within_its_ticks_under_load(tmp_path):
    """Issue 21: arming over three buses in real time, under the load of a second test suite on this
    2-core machine, the default arm_fresh_ticks (10) and the shipped release (24 ms of air): it takes
    effect exactly arm_fresh_ticks - 1 ticks after the node first has every input, before touchdown."""
    import subprocess
    import sys
    import time

    from lander_rt.bus import free_udp_base_port

    root = pathlib.Path(__file__).resolve().parents[2]
    load = subprocess.Popen([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/unit",
                             "-k", "not realtime"], cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(3.0)  # the second suite past its collection, running tests
        sc = load_tripod_scenario(SCENARIOS / "tripod_tilt10.yaml").with_duration(0.5)
        groups = "239.74.163.25,239.74.163.26,239.74.163.27"
        summary, node = fly_tripod_in_real_time(tmp_path, ["--interface", "udp_multicast", "--channels", groups,
                                                           "--bus-option", f"port={free_udp_base_port(3)}"],
                                                sc=sc, arm_fresh=10)
    finally:
        load.kill()
        load.wait()
    assert node["activation_tick"] - node["inputs_tick"] == 9  # arm_fresh_ticks - 1: bounded, in ticks
    # The plant released at its tick 0, whose frames gave the node every input: active some 10 ms later,
    # before the first foot's touchdown at 24 ms (the plant hears it only at ControllerStatus's 10 Hz).
    assert (node["activation_tick"] - node["inputs_tick"] + 1) * 1e-3 < summary["touchdown_time_s"] < 0.05
    assert node["final_state"] == "ACTIVE"
