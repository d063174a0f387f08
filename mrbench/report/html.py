"""reports/index.html: the six tables, verdicts and figures on one self-contained page.

Rendered with Jinja2 from `templates/index.html.j2` (package data): CSS inline and figures
inlined as base64 PNG, so the page opens over file:// with no network. A cell links to its
MLflow run when a tracking UI address is known (`--ui-url` / MRBENCH_UI_URL).
"""
from __future__ import annotations

import base64
import os
from importlib import resources
from pathlib import Path

import pandas as pd
from jinja2 import Environment, StrictUndefined, select_autoescape

from mrbench.report.cells import CI_METHOD
from mrbench.report.compare import BETTER, WORSE
from mrbench.report.paper import AXIS_LABELS, PROTOCOL_LABELS, model_label, modality_label
from mrbench.report.tables import MISSING, Meta, _col_label, _signed, legend
from mrbench.report.verdicts import INCONCLUSIVE_RULE

UI_URL_ENV = "MRBENCH_UI_URL"
FIGURE_CAPTIONS = {
    "accuracy_vs_labeled_kfold6": "Accuracy against the labeled fraction, stratified 6-fold (tables 1, 2, 4).",
    "accuracy_vs_labeled_loo": "Accuracy against the labeled fraction, leave-one-object-out (table 3).",
    "accuracy_vs_duration": "Accuracy against the contact duration, fully labeled (table 5).",
    "accuracy_vs_unlabeled": "Accuracy against the unlabeled pool (table 6).",
    "loo_per_object": "Leave-one-object-out: accuracy on each held-out object.",
    "confusion_matrices": "Confusion matrices (evaluated materials only).",
}


def ui_url(explicit: str | None = None) -> str | None:
    """The tracking UI's address for run links: the option, else MRBENCH_UI_URL, else none."""
    url = explicit or os.environ.get(UI_URL_ENV) or ""
    return url.rstrip("/") or None


def run_link(base: str | None, experiment_id: str, run_id) -> str | None:
    if not base or not isinstance(run_id, str) or not run_id:
        return None
    return f"{base}/#/experiments/{experiment_id}/runs/{run_id}"


def _cell(c: pd.Series, base: str | None, experiment_id: str) -> dict:
    measured = c["n"] > 0 and pd.notna(c["mean"])
    mark = c.get("mark", "") or ""
    css = {BETTER: "gan-better", WORSE: "gan-worse"}.get(mark, "")
    p = c.get("p_vs_reference")
    test = f"{c.get('test', '')}: p = {p:.3g}, q = {c.get('q_vs_reference'):.3g}" if pd.notna(p) else ""
    margin, paper_margin = c.get("reference_margin"), c.get("paper_reference_margin")
    if test and pd.notna(margin):  # the tooltip of a baseline's cell: the margin, ours and the paper's
        test += f"; GAN minus this {_signed(margin)}" + (f" (paper {_signed(paper_margin)})"
                                                          if pd.notna(paper_margin) else "")
    return {
        "measured": measured, "mean": f"{c['mean']:.1f}" if measured else MISSING,
        "std": f"{c['std']:.1f}" if measured and pd.notna(c["std"]) else "", "n": int(c["n"]),
        "paper": f"{c['paper']:.1f}" if pd.notna(c["paper"]) else "",
        "diff": _signed(c["difference"]) if pd.notna(c["difference"]) else "",
        "diff_class": "" if pd.isna(c["difference"]) else ("pos" if c["difference"] >= 0 else "neg"),
        "mark": mark, "css": css, "test": test, "link": run_link(base, experiment_id, c["run_id"]),
    }


def table_view(cells: pd.DataFrame, layout, notes: list[str], base: str | None, experiment_id: str) -> dict:
    """One paper table as blocks of header columns and rows of cell dicts (the template's input)."""
    t = cells[cells["table"] == layout.table]
    blocks = []
    for _, b in t.groupby("block", sort=True):
        axis = b["axis"].iloc[0]
        cols = b.drop_duplicates("col").sort_values("col")["value"].tolist()
        rows = []
        for _, r in b.groupby("row", sort=True):
            first = r.iloc[0]
            rows.append({"model": model_label(first["model"]) + ("" if first["paper_row"] else " (extra)"),
                         "modality": modality_label(first["modality"]),
                         "protocol": PROTOCOL_LABELS.get(first["protocol"], first["protocol"]),
                         "cells": [_cell(c, base, experiment_id) for _, c in r.sort_values("col").iterrows()]})
        blocks.append({"axis": AXIS_LABELS.get(axis, axis), "columns": [_col_label(axis, v) for v in cols],
                       "rows": rows})
    p = t[t["paper"].notna()]
    status = f"{int((p['n'] > 0).sum())} of {len(p)} paper cells measured"
    title = layout.title().split(": ", 1)[1]
    return {"number": layout.table, "title": title, "status": status, "blocks": blocks, "notes": notes}


def _figure(path: Path) -> dict:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return {"name": path.stem, "caption": FIGURE_CAPTIONS.get(path.stem, path.stem),
            "src": f"data:image/png;base64,{data}"}


def render(cells: pd.DataFrame, verdicts: pd.DataFrame, layouts: dict, meta: Meta, notes: dict[int, list[str]],
           figures: list[Path], experiment_id: str, base_url: str | None, comparisons: pd.DataFrame) -> str:
    """The page's HTML text."""
    env = Environment(autoescape=select_autoescape(["html", "j2"]), undefined=StrictUndefined,
                      trim_blocks=True, lstrip_blocks=True)
    template = env.from_string(resources.files("mrbench.report").joinpath("templates/index.html.j2")
                               .read_text(encoding="utf-8"))
    runs_link = f"{base_url}/#/experiments/{experiment_id}/runs" if base_url else None
    return template.render(
        meta=meta, tables=[table_view(cells, layouts[t], notes.get(t, []), base_url, experiment_id)
                           for t in sorted(layouts)],
        verdicts=verdicts.to_dict("records"), figures=[_figure(p) for p in figures if p.suffix == ".png"],
        legend=legend(comparisons), better=BETTER, worse=WORSE, runs_link=runs_link,
        simulated=meta.source == "simulated", ci_method=CI_METHOD,
        inconclusive_rule=INCONCLUSIVE_RULE)


def write(path: Path, **kwargs) -> Path:
    path.write_text(render(**kwargs), encoding="utf-8")
    return path
