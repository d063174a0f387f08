"""The README's quick-profile numbers are the published results', not typed in by hand.

The published points (docs/results/quick-simulated/) are restored into a fresh store and the
report is compiled from it, as `make tables` would on a fresh checkout; the README's six tables,
its table 2 and its verdict table must then say what that report says."""
from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest

from benchmarks.readme_results import (DIGEST_KEY, FIGURE_NAMES, FIGURES, TABLES_END, TABLES_START, cells_digest,
                                       compile_published, figure_cells, published_tables)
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


def test_readme_six_tables_are_the_published_points(report):
    """Cell for cell, with each table's count of measured cells."""
    results, _ = report
    shown = README.split(TABLES_START, 1)[1].split(TABLES_END, 1)[0].strip()
    assert shown == published_tables(results)
    measured = results[results["paper_row"].astype(bool) & results["mean"].notna()]
    for table, n in measured.groupby("table").size().items():
        assert re.search(rf"^Table {table} \([^)]+\): {n} of \d+ cells measured$", shown, re.M), table


def test_readme_figures_show_the_published_points(report):
    """Each figure the README shows was drawn from exactly the cells the published points give now."""
    from PIL import Image

    results, _ = report
    for name in FIGURE_NAMES:
        assert f"](docs/results/figures/{name}.png)" in README, name
        shown = figure_cells(results, name)
        assert len(shown) and shown["mean"].notna().any(), name
        with Image.open(FIGURES / f"{name}.png") as png:
            assert png.text.get(DIGEST_KEY) == cells_digest(shown), (
                f"{name}.png shows other cells than the published points: run python -m benchmarks.readme_results --write")


def test_the_figures_digest_moves_with_any_shown_number(report):
    results, _ = report
    measured = results.index[results["mean"].notna()][0]
    for col, delta in (("mean", 0.01), ("std", 0.01), ("n", 1)):
        changed = results.copy()
        changed.loc[measured, col] += delta
        assert cells_digest(changed) != cells_digest(results), col
    assert cells_digest(results.copy()) == cells_digest(results)
    # the report's own cell-drawn figures, each with its cells named here
    from mrbench.report.build import accuracy_figures

    assert tuple(accuracy_figures(results.iloc[:0], "simulated", "quick", None)) == FIGURE_NAMES
    # every measured paper cell is in exactly one figure
    drawn = pd.concat([figure_cells(results, name) for name in FIGURE_NAMES])
    assert not drawn.index.duplicated().any()
    assert set(results.index[results["mean"].notna()]) <= set(drawn.index)


def test_published_tables_mark_what_is_missing():
    """A cell without a point shows the paper's value only; one with a point shows both."""
    from mrbench.report.paper import load_paper

    paper = load_paper()
    res = paper.assign(mean=float("nan"), paper=paper["accuracy"])
    one = (res["table"] == 1) & (res["modality"] == "force") & (res["value"] == "4")
    res.loc[one, "mean"] = 52.24
    text = published_tables(res)
    assert text.count("cells measured") == 6 and "Table 1 (stratified 6-fold CV): 1 of 49 cells measured" in text
    assert "| GAN F | — (62.1) | — (70.4) | 52.2 (72.2) | — (77.7) |" in text
    assert "Table 5 (stratified 6-fold CV): 0 of 28 cells measured" in text and "| GAN M | — (84.6) |" in text


def test_the_readme_writer_replaces_only_the_published_tables():
    from benchmarks.readme_results import replace_tables

    text = f"intro\n{TABLES_START}\n\nold grid\n\n{TABLES_END}\n\nkeep me\n"
    out = replace_tables(text, "new grid")
    assert out == f"intro\n{TABLES_START}\n\nnew grid\n\n{TABLES_END}\n\nkeep me\n"
    with pytest.raises(ValueError, match="lacks the lines"):
        replace_tables("intro without markers\n", "new grid")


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
