"""Place runs into the paper's table cells: one tidy row per (table, row, column).

A run fills a cell of table T when T is in its `tables` tag (the runner adds T there when a
table's sweep reuses the run, e.g. table 1's 100 % and table 5's 4 s are one run), and its
position on that table's axis comes from its resolved config (labeled_pct, ft_seconds,
mic_seconds, unlabeled_per_class), not from the tags of whichever table ran it first.
Several finished runs for one cell: the newest is used and the count is kept. Cells of the
paper's layout with no finished run stay in the frame with n = 0 and NaN numbers; they are
never filled in. Models a table's sweep ran beyond the paper's (label spreading, ...) become
extra rows (`paper_row` False).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd

from mrbench.report.paper import AXIS_PARAM, Layout, value_key
from mrbench.report.stats import bounded_ci, split_ratio

# results.csv: the columns the issue asks for, in this order, then provenance and the tests.
RESULT_COLUMNS = [
    "table", "model", "protocol", "modality", "axis", "value", "n", "mean", "std", "ci95_low", "ci95_high",
    "paper", "difference", "data_source", "profile", "run_id",
]
EXTRA_COLUMNS = ["paper_row", "runs_found", "seed", "epochs", "precision", "labeled_per_material", "data_fingerprint",
                 "git_commit"]
CI_METHOD = ("95 % intervals: Nadeau-Bengio corrected t on the arcsine-square-root scale of the folds' accuracies, mapped back "
             "(bounded to 0-100 %, wide when there are few folds)")


def n_groups(run: pd.Series) -> float:
    """Objects in the data (leave-one-object-out folds): 6 materials x objects per material."""
    from mrbench.data.materials import MATERIALS

    return len(MATERIALS) * run.get("objects_per_material", np.nan)


def test_rows(run: pd.Series) -> float:
    """Test rows of one fold: a sixth of the data under 6-fold, one object's touches under LOO."""
    per_object = run.get("touches_per_object", np.nan)
    if run.get("protocol") == "loo":
        return per_object
    return n_groups(run) * per_object / 6


def labeled_per_material(run: pd.Series) -> float:
    """Labeled touches per material the run had (the protocol's rule on its data size)."""
    from mrbench.report.notes import labeled_count

    per = run.get("objects_per_material", np.nan) * run.get("touches_per_object", np.nan)
    pct = run.get("labeled_pct", np.nan)
    if not np.isfinite(per) or not np.isfinite(pct):
        return np.nan
    return float(labeled_count(float(pct), per))


def candidates(runs: pd.DataFrame, layouts: dict[int, Layout]) -> pd.DataFrame:
    """Every (cell, run) pair: which cell of which table each finished run can fill."""
    out = []
    for _, r in runs.iterrows():
        for t in r["tables"]:
            if t not in layouts:
                continue
            block = layouts[t].block_for(r["modality"], r["axis"])
            raw = r[AXIS_PARAM[block.axis]]
            if pd.isna(raw):
                continue
            out.append({"table": t, "axis": block.axis, "model": r["model"], "protocol": r["protocol"],
                        "modality": r["modality"], "value": value_key(raw), "run_id": r["run_id"],
                        "start_time": r["start_time"]})
    return pd.DataFrame(out, columns=["table", "axis", "model", "protocol", "modality", "value", "run_id",
                                      "start_time"])


def _grid(layouts: dict[int, Layout], cand: pd.DataFrame) -> pd.DataFrame:
    """The paper's cells in its order, then extra rows and columns found in the store."""
    rows = []
    for t, lay in layouts.items():
        for b_i, block in enumerate(lay.blocks):
            found = cand[(cand["table"] == t) & (cand["axis"] == block.axis)]
            extra_rows = [k for k in dict.fromkeys(zip(found["model"], found["protocol"], found["modality"]))
                          if k not in block.rows]
            extra_cols = sorted(set(found["value"]) - set(block.columns), key=float)
            for r_i, (model, protocol, modality) in enumerate(list(block.rows) + extra_rows):
                for c_i, value in enumerate(list(block.columns) + extra_cols):
                    rows.append({"table": t, "block": b_i, "row": r_i, "col": c_i, "axis": block.axis,
                                 "model": model, "protocol": protocol, "modality": modality, "value": value,
                                 "paper_row": (model, protocol, modality) in block.rows})
    return pd.DataFrame(rows)


def build_cells(runs: pd.DataFrame, layouts: dict[int, Layout], paper: pd.DataFrame,
                folds: Callable[[str], pd.Series]) -> pd.DataFrame:
    """The tidy results frame (accuracies in percent); `folds(run_id)` gives per-fold accuracy."""
    cand = candidates(runs, layouts)
    grid = _grid(layouts, cand)
    key = ["table", "axis", "model", "protocol", "modality", "value"]
    counts = cand.groupby(key).size().rename("runs_found")
    newest = cand.sort_values("start_time", ascending=False, kind="stable").drop_duplicates(key)
    df = grid.merge(newest[key + ["run_id"]], on=key, how="left").merge(counts, on=key, how="left")
    ref = paper.rename(columns={"accuracy": "paper"})[key + ["paper"]]
    df = df.merge(ref, on=key, how="left")
    df["runs_found"] = df["runs_found"].fillna(0).astype(int)

    by_id = runs.set_index("run_id")
    stats_rows = []
    for run_id in df["run_id"]:
        if pd.isna(run_id):
            stats_rows.append({})
            continue
        r = by_id.loc[run_id]
        acc = folds(run_id)
        x = 100 * np.asarray(acc.values if len(acc) else [r["accuracy_mean"]], dtype=float)
        lo, hi = (100 * np.asarray(bounded_ci(x / 100, test_rows(r), split_ratio(r["protocol"], n_groups(r))))
                  if len(acc) else (np.nan, np.nan))
        stats_rows.append({"n": len(acc) if len(acc) else r["n_folds"], "mean": x.mean(),
                           "std": x.std() if len(x) > 1 else np.nan, "ci95_low": lo, "ci95_high": hi,
                           "data_source": r["source"], "profile": r["profile"], "seed": r["seed"],
                           "epochs": r.get("epochs", np.nan), "precision": r.get("precision", ""),
                           "labeled_per_material": labeled_per_material(r),
                           "data_fingerprint": r["fingerprint"], "git_commit": r["git_commit"]})
    st = pd.DataFrame(stats_rows, index=df.index)
    df = pd.concat([df, st.reindex(columns=["n", "mean", "std", "ci95_low", "ci95_high", "data_source", "profile",
                                            "seed", "epochs", "precision", "labeled_per_material", "data_fingerprint",
                                            "git_commit"])], axis=1)
    df["n"] = df["n"].fillna(0).astype(int)
    df["difference"] = df["mean"] - df["paper"]
    order = RESULT_COLUMNS + EXTRA_COLUMNS + ["block", "row", "col"]
    return df[order].sort_values(["table", "block", "row", "col"], kind="stable").reset_index(drop=True)
