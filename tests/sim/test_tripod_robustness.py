"""``lander-rt robustness`` of a tripod study (firmware_sim/studies/tripod_robustness.py, configs/robustness/tripod_case_a.yaml):

- a study landing is the tripod scenario the draw says (the release, the ground under the feet, every
  leg's sensors and limits), and its verdict the one TripodRun gives that scenario without early
  verdicts;
- common random numbers: two candidates with the same gains give the same verdict on every draw;
- the command writes the table (with its tip-over column), figure and summary, and a rerun reuses
  every landing;
- a gain schedule is a candidate: one lander-wide band, latched at the first foot's contact, its gains
  in the row;
- no cap below the one study budget (issue 23): what a study will cost is said before it flies, from
  its first landing's time; more than the budget (with --gains or --samples too) and a settle window
  over 60 s are each one line, and nothing is flown; a file of the other kind is named as such.
"""
from __future__ import annotations

import json
import math
import pathlib
import re

import pytest
import yaml

from firmware_sim.studies import robustness as rb
from firmware_sim.studies import tripod_robustness as trb
from lander_rt import config
from lander_rt import cli

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
STUDY = CONFIGS / "robustness" / "tripod_case_a.yaml"


def write_study(tmp: pathlib.Path, **changes) -> pathlib.Path:
    """configs/robustness/tripod_case_a.yaml with absolute paths and these top-level changes."""
    data = yaml.safe_load(STUDY.read_text())
    data["tripod_scenario"] = str((STUDY.parent / data["tripod_scenario"]).resolve())
    data["candidates"] = {k: str((STUDY.parent / v).resolve()) for k, v in data["candidates"].items()}
    data.update(changes)
    path = tmp / "tripod_study.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_draws_landing_is_the_scenario_it_says_and_flies_to_the_same_verdict(tmp_path):
    from firmware_sim.tripod.landing import TripodRun

    study = trb.load_study(write_study(tmp_path, samples=8))
    same = 0
    for draw in range(8):
        p = study.sample(draw)
        sc = trb.landing_scenario(study, p, study.candidates["case_a"], int(study.sensor_seeds[draw]))
        s = sc.scenario
        assert (s.initial.tilt_deg, s.initial.sideways_velocity_mps, s.slope_deg, s.gravity_mps2) == (
            p["tilt_deg"], p["sideways_velocity_mps"], p["slope_deg"], p["gravity_mps2"])
        assert all(g.contact.damping_nspm == p["ground_damping_nspm"] for g in sc.foot_grounds)
        assert s.leg_sensors(2).normal_noise_std_n == p["normal_noise_std_n"]
        assert s.leg_sensors(1).seed == (int(study.sensor_seeds[draw]) + 1) % 2**63
        assert sc.lander.torque_limits.knee_nm == p["knee_torque_limit_nm"]
        v_td = -math.sqrt(s.initial.descent_velocity_mps ** 2 + 2 * p["gravity_mps2"] * s.initial.first_foot_clearance_m)
        assert v_td == pytest.approx(p["descent_velocity_mps"], rel=1e-12)
        row = trb.run_draw(study, 0, draw, "case_a")
        assert row["touchdown_velocity_mps"] == pytest.approx(p["descent_velocity_mps"], abs=2e-3)
        run = TripodRun(sc)
        run.run(run.n_ticks)
        full = run.summary()
        same += full["verdict"] == row["verdict"]
        if full["verdict"] != row["verdict"]:  # settled for settle_hold_s ends soft; a later micro-chatter bounces
            assert (row["verdict"], row["stop"]) == ("soft", "settled"), (draw, row, full["verdict"])
    assert same >= 7


def test_common_random_numbers_the_same_gains_give_the_same_verdict_on_every_draw(tmp_path):
    from firmware_sim.studies import robustness as rb

    path = write_study(tmp_path, samples=6, candidates={"a": str(CONFIGS / "gains" / "case_a.yaml"),
                                                        "twin": str(CONFIGS / "gains" / "case_a.yaml")})
    study = trb.load_study(path)
    rows = trb.run_study(study, tmp_path / "out", workers=2, progress=False)
    summary = rb.study_summary(study, rows, 0.0)
    assert summary["kind"] == "tripod"
    (pair,) = summary["mcnemar"]
    assert (pair["only_first_soft"], pair["only_second_soft"], pair["p_value"]) == (0, 0, 1.0)
    by = rb.by_candidate(rows)
    assert [r["verdict"] for r in by["a"]] == [r["verdict"] for r in by["twin"]]
    assert set(summary["candidates"]["a"]["verdicts"]) == {"soft", "bounce", "escape", "tip_over", "diverged",
                                                           "no_touchdown"}


