"""The paper's GAN: losses by hand, the networks, the estimator's contract, and that it helps."""

import math
import pickle

import numpy as np
import pytest
import torch

from mrbench.gan import (
    GANClassifier,
    discriminator_loss,
    feature_matching_loss,
    supervised_loss,
    unsupervised_loss,
)
from mrbench.nets import (
    Discriminator,
    Generator,
    StackedBatchNorm,
    StackedLinear,
    TrainingPrecision,
    frozen,
)
from mrbench.training import TrainingDivergedError, epoch_positions

SMALL = dict(disc_hidden=(32, 16), gen_hidden=(16, 16), noise_dim=8, batch_size=20,
             epochs=5, device="cpu")


def _blobs(n=200, d=6, k=3, seed=0, labeled_per_class=5):
    rng = np.random.RandomState(seed)
    centers = rng.randn(k, d) * 3
    y = np.arange(n) % k
    X = (centers[y] + rng.randn(n, d)).astype(np.float32)
    y_semi = np.full(n, -1)
    for c in range(k):
        y_semi[np.flatnonzero(y == c)[:labeled_per_class]] = c
    return X, y, y_semi


def _lse(v):
    return math.log(sum(math.exp(a) for a in v))


def _softplus(a):
    return math.log(1.0 + math.exp(a))


# ------------------------------------------------------------------ losses, by hand


def test_supervised_loss_is_cross_entropy_over_k_logits():
    logits = torch.tensor([[[1.0, 2.0, 0.0], [0.5, -1.0, 3.0]]])
    y = torch.tensor([[1, 0]])
    expected = ((_lse([1, 2, 0]) - 2.0) + (_lse([0.5, -1, 3]) - 0.5)) / 2
    assert supervised_loss(logits, y).item() == pytest.approx(expected, rel=1e-6)


def test_unsupervised_loss_matches_the_protocol_formula():
    unl = [[0.0, 0.0, 0.0], [2.0, -1.0, 0.5]]
    fake = [[-1.0, -1.0, -1.0], [0.3, 0.2, -4.0]]
    lu = [_lse(r) for r in unl]
    lf = [_lse(r) for r in fake]
    # PROTOCOL.md: 0.5 * [-mean(lse(u)) + mean(softplus(lse(u))) + mean(softplus(lse(fake)))]
    expected = 0.5 * (-sum(lu) / 2 + sum(map(_softplus, lu)) / 2 + sum(map(_softplus, lf)) / 2)
    got = unsupervised_loss(torch.tensor([unl]), torch.tensor([fake]))
    assert got.item() == pytest.approx(expected, rel=1e-6)


def test_discriminator_loss_weights_the_unsupervised_part():
    lab = torch.tensor([[[1.0, 2.0, 0.0]]])
    y = torch.tensor([[1]])
    unl = torch.tensor([[[0.0, 0.0, 0.0]]])
    fake = torch.tensor([[[-1.0, -1.0, -1.0]]])
    total, sup, unsup = discriminator_loss(lab, y, unl, fake, unlabeled_weight=0.25)
    assert sup.item() == pytest.approx(_lse([1, 2, 0]) - 2.0, rel=1e-6)
    lu, lf = math.log(3.0), -1.0 + math.log(3.0)
    assert unsup.item() == pytest.approx(0.5 * (-lu + _softplus(lu) + _softplus(lf)), rel=1e-6)
    assert total.item() == pytest.approx(sup.item() + 0.25 * unsup.item(), rel=1e-6)


def test_feature_matching_is_mean_squared_difference_of_batch_means():
    fake = torch.tensor([[[1.0, 2.0], [3.0, 4.0]]])  # means (2, 3)
    real = torch.tensor([[[0.0, 0.0], [2.0, 2.0]]])  # means (1, 1)
    assert feature_matching_loss(fake, real).item() == pytest.approx((1 + 4) / 2)


def test_losses_keep_models_apart():
    a = torch.randn(1, 4, 3)
    b = torch.randn(1, 4, 3)
    both = torch.cat([a, b])
    assert torch.allclose(unsupervised_loss(both, both.flip(1))[0], unsupervised_loss(a, a.flip(1))[0])


# ------------------------------------------------------------------ sampling and networks


