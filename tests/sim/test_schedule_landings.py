"""Scheduled gains in the lockstep loop (firmware_sim/csrc/lrt_sim.c with lrt_schedule_step).

- the torque each tick equals the law with the selected band's gains, not merely a band selected;
- the band is the estimate's at release, frozen at the first contact and latched: requests after
  touchdown are refused and counted, the band never changes in contact;
- an estimate off by -20 % selects the slower band, and the torque follows that band's law;
- a schedule whose every band is Case A flies bit for bit as the fixed Case A set;
- ``lander-rt compare-schedule`` writes its table and figure, and ``robustness`` takes a schedule.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest
import yaml

from firmware_sim.leg.landing import allocate_log
from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import LockstepRun, simulate
from lander_rt import cli
from lander_rt.core import Controller, Lifecycle

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
GAINS = {"optimised": CONFIGS / "gains" / "optimised_case_a.yaml", "case_a": CONFIGS / "gains" / "case_a.yaml",
         "case_b": CONFIGS / "gains" / "case_b.yaml"}


def schedule_file(tmp: pathlib.Path, bands=("optimised", "case_a", "case_b")) -> pathlib.Path:
    data = yaml.safe_load((CONFIGS / "schedules" / "case_a_bands.yaml").read_text())
    for band, name in zip(data["bands"], bands):
        band["gains"] = str(GAINS[name])
    path = tmp / f"schedule-{'-'.join(bands)}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def scheduled(tmp: pathlib.Path, error: float = 0.0, bands=("optimised", "case_a", "case_b"), duration_s=8.0,
              base: str = "short_drop_case_a.yaml", load=load_scenario):
    """A base scenario (a single leg's, or with load a tripod's) flying a schedule of these bands."""
    data = yaml.safe_load((CONFIGS / "scenarios" / base).read_text())
    for key in ("lander", "gains", "ground", "tripod"):
        if key in data:
            data[key] = str((CONFIGS / "scenarios" / data[key]).resolve())
    data.update(schedule=str(schedule_file(tmp, bands)), navigation={"error_fraction": error, "delay_ticks": 0},
                duration_s=duration_s)
    path = tmp / f"{pathlib.Path(base).stem}-{error}-{'-'.join(bands)}.yaml"
    path.write_text(yaml.safe_dump(data))
    return load(path)


def fly_tick_by_tick(sc):
    run = LockstepRun(sc)
    log = allocate_log(sc)
    bands = np.empty(run.n_ticks, int)
    for k in range(run.n_ticks):
        run.run(1, log[k:k + 1])
        bands[k] = run.gain_band
    return run, log, bands


def assert_torque_is_the_bands_law(sc, log, bands):
    laws = [Controller(sc.lander, g) for g in sc.schedule.gains]
    active = np.flatnonzero(log[:, 15] == Lifecycle.ACTIVE)
    assert len(active) > 0.9 * len(log)
    for k in active:
        q1, q2, dq1, dq2, f_imp, f_f = log[k, [3, 4, 5, 6, 9, 10]]
        r = laws[bands[k]].torque(q1, q2, dq1, dq2, f_imp, f_f)
        assert (r.tau_hip, r.tau_knee) == (log[k, 11], log[k, 12]), k
        other = laws[(bands[k] + 1) % 3].torque(q1, q2, dq1, dq2, f_imp, f_f)
        if abs(f_imp) > 1.0:  # in contact the bands' laws differ: the check can tell them apart
            assert (other.tau_hip, other.tau_knee) != (log[k, 11], log[k, 12])


def test_the_torque_is_the_selected_bands_law_and_the_band_latches_at_touchdown(tmp_path):
    sc = scheduled(tmp_path)
    run, log, bands = fly_tick_by_tick(sc)
    touchdown = int(np.argmax(log[:, 9] > sc.schedule.config.touchdown_force_n))
    assert touchdown > 0 and set(bands[:touchdown]) == {1}      # -0.42 m/s at release: the medium band
    assert set(bands[touchdown:]) == {1}                          # frozen from the first contact on
    s = run.schedule_summary()
    assert s["latched_band"] == 1 and s["latched_time_s"] == pytest.approx(log[touchdown + 2, 0])
    assert s["refused"] >= 1 and s["switches"] == 0            # later estimates (near 0 m/s) refused
    assert_torque_is_the_bands_law(sc, log, bands)


def test_an_estimate_off_by_minus_20_percent_selects_the_slower_band_and_its_law(tmp_path):
    sc = scheduled(tmp_path, error=-0.2)                          # reads -0.34 m/s: the slow band
    run, log, bands = fly_tick_by_tick(sc)
    assert set(bands) == {2} and run.schedule_summary()["latched_band"] == 2
    assert_torque_is_the_bands_law(sc, log, bands)


def test_a_schedule_of_case_a_everywhere_flies_as_the_fixed_case_a_set(tmp_path):
    sc = scheduled(tmp_path, bands=("case_a", "case_a", "case_a"), duration_s=20.0)
    fixed = sc.with_overrides(schedule=None)
    fixed = type(fixed)(fixed.path, fixed.scenario, fixed.lander, fixed.gains, fixed.ground, None)
    a, b = simulate(sc), simulate(fixed)
    for key in a.series:
        assert np.array_equal(a.series[key], b.series[key]), key
    assert a.summary["verdict"] == b.summary["verdict"] and "schedule" in a.summary and "schedule" not in b.summary


def test_compare_schedule_writes_its_table_and_figure_and_reuses_its_landings(tmp_path, capsys):
    data = yaml.safe_load((CONFIGS / "schedules" / "compare_case_a.yaml").read_text())
    data["scenario"] = str(CONFIGS / "scenarios" / "short_drop_case_a.yaml")
    data["fixed"] = {"case_a": str(GAINS["case_a"])}
    data["schedule"] = str(schedule_file(tmp_path))
    data["descent_velocities"] = [-1.2, -0.6, -0.42, -0.3]
    data["error_fractions"] = [0.0, -0.2]
    path = tmp_path / "compare.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    assert cli.main(["compare-schedule", str(path), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    said = capsys.readouterr().out
    assert "| case_a |" in said and "| schedule, estimate -20% |" in said
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["variants"]) == {"case_a", "schedule, exact estimate", "schedule, estimate -20%"}
    assert all(v["landings"] == 4 for v in summary["variants"].values())
    assert (out / "compare.png").stat().st_size > 10_000 and (out / "compare.md").exists()
    rows = list(csv_rows(out / "landings.csv"))
    exact = {float(r["descent_velocity_mps"]): int(float(r["gain_band"])) for r in rows
             if r["candidate"] == "schedule" and float(r["error_fraction"]) == 0.0}
    assert exact == {-1.2: 0, -0.6: 1, -0.42: 1, -0.3: 2}
    assert cli.main(["compare-schedule", str(path), "-o", str(out), "--no-progress"]) == 0
    assert "12 landings reused" in capsys.readouterr().out


def csv_rows(path):
    import csv

    with open(path) as f:
        yield from csv.DictReader(f)


def test_robustness_takes_a_schedule_as_a_candidate(tmp_path):
    from firmware_sim.studies import robustness as rb

    study = yaml.safe_load((CONFIGS / "robustness" / "case_a.yaml").read_text())
    study["scenario"] = str(CONFIGS / "scenarios" / "short_drop_case_a.yaml")
    study["candidates"] = {"case_a": str(GAINS["case_a"]), "scheduled": str(schedule_file(tmp_path))}
    study["samples"] = 16
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study))
    loaded = rb.load_study(path)
    rows = rb.run_study(loaded, tmp_path / "out", workers=2, progress=False)
    sched = [r for r in rows if r["candidate"] == "scheduled"]
    assert len(sched) == 16 and all(r["gain_band"] in (0.0, 1.0, 2.0) for r in sched)
    for r in sched:  # the band latched is the one its estimate (velocity x (1 + error)) at release selects
        v_est = -np.sqrt(r["descent_velocity_mps"] ** 2 - 2 * r["gravity_mps2"] * 0.01) * (1 + r["navigation_error_fraction"])
        assert r["gain_band"] == loaded.candidates["scheduled"].band_of(v_est)
        assert r["k_fy_npm"] == getattr(loaded.candidates["scheduled"].gains[int(r["gain_band"])], "k_fy_npm")
    assert all(np.isnan(r["gain_band"]) for r in rows if r["candidate"] == "case_a")


def test_the_in_process_estimate_has_the_nav_frames_resolution():
    from firmware_sim.leg.simulate import NAVIGATION_PERIOD_TICKS, NAVIGATION_RESOLUTION_MPS
    from lander_rt.protocol.codec import default_protocol

    nav = default_protocol()["NavEstimate"]
    assert nav.signals[1].name == "DescentVelocity" and nav.signals[1].resolution == NAVIGATION_RESOLUTION_MPS
    assert nav.cycle_time_ms == NAVIGATION_PERIOD_TICKS  # 10 Hz at 1 kHz ticks


def test_a_scheduled_landings_summary_says_its_band_and_that_the_gains_file_does_not_fly(tmp_path):
    from firmware_sim.leg.landing import Landing
    from firmware_sim.cli.report import summary_text

    sc = scheduled(tmp_path, error=-0.2, duration_s=1.0)
    landing = simulate(sc)
    text = summary_text(landing)
    assert "gain schedule" in text and "band 2 latched at" in text
    assert "unused" in landing.summary["gains"] and isinstance(landing, Landing)


@pytest.mark.parametrize("change, words", [
    ({"navigation": {"error_fraction": 0.1}}, ["navigation", "schedule"]),
])
def test_navigation_without_a_schedule_is_refused(tmp_path, capsys, change, words):
    data = yaml.safe_load((CONFIGS / "scenarios" / "short_drop_case_a.yaml").read_text())
    for key in ("lander", "gains", "ground"):
        data[key] = str((CONFIGS / "scenarios" / data[key]).resolve())
    data.update(change)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["check", "scenario", str(path)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert all(w in err for w in words) and "Traceback" not in err, err


def test_an_error_fraction_the_navigation_cannot_take_is_refused_at_check(tmp_path, capsys):
    data = yaml.safe_load((CONFIGS / "schedules" / "compare_case_a.yaml").read_text())
    data["scenario"] = str(CONFIGS / "scenarios" / "short_drop_case_a.yaml")
    data["fixed"] = {"case_a": str(GAINS["case_a"])}
    data["schedule"] = str(CONFIGS / "schedules" / "case_a_bands.yaml")
    data["error_fractions"] = [0.0, 20.0]
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["check", "compare-schedule", str(path)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert "error_fractions[1]" in err and "20" in err and "Traceback" not in err, err


def test_a_scenario_written_from_its_own_dump_loads_again(tmp_path):
    """What the HIL harness and users' scripts do: every key written, navigation at its defaults."""
    sc = load_scenario(CONFIGS / "scenarios" / "short_drop_case_a.yaml")
    data = sc.scenario.model_dump()
    for key in ("lander", "gains", "ground"):
        data[key] = str((sc.path.parent / data[key]).resolve())
    path = tmp_path / "dumped.yaml"
    path.write_text(yaml.safe_dump(data))
    assert load_scenario(path).scenario == sc.scenario.model_copy(update={k: data[k] for k in ("lander", "gains", "ground")})


