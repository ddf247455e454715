"""The Section 4 search: batch landings, early verdicts, sampling, resume, pools and Dask."""
from __future__ import annotations

import math
import pathlib
import time

import numpy as np
import pytest
import yaml

from firmware_sim.studies import landing_table

from firmware_sim.studies import sweep as sw
from firmware_sim.leg.simulate import simulate
from lander_rt import cli, config

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"
SWEEPS = CONFIGS / "sweeps"
CASE_A = config.load_gains(CONFIGS / "gains" / "case_a.yaml").model_dump()
CASE_B = config.load_gains(CONFIGS / "gains" / "case_b.yaml").model_dump()


@pytest.fixture(scope="module")
def case_a_sweep():
    return sw.load_sweep(SWEEPS / "case_a_velocities.yaml")


def tiny_sweep(tmp_path, **changes) -> pathlib.Path:
    data = yaml.safe_load((SWEEPS / "figure2_map.yaml").read_text())
    data.update({"scenario": str((SWEEPS / data["scenario"]).resolve()), "samples": 3,
                 "descent_velocities": [-0.45, -0.9], "after_touchdown_s": 5.0, **changes})
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_batch_landing_equals_lander_rt_simulate(case_a_sweep):
    """Without early verdicts the batch runs the same C loop as simulate, to the bit."""
    row = sw.run_landing(case_a_sweep, 0, -0.6, CASE_A, early_verdict=False)
    sc = sw.landing_scenario(case_a_sweep, -0.6, CASE_A)
    full = simulate(sc).summary
    assert row["verdict"] == full["verdict"]
    for key, ref in (("touchdown_time_s", "touchdown_time_s"), ("max_foot_lift_m", "max_foot_lift_m"),
                     ("max_body_rebound_m", "max_body_rebound_m"), ("peak_tau_hip_nm", "peak_tau_hip_nm"),
                     ("peak_tau_knee_nm", "peak_tau_knee_nm"), ("settle_time_s", "settle_time_s")):
        assert row[key] == full[ref] or (math.isnan(row[key]) and math.isnan(full[ref])), key
    assert row["touchdown_velocity_mps"] == pytest.approx(-0.6, abs=1e-5)


@pytest.mark.parametrize("v, gains", [(-0.4, CASE_A), (-0.7, CASE_A), (-1.0, CASE_A), (-1.4, CASE_A),
                                      (-0.4, CASE_B), (-1.0, CASE_B),
                                      (-0.8, dict(CASE_A, k_fy_npm=800.0)), (-0.5, dict(CASE_A, b_fy_nspm=30.0))])
def test_early_verdicts_agree_with_full_integration(case_a_sweep, v, gains):
    early = sw.run_landing(case_a_sweep, 0, v, gains, early_verdict=True)
    full = sw.run_landing(case_a_sweep, 0, v, gains, early_verdict=False)
    assert early["verdict"] == full["verdict"]
    assert early["admissible"] == full["admissible"]
    assert early["simulated_s"] <= full["simulated_s"]
    if early["stop"] in ("bounce", "escape"):
        assert early["simulated_s"] < full["simulated_s"]  # the flight was not integrated
    if early["stop"] == "escape":  # decided at liftoff, from the ballistic CoM
        assert early["max_airborne_com_velocity_mps"] == full["max_airborne_com_velocity_mps"]


def test_descent_velocity_is_the_velocity_at_touchdown(case_a_sweep):
    for v in (-0.3, -0.85, -1.4):
        sc = sw.landing_scenario(case_a_sweep, v, CASE_A)
        s = simulate(sc.with_overrides(duration_s=0.2)).summary
        assert s["descent_velocity_mps"] == pytest.approx(v, abs=2e-6)


def test_grid_random_and_latin_hypercube_sampling(tmp_path):
    grid = sw.load_sweep(SWEEPS / "figure3_kfy.yaml")
    k = [g["k_fy_npm"] for g in grid.gain_sets()]
    assert len(k) == 12 and k[0] == pytest.approx(1.0) and k[-1] == pytest.approx(3000.0)
    assert np.allclose(np.diff(np.log(k)), np.log(3000.0) / 11)
    assert len(grid.points()) == 12 * 23
    lhs = sw.load_sweep(tiny_sweep(tmp_path, samples=40))
    sets = lhs.gain_sets()
    assert len(sets) == 40 and sets == lhs.gain_sets()  # reproducible by seed
    for key in ("b_fx_nspm", "k_fy_npm"):
        u = np.log([s[key] for s in sets]) / np.log(3000.0)
        assert sorted(np.floor(u * 40).astype(int)) == list(range(40))  # one per stratum
    rnd = sw.load_sweep(tiny_sweep(tmp_path, mode="random", samples=40, seed=3))
    assert all(1.0 <= s["k_fx_npm"] <= 3000.0 for s in rnd.gain_sets())
    assert rnd.gain_sets() != sw.load_sweep(tiny_sweep(tmp_path, mode="random", samples=40, seed=4)).gain_sets()


