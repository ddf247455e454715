"""The verdict registry (firmware_sim/verdicts.py) is the one place verdicts are declared: every
consumer reads it, none spells a list of its own, and each knows every verdict of its kind."""
from __future__ import annotations

import ast
import pathlib
import types

import pytest

from firmware_sim.studies import envelope_figures

from firmware_sim.leg import landing

from firmware_sim.studies import landing_table

from firmware_sim.studies import robustness

from firmware_sim.studies import sweep_figures

from firmware_sim.tripod import landing as tripod_landing

from firmware_sim import verdicts

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_each_kind_judges_in_the_registrys_order_of_precedence():
    assert landing.VERDICTS == verdicts.LEG and tripod_landing.VERDICTS == verdicts.TRIPOD
    for kind in (verdicts.LEG, verdicts.TRIPOD):
        assert [verdicts.NAMES.index(n) for n in kind] == sorted(verdicts.NAMES.index(n) for n in kind)
        assert kind[-1] == verdicts.SOFT
    assert sorted(verdicts.TABLE_ORDER) == sorted(verdicts.NAMES) and verdicts.TABLE_ORDER[0] == verdicts.SOFT
    assert len({v.colour for v in verdicts.REGISTRY}) == len(verdicts.REGISTRY)  # no two drawn alike
    assert len({v.table for v in verdicts.REGISTRY}) == len(verdicts.REGISTRY)   # nor two in one table place


def _verdict_lists(path: pathlib.Path):
    """Literal tuples, lists, sets and dicts in a module that name two or more verdicts."""
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        items = node.keys if isinstance(node, ast.Dict) else node.elts if isinstance(
            node, (ast.Tuple, ast.List, ast.Set)) else None
        if items is None:
            continue
        names = {i.value for i in items if isinstance(i, ast.Constant) and i.value in verdicts.KNOWN}
        if len(names) >= 2:
            yield node.lineno, sorted(names)


@pytest.mark.parametrize("package", ["firmware_sim", "lander_rt", "tools", "benchmarks"])
def test_no_module_but_the_registry_spells_a_list_of_verdicts(package):
    found = {str(p.relative_to(ROOT)): list(_verdict_lists(p)) for p in sorted((ROOT / package).rglob("*.py"))
             if p.name != "verdicts.py" and "build" not in p.parts}
    assert {k: v for k, v in found.items() if v} == {}


def test_a_table_holds_every_verdict_and_nothing_else(tmp_path):
    path = tmp_path / "landings.csv"
    path.write_text("index,verdict\n" + "".join(f"{k},{name}\n" for k, name in enumerate(verdicts.NAMES)))
    assert [r["verdict"] for r in landing_table.read_table(path)] == list(verdicts.NAMES)
    path.write_text("index,verdict\n0,splendid\n")
    with pytest.raises(landing_table.TableError, match="'splendid' is not one a run gives"):
        landing_table.read_table(path)


def test_the_figures_draw_every_verdict_of_their_kind():
    assert list(sweep_figures.VERDICT_COLORS) == list(verdicts.LEG)
    assert list(envelope_figures.VERDICT_STYLE) == list(verdicts.TRIPOD)
    assert all(verdicts.COLOURS[n] for n in verdicts.TABLE_ORDER)


@pytest.mark.parametrize("kind, study_verdicts", [("leg", verdicts.table_order("leg")),
                                                  ("tripod", verdicts.table_order("tripod"))])
def test_a_studys_summary_counts_every_verdict_and_lists_the_worst_first(kind, study_verdicts):
    rows = [{"verdict": name, "soft": name == verdicts.SOFT, "saturated": False, "peak_tau_knee_nm": 1.0,
             "peak_tau_hip_nm": 1.0, "rise": 0.0, "max_foot_lift_m": 0.0, "draw": k}
            for k, name in enumerate(study_verdicts)]
    study = types.SimpleNamespace(verdicts=study_verdicts, rise_key="rise", drawn=lambda: [],
                                  config=types.SimpleNamespace(worst_cases=len(rows)))
    summary = robustness.candidate_summary(study, rows)
    assert summary["verdicts"] == {name: 1 for name in study_verdicts}
    worst = [c["verdict"] for c in summary["worst_cases"]]
    assert worst == sorted(worst, key=verdicts.severity) and verdicts.SOFT not in worst
    assert set(worst) == set(study_verdicts) - {verdicts.SOFT}


def test_every_verdict_has_a_meaning_and_a_kind():
    assert all(v.meaning and set(v.kinds) <= {"leg", "tripod"} and v.kinds for v in verdicts.REGISTRY)


def test_every_kinds_run_and_scenario_offer_the_one_interface():
    """Issue 22: fly_logged, Landing and the studies are typed against firmware_sim.runs, which each
    kind's run and loaded scenario offer; the keys both scenario kinds share are declared once."""
    from firmware_sim.leg.scenario import LandingScenario, Scenario, load_scenario
    from firmware_sim.leg.simulate import LockstepRun
    from firmware_sim.runs import LandingRun, LoadedLandingScenario
    from firmware_sim.tripod.landing import TripodRun
    from firmware_sim.tripod.scenario import TripodScenario, load_tripod_scenario

    scenarios = ROOT / "configs" / "scenarios"
    leg, tripod = load_scenario(scenarios / "case_a.yaml"), load_tripod_scenario(scenarios / "tripod_case_a.yaml")
    for sc, run in ((leg, LockstepRun(leg)), (tripod, TripodRun(tripod))):
        assert isinstance(run, LandingRun) and isinstance(sc, LoadedLandingScenario)
    shared = set(Scenario.model_fields) & set(TripodScenario.model_fields)
    assert shared - set(LandingScenario.model_fields) == {"initial", "verdict"}  # each kind's own form of them
    for kind in (Scenario, TripodScenario):  # declared in the base only, not again in a kind
        assert not set(LandingScenario.model_fields) & set(vars(kind).get("__annotations__", {})), kind
