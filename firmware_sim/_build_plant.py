"""The cffi builder of the ground-side plant module ``firmware_sim._plant`` (API mode).

It compiles the plant, the sensors and the lockstep loop (firmware_sim/csrc/)
together with the core's sources (csrc/), which the loop calls: the plant
reuses the core's model functions and the loop runs the core's law, all in C.
Never part of the flight build.
"""
from __future__ import annotations

import importlib.util
import pathlib

from cffi import FFI

ROOT = pathlib.Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("_lrt_build_core", ROOT / "lander_rt" / "_build_core.py")
_core_builder = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_core_builder)

HEADERS = [ROOT / "csrc" / h for h in _core_builder.HEADERS] + [
    ROOT / "firmware_sim" / "csrc" / "lrt_plant.h",
    ROOT / "firmware_sim" / "csrc" / "lrt_sim.h",
    ROOT / "firmware_sim" / "csrc" / "lrt_tripod.h",
    ROOT / "firmware_sim" / "csrc" / "lrt_tripod_sim.h",
]

ffibuilder = FFI()
ffibuilder.cdef(_core_builder.cdef_from_headers(HEADERS))
ffibuilder.set_source(
    "firmware_sim._plant",
    "".join(f'#include "{h.name}"\n' for h in HEADERS),  # every header its cdef declares
    sources=[f"csrc/{name}" for name in _core_builder.SOURCES]
    + ["firmware_sim/csrc/lrt_plant.c", "firmware_sim/csrc/lrt_sim.c", "firmware_sim/csrc/lrt_tripod.c",
       "firmware_sim/csrc/lrt_tripod_sim.c"],
    depends=sorted(str(p.relative_to(ROOT)) for d in ("csrc", "firmware_sim/csrc") for p in (ROOT / d).glob("*.h")),
    include_dirs=["csrc", "firmware_sim/csrc"],
    extra_compile_args=list(_core_builder.COMPILE_ARGS),  # the core's, for the core's sources and the plant's
    libraries=["m"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
