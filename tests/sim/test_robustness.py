"""``lander-rt robustness`` and ``lander-rt optimize``: P(soft) under uncertainty, its statistics, the
optimised gains and their header.

- each distribution draws inside its support, by its family; a schema problem names its key;
- common random numbers: two candidates with the same gains give the same verdict on every draw
  (McNemar: no discordant pair, p = 1), and each draw's values do not depend on which other
  quantities are drawn;
- a robustness landing's verdict is the one ``simulate`` gives the same scenario without early verdicts;
- a rerun into its folder reuses every landing; another seed is a fresh sample;
- the capped optimiser's best P(soft) is at least Case A's on the same draws, judged again
  independently, and its YAML and header load and match their CRC.
"""
from __future__ import annotations

import json
import pathlib
import re
import struct
import zlib

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_sim.studies import robustness as rb
from lander_rt import cli, config

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
STUDY = CONFIGS / "robustness" / "case_a.yaml"


def write_study(tmp: pathlib.Path, name: str = "study.yaml", **changes) -> pathlib.Path:
    """configs/robustness/case_a.yaml with absolute paths and these top-level changes."""
    data = yaml.safe_load(STUDY.read_text())
    data["scenario"] = str((STUDY.parent / data["scenario"]).resolve())
    data["candidates"] = {k: str((STUDY.parent / v).resolve()) for k, v in data["candidates"].items()}
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    path = tmp / name
    path.write_text(yaml.safe_dump(data))
    return path


def write_optimization(tmp: pathlib.Path, study: pathlib.Path, base: str = "optimize_case_a.yaml", **changes):
    """configs/robustness/BASE over this study, starting from Case A, with these changes: (path, its data)."""
    data = yaml.safe_load((CONFIGS / "robustness" / base).read_text())
    data.update(study=str(study), start=str(CONFIGS / "gains" / "case_a.yaml"), **changes)
    path = tmp / "optimize.yaml"
    path.write_text(yaml.safe_dump(data))
    return path, data


@settings(deadline=None, max_examples=60)
@given(family=st.sampled_from(["uniform", "log_uniform", "integer_uniform", "normal"]),
       low=st.floats(0.1, 50.0), width=st.floats(0.0, 100.0), u=st.lists(st.floats(0.0, 0.999999), min_size=1, max_size=20))
def test_every_draw_lies_in_its_support_and_follows_its_family(family, low, width, u):
    high = low + width
    if family == "integer_uniform":
        low, high = float(round(low)), float(round(high))
    spec = {"family": family, "low": low, "high": high}
    if family == "normal":
        spec.update(mean=(low + high) / 2, std=max(width, 1e-3))
    d = config.parse(rb.Distribution, spec)
    x = d.draw(np.array(u))
    assert np.all((x >= low) & (x <= high))
    if family == "integer_uniform":
        assert np.all(x == np.round(x))


def test_the_draws_of_a_large_sample_have_their_familys_shape():
    u = np.random.default_rng(3).random(20000)
    log = config.parse(rb.Distribution, {"family": "log_uniform", "low": 1e2, "high": 1e4}).draw(u)
    assert abs(np.median(log) - 1e3) / 1e3 < 0.05          # the geometric middle
    ints = config.parse(rb.Distribution, {"family": "integer_uniform", "low": 0, "high": 3}).draw(u)
    assert sorted(set(ints)) == [0, 1, 2, 3] and all(abs(np.mean(ints == k) - 0.25) < 0.02 for k in range(4))
    normal = config.parse(rb.Distribution, {"family": "normal", "mean": 0.0, "std": 1.0, "low": -1.0, "high": 1.0}).draw(u)
    assert abs(np.mean(normal)) < 0.02 and 0.5 < np.std(normal) < 0.6  # a normal truncated at one sigma: 0.54


