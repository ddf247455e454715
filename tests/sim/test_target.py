"""The core executing on the emulated flight computer (issue 24, items 2, 3 and 5 in part):
firmware/'s image on QEMU's MPS2 AN500 (a Cortex-M7 with the double-precision FPU, hard-float ABI,
newlib), built from csrc/'s flight library with the flight build's flags, against the host: the law
on 340 000 inputs (a single-leg landing, each leg of a tilted tripod landing, random states across
the DBC's ranges and the guards) and its instructions per call; the supervisor, the gain schedule
(with the CRC-32s checked on board) and the tripod's lifecycle through 10^5 ticks each. Needs Debian's qemu-system-arm and the cross toolchain (tools/setup.sh
--test installs them): a missing tool fails here, it never skips."""
from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("target")
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "target_check.py"), "--random", "100000",
                           "--build", str(tmp / "build"), "--json", str(tmp / "report.json")],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode != 2, f"the target could not run here: {proc.stderr}"
    print(proc.stdout)
    figures = json.loads((tmp / "report.json").read_text())
    return {"code": proc.returncode, "build": tmp / "build", **figures}


def test_every_difference_between_the_target_and_the_host_is_libms(report):
    """With the target's sin and cos fed to the host's law (lrt_impedance_torque_at), every output is
    the target's to the bit: the target's arithmetic is the host's, and what differs is newlib's
    libm against glibc's, by at most one ulp."""
    sets = report["law"]
    assert report["code"] == 0
    assert sum(r["inputs"] for r in sets.values()) == 340_000
    for name, r in sets.items():
        assert r["left_with_the_targets_libm"] == 0, name
        assert r["status_differing"] == 0, name            # no guard or saturation flipped
        assert max(r["libm_largest_ulps"].values()) <= 1.0, name
        assert r["differing_without_a_libm_difference"] == 0, name


def test_the_comparison_sees_what_libm_changes_and_the_guards_are_reached(report):
    """Not a vacuous pass: the outputs do differ where newlib's sin or cos does (the law amplifies an
    ulp near zero torque), and the random states reach every guard and saturation bit."""
    sets = report["law"]
    assert all(r["libm_differing"] > 0 and r["outputs_differing"] > 0 for r in sets.values())
    statuses = sets["random, across the ranges and guards"]["statuses_seen"]
    assert len(statuses) >= 8 and 0 in statuses
    # the torques themselves agree far below the DBC's 0.002 N m resolution
    assert all(max(r["largest_differences"][f] for f in ("tau_hip", "tau_knee")) < 1e-6 for r in sets.values())


def test_the_flight_library_has_no_fused_multiply_add(report):
    """What makes the target's arithmetic the host's: -std=c99 keeps -ffp-contract=off, so the
    Cortex-M7's VFMA/VFMS/VFNMA/VFNMS are never emitted (the host's x86-64 build has none either)."""
    build = report["build"]
    dump = subprocess.run(["arm-none-eabi-objdump", "-d", str(build / "core" / "cortex-m7" / "liblrt.a")],
                          capture_output=True, text=True, check=True).stdout
    assert "vmul.f64" in dump  # double-precision code was disassembled
    assert not [line for line in dump.splitlines() if any(op in line for op in ("vfma", "vfms", "vfnma", "vfnms"))]


def test_the_supervisor_steps_on_the_target_as_on_the_host_byte_for_byte(report):
    """10^5 ticks of requests, stale and dead inputs, a silent peer, the law's status bits and joints
    at their limits: every lifecycle, command and state the same bytes; every lifecycle reached, and
    the faults the sequences provoke."""
    supervisor = report["supervisor"]
    assert report["code"] == 0
    assert supervisor["ticks"] == 100_000 and supervisor["ticks_differing"] == 0
    assert supervisor["lifecycles_seen"] == [0, 1, 2]
    assert set(supervisor["faults_seen"]) >= {0, 1, 2, 3, 4}  # stale, silent peer, non-finite, joint limit


def test_the_law_costs_about_a_thousand_instructions_on_the_target(report):
    """Measured, not estimated (issue 24, item 5): SysTick under QEMU's -icount shift=0 counts one per
    40 instructions; the law with its six sines and cosines from newlib is about 10^3 of them, the
    same for every recorded tick within a few counts."""
    sets = report["law"]
    for name, r in sets.items():
        i = r["instructions_per_call"]
        assert 400 <= i["median"] <= 4000 and i["max"] <= 2 * i["median"] + 400, (name, i)


def test_the_gain_schedule_and_the_crcs_a_flight_build_checks_are_the_hosts_on_the_target(report):
    """configs/schedules/case_a_bands.yaml's selector and touchdown latch through 10^5 ticks of flights,
    touchdowns and estimates of every kind: the same band and state bytes; and the gains' and the
    schedule's CRC-32 computed on board equal the host's (what lander-rt export-gains and
    export-schedule write beside the tables)."""
    schedule = report["schedule"]
    assert report["code"] == 0
    assert schedule["ticks"] == 100_000 and schedule["ticks_differing"] == 0
    assert schedule["bands_seen"] == [0, 1, 2] and set(schedule["flags_seen"]) >= {0, 1, 2}
    assert schedule["gains_crc32"]["target"] == schedule["gains_crc32"]["host"]
    assert schedule["schedule_crc32"]["target"] == schedule["schedule_crc32"]["host"]
    for key in ("controller_crc32", "supervisor_crc32", "tripod_lifecycle_crc32"):  # export-lander's, on board
        assert schedule[key]["target"] == schedule[key]["host"], key


