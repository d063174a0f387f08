"""Folds an interrupted grid point completed, kept for its rerun instead of fitted again.

At the converged budget one point can take hours (the microphone's 1 s window: about an hour
per fold on a 2-core CPU), and a kill in its last fold used to throw the others away. Each
fold's result is therefore also written as plain JSON beside its fold run (`fold.json`: test
rows, predictions, timings, epoch history), and a rerun of the same key takes the folds that an
earlier, unfinished attempt completed. The key hashes config, data and code, so such a fold is
the one this run would fit. A fold is kept only if its file is well formed, names this fold and
exactly its test rows, and the accuracy recomputed from its predictions is the one it recorded;
anything else is fitted again. JSON only: nothing read can run code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the store imports this module for FILE; it need not load the pipeline
    from mrbench.evaluation import FoldRecord
    from mrbench.protocols import Fold

FORMAT = 1
FILE = "fold.json"
MAX_BYTES = 64 * 2**20  # a fold's file is a few hundred kB; anything this large is not one


@dataclass(frozen=True)
class KeptFold:
    record: FoldRecord
    run_id: str  # the earlier attempt's grid-point run it comes from


def payload(rec: FoldRecord) -> dict | None:
    """What `fold.json` holds for one fold; None for a fold without predictions (the original
    code reports only an accuracy, so its folds are always fitted again)."""
    if rec.predictions is None or rec.test_rows is None:
        return None
    return {"format": FORMAT, **rec.summary(), "test_rows": [int(i) for i in rec.test_rows],
            "predictions": [int(p) for p in rec.predictions], "history": rec.history}


def _int_list(value) -> list[int] | None:
    if not isinstance(value, list) or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        return None
    return value


def from_payload(data, fold: Fold, y: np.ndarray) -> FoldRecord | None:
    """The `FoldRecord` a `fold.json` describes, if it is sound for `fold` (see the module
    docstring); None otherwise."""
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("fold") != fold.index:
        return None
    rows, preds = _int_list(data.get("test_rows")), _int_list(data.get("predictions"))
    if rows is None or preds is None or len(rows) != len(preds) or not np.array_equal(rows, fold.test):
        return None
    numbers = {k: data.get(k) for k in ("accuracy", "fit_time", "predict_time")}
    counts = {k: data.get(k) for k in ("n_train", "n_labeled", "n_test")}
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in numbers.values()):
        return None
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in counts.values()) or counts["n_test"] != len(rows):
        return None
    preds_arr = np.asarray(preds)
    if not math.isclose(float(np.mean(preds_arr == y[fold.test])), float(numbers["accuracy"]), abs_tol=1e-9):
        return None
    history = data.get("history", [])
    if not isinstance(history, list) or not all(isinstance(h, dict) for h in history):
        return None
    from mrbench.evaluation import FoldRecord

    return FoldRecord(fold.index, int(data.get("fold_number", 0)) if isinstance(data.get("fold_number"), int) else 0,
                      fold.test_group, float(numbers["accuracy"]), float(numbers["fit_time"]),
                      float(numbers["predict_time"]), counts["n_train"], counts["n_labeled"], counts["n_test"],
                      fold.test, preds_arr, history)


def keep(candidates: list[tuple[str, object]], folds: list[Fold], y: np.ndarray) -> dict[int, KeptFold]:
    """Fold index -> the first sound earlier result of that fold. `candidates`: (earlier
    grid-point run id, parsed fold.json) pairs, newest attempt first."""
    by_index = {f.index: f for f in folds}
    kept: dict[int, KeptFold] = {}
    for run_id, data in candidates:
        index = data.get("fold") if isinstance(data, dict) else None
        if index in kept or index not in by_index:
            continue
        rec = from_payload(data, by_index[index], y)
        if rec is not None:
            kept[index] = KeptFold(rec, run_id)
    return kept
