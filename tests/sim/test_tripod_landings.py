"""Tripod landings (firmware_sim/csrc/lrt_tripod_sim.c, firmware_sim/tripod/landing.py): every
scenario's verdict, the mirror symmetry, both fault policies, the single leg recovered, and what
`lander-rt simulate` writes for a tripod."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from firmware_sim.studies.landing_table import read_table
from firmware_sim.tripod.landing import LEG_COLUMNS, TripodRun, simulate_tripod
from firmware_sim.tripod.scenario import load_tripod_scenario
from lander_rt.loop import PERIOD_S

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"

# Each scenario's verdict (docs/tripod.md, "Landings", says why each is what it is).
VERDICTS = {
    "tripod_case_a": "soft",
    "tripod_short_drop_case_a": "soft",  # the tripod robustness study's base: level, the short drop
    "tripod_tilt5": "soft",
    "tripod_tilt10": "soft",
    "tripod_tilt20": "soft",
    "tripod_tilt5_gap": "bounce",        # still sliding at the end: the two first feet's impulse
    "tripod_tilt10_gap": "bounce",
    "tripod_tilt20_gap": "bounce",
    "tripod_sideways005": "bounce",      # a foot lifts more than 50 mm
    "tripod_sideways01": "bounce",
    "tripod_slope10": "bounce",          # still sliding down the slope: mu g is 0.5 mm/s^2
    "tripod_slope20": "bounce",
    "tripod_rock_leg0": "soft",
    "tripod_soft_ground_leg0": "tip_over",  # the soft patch throws leg 0 up: the lander turns over
    "tripod_leg_fault": "bounce",
    "tripod_tip_over": "tip_over",
}

_cache: dict = {}


def tripod(name: str, policy: str | None = None):
    key = (name, policy)
    if key not in _cache:
        _cache[key] = simulate_tripod(load_tripod_scenario(SCENARIOS / f"{name}.yaml"), policy=policy)
    return _cache[key]


def test_every_tripod_scenario_is_pinned():
    assert sorted(p.stem for p in SCENARIOS.glob("tripod_*.yaml")) == sorted(VERDICTS)


@pytest.mark.parametrize("name", sorted(VERDICTS))
def test_each_tripod_scenario_has_its_verdict(name):
    s = tripod(name).summary
    assert s["verdict"] == VERDICTS[name], (s["verdict"], s["not_soft_because"])
    assert s["diverged_at_s"] != s["diverged_at_s"]  # NaN: no scenario diverges
    if s["verdict"] == "soft":
        assert s["not_soft_because"] == [] and all(s["final_feet_down"])
    else:
        assert s["not_soft_because"], "a landing that is not soft says why"


def test_the_tip_over_scenario_turns_over():
    s = tripod("tripod_tip_over").summary
    assert s["tip_over_rule"] == "tilt" and s["max_tilt_deg"] > 60.0
    assert s["final_tilt_deg"] > 90.0, "it ends upside down"


@pytest.mark.parametrize("name", ["tripod_tilt10", "tripod_tilt10_gap", "tripod_sideways01"])
def test_a_mirror_symmetric_landing_gives_legs_1_and_2_mirrored_trajectories(name):
    """Tilting about z and moving along x keep the plane z = 0 a mirror: leg 1 is leg 2's image."""
    s = tripod(name).series
    mirrored = {"foot_z_m": -1.0, "f_out_of_plane_n": -1.0}
    for column, _ in LEG_COLUMNS:
        a, b = s[f"leg1_{column}"].astype(float), s[f"leg2_{column}"].astype(float)
        scale = max(1.0, float(np.abs(a).max()))
        assert np.abs(a - mirrored.get(column, 1.0) * b).max() <= 1e-9 * scale, column
    assert np.abs(s["body_z_m"]).max() < 1e-9


