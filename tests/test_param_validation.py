"""Every constrained hyper-parameter of both networks rejects a bad value in scikit-learn's way
(``InvalidParameterError`` naming it), from ``fit``, ``fit_folds`` and the fold-batching route."""

import numpy as np
import pytest
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils._param_validation import InvalidParameterError

from baselines.mlp import MLPClassifier
from mrbench.fold_batching import fit_fold_pipelines
from mrbench.gan import GANClassifier

SHARED_BAD = {
    "input_noise_std": -0.1,
    "hidden_noise_std": -1.0,
    "learning_rate": 0.0,
    "beta1": 1.0,
    "beta2": -0.1,
    "adam_epsilon": -1e-8,
    "batch_size": 0,
    "epochs": -1,
    "random_state": "seed",
    "device": "tpu",
    "precision": "float16",
    "verbose": "loud",
}
BAD = {
    GANClassifier: {
        **SHARED_BAD,
        "noise_dim": 0,
        "gen_hidden": (8, 0),
        "gen_bn_eps": 0.0,
        "gen_bn_momentum": 1.5,
        "disc_hidden": (),
        "iterations_per_epoch": 0,
        "unlabeled_weight": -1.0,
        "feature_layer": 1.5,
        "adam_steps": "one",
        "labeled_tail": "last",
    },
    MLPClassifier: {**SHARED_BAD, "hidden": [16, -4], "loss": "hinge"},
}
TINY = {GANClassifier: dict(disc_hidden=(8,), gen_hidden=(8,), noise_dim=4),
        MLPClassifier: dict(hidden=(8,))}
CASES = [(cls, name, value) for cls, bad in BAD.items() for name, value in bad.items()]


def _data():
    y = np.arange(30) % 3
    return np.random.RandomState(0).randn(30, 4) + y[:, None], y


@pytest.mark.parametrize("cls", list(BAD), ids=lambda c: c.__name__)
def test_every_constrained_parameter_has_a_bad_value_here(cls):
    assert set(BAD[cls]) == set(cls._parameter_constraints)
    assert set(cls._parameter_constraints) == set(cls().get_params())  # every one constrained


@pytest.mark.parametrize("cls, name, value", CASES,
                         ids=[f"{c.__name__}-{n}" for c, n, _ in CASES])
def test_bad_value_raises_invalid_parameter_error_naming_it(cls, name, value):
    X, y = _data()
    est = cls(epochs=1, device="cpu", **TINY[cls]).set_params(**{name: value})
    match = rf"The '{name}' parameter of {cls.__name__} must be"
    with pytest.raises(InvalidParameterError, match=match):
        est.fit(X, y)
    with pytest.raises(InvalidParameterError, match=match):
        est.fit_folds(X, [np.arange(30)], [y])
    pipe = Pipeline([("scale", StandardScaler()), ("model", est)])
    with pytest.raises(InvalidParameterError, match=match):
        fit_fold_pipelines(pipe, X, [np.arange(30)], [y])


@pytest.mark.parametrize("cls", list(BAD), ids=lambda c: c.__name__)
def test_valid_edge_values_pass(cls):
    X, y = _data()
    ok = dict(epochs=0, beta1=0.0, input_noise_std=0.0, device="cpu", random_state=np.random.RandomState(0))
    est = cls(**TINY[cls], **ok).fit(X, y)
    assert est.n_iter_ == 0 and est.history_ == []


def test_feature_layer_must_name_a_layer():
    X, y = _data()
    with pytest.raises(ValueError, match="feature_layer=2 names no layer"):
        GANClassifier(epochs=1, device="cpu", disc_hidden=(8, 4), gen_hidden=(8,), noise_dim=4,
                      feature_layer=2).fit(X, y)


def test_widths_from_a_hydra_config_are_accepted():
    """Hydra hands list parameters over as ListConfig (profiles' set_params too)."""
    from omegaconf import OmegaConf

    X, y = _data()
    widths = OmegaConf.create({"w": [8, 4]}).w
    GANClassifier(epochs=1, device="cpu", disc_hidden=widths, gen_hidden=widths, noise_dim=4).fit(X, y)
    MLPClassifier(epochs=1, device="cpu", hidden=widths).fit(X, y)
