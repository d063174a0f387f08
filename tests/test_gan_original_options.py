"""The authors'-code options of the GAN (README "Parity with the original", (a) and (c)):
``adam_steps='shared'`` (one Adam counter for both networks) and ``labeled_tail='first'``."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from mrbench.gan import GANClassifier, _advance_step, _zero_step, first_tail_positions
from mrbench.training import adam

SMALL = dict(disc_hidden=(16, 8), gen_hidden=(8,), noise_dim=4, batch_size=20, epochs=2,
             device="cpu")
HP = SimpleNamespace(learning_rate=0.1, beta1=0.5, beta2=0.999, adam_epsilon=1e-8)


def _data(n=200, k=3, labeled_per_class=5, seed=0):
    """Rows cycle through the classes, so the labeled rows are held in class order 0,1,2,0,..."""
    rng = np.random.RandomState(seed)
    y = np.arange(n) % k
    X = (rng.randn(n, 4) + 3 * y[:, None]).astype(np.float32)
    y_semi = np.full(n, -1)
    for c in range(k):
        y_semi[np.flatnonzero(y == c)[:labeled_per_class]] = c
    return X, y_semi


def _hand_adam(x0, grads, ts, hp=HP):
    """Adam by hand on a scalar, the i-th update with bias correction at ts[i]."""
    x, m, v = x0, 0.0, 0.0
    for g, t in zip(grads, ts, strict=True):
        m = hp.beta1 * m + (1 - hp.beta1) * g
        v = hp.beta2 * v + (1 - hp.beta2) * g * g
        x -= hp.learning_rate * (m / (1 - hp.beta1 ** t)) / (
            math.sqrt(v / (1 - hp.beta2 ** t)) + hp.adam_epsilon)
    return x


def _run_torch(grads, shared, second):
    """mrbench's Adam (fused on CPU) as ``_GANStep`` drives it: per network, or on the shared
    counter (the generator, ``second``, primed by a zero step; one advance after each step)."""
    p = torch.nn.Parameter(torch.tensor([1.0], dtype=torch.float64))
    opt = adam([p], HP, torch.device("cpu"))
    if shared and second:
        _zero_step(opt)
        assert p.item() == 1.0 and p.grad is None  # the zero step moves nothing
    for g in grads:
        p.grad = torch.tensor([g], dtype=torch.float64)
        opt.step()
        if shared:
            _advance_step(opt)
    return p.item(), opt.state[p]["step"]


GRADS = [0.3, -0.1, 0.25, 0.05, -0.4, 0.2]


@pytest.mark.parametrize("shared, second, ts", [
    (False, False, [1, 2, 3, 4, 5, 6]),     # mrbench: t = i for each network
    (False, True, [1, 2, 3, 4, 5, 6]),
    (True, False, [1, 3, 5, 7, 9, 11]),     # the original's discriminator: t = 2i - 1
    (True, True, [2, 4, 6, 8, 10, 12]),     # the original's generator: t = 2i
])
def test_adam_bias_correction_runs_at_the_hand_computed_t(shared, second, ts):
    x, step = _run_torch(GRADS, shared, second)
    assert torch.is_tensor(step)  # fused Adam keeps its counter as a tensor, advanced in place
    assert x == pytest.approx(_hand_adam(1.0, GRADS, ts), rel=1e-6, abs=1e-9)
    assert x != pytest.approx(_hand_adam(1.0, GRADS, [t + 1 for t in ts]), rel=1e-6, abs=1e-9)


def _spy_steps(monkeypatch):
    made = []
    original = GANClassifier._make_step

    def spy(self, *args, **kwargs):
        made.append(original(self, *args, **kwargs))
        return made[-1]

    monkeypatch.setattr(GANClassifier, "_make_step", spy)
    return made


@pytest.mark.parametrize("adam_steps", ["per_network", "shared"])
def test_fit_leaves_adam_counters_where_one_shared_counter_would_be(monkeypatch, adam_steps):
    X, y_semi = _data()
    made = _spy_steps(monkeypatch)
    gan = GANClassifier(adam_steps=adam_steps, random_state=0, **SMALL).fit(X, y_semi)
    n = gan.iterations_per_epoch_ * SMALL["epochs"]
    d_steps = {int(s["step"]) for s in made[0].d_opt.state.values()}
    g_steps = {int(s["step"]) for s in made[0].g_opt.state.values()}
    if adam_steps == "shared":  # 2n updates on one counter: D's last at 2n - 1, G's at 2n
        assert (d_steps, g_steps) == ({2 * n}, {2 * n + 1})  # each one past its last t
    else:
        assert (d_steps, g_steps) == ({n}, {n})


def _labeled_draws(step):
    """The epoch's labeled rows (indices into X) that ``plan_epoch`` drew, in order."""
    step.plan_epoch()
    return step.rows_d[0, :, : step.batch].reshape(-1)


