"""Faults injected into the results store's calls, and a spy on the folds the runner fits: the helpers
the interrupt and resume tests share."""
from __future__ import annotations

from mrbench.mlflow_store import MlflowStore


def after_store_call(monkeypatch, method: str, then):
    """`MlflowStore.<method>` does its work, then `then()` runs (a signal, a raise) before the call
    returns; gives back the real method, for a test that puts it back mid-way."""
    real = getattr(MlflowStore, method)

    def call_then(self, *args, **kwargs):
        out = real(self, *args, **kwargs)
        then()
        return out

    monkeypatch.setattr(MlflowStore, method, call_then)
    return real


def fitted_folds(monkeypatch) -> list[list[int]]:
    """The fold indices each call of the runner's `evaluate` was asked to fit, call by call."""
    from mrbench import runner

    calls, real = [], runner.evaluate

    def spy(make_estimator, X, y, folds, **kwargs):
        calls.append([f.index for f in folds])
        return real(make_estimator, X, y, folds, **kwargs)

    monkeypatch.setattr(runner, "evaluate", spy)
    return calls