def test_the_command_writes_its_table_figure_and_summary_and_a_rerun_reuses_every_landing(tmp_path, capsys):
    path = write_study(tmp_path, samples=4)
    out = tmp_path / "out"
    assert cli.main(["robustness", str(path), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    said = capsys.readouterr().out
    assert "16 tripod landings" in said and "| tip over |" in said and "| optimised |" in said
    # issue 23: what the rest cost, said before they fly, from the first landing's time
    assert re.search(r"the first landing took \d+\.\d\d s; 15 more on 2 workers: about \d+ s", said), said
    assert {p.name for p in out.iterdir()} >= {"landings.csv", "summary.json", "robustness.md", "robustness.png"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["kind"] == "tripod" and "tilt_deg" in summary["uncertain"]
    for c in summary["candidates"].values():
        assert sum(c["verdicts"].values()) == c["landings"] == 4
        assert all("max_com_rise_m" in w for w in c["worst_cases"])
    header = (out / "landings.csv").read_text().splitlines()[0].split(",")
    assert {"tilt_deg", "slope_deg", "max_tilt_deg", "max_com_rise_m"} <= set(header)
    table = (out / "landings.csv").read_text()
    assert cli.main(["robustness", str(path), "-o", str(out), "--no-progress", "--no-figures"]) == 0
    assert "16 landings reused" in capsys.readouterr().out
    assert (out / "landings.csv").read_text() == table


@pytest.mark.parametrize("changes, args, words", [
    ({"samples": 2000}, ["--samples", "1"], []),   # issue 23: no tripod cap below the one study budget
    ({"samples": 300_000}, [], ["1,200,000 landings", "at most 1,000,000"]),
    ({}, ["--samples", "300000"], ["1,200,000 landings"]),
    ({"settle_window": {"max_s": 90.0}}, [], ["settle_window.max_s", "90", "(0, 60]"]),
    ({"settle_window": {"reference_s": 20.0}}, ["--samples", "1"], []),   # a partial window keeps the cap's 60 s
    ({"tripod_scenario": str(CONFIGS / "scenarios" / "short_drop_case_a.yaml")}, [],
     ["tripod_scenario", "a single leg's scenario"]),
])
def test_the_budget_and_the_window_are_one_line_and_fly_nothing(tmp_path, capsys, changes, args, words):
    path = write_study(tmp_path, **changes)
    out = tmp_path / "out"
    if not words:  # accepted: within the cap
        assert cli.main(["check", "tripod-robustness", str(path)]) == 0
        return
    assert cli.main(["robustness", str(path), "-o", str(out), "--no-progress", *args]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert all(w in err for w in words), err
    assert not out.exists()


def test_a_study_of_the_other_kind_is_named_as_such():
    with pytest.raises(Exception) as single:
        trb.load_study(CONFIGS / "robustness" / "case_a.yaml")
    assert "check robustness" in str(single.value)
    assert cli.main(["check", "tripod-robustness", str(STUDY)]) == 0
    assert cli.main(["check", "robustness", str(STUDY)]) == 2


def test_a_gain_schedule_is_a_candidate_and_its_row_has_the_latched_bands_gains(tmp_path):
    from lander_rt.schedule import load_schedule

    path = write_study(tmp_path, samples=4, candidates={"case_a": str(CONFIGS / "gains" / "case_a.yaml"),
                                                        "schedule": str(CONFIGS / "schedules" / "case_a_bands.yaml")})
    study = trb.load_study(path)
    schedule = load_schedule(CONFIGS / "schedules" / "case_a_bands.yaml")
    for draw in range(4):
        row = trb.run_draw(study, 0, draw, "schedule")
        band = int(row["gain_band"])
        assert {k: row[k] for k in schedule.gains[band].model_dump()} == schedule.gains[band].model_dump()
        sc = trb.landing_scenario(study, study.sample(draw), study.candidates["schedule"], int(study.sensor_seeds[draw]))
        assert sc.schedule is not None and sc.scenario.navigation.error_fraction == study.sample(draw)[
            "navigation_error_fraction"]
        assert math.isnan(trb.run_draw(study, 0, draw, "case_a")["gain_band"])


def write_tripod_optimization(tmp: pathlib.Path, study: pathlib.Path, **changes) -> pathlib.Path:
    """A small optimisation of the tripod's k_fy and b_fy (every leg's) over this tripod study."""
    data = {"study": str(study), "start": str(CONFIGS / "gains" / "case_a.yaml"), "samples": 4, "seed": 1,
            "parameters": {"k_fy_npm": {"min": 1.0, "max": 3000.0}, "b_fy_nspm": {"min": 1.0, "max": 3000.0}},
            "objective": {"maximize": "p_soft"}, "optimizer": {"evaluations": 8, "population": 4, "seed": 0},
            **changes}
    path = tmp / "optimize_tripod.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_optimize_takes_a_tripod_study_and_its_result_is_what_a_study_of_it_says(tmp_path, capsys):
    """Issue 23: `lander-rt optimize` of a tripod robustness file: the gains of every leg, on draws apart
    from the study's, resumable; judged again by a tripod study on the optimiser's own draws."""
    study = write_study(tmp_path)
    opt = write_tripod_optimization(tmp_path, study)
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(opt), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    said = capsys.readouterr().out
    summary = json.loads((out / "optimize.json").read_text())
    assert "tripod_study.yaml's uncertainty" in said and summary["evaluations"] == len(summary["history"]) <= 8
    assert re.search(r"the first landing took \d+\.\d\d s; 31 more on 2 workers", said), said  # 8 x 4, said first
    assert summary["best"]["p_soft"] >= summary["start"]["p_soft"]
    gains = config.load_gains(out / "gains.yaml")
    judged = trb.load_study(study).with_draws(samples=4, seed=1).with_candidates({"optimised": gains})
    rows = trb.run_study(judged, tmp_path / "judge", workers=2, progress=False)
    p = {k: sum(r["soft"] for r in rs) / 4 for k, rs in rb.by_candidate(rows).items()}
    assert p["optimised"] == summary["best"]["p_soft"]
    assert cli.main(["optimize", str(opt), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    assert "0 landings flown" in capsys.readouterr().out  # resumed: every landing from the record


def test_an_optimisation_names_only_its_study_kinds_uncertain_quantities(tmp_path, capsys):
    tilt = {"tilt_deg": {"family": "uniform", "low": 0.0, "high": 5.0}}
    assert cli.main(["check", "optimize", str(write_tripod_optimization(tmp_path, write_study(tmp_path),
                                                                        uncertainty=tilt))]) == 0
    single = write_tripod_optimization(tmp_path, CONFIGS / "robustness" / "case_a.yaml", uncertainty=tilt)
    assert cli.main(["check", "optimize", str(single)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert "'tilt_deg' is not uncertain in a single_leg study" in err and len(err.strip().splitlines()) == 1


def test_the_shipped_tripod_optimisation_is_the_single_legs_size_on_draws_apart():
    """configs/robustness/optimize_tripod_case_a.yaml: optimize_case_a.yaml's parameters, start,
    objective and size over the tripod's study, its draws (seed 1) apart from the study's."""
    from firmware_sim.studies import optimize as opt

    tripod = opt.load_optimization(CONFIGS / "robustness" / "optimize_tripod_case_a.yaml")
    single = opt.load_optimization(CONFIGS / "robustness" / "optimize_case_a.yaml")
    assert opt.study_kind(tripod.study) is trb and tripod.study.path == STUDY
    assert tripod.names == single.names and tripod.bounds() == single.bounds() and tripod.start == single.start
    assert tripod.config.optimizer == single.config.optimizer and tripod.config.samples == single.config.samples == 200
    assert tripod.config.objective == single.config.objective
    assert tripod.config.seed != trb.load_study(STUDY).config.seed