def test_labeled_tail_first_draws_the_first_r_labeled_rows_by_class(monkeypatch):
    X, y_semi = _data()  # 15 labeled rows, held 0,1,2,0,1,2,...; 200 draws = 13 x 15 + 5
    made = _spy_steps(monkeypatch)
    GANClassifier(labeled_tail="first", random_state=0, **{**SMALL, "epochs": 1}).fit(X, y_semi)
    step = made[0]
    labeled = np.flatnonzero(y_semi != -1)
    L, total = len(labeled), step.iterations * step.batch
    full, r = divmod(total, L)
    assert (L, total, full, r) == (15, 200, 13, 5)
    for _ in range(2):  # two epochs, both by the rule
        drawn = _labeled_draws(step).numpy()
        for k in range(full):
            assert sorted(drawn[k * L : (k + 1) * L]) == sorted(labeled)
        tail = drawn[full * L :]
        first_r = [i for i in labeled if y_semi[i] == 0]  # class-sorted: class 0's five rows
        assert sorted(tail) == sorted(first_r) and len(set(tail)) == r
        assert (step.y_epoch[0].reshape(-1).numpy() == y_semi[drawn]).all()


def test_labeled_tail_all_draws_the_tail_from_all_labeled_rows(monkeypatch):
    X, y_semi = _data()
    made = _spy_steps(monkeypatch)
    GANClassifier(random_state=0, **{**SMALL, "epochs": 1}).fit(X, y_semi)
    tails = np.concatenate([_labeled_draws(made[0]).numpy()[195:] for _ in range(20)])
    assert set(y_semi[tails]) == {0, 1, 2}  # over 20 epochs' tails, every class appears


def test_first_tail_positions_edge_cases():
    g, cpu = torch.Generator().manual_seed(0), torch.device("cpu")
    order = torch.tensor([[3, 0, 4, 1, 2], [2, 1, 0, 4, 3]])
    pos = first_tail_positions(order, 10, g, cpu)  # r = 0: whole permutations only
    assert pos.shape == (2, 10) and all(sorted(row[:5]) == list(range(5)) for row in pos.tolist())
    pos = first_tail_positions(order, 3, g, cpu)  # fewer draws than rows: all from the first r
    assert [sorted(row) for row in pos.tolist()] == [[0, 3, 4], [0, 1, 2]]
    pos = first_tail_positions(order, 7, g, cpu)
    assert [sorted(row[5:]) for row in pos.tolist()] == [[0, 3], [1, 2]]


def test_the_options_change_training_and_the_defaults_do_not():
    X, y_semi = _data()
    proba = {kw: GANClassifier(random_state=3, **SMALL, **dict([kw] if kw else [])).fit(
        X, y_semi).predict_proba(X) for kw in [None, ("adam_steps", "per_network"),
                                               ("labeled_tail", "all"),
                                               ("adam_steps", "shared"),
                                               ("labeled_tail", "first")]}
    assert np.array_equal(proba[None], proba[("adam_steps", "per_network")])
    assert np.array_equal(proba[None], proba[("labeled_tail", "all")])
    assert not np.allclose(proba[None], proba[("adam_steps", "shared")])
    assert not np.allclose(proba[None], proba[("labeled_tail", "first")])


def test_parity_gan_params_make_a_second_gan_with_the_same_seed():
    from benchmarks import parity

    params = parity.parse_params(["adam_steps=shared", "epochs=3"])
    assert params == {"adam_steps": "shared", "epochs": 3}
    with pytest.raises(SystemExit, match="key=value"):
        parity.parse_params(["adam_steps"])
    arms = parity.mrbench_arms("gan", 2, 5, {"labeled_tail": "first"})
    assert list(arms) == ["mrbench", "mrbench_labeled_tail_first"]
    a, b = arms.values()
    assert (a.labeled_tail, b.labeled_tail, b.random_state, b.epochs) == ("all", "first", 5, 2)
