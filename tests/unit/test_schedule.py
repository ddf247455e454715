"""The gain schedule's file, its C header and CRC, and the core's selector seen from Python.

The selector and latch themselves are tested in C under the sanitizers (csrc/tests/test_core.c,
``test_gain_schedule``, run by tests/flight/test_flight_build.py); here: the file's schema, the
header a flight build compiles (its CRC recomputed by the core at run time equals the one the
header states and zlib's), and the band the core selects equals the file's own rule.
"""
from __future__ import annotations

import math
import pathlib
import re
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lander_rt import cli, config
from lander_rt.core import GainScheduler
from lander_rt.schedule import load_schedule, schedule_crc32

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCHEDULE = ROOT / "configs" / "schedules" / "case_a_bands.yaml"


@pytest.fixture(scope="module")
def scheduler():
    return GainScheduler(config.load_lander(ROOT / "configs" / "lander.yaml"), load_schedule(SCHEDULE))


def test_the_crc_is_the_same_in_c_in_zlib_and_in_the_header_and_a_c99_build_recomputes_it(tmp_path, scheduler):
    header = tmp_path / "lrt_schedule.h"
    assert cli.main(["export-schedule", str(SCHEDULE), "-o", str(header)]) == 0
    stated = int(re.search(r"LRT_SCHEDULE_CRC32 0x([0-9A-F]{8})u", header.read_text()).group(1), 16)
    assert stated == schedule_crc32(scheduler.schedule) == scheduler.crc32()
    src = tmp_path / "boot.c"
    src.write_text('#include <stdio.h>\n#include "lrt_schedule.h"\n'
                   "int main(void) { const lrt_gain_schedule s = LRT_SCHEDULE_INIT;\n"
                   '  printf("%08X %d\\n", (unsigned)lrt_schedule_crc32(&s), (int)s.n_bands);\n'
                   "  return lrt_schedule_crc32(&s) == LRT_SCHEDULE_CRC32 ? 0 : 1; }\n")
    exe = tmp_path / "boot"
    csrc = ROOT / "csrc"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", str(src),
                    str(csrc / "lrt_gain_schedule.c"), str(csrc / "lrt_impedance.c"), str(csrc / "lrt_model.c"),
                    "-I", str(tmp_path), "-I", str(csrc), "-lm", "-o", str(exe)], check=True)
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.split() == [f"{stated:08X}", "3"]


@settings(deadline=None, max_examples=200)
@given(v=st.one_of(st.floats(-3.0, 1.0), st.sampled_from([-1.5, -0.8, -0.4, -0.1, math.nan])))
def test_the_core_selects_the_band_the_file_says(scheduler, v):
    band, outside = scheduler.band_of(v)
    assert band == scheduler.schedule.band_of(v)
    e = scheduler.schedule.edges
    assert outside == (not (math.isfinite(v) and e[0] <= v < e[-1]))


@pytest.mark.parametrize("change, words", [
    (lambda d: d["bands"][1].update(from_mps=-0.7), ["bands[1]", "from_mps", "-0.7", "contiguous"]),
    (lambda d: d.update(default_band=3), ["default_band 3", "names no band"]),
    (lambda d: d["bands"][2].update(gains="missing.yaml"), ["bands[2].gains", "missing.yaml", "not found"]),
    (lambda d: d.update(touchdown_force_n=0.0), ["touchdown_force_n", "0.0"]),
    (lambda d: d.update(bands=[d["bands"][0]] * 9), ["bands", "at most 8"]),
])
def test_a_bad_schedule_is_one_line_naming_its_key(tmp_path, capsys, change, words):
    import yaml

    data = yaml.safe_load(SCHEDULE.read_text())
    for band in data["bands"]:
        band["gains"] = str((SCHEDULE.parent / band["gains"]).resolve())
    change(data)
    path = tmp_path / "schedule.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli.main(["check", "schedule", str(path)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert all(w in err for w in words) and "Traceback" not in err, err
    assert cli.main(["export-schedule", str(path), "-o", str(tmp_path / "h.h")]) == cli.EXIT_CONFIG
    assert not (tmp_path / "h.h").exists()


def test_the_latch_refuses_in_contact_and_counts(scheduler):
    s = GainScheduler(scheduler.controllers[0].lander, scheduler.schedule)
    assert s.step(0.0, True, True, -1.0) == 0 and s.counts["switches"] == 1
    for _ in range(3):
        s.step(100.0, True, True, -0.3)             # touchdown: requests for the slow band refused
    assert s.latched and s.band == 0 and s.counts["refused"] == 3
    assert s.controller is s.controllers[0]
