"""The method under test: the paper's semi-supervised GAN (Salimans et al. 2016 feature matching).

``GANClassifier`` is a scikit-learn classifier: ``fit(X, y)`` with ``y == -1`` for unlabeled rows.
The discriminator has K logits and an implicit fake logit fixed at 0; it learns from a supervised
cross-entropy on labeled rows plus the real/fake loss on the unlabeled rows and on generated
rows; the generator matches the batch mean of the discriminator's last hidden layer.

This file holds the GAN's losses and its step (``_GANStep``); the loop around the step is
``mrbench.training.train_stacked``, shared with the MLP.
"""

from __future__ import annotations

from numbers import Integral, Real

import torch
import torch.nn.functional as F
from sklearn.utils._param_validation import Interval, StrOptions

from mrbench.net_estimator import NetClassifierBase
from mrbench.net_params import SHARED_CONSTRAINTS, LayerWidths, with_shared_docs
from mrbench.nets import Discriminator, Generator, TrainingPrecision, frozen
from mrbench.training import StackedRows, TrainingDivergedError, TrainingStep, adam, epoch_positions

__all__ = [
    "GANClassifier",
    "TrainingDivergedError",  # re-exported from mrbench.training, its home
    "supervised_loss",
    "unsupervised_loss",
    "discriminator_loss",
    "feature_matching_loss",
]


# ----------------------------------------------------------------------------- losses
# All take a leading model axis: logits [M, B, K], labels [M, B], features [M, B, H] -> [M].


