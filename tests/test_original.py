"""The driver for the authors' own code: fold hand-over, result parsing, errors.

A stand-in clone with the same function signatures, written here into tmp_path and run by this
test's own Python 3, checks the plumbing without the Python 2.7 environment; the tests marked
``original`` run the real code from ``$MRBENCH_ORIGINAL`` (skipped when it is not set).
"""
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf

from mrbench.config import ConfigError
from mrbench.original import driver, locate
from mrbench.original.models import OriginalGAN, OriginalMLP, OriginalSVM

CONF = Path(__file__).resolve().parents[1] / "conf" / "model"

STANDIN = '''
import json, os
import numpy as np


def _record(name, X_train, X_test, y_train, y_test, **kw):
    with open(os.path.join(os.getcwd(), "calls.jsonl"), "a") as f:
        f.write(json.dumps(dict(kw, function=name, shapes=[list(a.shape) for a in
                (X_train, X_test, y_train, y_test)], dtypes=[str(a.dtype) for a in
                (X_train, X_test, y_train, y_test)], checksum=float(X_train.sum() + X_test.sum()),
                labels=int(y_train.sum() + y_test.sum()), draw=float(np.random.rand()))) + "\\n")


def _centroids(X_train, X_test, y_train, y_test, percentlabeled):
    n = int(10 * percentlabeled)
    lab = np.concatenate([np.flatnonzero(y_train == j)[:n] for j in range(6)])
    c = np.stack([X_train[lab][y_train[lab] == j].mean(0) for j in range(6)])
    pred = ((X_test[:, None, :] - c[None]) ** 2).sum(-1).argmin(1)
    return float(np.mean(pred != y_test))


def mr_gan(X, y, percentlabeled=50, percentunlabeled=None, epochs=100, trainTestSets=None, verbose=False):
    print("their own chatter on stdout")
    _record("mr_gan", *trainTestSets, percentlabeled=percentlabeled,
            percentunlabeled=percentunlabeled, epochs=epochs)
    return _centroids(*trainTestSets, percentlabeled=percentlabeled)


def mr_svm(X, y, percentlabeled=50, trainTestSets=None, verbose=False):
    _record("mr_svm", *trainTestSets, percentlabeled=percentlabeled)
    return _centroids(*trainTestSets, percentlabeled=percentlabeled)


def mr_nn(X, y, percentlabeled=50, trainTestSets=None, verbose=False):
    _record("mr_nn", *trainTestSets, percentlabeled=percentlabeled)
    return _centroids(*trainTestSets, percentlabeled=percentlabeled)
'''


def _clone(tmp_path, body=STANDIN, name="clone"):
    d = tmp_path / name
    d.mkdir()
    for module in ("mr_gan", "mr_svm", "mr_nn"):
        (d / f"{module}.py").write_text(body if module == "mr_gan" else f"from mr_gan import {module}\n")
    return d


def _fold(seed=0, per_class=30, test_per_class=10, d=5):
    rs = np.random.RandomState(seed)
    centers = rs.randn(6, d) * 4
    y_train = np.repeat(np.arange(6), per_class)
    y_test = np.repeat(np.arange(6), test_per_class)
    X_train = centers[y_train] + rs.randn(len(y_train), d) + 100.0  # raw, unstandardised
    X_test = centers[y_test] + rs.randn(len(y_test), d) + 100.0
    return X_train, y_train, X_test, y_test


def _calls(clone):
    return [json.loads(line) for line in (clone / "calls.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("cls,function", [(OriginalGAN, "mr_gan"), (OriginalSVM, "mr_svm"),
                                          (OriginalMLP, "mr_nn")])
def test_a_fold_reaches_their_function_raw_and_whole(tmp_path, cls, function):
    clone = _clone(tmp_path)
    model = cls(original=str(clone), python=sys.executable)
    model.check_ready()
    X_train, y_train, X_test, y_test = _fold()
    out = model.evaluate_fold(X_train, y_train, X_test, y_test, labeled_pct=0.5, seed=3)
    assert 0.0 <= out["accuracy"] <= 1.0 and out["accuracy"] == pytest.approx(1 - out["error"])
    assert out["accuracy"] > 0.9  # well-separated centres: the stand-in's error came back
    assert out["fit_time"] >= 0 and out["wall_time"] >= out["fit_time"]
    assert out["labeled_per_class"] == 5
    assert all(isinstance(v, (int, float)) for v in out.values())  # loggable as metrics
    assert model.python_version_ == sys.version.split()[0]
    (call,) = _calls(clone)
    assert call["function"] == function and call["percentlabeled"] == 0.5
    assert call["shapes"] == [[180, 5], [60, 5], [180], [60]]
    assert call["dtypes"] == ["float64", "float64", "int64", "int64"]
    assert call["checksum"] == pytest.approx(X_train.sum() + X_test.sum())  # not standardised
    assert call["labels"] == y_train.sum() + y_test.sum()  # full training labels
    if function == "mr_gan":
        assert call["epochs"] == 100 and call["percentunlabeled"] is None


def test_gan_parameters_reach_the_call_and_seed_fixes_numpy(tmp_path):
    clone = _clone(tmp_path)
    model = OriginalGAN(original=str(clone), python=sys.executable)
    model.set_params(epochs=3, percentunlabeled=8)  # what a profile budget does
    fold = _fold()
    for seed in (1, 1, 2):
        model.evaluate_fold(*fold, labeled_pct=1, seed=seed)
    calls = _calls(clone)
    assert [c["epochs"] for c in calls] == [3, 3, 3]
    assert calls[0]["percentunlabeled"] == 8.0
    assert calls[0]["draw"] == calls[1]["draw"] != calls[2]["draw"]


