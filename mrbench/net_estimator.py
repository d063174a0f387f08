"""The scikit-learn face the GAN and the MLP share: validation, labels, tags, fitting one
model (``fit``) or M stacked ones (``fit_folds``), and batched inference.

A subclass declares its own ``_parameter_constraints`` (merged with
``mrbench.net_params.SHARED_CONSTRAINTS``)
and ``_make_step``, which returns its ``mrbench.training.TrainingStep``; everything else,
including the training loop, is written once.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch
from sklearn.base import BaseEstimator, ClassifierMixin, _fit_context, clone
from sklearn.utils import ClassifierTags, check_array, check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import FLOAT_DTYPES, check_is_fitted, validate_data
from torch import nn

from mrbench.net_params import SHARED_CONSTRAINTS
from mrbench.nets import autocast, resolve_device, take_model
from mrbench.training import StackedRows, train_stacked

__all__ = [
    "NetClassifierBase",
    "SemiSupervisedClassifierTags",
    "UNLABELED",
    "label_codes",
]

UNLABELED = -1
"""scikit-learn's semi-supervised marker: a row whose label is unknown."""


@dataclass(slots=True)
class SemiSupervisedClassifierTags(ClassifierTags):
    """scikit-learn's classifier tags plus ``semi_supervised``: whether ``fit`` learns from
    rows labeled -1 (scikit-learn has no tag for it; ``baselines.is_semi_supervised`` reads it)."""

    semi_supervised: bool = False


# ------------------------------------------------------------------------- labels


def _unlabeled_mask(y: np.ndarray) -> np.ndarray:
    """Boolean mask of ``y == -1`` that also works for string/object label arrays."""
    if y.dtype.kind in "iuf":
        return y == UNLABELED
    if y.dtype.kind == "O":
        return np.fromiter((v is not None and not isinstance(v, str) and v == UNLABELED
                            for v in y), dtype=bool, count=len(y))
    return np.zeros(len(y), dtype=bool)


def label_codes(classes: np.ndarray, y) -> np.ndarray:
    """Labels -> int64 positions in the sorted ``classes``; -1 for a label not among them."""
    y = np.asarray(y).ravel()
    pos = np.searchsorted(classes, y).clip(0, len(classes) - 1)
    return np.where(classes[pos] == y, pos, -1).astype(np.int64)


# ------------------------------------------------------------------------- estimator