def test_epoch_positions_are_repeated_permutations():
    g = torch.Generator().manual_seed(0)
    pos = epoch_positions(2, 7, 30, g, torch.device("cpu"))
    assert pos.shape == (2, 30)
    for m in range(2):
        for r in range(4):
            block = pos[m, r * 7 : (r + 1) * 7]
            if len(block) == 7:
                assert sorted(block.tolist()) == list(range(7))
    assert not torch.equal(pos[0], pos[1])


def test_discriminator_shapes_init_and_noise_only_in_training():
    d = Discriminator(12, 4, n_models=3, hidden=(10, 8, 6), generator=torch.Generator().manual_seed(0))
    first = d.hidden[0]
    assert first.weight.shape == (3, 12, 10)
    limit = math.sqrt(6 / (12 + 10))
    assert first.weight.abs().max() <= limit and first.weight.abs().max() > 0.8 * limit
    assert all(torch.all(layer.bias == 0) for layer in [*d.hidden, d.out])
    assert len(d.hidden_noise) == 2  # noise after all hidden layers but the last
    x = torch.randn(3, 5, 12)
    d.eval()
    out1, feat = d(x)
    assert out1.shape == (3, 5, 4) and feat.shape == (3, 5, 6)
    assert torch.equal(out1, d(x)[0])
    d.train()
    assert not torch.equal(d(x)[0], d(x)[0])


def test_stacked_models_are_independent():
    d = Discriminator(5, 3, n_models=2, hidden=(7, 4))
    d.eval()
    x = torch.randn(2, 6, 5)
    before = d(x)[0][0].clone()
    with torch.no_grad():
        d.hidden[0].weight[1].mul_(10)
    assert torch.equal(d(x)[0][0], before)


def test_generator_batchnorm_is_per_model_with_keras_momentum():
    g = Generator(9, n_models=2, noise_dim=4, hidden=(6, 5), bn_momentum=0.1)
    assert g.norm.eps == 2e-5
    z = torch.randn(2, 50, 4)
    z[1] *= 100
    assert g(z).shape == (2, 50, 9)
    assert not torch.allclose(g.norm.running_mean[0], g.norm.running_mean[1])
    bn = StackedBatchNorm(1, 3)
    bn(torch.randn(1, 40, 3) * 3 + 5)
    assert torch.all(bn.running_mean > 0.3) and torch.all(bn.running_mean < 0.7)  # 0.1 * ~5


def test_stacked_linear_is_a_batched_dense_layer():
    lin = StackedLinear(2, 3, 4)
    lin.reset_parameters(torch.Generator().manual_seed(1))
    x = torch.randn(2, 5, 3)
    assert torch.allclose(lin(x)[1], x[1] @ lin.weight[1] + lin.bias[1])


# ------------------------------------------------------------------ the estimator


def test_defaults_are_the_papers():
    p = GANClassifier().get_params()
    assert p["noise_dim"] == 100 and tuple(p["gen_hidden"]) == (500, 500)
    assert tuple(p["disc_hidden"]) == (1000, 500, 250, 250, 250)
    assert (p["input_noise_std"], p["hidden_noise_std"]) == (0.3, 0.5)
    assert (p["learning_rate"], p["beta1"], p["batch_size"], p["epochs"]) == (6e-4, 0.5, 50, 100)
    assert (p["gen_bn_eps"], p["gen_bn_momentum"], p["unlabeled_weight"]) == (2e-5, 0.9, 1.0)
    assert p["iterations_per_epoch"] is None and "unlabeled_pool" not in p
    assert (p["adam_steps"], p["labeled_tail"]) == ("per_network", "all")  # the paper's method


def test_fit_history_eval_set_and_label_encoding():
    X, y, y_semi = _blobs()
    names = np.array(["glass", "metal", "wood"], dtype=object)
    y_obj = np.where(y_semi >= 0, names[np.maximum(y_semi, 0)], -1).astype(object)
    calls = []
    gan = GANClassifier(random_state=0, **SMALL).fit(
        X, y_obj, eval_set=(X, names[y]), epoch_callback=lambda e, n, logs: calls.append((e, n, logs)))
    assert [(e, n) for e, n, _ in calls] == [(e, 5) for e in range(1, 6)]
    assert calls[-1][2] == gan.history_[-1]
    assert list(gan.classes_) == ["glass", "metal", "wood"]
    assert len(gan.history_) == 5 and gan.n_iter_ == 5
    assert set(gan.history_[0]) == {"epoch", "d_loss", "d_loss_supervised",
                                    "d_loss_unsupervised", "g_loss", "train_accuracy",
                                    "test_accuracy", "seconds"}
    assert gan.iterations_per_epoch_ == 200 // 20
    assert set(gan.predict(X)) <= set(names)
    proba = gan.predict_proba(X)
    assert proba.shape == (200, 3) and np.allclose(proba.sum(1), 1)
    assert gan.history_[-1]["test_accuracy"] == pytest.approx(gan.score(X, names[y]), abs=1e-6)


