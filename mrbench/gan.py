"""The method under test: the paper's semi-supervised GAN (Salimans et al. 2016 feature matching).

``GANClassifier`` is a scikit-learn classifier: ``fit(X, y)`` with ``y == -1`` for unlabeled rows.
The discriminator has K logits and an implicit fake logit fixed at 0; it learns from a supervised
cross-entropy on labeled rows plus the real/fake loss on the unlabeled pool and on generated
rows; the generator matches the batch mean of the discriminator's last hidden layer.

The trainer works on a leading model axis (``mrbench.nets``): ``fit`` trains one model (M = 1);
``fit_folds`` trains M folds at once from one shared copy of X with per-fold index arrays.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from mrbench.nets import (
    UNLABELED,
    Discriminator,
    Generator,
    NetClassifierBase,
    TrainingPrecision,
    epoch_positions,
    eval_accuracy,
    frozen,
    fused_adam_supported,
    gather_rows,
    marker_mask,
    resolve_device,
)

__all__ = [
    "GANClassifier",
    "TrainingDivergedError",
    "supervised_loss",
    "unsupervised_loss",
    "discriminator_loss",
    "feature_matching_loss",
]


class TrainingDivergedError(RuntimeError):
    """A loss became NaN or infinite: the model would be garbage, so training stops."""

    def __init__(self, epoch: int, loss_name: str, value: float, model_index: int = 0):
        self.epoch, self.loss_name, self.value, self.model_index = epoch, loss_name, value, model_index
        where = f" (model {model_index} of the batch)" if model_index else ""
        super().__init__(
            f"Training diverged at epoch {epoch}: {loss_name} = {value}{where}. "
            "Standardise the features (zero mean, unit variance), lower learning_rate, "
            "or use precision='float32'."
        )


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


class GANClassifier(NetClassifierBase):
    """The paper's semi-supervised GAN as a scikit-learn classifier (defaults = the paper).

    Parameters (paper values as defaults)
    ----------
    noise_dim : generator input, 100-d standard normal.
    gen_hidden : generator hidden widths, softplus, (500, 500).
    gen_bn_eps, gen_bn_momentum : batch norm after the first generator layer; Keras momentum
        convention (0.9 = keep 90 % of the running statistic).
    disc_hidden : discriminator hidden widths, ReLU, (1000, 500, 250, 250, 250).
    input_noise_std, hidden_noise_std : Gaussian noise on the input (0.3) and after every hidden
        layer but the last (0.5); training only.
    learning_rate, beta1, beta2, adam_epsilon : Adam for both networks (6e-4, 0.5, 0.999, 1e-8).
    batch_size : rows per labeled, unlabeled and generated batch (50).
    epochs : 100.
    iterations_per_epoch : None = floor(n_rows / batch_size) (at least 1), n_rows = every row
        given to ``fit`` (-2 rows included).
    unlabeled_weight : weight of the real/fake loss (1).
    feature_layer : discriminator hidden layer whose batch mean the generator matches (-1 = the
        last, the paper's 250-unit layer).
    unlabeled_pool : 'all' (paper): every row given to ``fit``, labeled or not, is unlabeled data.
        'marked' (table 6): only the labeled rows and the rows marked -1; rows marked -2 only
        lengthen the epoch.
    random_state : int, RandomState or None; same value + same data -> same model on CPU.
    device : 'auto' (CUDA if present), 'cpu', 'cuda'.
    precision : 'float32' or 'bfloat16' (autocast of the matmuls; losses stay float32).
    verbose : print one line per epoch.

    Attributes
    ----------
    classes_, n_features_in_, discriminator_, generator_, device_, n_iter_ (epochs run),
    iterations_per_epoch_,
    history_ : list of per-epoch dicts with keys ``epoch``, ``d_loss``, ``d_loss_supervised``,
        ``d_loss_unsupervised``, ``g_loss`` (epoch means), ``train_accuracy`` (on the labeled
        batches of the epoch, with training noise, as the original logged it), ``seconds``, and
        ``test_accuracy`` (no noise, end of epoch) when ``fit(..., eval_set=(X, y))`` is given.
    """

    _mrbench_semi_supervised = True

    def __init__(
        self,
        *,
        noise_dim: int = 100,
        gen_hidden: Sequence[int] = (500, 500),
        gen_bn_eps: float = 2e-5,
        gen_bn_momentum: float = 0.9,
        disc_hidden: Sequence[int] = (1000, 500, 250, 250, 250),
        input_noise_std: float = 0.3,
        hidden_noise_std: float = 0.5,
        learning_rate: float = 6e-4,
        beta1: float = 0.5,
        beta2: float = 0.999,
        adam_epsilon: float = 1e-8,
        batch_size: int = 50,
        epochs: int = 100,
        iterations_per_epoch: int | None = None,
        unlabeled_weight: float = 1.0,
        feature_layer: int = -1,
        unlabeled_pool: str = "all",
        random_state=None,
        device: str = "auto",
        precision: str = "float32",
        verbose: bool = False,
    ):
        self.noise_dim = noise_dim
        self.gen_hidden = gen_hidden
        self.gen_bn_eps = gen_bn_eps
        self.gen_bn_momentum = gen_bn_momentum
        self.disc_hidden = disc_hidden
        self.input_noise_std = input_noise_std
        self.hidden_noise_std = hidden_noise_std
        self.learning_rate = learning_rate
        self.beta1 = beta1
        self.beta2 = beta2
        self.adam_epsilon = adam_epsilon
        self.batch_size = batch_size
        self.epochs = epochs
        self.iterations_per_epoch = iterations_per_epoch
        self.unlabeled_weight = unlabeled_weight
        self.feature_layer = feature_layer
        self.unlabeled_pool = unlabeled_pool
        self.random_state = random_state
        self.device = device
        self.precision = precision
        self.verbose = verbose

    # ---------------------------------------------------------------- public API

    def fit(self, X, y, eval_set=None, epoch_callback=None):
        """Train on X with labels y (-1 = unlabeled; -2 = outside the pool, see ``unlabeled_pool``).

        ``eval_set=(X_test, y_test)`` adds a per-epoch ``test_accuracy`` to ``history_``; it never
        influences training. ``epoch_callback(epoch, n_epochs, logs)`` is called after each epoch
        with that epoch's ``history_`` row (progress display); it is not kept on the estimator.
        """
        self._check_params()
        X, y, labeled, y_enc = self._validate_fit_data(X, y)
        eval_data = self._encode_eval(eval_set)
        n = X.shape[0]
        if self.unlabeled_pool == "all":
            pool = np.arange(n)
        else:
            pool = np.flatnonzero(labeled | marker_mask(y, UNLABELED))
        device = resolve_device(self.device)
        X_t = torch.as_tensor(X, device=device)
        lab_rows = torch.as_tensor(np.flatnonzero(labeled), device=device)[None]
        lab_y = torch.as_tensor(y_enc, device=device)[None]
        pool_rows = torch.as_tensor(pool, device=device)[None]
        evals = None
        if eval_data is not None:
            X_e = torch.as_tensor(eval_data[0], device=device)
            evals = (X_e, torch.arange(len(X_e), device=device)[None],
                     torch.as_tensor(eval_data[1], device=device)[None])
        histories = self._train(device, X_t, lab_rows, lab_y, pool_rows, n, evals,
                                epoch_callback=epoch_callback)
        self.history_ = histories[0]
        self.feature_mean_ = self.feature_scale_ = None  # the caller standardises (see fit_folds)
        return self

    def fit_folds(self, X, train_rows, y_train, eval_rows=None, y_eval=None, *,
                  standardize=False) -> list[GANClassifier]:
        """Train one model per fold as one batched model, from one shared copy of ``X``.

        Same as ``[clone(self).fit(X[train_rows[f]], y_train[f], eval_set=(X[eval_rows[f]],
        y_eval[f])) for f in folds]``, except that the folds share one random stream (so each
        fold's numbers match one-at-a-time training in distribution, not bit for bit; with a
        single fold they are identical). ``y_train[f]`` is aligned with ``train_rows[f]`` and
        uses the same -1/-2 markers as ``fit``. Fold f's model reads only ``X[train_rows[f]]``
        while training. All folds need the same number of training, labeled and pool rows and
        the same classes (true of the paper's folds); otherwise call ``fit`` per fold.

        ``standardize=True`` standardises each fold with the mean and standard deviation of its
        own training rows (PROTOCOL.md), computed here so no per-fold copy of X is made; the
        returned models then standardise raw features themselves in ``predict``
        (``feature_mean_``/``feature_scale_``).

        Returns one fitted ``GANClassifier`` per fold (M = 1 each, like ``fit``'s result).
        """
        f = self._fold_inputs(X, train_rows, y_train, eval_rows, y_eval, standardize)
        histories = f["stack"]._train(f["device"], f["X_t"], f["rows"]("lab"), f["rows"]("lab_y"),
                                      f["rows"]("pool"), len(f["folds"]["train"][0]), f["evals"],
                                      f["center"], f["inv_scale"])
        return self._per_fold_models(f["stack"], histories, ("discriminator_", "generator_"),
                                     f["center"], f["inv_scale"])

    # ---------------------------------------------------------------- training

    def _check_params(self) -> None:
        if self.unlabeled_pool not in ("all", "marked"):
            raise ValueError(
                f"unlabeled_pool must be 'all' or 'marked'; got {self.unlabeled_pool!r}."
            )
        for name in ("batch_size", "noise_dim"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1; got {getattr(self, name)!r}.")
        if int(self.epochs) < 0:
            raise ValueError(f"epochs must be >= 0; got {self.epochs!r}.")
        if self.iterations_per_epoch is not None and int(self.iterations_per_epoch) < 1:
            raise ValueError(
                f"iterations_per_epoch must be None or >= 1; got {self.iterations_per_epoch!r}."
            )
        if not 0.0 < float(self.gen_bn_momentum) <= 1.0:
            raise ValueError(
                "gen_bn_momentum is Keras' convention (fraction of the running statistic kept, "
                f"paper 0.9) and must be in (0, 1]; got {self.gen_bn_momentum!r}."
            )

    def _build(self, n_models: int, n_features: int, n_classes: int, init_gen, device):
        disc = Discriminator(
            n_features, n_classes, n_models=n_models, hidden=self.disc_hidden,
            input_noise_std=self.input_noise_std, hidden_noise_std=self.hidden_noise_std,
            generator=init_gen,
        )
        gen = Generator(
            n_features, n_models=n_models, noise_dim=self.noise_dim, hidden=self.gen_hidden,
            bn_eps=self.gen_bn_eps, bn_momentum=1.0 - float(self.gen_bn_momentum),
            generator=init_gen,
        )
        return disc.to(device), gen.to(device)

    def _adam(self, params, device):
        return torch.optim.Adam(
            params, lr=self.learning_rate, betas=(self.beta1, self.beta2), eps=self.adam_epsilon,
            fused=fused_adam_supported(device),
        )

    def _train(self, device, X_t, lab_rows, lab_y, pool_rows, n_rows, evals,
               center=None, inv_scale=None, epoch_callback=None):
        """The paper's loop for M stacked models; returns one history list per model.

        ``X_t [N, d]`` is shared; every other array holds row indices into it per model, so a
        model reads only its own rows. ``center``/``inv_scale`` (``[M, 1, d]``) standardise per
        model on the fly.
        """
        init_seed, train_seed = self._seeds()
        init_gen = torch.Generator().manual_seed(init_seed)
        rng = torch.Generator(device=device).manual_seed(train_seed)
        M, n_lab = lab_rows.shape
        n_pool = pool_rows.shape[1]
        B = int(self.batch_size)
        iters = int(self.iterations_per_epoch or max(1, n_rows // B))
        disc, gen = self._build(M, X_t.shape[1], len(self.classes_), init_gen, device)
        self.discriminator_, self.generator_, self.device_ = disc, gen, device
        self.iterations_per_epoch_ = iters
        d_opt = self._adam(disc.parameters(), device)
        g_opt = self._adam(gen.parameters(), device)
        precision = TrainingPrecision((disc, gen), self.precision)
        layer = int(self.feature_layer)
        zshape = (M, B, int(self.noise_dim))
        histories: list[list[dict]] = [[] for _ in range(M)]
        disc.train()
        gen.train()
        self.n_iter_ = 0
        with precision:
            for epoch in range(1, int(self.epochs) + 1):
                t0 = time.perf_counter()
                total = iters * B
                lab_pos = epoch_positions(M, n_lab, total, rng, device)
                rows_lab = lab_rows.gather(1, lab_pos).view(M, iters, B)
                y_epoch = lab_y.gather(1, lab_pos).view(M, iters, B)
                rows_ud = pool_rows.gather(1, epoch_positions(M, n_pool, total, rng, device))
                rows_ug = pool_rows.gather(1, epoch_positions(M, n_pool, total, rng, device))
                rows_d = torch.cat([rows_lab, rows_ud.view(M, iters, B)], dim=2)  # [M, iters, 2B]
                rows_ug = rows_ug.view(M, iters, B)
                sums = torch.zeros(4, M, device=device)  # d, d_sup, d_unsup, g
                correct = torch.zeros(M, device=device)
                for t in range(iters):
                    d_loss, sup, unsup, g_loss, l_lab = self._iteration(
                        disc, gen, d_opt, g_opt, precision, rng, layer, zshape,
                        gather_rows(X_t, rows_d[:, t], center, inv_scale), y_epoch[:, t],
                        gather_rows(X_t, rows_ug[:, t], center, inv_scale))
                    with torch.no_grad():
                        sums += torch.stack([d_loss, sup, unsup, g_loss]).detach()
                        correct += (l_lab.argmax(-1) == y_epoch[:, t]).sum(-1)
                self.n_iter_ = epoch
                self._end_epoch(epoch, histories, sums / iters, correct / total, evals,
                                center, inv_scale, time.perf_counter() - t0)
                if epoch_callback is not None:
                    epoch_callback(epoch, int(self.epochs), dict(histories[0][-1]))
        disc.eval()
        gen.eval()
        return histories

    def _iteration(self, disc, gen, d_opt, g_opt, precision, rng, layer, zshape, x_real, y_lab,
                   x_g):
        """One paper iteration: a discriminator step on labeled + unlabeled + generated rows
        (``x_real`` holds the labeled then the unlabeled batch), then a generator step matching
        an independent unlabeled batch ``x_g``. Returns the losses and the labeled logits."""
        B = zshape[1]
        z = torch.randn(zshape, generator=rng, device=x_real.device)
        with torch.no_grad():
            fake = gen(z)
        logits, _ = disc(torch.cat([x_real, fake.to(x_real.dtype)], dim=1), rng)
        l_lab, l_unl, l_fake = logits.float().split(B, dim=1)
        d_loss, sup, unsup = discriminator_loss(l_lab, y_lab, l_unl, l_fake, self.unlabeled_weight)
        d_opt.zero_grad(set_to_none=True)
        d_loss.sum().backward()
        d_opt.step()
        precision.refresh(disc)
        # Gradients flow through D to G; D's weights get none.
        z = torch.randn(zshape, generator=rng, device=x_real.device)
        with frozen(disc):
            _, feat_fake = disc(gen(z), rng, layer)
            with torch.no_grad():
                _, feat_real = disc(x_g, rng, layer)
        g_loss = feature_matching_loss(feat_fake.float(), feat_real.float())
        g_opt.zero_grad(set_to_none=True)
        g_loss.sum().backward()
        g_opt.step()
        precision.refresh(gen)
        return d_loss, sup, unsup, g_loss, l_lab

    def _end_epoch(self, epoch, histories, means, train_acc, evals, center, inv_scale, seconds):
        """One host sync per epoch: record the history, stop on NaN/inf."""
        means = means.cpu().numpy()
        train_acc = train_acc.cpu().numpy()
        test_acc = None
        if evals is not None:
            test_acc = eval_accuracy(self.discriminator_, evals, center, inv_scale,
                                     self.device_, self.precision)
        names = ("d_loss", "d_loss_supervised", "d_loss_unsupervised", "g_loss")
        for m, hist in enumerate(histories):
            row = {"epoch": epoch}
            row.update({k: float(means[i, m]) for i, k in enumerate(names)})
            row["train_accuracy"] = float(train_acc[m])
            if test_acc is not None:
                row["test_accuracy"] = float(test_acc[m])
            row["seconds"] = seconds
            hist.append(row)
            for k in names:
                if not math.isfinite(row[k]):
                    raise TrainingDivergedError(epoch, k, row[k], m)
        if self.verbose:
            r = histories[0][-1]
            extra = f" test_acc={r['test_accuracy']:.4f}" if "test_accuracy" in r else ""
            print(f"epoch {epoch}: d_loss={r['d_loss']:.4f} g_loss={r['g_loss']:.4f} "
                  f"train_acc={r['train_accuracy']:.4f}{extra} ({seconds:.2f}s)", flush=True)
