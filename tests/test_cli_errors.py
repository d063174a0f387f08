"""Bad input on the command line gets a clear error before any work starts."""
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _mrbench(tmp_path, *args, timeout=120):
    env = dict(os.environ, MRBENCH_HOME=str(tmp_path), MLFLOW_TRACKING_URI=f"sqlite:///{tmp_path}/mlflow.db")
    return subprocess.run([sys.executable, "-m", "mrbench", f"hydra.run.dir={tmp_path}/out", *args],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


def test_unknown_model_lists_the_choices(tmp_path):
    r = _mrbench(tmp_path, "model=nope")
    assert r.returncode == 2
    err = r.stderr
    assert "unknown model 'nope'" in err and "conf/model/nope.yaml" in err
    for choice in ("gan", "svm", "mlp"):
        assert choice in err


@pytest.mark.parametrize("override, message", [
    ("labeled_pct=0", "labeled_pct=0.0 is out of range"),
    ("labeled_pct=150", "labeled_pct=150.0 is out of range"),
    ("ft_seconds=5", "ft_seconds=5.0 is outside the recordings"),
    ("mic_seconds=2", "mic_seconds=2.0 is outside the recordings"),
    ("unlabeled_per_class=-3", "unlabeled_per_class=-3 must be >= 0"),
    ("modality.name=smell", "unknown modality set 'smell'"),
])
def test_impossible_values_are_refused_before_work(tmp_path, override, message):
    r = _mrbench(tmp_path, "profile=smoke", "model=svm", override)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert not (tmp_path / "mlflow.db").exists(), "a refused config still opened (created) the store"


def test_a_refused_value_is_answered_before_mlflow_and_scikit_learn_are_imported(tmp_path):
    """Imports are most of a refused command's time (6 s -> 2 s on a 2-core Skylake)."""
    env = dict(os.environ, MRBENCH_HOME=str(tmp_path), MLFLOW_TRACKING_URI=f"sqlite:///{tmp_path}/mlflow.db")
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "mrbench", f"hydra.run.dir={tmp_path}/out",
                        "labeled_pct=0"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "labeled_pct=0.0 is out of range" in r.stderr, r.stderr[-2000:]
    imported = {line.rsplit("|", 1)[1].strip() for line in r.stderr.splitlines() if line.startswith("import time:")}
    heavy = imported & {"mlflow", "sklearn", "torch"}
    assert "hydra" in imported and not heavy, sorted(heavy)


def test_wrong_type_names_the_valid_form(tmp_path):
    r = _mrbench(tmp_path, "labeled_pct=abc")
    assert r.returncode == 2
    assert "labeled_pct=abc is not a number" in r.stderr and "e.g. labeled_pct=4" in r.stderr
    assert not (tmp_path / "mlflow.db").exists()


@pytest.mark.parametrize("override", ["+labled_pct=4", "labled_pct=4", "model.epohcs=3", "+data.rooot=/x"])
def test_unknown_keys_stop_with_the_close_names(tmp_path, override):
    r = _mrbench(tmp_path, "profile=smoke", override)
    assert r.returncode == 2, r.stderr
    key = override.lstrip("+").split("=")[0]
    assert f"unknown key {key!r}" in r.stderr and "did you mean" in r.stderr
    assert not (tmp_path / "mlflow.db").exists()


def _store_error(tmp_path, uri, *args):
    env = dict(os.environ, MRBENCH_HOME=str(tmp_path), MLFLOW_TRACKING_URI=uri)
    t0 = time.time()
    r = subprocess.run([sys.executable, "-m", "mrbench", f"hydra.run.dir={tmp_path}/out", "profile=smoke",
                        "model=svm", f"cache_dir={tmp_path}/cache", *args], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=300)
    return r, time.time() - t0


def test_a_corrupt_store_is_a_store_error_naming_the_fix(tmp_path):
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"this is not a database" * 100)
    r, _ = _store_error(tmp_path, f"sqlite:///{db}")
    assert r.returncode == 2, r.stderr[-2000:]
    assert f"sqlite:///{db}" in r.stderr and f"mv {db} {db}.broken" in r.stderr
    assert "grid point failed" not in r.stderr
    assert db.read_bytes() == b"this is not a database" * 100, "the store was touched"
    # The printed fix, followed exactly, gets past the error (the broken file is kept aside).
    fix = re.search(r"mv (\S+) (\S+)", r.stderr)
    subprocess.run(["mv", fix.group(1), fix.group(2)], check=True)
    again, _ = _store_error(tmp_path, f"sqlite:///{db}")
    assert again.returncode == 0, again.stderr[-2000:]
    assert (tmp_path / "mlflow.db.broken").read_bytes() == b"this is not a database" * 100


def test_an_unwritable_store_is_a_store_error_naming_the_fix(tmp_path):
    (tmp_path / "a_file").write_text("")
    uri = f"sqlite:///{tmp_path}/a_file/mlflow.db"   # its folder is a file: never writable, even for root
    r, _ = _store_error(tmp_path, uri)
    assert r.returncode == 2, r.stderr[-2000:]
    assert uri in r.stderr and "cannot be written" in r.stderr and "MLFLOW_TRACKING_URI" in r.stderr


def test_a_dead_tracking_server_is_reported_within_30_seconds(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r, seconds = _store_error(tmp_path, f"http://127.0.0.1:{port}")
    assert r.returncode == 2, r.stderr[-2000:]
    assert f"http://127.0.0.1:{port}" in r.stderr and "does not answer" in r.stderr
    assert seconds < 30


def test_mreo_without_root_names_the_fix(tmp_path):
    r = _mrbench(tmp_path, "data=mreo", "model=svm")
    assert r.returncode != 0
    assert "data.root" in r.stderr
