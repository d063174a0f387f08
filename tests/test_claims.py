"""The atomic claim: eight processes start the same grid point at the same instant, on SQLite
and through a real `mlflow server`, five times each; exactly one of them runs it."""
from __future__ import annotations

import multiprocessing as mp
import os
import shutil
import socket
import subprocess
import sys
import time
from collections import Counter

import pytest

from stored_runs import grid_points

STARTERS, ROUNDS = 8, 5


def _starter(uri: str, barrier, results, worker: int) -> None:
    """One worker process: in every round, claim the round's key at the barrier; the winner
    'works' a moment and finishes, the others must yield."""
    os.environ["MLFLOW_TRACKING_URI"] = uri
    os.environ.pop("MRBENCH_EXPERIMENT_ID", None)
    from mrbench import tracking
    from mrbench.mlflow_store import MlflowStore
    from mrbench.results_store import Claim

    store = MlflowStore()
    store.experiment_id  # connect before the race, as a worker does at start-up
    for r in range(ROUNDS):
        key = f"race-{r}"
        barrier.wait(timeout=120)
        out = store.claim(key, f"race {r}", {tracking.RUN_KIND_TAG: "grid_point", tracking.KEY_TAG: key},
                          {"round": str(r)})
        if isinstance(out, Claim):
            time.sleep(0.5)
            store.finish(out, {"accuracy_mean": 1.0}, [])
        results.put((r, worker, type(out).__name__))


def _race(uri: str) -> Counter:
    # Fresh processes, as separate workers are, forked from a server that imported MLflow once:
    # eight spawned interpreters importing it each took most of this test's minute on 2 cores.
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["mrbench.mlflow_store", "mrbench.tracking", "mrbench.results_store"])
    barrier, results = ctx.Barrier(STARTERS), ctx.Queue()
    procs = [ctx.Process(target=_starter, args=(uri, barrier, results, w)) for w in range(STARTERS)]
    for p in procs:
        p.start()
    outcomes = [results.get(timeout=300) for _ in range(STARTERS * ROUNDS)]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    return Counter((r, kind) for r, _, kind in outcomes)


def _check(uri: str, outcomes: Counter) -> None:
    runs = grid_points(uri)
    per_key = Counter(r.data.tags["mrbench.key"] for r in runs if r.info.status == "FINISHED")
    assert per_key == Counter({f"race-{r}": 1 for r in range(ROUNDS)}), per_key
    for r in range(ROUNDS):
        assert outcomes[(r, "Claim")] == 1, outcomes
        assert outcomes[(r, "Claim")] + outcomes[(r, "Busy")] + outcomes[(r, "Finished")] == STARTERS
    assert not [r for r in runs if r.info.status == "RUNNING"], "a loser left a run behind"


def test_eight_starters_on_sqlite_never_run_a_point_twice(tmp_path, empty_store_file):
    shutil.copy(empty_store_file, tmp_path / "mlflow.db")
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    _check(uri, _race(uri))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def mlflow_server(tmp_path, empty_store_file):
    shutil.copy(empty_store_file, tmp_path / "server.db")
    port = _free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mlflow", "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "2",
         "--backend-store-uri", f"sqlite:///{tmp_path}/server.db", "--default-artifact-root", str(tmp_path / "art")],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    uri = f"http://127.0.0.1:{port}"
    import requests

    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            if requests.get(uri + "/health", timeout=2).ok:
                break
        except requests.RequestException:
            time.sleep(0.5)
    else:
        proc.kill()
        pytest.fail("mlflow server did not start")
    yield uri
    os.killpg(proc.pid, 15)
    proc.wait(timeout=30)


@pytest.mark.slow  # ~60 s (a server and 8 spawned workers): `make test-slow`; the SQLite race runs by default
def test_eight_starters_through_a_server_never_run_a_point_twice(mlflow_server):
    _check(mlflow_server, _race(mlflow_server))
