"""`python -m benchmarks.readme_results [--write]`: the README's six tables and verdict table, from the published points.

The README shows what the report says on the points published in docs/results/ (the ones any
checkout restores), not on whatever a maintainer's store holds. This restores them into a
throw-away store, compiles the report there (no figures, no MLflow run) and prints every
published cell in the paper's layout and the verdict table; `--write` puts both in place of the
README's and draws the report's accuracy figures of those cells into docs/results/figures/ (each
PNG names, in its metadata, a digest of the cells it shows). tests/test_readme_results.py fails
when any of them differs, so a new published point (or one that moves a verdict) is caught until
this is rerun.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import re
import tempfile
from pathlib import Path
from unittest.mock import patch

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
VERDICTS_START = "**The paper's claims at quick, as the report reads them**"
TABLES_START = "<!-- published tables: written by `python -m benchmarks.readme_results --write` -->"
TABLES_END = "<!-- end of the published tables -->"
FIGURES = ROOT / "docs" / "results" / "figures"
# Which cells each of the report's accuracy figures (`report.build.accuracy_figures`) draws.
FIGURE_CELLS = {
    "accuracy_vs_labeled_kfold6": lambda r: (r["axis"] == "labeled_pct") & (r["protocol"] == "kfold6"),
    "accuracy_vs_labeled_loo": lambda r: (r["axis"] == "labeled_pct") & (r["protocol"] == "loo"),
    "accuracy_vs_duration": lambda r: r["axis"].isin(["force_temperature_seconds", "contact_mic_seconds"]),
    "accuracy_vs_unlabeled": lambda r: r["axis"] == "unlabeled_per_class",
}
FIGURE_NAMES = tuple(FIGURE_CELLS)
DIGEST_KEY = "Description"  # the PNG text chunk that names the cells a figure shows


def compile_published(profile: str, source: str, out: Path):
    """Restore the published points of `profile` into the store the environment names and compile
    the report into `out`: (the restore's summary, the report's paths)."""
    from mrbench import published
    from mrbench.mlflow_store import MlflowStore
    from mrbench.report import compile_report

    # Without the fold runs and their epoch curves: the report never reads them, and they are most of the restore.
    summary = published.restore(MlflowStore(), published.folder_for(profile, source), log=lambda s: None,
                                curves=False, folds=False)
    paths = compile_report(out=out, profile=profile, source=source, log_to_mlflow=False, make_figures=False)
    return summary, paths


def compiled(profile: str = "quick", source: str = "simulated") -> tuple[pd.DataFrame, pd.DataFrame]:
    """(results, verdicts) of the report on the published points of `profile` alone, in a
    throw-away store."""
    from mrbench import published

    with tempfile.TemporaryDirectory(prefix="mrbench-readme-") as tmp:
        (Path(tmp) / "mlruns").mkdir()
        with patch.dict(os.environ, MLFLOW_TRACKING_URI=f"sqlite:///{tmp}/mlruns/mlflow.db", MRBENCH_HOME=tmp):
            os.environ.pop("MRBENCH_EXPERIMENT_ID", None)  # restored with the rest on the way out
            s, paths = compile_published(profile, source, Path(tmp) / "report")
            if s.stale or s.invalid:
                raise SystemExit(f"published points that do not restore under this checkout: {s.stale + s.invalid}; "
                                 f"delete those files from {published.folder_for(profile, source)}, rerun their "
                                 "points (make tables) and `make publish` before writing the README")
            return pd.read_csv(paths.results), pd.read_csv(paths.verdicts)


def replace_verdicts(readme: str, table: str) -> str:
    """`readme` with the table that follows VERDICTS_START replaced by `table`."""
    i = readme.index(VERDICTS_START)
    m = re.compile(r"^\|.*\|\n(?:\|.*\|\n)*", re.M).search(readme, i)
    if m is None:
        raise ValueError(f"no table after {VERDICTS_START!r} in the README")
    return readme[:m.start()] + table + "\n" + readme[m.end():]


def published_tables(results: pd.DataFrame) -> str:
    """Every paper cell of `results` in the paper's layout: 'measured (paper)', or '— (paper)' where
    no point is published; one line per table says how many of its cells are measured."""
    from mrbench.report.paper import AXIS_LABELS, PROTOCOL_LABELS, layouts, model_label, modality_short, value_key

    res = results.assign(value=results["value"].map(value_key)).set_index(["table", "model", "modality", "value"])
    out = []
    for table, layout in layouts().items():
        blocks, measured = [], 0
        cells = sum(len(b.rows) * len(b.columns) for b in layout.blocks)
        for block in layout.blocks:
            cols = [f"{v} %" if block.axis == "labeled_pct" else (f"{v} s" if block.axis.endswith("seconds") else v)
                    for v in block.columns]
            lines = [f"| {AXIS_LABELS[block.axis]} | " + " | ".join(cols) + " |", "|---|" + "---:|" * len(cols)]
            for model, _, modality in block.rows:
                tds = []
                for v in block.columns:
                    r = res.loc[(table, model, modality, v)]
                    measured += int(pd.notna(r["mean"]))
                    tds.append(f"{r['mean']:.1f} ({r['paper']:.1f})" if pd.notna(r["mean"]) else f"— ({r['paper']:.1f})")
                lines.append(f"| {model_label(model)} {modality_short(modality)} | " + " | ".join(tds) + " |")
            blocks.append("\n".join(lines))
        protocol = PROTOCOL_LABELS[layout.protocols[0]]
        out.append(f"Table {table} ({protocol}): {measured} of {cells} cells measured\n\n" + "\n\n".join(blocks))
    return "\n\n".join(out)


def cells_digest(results: pd.DataFrame) -> str:
    """sha256 of what the figures show (each cell's place, n, mean, std, paper), rounded so that
    recompiling the same published points gives the same digest."""
    cols = ["table", "model", "protocol", "modality", "axis", "value", "n", "mean", "std", "paper"]
    text = results[cols].to_csv(index=False, float_format="%.4f")
    return "published cells sha256:" + hashlib.sha256(text.encode()).hexdigest()


def figure_cells(results: pd.DataFrame, name: str) -> pd.DataFrame:
    """The rows of `results` that figure `name` draws (its stamp is their digest, so a new point
    restamps only the figure it appears in)."""
    return results[FIGURE_CELLS[name](results)]


def write_figures(results: pd.DataFrame, folder: Path = FIGURES) -> list[Path]:
    """The report's accuracy figures (tables 1-4 by labeled fraction, 5 by window, 6 by pool) of the
    published cells, as PNGs stamped with the `cells_digest` of the cells each draws."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mrbench.report.build import accuracy_figures

    pool = results.loc[FIGURE_CELLS["accuracy_vs_unlabeled"](results), "labeled_per_material"].dropna().unique()
    drawn = accuracy_figures(results, "simulated", "quick", int(pool[0]) if len(pool) == 1 else None)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in FIGURE_NAMES:
        if drawn[name] is None:
            continue
        paths.append(folder / f"{name}.png")
        drawn[name].savefig(paths[-1], dpi=90, metadata={DIGEST_KEY: cells_digest(figure_cells(results, name)),
                                                         "Software": None})
        plt.close(drawn[name])
    return paths


def replace_tables(readme: str, tables: str) -> str:
    """`readme` with what stands between TABLES_START and TABLES_END replaced by `tables`."""
    if TABLES_START not in readme or TABLES_END not in readme:
        raise ValueError(f"the README lacks the lines {TABLES_START!r} and {TABLES_END!r} around its published tables")
    head, rest = readme.split(TABLES_START, 1)
    return f"{head}{TABLES_START}\n\n{tables}\n\n{TABLES_END}{rest.split(TABLES_END, 1)[1]}"


def main(argv=None) -> None:
    from mrbench.report.tables import verdicts_table

    p = argparse.ArgumentParser(prog="python -m benchmarks.readme_results", description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="replace the README's published tables and verdict table")
    args = p.parse_args(argv)
    results, verdicts = compiled()
    tables, table = published_tables(results), verdicts_table(verdicts)
    if args.write:
        README.write_text(replace_verdicts(replace_tables(README.read_text(), tables), table))
        for path in write_figures(results):
            print(f"wrote {path.relative_to(ROOT)}")
        measured = int((results["paper_row"].astype(bool) & results["mean"].notna()).sum())
        print(f"wrote the published tables ({measured} of the paper's cells measured) and the verdict "
              f"table ({len(verdicts)} claims) into {README}")
    else:
        print(tables + "\n\n" + table)


if __name__ == "__main__":
    main()
