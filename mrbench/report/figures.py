"""The report's figures (matplotlib, Agg): each saved as PNG and PDF under reports/figures/.

Measured values are filled markers with std error bars; the paper's values are hollow
markers of the same colour, so the two cannot be confused. Every title names the data and
the profile; axes whose values crowd on a log scale (pools, windows) are categorical.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from mrbench.report.paper import AXIS_LABELS, PROTOCOL_LABELS, model_label, modality_label  # noqa: E402


def data_title(source: str, profile: str, paper_markers: bool = True) -> str:
    what = "SIMULATED data, not the paper's" if source == "simulated" else f"{source} data"
    return f"{what}; profile {profile}" + ("; hollow markers: the paper" if paper_markers else "")


def save(fig, folder: Path, name: str) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for ext in ("png", "pdf"):
        p = folder / f"{name}.{ext}"
        fig.savefig(p, dpi=110 if ext == "png" else None)  # layouts are set when drawn
        paths.append(p)
    plt.close(fig)
    return paths


def _colors(models) -> dict[str, str]:
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return {m: cycle[i % len(cycle)] for i, m in enumerate(dict.fromkeys(models))}


def _curves(ax, cells: pd.DataFrame, colors: dict, scale: str) -> None:
    """One line per model; `scale` 'log' (labeled %) or 'categorical' (evenly spaced values)."""
    xs = sorted(cells["value"].astype(float).unique())
    pos = {x: (i if scale == "categorical" else x) for i, x in enumerate(xs)}
    for model, g in cells.groupby("model", sort=False):
        g = g.drop_duplicates(["value"]).assign(x=lambda d: d["value"].astype(float).map(pos)).sort_values("x")
        c = colors[model]
        got = g[g["n"] > 0]
        if len(got):
            ax.errorbar(got["x"], got["mean"], yerr=got["std"].fillna(0), fmt="-o", color=c, ms=4, capsize=2,
                        label=model_label(model))
        ref = g[g["paper"].notna()]
        if len(ref):
            ax.plot(ref["x"], ref["paper"], linestyle=":", marker="o", mfc="none", color=c, ms=6,
                    label=f"{model_label(model)} (paper)")
    if scale == "log":
        ax.set_xscale("log")
    ax.set_xticks([pos[x] for x in xs], [f"{x:g}" for x in xs], fontsize=8)
    if scale == "categorical":
        ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.minorticks_off()
    ax.grid(alpha=0.3)


def _panels(cells: pd.DataFrame, key: str, title, xlabel: str, scale: str, suptitle: str):
    groups = list(dict.fromkeys(cells[key]))
    ncols = min(4, len(groups))
    nrows = int(np.ceil(len(groups) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 3.0 * nrows), squeeze=False, sharey=True)
    colors = _colors(cells["model"])
    for ax, grp in zip(axes.flat, groups):
        _curves(ax, cells[cells[key] == grp], colors, scale)
        ax.set_title(title(grp), fontsize=9)
        ax.set_xlabel(xlabel, fontsize=8)
    for ax in list(axes.flat)[len(groups):]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel("accuracy (%)")
    handles = {}
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    ncol = min(6, len(handles))
    legend_rows = int(np.ceil(len(handles) / max(ncol, 1)))
    bottom = (0.28 * legend_rows + 0.1) / fig.get_figheight()
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center", ncol=ncol, fontsize=8,
               bbox_to_anchor=(0.5, 0.0), frameon=False)
    fig.suptitle(suptitle, fontsize=10)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    return fig


def labeled_fraction(cells: pd.DataFrame, protocol: str, source: str, profile: str):
    c = cells[(cells["axis"] == "labeled_pct") & (cells["protocol"] == protocol)]
    if c.empty:
        return None
    return _panels(c, "modality", modality_label, "labeled (%)", "log",
                   f"Accuracy vs labeled fraction, {PROTOCOL_LABELS.get(protocol, protocol)}\n"
                   f"({data_title(source, profile)})")


def durations(cells: pd.DataFrame, source: str, profile: str):
    c = cells[cells["axis"].isin(["force_temperature_seconds", "contact_mic_seconds"])].copy()
    if c.empty:
        return None
    c["panel"] = [f"{modality_label(m)}|{a}" for m, a in zip(c["modality"], c["axis"])]
    return _panels(c, "panel", lambda p: f"{p.split('|')[0]}, {AXIS_LABELS[p.split('|')[1]]}", "seconds",
                   "categorical",
                   f"Accuracy vs contact duration, fully labeled (table 5)\n({data_title(source, profile)})")


def unlabeled_pool(cells: pd.DataFrame, source: str, profile: str, labeled: int | None = None):
    """Table 6; `labeled` is the real labeled count per material of its runs (the paper's: 40)."""
    c = cells[cells["axis"] == "unlabeled_per_class"].copy()
    if c.empty:
        return None
    count = f"{labeled} labeled per material" + (" (the paper: 40)" if labeled not in (None, 40) else "")
    return _panels(c, "modality", modality_label, "unlabeled touches per material (categorical)", "categorical",
                   f"Accuracy vs unlabeled pool size, {count if labeled else 'labeled count unknown'} (table 6)\n"
                   f"({data_title(source, profile)})")


def loo_objects(per_object: pd.DataFrame, source: str, profile: str):
    """Heat map: held-out object (rows, grouped by material) x run (columns), accuracy in %."""
    if per_object.empty:
        return None
    grid = per_object.pivot_table(index="object", columns="run", values="accuracy", aggfunc="mean", sort=False)
    grid = grid.loc[sorted(grid.index)]
    cols = list(dict.fromkeys(per_object["run"]))
    grid = grid[cols]
    fig, ax = plt.subplots(figsize=(max(4.5, 1.0 + 0.45 * len(cols)), max(3.0, 1.2 + 0.16 * len(grid))))
    im = ax.imshow(100 * grid.to_numpy(), aspect="auto", cmap="RdYlGn", vmin=0, vmax=100)
    ax.set_yticks(range(len(grid)), grid.index, fontsize=6)
    ax.set_xticks(range(len(cols)), cols, rotation=60, ha="right", fontsize=6)
    materials = [o.split("_")[0] for o in grid.index]
    for i in range(1, len(materials)):
        if materials[i] != materials[i - 1]:
            ax.axhline(i - 0.5, color="k", lw=0.6)
    fig.colorbar(im, ax=ax, label="accuracy on the held-out object (%)", fraction=0.03, pad=0.01)
    ax.set_title(f"Leave-one-object-out: which objects fail\n({data_title(source, profile, False)})", fontsize=9)
    fig.tight_layout()
    return fig


def confusions(matrices: list[tuple[str, pd.DataFrame]], source: str, profile: str):
    """Row-normalised confusion matrices (percent of each true material), one panel per run.

    Only materials that were tested appear as rows: under leave-one-object-out with a capped
    number of folds, a material never held out has no row (an all-zero row would read as 0 %)."""
    if not matrices:
        return None
    ncols = min(3, len(matrices))
    nrows = int(np.ceil(len(matrices) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.8 * ncols, 3.6 * nrows), squeeze=False)
    for ax, (title, cm) in zip(axes.flat, matrices):
        cm = cm[cm.sum(axis=1) > 0]
        m = cm.to_numpy(dtype=float)
        pct = 100 * m / np.maximum(m.sum(axis=1, keepdims=True), 1)
        if len(cm) < len(cm.columns):
            title = f"{title}\n{len(cm)} of {len(cm.columns)} materials tested"
        ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
        for (i, j), v in np.ndenumerate(pct):
            ax.text(j, i, f"{v:.0f}", ha="center", va="center", fontsize=6, color="white" if v > 60 else "black")
        ax.set_xticks(range(len(cm.columns)), cm.columns, rotation=45, ha="right", fontsize=7)
        ax.set_yticks(range(len(cm.index)), cm.index, fontsize=7)
        ax.set_title(title, fontsize=8)
        ax.set_xlabel("predicted", fontsize=7)
        ax.set_ylabel("true", fontsize=7)
    for ax in list(axes.flat)[len(matrices):]:
        ax.set_visible(False)
    fig.suptitle(f"Confusion matrices, % of each true material ({data_title(source, profile, False)})", fontsize=10)
    fig.tight_layout()
    return fig