def test_tripod_case_a_is_the_single_leg_case_a(landing):
    """Level, each leg carrying a third: the body falls, lands and settles as the single leg's does."""
    single, three = landing("case_a"), tripod("tripod_case_a")
    assert len(single.series["t_s"]) == len(three.series["t_s"])
    y = single.series["y_b_m"]
    assert np.abs(three.series["body_y_m"] - y).max() <= 1e-9 * np.abs(y).max()
    for i in range(3):
        for joint in ("hip", "knee"):
            ref = single.series[f"tau_{joint}_nm"]
            assert np.abs(three.series[f"leg{i}_tau_{joint}_nm"] - ref).max() <= 1e-9 * np.abs(ref).max()
        assert np.abs(three.series[f"leg{i}_f_normal_n"] - single.series["f_normal_n"]).max() <= 1e-9 * 1e3
    assert three.summary["verdict"] == single.summary["verdict"] == "soft"
    # The single leg settles on its body's |dy_b|, the tripod on the whole CoM's |v| and |omega|.
    assert three.summary["settle_time_s"] == pytest.approx(single.summary["settle_time_s"], abs=0.01)


def _fault_tick(sc) -> int:
    return sc.scenario.legs[0].sensors["foot_force"]["silent_from_s"] / PERIOD_S


@pytest.mark.parametrize("policy", ["isolate", "all"])
def test_a_leg_fault_zeroes_what_its_policy_says_from_the_stale_budget_on(policy):
    """Leg 0's force sensor silent from tick s: its input is stale from s + stale_budget, the tick
    its leg faults; isolate zeroes that leg's torque from then on and the others keep theirs; all
    zeroes every leg's."""
    lnd = tripod("tripod_leg_fault", policy)
    sc, s = lnd.scenario, lnd.series
    fault = round(_fault_tick(sc)) + sc.lander.supervisor.stale_budget_ticks
    assert s["leg0_lifecycle"][fault - 1] == 1 and s["leg0_lifecycle"][fault] == 2, "leg 0 faults at s + budget"
    assert s["leg0_fault"][fault] == 1  # STALE_INPUT
    torque = {i: np.abs(np.column_stack([s[f"leg{i}_tau_hip_nm"], s[f"leg{i}_tau_knee_nm"]])) for i in range(3)}
    assert torque[0][fault - 1].max() > 0.0
    assert (torque[0][fault:] == 0.0).all()
    if policy == "isolate":
        assert (s["lifecycle"][fault:] == 3).all(), "DEGRADED"
        for i in (1, 2):
            assert (torque[i][fault:].max(axis=1) > 0.0).mean() > 0.5, f"leg {i} goes on commanding"
    else:
        assert (s["lifecycle"][fault:] == 2).all(), "FAULT"
        for i in (1, 2):
            assert torque[i][fault - 1].max() > 0.0 and (torque[i][fault:] == 0.0).all()
    assert lnd.summary["first_fault_leg"] == 0 and lnd.summary["first_fault_time_s"] == pytest.approx(fault * PERIOD_S)


def test_all_is_the_default_because_isolate_turns_the_lander_over():
    """docs/supervisor.md, "Three legs": with leg 0 limp, isolate's two working legs keep pushing the
    body toward their pose while it falls onto the limp leg's side: it strikes the ground tilted,
    spins and turns over. Under all the three limp legs fold onto their stops together and the body
    settles onto the ground level, strikes harder, rebounds less, and stays upright."""
    default = load_tripod_scenario(SCENARIOS / "tripod_leg_fault.yaml").lander.tripod_lifecycle.leg_fault_policy
    assert default == "all"
    isolate, every = tripod("tripod_leg_fault", "isolate").summary, tripod("tripod_leg_fault", "all").summary
    assert isolate["verdict"] == "tip_over" and every["verdict"] == "bounce"
    assert every["max_tilt_deg"] < 30.0 < 90.0 < isolate["max_tilt_deg"]
    assert every["max_com_rise_m"] < isolate["max_com_rise_m"] / 2
    assert every["peak_body_ground_force_n"] > isolate["peak_body_ground_force_n"]  # the price: a harder strike


def test_an_envelope_run_stops_early_with_the_full_runs_verdict():
    from firmware_sim.tripod.landing import TripodEarlyVerdict

    for name in ("tripod_tilt10", "tripod_tip_over"):
        sc = load_tripod_scenario(SCENARIOS / f"{name}.yaml")
        run = TripodRun(sc, TripodEarlyVerdict(settle_hold_s=2.0))
        run.run(run.n_ticks)
        assert run.ticks < run.n_ticks and run.stop in ("settled", "tip_over")
        assert run.summary()["verdict"] == tripod(name).summary["verdict"]