def test_sweep_gains_are_the_schemas_and_default_to_the_base_scenarios(tmp_path):
    assert sw.GAIN_KEYS == tuple(config.GainsConfig.model_fields)
    data = yaml.safe_load(tiny_sweep(tmp_path).read_text())
    del data["gains"]["k_fy_npm"]  # not swept: the base scenario's Case A value
    p = tmp_path / "partial.yaml"
    p.write_text(yaml.safe_dump(data))
    sets = sw.load_sweep(p).gain_sets()
    assert all(list(s) == list(sw.GAIN_KEYS) and s["k_fy_npm"] == CASE_A["k_fy_npm"] for s in sets)


@pytest.mark.parametrize("gains, named", [({"k_fz_npm": 1.0}, "k_fz_npm"),
                                          ({"k_fy_npm": -1.0}, "k_fy_npm"),
                                          ({"b_fx_nspm": {"min": 1.0, "max": 2e9}}, "b_fx_nspm")])
def test_bad_sweep_gain_names_the_key(tmp_path, gains, named):
    data = yaml.safe_load(tiny_sweep(tmp_path).read_text())
    data["gains"].update(gains)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(config.ConfigError, match=named):
        sw.load_sweep(p)


def test_interrupted_sweep_resumes_where_it_stopped(tmp_path, monkeypatch):
    path = tiny_sweep(tmp_path)
    sweep = sw.load_sweep(path)
    whole = sw.run_sweep(sweep, tmp_path / "whole", workers=1, progress=False)
    assert [r["index"] for r in whole] == list(range(6))
    # An interruption after two landings: the partial table has them, nothing else.
    part = tmp_path / "resumed"
    part.mkdir()
    lines = (tmp_path / "whole" / "landings.csv").read_text().splitlines()
    (part / "landings.partial.csv").write_text("\n".join(lines[:3]) + "\n")
    ran = []
    real = sw.run_chunk
    monkeypatch.setattr(sw, "run_chunk", lambda p, pts: ran.extend(i for i, _, _ in pts) or real(p, pts))
    resumed = sw.run_sweep(sweep, part, workers=1, progress=False)
    assert sorted(ran) == [2, 3, 4, 5]
    assert (part / "landings.csv").read_text() == (tmp_path / "whole" / "landings.csv").read_text()
    assert len(resumed) == 6


