"""The README's quick-profile numbers are the published results', not typed in by hand.

The published points (docs/results/quick-simulated/) are restored into a fresh store and the
report is compiled from it, as `make tables` would on a fresh checkout; the README's table 2 and
its verdict table must then say what that report says."""
from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from benchmarks.readme_results import compile_published
from mrbench.report.tables import verdicts_table

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
MODALITY = {"F+T": "force_temperature", "F+T+M": "force_temperature_contact_mic"}


@pytest.fixture(scope="module")
def report(tmp_path_factory, fresh_store):
    """(results, verdicts) of the report compiled from the published quick points alone."""
    tmp = tmp_path_factory.mktemp("readme")
    with pytest.MonkeyPatch.context() as mp:
        fresh_store(tmp, mp)
        s, paths = compile_published("quick", "simulated", tmp / "report")
        assert s.restored > 0 and not s.stale and not s.invalid, (s.stale, s.invalid)
    return pd.read_csv(paths.results), pd.read_csv(paths.verdicts)


def _section(start: str) -> str:
    """From `start` to the next bold-led paragraph or heading."""
    i = README.index(start)
    ends = [README.find(end, i + len(start)) for end in ("\n\n**", "\n#")]
    return README[i:min(e for e in ends if e >= 0)]


def _rows(text: str, first_cell: str) -> list[list[str]]:
    return [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in text.splitlines() if re.match(rf"\|\s*{first_cell}", line)]


def test_readme_table_2_is_the_published_points(report):
    results, _ = report
    t2 = results[(results.table == 2) & results["mean"].notna()]
    rows = _rows(_section("**Table 2 at the converged quick, measured end to end**"), "(SVM|MLP) ")
    assert len(rows) == 4
    for model, modality, *cells in rows:
        for pct, cell in zip((1, 2, 4, 8, 16, 50, 100), cells):
            (r,) = t2[(t2.model == model.lower()) & (t2.modality == MODALITY[modality])
                      & (t2.value.astype(float) == pct)].itertuples()
            assert cell == f"{r.mean:.1f} ({r.paper:.1f})", (model, modality, pct)


def test_readme_verdicts_are_the_published_points_verdicts(report):
    """Every row, word for word (`mrbench.report.tables.verdicts_table` renders it)."""
    _, verdicts = report
    section = _section("**The paper's claims at quick, as the report reads them**")
    shown = [line for line in section.splitlines() if line.startswith("|")]
    assert shown == verdicts_table(verdicts).splitlines()


def test_readme_headline_cell_is_the_published_points(report):
    results, _ = report
    cell = results[(results.modality == "force_temperature") & (results.protocol == "kfold6")
                   & (results.axis == "labeled_pct") & (results.value.astype(float) == 4) & results["mean"].notna()]
    rows = _rows(_section("**The headline cell at today's quick budgets**"), "(GAN|MLP|RBF SVM) ")
    assert len(rows) == 3
    for name, acc, interval, paper in rows:
        model = "svm" if "SVM" in name else name.split()[0].lower()
        (r,) = cell[cell.model == model].itertuples()
        assert (acc, interval, paper) == (f"{r.mean:.1f} ± {r.std:.1f} %", f"{r.ci95_low:.1f}-{r.ci95_high:.1f}",
                                          f"{r.paper:.1f}"), name


def test_the_readme_writer_replaces_only_the_verdict_table():
    from benchmarks.readme_results import VERDICTS_START, replace_verdicts

    text = f"intro\n\n{VERDICTS_START} words:\n\n| a | b |\n|---|---|\n| old | row |\n\n## Next\n| keep | me |\n"
    out = replace_verdicts(text, "| a | b |\n|---|---|\n| new | row |")
    assert "| new | row |" in out and "| old | row |" not in out and out.endswith("## Next\n| keep | me |\n")
    with pytest.raises(ValueError, match="no table after"):
        replace_verdicts(f"{VERDICTS_START} but no table\n", "| x |")
