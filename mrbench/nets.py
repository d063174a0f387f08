"""The paper's generator and discriminator, written once for the GAN and the MLP baseline.

Every layer carries a leading *model axis*: a weight is ``[M, in, out]`` and an activation
``[M, batch, features]``, so ``M = 1`` is one network and ``M = 6`` (or 72) is every fold of a
grid point trained as one batched computation (``torch.baddbmm``). Models on the axis never mix:
each has its own weights, batch statistics and noise, and Adam is element-wise, so training M
stacked models is exactly training M models side by side.

Defaults follow PROTOCOL.md (Keras 2.0.9 in the original): Glorot-uniform weights, zero biases,
Gaussian noise only while training.
"""

from __future__ import annotations

import contextlib
import copy
import math
from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from sklearn.base import BaseEstimator, ClassifierMixin, clone
from sklearn.utils import check_array, check_random_state
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data
from torch import nn
from torch.autograd.function import once_differentiable

from mrbench.fast_noise import add_gaussian_noise

__all__ = [
    "StackedLinear",
    "StackedBatchNorm",
    "GaussianNoise",
    "Discriminator",
    "Generator",
    "resolve_device",
    "autocast",
    "TrainingPrecision",
    "frozen",
    "fused_adam_supported",
    "NetClassifierBase",
    "UNLABELED",
    "EXCLUDED",
    "marker_mask",
    "take_model",
    "label_codes",
    "epoch_positions",
    "gather_rows",
    "eval_accuracy",
]


class _LowPrecisionLinear(torch.autograd.Function):
    """``b + x @ W`` from bfloat16 copies of the weights, with float32 weight gradients.

    What autocast does, minus its repeated work: autocast casts every float32 weight to bf16 on
    every forward pass (three times per GAN iteration); here the bf16 copy is refreshed once per
    optimizer step (``TrainingPrecision.refresh``). The arithmetic is autocast's: bf16 inputs and
    weights (round to nearest), float32 accumulation inside the matmul, bf16 matmul outputs, the
    weight gradient cast to float32 for float32 master weights and Adam state; only the bias
    gradient is summed in float32 where autocast sums in bf16.
    """

    @staticmethod
    def forward(ctx, x, weight, bias, w_low, b_low):
        x_low = x.to(w_low.dtype)
        ctx.save_for_backward(x_low, w_low)
        return torch.baddbmm(b_low, x_low, w_low)

    @staticmethod
    @once_differentiable
    def backward(ctx, grad):
        x_low, w_low = ctx.saved_tensors
        grad = grad.to(w_low.dtype)
        dx = dw = db = None
        if ctx.needs_input_grad[0]:
            dx = torch.bmm(grad, w_low.transpose(1, 2))
        if ctx.needs_input_grad[1]:
            dw = torch.bmm(x_low.transpose(1, 2), grad).float()
        if ctx.needs_input_grad[2]:
            db = grad.sum(1, keepdim=True, dtype=torch.float32)
        return dx, dw, db, None, None


class StackedLinear(nn.Module):
    """``M`` independent dense layers applied as one ``baddbmm``: ``[M, B, in] -> [M, B, out]``.

    While a ``TrainingPrecision`` holds it in bfloat16, the layer computes from a bf16 copy of
    its weights (``low_weight``/``low_bias``); otherwise (and always for inference) in the
    dtype of its input, float32 or under autocast.
    """

    def __init__(self, n_models: int, in_features: int, out_features: int):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n_models, in_features, out_features))
        self.bias = nn.Parameter(torch.zeros(n_models, 1, out_features))
        self.low_weight: torch.Tensor | None = None
        self.low_bias: torch.Tensor | None = None

    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """Keras' Glorot-uniform: U(-a, a), a = sqrt(6 / (fan_in + fan_out)); zero bias."""
        fan_in, fan_out = self.weight.shape[1], self.weight.shape[2]
        limit = math.sqrt(6.0 / (fan_in + fan_out))
        with torch.no_grad():
            self.weight.uniform_(-limit, limit, generator=generator)
            self.bias.zero_()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.low_weight is not None:
            return _LowPrecisionLinear.apply(x, self.weight, self.bias, self.low_weight,
                                             self.low_bias)
        return torch.baddbmm(self.bias, x, self.weight)


