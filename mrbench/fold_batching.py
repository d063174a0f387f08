"""Every fold of a grid point trained as one stacked model, each fold scaled by its own scaler.

The runner's unit is an unfitted ``Pipeline([("scale", StandardScaler()), ("model", est)])``.
``fit_fold_pipelines`` fits that pipeline on every fold at once: one ``StandardScaler`` per fold
(fitted on the fold's rows, so standardisation stays scikit-learn's), and one stacked model
for all folds through the estimator's ``fit_folds``, which reads each fold's rows of one shared
``X`` through that fold's scaling. It returns one ordinary fitted ``Pipeline`` per fold.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch
from sklearn.base import clone
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils import check_array
from sklearn.utils.validation import FLOAT_DTYPES

__all__ = ["fit_fold_pipelines", "supports_fold_batching"]

def _scaler_and_model(pipeline_or_est):
    """-> (StandardScaler or None, final estimator) when the folds can be stacked, else None."""
    if isinstance(pipeline_or_est, Pipeline):
        *before, (_, model) = pipeline_or_est.steps
        transforms = [step for _, step in before if not _is_skipped(step)]
        if len(transforms) > 1 or (transforms and not isinstance(transforms[0], StandardScaler)):
            return None
        scaler = transforms[0] if transforms else None
    else:
        scaler, model = None, pipeline_or_est
    if not callable(getattr(model, "fit_folds", None)):
        return None
    return scaler, model


def _is_skipped(step) -> bool:
    return step is None or (isinstance(step, str) and step == "passthrough")


def supports_fold_batching(pipeline_or_est) -> bool:
    """Whether ``fit_fold_pipelines`` can train this pipeline's folds as one stacked model:
    its final estimator has ``fit_folds`` (the GAN, the MLP) and at most one
    ``StandardScaler`` comes before it."""
    return _scaler_and_model(pipeline_or_est) is not None


class _FoldScaling:
    """Fold m's ``StandardScaler.transform`` on model m's rows ``[M, R, d]``, in the scaler's
    own arithmetic (statistics cast to the rows' dtype, subtract, divide), so the network reads
    the same float32 values as after ``scaler.transform`` and a plain ``fit``."""

    def __init__(self, scalers: Sequence[StandardScaler]):
        self.mean = np.stack([s.mean_ for s in scalers])[:, None] if scalers[0].with_mean else None
        self.scale = np.stack([s.scale_ for s in scalers])[:, None] if scalers[0].with_std else None
        self._cast: dict = {}

    def _stats(self, like: torch.Tensor):
        key = (like.device, like.dtype)
        if key not in self._cast:
            self._cast[key] = tuple(
                None if a is None else torch.as_tensor(a, device=like.device).to(like.dtype)
                for a in (self.mean, self.scale))
        return self._cast[key]

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        mean, scale = self._stats(x)
        if mean is not None:
            x = x - mean
        if scale is not None:
            x = x / scale
        return x.to(torch.float32)


def fit_fold_pipelines(
    pipeline,
    X,
    train_rows: Sequence[np.ndarray],
    y_train: Sequence[np.ndarray],
    *,
    epoch_callback: Callable[[int, int, dict], None] | None = None,
) -> list[Pipeline]:
    """Fit ``pipeline`` once per fold, all folds' models trained as one stacked model.

    Parameters
    ----------
    pipeline : sklearn.pipeline.Pipeline
        Unfitted, typically ``Pipeline([("scale", StandardScaler()), ("model", est)])`` with
        an estimator that has ``fit_folds`` (see ``supports_fold_batching``). A bare such
        estimator is taken as a one-step pipeline.
    X : array-like of shape (n_samples, n_features)
        Every row any fold trains on; shared, never copied per fold.
    train_rows : list of int arrays, one per fold
        Fold f's rows in ``X``. Folds need equal numbers of rows and of labeled rows and the
        same classes (else a ValueError: fit those folds one at a time).
    y_train : list of arrays, aligned with ``train_rows``
        Fold f's labels, -1 for unlabeled rows.
    epoch_callback : callable, default=None
        ``epoch_callback(epoch, n_epochs, logs)`` after each epoch, with fold 0's history row.

    Returns
    -------
    pipelines : list of sklearn.pipeline.Pipeline
        One fitted pipeline per fold: its own fitted scaler and a fitted single-model estimator
        of the same class (with its ``history_``). Its ``predict`` is that of
        ``clone(pipeline).fit(X[train_rows[f]], y_train[f])`` up to the random stream, which the
        folds share: identical for one fold, equal in distribution for several.

    Examples
    --------
    >>> import numpy as np
    >>> from sklearn.pipeline import Pipeline
    >>> from sklearn.preprocessing import StandardScaler
    >>> from baselines.mlp import MLPClassifier
    >>> from mrbench.fold_batching import fit_fold_pipelines
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(90) % 3
    >>> X = rng.randn(90, 4) + 3 * y[:, None]
    >>> mlp = MLPClassifier(hidden=(8,), epochs=1, random_state=0, device="cpu")
    >>> pipe = Pipeline([("scale", StandardScaler()), ("model", mlp)])
    >>> folds = [np.arange(0, 60), np.arange(30, 90)]
    >>> fitted = fit_fold_pipelines(pipe, X, folds, [y[rows] for rows in folds])
    >>> len(fitted), fitted[1].predict(X[:5]).shape, len(fitted[1]["model"].history_)
    (2, (5,), 1)
    """
    parts = _scaler_and_model(pipeline)
    if parts is None:
        raise ValueError(
            f"{pipeline!r} cannot be fold-batched: it needs a final estimator with fit_folds "
            "and at most one StandardScaler before it (check supports_fold_batching first)."
        )
    scaler, model = parts
    X = check_array(X, dtype=FLOAT_DTYPES)
    rows = [np.asarray(r, dtype=np.int64).ravel() for r in train_rows]
    scalers = None if scaler is None else [clone(scaler).fit(X[r]) for r in rows]
    models = model.fit_folds(
        X, rows, y_train, row_transform=None if scalers is None else _FoldScaling(scalers),
        epoch_callback=epoch_callback,
    )
    return [_fitted_pipeline(pipeline, scaler, model, None if scalers is None else scalers[f],
                             models[f]) for f in range(len(rows))]


def _fitted_pipeline(pipeline, scaler, model, fitted_scaler, fitted_model) -> Pipeline:
    """``pipeline`` with its scaler and model replaced by one fold's fitted ones."""
    if not isinstance(pipeline, Pipeline):
        return Pipeline([("model", fitted_model)])
    out = clone(pipeline)
    swap = {id(scaler): fitted_scaler, id(model): fitted_model}
    out.steps = [(name, swap.get(id(step), step)) for name, step in pipeline.steps]
    return out
