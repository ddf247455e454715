"""``lander-rt``: export-gains (header, CRC, atomic), torque, check, schema."""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import stat
import struct
import subprocess
import zlib

import pytest

from lander_rt import cli, config
from lander_rt.cfields import GAIN_FIELDS
from lander_rt.core import Controller, gains_crc32

CONFIGS = pathlib.Path(__file__).resolve().parents[2] / "configs"


def test_export_gains_header_values_and_crc(tmp_path, case_a):
    out = tmp_path / "lrt_gains.h"
    assert cli.main(["export-gains", str(CONFIGS / "gains" / "case_a.yaml"), "-o", str(out)]) == 0
    text = out.read_text()
    fields = dict(re.findall(r"\.(\w+) = ([0-9.eE+-]+)", text))
    assert fields == {f.c_name: repr(f.value(case_a)) for f in GAIN_FIELDS}  # every gain, by its C name
    values = [float(v) for v in fields.values()]
    crc = int(re.search(r"LRT_GAINS_CRC32 0x([0-9A-F]{8})u", text).group(1), 16)
    assert crc == zlib.crc32(struct.pack(f"<{len(values)}d", *values))  # independent of both implementations
    assert crc == gains_crc32(case_a)                      # the C core's lrt_gains_crc32


def test_export_gains_header_compiles_as_c99(tmp_path):
    cli.main(["export-gains", str(CONFIGS / "gains" / "case_b.yaml"), "-o", str(tmp_path / "lrt_gains.h")])
    src = tmp_path / "use.c"
    src.write_text('#include "lrt_gains.h"\nconst lrt_impedance_gains g = LRT_GAINS_INIT;\n'
                   "unsigned long crc(void) { return LRT_GAINS_CRC32; }\n")
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", str(src),
                    "-I", str(tmp_path), "-I", str(CONFIGS.parent / "csrc"), "-o", str(tmp_path / "use.o")],
                   check=True)


