"""Scenario files, and `lander-rt simulate` end to end."""
from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

from firmware_sim.cli import report
from firmware_sim.leg.scenario import Scenario, load_scenario
from lander_rt import cli, config
from lander_rt.outputs import current_umask

SCENARIOS = pathlib.Path(__file__).resolve().parents[2] / "configs" / "scenarios"


def test_every_shipped_scenario_loads():
    from firmware_sim.tripod.scenario import is_tripod_scenario, load_tripod_scenario

    names = {p.stem for p in SCENARIOS.glob("*.yaml")}
    assert {"case_a", "case_b", "short_drop_case_a"} <= names
    for p in SCENARIOS.glob("*.yaml"):
        sc = load_tripod_scenario(p) if is_tripod_scenario(p) else load_scenario(p)
        assert sc.scenario.duration_s > 0 and sc.gains.m_fx_kg > 0


def test_bad_scenario_key_names_file_and_key(tmp_path):
    text = (SCENARIOS / "short_drop_case_a.yaml").read_text().replace("duration_s: 60.0", "duration_s: -1")
    text = text.replace("../", str(SCENARIOS.parent) + "/")
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(config.ConfigError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value) and "duration_s" in str(exc.value) and "-1" in str(exc.value)


def test_error_in_a_named_file_names_that_file(tmp_path):
    gains = tmp_path / "gains.yaml"
    gains.write_text("m_fx_kg: 10\n")
    text = (SCENARIOS / "short_drop_case_a.yaml").read_text().replace("../", str(SCENARIOS.parent) + "/")
    text = text.replace(f"gains: {SCENARIOS.parent}/gains/case_a.yaml", f"gains: {gains}")
    p = tmp_path / "s.yaml"
    p.write_text(text)
    with pytest.raises(config.ConfigError) as exc:
        load_scenario(p)
    # The naming file and key first (issue 21), then the named file and its problem.
    assert exc.value.path == str(p) and f"key 'gains' ({gains}): missing key 'm_fy_kg'" in str(exc.value)


def test_scenario_schema_lists_defaults():
    rows = {key: meaning for key, _, _, meaning in config.schema_rows(Scenario)}
    assert "(default 2)" in rows["substeps_per_tick"]
    assert "(default 0.05)" in rows["verdict.max_foot_lift_m"]


