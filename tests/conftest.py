"""Shared fixtures: an isolated MLflow store and feature cache per test, Hydra composition."""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

# Tests train tiny networks: one thread avoids OpenMP spin overhead (and oversubscription
# when pytest's subprocess tests run sweeps); subprocesses inherit it through the env.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MLFLOW_LOGGING_LEVEL", "WARNING")
# No MLflow usage telemetry from tests (MLflow reads this when it is imported: before any test
# module imports it).
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
# Machine-dependent choices (threads, stacked folds on CPU) must not depend on a bench record
# left on the machine running the tests.
os.environ["MRBENCH_BENCH_RECORD"] = str(Path(os.devnull) / "no-bench-record.json")
# Every MLflow call on a SQLite store commits, and on a VM's disk each commit's fsync is slow
# (restoring the published points into a store: 110 s on disk, 74 s on tmpfs, on a loaded 2-core
# Skylake-SP). So tests' temporary files (tmp_path, and the subprocesses' TMPDIR) go to tmpfs
# where the machine has one, unless the caller chose a TMPDIR.
_SHM = Path("/dev/shm")
if "TMPDIR" not in os.environ and _SHM.is_dir() and os.access(_SHM, os.W_OK):
    os.environ["TMPDIR"] = str(_SHM)
    tempfile.tempdir = None  # computed again from TMPDIR
# The noise kernel is built into a temporary folder, not the user's ~/.cache (subprocesses too).
if "MRBENCH_KERNEL_DIR" not in os.environ:
    os.environ["MRBENCH_KERNEL_DIR"] = tempfile.mkdtemp(prefix="mrbench-kernels-")
    atexit.register(shutil.rmtree, os.environ["MRBENCH_KERNEL_DIR"], True)

import pytest
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parent.parent
CONF = ROOT / "conf"

# `make test` runs two xdist workers with `--dist loadfile --no-loadscope-reorder`: whole files,
# handed out in collection order (without the flag xdist reorders them by test count, which puts
# the long files with few tests last). The files that take a minute or more on a 2-core machine
# are collected first, longest first, so neither worker is left alone with one at the end.
LONG_FILES = ("test_sweeps.py", "test_server.py", "test_gan.py", "test_report.py", "test_bad_inputs.py",
              "test_runner.py", "test_convergence.py", "test_cli_errors.py", "test_bench.py", "test_browser.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONG_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest keep their order


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    """Tiny networks gain nothing from threads, and on a shared 2-core machine OpenMP's
    spinning threads make them up to 30x slower; restore the caller's setting afterwards."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def empty_store_file(tmp_path_factory) -> Path:
    """An initialised, empty SQLite store, made once: MLflow's schema migrations take ~7 s,
    so each test copies this file instead of migrating a new database."""
    from mlflow.tracking import MlflowClient

    path = tmp_path_factory.mktemp("template") / "mlflow.db"
    MlflowClient(f"sqlite:///{path}").search_experiments()
    return path


@pytest.fixture(scope="session")
def fresh_store(empty_store_file):
    """fresh_store(home, monkeypatch) -> URI: points the environment at a new, empty store
    under home/mlruns (a copy of the template), for tests that need a second or a module store."""
    def make(home: Path, monkeypatch) -> str:
        (home / "mlruns").mkdir(parents=True, exist_ok=True)
        shutil.copy(empty_store_file, home / "mlruns" / "mlflow.db")
        uri = f"sqlite:///{home}/mlruns/mlflow.db"
        monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
        monkeypatch.setenv("MRBENCH_HOME", str(home))
        monkeypatch.delenv("MRBENCH_EXPERIMENT_ID", raising=False)
        return uri
    return make


@pytest.fixture
def store(tmp_path, monkeypatch, fresh_store):
    """A fresh SQLite MLflow store in tmp_path; returns its URI."""
    return fresh_store(tmp_path, monkeypatch)


@pytest.fixture
def make_cfg(tmp_path):
    """Compose the project's config with overrides (the smoke profile unless told otherwise)."""
    from mrbench.config import register

    register()

    def _make(*overrides: str, profile: str = "smoke"):
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return compose("config", overrides=[f"profile={profile}", f"cache_dir={tmp_path}/cache", *overrides])

    return _make
