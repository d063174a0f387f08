"""Ctrl-C at the two store writes that must not be cut (the claim and the finished result), and
SIGTERM recorded as Ctrl-C is."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import weakref
from pathlib import Path

import pytest

from mrbench import runner, tracking
from mrbench.interrupts import Terminated, held_interrupts, terminate_as_interrupt
from store_faults import after_store_call
from stored_runs import grid_points

ROOT = Path(__file__).resolve().parent.parent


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
    (run,) = grid_points(store_uri)
    return run


def test_ctrl_c_during_the_claim_leaves_the_point_killed_as_interrupted(store, make_cfg, monkeypatch):
    after_store_call(monkeypatch, "claim", _ctrl_c)  # the run exists: a Ctrl-C before the claim returns
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm"), model_name="svm")
    run = _only_point(store)
    assert run.info.status == "KILLED", "a Ctrl-C inside the claim left a RUNNING run nobody closes"
    assert "interrupted" in run.data.tags[tracking.ERROR_TAG]


def test_ctrl_c_while_the_result_is_written_keeps_it_finished(store, make_cfg, monkeypatch):
    after_store_call(monkeypatch, "finish", _ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm"), model_name="svm")
    assert _only_point(store).info.status == "FINISHED", "a stored result was turned KILLED"


# -- SIGTERM: what `kill` and schedulers send a background job ----------------------------

@pytest.fixture
def sigterm_raises():
    """SIGTERM as the CLI has it (`Terminated`), restored to Python's default afterwards."""
    old = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        with terminate_as_interrupt():
            yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _kill():
    os.kill(os.getpid(), signal.SIGTERM)


def test_sigterm_raises_terminated_only_inside_the_block():
    old = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        with terminate_as_interrupt():
            with pytest.raises(Terminated):
                _kill()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGTERM, old)


def test_someone_elses_sigterm_handler_is_left_alone():
    seen = []
    old = signal.signal(signal.SIGTERM, lambda s, f: seen.append(s))
    try:
        with terminate_as_interrupt():
            _kill()
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, old)


def test_a_held_sigterm_arrives_after_the_block(sigterm_raises):
    reached_end = False
    with pytest.raises(Terminated):
        with held_interrupts():
            _kill()
            reached_end = True
    assert reached_end


def test_sigterm_between_folds_leaves_the_point_killed_as_terminated(store, make_cfg, monkeypatch, sigterm_raises):
    after_store_call(monkeypatch, "record_fold", _kill)
    with pytest.raises(Terminated):
        runner.run(make_cfg("model=svm"), model_name="svm")
    run = _only_point(store)
    assert run.info.status == "KILLED"
    assert run.data.tags[tracking.ERROR_TAG].startswith("terminated (SIGTERM) before it finished")


class _Collected:
    """An object whose weakref callback is where the stop signal lands (as garbage collection can)."""


def _stop_inside_a_weakref_callback(sig: int) -> None:
    obj = _Collected()
    ref = weakref.ref(obj, lambda r: (os.kill(os.getpid(), sig), sum(range(1000))))
    del obj  # the callback runs here; an exception raised in it is "ignored" by Python
    assert ref() is None


def _run_on_until_stopped(seconds: float = 5.0) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sum(range(1000))


@pytest.mark.parametrize("sig, stop", [(signal.SIGTERM, Terminated), (signal.SIGINT, KeyboardInterrupt)])
def test_a_stop_landing_in_a_weakref_callback_is_not_lost(sigterm_raises, capfd, sig, stop):
    # Seen in CI: SIGTERM arrived while the GC ran a WeakValueDictionary callback; Python printed
    # the Terminated as an ignored exception and the 100,000-epoch point trained on.
    with pytest.raises(stop):
        _stop_inside_a_weakref_callback(sig)
        _run_on_until_stopped()
    assert "Traceback" not in capfd.readouterr().err


def test_other_ignored_exceptions_still_reach_the_previous_hook(sigterm_raises):
    seen = []
    old, sys.unraisablehook = sys.unraisablehook, lambda u: seen.append(type(u.exc_value))
    try:
        with terminate_as_interrupt():  # nested: the hook it puts in front passes these on
            obj = _Collected()
            ref = weakref.ref(obj, lambda r: 1 / 0)
            del obj
    finally:
        sys.unraisablehook = old
    assert ref() is None and seen == [ZeroDivisionError]


def test_kill_ends_the_cli_with_one_line_and_the_point_killed(tmp_path, store):
    # The real CLI in its own process, stopped as `kill PID` stops a background job.
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "mrbench", "model=gan", "profile=smoke", "profile.model_params.gan.epochs=100000",
           f"cache_dir={tmp_path}/cache", f"hydra.run.dir={tmp_path}/out"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 120
        while not grid_points(store) or grid_points(store)[0].info.status != "RUNNING":
            assert proc.poll() is None and time.monotonic() < deadline, "the point never started"
            time.sleep(0.5)
        proc.terminate()
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, out[-2000:]
    assert "mrbench: terminated (SIGTERM)" in out and "Traceback" not in out, out[-2000:]
    run = _only_point(store)
    assert run.info.status == "KILLED" and "terminated (SIGTERM)" in run.data.tags[tracking.ERROR_TAG]


# -- make tables: the sweep it runs is stopped with it --------------------------------------

CHILD = """import signal, sys, time
signal.signal(signal.SIGTERM, lambda *a: sys.exit(143))
signal.signal(signal.SIGINT, lambda *a: sys.exit(130))
open(sys.argv[1], "w").close()
time.sleep(60)
sys.exit(0)
"""


def _stop_once_started(marker: Path, sig: int) -> threading.Thread:
    def go():
        while not marker.exists():
            time.sleep(0.05)
        os.kill(os.getpid(), sig)  # this process alone, as `kill PID` does
    t = threading.Thread(target=go, daemon=True)
    t.start()
    return t


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stop_sent_to_make_tables_alone_reaches_its_sweep(tmp_path, sigterm_raises, monkeypatch, sig):
    from mrbench import make_tables

    monkeypatch.setattr(make_tables, "STOP_GRACE_S", 0.5)  # a Ctrl-C the child did not get: passed on after it
    marker = tmp_path / "started"
    _stop_once_started(marker, sig)
    t0 = time.monotonic()
    assert make_tables.run_sweep([sys.executable, "-c", CHILD, str(marker)]) == 143
    assert time.monotonic() - t0 < 30, "the sweep ran on after make tables was stopped"


@pytest.mark.parametrize("rc, words", [(130, "interrupted"), (143, "terminated (SIGTERM)"), (-15, "terminated (SIGTERM)")])
def test_make_tables_stops_when_its_sweep_was_stopped(store, monkeypatch, capsys, rc, words):
    from mrbench import make_tables

    calls = []
    monkeypatch.setattr(make_tables, "run_sweep", lambda cmd: calls.append(cmd) or rc)
    monkeypatch.setattr(make_tables, "table_points", lambda *a: [])
    monkeypatch.setattr(make_tables, "pending_groups",
                        lambda *a: (2, 0, [(["modality=force"], []), (["modality=temperature"], [])]))
    expected = 143 if rc == -15 else rc
    assert make_tables.main(["--profile", "smoke", "--tables", "1,2", "--no-report", "--no-published"]) == expected
    assert len(calls) == 1, "make tables went on to the next sweep"
    assert f"== make tables: {words}; run it again to resume" in capsys.readouterr().err
