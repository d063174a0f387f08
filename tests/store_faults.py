"""Faults injected into the results store's calls: the one helper the interrupt and resume tests share."""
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