@pytest.mark.parametrize("uncertainty, words", [
    ({"gravity_mps2": {"family": "uniform", "low": 1e-3}}, ["uncertainty.gravity_mps2", "missing high"]),
    ({"gravity_mps2": {"family": "log_uniform", "low": 0.0, "high": 1e-3}}, ["uncertainty.gravity_mps2", "low > 0"]),
    ({"friction_coefficient": {"family": "uniform", "low": 0.5, "high": 20.0}},
     ["uncertainty.friction_coefficient", "20", "its high end", "coefficient"]),
    ({"descent_velocity_mps": {"family": "uniform", "low": -0.5, "high": 0.1}},
     ["uncertainty.descent_velocity_mps", "0.1"]),
    ({"gravity_mps2": {"family": "normal", "mean": 1e-3, "std": 1e-4}}, ["uncertainty.gravity_mps2", "low, high"]),
    ({"gravty_mps2": {"family": "fixed", "value": 1e-3}}, ["gravty_mps2", "gravity_mps2"]),
    ({"delay_ticks": {"family": "uniform", "low": 0, "high": 3}}, ["uncertainty.delay_ticks", "whole number"]),
])
def test_a_bad_distribution_is_one_line_naming_its_key(tmp_path, capsys, uncertainty, words):
    path = write_study(tmp_path, uncertainty=uncertainty)
    assert cli.main(["check", "robustness", str(path)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert "Traceback" not in err


def small_study(tmp_path, samples=30, **changes) -> rb.Study:
    return rb.load_study(write_study(tmp_path, **changes)).with_draws(samples=samples)


def test_common_random_numbers_the_same_gains_give_the_same_verdict_on_every_draw(tmp_path):
    study = small_study(tmp_path, samples=40)
    study = study.with_candidates({"case_a_again": study.candidates["case_a"]})
    rows = rb.run_study(study, tmp_path / "out", workers=2, progress=False)
    groups = rb.by_candidate(rows)
    a, again = groups["case_a"], groups["case_a_again"]
    assert [r["verdict"] for r in a] == [r["verdict"] for r in again]
    assert [r["peak_tau_knee_nm"] for r in a] == [r["peak_tau_knee_nm"] for r in again]
    for name in rb.PARAMETERS:                                   # every candidate flew the same draws
        assert [r[name] for r in a] == [r[name] for r in groups["case_b"]]
    summary = rb.study_summary(study, rows, 0.0)
    same = [t for t in summary["mcnemar"] if {t["first"], t["second"]} == {"case_a", "case_a_again"}][0]
    assert same["only_first_soft"] == same["only_second_soft"] == 0 and same["p_value"] == 1.0
    c = summary["candidates"]["case_a"]
    assert c["soft"] == sum(r["verdict"] == "soft" for r in a) and c["p_soft"] == c["soft"] / 40
    assert c["wilson_95"][0] <= c["p_soft"] <= c["wilson_95"][1]
    assert sum(c["verdicts"].values()) == 40
    ab = [t for t in summary["mcnemar"] if {t["first"], t["second"]} == {"case_a", "case_b"}][0]
    assert ab["only_first_soft"] == sum(x["soft"] and not y["soft"] for x, y in zip(a, groups["case_b"]))
    assert all(w["verdict"] != "soft" for w in c["worst_cases"])


def test_a_draws_values_do_not_depend_on_which_other_quantities_are_drawn(tmp_path):
    full = small_study(tmp_path, samples=50)
    data = yaml.safe_load(STUDY.read_text())["uncertainty"]
    del data["ground_damping_nspm"]
    fewer = small_study(tmp_path, samples=50, uncertainty=data)
    for name in rb.PARAMETERS:
        if name != "ground_damping_nspm":
            assert np.array_equal(full.draws[name], fewer.draws[name]), name
    nominal = full.base.ground.contact.damping_nspm
    assert np.all(fewer.draws["ground_damping_nspm"] == nominal)


def test_a_robustness_landing_is_the_one_simulate_flies_without_early_verdicts(tmp_path):
    """The same verdict as the whole run, but for one known difference (docs/robustness.md): a
    landing settled for settle_hold_s ends soft, where noisy force sensing may later make the
    foot chatter by microns and leave it off the ground at the window's last tick (bounce)."""
    from firmware_sim.leg.simulate import simulate

    study = small_study(tmp_path, samples=12)
    same = 0
    for draw in range(12):
        row = rb.run_draw(study, 0, draw, "case_a")
        sc = rb.landing_scenario(study, study.sample(draw), study.candidates["case_a"], int(study.sensor_seeds[draw]))
        full = simulate(sc).summary
        window = study.config.settle_window.seconds(study.sample(draw)["gravity_mps2"])
        assert sc.scenario.duration_s >= window and row["settle_window_s"] == window
        if row["verdict"] == full["verdict"]:
            same += 1
            assert row["peak_tau_knee_nm"] == full["peak_tau_knee_nm"] or row["stop"] == "settled"
        else:
            assert (row["verdict"], full["verdict"], row["stop"]) == ("soft", "bounce", "settled"), draw
            assert full["max_foot_lift_m"] < 1e-3 and full["max_body_rebound_m"] < 1e-3, full
    assert same >= 11


def test_the_settle_window_scales_with_gravity_within_its_bounds():
    w = rb.SettleWindow()
    assert w.seconds(1e-3) == 30.0 and w.seconds(2e-3) == 15.0 and w.seconds(1e-5) == 120.0 and w.seconds(1.0) == 2.0


def test_the_command_writes_its_table_figure_and_summary_and_a_rerun_reuses_every_landing(tmp_path, capsys):
    path = write_study(tmp_path, samples=24)
    out = tmp_path / "out"
    assert cli.main(["robustness", str(path), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    first = capsys.readouterr().out
    assert "| case_a |" in first and "McNemar" in first
    assert {p.name for p in out.iterdir()} >= {"landings.csv", "summary.json", "robustness.md", "robustness.png"}
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["candidates"]) == {"case_a", "case_b"} and summary["samples"] == 24
    table = (out / "landings.csv").read_text()
    assert cli.main(["robustness", str(path), "-o", str(out), "--no-progress"]) == 0
    assert "48 landings reused" in capsys.readouterr().out
    assert (out / "landings.csv").read_text() == table
    assert cli.main(["robustness", str(path), "-o", str(out), "--no-progress", "--seed", "5", "--no-figures"]) == 0
    said = capsys.readouterr().out
    assert "reused" not in said and not (out / "robustness.png").exists()
    assert json.loads((out / "summary.json").read_text())["seed"] == 5


def test_the_figure_shows_each_candidate_with_its_interval_and_the_deciding_quantity(tmp_path):
    from firmware_sim.studies.robustness_figures import robustness_figure

    study = small_study(tmp_path, samples=30)
    rows = rb.run_study(study, tmp_path / "out", workers=2, progress=False)
    summary = rb.study_summary(study, rows, 0.0)
    fig = robustness_figure(summary, rows)
    axes = fig.axes
    assert [t.get_text() for t in axes[0].get_xticklabels()] == ["case_a", "case_b"]
    assert all(ax.get_xlabel() and ax.get_ylabel() for ax in axes)
    deciding = next(k for k in summary["soft_rank_correlation"] if k != "descent_velocity_mps")
    assert deciding in axes[3].get_xlabel()
    assert {t.get_text() for t in axes[2].get_legend().get_texts()} == {"case_a", "case_b"}


@pytest.mark.parametrize("args, words", [
    (["--gains", "case_a=GAINS"], ["case_a", "already"]),
    (["--gains", "x=GAINS", "--gains", "x=GAINS"], ["an earlier --gains", "x"]),
    (["--gains", "new=/nonexistent.yaml"], ["/nonexistent.yaml", "no such file"]),
    (["--gains", "1bad=GAINS"], ["NAME=GAINS.yaml"]),
    (["--seed", "-1"], ["--seed -1"]),
])
def test_bad_options_are_one_line_and_fly_nothing(tmp_path, capsys, args, words):
    path = write_study(tmp_path, samples=5)
    args = [a.replace("GAINS", str(CONFIGS / "gains" / "case_a.yaml")) for a in args]
    try:
        code = cli.main(["robustness", str(path), "-o", str(tmp_path / "out"), "--no-progress", *args])
    except SystemExit as exit_:  # argparse's refusal of an option's form
        code = exit_.code
    assert code == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert all(w in err for w in words) and "Traceback" not in err, err
    assert not (tmp_path / "out" / "landings.csv").exists()


def test_the_capped_optimiser_is_at_least_case_a_on_its_draws_and_writes_a_loadable_gains_file(tmp_path, capsys):
    from lander_rt.core import gains_crc32

    study = write_study(tmp_path, samples=100)
    opt, data = write_optimization(tmp_path, study, samples=100, optimizer={"evaluations": 24, "population": 12,
                                                                            "seed": 0})
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(opt), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    said = capsys.readouterr().out
    summary = json.loads((out / "optimize.json").read_text())
    assert summary["evaluations"] <= 24 and len(summary["history"]) == summary["evaluations"]
    assert summary["start"]["gains"] == config.load_gains(CONFIGS / "gains" / "case_a.yaml").model_dump()
    assert summary["best"]["p_soft"] >= summary["start"]["p_soft"]
    # Judged again, independently of the optimiser's bookkeeping: both sets on the optimiser's own draws.
    gains = config.load_gains(out / "gains.yaml")
    assert gains.model_dump() == summary["best"]["gains"]
    judged = rb.load_study(study).with_draws(samples=100, seed=data["seed"])
    judged = judged.with_candidates({"optimised": gains})
    rows = rb.run_study(judged, tmp_path / "judge", workers=2, progress=False)
    p = {k: sum(r["soft"] for r in rs) / 100 for k, rs in rb.by_candidate(rows).items()}
    assert p["optimised"] == summary["best"]["p_soft"] and p["case_a"] == summary["start"]["p_soft"]
    assert p["optimised"] >= p["case_a"]
    header = (out / "gains.h").read_text()
    crc = int(re.search(r"LRT_GAINS_CRC32 0x([0-9A-F]{8})u", header).group(1), 16)
    values = [float(v) for v in re.findall(r"\.\w+ = ([0-9.eE+-]+)", header)]
    assert values == list(gains.model_dump().values())
    assert crc == zlib.crc32(struct.pack("<6d", *values)) == gains_crc32(gains)
    assert summary["gains_crc32"] == f"0x{crc:08X}" and "judge it" in said


def test_an_optimiser_on_the_studys_own_seed_is_refused(tmp_path, capsys):
    study = write_study(tmp_path)
    opt, _ = write_optimization(tmp_path, study, seed=yaml.safe_load(study.read_text())["seed"])
    assert cli.main(["check", "optimize", str(opt)]) == cli.EXIT_CONFIG
    assert "fresh sample" in capsys.readouterr().err


def test_one_process_two_processes_and_a_dask_cluster_give_the_same_table(tmp_path):
    """Workers rebuild the study with its overrides (--samples, --seed, an extra candidate) and fly the same."""
    from distributed import LocalCluster

    study = small_study(tmp_path, samples=10).with_draws(seed=9)
    study = study.with_candidates({"stiff": config.GainsConfig(**{**study.candidates["case_a"].model_dump(),
                                                                  "k_fy_npm": 300.0})})
    rb.run_study(study, tmp_path / "one", workers=1, progress=False)
    rb.run_study(study, tmp_path / "two", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        rb.run_study(study, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    one = (tmp_path / "one" / "landings.csv").read_text()
    assert one.count(",stiff,") == 10
    assert (tmp_path / "two" / "landings.csv").read_text() == one
    assert (tmp_path / "dask" / "landings.csv").read_text() == one


def test_an_optimisers_own_distributions_are_the_ones_its_workers_fly(tmp_path):
    """uncertainty: in an optimisation file replaces the study's, in this process and in every worker
    (which loads the study's file again): the landings recorded lie in the band it names."""
    from firmware_sim.studies import landing_table

    study = write_study(tmp_path, samples=10)
    opt, _ = write_optimization(tmp_path, study, "optimize_band_fast.yaml", samples=10,
                                optimizer={"evaluations": 8, "population": 8, "seed": 0})
    out = tmp_path / "opt"
    assert cli.main(["optimize", str(opt), "-o", str(out), "--no-progress", "--workers", "2"]) == 0
    rows = landing_table.read_table(out / "evaluations" / "landings.csv")
    v = [r["descent_velocity_mps"] for r in rows]
    assert len(rows) == 80 and all(-1.5 <= x <= -0.8 for x in v), (min(v), max(v))


def test_the_optimiser_searches_every_gain_of_the_schema():
    """Issue 22: a gain added to the schema is searchable without touching the optimiser."""
    from firmware_sim.studies import optimize
    from lander_rt.config import GainsConfig

    assert optimize.SEARCHABLE == tuple(GainsConfig.model_fields) and len(optimize.SEARCHABLE) == 6