def test_same_random_state_same_predictions_on_cpu():
    X, _, y_semi = _blobs()
    a = GANClassifier(random_state=7, **SMALL).fit(X, y_semi)
    b = GANClassifier(random_state=7, **SMALL).fit(X, y_semi)
    assert np.array_equal(a.predict_proba(X), b.predict_proba(X))
    strip = lambda h: [{k: v for k, v in r.items() if k != "seconds"} for r in h]  # noqa: E731
    assert strip(a.history_) == strip(b.history_)
    c = GANClassifier(random_state=8, **SMALL).fit(X, y_semi)
    assert not np.array_equal(a.predict_proba(X), c.predict_proba(X))


def test_divergence_raises_naming_epoch_and_loss():
    X, _, y_semi = _blobs()
    with pytest.raises(TrainingDivergedError, match=r"epoch 1: d_loss\w* = (nan|inf)") as err:
        GANClassifier(random_state=0, **SMALL).fit(np.full_like(X, 1e38), y_semi)
    assert err.value.epoch == 1 and isinstance(err.value, RuntimeError)


def test_table_6_is_an_explicit_epoch_length_and_minus_two_is_just_a_label():
    """Table 6 gives the GAN a small pool but keeps the full fold's epoch: iterations_per_epoch."""
    X, _, y_semi = _blobs(n=200)
    pool = np.r_[np.flatnonzero(y_semi >= 0), np.flatnonzero(y_semi < 0)[:45]]  # 60 rows
    gan = GANClassifier(random_state=0, iterations_per_epoch=400 // 20, **SMALL)
    gan.fit(X[pool], y_semi[pool])
    assert gan.iterations_per_epoch_ == 20
    assert GANClassifier(random_state=0, **SMALL).fit(X[pool], y_semi[pool]).iterations_per_epoch_ == 3
    y_minus_two = np.where(y_semi == 0, -2, y_semi)  # no marker any more: an ordinary class
    assert -2 in GANClassifier(random_state=0, **SMALL).fit(X, y_minus_two).classes_


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda X, y: (np.where(np.eye(len(X), X.shape[1], dtype=bool), np.nan, X), y), "NaN"),
        (lambda X, y: (X, np.where(y == 0, 0, -1)), "at least 2 classes"),
        (lambda X, y: (X, np.full_like(y, -1)), "needs labeled rows"),
        (lambda X, y: (X[:, 0], y), "2D array"),
        (lambda X, y: (X, y[:-1]), "inconsistent numbers of samples"),
    ],
)
def test_bad_input_errors_name_the_problem(make, match):
    X, _, y_semi = _blobs()
    Xb, yb = make(X, y_semi)
    with pytest.raises(ValueError, match=match):
        GANClassifier(**SMALL).fit(Xb, yb)


def test_bad_parameters_and_wrong_width_at_predict():
    X, _, y_semi = _blobs()
    with pytest.raises(ValueError, match="adam_steps"):
        GANClassifier(adam_steps="global", **SMALL).fit(X, y_semi)
    with pytest.raises(ValueError, match="precision"):
        GANClassifier(precision="float16", **SMALL).fit(X, y_semi)
    gan = GANClassifier(random_state=0, **{**SMALL, "epochs": 1}).fit(X, y_semi)
    with pytest.raises(ValueError, match="features"):
        gan.predict(X[:, :3])


def test_bfloat16_trains_and_leaves_no_low_precision_copies_behind():
    X, y, y_semi = _blobs()
    gan = GANClassifier(random_state=0, precision="bfloat16", **{**SMALL, "epochs": 15})
    gan.fit(X, y_semi)
    assert all(math.isfinite(r["d_loss"]) for r in gan.history_)
    assert gan.score(X, y) > 0.8
    layers = [m for net in (gan.discriminator_, gan.generator_) for m in net.modules()
              if isinstance(m, StackedLinear)]
    assert layers and all(m.low_weight is None and m.low_bias is None for m in layers)
    assert np.array_equal(pickle.loads(pickle.dumps(gan)).predict(X), gan.predict(X))


