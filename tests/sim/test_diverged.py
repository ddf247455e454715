"""A diverged simulation is not a landing: verdict diverged, exit code 3, a message that says what
to change; a sweep counts its diverged rows and goes on."""
from __future__ import annotations

import json
import pathlib

import yaml

from firmware_sim.studies import landing_table
from firmware_sim.leg.scenario import load_scenario
from firmware_sim.leg.simulate import simulate
from lander_rt import cli

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"


def stiff_scenario(tmp_path) -> pathlib.Path:
    """The short drop on the stiffest ground the schema allows (k 1e9 N/m, b 1e8 N s/m)."""
    (tmp_path / "ground.yaml").write_text(yaml.safe_dump({
        "contact": {"stiffness_npm": 1e9, "damping_nspm": 1e8},
        "friction": {"coefficient": 0.5, "stiffness_npm": 1e9, "damping_nspm": 1e8}}))
    data = yaml.safe_load((CONFIGS / "scenarios" / "short_drop_case_a.yaml").read_text())
    data.update(lander=str(CONFIGS / "lander.yaml"), gains=str(CONFIGS / "gains" / "case_a.yaml"),
                ground=str(tmp_path / "ground.yaml"), duration_s=2.0)
    path = tmp_path / "stiff.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_diverged_integration_is_not_a_bounce(tmp_path):
    landing = simulate(load_scenario(stiff_scenario(tmp_path)))
    s = landing.summary
    assert s["verdict"] == "diverged" and 0.024 <= s["diverged_at_s"] <= 0.03
    assert len(landing.series["t_s"]) < 40  # the run stopped there: no rows of a non-finite state
    for column in landing.series.values():
        assert all(map(lambda v: v == v, column.astype(float)))


def test_simulate_says_what_to_change_and_exits_3(tmp_path, capsys):
    rc = cli.main(["simulate", str(stiff_scenario(tmp_path)), "-o", str(tmp_path / "out"), "--no-figures",
                   "--no-progress"])
    out = capsys.readouterr()
    assert rc == cli.EXIT_FAULT == 3
    assert "verdict             DIVERGED" in out.out
    assert out.err.count("\n") == 1 and "substeps_per_tick" in out.err and "stiffness_npm 1e+09" in out.err
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["verdict"] == "diverged"


def test_a_sweep_counts_diverged_rows_and_exits_0(tmp_path, capsys):
    data = yaml.safe_load((CONFIGS / "sweeps" / "case_a_velocities.yaml").read_text())
    data.update(scenario=str(stiff_scenario(tmp_path)), descent_velocities=[-0.4, -0.6], after_touchdown_s=1.0)
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["sweep", str(path), "-o", str(tmp_path / "out"), "--workers", "1", "--no-progress",
                     "--no-figures"]) == 0
    rows = landing_table.read_table(tmp_path / "out" / "landings.csv")
    assert [r["verdict"] for r in rows] == ["diverged", "diverged"] and not any(r["admissible"] for r in rows)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["verdicts"] == {"diverged": 2}
