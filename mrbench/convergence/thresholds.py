"""The least epochs per model that the published convergence study accepts.

Read from the study's CSV in the repository (docs/convergence/convergence.csv, written by
`python -m mrbench.convergence report --publish`); without one, the paper's own 100 epochs,
so no reduced budget passes for converged until a study says it is.
"""
from __future__ import annotations

import functools
from pathlib import Path

PUBLISHED_CSV = Path(__file__).resolve().parents[2] / "docs" / "convergence" / "convergence.csv"
PAPER_EPOCHS = {"gan": 100, "mlp": 100}


@functools.lru_cache(maxsize=4)
def study_thresholds(csv_path: Path = PUBLISHED_CSV) -> dict[str, int]:
    import pandas as pd

    from mrbench.convergence.analysis import budget

    if not Path(csv_path).exists():
        return dict(PAPER_EPOCHS)
    df = pd.read_csv(csv_path)
    out = dict(PAPER_EPOCHS)
    for model in set(df["model"]) & set(out):
        found = budget(df, model)
        if found is not None:
            out[model] = found
    return out
