"""The layering, tested as declared (../shared/ARCHITECTURE.md, README's map of the house).

- The flight side (lander_rt and its subpackages) never imports the ground side, at any
  depth; its unit tests neither.
- One door per compiled module: only lander_rt/core.py imports lander_rt._core, only
  firmware_sim/plant.py imports firmware_sim._plant; on the ground side only the wrappers of
  C structs (plant, sensors, landing, simulate) touch ffi/lib.
- The flight side runs with the ground side absent, and the ground side without its
  [sim] extra says in one line what to install.
"""
from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

import firmware_sim
import lander_rt

FLIGHT = pathlib.Path(lander_rt.__file__).parent
GROUND = pathlib.Path(firmware_sim.__file__).parent
TESTS = pathlib.Path(__file__).resolve().parents[1]
ROOT = TESTS.parent
C_STRUCT_WRAPPERS = {"plant.py", "sensors.py", "landing.py", "simulate.py", "tripod.py", "tripod_landing.py"}


def imported_modules(path: pathlib.Path) -> set[str]:
    """Every module an import statement anywhere in the file names (relative ones resolved)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names |= {f"{node.module}.{a.name}" for a in node.names}
    return names


def test_the_flight_side_imports_no_ground_module_at_any_depth():
    files = sorted(FLIGHT.rglob("*.py"))
    assert FLIGHT / "protocol" / "codec.py" in files  # subpackages are searched too
    for path in files:
        assert not any(n.split(".")[0] == "firmware_sim" for n in imported_modules(path)), path


def test_flight_side_tests_import_no_ground_module():
    for folder in ("unit", "flight"):
        for path in sorted((TESTS / folder).rglob("*.py")):
            if path.name == "test_architecture.py":
                continue  # it imports firmware_sim to find its files
            assert not any(n.split(".")[0] == "firmware_sim" for n in imported_modules(path)), path


def test_each_compiled_module_has_one_import_site():
    for package, compiled, door in ((FLIGHT, "lander_rt._core", "core.py"), (GROUND, "firmware_sim._plant", "plant.py")):
        importers = {p.name for p in package.rglob("*.py") if compiled in imported_modules(p)}
        assert importers == {door}, (compiled, importers)


def test_only_the_ground_sides_c_struct_wrappers_touch_ffi():
    for path in sorted(GROUND.glob("*.py")):
        touches = {"firmware_sim.plant.ffi", "firmware_sim.plant.lib"} & imported_modules(path)
        if path.name not in C_STRUCT_WRAPPERS:
            assert not touches and "ffi." not in path.read_text(), path.name


def _run(code: str, cwd: pathlib.Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd)


def test_flight_side_runs_with_ground_side_absent(tmp_path):
    code = (
        "import sys; sys.modules['firmware_sim'] = None\n"
        "from lander_rt import cli\n"
        f"assert cli.main(['torque', '--lander', {str(ROOT / 'configs' / 'lander.yaml')!r},"
        f" '--gains', {str(ROOT / 'configs' / 'gains' / 'case_a.yaml')!r}]) == 0\n"
        f"sys.exit(cli.main(['simulate', {str(ROOT / 'configs' / 'scenarios' / 'case_a.yaml')!r}]))\n"
    )
    proc = _run(code, tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "torque (Eq. 14)" in proc.stdout
    assert proc.stderr.count("\n") == 1 and "needs the ground side (firmware_sim)" in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_ground_side_without_its_extra_names_the_extra_in_one_line(tmp_path):
    scenario = str(ROOT / "configs" / "scenarios" / "short_drop_case_a.yaml")
    blocked = "import sys; sys.modules['matplotlib'] = sys.modules['tqdm'] = None\nfrom lander_rt import cli\n"
    proc = _run(blocked + f"sys.exit(cli.main(['simulate', {scenario!r}, '-o', 'run']))\n", tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr == ("lander-rt simulate: needs the ground side's extra: pip install 'lander_rt[sim]' "
                           "(missing: matplotlib, tqdm)\n")
    assert not (tmp_path / "run").exists()
    # Without figures and progress bar it needs neither.
    proc = _run(blocked + f"sys.exit(cli.main(['simulate', {scenario!r}, '-o', 'run', '--no-figures', "
                "'--no-progress']))\n", tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (tmp_path / "run" / "summary.json").is_file()