def test_bfloat16_weight_copies_give_autocasts_gradients():
    """TrainingPrecision computes what autocast computes (bf16 inputs and weights, float32
    gradients), without re-casting the weights on every pass."""
    torch.manual_seed(0)
    d = Discriminator(20, 4, hidden=(16, 8), input_noise_std=0.0, hidden_noise_std=0.0)
    x, y = torch.randn(1, 30, 20), torch.randint(4, (1, 30))

    def grads(bf16_context):
        d.zero_grad(set_to_none=True)
        with bf16_context:
            logits, _ = d(x)
        supervised_loss(logits.float(), y).sum().backward()
        return logits.float().detach(), [p.grad.clone() for p in d.parameters()]

    ref_logits, ref = grads(torch.autocast("cpu", dtype=torch.bfloat16))
    logits, got = grads(TrainingPrecision([d], "bfloat16"))
    torch.testing.assert_close(logits, ref_logits)
    for g, r in zip(got, ref):
        assert g.dtype == torch.float32
        torch.testing.assert_close(g, r, rtol=2e-2, atol=2e-3)


def test_weight_copies_follow_refresh_and_frozen_nets_get_no_weight_gradients():
    d = Discriminator(20, 4, hidden=(16, 8), input_noise_std=0.0, hidden_noise_std=0.0)
    layer = d.hidden[0]
    with TrainingPrecision([d], "bfloat16") as precision:
        with torch.no_grad():
            layer.weight.add_(0.5)  # what an optimizer step does, in place
        assert not torch.equal(layer.low_weight, layer.weight.to(torch.bfloat16))
        precision.refresh(d)
        assert torch.equal(layer.low_weight, layer.weight.to(torch.bfloat16))
        x = torch.randn(1, 5, 20, requires_grad=True)
        with frozen(d):
            d(x)[0].float().sum().backward()
        assert x.grad is not None and all(p.grad is None for p in d.parameters())
        assert all(p.requires_grad for p in d.parameters())
    assert layer.low_weight is None
    with TrainingPrecision([d], "bfloat16") as outer:  # re-entrant: the inner exit keeps them
        with outer:
            pass
        assert layer.low_weight is not None
    assert layer.low_weight is None
    with pytest.raises(ValueError, match="precision"):
        TrainingPrecision([d], "float16")


def test_paper_sized_networks_at_1200_features_take_a_few_iterations():
    rng = np.random.RandomState(0)
    X = rng.randn(150, 1200).astype(np.float32)
    y = np.full(150, -1)
    y[:60] = np.arange(60) % 6  # 10 labeled per material
    gan = GANClassifier(epochs=1, iterations_per_epoch=2, random_state=0, device="cpu").fit(X, y)
    d, g = gan.discriminator_, gan.generator_
    assert [tuple(layer.weight.shape[1:]) for layer in [*d.hidden, d.out]] == [
        (1200, 1000), (1000, 500), (500, 250), (250, 250), (250, 250), (250, 6)]
    assert [tuple(layer.weight.shape[1:]) for layer in [*g.hidden, g.out]] == [
        (100, 500), (500, 500), (500, 1200)]
    assert gan.iterations_per_epoch_ == 2 and len(gan.history_) == 1
    assert gan.predict(X).shape == (150,)


# ------------------------------------------------------------------ it helps


def _elongated_clusters(seed, k=4, d=8, n=1000):
    """Parallel long thin clusters, one labeled row per class: a supervised net trained on those
    few rows cuts across the clusters; the unlabeled density shows where the gaps are."""
    rng = np.random.RandomState(seed)
    direction = rng.randn(d)
    direction /= np.linalg.norm(direction)
    offsets = rng.randn(k, d)
    offsets -= np.outer(offsets @ direction, direction)
    offsets *= 1.2 / np.linalg.norm(offsets, axis=1, keepdims=True)
    y = rng.randint(k, size=n)
    t = rng.uniform(-5, 5, size=n)
    X = offsets[y] * np.arange(1, k + 1)[y, None] + t[:, None] * direction
    X += 0.25 * rng.randn(n, d)
    X = ((X - X.mean(0)) / X.std(0)).astype(np.float32)
    n_train = 3 * n // 4
    y_semi = np.full(n_train, -1)
    for c in range(k):
        y_semi[rng.choice(np.flatnonzero(y[:n_train] == c), 1)] = c
    return X[:n_train], y_semi, X[n_train:], y[n_train:]


