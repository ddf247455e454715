#!/usr/bin/env python3
"""Build the C core for the flight computer and report what a flight integrator checks.

    python tools/flight_report.py [--build DIR] [--json FILE]

Runs ``make -C csrc host cross`` (Cortex-M7, double-precision FPU, hard float),
then reports, from the cross-built objects:
  - symbols: every undefined symbol must be defined by the target's own libm
    or libgcc (the compiler's support routines), or be memcpy/memset; anything
    else (malloc, printf, ...) is a violation;
  - size: text/data/bss per object; data + bss must be 0 (no globals);
  - stack: each function's own frame (-fstack-usage) and the worst case along
    the call graph (-fcallgraph-info=su), library callees counted apart.
Exit status 1 on any violation. Needs gcc-arm-none-eabi and libnewlib-arm-none-eabi.
"""
from __future__ import annotations

import argparse
import json
import pathlib
import re
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
CROSS = "arm-none-eabi-"
ARCH = ["-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard", "-mthumb"]
ALWAYS_ALLOWED = {"memcpy", "memset", "memmove"}


def run(cmd: list[str], **kw) -> str:
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw).stdout


def require_toolchain() -> None:
    missing = [t for t in (CROSS + "gcc", CROSS + "nm", CROSS + "size") if shutil.which(t) is None]
    if missing:
        sys.exit(f"flight_report: missing {', '.join(missing)}: install Debian's gcc-arm-none-eabi "
                 "and libnewlib-arm-none-eabi (tools/test.sh does)")


def defined_symbols(archive: pathlib.Path) -> set[str]:
    out = run([CROSS + "nm", "--defined-only", "-g", str(archive)])
    return {line.split()[-1] for line in out.splitlines() if re.match(r"^[0-9a-f]+ [A-Za-z] ", line)}


def target_runtime() -> tuple[set[str], set[str]]:
    """Symbols defined by the target's libm and libgcc (for this multilib)."""
    libm = pathlib.Path(run([CROSS + "gcc", *ARCH, "-print-file-name=libm.a"]).strip())
    libgcc = pathlib.Path(run([CROSS + "gcc", *ARCH, "-print-libgcc-file-name"]).strip())
    if not libm.is_file():
        sys.exit(f"flight_report: no libm.a for {' '.join(ARCH)} ({libm}): install libnewlib-arm-none-eabi")
    return defined_symbols(libm), defined_symbols(libgcc)


def symbol_audit(objects: list[pathlib.Path]) -> dict:
    libm, libgcc = target_runtime()
    own: set[str] = set()
    undefined: set[str] = set()
    for obj in objects:
        own |= defined_symbols(obj)
        undefined |= {line.split()[-1] for line in run([CROSS + "nm", "-u", str(obj)]).splitlines() if line.strip()}
    external = sorted(undefined - own)
    return {
        "exported": sorted(own),
        "not_prefixed": sorted(s for s in own if not s.startswith("lrt_")),
        "from_libm": sorted(s for s in external if s in libm),
        "from_libgcc": sorted(s for s in external if s in libgcc and s not in libm),
        "violations": sorted(s for s in external if s not in libm and s not in libgcc and s not in ALWAYS_ALLOWED),
    }


def sizes(objects: list[pathlib.Path]) -> dict:
    table = {}
    for line in run([CROSS + "size", *map(str, objects)]).splitlines()[1:]:
        text, data, bss, _, _, name = line.split()
        table[pathlib.Path(name).name] = {"text": int(text), "data": int(data), "bss": int(bss)}
    table["total"] = {k: sum(v[k] for v in table.values()) for k in ("text", "data", "bss")}
    return table


def stack_usage(build: pathlib.Path) -> dict:
    frames: dict[str, dict] = {}
    for su in sorted(build.glob("*.su")):
        for line in su.read_text().splitlines():
            where, size, kind = line.rsplit("\t", 2)
            frames[where.rsplit(":", 1)[-1]] = {"bytes": int(size), "kind": kind}
    calls: dict[str, set[str]] = {}

    def bare(name: str) -> str:
        """A file-static function is "lrt_model.c:trig_of" in the call graph, "trig_of" in its .su."""
        return name.rsplit(":", 1)[-1]

    for ci in sorted(build.glob("*.ci")):
        for src, dst in re.findall(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', ci.read_text()):
            calls.setdefault(bare(src), set()).add(bare(dst))

    def worst(fn: str, path: tuple[str, ...]) -> tuple[int, list[str]]:
        if fn in path:
            raise RuntimeError(f"recursion: {' -> '.join(path + (fn,))}")
        own = frames[fn]["bytes"] if fn in frames else 0  # library callee: not ours to measure
        best, best_path = 0, []
        for callee in sorted(calls.get(fn, ())):
            total, p = worst(callee, path + (fn,))
            if total > best:
                best, best_path = total, p
        return own + best, [fn] + best_path

    report = {}
    for fn in sorted(frames):
        total, path = worst(fn, ())
        library = sorted({c for f in path for c in calls.get(f, ()) if c not in frames})
        report[fn] = {**frames[fn], "worst_case_bytes": total, "worst_path": path, "library_callees": library}
    return report


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", type=pathlib.Path, default=ROOT / "csrc" / "build")
    ap.add_argument("--json", type=pathlib.Path, default=None, help="also write the report as JSON")
    args = ap.parse_args()
    require_toolchain()
    build = args.build.resolve()
    subprocess.run(["make", "-s", "-C", str(ROOT / "csrc"), f"BUILD={build}", "host", "cross"], check=True)
    target = build / "cortex-m7"
    objects = sorted(target.glob("*.o"))
    report = {
        "target": " ".join(ARCH),
        "compiler": run([CROSS + "gcc", "--version"]).splitlines()[0],
        "symbols": symbol_audit(objects),
        "size": sizes(objects),
        "stack": stack_usage(target),
    }
    sym, size, stack = report["symbols"], report["size"], report["stack"]
    print(f"target     {report['target']} ({report['compiler']})")
    print(f"libm       {', '.join(sym['from_libm']) or '-'}")
    print(f"libgcc     {', '.join(sym['from_libgcc']) or '-'}")
    print(f"violations {', '.join(sym['violations']) or 'none'}")
    print("size (bytes)      text  data   bss")
    for name, s in size.items():
        print(f"  {name:<15} {s['text']:>5} {s['data']:>5} {s['bss']:>5}")
    print("stack (bytes)                        own  worst case  path (+ library callees)")
    for fn, s in stack.items():
        lib = f" (+ {', '.join(s['library_callees'])})" if s["library_callees"] else ""
        print(f"  {fn:<32} {s['bytes']:>5} {s['worst_case_bytes']:>8}    {' > '.join(s['worst_path'])}{lib}")
    problems = []
    if sym["violations"]:
        problems.append(f"symbols outside libm/libgcc: {sym['violations']}")
    if sym["not_prefixed"]:
        problems.append(f"exported symbols without the lrt_ prefix: {sym['not_prefixed']}")
    if size["total"]["data"] or size["total"]["bss"]:
        problems.append("data or bss is not empty: the core has global state")
    if any(s["kind"] != "static" for s in stack.values()):
        problems.append("a stack frame is not statically sized")
    if args.json:
        args.json.write_text(json.dumps({**report, "problems": problems}, indent=2))
    for p in problems:
        print(f"VIOLATION: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
