"""What the study says: per-cell mean curves, when each settles, and the smallest budget
within a tolerance of the paper's 100 epochs.

- A cell's curve is the mean test accuracy over its units (seeds x folds) at each epoch.
- Its reference is that curve at the last epoch (the paper's 100).
- `settle_epoch`: the first epoch from which the curve's running mean (trailing mean over
  `RUNNING` epochs, so one lucky epoch does not count) stays within SETTLE_POINTS of the
  reference for every later epoch.
- `budget`: the fewest epochs E at which every cell's curve is within BUDGET_POINTS of its
  reference, at E and at every epoch after it (an epoch that passes by chance between
  failing ones is not a budget).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

SETTLE_POINTS = 1.0
BUDGET_POINTS = 1.5
RUNNING = 5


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


def _last_passing_run(ok: np.ndarray) -> int | None:
    """Index from which `ok` is True to the end, or None."""
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    return 0 if len(bad) == 0 else int(bad[-1]) + 1


def summary(df: pd.DataFrame, expected_units: dict[tuple[str, str], int] | None = None) -> pd.DataFrame:
    """One row per (model, cell): units, epochs, epoch-1 and reference accuracy, settle epoch,
    and whether the cell is complete (all its units, every one at the full budget)."""
    rows = []
    for (model, cell), c in curves(df).groupby(["model", "cell"], sort=False):
        c = c.sort_values("epoch")
        mean = c["mean"].to_numpy()
        ref = mean[-1]
        running = pd.Series(mean).rolling(RUNNING, min_periods=1).mean().to_numpy()
        i = _last_passing_run(np.abs(running - ref) <= SETTLE_POINTS)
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
    """Fewest epochs at which every cell of `model` is, and stays, within `tolerance` points
    of its own last-epoch mean (None when no cell of the model is recorded)."""
    c = curves(df[df["model"] == model])
    if c.empty:
        return None
    wide = c.pivot(index="epoch", columns="cell", values="mean").sort_index()
    ok = (wide.sub(wide.iloc[-1], axis=1).abs() <= tolerance).all(axis=1).to_numpy()
    i = _last_passing_run(ok)
    return int(wide.index[i]) if i is not None else int(wide.index[-1])


def gap_at(df: pd.DataFrame, model: str, epochs: int) -> pd.DataFrame:
    """Per cell: the mean at `epochs`, the reference, and their difference (points)."""
    c = curves(df[df["model"] == model])
    out = []
    for cell, g in c.groupby("cell", sort=False):
        g = g.set_index("epoch")["mean"].sort_index()
        at = g.loc[min(epochs, g.index.max())]
        out.append({"model": model, "cell": cell, "epochs": epochs, "at_budget": at, "reference": g.iloc[-1],
                    "gap": at - g.iloc[-1]})
    return pd.DataFrame(out)