class StackedBatchNorm(nn.Module):
    """Batch normalisation over the batch axis, separately for each model on the model axis.

    ``momentum`` is torch's convention (weight of the new batch); Keras' 0.9 is torch's 0.1.
    Statistics are computed in float32 even under bfloat16 autocast (a 50-row mean in bf16 is
    too coarse to normalise with).
    """

    def __init__(self, n_models: int, n_features: int, eps: float = 2e-5, momentum: float = 0.1):
        super().__init__()
        self.eps, self.momentum = eps, momentum
        self.weight = nn.Parameter(torch.ones(n_models, 1, n_features))
        self.bias = nn.Parameter(torch.zeros(n_models, 1, n_features))
        self.register_buffer("running_mean", torch.zeros(n_models, 1, n_features))
        self.register_buffer("running_var", torch.ones(n_models, 1, n_features))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x.float()
        if self.training:
            var, mean = torch.var_mean(x, dim=1, keepdim=True, correction=0)
            with torch.no_grad():
                n = x.shape[1]
                unbiased = var * (n / max(n - 1, 1))
                self.running_mean.lerp_(mean, self.momentum)
                self.running_var.lerp_(unbiased, self.momentum)
        else:
            mean, var = self.running_mean, self.running_var
        return (x - mean) * torch.rsqrt(var + self.eps) * self.weight + self.bias


