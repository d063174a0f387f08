"""Evaluate one grid point: folds in, per-fold records out. No MLflow, no Hydra.

Like scikit-learn's `cross_validate`, this only computes; the caller decides where the
records go (the Hydra task records them in the results store as they arrive). Every model
is fitted inside a `Pipeline(StandardScaler, model)` on exactly the rows it may see, so
standardisation happens in one place and a fold's test rows never reach `fit`.
"""
from __future__ import annotations

import inspect
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from mrbench.protocols import Fold


@dataclass
class FoldRecord:
    """What one fold produced."""

    fold: int                     # the protocol's fold index
    fold_number: int              # 1-based position among the folds evaluated (as progress counts)
    test_group: str
    accuracy: float
    fit_time: float
    predict_time: float
    n_train: int
    n_labeled: int
    n_test: int
    test_rows: np.ndarray | None = None
    predictions: np.ndarray | None = None
    history: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        return {k: getattr(self, k) for k in ("fold", "fold_number", "test_group", "accuracy", "fit_time",
                                              "predict_time", "n_train", "n_labeled", "n_test")}


def is_fold_evaluator(est) -> bool:
    """Models that evaluate a fold themselves (the authors' original code: it returns only
    an accuracy) instead of `fit`/`predict`."""
    return bool(getattr(est, "_mrbench_fold_evaluator", False))


def scaled(est) -> Pipeline:
    """The one place features are standardised: statistics of the rows the model is fitted on."""
    return Pipeline([("scale", StandardScaler()), ("model", est)])