def supervised_loss(logits_lab: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Cross-entropy over the K real classes: mean(lse(logits) - logits[y])."""
    picked = logits_lab.gather(-1, y.unsqueeze(-1)).squeeze(-1)
    return (torch.logsumexp(logits_lab, dim=-1) - picked).mean(-1)


def unsupervised_loss(logits_unl: torch.Tensor, logits_fake: torch.Tensor) -> torch.Tensor:
    """0.5 * [-mean(lse(u)) + mean(softplus(lse(u))) + mean(softplus(lse(fake)))].

    With the fake logit fixed at 0, p(real | x) = Z / (Z + 1), Z = exp(lse(x)): the first two
    terms are -log p(real | u), written here as softplus(-lse(u)), the same value without the
    cancellation of two large numbers; the last is -log p(fake | G(z)).
    """
    lse_u = torch.logsumexp(logits_unl, dim=-1)
    lse_f = torch.logsumexp(logits_fake, dim=-1)
    return 0.5 * (F.softplus(-lse_u).mean(-1) + F.softplus(lse_f).mean(-1))


def discriminator_loss(
    logits_lab: torch.Tensor,
    y: torch.Tensor,
    logits_unl: torch.Tensor,
    logits_fake: torch.Tensor,
    unlabeled_weight: float = 1.0,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """-> (total, supervised, unsupervised), each ``[M]``; total = sup + weight * unsup."""
    sup = supervised_loss(logits_lab, y)
    unsup = unsupervised_loss(logits_unl, logits_fake)
    return sup + unlabeled_weight * unsup, sup, unsup


def feature_matching_loss(feat_fake: torch.Tensor, feat_real: torch.Tensor) -> torch.Tensor:
    """Mean over units of the squared difference of the batch means (the generator's loss)."""
    return (feat_fake.mean(dim=1) - feat_real.mean(dim=1)).square().mean(-1)


# ----------------------------------------------------------------------------- estimator


@with_shared_docs
class GANClassifier(NetClassifierBase):
    """The paper's semi-supervised GAN as a scikit-learn classifier (defaults = the paper's values).

    Rows labeled -1 are unlabeled data; every row given to ``fit`` (labeled or not) feeds the
    real/fake loss, as in the paper. Features should be standardised by the caller (a
    ``StandardScaler`` first in a ``Pipeline``; ``mrbench.fold_batching`` for stacked folds).

    Parameters
    ----------
    noise_dim : int >= 1, default=100
        Size of the generator's standard-normal input (paper: 100).
    gen_hidden : list or tuple of int, default=(500, 500)
        Generator hidden widths, softplus, batch norm after the first (paper: 500, 500).
    gen_bn_eps : float > 0, default=2e-5
        Epsilon of the generator's batch norm (paper: 2e-5).
    gen_bn_momentum : float in (0, 1], default=0.9
        Keras' convention: the fraction of the running statistics kept per batch (paper: 0.9).
    disc_hidden : list or tuple of int, default=(1000, 500, 250, 250, 250)
        Discriminator hidden widths, ReLU (paper: 1000, 500, 250, 250, 250); noise after all
        but the last (paper: input 0.3, hidden 0.5).
    batch_size : int >= 1, default=50
        Rows per labeled, unlabeled and generated batch (paper: 50).
    iterations_per_epoch : int >= 1 or None, default=None
        Iterations per epoch; None = floor(n_rows / batch_size), at least 1 (the paper). Table 6
        (a small unlabeled pool, the epoch kept as long as the full fold's) sets it explicitly.
    unlabeled_weight : float >= 0, default=1.0
        Weight of the real/fake loss in the discriminator's loss (paper: 1; 0 leaves the
        supervised part alone).
    feature_layer : int, default=-1
        Discriminator hidden layer whose batch mean the generator matches, Python-indexed
        (paper: -1, the last 250-unit layer).
    adam_steps : {'per_network', 'shared'}, default='per_network'
        Adam's bias-correction counter. 'per_network': each network counts its own steps
        (t = i at training iteration i), as two optimizers do; the paper describes Adam for
        both networks and nothing more. 'shared': the authors' code, one Keras Adam whose
        ``iterations`` counter both networks' updates advance, so the discriminator's
        correction runs at t = 2i - 1 and the generator's at t = 2i (a step up to ~1.4x
        larger over the first epochs, ~1 by epoch 50; README "Parity with the original", (a)).
    labeled_tail : {'all', 'first'}, default='all'
        How an epoch's labeled draws are filled when the L labeled rows do not divide them
        (``iterations_per_epoch * batch_size`` draws, r = draws mod L). 'all': whole
        permutations of the labeled rows, the last cut at the epoch's end, so the incomplete
        pass is drawn from all labeled rows (the paper's "random permutations"). 'first': the
        authors' code, whose last pass is a permutation of only the first r labeled rows in
        their order, which is by material; here the labeled rows are ordered by class (stable,
        within a class as given). README "Parity with the original", (c).
    precision : {'float32', 'bfloat16'}, default='float32'
        'bfloat16' runs the matmuls from bf16 copies of float32 master weights; losses,
        batch-norm statistics and Adam stay float32.
    {shared_parameters}

    Attributes
    ----------
    {shared_attributes}
    discriminator_ : mrbench.nets.Discriminator
        The trained classifier network (one model on the model axis).
    generator_ : mrbench.nets.Generator
        The trained generator.
    iterations_per_epoch_ : int
        Iterations in each epoch.
    history_ : list of dict
        Per epoch: ``epoch``, ``d_loss``, ``d_loss_supervised``, ``d_loss_unsupervised``,
        ``g_loss`` (epoch means), ``train_accuracy`` (labeled batches with training noise, as
        the original logged it), ``seconds``, and ``test_accuracy`` (noise-free) with
        ``fit(..., eval_set=(X, y))``.

    See Also
    --------
    baselines.mlp.MLPClassifier : the same discriminator trained on the labeled rows alone.
    mrbench.fold_batching.fit_fold_pipelines : every fold of a grid point as one stacked model.

    Notes
    -----
    The paper trains both networks with Adam (learning rate 6e-4, beta1 0.5, beta2 0.999,
    epsilon 1e-8) for 100 epochs, with input noise 0.3 and hidden noise 0.5: the defaults.

    Examples
    --------
    >>> import numpy as np
    >>> from mrbench.gan import GANClassifier
    >>> rng = np.random.RandomState(0)
    >>> y = np.arange(60) % 3
    >>> X = (rng.randn(60, 4) + 3 * y[:, None]).astype(np.float32)
    >>> y_semi = np.where(rng.rand(60) < 0.2, y, -1)  # about 12 labeled rows, the rest unlabeled
    >>> gan = GANClassifier(disc_hidden=(8, 8), gen_hidden=(8,), noise_dim=4, batch_size=10,
    ...                     epochs=1, random_state=0, device="cpu").fit(X, y_semi)
    >>> gan.classes_
    array([0, 1, 2])
    >>> gan.predict(X[:4]).shape, gan.iterations_per_epoch_, sorted(gan.history_[0])[:2]
    ((4,), 6, ['d_loss', 'd_loss_supervised'])
    """

    _parameter_constraints: dict = {
        **SHARED_CONSTRAINTS,
        "noise_dim": [Interval(Integral, 1, None, closed="left")],
        "gen_hidden": [LayerWidths(min_layers=0)],
        "gen_bn_eps": [Interval(Real, 0, None, closed="neither")],
        "gen_bn_momentum": [Interval(Real, 0, 1, closed="right")],
        "disc_hidden": [LayerWidths(min_layers=1)],
        "iterations_per_epoch": [Interval(Integral, 1, None, closed="left"), None],
        "unlabeled_weight": [Interval(Real, 0, None, closed="left")],
        "feature_layer": [Interval(Integral, None, None, closed="neither")],
        "adam_steps": [StrOptions({"per_network", "shared"})],
        "labeled_tail": [StrOptions({"all", "first"})],
    }

    def __init__(self, *, noise_dim=100, gen_hidden=(500, 500), gen_bn_eps=2e-5,
                 gen_bn_momentum=0.9, disc_hidden=(1000, 500, 250, 250, 250), batch_size=50,
                 iterations_per_epoch=None, unlabeled_weight=1.0, feature_layer=-1,
                 adam_steps="per_network", labeled_tail="all", precision="float32",
                 input_noise_std=0.3, hidden_noise_std=0.5, learning_rate=6e-4, beta1=0.5,
                 beta2=0.999, adam_epsilon=1e-8, epochs=100, random_state=None, device="auto",
                 verbose=False):
        self._store_init_arguments(locals())

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.classifier_tags.semi_supervised = True
        return tags

    def _make_step(self, data, n_classes, init_gen, rng, device) -> _GANStep:
        n_layers = len(self.disc_hidden)
        if not -n_layers <= self.feature_layer < n_layers:
            raise ValueError(
                f"feature_layer={self.feature_layer} names no layer of disc_hidden "
                f"({n_layers} layers): use -{n_layers}..{n_layers - 1}."
            )
        return _GANStep(self, data, n_classes, init_gen, rng, device)


# ----------------------------------------------------------------------------- original's options


def _zero_step(opt: torch.optim.Optimizer) -> None:
    """One Adam step with zero gradients: torch creates the state (step 1, zero moments) and the
    parameters do not move (the update is 0 / (0 + eps) = 0), so the next step runs at t = 2."""
    params = [p for group in opt.param_groups for p in group["params"]]
    for p in params:
        p.grad = torch.zeros_like(p)
    opt.step()
    for p in params:
        p.grad = None


def _advance_step(opt: torch.optim.Optimizer) -> None:
    """Advance every parameter's Adam counter by one more: with a step after each of its own, a
    network's bias correction skips every other t, the other network's steps on one counter."""
    for state in opt.state.values():
        if torch.is_tensor(state["step"]):
            state["step"].add_(1)
        else:
            state["step"] += 1


def first_tail_positions(order: torch.Tensor, total: int, generator: torch.Generator,
                         device: torch.device) -> torch.Tensor:
    """``[M, total]`` positions into L labeled rows, as the authors' code fills an epoch: whole
    permutations of all L, then a permutation of the first r = total mod L rows of ``order``
    (``[M, L]`` positions; the class-sorted order), not of all L."""
    M, L = order.shape
    full, r = divmod(int(total), L)
    parts = []
    if full:
        keys = torch.rand(M, full, L, generator=generator, device=device)
        parts.append(keys.argsort(dim=-1).reshape(M, full * L))
    if r:
        keys = torch.rand(M, r, generator=generator, device=device)
        parts.append(order[:, :r].gather(1, keys.argsort(dim=-1)))
    return torch.cat(parts, dim=1)


# ----------------------------------------------------------------------------- one step


class _GANStep(TrainingStep):
    """The paper's iteration for M stacked GANs: a discriminator step on a labeled, an
    unlabeled and a generated batch, then a generator step matching another unlabeled batch."""

    loss_names = ("d_loss", "d_loss_supervised", "d_loss_unsupervised", "g_loss")

    def __init__(self, gan: GANClassifier, data: StackedRows, n_classes: int,
                 init_gen: torch.Generator, rng: torch.Generator, device: torch.device):
        n_features, self.data, self.rng, self.device = data.X.shape[1], data, rng, device
        self.batch = int(gan.batch_size)
        self.iterations = int(gan.iterations_per_epoch or max(1, data.train.shape[1] // self.batch))
        self.disc = Discriminator(
            n_features, n_classes, n_models=data.n_models, hidden=gan.disc_hidden,
            input_noise_std=gan.input_noise_std, hidden_noise_std=gan.hidden_noise_std,
            generator=init_gen,
        ).to(device)
        self.gen = Generator(
            n_features, n_models=data.n_models, noise_dim=gan.noise_dim, hidden=gan.gen_hidden,
            bn_eps=gan.gen_bn_eps, bn_momentum=1.0 - float(gan.gen_bn_momentum),
            generator=init_gen,
        ).to(device)
        self.classifier = self.disc
        self.d_opt, self.g_opt = adam(self.disc.parameters(), gan, device), adam(
            self.gen.parameters(), gan, device)
        self.shared_adam = gan.adam_steps == "shared"
        if self.shared_adam:  # G's first real step then runs at t = 2
            _zero_step(self.g_opt)
        # 'first': positions into data.labeled ordered by class (stable), whose first r fill
        # the tail; None: the tail is a fresh permutation of all labeled rows.
        self.lab_order = (data.codes.sort(dim=1, stable=True).indices
                          if gan.labeled_tail == "first" else None)
        self.precision = TrainingPrecision((self.disc, self.gen), gan.precision)
        self.feature_layer = int(gan.feature_layer)
        self.unlabeled_weight = gan.unlabeled_weight
        self.zshape = (data.n_models, self.batch, int(gan.noise_dim))

    def fitted_attributes(self) -> dict:
        return {"discriminator_": self.disc, "generator_": self.gen,
                "iterations_per_epoch_": self.iterations}

    def precision_context(self):
        return self.precision

    def plan_epoch(self) -> tuple[int, int]:
        """Labeled rows: permutations repeated to fill the epoch; two independent unlabeled
        orders (the D batch and the G batch) over all training rows."""
        M, iters, B, data = self.data.n_models, self.iterations, self.batch, self.data
        total = iters * B
        if self.lab_order is None:
            lab_pos = epoch_positions(M, data.labeled.shape[1], total, self.rng, self.device)
        else:
            lab_pos = first_tail_positions(self.lab_order, total, self.rng, self.device)
        rows_lab = data.labeled.gather(1, lab_pos).view(M, iters, B)
        self.y_epoch = data.codes.gather(1, lab_pos).view(M, iters, B)
        n_pool = data.train.shape[1]
        rows_ud = data.train.gather(1, epoch_positions(M, n_pool, total, self.rng, self.device))
        rows_ug = data.train.gather(1, epoch_positions(M, n_pool, total, self.rng, self.device))
        self.rows_d = torch.cat([rows_lab, rows_ud.view(M, iters, B)], dim=2)  # [M, iters, 2B]
        self.rows_g = rows_ug.view(M, iters, B)
        return iters, total

    def step(self, t: int) -> tuple[torch.Tensor, torch.Tensor]:
        disc, gen, rng, B = self.disc, self.gen, self.rng, self.batch
        x_real = self.data.take(self.rows_d[:, t])  # the labeled, then the unlabeled batch
        y_lab = self.y_epoch[:, t]
        x_g = self.data.take(self.rows_g[:, t])
        z = torch.randn(self.zshape, generator=rng, device=x_real.device)
        with torch.no_grad():
            fake = gen(z)
        logits, _ = disc(torch.cat([x_real, fake.to(x_real.dtype)], dim=1), rng)
        l_lab, l_unl, l_fake = logits.float().split(B, dim=1)
        d_loss, sup, unsup = discriminator_loss(l_lab, y_lab, l_unl, l_fake, self.unlabeled_weight)
        self.d_opt.zero_grad(set_to_none=True)
        d_loss.sum().backward()
        self.d_opt.step()
        if self.shared_adam:
            _advance_step(self.d_opt)
        self.precision.refresh(disc)
        # Gradients flow through D to G; D's weights get none.
        z = torch.randn(self.zshape, generator=rng, device=x_real.device)
        with frozen(disc):
            _, feat_fake = disc(gen(z), rng, self.feature_layer)
            with torch.no_grad():
                _, feat_real = disc(x_g, rng, self.feature_layer)
        g_loss = feature_matching_loss(feat_fake.float(), feat_real.float())
        self.g_opt.zero_grad(set_to_none=True)
        g_loss.sum().backward()
        self.g_opt.step()
        if self.shared_adam:
            _advance_step(self.g_opt)
        self.precision.refresh(gen)
        with torch.no_grad():
            return (torch.stack([d_loss, sup, unsup, g_loss]).detach(),
                    (l_lab.argmax(-1) == y_lab).sum(-1))
