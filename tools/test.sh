#!/usr/bin/env bash
# Set up everything the tests need, then run every test:
#   1. the main suite (pytest -m "not vcan"): unit, flight build, simulation, HIL on the
#      virtual bus, the real-time 1 kHz landing on the virtual bus;
#   2. the vcan HIL suite (pytest -m vcan) over SocketCAN, two processes: natively where
#      this kernel has vcan, else in a VM (tools/vcan_vm.sh boots one);
#   3. a tally of both with each suite's wall time, naming what could not run here.
# Extra arguments go to the main suite's pytest. Exit status 0 only if both suites ran
# and passed.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash tools/setup.sh --test
export PATH="$PWD/.venv/bin:$PATH"
results=out/test-results
rm -rf "$results"
mkdir -p "$results"

# Run from the repository root against the installed package: the pytest entry point
# (unlike `python -m pytest`, which adds the working directory) puts tests/,
# not the root, on sys.path, so lander_rt comes from .venv with its compiled core.
set +e
t0=$(date +%s)
.venv/bin/pytest -p no:cacheprovider -m "not vcan" --junitxml "$results/main.xml" "$@"
main_rc=$?
t1=$(date +%s)
LRT_VCAN_RESULTS="$PWD/$results/vcan" bash tools/vcan_vm.sh
vcan_rc=$?
t2=$(date +%s)
set -e

# The tests that need real time on native vcan (marked native_realtime): named when not run here.
native_realtime=$(.venv/bin/pytest -p no:cacheprovider --collect-only -q -m native_realtime tests/hil 2>/dev/null \
                  | grep '::' || true)

LRT_NATIVE_REALTIME="$native_realtime" \
.venv/bin/python - "$results" "$main_rc" "$vcan_rc" "$((t1 - t0))" "$((t2 - t1))" <<'PY'
import os, pathlib, sys, xml.etree.ElementTree as ET
results, main_rc, vcan_rc = pathlib.Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
wall = {"main": int(sys.argv[4]), "vcan": int(sys.argv[5])}
totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
ok = True
for name, path in (("main", results / "main.xml"), ("vcan", results / "vcan" / "junit.xml")):
    if not path.is_file():
        print(f"suite {name}: DID NOT RUN (no {path})")
        ok = False
        continue
    suite = ET.parse(path).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    counts = {k: int(suite.get(k, 0)) for k in totals}
    for k in totals:
        totals[k] += counts[k]
    where = (results / "vcan" / "where").read_text().strip() if name == "vcan" else "native"
    print(f"suite {name} ({where}): {counts['tests']} tests, {counts['failures']} failures, "
          f"{counts['errors']} errors, {counts['skipped']} skipped, {wall[name]} s wall"
          + (" (VM boot and apt included)" if where == "vm" else ""))
    if counts["tests"] == 0 or counts["skipped"]:
        print(f"suite {name}: ran no test or skipped some: that is not a pass")
        ok = False
where = (results / "vcan" / "where").read_text().strip() if (results / "vcan" / "where").exists() else "?"
if where != "native":
    names = os.environ["LRT_NATIVE_REALTIME"].split()
    if not names:
        print("the native_realtime tests could not be listed: that is not a pass")
        ok = False
    for name in names:
        print(f"NOT RUN here: {name} (needs a kernel with vcan: the emulated VM falls ~1.6 ms per tick "
              f"behind at 1 kHz)")
ok = ok and main_rc == 0 and vcan_rc == 0
failed = totals["failures"] + totals["errors"]
passed = totals["tests"] - failed - totals["skipped"]
print(f"total: {passed} passed, {failed} failed")
sys.exit(0 if ok and failed == 0 else 1)
PY
