"""The wall time of the tests a change added, from the test command's JUnit files.

    git worktree add /tmp/base BASE && (cd /tmp/base && pytest --collect-only -q tests | grep :: > /tmp/base_ids.txt)
    bash tools/test.sh            # writes out/test-results/*.xml
    python tools/test_time_share.py --baseline-ids /tmp/base_ids.txt out/test-results/*.xml

Prints, per suite file, the total time, the time of the tests not in the baseline's collection (by
test id, parameters included), and their count."""
from __future__ import annotations

import argparse
import pathlib
import xml.etree.ElementTree as ET


def test_id(case: ET.Element) -> str:
    module = case.get("classname", "").replace(".", "/")
    return f"{module}.py::{case.get('name')}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-ids", type=pathlib.Path, required=True, help="pytest --collect-only -q at the base")
    ap.add_argument("junit", type=pathlib.Path, nargs="+", help="JUnit XML files of one run of the test command")
    args = ap.parse_args()
    base = {line.strip() for line in args.baseline_ids.read_text().splitlines() if "::" in line}
    for path in args.junit:
        cases = list(ET.parse(path).getroot().iter("testcase"))
        total = sum(float(c.get("time", 0)) for c in cases)
        new = [c for c in cases if test_id(c) not in base]
        new_s = sum(float(c.get("time", 0)) for c in new)
        print(f"{path.name}: {len(cases)} tests {total:.1f} s; added since the base: {len(new)} tests {new_s:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
