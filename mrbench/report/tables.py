"""Render the tidy cells as the paper's tables: Markdown (GitHub) and CSV (LaTeX: `latex`).

Layout per paper table: its rows (model, modality set) and columns (labeled %, seconds,
unlabeled per material) in the paper's order, extra models as extra rows. A cell shows the
measured mean accuracy (%) +- std over folds with the number of folds, then the paper's value
and the difference; a cell without a finished run shows MISSING, never a number. Every table
names the data that produced it, so a simulator number cannot pass for the paper's.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import pandas as pd

from mrbench.report.cells import CI_METHOD, EXTRA_COLUMNS, RESULT_COLUMNS
from mrbench.report.compare import BETTER, WORSE
from mrbench.report.paper import AXIS_LABELS, PROTOCOL_LABELS, Layout, model_label, modality_label
from mrbench.report.verdicts import INCONCLUSIVE_RULE

MISSING = "—"
UNITS = {"labeled_pct": " %", "force_temperature_seconds": " s", "contact_mic_seconds": " s", "unlabeled_per_class": ""}


@dataclass
class Meta:
    """What produced the report: shown in every header and caption."""

    source: str
    profile: str
    commits: list[str]
    uri: str
    experiment: str
    generated: str
    notes: list[str] = field(default_factory=list)

    @property
    def data_text(self) -> str:
        if self.source == "simulated":
            return ("SIMULATED data (mrbench's simulator), not the paper's MREO recordings: these numbers are not "
                    "the paper's, the paper's column is there for reference")
        if self.source == "mreo":
            return "the real MREO recordings (the authors' processed files)"
        return f"data source {self.source!r}"

    @property
    def commit_text(self) -> str:
        shown = [c[:12] + ("-dirty" if c.endswith("-dirty") else "") for c in self.commits[:3]]
        more = f" and {len(self.commits) - 3} more" if len(self.commits) > 3 else ""
        return ", ".join(shown) + more if shown else "unknown"


def _measured(c: pd.Series, tex: bool = False) -> str:
    if c["n"] == 0 or pd.isna(c["mean"]):
        return "---" if tex else MISSING
    pm = "$\\pm$" if tex else " ± "
    std = f"{pm}{c['std']:.1f}" if pd.notna(c["std"]) else ""
    mark = c.get("mark", "") or ""
    if tex and mark:
        mark = "$^{*}$" if mark == BETTER else "$^{\\dagger}$"
    elif mark == BETTER:
        mark = "\\*"  # a bare * would start Markdown emphasis
    n = f" ({c['n']})" if tex else f" (n={c['n']})"
    return f"{c['mean']:.1f}{std}{n}{mark}"


def _paper(c: pd.Series, tex: bool = False) -> str:
    if pd.isna(c["paper"]):
        return "" if tex else "not in paper"
    if pd.isna(c["difference"]):
        return f"{c['paper']:.1f}" if tex else f"paper {c['paper']:.1f}"
    return f"{c['paper']:.1f}" if tex else f"paper {c['paper']:.1f}, Δ {_signed(c['difference'])}"


def _signed(x: float) -> str:
    """'+1.2' / '-0.3' / '+0.0' (never '-0.0')."""
    return f"{round(float(x), 1) + 0.0:+.1f}"


def _col_label(axis: str, value: str) -> str:
    return f"{value}{UNITS.get(axis, '')}"


def _row_label(model: str, protocol: str, modality: str, paper_row: bool) -> tuple[str, str]:
    return model_label(model) + ("" if paper_row else " (extra)"), modality_label(modality)


def _blocks(cells: pd.DataFrame, table: int):
    t = cells[cells["table"] == table]
    for _, b in t.groupby("block", sort=True):
        cols = b.drop_duplicates("col").sort_values("col")["value"].tolist()
        yield b["axis"].iloc[0], cols, [r for _, r in b.groupby("row", sort=True)]


def _status(cells: pd.DataFrame, table: int) -> str:
    t = cells[cells["table"] == table]
    p = t[t["paper"].notna()]
    return f"{int((p['n'] > 0).sum())} of {len(p)} paper cells measured"


def legend(comparisons: pd.DataFrame) -> str:
    return (f"Marks: {BETTER} the GAN is significantly better than this model on the same folds, {WORSE} significantly "
            "worse (two-sided p < 0.05, unadjusted; q-values in the comparison table). Tests: stratified 6-fold, "
            "the Nadeau-Bengio corrected resampled t-test (training folds overlap, so a plain paired t-test is "
            "overconfident); leave-one-object-out, an exact or Monte-Carlo sign-flip test of the mean per-object "
            "difference (per-object accuracies are bounded and far from normal).")


def table_markdown(cells: pd.DataFrame, layout: Layout, meta: Meta, notes: list[str] = ()) -> str:
    lines = [f"## {layout.title()}", "",
             f"Data: **{meta.data_text}** · profile `{meta.profile}` · commit `{meta.commit_text}` · "
             f"{_status(cells, layout.table)}", ""]
    for axis, cols, rows in _blocks(cells, layout.table):
        if len(layout.blocks) > 1:
            lines += [f"**{AXIS_LABELS.get(axis, axis)}**", ""]
        lines.append("| model | modality set | " + " | ".join(_col_label(axis, v) for v in cols) + " |")
        lines.append("|---|---|" + "---:|" * len(cols))
        for r in rows:
            first = r.iloc[0]
            m, mod = _row_label(first["model"], first["protocol"], first["modality"], first["paper_row"])
            tds = [f"{_measured(c)}<br>{_paper(c)}" for _, c in r.sort_values("col").iterrows()]
            lines.append(f"| {m} | {mod} | " + " | ".join(tds) + " |")
        lines.append("")
    lines += [f"> Note: {n}" + "\n" for n in notes]
    return "\n".join(lines)


def comparisons_markdown(comparisons: pd.DataFrame) -> str:
    lines = ["## Beyond the paper: the GAN against each other model on the same folds", "",
             legend(comparisons), "",
             "Cells: GAN minus the other model, in accuracy points (mean over the shared folds), with p, "
             "the Benjamini-Hochberg q over all comparisons below and, where the paper prints both cells, "
             "the same margin in the paper.", ""]
    if comparisons.empty:
        return "\n".join(lines + ["No paired comparisons: no cell has the GAN and another model run on the same "
                                  "folds (same protocol, modality set, labeled fraction, seed and data).", ""])
    c = comparisons.copy()
    c["setting"] = [_setting(r) for _, r in c.iterrows()]
    for protocol, p in c.groupby("protocol", sort=False):
        values = sorted(p["labeled_pct"].unique())
        lines += [f"### {PROTOCOL_LABELS.get(protocol, protocol)} ({p['test'].iloc[0]} test)", "",
                  "| modality set | GAN vs | setting | " + " | ".join(f"{v:g} %" for v in values) + " |",
                  "|---|---|---|" + "---:|" * len(values)]
        for (mod, base, setting), g in p.groupby(["modality", "baseline", "setting"], sort=False):
            by = g.set_index("labeled_pct")
            tds = []
            for v in values:
                if v not in by.index:
                    tds.append(MISSING)
                    continue
                r = by.loc[v]
                mk = "\\*" if r["mark"] == BETTER else r["mark"]
                paper = r.get("paper_difference")
                paper = f"; paper {_signed(paper)}" if pd.notna(paper) else ""
                tds.append(f"{_signed(r['difference'])}{mk} (n={r['n']})<br>p={r['p']:.3g}, q={r['q']:.3g}{paper}")
            lines.append(f"| {modality_label(mod)} | {model_label(base)} | {setting} | " + " | ".join(tds) + " |")
        lines.append("")
    return "\n".join(lines)


def _setting(r: pd.Series) -> str:
    parts = [f"seed {r['seed']:g}"]
    if pd.notna(r["unlabeled_per_class"]):
        parts.append(f"{r['unlabeled_per_class']:g} unlabeled/material")
    parts.append(f"windows {r['ft_seconds']:g} s / {r['mic_seconds']:g} s")
    return ", ".join(parts)


def verdicts_markdown(verdicts: pd.DataFrame, meta: Meta) -> str:
    lines = ["## Verdicts: the paper's headline claims on the data this report used", "",
             f"Data: **{meta.data_text}**." + (" A verdict here says what the simulator-backed harness gives; "
                                               "it says nothing about the paper's real recordings."
                                               if meta.source == "simulated" else ""), ""]
    lines += [f"{CI_METHOD}. {INCONCLUSIVE_RULE}.", ""]
    for _, v in verdicts.iterrows():
        paper = f" (paper: {v['paper']})" if v["paper"] else ""
        why = f". *Why inconclusive: {v['reason']}*" if v.get("reason") else ""
        basis = (f" [profile {v['profile']}, {v['data_source']} data, epochs {v['epochs'] or 'n/a'}, folds {v['n_folds']}]"
                 if v.get("n_folds") else "")
        lines.append(f"- **{v['status']}** — {v['claim']}: {v['evidence']}{paper}{why}{basis}")
    return "\n".join(lines + [""])


def verdicts_table(verdicts: pd.DataFrame) -> str:
    """The verdicts as one Markdown table (the README's): claim, verdict, evidence, paper, basis."""
    lines = ["| claim | verdict | evidence (the report's words) | paper | epochs; folds |", "|---|---|---|---|---|"]
    for v in verdicts.astype(object).where(verdicts.notna(), "").astype(str).to_dict("records"):
        status = v["status"] if v["status"] == "not measured" else f"**{v['status']}**"
        basis = f"{v['epochs']}; {v['n_folds']}" if v["n_folds"] else ""
        cells = [v["claim"], status, v["evidence"], v["paper"], basis]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines)