def fit_rows(est, fold: Fold, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and labels handed to `fit`: semi-supervised models get the whole training fold
    with -1 for unlabeled rows, supervised ones only the labeled rows."""
    from baselines import is_semi_supervised

    labels = fold.fit_labels(y)
    if is_semi_supervised(est):
        return fold.train, labels
    keep = labels != -1
    return fold.train[keep], labels[keep]


def _fit_kwargs(est, epoch_callback) -> dict:
    if epoch_callback is None:
        return {}
    params = inspect.signature(est.fit).parameters
    return {"model__epoch_callback": epoch_callback} if "epoch_callback" in params else {}


def _assert_no_test_rows(rows: np.ndarray, fold: Fold) -> None:
    assert not np.isin(rows, fold.test).any(), "a test row reached fit"


def _record(fold: Fold, number: int, pred, y, fit_time, pred_time, n_train, n_labeled, history) -> FoldRecord:
    pred = np.asarray(pred)
    return FoldRecord(fold.index, number, fold.test_group, float(np.mean(pred == y[fold.test])), fit_time,
                      pred_time, n_train, n_labeled, len(fold.test), fold.test, pred, list(history or []))


def _fit_one(make_estimator, X, y, fold: Fold, number: int, epoch_callback=None) -> FoldRecord:
    est = make_estimator()
    rows, labels = fit_rows(est, fold, y)
    _assert_no_test_rows(rows, fold)
    model = scaled(est)
    t0 = time.perf_counter()
    model.fit(X[rows], labels, **_fit_kwargs(est, epoch_callback))
    fit_time = time.perf_counter() - t0
    t0 = time.perf_counter()
    pred = model.predict(X[fold.test])
    return _record(fold, number, pred, y, fit_time, time.perf_counter() - t0, len(rows),
                   int((labels != -1).sum()), getattr(est, "history_", None))


def _evaluate_original(make_estimator, X, y, fold: Fold, number: int, context: dict) -> FoldRecord:
    est = make_estimator()
    _assert_no_test_rows(fold.train, fold)
    out = est.evaluate_fold(X[fold.train], y[fold.train], X[fold.test], y[fold.test], **context)
    return FoldRecord(fold.index, number, fold.test_group, float(out["accuracy"]), float(out["fit_time"]),
                      float(out.get("predict_time", 0.0)), len(fold.train), len(fold.labeled), len(fold.test))


def _batched(make_estimator, X, y, folds: list[Fold], progress) -> Iterator[FoldRecord]:
    from mrbench.fold_batching import fit_fold_pipelines

    est = make_estimator()
    sets = [fit_rows(est, f, y) for f in folds]
    for f, (rows, _) in zip(folds, sets):
        _assert_no_test_rows(rows, f)
    t0 = time.perf_counter()
    callback = progress.epoch_callback if progress is not None else None
    models = fit_fold_pipelines(scaled(est), X, [r for r, _ in sets], [lab for _, lab in sets],
                                epoch_callback=callback)
    fit_time = (time.perf_counter() - t0) / len(folds)
    for i, (f, model, (rows, labels)) in enumerate(zip(folds, models, sets)):
        if progress is not None:
            progress.start_fold(i)
        t0 = time.perf_counter()
        pred = model.predict(X[f.test])
        yield _record(f, i + 1, pred, y, fit_time, time.perf_counter() - t0, len(rows), int((labels != -1).sum()),
                      getattr(model[-1], "history_", None))


def _batchable(est) -> bool:
    if is_fold_evaluator(est):
        return False
    try:
        from mrbench.fold_batching import supports_fold_batching
    except ImportError:  # a checkout without the stacked-training module
        return False
    return bool(supports_fold_batching(est))


def cpu_stacking_pays(est) -> bool:
    """On CPU, stack folds only where `make bench` measured it faster on this CPU."""
    from mrbench.bench_record import stacking_pays

    return stacking_pays(str(getattr(est, "precision", "float32")))[0]


def batching_applies(est, choice: str, device: str, folds: list[Fold]) -> bool:
    """Train all folds as one stacked model only where the model offers it, the folds have
    equal sizes, and it is asked for (auto: on a GPU, and on a CPU where the bench record
    says stacking is faster there)."""
    if len(folds) < 2 or str(choice).lower() == "false" or not _batchable(est):
        return False
    if str(choice).lower() == "auto":
        import torch

        on_gpu = device in ("cuda", "auto") and torch.cuda.is_available()
        if not on_gpu and not cpu_stacking_pays(est):
            return False
    return len({(len(f.train), len(f.labeled)) for f in folds}) == 1


def parallel_folds(est, choice, n_folds: int) -> int:
    """Processes fitting folds at once: CPU baselines use the cores; networks manage their
    own threads (and the original code its own BLAS threads), so they get one."""
    if choice is None:
        return 1
    if str(choice) == "auto":
        if hasattr(est, "fit_folds") or is_fold_evaluator(est):
            return 1
        return max(1, min(n_folds, os.cpu_count() or 1))
    return max(1, int(choice))


def evaluate(make_estimator: Callable[[], object], X: np.ndarray, y: np.ndarray, folds: list[Fold], *,
             batch: bool = False, jobs: int = 1, progress=None, context: dict | None = None) -> Iterator[FoldRecord]:
    """Fit and score `make_estimator()` on every fold, yielding one `FoldRecord` per fold as
    it completes (one at a time, in `jobs` processes, or all folds as one batched model)."""
    if batch:
        yield from _batched(make_estimator, X, y, folds, progress)
        return
    if jobs > 1:
        from joblib import Parallel, delayed

        tasks = (delayed(_fit_one)(make_estimator, X, y, f, i + 1) for i, f in enumerate(folds))
        for i, rec in enumerate(Parallel(n_jobs=jobs, return_as="generator")(tasks)):
            if progress is not None:
                progress.start_fold(i)
            yield rec
        return
    original = is_fold_evaluator(make_estimator())
    for i, fold in enumerate(folds):
        if progress is not None:
            progress.start_fold(i)
        if original:
            yield _evaluate_original(make_estimator, X, y, fold, i + 1, context or {})
        else:
            yield _fit_one(make_estimator, X, y, fold, i + 1,
                           progress.epoch_callback if progress is not None else None)
