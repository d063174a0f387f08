"""Fold batching outside the estimators: one StandardScaler per fold, one stacked model for all
folds, and per-fold pipelines that predict as a plain ``Pipeline.fit`` on the fold would."""

import math

import numpy as np
import pytest
from scipy.stats import ks_2samp
from sklearn.base import clone
from sklearn.decomposition import PCA
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from baselines.mlp import MLPClassifier
from mrbench.fold_batching import fit_fold_pipelines, supports_fold_batching
from mrbench.gan import GANClassifier

TINY_GAN = dict(disc_hidden=(16, 8), gen_hidden=(8,), noise_dim=4, batch_size=20, epochs=3,
                device="cpu")
TINY_MLP = dict(hidden=(16, 8), epochs=3, device="cpu")


def _pipe(est):
    return Pipeline([("scale", StandardScaler()), ("model", est)])


def _raw_features(n=300, d=6, k=3, seed=0, dtype=np.float64):
    """Blobs on a raw scale (offset 7, spread 3) with a constant column, so scaling matters."""
    rng = np.random.RandomState(seed)
    y = np.arange(n) % k
    X = rng.randn(k, d)[y] * 2 + rng.randn(n, d) * 3 + 7
    X[:, 2] = 5.0
    return X.astype(dtype), y


def _semi(y, rows, per_class=5):
    labels = np.full(len(rows), -1)
    for c in np.unique(y):
        labels[np.flatnonzero(y[rows] == c)[:per_class]] = c
    return labels


def _without_seconds(history):
    return [{k: v for k, v in row.items() if k != "seconds"} for row in history]


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
@pytest.mark.parametrize("make", [lambda: GANClassifier(random_state=1, **TINY_GAN),
                                  lambda: MLPClassifier(random_state=1, **TINY_MLP)],
                         ids=["gan", "mlp"])
def test_one_fold_batched_is_exactly_a_plain_pipeline_fit(make, dtype):
    """n_models = 1: same scaler, same float32 inputs, same random stream -> same model."""
    X, y = _raw_features(dtype=dtype)
    rows = np.arange(40, 240)
    labels = _semi(y, rows) if isinstance(make(), GANClassifier) else y[rows]
    plain = _pipe(make()).fit(X[rows], labels)
    [batched] = fit_fold_pipelines(_pipe(make()), X, [rows], [labels])
    assert np.array_equal(batched["scale"].mean_, plain["scale"].mean_)
    assert np.array_equal(batched["scale"].scale_, plain["scale"].scale_)
    assert np.array_equal(batched.predict_proba(X), plain.predict_proba(X))
    assert np.array_equal(batched.predict(X), plain.predict(X))
    assert _without_seconds(batched["model"].history_) == _without_seconds(plain["model"].history_)


def test_each_fold_gets_its_own_scaler_and_model_and_reads_only_its_rows():
    X, y = _raw_features(n=400)
    folds = [np.arange(0, 200), np.arange(100, 300), np.r_[0:100, 200:300]]
    X[300:] = 1e38  # in no fold: reading it in training -> NaN -> TrainingDivergedError
    template = _pipe(GANClassifier(random_state=0, **TINY_GAN))
    calls = []
    fitted = fit_fold_pipelines(template, X, folds, [_semi(y, r) for r in folds],
                                epoch_callback=lambda e, n, logs: calls.append((e, n, logs)))
    assert [(e, n) for e, n, _ in calls] == [(1, 3), (2, 3), (3, 3)]
    assert not hasattr(template["model"], "classes_")  # the template stays unfitted
    assert len(fitted) == 3 and len({id(p["model"]) for p in fitted}) == 3
    for pipe, rows in zip(fitted, folds):
        own = StandardScaler().fit(X[rows])
        np.testing.assert_array_equal(pipe["scale"].mean_, own.mean_)
        np.testing.assert_array_equal(pipe["scale"].scale_, own.scale_)
        model = pipe["model"]
        assert type(model) is GANClassifier and [name for name, _ in pipe.steps] == ["scale", "model"]
        assert model.discriminator_.hidden[0].weight.shape[0] == 1  # a plain single model
        assert not hasattr(model, "feature_mean_") and not hasattr(model, "feature_scale_")
        assert len(model.history_) == 3 and all(math.isfinite(r["d_loss"]) for r in model.history_)
        np.testing.assert_array_equal(pipe.predict(X[:300]), model.predict(own.transform(X[:300])))
    assert calls[-1][2] == fitted[0]["model"].history_[-1]


