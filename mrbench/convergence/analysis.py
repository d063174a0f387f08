"""What the study says: per-cell mean curves, when each settles, and the smallest budget
within a tolerance of the paper's 100 epochs.

- A cell's curve is the mean test accuracy over its units (seeds x folds) at each epoch.
- Its epoch-100 level (the reference) is that curve averaged over the last REFERENCE_EPOCHS
  epochs (96-100): one epoch's accuracy moves by about a point, and a reference that moves
  with it would make every threshold noise.
- The running mean is the curve's trailing mean over RUNNING epochs.
- `settle_epoch`: the first epoch from which the running mean stays within SETTLE_POINTS of
  the reference for every later epoch.
- `budget`: the fewest epochs E at which every cell's curve is within BUDGET_POINTS of its
  reference, and from which its running mean stays within BUDGET_POINTS (an epoch that
  passes by chance between failing ones is not a budget).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

SETTLE_POINTS = 1.0
BUDGET_POINTS = 1.5
RUNNING = 5
REFERENCE_EPOCHS = 5


def load(out_dir: Path) -> pd.DataFrame:
    files = sorted((Path(out_dir) / "units").glob("*.csv"))
    if not files:
        raise SystemExit(f"mrbench.convergence: no finished unit in {out_dir}/units; run "
                         f"`python -m mrbench.convergence run --out {out_dir}` first")
    return pd.concat([pd.read_csv(f) for f in files], ignore_index=True)


def curves(df: pd.DataFrame) -> pd.DataFrame:
    """Mean test accuracy per (model, cell, epoch) and the number of units behind it."""
    g = df.groupby(["model", "cell", "epoch"])["test_accuracy"]
    return pd.DataFrame({"mean": g.mean(), "units": g.size()}).reset_index()


def reference(mean: np.ndarray) -> float:
    return float(np.mean(mean[-REFERENCE_EPOCHS:]))


def running(mean: np.ndarray) -> np.ndarray:
    return pd.Series(mean).rolling(RUNNING, min_periods=1).mean().to_numpy()


def _suffix_all(ok: np.ndarray) -> np.ndarray:
    """ok_from[i]: ok holds at i and at every later index."""
    return np.flip(np.logical_and.accumulate(np.flip(ok)))


def _first(ok: np.ndarray) -> int | None:
    hit = np.flatnonzero(ok)
    return int(hit[0]) if len(hit) else None


def summary(df: pd.DataFrame, expected_units: dict[tuple[str, str], int] | None = None) -> pd.DataFrame:
    """One row per (model, cell): units, epochs, epoch-1 and reference accuracy, settle epoch,
    and whether the cell is complete (all its units, every one at the full budget)."""
    rows = []
    for (model, cell), c in curves(df).groupby(["model", "cell"], sort=False):
        c = c.sort_values("epoch")
        mean = c["mean"].to_numpy()
        ref = reference(mean)
        i = _first(_suffix_all(np.abs(running(mean) - ref) <= SETTLE_POINTS))
        units = df[(df["model"] == model) & (df["cell"] == cell)]
        n_units = units[["seed", "fold"]].drop_duplicates().shape[0]
        epochs = int(units["epochs"].max())
        want = (expected_units or {}).get((model, cell), n_units)
        rows.append({"model": model, "cell": cell, "n_features": int(units["n_features"].iloc[0]),
                     "units": n_units, "epochs": epochs, "epoch_1": mean[0], "reference": ref,
                     "settle_epoch": None if i is None else int(c["epoch"].iloc[i]),
                     "complete": n_units >= want and bool((c["units"] == n_units).all())})
    return pd.DataFrame(rows)


def budget(df: pd.DataFrame, model: str, tolerance: float = BUDGET_POINTS) -> int | None:
    """Fewest epochs at which every cell of `model` is within `tolerance` points of its
    epoch-100 level and from which its running mean stays so (None: no cell recorded)."""
    c = curves(df[df["model"] == model])
    if c.empty:
        return None
    wide = c.pivot(index="epoch", columns="cell", values="mean").sort_index()
    refs = wide.apply(lambda col: reference(col.to_numpy()))
    now = (wide.sub(refs, axis=1).abs() <= tolerance).to_numpy()
    smooth = wide.apply(lambda col: pd.Series(running(col.to_numpy()), index=col.index))
    stays = (smooth.sub(refs, axis=1).abs() <= tolerance).to_numpy()
    last = len(wide) - 1  # cells that never settle together need the whole budget
    # every cell at the same epoch: one cell's first good epoch can be another's noisy dip
    settled = now & np.column_stack([_suffix_all(stays[:, j]) for j in range(wide.shape[1])])
    first = _first(settled.all(axis=1))
    return int(wide.index[last if first is None else first])


def gap_at(df: pd.DataFrame, model: str, epochs: int) -> pd.DataFrame:
    """Per cell: the mean at `epochs`, the reference, and their difference (points)."""
    c = curves(df[df["model"] == model])
    out = []
    for cell, g in c.groupby("cell", sort=False):
        g = g.set_index("epoch")["mean"].sort_index()
        at = g.loc[min(epochs, g.index.max())]
        ref = reference(g.to_numpy())
        out.append({"model": model, "cell": cell, "epochs": epochs, "at_budget": at, "reference": ref,
                    "gap": at - ref})
    return pd.DataFrame(out)