def test_two_processes_and_a_dask_cluster_give_the_same_table(tmp_path):
    from distributed import LocalCluster

    sweep = sw.load_sweep(tiny_sweep(tmp_path))
    sw.run_sweep(sweep, tmp_path / "one", workers=1, progress=False)
    sw.run_sweep(sweep, tmp_path / "two", workers=2, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        sw.run_sweep(sweep, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    one = (tmp_path / "one" / "landings.csv").read_text()
    assert (tmp_path / "two" / "landings.csv").read_text() == one
    assert (tmp_path / "dask" / "landings.csv").read_text() == one


def test_an_interrupted_dask_sweep_leaves_no_task_on_the_cluster_and_keeps_what_finished(tmp_path, monkeypatch):
    from distributed import LocalCluster

    from firmware_sim.studies import landing_table

    sweep = sw.load_sweep(tiny_sweep(tmp_path, samples=4, after_touchdown_s=20.0))
    real_append = landing_table.LandingRecord.append

    def append_then_interrupt(self, rows):
        real_append(self, rows)
        raise KeyboardInterrupt  # Ctrl-C once the first landing is recorded

    monkeypatch.setattr(landing_table.LandingRecord, "append", append_then_interrupt)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with pytest.raises(KeyboardInterrupt):
            sw.run_sweep(sweep, tmp_path / "f", scheduler=cluster.scheduler_address, progress=False, chunk_size=1)
        deadline = time.monotonic() + 10
        while cluster.scheduler.tasks and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not cluster.scheduler.tasks, f"left on the cluster: {list(cluster.scheduler.tasks)[:3]}"
    kept = landing_table.read_table(tmp_path / "f" / "landings.partial.csv")
    assert len(kept) == 1 and not (tmp_path / "f" / "landings.csv").exists()


def test_velocity_set_text_and_robust_gains_query():
    grid = [-0.3, -0.35, -0.4, -0.45, -0.5]
    assert sw.velocity_set_text([-0.35, -0.4, -0.5], grid) == "{-0.50} U [-0.40, -0.35]"
    assert sw.velocity_set_text([], grid) == "(none)"
    rows = []
    for gi, (gains, ok_at) in enumerate(((CASE_A, {-0.4, -0.5}), (CASE_B, {-0.4}))):
        for v in (-0.4, -0.5):
            rows.append({"descent_velocity_mps": v, **gains, "admissible": v in ok_at, "peak_tau_hip_nm": 500.0,
                         "peak_tau_knee_nm": 800.0 + gi, "settle_time_s": 10.0})
    found = sw.robust_gains(rows, -0.5, -0.4)
    assert len(found) == 1 and found[0]["k_fy_npm"] == 8.0 and found[0]["velocities"] == 2
    assert sw.robust_gains(rows, -0.5, -0.4, tau_knee_max=700.0) == []


def test_sweep_command_writes_table_summary_and_figures(tmp_path, capsys):
    path = tiny_sweep(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "-o", str(out), "--workers", "1", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "6 landings" in text and "admissible descent velocities" in text
    rows = landing_table.read_table(out / "landings.csv")
    assert len(rows) == 6 and set(sw.RESULT_COLUMNS) <= set(rows[0])
    for fig in ("figure2.png", "figure3.png", "verdicts.png"):
        assert (out / fig).read_bytes()[:4] == b"\x89PNG"
    robust = sw.robust_gains(rows, -0.9, -0.45)
    rc = cli.main(["sweep-query", str(out / "landings.csv"), "--v-min", "-0.9", "--v-max", "-0.45"])
    assert rc == (0 if robust else 1)  # exit 1: no gain set lands softly across the interval
    assert f"gain sets admissible at every swept velocity in [-0.9, -0.45] m/s: {len(robust)}" in capsys.readouterr().out


def _sweep_with(tmp_path, **changes) -> pathlib.Path:
    data = yaml.safe_load((SWEEPS / "case_a_velocities.yaml").read_text())
    data["scenario"] = str((SWEEPS / data["scenario"]).resolve())
    for key, value in changes.items():
        if key.startswith("gains."):
            data["gains"][key.removeprefix("gains.")] = value
        else:
            data[key] = value
    p = tmp_path / "w.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize("changes, problem", [
    ({"gains.b_fx_nspm": {"min": 5.0, "max": 1.0}}, "'gains.b_fx_nspm': min = 5.0 must not exceed max = 1.0"),
    ({"gains.b_fx_nspm": {"min": 0.0, "max": 1.0}}, "'gains.b_fx_nspm': a log scale needs min > 0, got 0.0"),
    ({"gains.b_fx_nspm": "abc"}, "key 'gains.b_fx_nspm': value 'abc': Input should be a valid number (any of"),
    ({"gains.b_fx_nspm": {"min": 1.0, "max": 5.0, "scale": "cubic"}},
     "key 'gains.b_fx_nspm.scale': value 'cubic' is not one of 'linear' or 'log'"),
    ({"descent_velocities": [-0.5, float("nan")]}, "key 'descent_velocities[1]': value nan: Input should be a finite"),
    ({"descent_velocities": [-0.5, "fast"]}, "key 'descent_velocities[1]': value 'fast': Input should be a valid number"),
    ({"descent_velocities": [-0.5, 0]}, "key 'descent_velocities[1]': value 0: Input should be less than or equal to -0.001"),
    ({"descent_velocities": [-0.5, 0.5]}, "key 'descent_velocities[1]': value 0.5: Input should be less than or equal"),
    ({"descent_velocities": []}, "key 'descent_velocities': value [] is not allowed; expected velocities at touchdown"),
    ({"descent_velocities": {"start_mps": 0.3, "stop_mps": -1.0, "step_mps": 0.1}},
     "key 'descent_velocities.start_mps': value 0.3 is not allowed; expected a number in [-20, -0.001] m/s"),
    ({"descent_velocities": [-0.002, -0.5], "release_gap_m": 0.01},  # a fall from rest there reaches 4.5 mm/s
     "descent_velocities: -0.002 m/s cannot be the touchdown velocity of a release 0.01 m above contact"),
])
def test_sweep_file_errors_are_one_plain_line_with_the_bad_value(tmp_path, capsys, changes, problem):
    p = _sweep_with(tmp_path, **changes)
    with pytest.raises(config.ConfigError) as exc:
        sw.load_sweep(p)
    (only,) = exc.value.problems  # one problem: no second error from a form the value does not take
    assert only.startswith(problem) and "function-after" not in only and "VelocityRange" not in only
    assert cli.main(["sweep", str(p), "-o", str(tmp_path / "o"), "--no-progress", "--no-figures"]) == cli.EXIT_CONFIG
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "o").exists()


def test_a_missing_base_scenario_names_the_key_and_the_path(tmp_path):
    p = _sweep_with(tmp_path, scenario="../nowhere.yaml")
    with pytest.raises(config.ConfigError) as exc:
        sw.load_sweep(p)
    assert exc.value.problems[0].startswith(f"key 'scenario': '../nowhere.yaml' not found (looked for "
                                            f"{(tmp_path.parent / 'nowhere.yaml').resolve()};")
