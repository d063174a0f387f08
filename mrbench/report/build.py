"""`compile_report`: the store -> the paper's tables, comparisons, verdicts and figures.

Reads the MLflow store alone (it runs nothing), writes reports/ (index.html, tables.md,
tables.tex, the CSVs, figures/) and logs the same files to MLflow in one run per (profile,
data source) tagged `mrbench.run_kind=report`, updated in place by every compile.
"""
from __future__ import annotations

import datetime as _dt
import functools
import logging
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from mrbench import provenance, tracking
from mrbench.report import collect, figures, html
from mrbench.report.cells import build_cells
from mrbench.report.compare import annotate, compare, with_paper_difference
from mrbench.report.notes import pool_labeled_count, precision_note, table_notes
from mrbench.report.paper import layouts, load_paper, model_label, modality_short
from mrbench.report.latex import document_latex
from mrbench.report.tables import Meta, document_markdown, results_frame
from mrbench.report.verdicts import verdicts

log = logging.getLogger(__name__)
PREFERRED_CONFUSION_MODALITY = "force_temperature_contact_mic"
SMOKE_NOTE = ("Pipeline check, not a result: the smoke profile runs tiny data, tiny networks and one epoch so "
              "the whole grid passes through the code in minutes; its numbers say nothing about the paper.")


@dataclass
class ReportPaths:
    """Where the report went: files under `out` and the MLflow run that holds copies."""

    out: Path
    markdown: Path
    latex: Path
    results: Path
    comparisons: Path
    verdicts: Path
    index: Path
    figures: list[Path] = field(default_factory=list)
    run_id: str | None = None
    notes: list[str] = field(default_factory=list)

    def files(self) -> list[Path]:
        return [self.index, self.markdown, self.latex, self.results, self.comparisons, self.verdicts, *self.figures]


def _label(c: pd.Series) -> str:
    return f"{model_label(c['model'])} {modality_short(c['modality'])} {c['value']}%"


def _per_object(store: collect.Store, cells: pd.DataFrame) -> pd.DataFrame:
    """Per held-out object accuracy of every measured leave-one-object-out cell (from folds.csv)."""
    parts = []
    loo = cells[(cells["protocol"] == "loo") & (cells["n"] > 0)].drop_duplicates("run_id")
    for _, c in loo.iterrows():
        f = collect.read_csv_artifact(store, c["run_id"], "folds.csv", keep_default_na=False)
        if f is None or "test_group" not in f:
            continue
        parts.append(pd.DataFrame({"run": _label(c), "object": f["test_group"].astype(str),
                                   "accuracy": f["accuracy"].astype(float)}))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=["run", "object", "accuracy"])


