"""The authors' three models as grid entries (conf/model/original_*.yaml), run as they are.

Each class evaluates a whole fold through their own function (their scaling, their labeled
selection, their training), so it is a *fold evaluator*, not a scikit-learn estimator: the
runner calls ``check_ready()`` before any work, then ``evaluate_fold(...)`` per fold with the
raw features and the full training labels. ``BaseEstimator`` gives ``get_params``/``set_params``
so profile budgets (``epochs``) apply as for any other model.
"""
from __future__ import annotations

import time

import numpy as np
from sklearn.base import BaseEstimator

from mrbench.original.driver import call_original
from mrbench.original.locate import find_clone, find_python


def their_labeled_per_class(labeled_pct: float) -> int:
    """Their rule, applied inside their functions: int(10 * p) rows per material."""
    return int(10 * float(labeled_pct))


class _OriginalFold(BaseEstimator):
    _mrbench_fold_evaluator = True
    module = function = ""

    def check_ready(self) -> None:
        """Raise ConfigError (what to set) unless the clone and its interpreter are there."""
        find_clone(self.original, self.module)
        find_python(self.python)

    def _kwargs(self, labeled_pct: float) -> dict:
        return {"percentlabeled": float(labeled_pct)}

    def evaluate_fold(self, X_train, y_train, X_test, y_test, *, labeled_pct, seed) -> dict:
        """Their test error on this fold as accuracy; ``fit_time`` is their call (for the GAN
        including Theano's graph build), ``wall_time`` adds process start and imports."""
        clone, python = find_clone(self.original, self.module), find_python(self.python)
        y_train, y_test = np.asarray(y_train), np.asarray(y_test)
        need = their_labeled_per_class(labeled_pct)
        have = np.bincount(y_train, minlength=6)
        if len(have) != 6 or have.min() < need:
            raise ValueError(f"the original takes int(10 x {labeled_pct}) = {need} labeled rows "
                             f"of each of its 6 materials; this fold's training rows per "
                             f"material are {have.tolist()}")
        t0 = time.perf_counter()
        out = call_original(clone, python, self.module, self.function, X_train, y_train, X_test,
                            y_test, self._kwargs(labeled_pct), seed=seed, timeout=self.timeout,
                            threads=self.threads)
        wall = time.perf_counter() - t0
        self.python_version_ = out.get("python")  # which interpreter ran it (not a metric)
        # Numbers only: the runner may log every entry as a metric.
        return {"accuracy": 1.0 - float(out["error"]), "error": float(out["error"]),
                "fit_time": float(out["seconds"]), "wall_time": wall,
                "labeled_per_class": need}


class OriginalGAN(_OriginalFold):
    """The authors' ``mr_gan`` (Keras 2.0.9 + Theano), ``epochs`` per fold; ``percentunlabeled``
    is their table-6 argument (None: every training row is unlabeled data)."""
    module = function = "mr_gan"

    def __init__(self, original=None, epochs=100, percentunlabeled=None, python=None,
                 timeout=7200.0, threads=None):
        self.original = original
        self.epochs = epochs
        self.percentunlabeled = percentunlabeled
        self.python = python
        self.timeout = timeout
        self.threads = threads

    def _kwargs(self, labeled_pct):
        kw = {"percentlabeled": float(labeled_pct), "epochs": int(self.epochs)}
        if self.percentunlabeled is not None:
            kw["percentunlabeled"] = float(self.percentunlabeled)
        return kw


class OriginalSVM(_OriginalFold):
    """The authors' ``mr_svm``: SVC(rbf, C=1) of scikit-learn 0.19 (gamma 'auto')."""
    module = function = "mr_svm"

    def __init__(self, original=None, python=None, timeout=3600.0, threads=None):
        self.original = original
        self.python = python
        self.timeout = timeout
        self.threads = threads


class OriginalMLP(_OriginalFold):
    """The authors' ``mr_nn``: their supervised network (100 epochs fixed inside their code)."""
    module = function = "mr_nn"

    def __init__(self, original=None, python=None, timeout=7200.0, threads=None):
        self.original = original
        self.python = python
        self.timeout = timeout
        self.threads = threads
