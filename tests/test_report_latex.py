"""tables.tex drops into a paper: it compiles with pdflatex on a single-column A4 page with
2 cm margins, with no overfull box, one caption per table and no doubled "Table N".

Skips where pdflatex is absent (`make test` installs Debian's texlive-latex-base and
texlive-latex-recommended, as it installs chromium). The cells are the paper's own layout
filled with wide worst-case numbers (every cell measured, marked, with its fold count).
"""
from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from mrbench.report.cells import build_cells
from mrbench.report.latex import document_latex
from mrbench.report.paper import layouts, load_paper
from mrbench.report.tables import Meta

PREAMBLE = r"""\documentclass{article}
\usepackage[a4paper,margin=2cm]{geometry}
\usepackage{booktabs,graphicx}
\begin{document}
\input{tables.tex}
\end{document}
"""


def _cells(varied_n: bool) -> pd.DataFrame:
    """Every paper cell measured: the widest text a cell can have (std, folds, a mark)."""
    paper = load_paper()
    runs = pd.DataFrame(columns=["run_id", "tables", "modality", "axis", "model", "protocol", "start_time"])
    cells = build_cells(runs, layouts(paper), paper, lambda r: pd.Series(dtype=float))
    rng = np.random.default_rng(0)
    cells["n"] = np.where(rng.random(len(cells)) < 0.5, 72, 6) if varied_n else 6
    cells["mean"] = cells["paper"] - rng.uniform(-20, 20, len(cells))
    cells["std"] = rng.uniform(0, 19.9, len(cells))
    cells["difference"] = cells["mean"] - cells["paper"]
    cells["mark"] = np.where(cells["model"] != "gan", "†", "")
    return cells


def _meta() -> Meta:
    return Meta(source="simulated", profile="smoke", commits=["0123456789abcdef-dirty"], uri="sqlite:///x.db",
                experiment="mrbench", generated="2026-12-15 20:00 UTC",
                notes=["a note with_underscores & 50 % signs"])


@pytest.mark.parametrize("varied_n", [False, True])
def test_tables_tex_compiles_without_overfull_boxes(tmp_path, varied_n):
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex not installed (apt-get install texlive-latex-base texlive-latex-recommended)")
    lays = layouts(load_paper())
    notes = {6: ["Pools: 1 labeled per material (the paper: 40); u = 40, 80 all use the same pool."]}
    (tmp_path / "tables.tex").write_text(document_latex(_cells(varied_n), lays, _meta(), notes), encoding="utf-8")
    (tmp_path / "doc.tex").write_text(PREAMBLE, encoding="utf-8")
    for _ in range(2):  # twice: the cross-reference to table 1 resolves on the second pass
        proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stdout[-3000:]
    log = (tmp_path / "doc.log").read_text(errors="replace")
    assert re.findall(r"Overfull \\[hv]box.*", log) == []
    assert "Float too large" not in log and "undefined references" not in log
    assert (tmp_path / "doc.pdf").stat().st_size > 5000


def test_captions_are_short_and_not_doubled():
    tex = document_latex(_cells(False), layouts(load_paper()), _meta())
    captions = re.findall(r"\\caption\{(.*)\}", tex)
    assert len(captions) == 6
    assert all(not c.startswith("Table") and len(c) < 200 for c in captions), captions
    assert tex.count("Nadeau-Bengio") == 1 and tex.count("Cells and marks as in Table~\\ref{tab:mrbench-1}") == 5