def _confusions(store: collect.Store, cells: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """For every (model, protocol): the measured labeled-fraction cell with the most labels,
    preferring all three modalities."""
    c = cells[(cells["axis"] == "labeled_pct") & (cells["n"] > 0)].copy()
    if c.empty:
        return []
    c["_pref"] = c["modality"] != PREFERRED_CONFUSION_MODALITY
    c["_x"] = -c["value"].astype(float)
    picks = c.sort_values(["_pref", "_x"]).drop_duplicates(["model", "protocol"]).sort_values(["protocol", "model"])
    out = []
    for _, p in picks.iterrows():
        cm = collect.read_csv_artifact(store, p["run_id"], "confusion.csv", index_col=0)
        if cm is not None:
            out.append((f"{_label(p)} ({p['protocol']})", cm))
    return out


def accuracy_figures(cells, source: str, profile: str, pool_labeled: int | None) -> dict:
    """The figures drawn from the cells alone (name -> figure, None where there is nothing to
    draw); the README draws these from the published points too (benchmarks/readme_results.py)."""
    return {
        "accuracy_vs_labeled_kfold6": figures.labeled_fraction(cells, "kfold6", source, profile),
        "accuracy_vs_labeled_loo": figures.labeled_fraction(cells, "loo", source, profile),
        "accuracy_vs_duration": figures.durations(cells, source, profile),
        "accuracy_vs_unlabeled": figures.unlabeled_pool(cells, source, profile, pool_labeled),
    }


def _figures(store, cells, folder: Path, source: str, profile: str, pool_labeled: int | None) -> list[Path]:
    made = {
        **accuracy_figures(cells, source, profile, pool_labeled),
        "loo_per_object": figures.loo_objects(_per_object(store, cells), source, profile),
        "confusion_matrices": figures.confusions(_confusions(store, cells), source, profile),
    }
    paths = []
    for name, fig in made.items():
        if fig is not None:
            paths += figures.save(fig, folder, name)
    return paths


def _report_run(store: collect.Store, meta: Meta) -> str:
    """The one report run of (profile, data source): found and reused, else created."""
    c = store.client
    found = c.search_runs([store.experiment_id], filter_string=(
        f"tags.`{tracking.RUN_KIND_TAG}` = 'report' and tags.profile = '{meta.profile}' "
        f"and tags.`data.source` = '{meta.source}'"), order_by=["attributes.start_time ASC"], max_results=1)
    if found:
        return found[0].info.run_id
    return c.create_run(store.experiment_id, run_name=f"report {meta.profile} {meta.source}", tags={
        tracking.RUN_KIND_TAG: "report", "profile": meta.profile, "data.source": meta.source}).info.run_id


def _log_run(store: collect.Store, paths: ReportPaths, meta: Meta, n_runs: int) -> str:
    """Log the report's files to its run (same paths each time: a compile replaces them)."""
    c = store.client
    run_id = _report_run(store, meta)
    c.update_run(run_id, status="RUNNING")
    for k, v in {"git.commit": provenance.git_commit(), "report.run_commits": meta.commit_text,
                 "report.grid_runs": str(n_runs), "report.compiled": meta.generated}.items():
        c.set_tag(run_id, k, v)
    try:
        for p in paths.files():
            c.log_artifact(run_id, str(p), "figures" if p.parent.name == "figures" else None)
    except Exception:
        c.set_terminated(run_id, "FAILED")
        raise
    c.set_terminated(run_id, "FINISHED")
    return run_id


def compile_report(experiment: str = "mrbench", out: str | Path = "reports", profile: str | None = None,
                   source: str | None = None, tracking_uri: str | None = None, log_to_mlflow: bool = True,
                   reference: str = "gan", make_figures: bool = True, ui_url: str | None = None) -> ReportPaths:
    """Compile the report from the store alone and return where it was written.

    `profile` / `source` pick the slice of the store (default: the one with the most finished
    runs); `reference` is the model the others are tested against; `make_figures=False` writes
    the tables only (a few seconds faster); `ui_url` (else $MRBENCH_UI_URL) is the MLflow UI
    whose runs the page's cells link to.
    """
    store = collect.open_store(experiment, tracking_uri)
    runs, notes = collect.choose_slice(collect.grid_runs(store), profile, source)
    prof, src = runs["profile"].iloc[0], runs["source"].iloc[0]
    paper = load_paper()
    lays = layouts(paper)
    folds = functools.lru_cache(maxsize=None)(functools.partial(collect.fold_accuracies, store))

    cells = build_cells(runs, lays, paper, folds)
    cells["data_source"] = cells["data_source"].fillna(src)
    cells["profile"] = cells["profile"].fillna(prof)
    if not (cells["n"] > 0).any():
        raise collect.ReportError(f"the {len(runs)} finished run(s) with profile={prof} source={src} in "
                                  f"{store.uri} fill none of the paper's tables (no `tables` tag naming 1-6); "
                                  f"{collect.FILL_HINT}")
    placed = set(cells["run_id"].dropna())
    unplaced = runs[~runs["run_id"].isin(placed)]
    if len(unplaced):
        untagged = int((unplaced["tables"].map(len) == 0).sum())
        notes.append(f"{len(unplaced)} finished run(s) of this slice are not in any table: {untagged} without a "
                     f"`tables` tag (run outside a table's sweep), {len(unplaced) - untagged} superseded by a newer "
                     "run of the same cell")
    several = cells[cells["runs_found"] > 1]
    if len(several):
        which = "; ".join(f"table {r.table} {r.model} {r.modality} {r.value} ({r.runs_found} runs)"
                          for r in several.head(5).itertuples())
        more = f" and {len(several) - 5} more" if len(several) > 5 else ""
        notes.append(f"{len(several)} cell(s) had several finished runs (e.g. rerun with force=true): {which}{more}; "
                     "the newest was used (its run id is in results.csv, `runs_found` counts them)")
    comparisons = with_paper_difference(compare(runs, cells["run_id"].dropna(), folds, reference), cells)
    cells = annotate(cells, comparisons)
    verdict = verdicts(cells, comparisons, runs, prof)

    used = runs[runs["run_id"].isin(set(cells["run_id"].dropna()))]
    restored = used[used["restored_from"] != ""]
    if len(restored):
        days = sorted(set(restored["measured_at"].str[:10]) - {""})
        cpus = sorted(set(used["cpu"]) - {""})
        notes.append(f"{len(restored)} of the {len(used)} runs shown were restored from published results "
                     f"({', '.join(sorted({r.split('/')[0] for r in restored['restored_from']}))}, measured "
                     f"{days[0] if days else '?'}{' to ' + days[-1] if len(days) > 1 else ''}), the rest measured "
                     f"in this store; CPUs: {', '.join(cpus) or 'not recorded'}")
    trained_in = precision_note(used)
    if trained_in:
        notes.append(trained_in)
    meta = Meta(source=src, profile=prof, commits=sorted(set(used["git_commit"]) - {""}), uri=store.uri,
                experiment=experiment, generated=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                notes=notes)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = ReportPaths(out, out / "tables.md", out / "tables.tex", out / "results.csv", out / "comparisons.csv",
                        out / "verdicts.csv", out / "index.html", notes=notes)
    per_table = table_notes(cells, used, sorted(lays))
    if prof == "smoke":  # every table says what smoke numbers are, wherever it is read
        for t in per_table:
            per_table[t].insert(0, SMOKE_NOTE)
    pool_labeled = pool_labeled_count(cells, used)
    paths.figures = _figures(store, cells, out / "figures", src, prof, pool_labeled) if make_figures else []
    pngs = [p.relative_to(out).as_posix() for p in paths.figures if p.suffix == ".png"]
    paths.markdown.write_text(document_markdown(cells, comparisons, verdict, lays, meta, pngs, per_table),
                              encoding="utf-8")
    paths.latex.write_text(document_latex(cells, lays, meta, per_table), encoding="utf-8")
    html.write(paths.index, cells=cells, verdicts=verdict, layouts=lays, meta=meta, notes=per_table,
               figures=paths.figures, experiment_id=store.experiment_id, base_url=html.ui_url(ui_url),
               comparisons=comparisons)
    results_frame(cells).to_csv(paths.results, index=False)
    comparisons.to_csv(paths.comparisons, index=False)
    verdict.to_csv(paths.verdicts, index=False)
    if log_to_mlflow:
        paths.run_id = _log_run(store, paths, meta, len(used))
    return paths
