"""Baselines by config alone: every conf/model/*.yaml instantiates and fits; the semi-supervised
rule reads the estimator, not its name; a config directory outside the package works."""

from pathlib import Path

import numpy as np
import pytest
from hydra.utils import instantiate
from omegaconf import OmegaConf
from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import RandomForestClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.semi_supervised import LabelSpreading, SelfTrainingClassifier
from sklearn.svm import SVC

from baselines import is_semi_supervised
from baselines.mlp import MLPClassifier
from mrbench.gan import GANClassifier

MODEL_DIR = Path(__file__).resolve().parents[1] / "conf" / "model"
CONFIGS = sorted(MODEL_DIR.glob("*.yaml"))
TINY_NETS = {"disc_hidden": [16, 8], "gen_hidden": [8, 8], "noise_dim": 4, "hidden": [16, 8]}


def _tiny(seed=0, n=90, d=4, k=3):
    rng = np.random.RandomState(seed)
    y = np.arange(n) % k
    X = rng.randn(k, d)[y] * 3 + rng.randn(n, d)
    y_semi = np.where(np.arange(n) < 5 * k, y, -1)
    return X, y, y_semi


def _fit_like_the_runner(est, X, y_semi):
    """What the runner does: supervised estimators get the labeled rows only."""
    if is_semi_supervised(est):
        return est.fit(X, y_semi)
    keep = y_semi != -1
    return est.fit(X[keep], y_semi[keep])


def test_expected_configs_exist():
    names = {p.stem for p in CONFIGS}
    assert {"svm", "gan", "mlp", "label_spreading", "self_training", "random_forest"} <= names


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_each_config_is_plain_instantiation_and_fits(path):
    cfg = OmegaConf.load(path)
    assert "_target_" in cfg
    est = instantiate(cfg)
    if getattr(est, "_mrbench_fold_evaluator", False):
        pytest.skip("the authors' own code: evaluates whole folds (tests/test_original.py), no fit/predict")
    params = est.get_params()
    assert set(cfg) - {"_target_"} <= set(params), "config keys must be constructor arguments"
    # What the runner does after instantiating: seed and shorten where the estimator allows.
    extra = {k: v for k, v in {"random_state": 0, "epochs": 3, "device": "cpu", **TINY_NETS}.items()
             if k in params}
    est.set_params(**extra)
    X, y, y_semi = _tiny()
    _fit_like_the_runner(est, X, y_semi)
    pred = est.predict(X)
    assert pred.shape == (len(X),) and set(pred) <= {0, 1, 2}


def test_paper_svm_config():
    est = instantiate(OmegaConf.load(MODEL_DIR / "svm.yaml"))
    assert isinstance(est, SVC) and est.kernel == "rbf" and est.C == 1.0


def test_self_training_wraps_the_papers_svm_with_calibrated_probabilities():
    est = instantiate(OmegaConf.load(MODEL_DIR / "self_training.yaml"))
    assert isinstance(est, SelfTrainingClassifier)
    assert isinstance(est.estimator, CalibratedClassifierCV)
    svm = est.estimator.estimator
    assert isinstance(svm, SVC) and svm.kernel == "rbf" and svm.C == 1.0


def test_semi_supervised_rule_reads_the_estimator():
    assert is_semi_supervised(GANClassifier())
    assert is_semi_supervised(LabelSpreading())
    assert is_semi_supervised(SelfTrainingClassifier(SVC()))
    assert is_semi_supervised(make_pipeline(StandardScaler(), LabelSpreading()))
    assert not is_semi_supervised(MLPClassifier())
    assert not is_semi_supervised(SVC())
    assert not is_semi_supervised(RandomForestClassifier())
    assert not is_semi_supervised(make_pipeline(StandardScaler(), SVC()))

    class MySemi(RandomForestClassifier):  # a third-party estimator opts in by declaring it
        _mrbench_semi_supervised = True

    assert is_semi_supervised(MySemi())

    class MyLabelSpreading(LabelSpreading):  # subclasses of sklearn's semi-supervised ones count
        pass

    assert is_semi_supervised(MyLabelSpreading())


def test_supervised_baseline_never_sees_minus_one_as_a_class():
    X, _, y_semi = _tiny()
    rf = _fit_like_the_runner(RandomForestClassifier(n_estimators=5, random_state=0), X, y_semi)
    assert list(rf.classes_) == [0, 1, 2]


def test_a_config_directory_outside_the_package_adds_a_baseline(tmp_path):
    """Hydra's search path adds conf/model/<name>.yaml from anywhere, with no code change."""
    from hydra import compose, initialize_config_dir

    extra = tmp_path / "my_conf" / "model"
    extra.mkdir(parents=True)
    (extra / "extra_trees.yaml").write_text(
        "_target_: sklearn.ensemble.ExtraTreesClassifier\nn_estimators: 10\n")
    primary = tmp_path / "primary"
    primary.mkdir()
    (primary / "config.yaml").write_text("defaults:\n  - model: svm\n  - _self_\n")
    with initialize_config_dir(config_dir=str(primary), version_base=None):
        cfg = compose(
            config_name="config",
            overrides=[
                f"hydra.searchpath=[file://{MODEL_DIR.parent},file://{tmp_path / 'my_conf'}]",
                "model=extra_trees",
            ],
        )
    est = instantiate(cfg.model)
    assert type(est).__name__ == "ExtraTreesClassifier" and not is_semi_supervised(est)
    X, y, y_semi = _tiny()
    assert _fit_like_the_runner(est, X, y_semi).score(X, y) > 0.8
