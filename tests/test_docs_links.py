"""The repository is self-contained: every .md file a file names exists in it, and nothing
points at a folder outside it (a shared folder beside the checkout) for the protocol or speed notes."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GENERATED = {"tables.md"}  # written by the report into reports/, not tracked
MD_NAME = re.compile(r"(?<![\w/.-])([\w./-]*[A-Za-z0-9_]\.md)\b")


def _tracked() -> list[Path]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [ROOT / p for p in out.splitlines() if p.endswith((".py", ".md", ".yaml", ".toml", ".j2", "Makefile"))]


def test_every_named_md_file_exists_in_the_repository():
    files = _tracked()
    names = {p.name for p in files if p.suffix == ".md"} | GENERATED
    missing = []
    for f in files:
        if not f.exists():
            continue
        for m in MD_NAME.finditer(f.read_text(errors="replace")):
            if Path(m.group(1)).name not in names:
                missing.append(f"{f.relative_to(ROOT)}: {m.group(1)}")
    assert missing == []


def test_nothing_points_outside_the_repository():
    outside = re.compile(r"\.\./" + "shared|shared/" + "paper")  # split: this file must not match itself
    bad = [f"{f.relative_to(ROOT)}" for f in _tracked() if f.exists() and outside.search(f.read_text(errors="replace"))]
    assert bad == []


def test_protocol_and_speed_notes_are_in_docs():
    for name in ("PROTOCOL.md", "CPU_PERF.md", "SIMULATOR.md"):
        assert (ROOT / "docs" / name).stat().st_size > 1000
