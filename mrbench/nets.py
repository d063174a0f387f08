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

import torch
import torch.nn.functional as F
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
    "take_model",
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


def take_model(module: nn.Module, index: int) -> nn.Module:
    """One model of a stacked module, as an M = 1 module (every parameter/buffer sliced on axis 0)."""
    one = copy.deepcopy(module)
    with torch.no_grad():
        for tensor in [*one.parameters(), *one.buffers()]:
            tensor.data = tensor.data[index : index + 1].clone()
    return one
