"""`make server`: one MLflow tracking server that many workers log to.

The joblib launcher's 2 worker processes, pointed at the server by MLFLOW_TRACKING_URI (as
SLURM jobs would be), must record every grid point exactly once, in the mrbench experiment
(not Default), with their artifacts in the server's explicit artifacts destination.
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from mrbench import tracking, ui

ROOT = Path(__file__).resolve().parent.parent
GRID = {"modality": ["force", "temperature"], "labeled_pct": ["4", "100"]}


@pytest.fixture
def ui_home(tmp_path, monkeypatch):
    """A project folder in tmp_path whose default store `make server` opens; no
    MLFLOW_TRACKING_URI, as in a fresh shell."""
    monkeypatch.setenv("MRBENCH_HOME", str(tmp_path))
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.delenv(tracking.EXPERIMENT_ENV, raising=False)
    return tmp_path


@pytest.fixture
def ui_tracking_server(ui_home, tmp_path):
    """`make server` on a free loopback port; stopped (process group) whatever happens."""
    with ui.start("server", port=0, log_path=tmp_path / "mlflow-server.log", timeout=180) as server:
        yield server


def test_server_command_line_for_another_database():
    cmd = ui.mlflow_command("server", store="postgresql://user:pw@db.example/mrbench",
                            artifacts="s3://bucket/mrbench", host="127.0.0.1", port=5123)
    assert cmd[1:4] == ["-m", "mlflow", "server"]
    assert cmd[cmd.index("--backend-store-uri") + 1] == "postgresql://user:pw@db.example/mrbench"
    assert cmd[cmd.index("--artifacts-destination") + 1] == "s3://bucket/mrbench"
    assert "--serve-artifacts" in cmd and cmd[cmd.index("--port") + 1] == "5123"
    assert "--workers" not in cmd, "a real database keeps MLflow's default workers"
    assert "--allowed-hosts" not in cmd, "loopback keeps MLflow's default (localhost) hosts"


def test_default_server_uses_the_project_store(ui_home):
    cmd = ui.mlflow_command("server")
    assert cmd[cmd.index("--backend-store-uri") + 1] == f"sqlite:///{ui_home / 'mlruns' / 'mlflow.db'}"
    assert cmd[cmd.index("--artifacts-destination") + 1] == (ui_home / "mlruns" / "artifacts").as_uri()
    assert cmd[cmd.index("--workers") + 1] == "1"
    shared = ui.mlflow_command("server", host="0.0.0.0", port=5000)
    hosts = shared[shared.index("--allowed-hosts") + 1].split(",")
    assert socket.gethostname() in hosts and f"{socket.gethostname()}:5000" in hosts and "localhost" in hosts


def test_port_in_use_names_the_port_and_the_fix(ui_home):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ui.UIError, match=rf"port {port} on 127.0.0.1 is already in use.*PORT={port + 1}"):
            ui.start("server", port=port)


def test_joblib_workers_record_every_grid_point_once(ui_tracking_server, tmp_path):
    server = ui_tracking_server
    workdir = tmp_path / "elsewhere"  # where the workers run: nothing may be written here
    workdir.mkdir()
    env = dict(os.environ, MLFLOW_TRACKING_URI=server.url, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "mrbench", "-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
           "profile=smoke", "model=svm", f"cache_dir={tmp_path}/cache", f"hydra.sweep.dir={tmp_path}/multirun",
           *(f"{axis}={','.join(values)}" for axis, values in GRID.items())]
    proc = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True, timeout=420)
    assert proc.returncode == 0, f"sweep failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"

    c = MlflowClient(tracking_uri=server.url)
    exp = c.get_experiment_by_name("mrbench")
    assert exp.experiment_id == server.experiment_id
    parents = c.search_runs([exp.experiment_id], filter_string="tags.`mrbench.run_kind` = 'grid_point'")
    points = sorted((r.data.params["modality"], r.data.tags["axis_value"]) for r in parents)
    expected = sorted((m, p) for m in GRID["modality"] for p in GRID["labeled_pct"])
    assert points == expected, "every grid point exactly once"
    assert {r.info.status for r in parents} == {"FINISHED"}
    assert {r.data.params["model"] for r in parents} == {"svm"}
    folds = c.search_runs([exp.experiment_id], filter_string="tags.`mrbench.run_kind` = 'fold'")
    assert len(folds) == 2 * len(parents), "smoke profile: two folds per grid point"
    assert not c.search_runs(["0"]), "runs landed in the Default experiment"

    # Artifacts went through the server into its explicit destination, not a local folder.
    assert exp.artifact_location.startswith("mlflow-artifacts:")
    names = {a.path for a in c.list_artifacts(parents[0].info.run_id)}
    assert {"config.yaml", "folds.csv", "confusion.csv"} <= names
    dest = tmp_path / "mlruns" / "artifacts"
    assert len(list(dest.rglob("folds.csv"))) == len(parents)
    assert not any(p.name in ("mlruns", "mlartifacts", "mlflow.db") for p in workdir.rglob("*")), \
        f"workers wrote a local store in their working folder: {sorted(workdir.rglob('*'))}"


def test_postgresql_store_without_its_driver_says_what_to_install(ui_home):
    pytest.importorskip("sqlalchemy")
    try:
        import psycopg2  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("psycopg2 is installed here")
    with pytest.raises(ui.UIError, match=r"pip install psycopg2-binary") as err:
        ui.start("server", store="postgresql://user:secret@127.0.0.1/mrbench", port=0)
    assert "secret" not in str(err.value) and "user:***@" in str(err.value)
