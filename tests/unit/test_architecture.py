"""The layering, tested as declared (../shared/ARCHITECTURE.md, README's map of the house).

- The flight side (lander_rt and its subpackages) never imports the ground side, at any
  depth; its unit tests neither.
- One door per compiled module: only lander_rt/core.py imports lander_rt._core, only
  firmware_sim/plant/__init__.py imports firmware_sim._plant; on the ground side only the
  wrappers of C structs (the plants, sensors, each kind's landing and loop) touch ffi/lib.
- The ground side's subpackages in their order (GROUND_LAYERS): a module imports only from its
  own layer or those before it, and no module, counting every import statement (in functions and
  under TYPE_CHECKING too), is part of an import circle.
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
C_STRUCT_WRAPPERS = {"plant/__init__.py", "plant/sensors.py", "plant/tripod.py", "leg/landing.py", "leg/simulate.py",
                     "tripod/landing.py"}
# The ground side, lowest first: the base every room shares (the verdicts, figures' plotting, a run's
# folder, the interface every kind's run offers), the compiled plants, the single leg's landings, the tripod's (on the leg's), the studies and
# the bus emulator (neither imports the other), the command line.
GROUND_LAYERS = (
    {"verdicts", "plotting", "run_folder", "runs"},
    {"plant"},
    {"leg"},
    {"tripod"},
    {"studies", "emulator"},
    {"cli"},
)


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
    for package, compiled, door in ((FLIGHT, "lander_rt._core", "core.py"),
                                    (GROUND, "firmware_sim._plant", "plant/__init__.py")):
        importers = {p.relative_to(package).as_posix() for p in package.rglob("*.py") if compiled in imported_modules(p)}
        assert importers == {door}, (compiled, importers)


def _ground_modules() -> dict[str, pathlib.Path]:
    """firmware_sim's modules by dotted name (a package by its own name), its build scripts aside."""
    out = {}
    for path in sorted(GROUND.rglob("*.py")):
        if path.name.startswith("_build") or "csrc" in path.parts:
            continue
        parts = path.relative_to(GROUND.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def test_only_the_ground_sides_c_struct_wrappers_touch_ffi():
    wrappers = 0
    for name, path in _ground_modules().items():
        touches = {"firmware_sim.plant.ffi", "firmware_sim.plant.lib"} & imported_modules(path)
        if path.relative_to(GROUND).as_posix() in C_STRUCT_WRAPPERS:
            wrappers += 1
        else:
            assert not touches and "ffi." not in path.read_text(), name
    assert wrappers == len(C_STRUCT_WRAPPERS)


def _ground_imports() -> dict[str, set[str]]:
    """Each ground module -> the ground modules its import statements name (anywhere in the file)."""
    modules = _ground_modules()
    graph = {}
    for name, path in modules.items():
        named = set()
        for n in imported_modules(path):
            while n and n not in modules:  # firmware_sim.leg.landing.Landing -> firmware_sim.leg.landing
                n = n.rpartition(".")[0]
            if n and n != name and n != "firmware_sim":
                named.add(n)
        graph[name] = named
    return graph


def _layer(module: str) -> int:
    room = module.split(".")[1]
    found = [i for i, rooms in enumerate(GROUND_LAYERS) if room in rooms]
    assert found, f"{module}: in no layer of GROUND_LAYERS (a new room: place it there)"
    return found[0]


def test_the_ground_sides_rooms_import_only_their_own_layer_and_those_below():
    graph = _ground_imports()
    assert {"firmware_sim.leg.landing", "firmware_sim.tripod.landing", "firmware_sim.studies.engine"} <= set(graph)
    rooms = {a: _layer(a) for a in graph if a != "firmware_sim"}
    upward = {(a, b) for a in rooms for b in graph[a] if rooms[b] > rooms[a]}
    assert upward == set()
    sideways = {(a, b) for a in rooms for b in graph[a] if {a.split(".")[1], b.split(".")[1]} == {"studies", "emulator"}}
    assert sideways == set()


def test_no_ground_module_is_part_of_an_import_circle():
    import graphlib

    graph = _ground_imports()
    assert sum(len(deps) for deps in graph.values()) > 50  # (the graph is read: the ground imports itself a lot)
    graphlib.TopologicalSorter(graph).prepare()  # CycleError names the circle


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