def _cli(capsys, *args) -> tuple[int, str, str]:
    from lander_rt import cli

    code = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_simulate_flies_a_tripod_and_writes_its_figures_and_animation(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "run"
    short = tmp_path / "tripod_tilt10.yaml"  # 0.1 s: a few dozen frames (every frame costs ~0.1 s of matplotlib)
    short.write_text((SCENARIOS / "tripod_tilt10.yaml").read_text().replace("duration_s: 60.0", "duration_s: 0.1")
                     .replace("../", f"{SCENARIOS.parent}/"))
    code, stdout, stderr = _cli(capsys, "simulate", short, "-o", out, "--animate", "--no-progress")
    assert code == 0, stderr
    assert "verdict             BOUNCE" in stdout and "not soft because" in stdout  # 0.1 s: not yet settled
    summary = json.loads((out / "summary.json").read_text())  # strict JSON: no NaN
    assert summary["verdict"] == "bounce" and summary["kind"] == "tripod"
    for name in ("tripod_body.png", "tripod_feet.png", "tripod_torques.png", "tripod_still.png"):
        assert Image.open(out / name).size[0] > 300
    gif = Image.open(out / "tripod.gif")
    assert gif.format == "GIF" and gif.n_frames == 100  # a 0.1 s run: a frame for each of its 100 ticks
    header = (out / "series.csv").open().readline().strip().split(",")
    assert header[:2] == ["t_s", "body_x_m"] and "leg2_tau_knee_nm" in header and "rate_z_radps" in header


def test_tripod_only_options_on_a_single_leg_scenario_are_one_line(tmp_path, capsys):
    code, _, stderr = _cli(capsys, "simulate", SCENARIOS / "short_drop_case_a.yaml", "--animate", "-o", tmp_path / "x")
    assert code == 2 and "--animate needs a tripod scenario" in stderr and len(stderr.strip().splitlines()) == 1


def test_a_bad_tripod_scenario_key_is_named(tmp_path, capsys):
    text = (SCENARIOS / "tripod_tilt10.yaml").read_text().replace("tilt_deg: 10", "tilt_deg: 120")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("../", f"{SCENARIOS.parent}/"))
    code, _, stderr = _cli(capsys, "simulate", bad, "-o", tmp_path / "x", "--no-figures")
    assert code == 2 and "initial.tilt_deg" in stderr and "120" in stderr


def test_an_animation_has_at_most_300_frames_evenly_spaced_from_before_touchdown():
    from firmware_sim.tripod.figures import MAX_FRAMES, _frames, slow_motion_factor

    lnd = tripod("tripod_tilt10")
    frames = _frames(lnd)
    t = lnd.series["t_s"][frames]
    assert len(frames) == MAX_FRAMES == 300
    assert t[0] == 0.0 and t[-1] == lnd.series["t_s"][-1]  # touchdown at 0.024 s: from the start
    assert np.ptp(np.diff(t)) <= 2 * PERIOD_S
    assert slow_motion_factor(lnd, frames) == pytest.approx(0.1 / np.diff(t).mean())


def _small_envelope(tmp_path, x="tilt_deg", xs=(0.0, 35.0), ys=(-0.3, -0.7)):
    text = (f"tripod_scenario: {SCENARIOS}/tripod_tilt10.yaml\n"
            f"x: {{key: {x}, values: {list(xs)}}}\ny: {{key: descent_velocity_mps, values: {list(ys)}}}\n"
            "after_touchdown_s: 30.0\n")
    path = tmp_path / "envelope.yaml"
    path.write_text(text)
    return path


def test_an_envelope_maps_each_points_verdict_as_its_own_landing_and_resumes(tmp_path, capsys):
    from firmware_sim.studies import envelope as ts

    path = _small_envelope(tmp_path)
    code, _, stderr = _cli(capsys, "sweep", path, "-o", tmp_path / "out", "--no-progress", "--workers", "2")
    assert code == 0, stderr
    rows = read_table(tmp_path / "out" / "landings.csv")
    assert [(r["x"], r["y"]) for r in rows] == [(0.0, -0.3), (35.0, -0.3), (0.0, -0.7), (35.0, -0.7)]
    env = ts.load_envelope(path)
    for r in rows:  # the table's verdict is the full landing's (early verdicts are certain)
        sc = ts.point_scenario(env, r["x"], r["y"])
        full = simulate_tripod(sc).summary
        assert r["verdict"] == full["verdict"], (r, full["not_soft_because"])
        assert full["descent_velocity_mps"] == pytest.approx(r["y"], abs=2e-6)  # reached at touchdown
    assert {r["verdict"] for r in rows} >= {"soft", "tip_over"}
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["soft_y_by_x"]["0"] == [-0.3] and (tmp_path / "out" / "envelope.png").stat().st_size > 10_000
    first = (tmp_path / "out" / "landings.csv").read_text()
    code, stdout, stderr = _cli(capsys, "sweep", path, "-o", tmp_path / "out", "--no-progress")
    assert code == 0 and "4 landings reused" in stdout + stderr and "0 flown" in stdout + stderr
    assert (tmp_path / "out" / "landings.csv").read_text() == first