def test_the_original_is_found_through_the_environment(tmp_path, monkeypatch):
    clone = _clone(tmp_path)
    monkeypatch.setenv(locate.ENV_ORIGINAL, str(clone))
    monkeypatch.setenv(locate.ENV_PYTHON, sys.executable)
    OriginalSVM().check_ready()
    assert OriginalSVM().evaluate_fold(*_fold(), labeled_pct=1, seed=0)["accuracy"] > 0.9


def test_missing_folder_or_not_a_clone_says_what_to_set(tmp_path, monkeypatch):
    monkeypatch.delenv(locate.ENV_ORIGINAL, raising=False)
    with pytest.raises(ConfigError, match="model.original=/path/to/mr-gan"):
        OriginalGAN(python=sys.executable).check_ready()
    with pytest.raises(ConfigError, match="no such folder"):
        OriginalGAN(original=str(tmp_path / "nope"), python=sys.executable).check_ready()
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="not a clone of mr-gan"):
        OriginalSVM(original=str(tmp_path / "empty"), python=sys.executable).check_ready()
    assert issubclass(ConfigError, ValueError)


def test_missing_python27_points_at_make_original_env(tmp_path, monkeypatch):
    clone = _clone(tmp_path)
    monkeypatch.delenv(locate.ENV_PYTHON, raising=False)
    monkeypatch.setattr(locate, "DEFAULT_ENV", tmp_path / "no-env")
    with pytest.raises(ConfigError, match="make original-env"):
        OriginalGAN(original=str(clone)).check_ready()
    with pytest.raises(ConfigError, match="make original-env"):
        OriginalMLP(original=str(clone), python=str(tmp_path / "python2.7")).check_ready()


def test_a_crash_inside_the_original_raises_with_its_stderr(tmp_path):
    clone = _clone(tmp_path, body=STANDIN.replace(
        'print("their own chatter on stdout")', 'raise ValueError("boom in their graph")'))
    model = OriginalGAN(original=str(clone), python=sys.executable)
    with pytest.raises(RuntimeError, match=r"mr_gan\.mr_gan failed \(exit 1\)(.|\n)*boom in their graph"):
        model.evaluate_fold(*_fold(), labeled_pct=1, seed=0)


def test_a_hang_is_cut_by_the_timeout(tmp_path):
    clone = _clone(tmp_path, body=STANDIN.replace(
        'print("their own chatter on stdout")', 'import time; time.sleep(30)'))
    model = OriginalGAN(original=str(clone), python=sys.executable, timeout=2)
    with pytest.raises(RuntimeError, match="ran past 2"):
        model.evaluate_fold(*_fold(), labeled_pct=1, seed=0)


def test_too_few_rows_for_their_labeled_rule_is_refused_before_the_call(tmp_path):
    model = OriginalSVM(original=str(_clone(tmp_path)), python=sys.executable)
    with pytest.raises(ValueError, match=r"int\(10 x 4\) = 40"):
        model.evaluate_fold(*_fold(per_class=30), labeled_pct=4, seed=0)


def test_result_line_is_the_last_prefixed_one():
    out = "noise\nMRBENCH_RESULT {\"error\": 0.5}\nmore\nMRBENCH_RESULT {\"error\": 0.25}\ntail"
    assert driver.parse_result(out) == {"error": 0.25}
    assert driver.parse_result("nothing here") is None


def test_child_env_runs_keras_on_theano_with_a_persistent_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(locate.ENV_THEANO_CACHE, str(tmp_path / "theano"))
    monkeypatch.setenv("THEANO_FLAGS", "optimizer=fast_compile")
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    env = locate.child_env()
    assert env["KERAS_BACKEND"] == "theano" and "OMP_NUM_THREADS" not in env
    assert env["THEANO_FLAGS"] == (f"blas.ldflags=-lopenblas,floatX=float32,base_compiledir="
                                   f"{tmp_path / 'theano'},optimizer=fast_compile")
    assert locate.child_env(threads=2)["OPENBLAS_NUM_THREADS"] == "2"


@pytest.mark.parametrize("name", ["original_gan", "original_svm", "original_mlp"])
def test_grid_configs_are_fold_evaluators(name):
    cfg = OmegaConf.load(CONF / f"{name}.yaml")
    est = instantiate(cfg)
    assert est._mrbench_fold_evaluator is True
    assert set(cfg) - {"_target_"} <= set(est.get_params())
    assert callable(est.check_ready) and callable(est.evaluate_fold)


# ----------------------------------------------------------------------------- the real original

REAL = os.environ.get(locate.ENV_ORIGINAL)
real = pytest.mark.skipif(not REAL, reason=f"set ${locate.ENV_ORIGINAL} to a clone of mr-gan")


@pytest.mark.original
@real
def test_their_svm_runs_unmodified_on_a_fold():
    X_train, y_train, X_test, y_test = _fold(per_class=60, test_per_class=20, d=30)
    model = OriginalSVM()
    out = model.evaluate_fold(X_train, y_train, X_test, y_test, labeled_pct=2, seed=0)
    assert model.python_version_.startswith("2.7") and out["accuracy"] > 0.9


@pytest.mark.original
@real
def test_their_gan_runs_one_epoch_on_a_fold():
    X_train, y_train, X_test, y_test = _fold(per_class=100, test_per_class=50, d=40)
    model = OriginalGAN(epochs=1)
    out = model.evaluate_fold(X_train, y_train, X_test, y_test, labeled_pct=5, seed=0)
    assert model.python_version_.startswith("2.7") and 0.0 <= out["accuracy"] <= 1.0