def test_unlabeled_data_beats_the_same_network_on_the_labels_alone():
    """The GAN vs the identical network and schedule with the unlabeled loss switched off, on 8
    data sets at once: each is one fold of a stacked model (`fit_folds`, which agrees with `fit`
    in distribution: see the batched-folds tests below), about 3x faster than 16 separate fits."""
    kw = dict(disc_hidden=(64, 32, 32), gen_hidden=(64, 64), noise_dim=16, epochs=40, device="cpu")
    parts, train, y_train, test, y_test, start = [], [], [], [], [], 0
    for seed in range(8):
        X, y_semi, X_te, y_te = _elongated_clusters(seed)
        parts += [X, X_te]
        train.append(np.arange(start, start + len(X)))
        test.append(np.arange(start + len(X), start + len(X) + len(X_te)))
        y_train.append(y_semi)
        y_test.append(y_te)
        start += len(X) + len(X_te)
    X_all = np.concatenate(parts)

    def scores(**extra):
        models = GANClassifier(random_state=0, **kw, **extra).fit_folds(X_all, train, y_train)
        return np.array([m.score(X_all[rows], y) for m, rows, y in zip(models, test, y_test)])

    margins = scores() - scores(unlabeled_weight=0.0)
    # One data set's margin swings with the noise stream (-0.15 to +0.23): judge the average. Over
    # 10 such runs (data sets 0-79, random_state 0-9) the mean margin was 0.057 to 0.133 and 6 to 8
    # of 8 margins were positive; this one measured 0.064, 8 of 8.
    assert np.mean(margins) >= 0.04, margins
    assert sum(m > 0 for m in margins) >= 6, margins


# ------------------------------------------------------------------ batched folds (issue 7)


def _folds(X, y, n_folds=3, n_train=150, labeled_per_class=5, seed=0):
    rng = np.random.RandomState(seed)
    train, y_train = [], []
    for _ in range(n_folds):
        rows = np.sort(rng.permutation(len(X) - 100)[:n_train])
        ys = np.full(n_train, -1)
        for c in np.unique(y):
            ys[np.flatnonzero(y[rows] == c)[:labeled_per_class]] = c
        train.append(rows)
        y_train.append(ys)
    return train, y_train


def test_fit_folds_with_one_fold_is_exactly_fit():
    X, y, y_semi = _blobs(n=300)
    tr, te = np.arange(200), np.arange(200, 300)
    single = GANClassifier(random_state=1, **SMALL).fit(X[tr], y_semi[tr], eval_set=(X[te], y[te]))
    [batched] = GANClassifier(random_state=1, **SMALL).fit_folds(X, [tr], [y_semi[tr]], [te], [y[te]])
    assert np.array_equal(single.predict_proba(X), batched.predict_proba(X))
    assert [r["test_accuracy"] for r in single.history_] == [r["test_accuracy"] for r in batched.history_]


def test_fit_folds_reads_only_each_folds_training_rows():
    X, y, _ = _blobs(n=400)
    train, y_train = _folds(X, y)
    poison = np.arange(300, 400)  # never a training row: read in training -> NaN -> error
    X_poisoned = X.copy()
    X_poisoned[poison] = 1e38
    template = GANClassifier(random_state=0, **SMALL)
    models = template.fit_folds(X_poisoned, train, y_train, [poison] * 3, [y[poison]] * 3)
    assert not hasattr(template, "classes_")  # the template stays unfitted
    for model in models:
        assert all(math.isfinite(r["d_loss"]) for r in model.history_)
        assert model.discriminator_.hidden[0].weight.shape[0] == 1
        assert not hasattr(model, "feature_mean_")  # scaling belongs to the pipeline


def test_fit_folds_rejects_unequal_folds_with_a_clear_error():
    X, y, _ = _blobs(n=400)
    train, y_train = _folds(X, y)
    train[1], y_train[1] = train[1][:-1], y_train[1][:-1]
    with pytest.raises(ValueError, match="same number of training rows"):
        GANClassifier(**SMALL).fit_folds(X, train, y_train)


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks the message shown without a GPU")
def test_cuda_without_a_gpu_says_so():
    X, _, y_semi = _blobs()
    with pytest.raises(ValueError, match="no CUDA device"):
        GANClassifier(**{**SMALL, "device": "cuda"}).fit(X, y_semi)