def test_an_envelope_on_a_dask_cluster_gives_the_same_table(tmp_path):
    from distributed import LocalCluster

    from firmware_sim.studies import envelope as ts

    env = ts.load_envelope(_small_envelope(tmp_path, "sideways_velocity_mps", (0.0, 0.1), (-0.4,)))
    ts.run_envelope(env, tmp_path / "local", workers=1, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        ts.run_envelope(env, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    assert (tmp_path / "dask" / "landings.csv").read_text() == (tmp_path / "local" / "landings.csv").read_text()


def test_envelope_file_errors_are_one_line(tmp_path, capsys):
    path = _small_envelope(tmp_path, xs=(0.0, 95.0))
    code, _, stderr = _cli(capsys, "sweep", path, "-o", tmp_path / "out", "--no-progress")
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and "tilt_deg" in stderr and "95" in stderr and "Traceback" not in stderr


def test_a_tripod_scenario_given_to_a_single_legs_command_is_one_line(capsys):
    # (the plant flies both: tests/hil/test_tripod_hil.py checks that it asks a tripod for --channels)
    code, _, stderr = _cli(capsys, "check", "scenario", SCENARIOS / "tripod_tilt10.yaml")
    assert code == 2 and len(stderr.strip().splitlines()) == 1, stderr
    assert "a tripod scenario" in stderr and "check tripod-scenario" in stderr
    code, stdout, stderr = _cli(capsys, "check", "tripod-scenario", SCENARIOS / "tripod_tilt10.yaml")
    assert code == 0 and "ok" in stdout + stderr


def test_a_release_tilted_beyond_the_tip_angle_is_judged_from_touchdown_alike_early_or_not(tmp_path):
    from firmware_sim.tripod.landing import TripodEarlyVerdict

    text = (SCENARIOS / "tripod_tip_over.yaml").read_text().replace("tilt_deg: 50", "tilt_deg: 65")
    path = tmp_path / "tilt65.yaml"
    path.write_text(text.replace("../", f"{SCENARIOS.parent}/"))
    sc = load_tripod_scenario(path)
    full = simulate_tripod(sc).summary
    run = TripodRun(sc, TripodEarlyVerdict(settle_hold_s=2.0))
    run.run(run.n_ticks)
    assert full["verdict"] == run.summary()["verdict"] == "tip_over"
    assert full["tip_over_time_s"] >= full["touchdown_time_s"]


def test_envelope_files_that_cannot_be_flown_are_refused_in_one_line(tmp_path, capsys):
    both = _small_envelope(tmp_path)
    both.write_text(both.read_text().replace("values: [0.0, 35.0]", "values: [0.0, 35.0], start: 1.0"))
    code, _, stderr = _cli(capsys, "sweep", both, "-o", tmp_path / "a", "--no-progress")
    assert code == 2 and "not both" in stderr and len(stderr.strip().splitlines()) == 1
    height = tmp_path / "height.yaml"
    height.write_text(f"tripod_scenario: {SCENARIOS}/tripod_case_a.yaml\nx: {{key: tilt_deg, values: [0.0]}}\n"
                      "y: {key: descent_velocity_mps, values: [-0.4]}\n")
    code, _, stderr = _cli(capsys, "sweep", height, "-o", tmp_path / "b", "--no-progress")
    assert code == 2 and "first_foot_clearance_m" in stderr and len(stderr.strip().splitlines()) == 1


def test_a_log_too_small_for_the_ticks_asked_is_refused_before_c_writes_it():
    from firmware_sim.tripod.landing import N_COLUMNS

    run = TripodRun(load_tripod_scenario(SCENARIOS / "tripod_tilt10.yaml"))
    with pytest.raises(ValueError, match=f"at least 10 x {N_COLUMNS}"):
        run.run(10, np.zeros((5, N_COLUMNS)))
    with pytest.raises(ValueError):
        run.run(10, np.zeros((10, N_COLUMNS), dtype=np.float32))
    assert run.ticks == 0


def test_duration_and_policy_options_and_the_folder_they_default_to(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = _cli(capsys, "simulate", SCENARIOS / "tripod_leg_fault.yaml", "--duration-s", "0.5",
                                "--leg-fault-policy", "isolate", "--no-figures", "--no-progress")
    assert code == 0, stderr
    summary = json.loads((tmp_path / "out" / "tripod_leg_fault_isolate" / "summary.json").read_text())
    assert summary["leg_fault_policy"] == "isolate" and summary["duration_s"] == 0.5
    assert "end (not at rest)" in stdout  # 0.5 s: not settled, and said so
    code, _, stderr = _cli(capsys, "simulate", SCENARIOS / "short_drop_case_a.yaml", "--duration-s", "0.2",
                           "--no-figures", "--no-progress")
    assert code == 0 and json.loads((tmp_path / "out" / "short_drop_case_a" / "summary.json").read_text())[
        "duration_s"] == 0.2


def test_a_release_given_two_ways_and_a_gain_sweep_checked_as_an_envelope_are_one_line(tmp_path, capsys):
    text = (SCENARIOS / "tripod_tilt10.yaml").read_text().replace(
        "first_foot_clearance_m: 0.01", "first_foot_clearance_m: 0.01\n  body_height_m: 2.0")
    both = tmp_path / "both.yaml"
    both.write_text(text.replace("../", f"{SCENARIOS.parent}/"))
    code, _, stderr = _cli(capsys, "check", "tripod-scenario", both)
    assert code == 2 and "not both" in stderr and len(stderr.strip().splitlines()) == 1
    code, _, stderr = _cli(capsys, "check", "envelope", SCENARIOS.parent / "sweeps" / "figure2_map.yaml")
    assert code == 2 and "a gain sweep" in stderr and len(stderr.strip().splitlines()) == 1


def _table_rows():
    """docs/tripod.md "Every scenario's verdict": (scenario, policy, cells) per row."""
    import re

    text = (pathlib.Path(__file__).resolve().parents[2] / "docs" / "tripod.md").read_text()
    section = text[text.index("### Every scenario's verdict"):]
    rows = []
    for line in section.splitlines():
        m = re.match(r"\| `(tripod_\w+)`([^|]*)\|(.*)\|\s*$", line)
        if m:
            policy = re.search(r"`(all|isolate)`", m.group(2))
            rows.append((m.group(1), policy.group(1) if policy else None, [c.strip() for c in m.group(3).split("|")]))
        elif rows and not line.startswith("|"):
            break
    return rows


def _shown(cell: str, value: float) -> bool:
    """Whether a printed number is the value at its printed precision ("-": not a number)."""
    if cell == "-":
        return value != value
    decimals = len(cell.split(".")[1]) if "." in cell else 0
    return abs(float(cell) - value) <= 0.5 * 10.0 ** -decimals + 1e-12


def test_the_docs_table_of_every_scenario_is_what_the_scenarios_fly():
    """Issue 22: the table in docs/tripod.md is checked against the landings this module flies, at the
    precision it prints, so it cannot go stale silently."""
    rows = _table_rows()
    assert {name for name, _, _ in rows} == set(VERDICTS) - {"tripod_short_drop_case_a"}
    for name, policy, cells in rows:
        s = tripod(name, policy).summary
        verdict, rise, lift, tilt, slip, torques, settled = cells[:7]
        assert verdict.strip("*") == s["verdict"], name
        assert _shown(rise, 1e3 * s["max_com_rise_m"]) and _shown(lift, 1e3 * max(s["max_foot_lift_m"])), name
        tilt_max, tilt_end = tilt.split(" / ")
        assert _shown(tilt_max, s["max_tilt_deg"]) and _shown(tilt_end, s["final_tilt_deg"]), name
        assert _shown(slip, max(s["max_slip_m"])), name
        hip, knee = torques.split(" / ")
        assert _shown(hip, max(s["peak_tau_hip_nm"])) and _shown(knee, max(s["peak_tau_knee_nm"])), name
        assert _shown(settled, s["settle_time_s"]), name