class NetClassifierBase(ClassifierMixin, BaseEstimator):
    """Fitting, label encoding and inference for classifiers trained by ``train_stacked``."""

    _parameter_constraints: dict = SHARED_CONSTRAINTS
    _predict_chunk = 4096

    def _store_init_arguments(self, arguments: dict) -> None:
        """Keep every ``__init__`` argument unchanged under its own name, scikit-learn's rule
        (validation happens in ``fit``); called as ``self._store_init_arguments(locals())``."""
        for name in self._get_param_names():
            setattr(self, name, arguments[name])

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        old = tags.classifier_tags
        tags.classifier_tags = SemiSupervisedClassifierTags(
            **{f.name: getattr(old, f.name) for f in fields(old)})
        return tags

    def _make_step(self, data: StackedRows, n_classes: int, init_gen: torch.Generator,
                   rng: torch.Generator, device: torch.device):
        """The subclass's ``TrainingStep`` for ``data``; weights drawn from ``init_gen``
        (CPU), training randomness from ``rng`` (on ``device``)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- fitting

    @_fit_context(prefer_skip_nested_validation=True)
    def fit(self, X, y, eval_set=None, epoch_callback=None):
        """Train on ``X`` with labels ``y`` (-1 = unlabeled).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Training features, standardised by the caller (e.g. a ``StandardScaler`` first in
            a ``Pipeline``).
        y : array-like of shape (n_samples,)
            Class labels (any sortable values); -1 marks an unlabeled row.
        eval_set : tuple (X_test, y_test), default=None
            Adds a noise-free per-epoch ``test_accuracy`` to ``history_``; never changes training.
        epoch_callback : callable, default=None
            ``epoch_callback(epoch, n_epochs, logs)`` after each epoch, ``logs`` being that
            epoch's ``history_`` row (progress display); not kept on the estimator.

        Returns
        -------
        self : object
            The fitted estimator.
        """
        X, y = validate_data(self, X, y, dtype=np.float32, ensure_min_samples=1)
        labeled, self.classes_, codes = self._split_labels(y)
        device = resolve_device(self.device)

        def on_device(a):
            return torch.as_tensor(a, device=device)[None]

        data = StackedRows(torch.as_tensor(X, device=device), on_device(np.flatnonzero(labeled)),
                           on_device(codes), train=on_device(np.arange(len(X))))
        evals = None
        if eval_set is not None:
            X_e, codes_e = self._encode_eval(eval_set)
            evals = StackedRows(torch.as_tensor(X_e, device=device),
                                on_device(np.arange(len(X_e))), on_device(codes_e))
        [self.history_] = self._train(data, evals, device, epoch_callback)
        return self

    @_fit_context(prefer_skip_nested_validation=True)
    def fit_folds(self, X, train_rows, y_train, eval_rows=None, y_eval=None, *,
                  row_transform=None, epoch_callback=None) -> list:
        """Train one model per fold as one stacked model, from one shared copy of ``X``.

        The batched route (``mrbench.fold_batching.fit_fold_pipelines`` is the way in that also
        scales each fold). Fold f trains on ``X[train_rows[f]]`` with labels ``y_train[f]``
        (-1 = unlabeled) and reads no other row. The result equals ``clone(self).fit`` per fold
        for one fold, and in distribution for several (the folds share one random stream).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        train_rows : list of int arrays, one per fold
            Each fold's training rows in ``X``; every fold needs as many rows and as many
            labeled rows as the others, and the same classes (else a ValueError: fit per fold).
        y_train : list of arrays, aligned with ``train_rows``
        eval_rows, y_eval : lists of arrays, default=None
            Per-fold evaluation rows of ``X`` and labels (per-epoch ``test_accuracy``).
        row_transform : callable, default=None
            ``row_transform(x [M, R, d]) -> float32 [M, R, d]``, applied to every gathered
            batch, model m's rows with fold m's map (per-fold scaling); with it ``X`` keeps its
            float dtype. None: ``X`` is read as float32, as ``fit`` reads it.
        epoch_callback : callable, default=None
            As in ``fit``, with fold 0's ``history_`` row.

        Returns
        -------
        models : list of fitted estimators
            One per fold (a single model each, like ``fit``'s), each with its ``history_``.
        """
        X = check_array(X, dtype=np.float32 if row_transform is None else FLOAT_DTYPES)
        folds = self._fold_rows(X, train_rows, y_train, eval_rows, y_eval)
        device = resolve_device(self.device)
        X_t = torch.as_tensor(X, device=device)

        def rows(key):
            return torch.as_tensor(np.stack(folds[key]), device=device)

        data = StackedRows(X_t, rows("labeled"), rows("codes"), rows("train"), row_transform)
        evals = None if folds["eval"] is None else StackedRows(
            X_t, rows("eval"), rows("eval_codes"), transform=row_transform)
        stack = clone(self)
        stack.classes_, stack.n_features_in_ = folds["classes"], X.shape[1]
        histories = stack._train(data, evals, device, epoch_callback)
        return [self._take_fold(stack, f, history) for f, history in enumerate(histories)]

    def _train(self, data: StackedRows, evals, device, epoch_callback) -> list[list[dict]]:
        init_seed, train_seed = self._seeds()
        init_gen = torch.Generator().manual_seed(init_seed)
        rng = torch.Generator(device=device).manual_seed(train_seed)
        step = self._make_step(data, len(self.classes_), init_gen, rng, device)
        for name, value in step.fitted_attributes().items():
            setattr(self, name, value)
        self.device_ = device
        histories = train_stacked(step, data, evals, epochs=int(self.epochs),
                                  precision=self.precision, epoch_callback=epoch_callback,
                                  verbose=bool(self.verbose))
        self.n_iter_ = len(histories[0])
        return histories

    def _take_fold(self, stack, f: int, history: list[dict]):
        """Model ``f`` of a trained stack as a fitted single-model clone of ``self``."""
        one = clone(self)
        for name, value in vars(stack).items():
            if name.endswith("_") and not name.startswith("_"):
                setattr(one, name, take_model(value, f) if isinstance(value, nn.Module) else value)
        one.history_ = history
        return one

    def _seeds(self) -> tuple[int, int]:
        """Two seeds from ``random_state``: one for weight init (CPU), one for training noise."""
        rs = check_random_state(self.random_state)
        return int(rs.randint(0, 2**31 - 1)), int(rs.randint(0, 2**31 - 1))

    # ---------------------------------------------------------------- labels and folds

    def _split_labels(self, y: np.ndarray):
        """-> (mask of labeled rows, sorted classes, int64 codes of the labeled rows)."""
        labeled = ~_unlabeled_mask(y)
        if not labeled.any():
            raise ValueError(
                f"{type(self).__name__} needs labeled rows, but every y is -1 (unlabeled): "
                "give at least two labeled rows of different classes."
            )
        y_lab = y[labeled]
        check_classification_targets(y_lab)
        classes, y_enc = np.unique(y_lab, return_inverse=True)
        if len(classes) < 2:
            raise ValueError(
                f"{type(self).__name__} needs at least 2 classes among the labeled rows; got 1 "
                f"class ({classes[0]!r}). Label rows of another class too."
            )
        return labeled, classes, y_enc.astype(np.int64)

    def _encode_eval(self, eval_set):
        """(X_test, y_test) -> (float32 X, int64 codes with -1 for labels never seen in fit)."""
        try:
            X_e, y_e = eval_set
        except (TypeError, ValueError):
            raise ValueError("eval_set must be a pair (X_test, y_test).") from None
        X_e = validate_data(self, X_e, dtype=np.float32, reset=False)
        y_e = np.asarray(y_e).ravel()
        if len(y_e) != len(X_e):
            raise ValueError(f"eval_set has {len(X_e)} rows in X but {len(y_e)} labels.")
        return X_e, label_codes(self.classes_, y_e)

    def _fold_rows(self, X, train_rows, y_train, eval_rows, y_eval) -> dict:
        """Per-fold row indices into X (training, labeled, eval) and codes; clear errors."""
        n_folds = len(train_rows)
        if n_folds == 0 or len(y_train) != n_folds:
            raise ValueError(
                f"train_rows and y_train need one entry per fold; got {n_folds} and {len(y_train)}."
            )
        out = {"train": [], "labeled": [], "codes": [], "classes": None}
        for f in range(n_folds):
            rows = np.asarray(train_rows[f], dtype=np.int64).ravel()
            y = np.asarray(y_train[f]).ravel()
            if len(rows) != len(y):
                raise ValueError(f"fold {f}: {len(rows)} train_rows but {len(y)} labels.")
            if rows.size and (rows.min() < 0 or rows.max() >= len(X)):
                raise ValueError(f"fold {f}: train_rows must index the {len(X)} rows of X.")
            try:
                labeled, classes, codes = self._split_labels(y)
            except ValueError as err:
                raise ValueError(f"fold {f}: {err}") from None
            if out["classes"] is None:
                out["classes"] = classes
            elif not np.array_equal(out["classes"], classes):
                raise ValueError(
                    f"fold {f} has labeled classes {list(classes)}, fold 0 has "
                    f"{list(out['classes'])}: batched folds must share classes; use fit per fold."
                )
            out["train"].append(rows)
            out["labeled"].append(rows[labeled])
            out["codes"].append(codes)
        for key, what in (("train", "training"), ("labeled", "labeled")):
            sizes = {len(r) for r in out[key]}
            if len(sizes) > 1:
                raise ValueError(
                    f"batched folds need the same number of {what} rows; got {sorted(sizes)}. "
                    "Use fit per fold for unequal folds."
                )
        out["eval"] = out["eval_codes"] = None
        if eval_rows is not None:
            if y_eval is None or len(eval_rows) != n_folds or len(y_eval) != n_folds:
                raise ValueError("eval_rows and y_eval need one entry per fold, given together.")
            out["eval"] = [np.asarray(r, dtype=np.int64).ravel() for r in eval_rows]
            out["eval_codes"] = [label_codes(out["classes"], y) for y in y_eval]
            for f, (rows, codes) in enumerate(zip(out["eval"], out["eval_codes"])):
                if len(rows) != len(codes):
                    raise ValueError(f"fold {f}: {len(rows)} eval_rows but {len(codes)} labels.")
            if len({len(r) for r in out["eval"]}) > 1:
                raise ValueError("batched folds need the same number of eval rows per fold.")
        return out

    # ---------------------------------------------------------------- inference

    def _logits(self, X: np.ndarray) -> torch.Tensor:
        """Inference logits ``[M, n, K]`` (no noise), in chunks, float32, on the fitted device."""
        disc = self.discriminator_
        was_training = disc.training
        disc.eval()
        n_models = disc.out.weight.shape[0]
        try:
            Xt = torch.as_tensor(X, dtype=torch.float32, device=self.device_)
            outs = []
            with torch.no_grad(), autocast(self.device_, self.precision):
                for start in range(0, Xt.shape[0], self._predict_chunk):
                    chunk = Xt[start : start + self._predict_chunk]
                    outs.append(disc(chunk.unsqueeze(0).expand(n_models, -1, -1))[0].float())
            return torch.cat(outs, dim=1) if outs else torch.zeros(
                n_models, 0, len(self.classes_), device=self.device_)
        finally:
            disc.train(was_training)

    def predict_proba(self, X) -> np.ndarray:
        """Softmax over the K class logits (for the GAN: p(class | x, x is real))."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float32, reset=False)
        return torch.softmax(self._logits(X)[0], dim=-1).cpu().double().numpy()

    def predict(self, X) -> np.ndarray:
        """Argmax over the K logits, as the paper scores accuracy."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float32, reset=False)
        return self.classes_[self._logits(X)[0].argmax(-1).cpu().numpy()]