def document_markdown(cells, comparisons, verdicts, layouts, meta: Meta, figures: list[str],
                      notes: dict[int, list[str]] | None = None) -> str:
    head = [f"# mrbench report: the paper's tables 1-6 (profile `{meta.profile}`, data `{meta.source}`)", "",
            f"> Data: **{meta.data_text}**.", "",
            f"Compiled {meta.generated} from the MLflow store `{meta.uri}`, experiment `{meta.experiment}`; "
            f"runs from commit(s) `{meta.commit_text}`. Accuracies in percent: measured mean ± std over the "
            f"folds (n = folds evaluated); below it the paper's value and Δ = measured − paper. {MISSING} = no "
            "finished run for that cell (never filled in). (extra) rows are models the paper did not run.", "",
            legend(comparisons), ""]
    if meta.notes:
        head += ["Notes:", ""] + [f"- {n}" for n in meta.notes] + [""]
    body = [table_markdown(cells, layouts[t], meta, (notes or {}).get(t, [])) for t in sorted(layouts)]
    tail = [comparisons_markdown(comparisons), verdicts_markdown(verdicts, meta)]
    if figures:
        tail += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(head + body + tail)


def results_frame(cells: pd.DataFrame) -> pd.DataFrame:
    """results.csv: one row per cell, the issue's columns first."""
    extra = [c for c in EXTRA_COLUMNS + ["test", "p_vs_reference", "q_vs_reference", "mark", "reference_margin",
                                         "paper_reference_margin"] if c in cells]
    out = cells[RESULT_COLUMNS + extra].copy()
    out["run_id"] = out["run_id"].fillna("")
    out["seed"] = out["seed"].astype("Int64")
    return out