def test_which_pipelines_can_be_batched():
    gan, mlp = GANClassifier(), MLPClassifier()
    assert supports_fold_batching(_pipe(gan)) and supports_fold_batching(_pipe(mlp))
    assert supports_fold_batching(gan) and supports_fold_batching(Pipeline([("model", gan)]))
    assert not supports_fold_batching(_pipe(SVC()))
    assert not supports_fold_batching(Pipeline([("pca", PCA(2)), ("model", gan)]))
    with pytest.raises(ValueError, match="cannot be fold-batched"):
        fit_fold_pipelines(_pipe(SVC()), np.zeros((4, 2)), [np.arange(4)], [np.arange(4) % 2])


def test_unequal_folds_are_refused_with_a_clear_error():
    X, y = _raw_features()
    folds = [np.arange(0, 100), np.arange(100, 199)]
    with pytest.raises(ValueError, match="same number of training rows"):
        fit_fold_pipelines(_pipe(MLPClassifier(**TINY_MLP)), X, folds, [y[r] for r in folds])


def _overlapping_blobs(n=450, d=6, k=3, separation=6.0, seed=0):
    """Three unit-variance blobs whose farthest centres lie ``separation`` apart: a problem on
    which both routes score about 0.75, so a difference between them would show."""
    rng = np.random.RandomState(seed)
    centers = rng.randn(k, d)
    centers *= separation / np.linalg.norm(centers[:, None] - centers[None], axis=-1).max()
    y = np.arange(n) % k
    return (centers[y] + rng.randn(n, d)) * 3 + 10, y


def agreement_accuracies(seeds, *, kw=None):
    """Test accuracies ``[seed, fold]`` of the batched route and of plain per-fold pipelines
    on three folds of ``_overlapping_blobs`` (also run at more seeds by
    ``benchmarks/fold_batching_agreement.py``)."""
    X, y = _overlapping_blobs()
    rng = np.random.RandomState(1)
    test = np.arange(300, 450)
    folds = [np.sort(rng.permutation(300)[:150]) for _ in range(3)]
    labels = [_semi(y, rows, per_class=10) for rows in folds]
    kw = kw or dict(disc_hidden=(32, 16), gen_hidden=(16, 16), noise_dim=8, batch_size=15,
                    epochs=10, device="cpu")
    batched, alone = [], []
    for seed in seeds:
        pipe = _pipe(GANClassifier(random_state=seed, **kw))
        batched.append([p.score(X[test], y[test])
                        for p in fit_fold_pipelines(pipe, X, folds, labels)])
        alone.append([clone(pipe).set_params(model__random_state=100 + 10 * seed + f)
                      .fit(X[rows], lab).score(X[test], y[test])
                      for f, (rows, lab) in enumerate(zip(folds, labels))])
    return np.array(batched), np.array(alone)


def test_batched_and_one_at_a_time_folds_agree_where_accuracy_is_far_from_perfect():
    """Per-fold test accuracies of the batched route and of plain per-fold pipelines, on a
    problem both classify at ~75 %, come from the same distribution (issue 13, item 7).

    Measured at 30 seeds x 3 folds each (benchmarks/fold_batching_agreement.py): batched 0.762
    (sd 0.08), one at a time 0.768 (sd 0.09), Kolmogorov-Smirnov p = 0.64; with torch.randn
    noise 0.762 vs 0.771, p = 0.52."""
    batched, alone = agreement_accuracies(range(6))
    for acc in (batched, alone):
        assert 0.70 <= acc.mean() <= 0.85, acc  # far from 100 %: differences can show
    assert abs(batched.mean() - alone.mean()) < 0.06, (batched, alone)
    assert np.all(np.abs(batched.mean(0) - alone.mean(0)) < 0.12), (batched, alone)  # per fold
    assert ks_2samp(batched.ravel(), alone.ravel()).pvalue > 0.05, (batched, alone)