class GaussianNoise(nn.Module):
    """Additive N(0, std^2) noise while training, identity at inference (Keras GaussianNoise).

    Drawn from an explicit generator so that a seeded run is reproducible; on CPU by mrbench's
    vectorised kernel (``mrbench.fast_noise``, ~2.7x faster than ``torch.randn`` + add), in the
    activation's own dtype so a bf16 activation stays bf16.
    """

    def __init__(self, std: float):
        super().__init__()
        self.std = float(std)

    def forward(self, x: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        if not self.training or self.std == 0.0:
            return x
        return add_gaussian_noise(x, self.std, generator)


def _reset_all(module: nn.Module, generator: torch.Generator | None) -> None:
    for layer in module.modules():
        if isinstance(layer, StackedLinear):
            layer.reset_parameters(generator)


class Discriminator(nn.Module):
    """Input noise -> dense ReLU layers (noise after all but the last) -> K linear logits.

    Paper defaults: noise std 0.3 on the input, hidden 1000-500-250-250-250 with ReLU, noise
    std 0.5 after each of the first four hidden layers, K = 6 logits. ``forward`` returns the
    logits and the last hidden layer (the features the GAN's generator matches).
    """

    def __init__(
        self,
        n_features: int,
        n_classes: int,
        *,
        n_models: int = 1,
        hidden: Sequence[int] = (1000, 500, 250, 250, 250),
        input_noise_std: float = 0.3,
        hidden_noise_std: float = 0.5,
        generator: torch.Generator | None = None,
    ):
        super().__init__()
        widths = [int(n_features), *map(int, hidden)]
        if len(widths) < 2:
            raise ValueError("Discriminator needs at least one hidden layer; got hidden=().")
        self.input_noise = GaussianNoise(input_noise_std)
        self.hidden = nn.ModuleList(
            StackedLinear(n_models, a, b) for a, b in zip(widths[:-1], widths[1:])
        )
        # Noise after every hidden layer but the last: that one is the feature layer.
        self.hidden_noise = nn.ModuleList(
            GaussianNoise(hidden_noise_std) for _ in range(len(self.hidden) - 1)
        )
        self.out = StackedLinear(n_models, widths[-1], int(n_classes))
        _reset_all(self, generator)

    def forward(
        self,
        x: torch.Tensor,
        generator: torch.Generator | None = None,
        feature_layer: int = -1,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``x [M, B, d] -> (logits [M, B, K], hidden layer `feature_layer` [M, B, H])``.

        The returned features are the layer's ReLU output, before any noise added after it
        (the paper matches the last hidden layer, which has no noise after it).
        """
        last = len(self.hidden) - 1
        wanted = feature_layer % len(self.hidden)
        h = self.input_noise(x, generator)
        features = h
        for i, layer in enumerate(self.hidden):
            h = F.relu(layer(h))
            if i == wanted:
                features = h
            if i < last:
                h = self.hidden_noise[i](h, generator)
        return self.out(h), features


class Generator(nn.Module):
    """Noise -> dense softplus (-> batch norm after the first) -> ... -> linear to the features.

    Paper defaults: 100-d N(0, 1) noise -> 500 softplus -> batch norm (eps 2e-5, Keras momentum
    0.9) -> 500 softplus -> dense to the feature size, linear.
    """

    def __init__(
        self,
        n_features: int,
        *,
        n_models: int = 1,
        noise_dim: int = 100,
        hidden: Sequence[int] = (500, 500),
        bn_eps: float = 2e-5,
        bn_momentum: float = 0.1,
        generator: torch.Generator | None = None,
    ):
        super().__init__()
        widths = [int(noise_dim), *map(int, hidden)]
        self.noise_dim = int(noise_dim)
        self.hidden = nn.ModuleList(
            StackedLinear(n_models, a, b) for a, b in zip(widths[:-1], widths[1:])
        )
        self.norm = (
            StackedBatchNorm(n_models, widths[1], eps=bn_eps, momentum=bn_momentum)
            if len(self.hidden) > 0
            else None
        )
        self.out = StackedLinear(n_models, widths[-1], int(n_features))
        _reset_all(self, generator)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        h = z
        for i, layer in enumerate(self.hidden):
            h = F.softplus(layer(h))
            if i == 0:
                h = self.norm(h)
        return self.out(h)


def resolve_device(device: str) -> torch.device:
    """'cpu' | 'cuda' | 'cuda:N' | 'auto' (CUDA when available) -> torch.device, with a clear error."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"device={device!r} but no CUDA device is available here; use device='cpu' or 'auto'."
        )
    if dev.type not in ("cpu", "cuda"):
        raise ValueError(f"device must be 'cpu', 'cuda' or 'auto'; got {device!r}.")
    return dev


_PRECISIONS = {"float32": None, "bfloat16": torch.bfloat16}


def autocast(device: torch.device, precision: str):
    """Context for the forward pass: nothing for float32, bf16 autocast for 'bfloat16'."""
    if precision not in _PRECISIONS:
        raise ValueError(f"precision must be one of {sorted(_PRECISIONS)}; got {precision!r}.")
    dtype = _PRECISIONS[precision]
    if dtype is None:
        return contextlib.nullcontext()
    return torch.autocast(device_type=device.type, dtype=dtype)


class TrainingPrecision:
    """The precision networks train in: float32, or bfloat16 matmuls on float32 master weights.

    For 'bfloat16' every ``StackedLinear`` of the given networks gets a bf16 copy of its weights
    while the context is open; call ``refresh(net)`` after each optimizer step on ``net`` so the
    copy follows the float32 weights (the step changes them in place). Elementwise work and
    losses stay float32 where it matters (batch norm statistics, losses), as under autocast.
    On leaving, the copies are dropped: inference uses ``autocast``.
    """

    def __init__(self, nets: Sequence[nn.Module], precision: str):
        if precision not in _PRECISIONS:
            raise ValueError(f"precision must be one of {sorted(_PRECISIONS)}; got {precision!r}.")
        self.dtype = _PRECISIONS[precision]
        self.layers = {id(net): [m for m in net.modules() if isinstance(m, StackedLinear)]
                       for net in nets}
        self._depth = 0

    def __enter__(self) -> TrainingPrecision:
        self._depth += 1
        if self.dtype is not None and self._depth == 1:
            for layers in self.layers.values():
                for layer in layers:
                    layer.low_weight = layer.weight.detach().to(self.dtype)
                    layer.low_bias = layer.bias.detach().to(self.dtype)
        return self

    def refresh(self, net: nn.Module) -> None:
        """Copy ``net``'s float32 weights into their bf16 copies (no allocation)."""
        if self.dtype is None:
            return
        with torch.no_grad():
            for layer in self.layers[id(net)]:
                layer.low_weight.copy_(layer.weight)
                layer.low_bias.copy_(layer.bias)

    def __exit__(self, *exc) -> None:
        self._depth -= 1
        if self._depth:
            return
        for layers in self.layers.values():
            for layer in layers:
                layer.low_weight = layer.low_bias = None


@contextlib.contextmanager
def frozen(net: nn.Module):
    """No gradients for ``net``'s parameters inside (the generator step through D): autograd then
    neither records nor computes D's weight gradients, only gradients through it."""
    params = [p for p in net.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield net
    finally:
        for p in params:
            p.requires_grad_(True)


def fused_adam_supported(device: torch.device) -> bool:
    """Fused Adam is 25-30 % faster on CPU (CPU_PERF.md) and exists on CPU and CUDA in torch >= 2.4."""
    return device.type in ("cpu", "cuda")


# ---------------------------------------------------------------------------------------------
# Sampling and evaluation on one shared X with per-model row indices (fit and fit_folds alike).
# ---------------------------------------------------------------------------------------------


def epoch_positions(
    n_models: int, n: int, total: int, generator: torch.Generator, device: torch.device
) -> torch.Tensor:
    """``[M, total]`` positions into a set of ``n`` rows: fresh permutations, repeated to fill.

    This is how the paper fills an epoch from a small labeled set (and, in table 6, from a small
    unlabeled pool): permute, concatenate permutations, cut at ``total``. All M models and all
    repeats are drawn in one call, once per epoch, so no step draws indices.
    """
    reps = max(1, math.ceil(total / n))
    keys = torch.rand(n_models, reps, n, generator=generator, device=device)
    return keys.argsort(dim=-1).reshape(n_models, reps * n)[:, :total]


def gather_rows(X: torch.Tensor, rows: torch.Tensor, center, inv_scale) -> torch.Tensor:
    """Rows ``[M, R]`` of the shared ``X [N, d]`` -> ``[M, R, d]``, standardised per model if asked."""
    x = X[rows]
    if center is not None:
        x = (x - center) * inv_scale
    return x


def eval_accuracy(disc, evals, center, inv_scale, device, precision, chunk=4096) -> np.ndarray:
    """Accuracy per model on its evaluation rows ``(X [N, d], rows [M, R], codes [M, R])``,
    inference mode (no noise); the network is put back in training mode afterwards."""
    X_e, rows, codes = evals
    disc.eval()
    correct = torch.zeros(rows.shape[0], device=X_e.device)
    with torch.no_grad(), autocast(device, precision):
        for s in range(0, rows.shape[1], chunk):
            r = rows[:, s : s + chunk]
            logits, _ = disc(gather_rows(X_e, r, center, inv_scale))
            correct += (logits.float().argmax(-1) == codes[:, s : s + r.shape[1]]).sum(-1)
    disc.train()
    return (correct / max(rows.shape[1], 1)).cpu().numpy()


# ---------------------------------------------------------------------------------------------
# scikit-learn plumbing both estimators share: label handling, validation, inference.
# ---------------------------------------------------------------------------------------------

UNLABELED = -1
"""scikit-learn's semi-supervised marker: a row whose label is unknown."""

EXCLUDED = -2
"""mrbench's marker for a training row outside an explicit unlabeled pool (paper's table 6).

It counts toward the epoch length (floor(n_rows / batch) iterations, as in the original code,
where a table-6 epoch stays 120 iterations whatever the pool size) but is never used as data
when ``unlabeled_pool='marked'``. With ``unlabeled_pool='all'`` it is read like -1.
"""


def marker_mask(y: np.ndarray, marker: int) -> np.ndarray:
    """Boolean mask of ``y == marker`` that also works for string/object label arrays."""
    if y.dtype.kind in "iuf":
        return y == marker
    if y.dtype.kind == "O":
        return np.fromiter((v is not None and not isinstance(v, str) and v == marker for v in y),
                           dtype=bool, count=len(y))
    return np.zeros(len(y), dtype=bool)


def label_codes(classes: np.ndarray, y) -> np.ndarray:
    """Labels -> int64 positions in the sorted ``classes``; -1 for a label not among them."""
    y = np.asarray(y).ravel()
    pos = np.searchsorted(classes, y).clip(0, len(classes) - 1)
    return np.where(classes[pos] == y, pos, -1).astype(np.int64)


class NetClassifierBase(ClassifierMixin, BaseEstimator):
    """What the GAN and the MLP share: input checks, label encoding, batched inference.

    Subclasses set ``discriminator_``, ``device_`` and ``classes_`` in ``fit`` and declare the
    parameters ``device``, ``precision`` and ``random_state``. A model carrying
    ``feature_mean_``/``feature_scale_`` (not None: one fold of a batched ``fit_folds``)
    standardises its inputs itself before inference.
    """

    _predict_chunk = 4096

    def _validate_fit_data(self, X, y):
        """-> (X float32, y, labeled mask, encoded labels of the labeled rows); clear errors."""
        X, y = validate_data(self, X, y, dtype=np.float32, ensure_min_samples=1)
        labeled, classes, y_enc = self._split_labels(y)
        self.classes_ = classes
        return X, y, labeled, y_enc

    def _split_labels(self, y: np.ndarray):
        """-> (mask of labeled rows, sorted classes, int64 codes of the labeled rows)."""
        labeled = ~(marker_mask(y, UNLABELED) | marker_mask(y, EXCLUDED))
        if not labeled.any():
            raise ValueError(
                f"{type(self).__name__} needs labeled rows, but every y is -1 (unlabeled) or -2 "
                "(excluded): give at least two labeled rows of different classes."
            )
        y_lab = y[labeled]
        check_classification_targets(y_lab)
        classes, y_enc = np.unique(y_lab, return_inverse=True)
        if len(classes) < 2:
            raise ValueError(
                f"{type(self).__name__} needs at least 2 classes among the labeled rows; got 1 "
                f"class ({classes[0]!r}). Label rows of another class too."
            )
        return labeled, classes, y_enc.astype(np.int64)

    def _encode_eval(self, eval_set):
        """(X_test, y_test) -> (float32 X, int64 codes with -1 for labels never seen in fit)."""
        if eval_set is None:
            return None
        try:
            X_e, y_e = eval_set
        except (TypeError, ValueError):
            raise ValueError("eval_set must be a pair (X_test, y_test).") from None
        X_e = validate_data(self, X_e, dtype=np.float32, reset=False)
        y_e = np.asarray(y_e).ravel()
        if len(y_e) != len(X_e):
            raise ValueError(f"eval_set has {len(X_e)} rows in X but {len(y_e)} labels.")
        return X_e, label_codes(self.classes_, y_e)

    def _logits(self, X: np.ndarray | torch.Tensor) -> torch.Tensor:
        """Inference logits ``[M, n, K]`` (no noise), in chunks, float32, on the fitted device."""
        disc = self.discriminator_
        was_training = disc.training
        disc.eval()
        try:
            Xt = torch.as_tensor(X, dtype=torch.float32, device=self.device_)
            if getattr(self, "feature_mean_", None) is not None:
                mean = torch.as_tensor(self.feature_mean_, device=self.device_)
                scale = torch.as_tensor(self.feature_scale_, device=self.device_)
                Xt = (Xt - mean) / scale
            outs = []
            with torch.no_grad(), autocast(self.device_, self.precision):
                for start in range(0, Xt.shape[0], self._predict_chunk):
                    chunk = Xt[start : start + self._predict_chunk]
                    batch = chunk.unsqueeze(0).expand(disc.out.weight.shape[0], -1, -1)
                    outs.append(disc(batch)[0].float())
            return torch.cat(outs, dim=1) if outs else torch.zeros(
                disc.out.weight.shape[0], 0, len(self.classes_), device=self.device_)
        finally:
            disc.train(was_training)

    def predict_proba(self, X) -> np.ndarray:
        """Softmax over the K class logits (for the GAN: p(class | x, x is real))."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float32, reset=False)
        return torch.softmax(self._logits(X)[0], dim=-1).cpu().double().numpy()

    def predict(self, X) -> np.ndarray:
        """Argmax over the K logits, as the paper scores accuracy."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float32, reset=False)
        return self.classes_[self._logits(X)[0].argmax(-1).cpu().numpy()]

    def _fold_arrays(self, X, train_rows, y_train, eval_rows, y_eval) -> dict:
        """Per-fold row indices into X (labeled, pool, eval) with clear errors on mismatches."""
        n_folds = len(train_rows)
        if n_folds == 0 or len(y_train) != n_folds:
            raise ValueError(
                f"train_rows and y_train need one entry per fold; got {n_folds} and {len(y_train)}."
            )
        out = {"train": [], "lab": [], "lab_y": [], "pool": [], "classes": None}
        for f in range(n_folds):
            rows = np.asarray(train_rows[f], dtype=np.int64).ravel()
            y = np.asarray(y_train[f]).ravel()
            if len(rows) != len(y):
                raise ValueError(f"fold {f}: {len(rows)} train_rows but {len(y)} labels.")
            if rows.size and (rows.min() < 0 or rows.max() >= len(X)):
                raise ValueError(f"fold {f}: train_rows must index the {len(X)} rows of X.")
            try:
                labeled, classes, codes = self._split_labels(y)
            except ValueError as err:
                raise ValueError(f"fold {f}: {err}") from None
            if out["classes"] is None:
                out["classes"] = classes
            elif not np.array_equal(out["classes"], classes):
                raise ValueError(
                    f"fold {f} has labeled classes {list(classes)}, fold 0 has "
                    f"{list(out['classes'])}: batched folds must share classes; use fit per fold."
                )
            # Supervised models (no unlabeled_pool) never use a pool; 'all' keeps the check trivial.
            in_pool = np.ones_like(labeled) if getattr(self, "unlabeled_pool", "all") == "all" \
                else labeled | marker_mask(y, UNLABELED)
            out["train"].append(rows)
            out["lab"].append(rows[labeled])
            out["lab_y"].append(codes)
            out["pool"].append(rows[in_pool])
        for key, what in (("train", "training"), ("lab", "labeled"), ("pool", "unlabeled-pool")):
            sizes = {len(r) for r in out[key]}
            if len(sizes) > 1:
                raise ValueError(
                    f"batched folds need the same number of {what} rows; got {sorted(sizes)}. "
                    "Use fit per fold for unequal folds."
                )
        out["eval"] = out["eval_codes"] = None
        if eval_rows is not None:
            if y_eval is None or len(eval_rows) != n_folds or len(y_eval) != n_folds:
                raise ValueError("eval_rows and y_eval need one entry per fold, given together.")
            out["eval"], out["eval_codes"] = [], []
            for f in range(n_folds):
                rows = np.asarray(eval_rows[f], dtype=np.int64).ravel()
                codes = label_codes(out["classes"], y_eval[f])
                if len(rows) != len(codes):
                    raise ValueError(f"fold {f}: {len(rows)} eval_rows but {len(codes)} labels.")
                out["eval"].append(rows)
                out["eval_codes"].append(codes)
            if len({len(r) for r in out["eval"]}) > 1:
                raise ValueError("batched folds need the same number of eval rows per fold.")
        return out

    def _fold_inputs(self, X, train_rows, y_train, eval_rows, y_eval, standardize) -> dict:
        """What ``fit_folds`` of both estimators starts from: checked per-fold index arrays on
        the device (``rows(key)`` stacks ``folds[key]``), one shared tensor X, per-fold
        standardisation statistics if asked, the eval triple, and a clone to train as the stack
        (``classes_``/``n_features_in_`` set)."""
        self._check_params()
        X = check_array(X, dtype=np.float32)
        folds = self._fold_arrays(X, train_rows, y_train, eval_rows, y_eval)
        device = resolve_device(self.device)
        X_t = torch.as_tensor(X, device=device)

        def rows(key):
            return torch.as_tensor(np.stack(folds[key]), device=device)

        center, inv_scale = self._fold_stats(X_t, folds["train"]) if standardize else (None, None)
        evals = None if folds["eval"] is None else (X_t, rows("eval"), rows("eval_codes"))
        stack = clone(self)
        stack.classes_, stack.n_features_in_ = folds["classes"], X.shape[1]
        return dict(folds=folds, device=device, X_t=X_t, rows=rows, center=center,
                    inv_scale=inv_scale, evals=evals, stack=stack)

    @staticmethod
    def _fold_stats(X_t: torch.Tensor, train_rows) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-fold mean and 1/std ``[M, 1, d]`` of each fold's own training rows (StandardScaler's
        rule: ddof 0, a constant feature gets scale 1), one fold at a time to bound memory."""
        means, inv = [], []
        for rows in train_rows:
            sd, mean = torch.std_mean(X_t[torch.as_tensor(rows, device=X_t.device)], dim=0,
                                      correction=0)
            means.append(mean)
            inv.append(1.0 / torch.where(sd > 0, sd, torch.ones_like(sd)))
        return torch.stack(means)[:, None], torch.stack(inv)[:, None]

    def _per_fold_models(self, stack, histories, modules, center, inv_scale) -> list:
        """Split a trained stack into one fitted M = 1 clone of ``self`` per fold."""
        models = []
        for f, history in enumerate(histories):
            one = clone(self)
            one.classes_, one.n_features_in_ = stack.classes_, stack.n_features_in_
            for name in modules:
                setattr(one, name, take_model(getattr(stack, name), f))
            for name in ("device_", "n_iter_", "iterations_per_epoch_"):
                if hasattr(stack, name):
                    setattr(one, name, getattr(stack, name))
            one.history_ = history
            standardized = center is not None
            one.feature_mean_ = center[f, 0].cpu().numpy() if standardized else None
            one.feature_scale_ = (1.0 / inv_scale[f, 0]).cpu().numpy() if standardized else None
            models.append(one)
        return models

    def _seeds(self) -> tuple[int, int]:
        """Two seeds from ``random_state``: one for weight init (CPU), one for training noise."""
        rs = check_random_state(self.random_state)
        return int(rs.randint(0, 2**31 - 1)), int(rs.randint(0, 2**31 - 1))


def take_model(module: nn.Module, index: int) -> nn.Module:
    """One model of a stacked module, as an M = 1 module (every parameter/buffer sliced on axis 0)."""
    one = copy.deepcopy(module)
    with torch.no_grad():
        for tensor in [*one.parameters(), *one.buffers()]:
            tensor.data = tensor.data[index : index + 1].clone()
    return one
