"""The documents cite what exists: every docs/model.md section the code cites, every test a document names."""
from __future__ import annotations

import pathlib
import re
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]


def tracked(*suffixes: str) -> list[pathlib.Path]:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    return [ROOT / f for f in files if f.endswith(suffixes) and (ROOT / f).is_file()]


def test_every_cited_section_of_the_model_exists():
    sections = set(re.findall(r"^## §(\d+) ", (ROOT / "docs" / "model.md").read_text(), re.M))
    cited = {}
    for path in tracked(".py", ".c", ".h", ".md", ".yaml"):
        for n in re.findall(r"docs/model\.md §(\d+)", path.read_text()):
            cited.setdefault(n, path.relative_to(ROOT))
    assert cited, "nothing cites docs/model.md"
    assert {n: p for n, p in cited.items() if n not in sections} == {}


def test_every_test_a_document_names_exists():
    named = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        current = None
        for file, name in re.findall(r"(tests/[\w/]+\.py)?::(test_\w+)", path.read_text()):
            current = file or current
            assert current is not None, f"{path.name}: ::{name} names no file"
            named.append((path.name, current, name))
    assert len(named) > 20
    missing = [(doc, f, n) for doc, f, n in named
               if not re.search(rf"^\s*def {n}\(", (ROOT / f).read_text(), re.M)]
    assert missing == []


def test_every_file_a_document_names_exists():
    """Links and backticked paths of the repository's rooms (not outputs under out/, not globs)."""
    rooms = ("csrc/", "lander_rt/", "firmware_sim/", "configs/", "tests/", "tools/", "benchmarks/", "docs/")
    missing = []
    for path in [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text()
        names = set(re.findall(r"\]\(([^)#\s]+)\)", text))
        names |= {m.split("::")[0] for m in re.findall(r"`([\w./-]+)`", text) if m.startswith(rooms)}
        for name in names:
            if "*" in name or name.startswith(("http", "out/")):
                continue
            target = (path.parent / name) if name.startswith(("../", "./")) or "/" not in name \
                else (ROOT / name if (ROOT / name).exists() else path.parent / name)
            if not target.exists():
                missing.append((path.name, name))
    assert missing == []