# ---------------------------------------------------------------------- the tripod (lrt_tripod_sim.c)
def scheduled_tripod(tmp: pathlib.Path, error: float = 0.0, bands=("optimised", "case_a", "case_b")):
    from firmware_sim.tripod.scenario import load_tripod_scenario

    return scheduled(tmp, error, bands, 3.0, "tripod_short_drop_case_a.yaml", load_tripod_scenario)


def test_a_tripods_torque_on_every_leg_is_the_lander_wide_bands_law_latched_at_the_first_contact(tmp_path):
    from firmware_sim.tripod.landing import COLUMNS, N_COLUMNS, TripodRun

    sc = scheduled_tripod(tmp_path, error=-0.2)   # -0.42 m/s read as -0.34: the slow band, 2 (the default: 1)
    run = TripodRun(sc)
    log = np.zeros((run.n_ticks, N_COLUMNS))
    bands = np.empty(run.n_ticks, int)
    for k in range(run.n_ticks):
        run.run(1, log[k:k + 1])
        bands[k] = run.gain_band
    col = dict(COLUMNS)
    forces = np.stack([log[:, col[f"leg{i}_f_normal_n"]] for i in range(3)], axis=1)
    contact = int(np.argmax(forces.max(axis=1) > sc.schedule.config.touchdown_force_n))
    assert contact > 0 and set(bands[contact:]) == {2}   # frozen from the first foot's contact on
    s = run.summary()["schedule"]
    assert s["latched_band"] == 2 and s["switches"] == 1
    laws = [Controller(sc.lander, g) for g in sc.schedule.gains]
    checked = told_apart = 0
    for k in np.flatnonzero(log[:, col["lifecycle"]] == Lifecycle.ACTIVE):
        for i in range(3):
            q1, q2, dq1, dq2, f_imp, f_f = (log[k, col[f"leg{i}_{n}"]] for n in (
                "q1_rad", "q2_rad", "dq1_radps", "dq2_radps", "f_normal_n", "f_friction_n"))
            r = laws[bands[k]].torque(q1, q2, dq1, dq2, f_imp, f_f)
            assert (r.tau_hip, r.tau_knee) == (log[k, col[f"leg{i}_tau_hip_nm"]], log[k, col[f"leg{i}_tau_knee_nm"]])
            other = laws[(bands[k] + 1) % 3].torque(q1, q2, dq1, dq2, f_imp, f_f)
            told_apart += (other.tau_hip, other.tau_knee) != (r.tau_hip, r.tau_knee)
            checked += 1
    assert checked > 0.9 * 3 * run.n_ticks and told_apart > 0.5 * checked


def test_a_tripod_schedule_of_case_a_everywhere_flies_as_the_fixed_case_a_set(tmp_path):
    from firmware_sim.tripod.landing import simulate_tripod

    sc = scheduled_tripod(tmp_path, bands=("case_a", "case_a", "case_a"))
    fixed = dataclasses.replace(sc, scenario=sc.scenario.model_copy(update={"schedule": None}), schedule=None)
    a, b = simulate_tripod(sc), simulate_tripod(fixed)
    assert all(np.array_equal(a.series[k], b.series[k]) for k in a.series)
    assert a.summary["schedule"]["latched_band"] == 1 and "schedule" not in b.summary
