"""Bad input on the command line gets a clear error before any work starts."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _mrbench(tmp_path, *args, timeout=120):
    env = dict(os.environ, MRBENCH_HOME=str(tmp_path), MLFLOW_TRACKING_URI=f"sqlite:///{tmp_path}/mlflow.db")
    return subprocess.run([sys.executable, "-m", "mrbench", f"hydra.run.dir={tmp_path}/out", *args],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


def test_unknown_model_lists_the_choices(tmp_path):
    r = _mrbench(tmp_path, "model=nope")
    assert r.returncode != 0
    err = r.stderr + r.stdout
    assert "Could not find 'model/nope'" in err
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
    assert not (tmp_path / "mlflow.db").exists() or "grid_point" not in r.stdout


def test_wrong_type_is_a_hydra_error(tmp_path):
    r = _mrbench(tmp_path, "labeled_pct=abc")
    assert r.returncode != 0
    assert "labeled_pct" in r.stderr


def test_mreo_without_root_names_the_fix(tmp_path):
    r = _mrbench(tmp_path, "data=mreo", "model=svm")
    assert r.returncode != 0
    assert "data.root" in r.stderr
