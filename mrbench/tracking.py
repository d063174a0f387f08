"""MLflow tracking: the store is both the record of every result and the cache of finished work.

Designed around three MLflow 3.x traps seen on this machine:
- two processes creating a fresh SQLite store at once corrupt it -> the store is initialised
  once, under a file lock, before any worker starts (`mrbench.store_callback`, `init_store`);
- workers racing to create an experiment can land runs in "Default" -> the experiment is
  created up front and its id handed to workers (`MRBENCH_EXPERIMENT_ID`), runs are created
  with an explicit experiment id;
- `metrics.*` in `search_runs` is only the last value -> per-fold accuracies are logged with a
  step and read back with `get_metric_history`, and also written as `folds.csv`.
We use `MlflowClient` throughout (no fluent global run state), which also keeps MLflow from
printing a run URL per run into the log.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import time
from pathlib import Path
from typing import Iterable

import mrbench.telemetry_off  # noqa: F401  (before MLflow: its telemetry stays off)
from mlflow.entities import Metric, Param, RunStatus, ViewType
from mlflow.tracking import MlflowClient

RUN_KIND_TAG = "mrbench.run_kind"
KEY_TAG = "mrbench.key"
ERROR_TAG = "mrbench.error"
HOST_TAG = "mrbench.host"
PID_TAG = "mrbench.pid"
HEARTBEAT_TAG = "mrbench.heartbeat"
CPU_TAG = "machine.cpu"  # the CPU that measured a grid point (`mrbench.cpu.cpu_summary`)
CURVE_PREFIX = "curve."  # per-epoch fold metrics (step = epoch): `curve.test_accuracy`, `curve.g_loss`, ...
EXPERIMENT_ENV = "MRBENCH_EXPERIMENT_ID"
GRID_TOTAL_ENV = "MRBENCH_GRID_TOTAL"


def project_home() -> Path:
    """The project folder that holds the default store (MRBENCH_HOME, else the working directory)."""
    return Path(os.environ.get("MRBENCH_HOME", os.getcwd())).resolve()


def default_store() -> tuple[str, str]:
    """The embedded store: SQLite in the project folder with the artifacts beside it."""
    root = project_home() / "mlruns"
    return f"sqlite:///{root / 'mlflow.db'}", (root / "artifacts").as_uri()


def tracking_uri() -> str:
    """MLFLOW_TRACKING_URI when set (a server, another database), else the embedded store."""
    return os.environ.get("MLFLOW_TRACKING_URI") or default_store()[0]


def client() -> MlflowClient:
    return MlflowClient(tracking_uri=tracking_uri())


@contextlib.contextmanager
def _store_lock():
    """Serialise store creation between processes on one machine (SQLite stores only)."""
    uri = tracking_uri()
    if not uri.startswith("sqlite:///"):
        yield
        return
    db = Path(uri[len("sqlite:///"):])
    db.parent.mkdir(parents=True, exist_ok=True)
    with open(db.parent / ".mrbench-init.lock", "w") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def artifact_location(experiment_name: str) -> str | None:
    """Artifacts beside a SQLite database (never in the caller's working folder); a server
    (http) decides for itself."""
    uri = tracking_uri()
    if uri.startswith("sqlite:///"):
        db = Path(uri[len("sqlite:///"):])
        return (db.parent / "artifacts" / experiment_name).as_uri()
    return None


EXPERIMENT_KIND_TAG = "mlflow.experimentKind"  # read by MLflow 3's UI (main.js: useExperimentKind)
EXPERIMENT_KIND = "custom_model_development"   # MLflow's "model training" kind; not GenAI


def init_store(experiment_name: str) -> str:
    """Create the store (if new) and the experiment (if new); return the experiment id.

    The experiment is tagged as model training (`mlflow.experimentKind`): without it MLflow 3
    infers a kind, and opening a parent run switches its sidebar to the GenAI "Evaluations"
    mode. An experiment made before that tag existed gets it here too (`make ui` also stores
    the runs view's default columns, `mrbench.ui.set_up_view`).
    """
    from mlflow.exceptions import MlflowException

    with _store_lock():
        c = client()
        exp = c.get_experiment_by_name(experiment_name)
        if exp is None:
            try:
                return c.create_experiment(experiment_name, artifact_location=artifact_location(experiment_name),
                                           tags={EXPERIMENT_KIND_TAG: EXPERIMENT_KIND})
            except MlflowException as exc:  # another process created it first (a server has no file lock)
                exp = c.get_experiment_by_name(experiment_name)
                if exp is None:
                    raise exc
        if exp.tags.get(EXPERIMENT_KIND_TAG) != EXPERIMENT_KIND:
            c.set_experiment_tag(exp.experiment_id, EXPERIMENT_KIND_TAG, EXPERIMENT_KIND)
        return exp.experiment_id


def experiment_id(experiment_name: str) -> str:
    """The id handed down by the launching process, else look it up (creating it if needed)."""
    exp_id = os.environ.get(EXPERIMENT_ENV)
    if exp_id:
        exp = client().get_experiment(exp_id)
        if exp.name == experiment_name:
            return exp_id
    return init_store(experiment_name)


OUTCOMES_FILE = "mrbench-outcomes.jsonl"


def record_outcome(sweep_dir: str | os.PathLike, outcome: dict) -> None:
    """Append one grid point's outcome to the sweep's outcome file (read at the sweep's end
    by the launching process, whichever launcher ran the job)."""
    import json

    path = Path(sweep_dir).resolve() / OUTCOMES_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        fh.write(json.dumps(outcome) + "\n")


def read_outcomes(sweep_dir: str | os.PathLike) -> list[dict]:
    import json

    path = Path(sweep_dir).resolve() / OUTCOMES_FILE
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def flatten(d: dict, prefix: str = "") -> dict[str, str]:
    """Nested config -> {'a.b': 'value'} with MLflow-safe string values."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, float):
            out[key] = format(v, "g")  # labeled_pct = '4', as a researcher would filter on it
        else:
            out[key] = str(v)[:6000]
    return out


def _chunks(items: list, n: int) -> Iterable[list]:
    for i in range(0, len(items), n):
        yield items[i : i + n]


def log_params(run_id: str, params: dict[str, str], tags: dict[str, str] | None = None) -> None:
    """Params (and tags) in as few requests as MLflow allows (100 params per batch)."""
    from mlflow.entities import RunTag

    c = client()
    chunks = list(_chunks([Param(k, v) for k, v in params.items()], 100)) or [[]]
    for i, chunk in enumerate(chunks):
        c.log_batch(run_id, params=chunk, tags=[RunTag(k, v) for k, v in (tags or {}).items()] if i == 0 else [])


def _curve_metrics(history: list[dict], now: int) -> list[Metric]:
    ms = []
    for epoch, row in enumerate(history or []):
        for k, v in row.items():
            if k == "epoch" or v is None:
                continue
            try:
                ms.append(Metric(f"{CURVE_PREFIX}{k}", float(v), now, epoch))
            except (TypeError, ValueError):
                continue
    return ms


def log_metrics(run_id: str, metrics: dict[str, float], step: int = 0, *, curves: list[dict] | None = None,
                tags: dict[str, str] | None = None) -> None:
    """Metrics, per-epoch curves (`curve.<name>`, step = epoch) and tags, batched."""
    from mlflow.entities import RunTag

    now = int(time.time() * 1000)
    ms = [Metric(k, float(v), now, step) for k, v in metrics.items() if v is not None] + _curve_metrics(curves, now)
    chunks = list(_chunks(ms, 1000)) or [[]]
    for i, chunk in enumerate(chunks):
        client().log_batch(run_id, metrics=chunk,
                           tags=[RunTag(k, v) for k, v in (tags or {}).items()] if i == 0 else [])


def start_run(exp_id: str, name: str, tags: dict[str, str], parent_id: str | None = None) -> str:
    all_tags = dict(tags)
    all_tags[HOST_TAG] = socket.gethostname()
    all_tags[PID_TAG] = str(os.getpid())
    all_tags[HEARTBEAT_TAG] = str(int(time.time()))
    if parent_id:
        all_tags["mlflow.parentRunId"] = parent_id
    run = client().create_run(exp_id, run_name=name, tags=all_tags)
    return run.info.run_id


def end_run(run_id: str, status: str = "FINISHED", error: str | None = None) -> None:
    c = client()
    if error:
        c.set_tag(run_id, ERROR_TAG, error[:5000])
    c.set_terminated(run_id, status=status)


def find_runs(exp_id: str, key: str) -> list:
    """Parent runs of one grid point key, newest first, whatever their status."""
    return client().search_runs(
        [exp_id],
        filter_string=f"tags.`{KEY_TAG}` = '{key}'",
        run_view_type=ViewType.ACTIVE_ONLY,
        order_by=["attributes.start_time DESC"],
        max_results=100,
    )


def child_runs(exp_id: str, run_id: str, oldest_first: bool = False, mlflow_client=None) -> list:
    """The fold runs of one grid-point run (its children), deleted ones left out."""
    return (mlflow_client or client()).search_runs([exp_id], filter_string=f"tags.`mlflow.parentRunId` = '{run_id}'",
                                run_view_type=ViewType.ACTIVE_ONLY, max_results=5000,
                                order_by=["attributes.start_time ASC"] if oldest_first else None)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def is_orphaned(run, stale_seconds: float) -> bool:
    """A RUNNING run that will never finish: on this host its process is gone (SIGKILL,
    crash); on another host (a SLURM job) its heartbeat is older than `stale_seconds`."""
    tags = run.data.tags
    if tags.get(HOST_TAG) != socket.gethostname():
        try:
            beat = float(tags.get(HEARTBEAT_TAG, "0"))
        except ValueError:
            beat = 0.0
        return time.time() - beat > stale_seconds
    try:
        pid = int(tags.get(PID_TAG, "-1"))
    except ValueError:
        return False
    return pid != os.getpid() and not _pid_alive(pid)


def mark_killed(run, reason: str) -> None:
    """Close a run that can no longer finish, and its open children, as KILLED."""
    c = client()
    for child in child_runs(run.info.experiment_id, run.info.run_id):  # finished folds too: none of a killed grid point counts
        c.set_terminated(child.info.run_id, status="KILLED")
    c.set_tag(run.info.run_id, ERROR_TAG, reason)
    c.set_terminated(run.info.run_id, status="KILLED")


__all__ = [
    "RunStatus", "init_store", "experiment_id", "tracking_uri", "client",
    "flatten", "log_params", "log_metrics", "start_run", "end_run", "find_runs", "child_runs",
    "is_orphaned", "mark_killed", "record_outcome", "read_outcomes",
]