def test_bad_gains_file_fails_and_leaves_existing_header_untouched(tmp_path, capsys):
    out = tmp_path / "lrt_gains.h"
    out.write_text("previous header\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text((CONFIGS / "gains" / "case_a.yaml").read_text().replace("k_fy_npm: 8.0", "k_fy_npm: -8.0"))
    assert cli.main(["export-gains", str(bad), "-o", str(out)]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert str(bad) in err and "k_fy_npm" in err and "-8.0" in err
    assert out.read_text() == "previous header\n"
    assert {p.name for p in tmp_path.iterdir()} == {"lrt_gains.h", "bad.yaml"}  # no temp file left


def test_torque_command_matches_controller(capsys, lander, case_a):
    assert cli.main(["torque", "--lander", str(CONFIGS / "lander.yaml"), "--gains",
                     str(CONFIGS / "gains" / "case_a.yaml"), "--normal", "424.3", "--dq1", "0.1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ctl = Controller(lander, case_a)
    r = ctl.torque(*ctl.reference_pose, 0.1, 0.0, 424.3, 0.0)
    assert out["tau_hip_nm"] == r.tau_hip and out["tau_knee_nm"] == r.tau_knee
    assert out["status"] == ["OK"]


def test_torque_command_reports_status_names(capsys):
    assert cli.main(["torque", "--lander", str(CONFIGS / "lander.yaml"), "--q2", "0.0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == ["NEAR_SINGULAR"]


def test_check_command(tmp_path, capsys):
    assert cli.main(["check", "gains", *map(str, sorted((CONFIGS / "gains").glob("*.yaml")))]) == 0
    assert capsys.readouterr().out.count(": ok (gains)") >= 2
    bad = tmp_path / "g.yaml"
    bad.write_text("m_fx_kg: 1\n")
    assert cli.main(["check", "gains", str(bad)]) == cli.EXIT_CONFIG
    assert "missing key 'm_fy_kg'" in capsys.readouterr().err


def test_schema_command_lists_every_key(capsys):
    assert cli.main(["schema"]) == 0
    out = capsys.readouterr().out
    for kind, model in config.SCHEMAS.items():
        for key, unit, *_ in config.schema_rows(model):
            assert key in out


def test_console_script_is_installed():
    proc = subprocess.run(["lander-rt", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "export-gains" in proc.stdout


def _subcommands():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sorted(sub.choices.items())


@pytest.mark.parametrize("name, parser", _subcommands())
def test_every_option_of_every_subcommand_says_what_it_is_and_its_default(name, parser):
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        where = f"{name} {'/'.join(action.option_strings) or action.dest}"
        assert action.help and len(action.help) > 10, f"{where}: no help"
        if action.option_strings and not action.required:  # a flag says what happens without it
            assert "default" in action.help, f"{where}: its help does not say its default: {action.help!r}"


@pytest.mark.parametrize("option, value", [("--watchdog", "inf"), ("--peer-limit", "nan"), ("--peer-limit", "0"),
                                           ("--stale-budget", "0"), ("--stale-budget", "14")])
def test_node_refuses_unbounded_waits_and_budgets_in_one_line(capsys, option, value):
    rc = cli.main(["node", "--lander", str(CONFIGS / "lander.yaml"), "--gains", str(CONFIGS / "gains" / "case_a.yaml"),
                   "--interface", "virtual", "--channel", "refuse", option, value])
    err = capsys.readouterr().err
    assert rc == cli.EXIT_CONFIG and err.count("\n") == 1, err
    assert ("stale_budget_ticks" if option == "--stale-budget" else option[2:].replace("-", "_")) in err


def test_export_gains_output_respects_the_umask(tmp_path):
    header = tmp_path / "gains.h"
    for mask, mode in ((0o022, 0o644), (0o077, 0o600), (0o002, 0o664)):
        old = os.umask(mask)
        try:
            assert cli.main(["export-gains", str(CONFIGS / "gains" / "case_a.yaml"), "-o", str(header)]) == 0
        finally:
            os.umask(old)
        assert stat.S_IMODE(header.stat().st_mode) == mode


def test_defaults_are_the_shipped_configs_from_any_folder(tmp_path):
    """Installed, --lander and --gains default to the package's copies: no configs/ in the working folder."""
    proc = subprocess.run(["lander-rt", "torque", "--json"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    shipped = pathlib.Path(json.loads(proc.stdout)["gains"])
    assert shipped.parts[-4:] == ("lander_rt", "configs", "gains", "case_a.yaml")
    assert shipped.read_text() == (CONFIGS / "gains" / "case_a.yaml").read_text()  # the repository's file, shipped
    for rel in ("lander.yaml", "ground.yaml", "scenarios/case_a.yaml", "sweeps/figure2_map.yaml"):
        assert (shipped.parents[1] / rel).read_text() == (CONFIGS / rel).read_text()


def test_output_closed_by_its_reader_ends_quietly(tmp_path):
    proc = subprocess.run("lander-rt schema | head -1", shell=True, capture_output=True, text=True, cwd=tmp_path)
    assert proc.stdout == "# lander\n" and proc.stderr == ""


def test_check_of_a_ground_kind_names_the_extra_when_the_ground_side_cannot_load(monkeypatch, capsys):
    class Unloadable:  # the ground side's entry point, as an installation without it finds it
        name = "scenario"

        def load(self):
            raise ImportError("No module named 'firmware_sim._plant'")

    real = cli.entry_points
    monkeypatch.setattr(cli, "entry_points", lambda group: [Unloadable()] if group == cli.KINDS_GROUP else real(group=group))
    assert cli.main(["check", "scenario", str(CONFIGS / "scenarios" / "case_a.yaml")]) == cli.EXIT_CONFIG
    err = capsys.readouterr().err
    assert err.startswith("lander-rt check: scenario files need the ground side") and "lander_rt[sim]" in err