def test_the_tripods_lifecycle_is_the_hosts_on_the_target_under_both_policies(report):
    """lrt_tripod_lifecycle_step through 50 000 ticks under isolate and 50 000 under all: every
    lifecycle, the six commands and the state the same bytes; INACTIVE, ACTIVE, FAULT and DEGRADED reached."""
    tripod = report["tripod_lifecycle"]
    assert report["code"] == 0
    assert tripod["ticks"] == 100_000 and tripod["ticks_differing"] == 0
    assert [p["policy"] for p in tripod["policies"]] == [0, 1]
    assert tripod["lifecycles_seen"] == [0, 1, 2, 3]


def test_the_laws_painted_stack_is_what_the_compiler_reports(report):
    """Issue 24, item 5: the deepest stack a call of the law took on the target, by painting 4 KiB
    below the stack pointer (newlib's sin and cos included), against the compiler's worst case along
    the call graph (-fstack-usage and -fcallgraph-info of the same cross build, tools/flight_report.py):
    never deeper than the report plus what sin and cos may add, and the report not a wild overestimate."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("flight_report", ROOT / "tools" / "flight_report.py")
    flight_report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(flight_report)
    reported = flight_report.stack_usage(report["build"] / "core" / "cortex-m7")["lrt_impedance_torque"]
    for name, r in report["law"].items():
        painted = r["stack_bytes_painted"]
        assert reported["worst_case_bytes"] - 128 <= painted <= reported["worst_case_bytes"] + 256, (name, painted,
                                                                                                  reported)


def test_e2e_profile_1_is_the_hosts_on_the_target(report):
    """lrt_e2e on 100 000 frames (the DBC's IDs and others, every length, lockstep epochs) and their
    counters (in sequence, repeated, jumping, 15, far outside; the check restarted with other windows):
    every CRC, verdict, reference, lost and resync count the same on the target as on the host."""
    e2e = report["e2e"]
    assert report["code"] == 0
    assert e2e["frames"] == 100_000 and e2e["frames_differing"] == 0
    assert e2e["verdicts_seen"] == [0, 4, 5, 8] and e2e["resyncs"] > 0


def test_the_frame_codec_is_the_hosts_on_the_target(report):
    """lrt_codec on 100 000 encodes and decodes over every message of the DBC (values inside, at the
    ends, on rounding ties, outside, NaN; frames with valid and wrong CRCs, of wrong lengths): every
    result, index, counter, frame byte and value bit the same on the target as on the host."""
    codec = report["codec"]
    assert report["code"] == 0
    assert codec["records"] == 100_000 and codec["records_differing"] == 0 and codec["messages"] == 12
    assert codec["results_seen"] == [0, 1, 2, 3]


def test_the_flight_loop_runs_its_ticks_in_time_on_the_target(report):
    """Issue 24, item 5: the image's flight loop (SysTick's interrupt every 1 ms, WFI in the slack)
    runs the law and the supervisor each tick for 2000 ticks of the Case A drop: no overrun, the work
    about 1250 instructions (about 0.1 % of the tick), the lifecycle and the law's status the host's
    on every tick, ACTIVE from the first ticks, the commands within libm's differences."""
    loop = report["flight_loop"]
    assert loop["ticks"] == 2000 and loop["period_instructions"] == 1_000_000
    assert loop["overruns"] == 0 and loop["first_overrun"] is None and loop["overrun_ticks"] == []
    assert 25 <= loop["median_work_counts"] <= 40 and loop["max_unstalled_work_counts"] <= 45   # counts of 40
    assert loop["lifecycle_or_status_differing"] == 0 and loop["lifecycles_seen"] == [0, 1]
    assert loop["largest_command_difference_nm"] < 1e-9


def test_the_flight_loop_reports_exactly_the_ticks_that_overran(report):
    """Overruns planted in 1000 ticks of 0.1 ms: every 37th tick stalled, alternately beyond its
    period (150 000 instructions of busy loop in a 100 000-instruction tick) and within it (50 000).
    The loop reports an overrun on each tick stalled beyond and on no other (the late tick after one
    starts at once and keeps its deadline), and the work it measured there spans the stall."""
    planted = report["planted_overruns"]
    assert planted["ticks"] == 1000 and planted["period_instructions"] == 100_000
    assert len(planted["planted_beyond_the_period"]) == 14 and len(planted["planted_within_the_period"]) == 13
    assert planted["overrun_ticks"] == planted["planted_beyond_the_period"]
    assert planted["overruns"] == 14 and planted["first_overrun"] == planted["planted_beyond_the_period"][0]
    assert 150_000 // 40 <= planted["worst_work_counts"] <= 160_000 // 40
    assert planted["lifecycle_or_status_differing"] == 0


@pytest.mark.parametrize("args, words", [
    (["--random", "0"], "outside [100, 1000000]"),
    (["--supervisor-ticks", "x"], "not a whole number"),
    (["--json", "/dev/null"], "character device"),
    (["--build", "/etc/passwd"], "not a folder"),
    (["--loop-ticks", "60001"], "outside [100, 60000]"),
])
def test_a_wrong_argument_is_one_line_and_runs_nothing(tmp_path, args, words):
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "target_check.py"), *args], capture_output=True,
                          text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert words in proc.stderr.strip().splitlines()[-1]  # one line says it (argparse prints its usage above)