def test_simulate_command_writes_series_summary_and_figures(tmp_path, capsys, landing):
    out = tmp_path / "run"
    assert cli.main(["simulate", str(SCENARIOS / "short_drop_case_a.yaml"), "-o", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "verdict             SOFT" in printed and "x real time" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdict"] == "soft"
    series = report.read_series_csv(out / "series.csv")
    assert list(series)[:3] == ["t_s", "y_b_m", "dy_b_mps"] and "tau_knee_nm" in series
    ref = landing("short_drop_case_a").series
    for name in ("y_b_m", "y_f_m", "tau_hip_nm", "f_normal_n"):
        np.testing.assert_allclose(series[name], ref[name], rtol=1e-9, atol=1e-12)
    for fig in report.FIGURES:
        png = out / f"{fig}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_simulate_bad_scenario_exits_2(tmp_path, capsys):
    p = tmp_path / "s.yaml"
    p.write_text("lander: x\n")
    assert cli.main(["simulate", str(p), "-o", str(tmp_path / "o")]) == cli.EXIT_CONFIG
    assert "missing key" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def _scenario_copy(tmp_path, name="short_drop_case_a.yaml", **replace) -> pathlib.Path:
    """A shipped scenario in tmp_path with absolute paths to the files it names, lines replaced."""
    text = (SCENARIOS / name).read_text().replace("../", str(SCENARIOS.parent) + "/")
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return p


def test_foot_released_below_the_ground_is_refused_with_the_height_it_needs(tmp_path, capsys):
    p = _scenario_copy(tmp_path, **{"body_height_m: 0.8486": "body_height_m: 0.5"})
    with pytest.raises(config.ConfigError) as exc:
        load_scenario(p)
    (problem,) = exc.value.problems
    assert problem.startswith("initial: the foot starts at y_f = -0.3386 m") and "must exceed 0.8386 m" in problem
    assert cli.main(["simulate", str(p), "-o", str(tmp_path / "o"), "--no-progress"]) == cli.EXIT_CONFIG
    assert "not above the ground" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_a_duration_whose_series_would_not_fit_is_refused_before_allocating(tmp_path, capsys):
    p = _scenario_copy(tmp_path, **{"duration_s: 60.0": "duration_s: 1.0e5"})
    assert cli.main(["simulate", str(p), "-o", str(tmp_path / "o"), "--no-progress"]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert "duration_s: 100000 s would need a 12.7 GiB series" in err and "a sweep keeps no series" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("key", ["lander", "gains", "ground"])
def test_a_missing_named_file_names_the_key_and_the_path_it_resolved_to(tmp_path, key):
    p = _scenario_copy(tmp_path)  # the other files found, by absolute paths
    text = p.read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith(f"{key}:"))
    p.write_text(text.replace(line, f"{key}: ../nowhere/{key}.yaml"))
    with pytest.raises(config.ConfigError) as exc:
        load_scenario(p)
    assert exc.value.path == str(p)
    assert exc.value.problems == [f"key '{key}': '../nowhere/{key}.yaml' not found (looked for "
                                  f"{(tmp_path.parent / 'nowhere' / f'{key}.yaml').resolve()}; relative paths are "
                                  f"relative to the folder of the file that names it)"]


def test_check_and_schema_cover_scenarios_and_sweeps(tmp_path, capsys):
    sweeps = sorted(p for p in (SCENARIOS.parent / "sweeps").glob("*.yaml") if not p.stem.startswith("tripod_"))
    single = sorted(p for p in SCENARIOS.glob("*.yaml") if not p.stem.startswith("tripod_"))
    assert cli.main(["check", "scenario", *map(str, single)]) == 0
    assert cli.main(["check", "sweep", *map(str, sweeps)]) == 0
    assert cli.main(["check", "tripod-scenario", *map(str, sorted(SCENARIOS.glob("tripod_*.yaml")))]) == 0
    assert cli.main(["check", "envelope", *map(str, sorted((SCENARIOS.parent / "sweeps").glob("tripod_*.yaml")))]) == 0
    out = capsys.readouterr().out
    assert "case_b.yaml: ok (scenario: lander ../lander.yaml" in out and "m above ground at release" in out
    assert "figure2_map.yaml: ok (sweep: 150 gain sets x 11 velocities = 1650 landings)" in out
    bad = _scenario_copy(tmp_path, **{"body_height_m: 0.8486": "body_height_m: 0.5"})
    assert cli.main(["check", "scenario", str(bad)]) == cli.EXIT_CONFIG
    assert "not above the ground" in capsys.readouterr().err
    assert cli.main(["schema", "sweep"]) == 0
    rows = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines()[1:] if ln.strip()}
    assert "{name: number | {min, max, num, scale}}" in rows["gains"]
    assert "[-20, -0.001]" in rows["descent_velocities.start_mps"] and "gains.NAME.scale" in rows
    assert "PydanticUndefined" not in "".join(rows.values()) and "typing." not in "".join(rows.values())


def _folder(path: pathlib.Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(path.iterdir())}


@pytest.mark.parametrize("signal_exc, code", [(KeyboardInterrupt, cli.EXIT_INTERRUPTED),
                                              (cli.Terminated, cli.EXIT_TERMINATED)])
def test_interrupted_report_leaves_the_previous_run_whole(tmp_path, monkeypatch, capsys, signal_exc, code):
    p = _scenario_copy(tmp_path, **{"duration_s: 60.0": "duration_s: 1.0"})
    out = tmp_path / "run"
    assert cli.main(["simulate", str(p), "-o", str(out), "--no-progress"]) == 0
    before = _folder(out)
    p.write_text(p.read_text().replace("duration_s: 1.0", "duration_s: 2.0"))
    real = report.write_series_csv

    def cut_short(landing, path):  # a series half written, then the signal
        real(landing, path)
        path.write_bytes(path.read_bytes()[:1000])
        raise signal_exc

    monkeypatch.setattr(report, "write_series_csv", cut_short)
    assert cli.main(["simulate", str(p), "-o", str(out), "--no-progress"]) == code
    assert capsys.readouterr().err.strip().endswith(("interrupted", "terminated"))
    assert _folder(out) == before  # the first run, whole: nothing of the second
    assert sorted(q.name for q in tmp_path.iterdir()) == ["run", "s.yaml"]  # no staging folder left


def test_a_run_folder_holds_one_runs_files(tmp_path, capsys):
    p = _scenario_copy(tmp_path, **{"duration_s: 60.0": "duration_s: 1.0"})
    out = tmp_path / "run"
    assert cli.main(["simulate", str(p), "-o", str(out), "--no-progress"]) == 0
    assert {f"{k}.png" for k in report.FIGURES} <= set(_folder(out))
    assert cli.main(["simulate", str(p), "-o", str(out), "--no-progress", "--no-figures"]) == 0
    assert sorted(_folder(out)) == ["series.csv", "summary.json", "summary.txt"]  # no figures of the run before
    assert oct(out.stat().st_mode & 0o777) == oct(0o777 & ~current_umask())


@pytest.mark.parametrize("make, message", [
    (lambda d: (d / "o").write_text("a file"), "is not a folder"),
    (lambda d: ((d / "o").mkdir(), (d / "o" / "thesis.tex").write_text("mine")),
     "holds files a run does not write (thesis.tex)"),
    (lambda d: None, "cannot write in /proc/none"),
])
def test_an_unusable_output_folder_is_refused_before_the_run(tmp_path, monkeypatch, capsys, make, message):
    import firmware_sim.leg.simulate

    p = _scenario_copy(tmp_path)
    make(tmp_path)
    target = "/proc/none/o" if "proc" in message else str(tmp_path / "o")
    monkeypatch.setattr(firmware_sim.leg.simulate, "simulate", lambda *a, **k: pytest.fail("ran before refusing"))
    assert cli.main(["simulate", str(p), "-o", target, "--no-progress"]) == cli.EXIT_CONFIG
    assert message in capsys.readouterr().err
    if "thesis" in message:
        assert (tmp_path / "o" / "thesis.tex").read_text() == "mine"
