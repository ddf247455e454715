"""Every shipped scenario takes --duration-s, as a user gives it (issue 21: a tripod that gives its
body height was refused, the override re-reading its own defaults as given)."""
from __future__ import annotations

import pathlib

import pytest

from lander_rt import cli

SCENARIOS = sorted((pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios").glob("*.yaml"))


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[s.stem for s in SCENARIOS])
def test_every_shipped_scenario_flies_a_shorter_run_with_duration_s(tmp_path, capsys, scenario):
    rc = cli.main(["simulate", str(scenario), "--duration-s", "0.05", "--no-figures", "--no-progress",
                   "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc in (0, 3), err  # 3: a landing that ends in FAULT or diverges says so; never a refusal (2)
    assert "Traceback" not in err and (tmp_path / "out" / "summary.json").is_file()
