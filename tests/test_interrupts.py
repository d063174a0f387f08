"""Ctrl-C at the two store writes that must not be cut: the claim and the finished result."""
from __future__ import annotations

import os
import signal

import pytest
from mlflow.tracking import MlflowClient

from mrbench import runner, tracking
from mrbench.interrupts import held_interrupts
from mrbench.mlflow_store import MlflowStore


@pytest.fixture(autouse=True)
def python_ctrl_c():
    """Ctrl-C as a terminal's Python has it (KeyboardInterrupt): pytest-xdist's workers ignore SIGINT."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def _ctrl_c():
    os.kill(os.getpid(), signal.SIGINT)


def test_a_held_ctrl_c_arrives_after_the_block_and_the_old_handler_is_back():
    before = signal.getsignal(signal.SIGINT)
    reached_end = False
    with pytest.raises(KeyboardInterrupt):
        with held_interrupts():
            _ctrl_c()
            reached_end = True
    assert reached_end and signal.getsignal(signal.SIGINT) is before


def test_a_held_ctrl_c_keeps_an_ignoring_disposition():
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with held_interrupts():
            _ctrl_c()
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)


def test_nothing_held_means_nothing_raised():
    with held_interrupts():
        pass


def _only_point(store_uri):
    c = MlflowClient(store_uri)
    exp = c.get_experiment_by_name("mrbench")
    runs = c.search_runs([exp.experiment_id], "tags.`mrbench.run_kind` = 'grid_point'")
    assert len(runs) == 1
    return runs[0]


def test_ctrl_c_during_the_claim_leaves_the_point_killed_as_interrupted(store, make_cfg, monkeypatch):
    real = MlflowStore.claim

    def claim_then_ctrl_c(self, *args, **kwargs):
        claim = real(self, *args, **kwargs)  # the run exists: a Ctrl-C before the claim returns
        _ctrl_c()
        return claim

    monkeypatch.setattr(MlflowStore, "claim", claim_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm"), model_name="svm")
    run = _only_point(store)
    assert run.info.status == "KILLED", "a Ctrl-C inside the claim left a RUNNING run nobody closes"
    assert "interrupted" in run.data.tags[tracking.ERROR_TAG]


def test_ctrl_c_while_the_result_is_written_keeps_it_finished(store, make_cfg, monkeypatch):
    real = MlflowStore.finish

    def finish_then_ctrl_c(self, *args, **kwargs):
        real(self, *args, **kwargs)
        _ctrl_c()

    monkeypatch.setattr(MlflowStore, "finish", finish_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm"), model_name="svm")
    assert _only_point(store).info.status == "FINISHED", "a stored result was turned KILLED"
