"""`lander-rt export-lander`: the lander file's controller (but its gains), supervisor and tripod
lifecycle as a C header with a CRC-32 each (issue 24, item 1's parameter export). The header compiles
under the flight build's warnings with `export-gains`'s, initializes the very lrt_controller the host's
core configures (byte for byte), passes the core's checks, and its CRC macros equal both the core's
CRC functions on the initialized structs and the host's Python (zlib) computation; the target check
computes them on the emulated board too (tests/sim/test_target.py)."""
from __future__ import annotations

import pathlib
import shutil
import subprocess

import pytest
import yaml

from lander_rt import c_headers, cli, config
from lander_rt.core import Controller, ffi, lib, supervisor_struct_values, tripod_lifecycle_struct_values

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"

CHECK_C = r"""
#include <stdio.h>
#include "lander.h"
#include "gains.h"
int main(void)
{
    const lrt_controller ctl = LRT_CONTROLLER_INIT(LRT_GAINS_INIT);
    const lrt_supervisor_config sup = LRT_SUPERVISOR_INIT;
    const lrt_tripod_lifecycle_config life = LRT_TRIPOD_LIFECYCLE_INIT;
    const unsigned char *b = (const unsigned char *)&ctl;
    size_t i;
    printf("%d %d %d %08X %08X %08X %08X %08X %08X\n", (int)lrt_controller_check(&ctl), (int)lrt_supervisor_check(&sup),
           (int)lrt_tripod_lifecycle_check(&life), (unsigned)lrt_controller_crc32(&ctl), (unsigned)LRT_CONTROLLER_CRC32,
           (unsigned)lrt_supervisor_config_crc32(&sup), (unsigned)LRT_SUPERVISOR_CRC32,
           (unsigned)lrt_tripod_lifecycle_config_crc32(&life), (unsigned)LRT_TRIPOD_LIFECYCLE_CRC32);
    for (i = 0; i < sizeof ctl; ++i) printf("%02x", b[i]);
    printf("\n");
    return 0;
}
"""


def a_lander(tmp: pathlib.Path) -> pathlib.Path:
    """The shipped lander with every choice the other way: the paper's literal force sign, the
    isolate policy, both latch flags set, another margin."""
    data = yaml.safe_load((CONFIGS / "lander.yaml").read_text())
    data["controller"]["force_convention"] = "paper_literal"
    data.setdefault("tripod_lifecycle", {})["leg_fault_policy"] = "isolate"
    data["supervisor"].update({"latch_torque_saturated": True, "latch_near_singular": True,
                               "joint_limit_margin_rad": 0.05})
    path = tmp / "other_lander.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("which", ["shipped", "other"])
def test_the_header_initializes_the_hosts_controller_and_its_crcs_are_the_cores(tmp_path, which):
    assert shutil.which("gcc"), "gcc missing: run tools/setup.sh"
    lander_path = CONFIGS / "lander.yaml" if which == "shipped" else a_lander(tmp_path)
    gains_path = CONFIGS / "gains" / "case_a.yaml"
    assert cli.main(["export-lander", str(lander_path), "-o", str(tmp_path / "lander.h")]) == 0
    assert cli.main(["export-gains", str(gains_path), "-o", str(tmp_path / "gains.h")]) == 0
    (tmp_path / "check.c").write_text(CHECK_C)
    exe = tmp_path / "check"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(ROOT / "csrc"),
                    "-I", str(tmp_path), str(tmp_path / "check.c"), *map(str, sorted((ROOT / "csrc").glob("*.c"))),
                    "-lm", "-o", str(exe)], check=True)
    first, second = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.splitlines()
    checks, crcs = first.split()[:3], [int(v, 16) for v in first.split()[3:]]
    assert checks == ["0", "0", "0"]
    lander = config.load_lander(lander_path)
    controller = Controller(lander, config.load_gains(gains_path))
    assert bytes.fromhex(second) == controller.struct_bytes()   # the same struct, padding included
    python = [c_headers.controller_crc32(lander), c_headers.supervisor_crc32(lander),
              c_headers.tripod_lifecycle_crc32(lander)]
    assert crcs == [python[0], python[0], python[1], python[1], python[2], python[2]]
    sup = ffi.new("lrt_supervisor_config *", supervisor_struct_values(lander.supervisor))
    life = ffi.new("lrt_tripod_lifecycle_config *", tripod_lifecycle_struct_values(lander.tripod_lifecycle))
    assert [lib.lrt_controller_crc32(controller._c), lib.lrt_supervisor_config_crc32(sup),
            lib.lrt_tripod_lifecycle_config_crc32(life)] == python
    text = (tmp_path / "lander.h").read_text()
    assert f"#define LRT_CONTROLLER_CRC32 0x{python[0]:08X}u" in text


def test_a_changed_parameter_changes_its_crc_and_only_its(tmp_path):
    shipped, other = config.load_lander(CONFIGS / "lander.yaml"), config.load_lander(a_lander(tmp_path))
    assert c_headers.controller_crc32(shipped) != c_headers.controller_crc32(other)        # the force sign
    assert c_headers.supervisor_crc32(shipped) != c_headers.supervisor_crc32(other)
    assert c_headers.tripod_lifecycle_crc32(shipped) != c_headers.tripod_lifecycle_crc32(other)
    same_controller = shipped.model_copy(update={"supervisor": other.supervisor})
    assert c_headers.controller_crc32(same_controller) == c_headers.controller_crc32(shipped)


def test_a_bad_lander_or_output_is_one_line(tmp_path, capsys):
    bad = yaml.safe_load((CONFIGS / "lander.yaml").read_text())
    bad["supervisor"]["stale_budget_ticks"] = 0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    assert cli.main(["export-lander", str(path), "-o", str(tmp_path / "x.h")]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert "stale_budget_ticks" in err and "Traceback" not in err and not (tmp_path / "x.h").exists()
    assert cli.main(["export-lander", str(CONFIGS / "lander.yaml"), "-o", "/dev/null"]) != 0
    assert "character device" in capsys.readouterr().err
