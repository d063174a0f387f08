"""The paper's supervised MLP baseline: same network as the GAN, labeled rows only."""

import math

import numpy as np
import pytest
import torch

from baselines.mlp import MLPClassifier, one_hot_mse
from mrbench.nets import Discriminator
from mrbench.training import TrainingDivergedError

SMALL = dict(hidden=(32, 16), epochs=10, device="cpu")


def _data(n=150, d=5, k=3, seed=0):
    rng = np.random.RandomState(seed)
    y = np.arange(n) % k
    X = (rng.randn(k, d)[y] * 3 + rng.randn(n, d)).astype(np.float32)
    return X, y


def test_defaults_are_the_papers():
    p = MLPClassifier().get_params()
    assert tuple(p["hidden"]) == (1000, 500, 250, 250, 250)
    assert (p["input_noise_std"], p["hidden_noise_std"], p["loss"]) == (0.3, 0.5, "mse")
    assert (p["learning_rate"], p["beta1"], p["beta2"]) == (1e-3, 0.9, 0.999)
    assert (p["batch_size"], p["epochs"]) == (20, 100)


def test_uses_the_gans_network():
    X, y = _data()
    mlp = MLPClassifier(random_state=0, **SMALL).fit(X, y)
    assert isinstance(mlp.discriminator_, Discriminator)
    assert len(mlp.discriminator_.hidden_noise) == 1  # noise after all hidden layers but the last


@pytest.mark.parametrize("loss", ["mse", "cross_entropy"])
def test_learns_separable_data_with_either_loss(loss):
    X, y = _data()
    calls = []
    mlp = MLPClassifier(loss=loss, random_state=0, **{**SMALL, "epochs": 30}).fit(
        X, y, eval_set=(X, y), epoch_callback=lambda e, n, logs: calls.append(e))
    assert calls == list(range(1, 31))
    assert mlp.score(X, y) > 0.9
    assert set(mlp.history_[0]) == {"epoch", "loss", "train_accuracy", "test_accuracy", "seconds"}
    assert len(mlp.history_) == 30 and mlp.n_iter_ == 30
    assert mlp.history_[-1]["loss"] < mlp.history_[0]["loss"]


def test_mse_loss_is_against_one_hot_targets():
    out = torch.tensor([[[0.5, 0.0, 0.0], [0.0, 2.0, 1.0]]])
    y = torch.tensor([[0, 1]])
    expected = ((0.5 - 1) ** 2 + (2 - 1) ** 2 + 1.0) / 6
    assert one_hot_mse(out, y).item() == pytest.approx(expected)


def test_ignores_unlabeled_rows():
    X, y = _data()
    y_semi = y.copy()
    y_semi[30:] = -1
    a = MLPClassifier(random_state=0, **SMALL).fit(X, y_semi)
    b = MLPClassifier(random_state=0, **SMALL).fit(X[:30], y[:30])
    assert list(a.classes_) == [0, 1, 2]
    assert np.array_equal(a.predict_proba(X), b.predict_proba(X))


def test_same_random_state_same_predictions_and_labels_need_not_be_0_to_k():
    X, y = _data()
    labels = np.array([10, 20, 30])[y]
    a = MLPClassifier(random_state=3, **SMALL).fit(X, labels)
    b = MLPClassifier(random_state=3, **SMALL).fit(X, labels)
    assert np.array_equal(a.predict_proba(X), b.predict_proba(X))
    assert set(a.predict(X)) <= {10, 20, 30}


def test_divergence_raises():
    X, y = _data()
    with pytest.raises(TrainingDivergedError, match="epoch 1"):
        MLPClassifier(random_state=0, **SMALL).fit(np.full_like(X, 1e38), y)


def test_bad_loss_and_single_class():
    X, y = _data()
    with pytest.raises(ValueError, match="loss"):
        MLPClassifier(loss="hinge", **SMALL).fit(X, y)
    with pytest.raises(ValueError, match="at least 2 classes"):
        MLPClassifier(**SMALL).fit(X, np.zeros_like(y))


def test_bfloat16_and_paper_sized_network():
    rng = np.random.RandomState(0)
    X = rng.randn(40, 1200).astype(np.float32)
    y = np.arange(40) % 6
    mlp = MLPClassifier(epochs=1, precision="bfloat16", random_state=0, device="cpu").fit(X, y)
    assert mlp.discriminator_.hidden[0].weight.shape == (1, 1200, 1000)
    assert math.isfinite(mlp.history_[0]["loss"])
    assert mlp.predict(X).shape == (40,)


def test_fit_folds_one_fold_is_fit_and_several_folds_learn():
    X, y = _data(n=200)
    tr = np.arange(120)
    single = MLPClassifier(random_state=2, **SMALL).fit(X[tr], y[tr])
    [batched] = MLPClassifier(random_state=2, **SMALL).fit_folds(X, [tr], [y[tr]])
    assert np.array_equal(single.predict_proba(X), batched.predict_proba(X))
    folds = [np.arange(0, 120), np.arange(80, 200)]
    models = MLPClassifier(random_state=0, **{**SMALL, "epochs": 30}).fit_folds(
        X, folds, [y[r] for r in folds])
    assert all(model.score(X, y) > 0.9 for model in models)
