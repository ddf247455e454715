"""The one cffi builder of the flight core (API, out-of-line mode).

``setup.py`` names ``ffibuilder`` in ``cffi_modules``; ``pip install .`` compiles
``lander_rt._core`` from ``csrc/``. The declarations given to cffi are the
public headers themselves, with preprocessor lines removed, so the Python
binding cannot drift from the C interface; API mode then has the C compiler
check every struct field and signature against the real headers.
"""
from __future__ import annotations

import pathlib
import re

from cffi import FFI

CSRC = pathlib.Path(__file__).resolve().parent.parent / "csrc"
HEADERS = ("lrt_model.h", "lrt_impedance.h", "lrt_supervisor.h", "lrt_tripod_lifecycle.h", "lrt_gain_schedule.h",
           "lrt_e2e.h", "lrt_codec.h")
SOURCES = ("lrt_model.c", "lrt_impedance.c", "lrt_supervisor.c", "lrt_tripod_lifecycle.c", "lrt_gain_schedule.c",
           "lrt_e2e.c", "lrt_codec.c")
# The core's flags in every build of it: this module, the ground module that runs the same law in its
# lockstep loop (firmware_sim/_build_plant.py), and the flight builds (csrc/Makefile), so that the node
# and the simulations compute the same doubles. -fno-math-errno: sqrt as one instruction, without the
# errno branch (the same IEEE result; the core never reads errno).
COMPILE_ARGS = ("-O2", "-std=c99", "-fno-math-errno")


def cdef_from_headers(paths) -> str:
    """The headers' declarations without ``#`` lines (cffi's cdef takes no preprocessor)."""
    text = "\n".join(pathlib.Path(p).read_text() for p in paths)
    return "\n".join(line for line in text.splitlines() if not re.match(r"\s*#", line))


ffibuilder = FFI()
ffibuilder.cdef(cdef_from_headers(CSRC / name for name in HEADERS))
ffibuilder.set_source(
    "lander_rt._core",
    "\n".join(f'#include "{name}"' for name in HEADERS),
    # Relative paths: setuptools builds from the project root.
    sources=[f"csrc/{name}" for name in SOURCES],
    # Every header, so that a changed header (lrt_bounds.h, regenerated) recompiles the sources.
    depends=sorted(f"csrc/{p.name}" for p in CSRC.glob("*.h")),
    include_dirs=["csrc"],
    extra_compile_args=list(COMPILE_ARGS),
    libraries=["m"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
