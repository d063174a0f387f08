"""Where a cell cannot mean what the paper's cell means, and why a cell is empty.

The paper's "p % labeled" is int(10 p) labeled touches per material and its table 6 pools
are 40 labeled + u unlabeled per material. On smaller data (the smoke and quick profiles)
`mrbench.protocols.labeled_per_class` scales the count (at least 1), so several columns can
share one count; with `profile.cap_unlabeled_pool` a pool larger than the training fold is
the whole fold. These notes say so, per table, from the runs' own config.
"""
from __future__ import annotations

import math

import pandas as pd


def labeled_count(labeled_pct: float, per_material: float) -> int:
    """Labeled touches per material, as `mrbench.protocols.labeled_per_class` computes them."""
    return max(1, int(labeled_pct * per_material * 5 / 6 / 100 + 1e-9))


def paper_count(labeled_pct: float) -> int:
    return int(10 * labeled_pct + 1e-9)


def _size(runs: pd.DataFrame) -> tuple[float, float] | None:
    """(touches per material, training-fold touches per material under 6-fold) of the data used."""
    sizes = (runs["objects_per_material"] * runs.get("touches_per_object", math.nan)).dropna()
    if sizes.empty:
        return None
    per = float(sizes.mode().iloc[0])
    return per, per - math.ceil(per / 6)


def _joined(values) -> str:
    return ", ".join(f"{float(v):g}" for v in values)


def labeled_note(cells: pd.DataFrame, runs: pd.DataFrame, table: int) -> str | None:
    """Labeled-fraction columns whose count is not the paper's int(10 p)."""
    size = _size(runs)
    t = cells[(cells["table"] == table) & (cells["axis"] == "labeled_pct")]
    if size is None or t.empty:
        return None
    per, _ = size
    cols = sorted({float(v) for v in t["value"]})
    counts = {v: labeled_count(v, per) for v in cols}
    off = [v for v in cols if counts[v] != paper_count(v)]
    if not off:
        return None
    by_count: dict[int, list[float]] = {}
    for v in cols:
        by_count.setdefault(counts[v], []).append(v)
    shared = [f"{_joined(vs)} % all give {k} labeled" for k, vs in by_count.items() if len(vs) > 1]
    listed = "; ".join(f"{v:g} % = {counts[v]}" for v in off)
    text = (f"This data has {per:g} touches per material, not the paper's 1,200, so p % labeled is not the paper's "
            f"int(10 p) labeled touches per material here: {listed}.")
    if shared:
        text += " " + "; ".join(shared) + ": those cells differ only by noise and cannot show the paper's trend."
    return text


def pool_note(cells: pd.DataFrame, runs: pd.DataFrame, table: int) -> str | None:
    """Table 6's pools: labeled count and, where the profile capped them, which pools are the whole fold."""
    t = cells[(cells["table"] == table) & (cells["axis"] == "unlabeled_per_class")]
    size = _size(runs)
    if t.empty or size is None:
        return None
    per, fold = size
    used = runs[runs["run_id"].isin(set(t["run_id"].dropna()))]
    pct = used["labeled_pct"].dropna()
    k = labeled_count(float(pct.iloc[0]) if len(pct) else 4.0, per)
    parts = []
    if k != 40:
        parts.append(f"{k} labeled per material (the paper: 40; {per:g} touches per material in this data)")
    capped = used[used["cap_unlabeled_pool"].astype(bool) & (used["unlabeled_per_class"] + k > fold)]
    if len(capped):
        big = sorted(set(capped["unlabeled_per_class"]))
        parts.append(f"the profile caps pools to the training fold ({fold:g} touches per material: {k} labeled + "
                     f"{fold - k:g} unlabeled), so u = {_joined(big)} all use that same pool and cannot show the "
                     "paper's growth")
    return ("Pools: " + "; ".join(parts) + ".") if parts else None


def missing_note(cells: pd.DataFrame, table: int) -> str | None:
    """Why paper cells are empty: no finished run (failed, not run, or outside this slice)."""
    t = cells[(cells["table"] == table) & cells["paper"].notna()]
    empty = t[t["n"] == 0]
    if empty.empty:
        return None
    return (f"{len(empty)} of {len(t)} paper cells have no finished run in this profile and data (not run yet, "
            "or failed: `make tables` lists failed grid points with their reason); they show —, never a number.")


def table_notes(cells: pd.DataFrame, runs: pd.DataFrame, tables) -> dict[int, list[str]]:
    """table -> the notes its table prints below it."""
    out = {}
    for t in tables:
        notes = [labeled_note(cells, runs, t), pool_note(cells, runs, t), missing_note(cells, t)]
        out[t] = [n for n in notes if n]
    return out


def pool_labeled_count(cells: pd.DataFrame, runs: pd.DataFrame) -> int | None:
    """Labeled per material in table 6's runs (figure titles state the real count)."""
    size = _size(runs)
    t = cells[cells["axis"] == "unlabeled_per_class"]
    used = runs[runs["run_id"].isin(set(t["run_id"].dropna()))]
    if size is None or used.empty:
        return None
    return labeled_count(float(used["labeled_pct"].dropna().iloc[0]), size[0])


def precision_note(used: pd.DataFrame) -> str | None:
    """Which precision each model's shown runs trained in, e.g. 'gan float32 (40), bfloat16 (9)':
    `quick` trains the GAN in bf16 where the CPU has bf16 matmuls, so one store can hold both."""
    if "precision" not in used:
        return None
    has = used[used["precision"].fillna("") != ""]
    if has.empty:
        return None
    parts = []
    for model, g in has.groupby("model", sort=True):
        counts = g["precision"].value_counts()
        parts.append(f"{model} " + ", ".join(f"{p} ({n})" for p, n in sorted(counts.items())))
    mixed = " (a table can mix them: the README's \"bf16's accuracy\" measures how far they agree)" \
        if (has.groupby("model")["precision"].nunique() > 1).any() else ""
    return f"Trained in (runs shown): {'; '.join(parts)}{mixed}; results.csv has each cell's `precision`."


__all__ = ["table_notes", "pool_labeled_count", "labeled_count", "precision_note"]
