"""MISRA C:2012 on the flight core (issue 24, item 6): cppcheck's MISRA addon on csrc/*.c finds
nothing but the rules docs/flight-build.md deviates, each with its reason, and its table of
findings per rule is tools/misra_check.py --table's. Needs Debian's cppcheck (tools/setup.sh --test
installs it); a missing cppcheck fails, never skips."""
from __future__ import annotations

import importlib.util
import pathlib
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOOL = ROOT / "tools" / "misra_check.py"


def _load():
    spec = importlib.util.spec_from_file_location("misra_check", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


misra = _load()


def test_cppcheck_is_installed():
    assert shutil.which("cppcheck"), "cppcheck missing: run tools/setup.sh --test (it installs it)"


def test_every_finding_is_of_a_deviated_rule_and_every_deviation_is_needed():
    out = subprocess.run([sys.executable, str(TOOL)], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "every one deviated" in out.stdout


def test_the_docs_table_is_the_tools():
    rows = misra.findings()
    counts = misra.per_rule(rows)
    devs = misra.deviations()
    docs = (ROOT / "docs" / "flight-build.md").read_text()
    for row in misra.table(counts, devs):
        assert row in docs, f"docs/flight-build.md's MISRA table is stale; tools/misra_check.py --table gives: {row}"
    assert set(devs) == set(counts)
    assert all(d["reason"].strip() and not d["reason"].startswith("TODO") for d in devs.values())


def test_a_finding_of_a_rule_not_deviated_and_a_stale_deviation_fail_the_check(tmp_path, monkeypatch, capsys):
    """The check's teeth: docs without the 12.1 row leave its findings undeviated; docs with a row no
    finding needs carry a stale deviation. Either exits 1 and names it."""
    docs = misra.DOCS.read_text()
    row = next(line for line in docs.splitlines() if line.startswith("| 12.1 |"))
    monkeypatch.setattr(sys, "argv", ["misra_check.py"])
    without = tmp_path / "without.md"
    without.write_text(docs.replace(row + "\n", ""))
    monkeypatch.setattr(misra, "DOCS", without)
    assert misra.main() == 1
    assert "misra-c2012-12.1: no deviation in docs/flight-build.md" in capsys.readouterr().out
    stale = tmp_path / "stale.md"
    stale.write_text(docs + "\n| 99.9 | Required | 1 | planted |\n")
    monkeypatch.setattr(misra, "DOCS", stale)
    assert misra.main() == 1
    assert "rule 99.9: deviated in docs/flight-build.md, but no finding needs it now" in capsys.readouterr().out
