"""The one training loop of mrbench's networks (the GAN and the MLP), for M stacked models.

Each estimator brings a ``TrainingStep``: its networks, how it plans an epoch and what one
optimisation step does. This loop owns everything around that, the same for both: epochs,
loss sums, the per-epoch ``history_`` rows, the eval-set accuracy, the divergence check and the
``epoch_callback``. Data are index arrays into one shared ``X`` (``StackedRows``), so model m
of the stack reads only its own rows.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from mrbench.nets import autocast, fused_adam_supported

__all__ = [
    "TrainingDivergedError",
    "StackedRows",
    "TrainingStep",
    "train_stacked",
    "epoch_positions",
    "eval_accuracy",
    "adam",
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


@dataclass(frozen=True)
class StackedRows:
    """Rows of one shared ``X [N, d]`` for each of M stacked models, as index arrays ``[M, n]``.

    ``labeled``/``codes``: each model's labeled rows and their class codes; ``train``: all its
    training rows (the GAN's unlabeled data; None for an evaluation set). ``transform`` maps
    gathered rows ``[M, R, d]`` to what the networks read (float32); None: X is read as it is.
    ``mrbench.fold_batching`` passes each fold's scaling here, so no per-fold copy of X exists.
    """

    X: torch.Tensor
    labeled: torch.Tensor
    codes: torch.Tensor
    train: torch.Tensor | None = None
    transform: Callable[[torch.Tensor], torch.Tensor] | None = None

    @property
    def n_models(self) -> int:
        return self.labeled.shape[0]

    def take(self, rows: torch.Tensor) -> torch.Tensor:
        """Rows ``[M, R]`` -> ``[M, R, d]``, each model's through ``transform``."""
        x = self.X[rows]
        return x if self.transform is None else self.transform(x)


class TrainingStep:
    """What a network family adds to the loop. Subclasses set ``loss_names`` (the history
    columns their step reports, in order) and ``classifier`` (the network that classifies),
    and implement ``plan_epoch`` and ``step``."""

    loss_names: tuple[str, ...] = ()
    classifier: nn.Module

    def fitted_attributes(self) -> dict:
        """Estimator attributes this step trains (``name_ -> value``); modules get sliced per fold."""
        raise NotImplementedError

    def precision_context(self):
        """Context held around all epochs (the GAN's bf16 weight copies); none by default."""
        return contextlib.nullcontext()

    def plan_epoch(self) -> tuple[int, int]:
        """Draw the epoch's row order; -> (steps in the epoch, labeled rows the steps see)."""
        raise NotImplementedError

    def step(self, t: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Step ``t`` of the epoch -> (detached losses ``[len(loss_names), M]``,
        correctly classified labeled rows ``[M]``)."""
        raise NotImplementedError


def adam(params, estimator, device: torch.device) -> torch.optim.Adam:
    """Adam from the estimator's ``learning_rate``, ``beta1``, ``beta2``, ``adam_epsilon``;
    fused where torch has it (25-30 % faster on CPU)."""
    return torch.optim.Adam(
        params, lr=estimator.learning_rate, betas=(estimator.beta1, estimator.beta2),
        eps=estimator.adam_epsilon, fused=fused_adam_supported(device),
    )


def epoch_positions(
    n_models: int, n: int, total: int, generator: torch.Generator, device: torch.device
) -> torch.Tensor:
    """``[M, total]`` positions into a set of ``n`` rows: fresh permutations, repeated to fill.

    This is how the paper fills an epoch from a small labeled set: permute, concatenate
    permutations, cut at ``total``. All M models and all repeats are drawn in one call, once per
    epoch, so no step draws indices.
    """
    reps = max(1, math.ceil(total / n))
    keys = torch.rand(n_models, reps, n, generator=generator, device=device)
    return keys.argsort(dim=-1).reshape(n_models, reps * n)[:, :total]


def eval_accuracy(net: nn.Module, evals: StackedRows, device, precision: str,
                  chunk: int = 4096) -> np.ndarray:
    """Accuracy per model on its evaluation rows, inference mode (no noise); the network is put
    back in training mode afterwards."""
    net.eval()
    correct = torch.zeros(evals.n_models, device=evals.X.device)
    with torch.no_grad(), autocast(device, precision):
        for s in range(0, evals.labeled.shape[1], chunk):
            rows = evals.labeled[:, s : s + chunk]
            logits, _ = net(evals.take(rows))
            correct += (logits.float().argmax(-1) == evals.codes[:, s : s + rows.shape[1]]).sum(-1)
    net.train()
    return (correct / max(evals.labeled.shape[1], 1)).cpu().numpy()


def train_stacked(
    step: TrainingStep,
    data: StackedRows,
    evals: StackedRows | None,
    *,
    epochs: int,
    precision: str,
    epoch_callback: Callable[[int, int, dict], None] | None = None,
    verbose: bool = False,
) -> list[list[dict]]:
    """Run ``epochs`` epochs of ``step`` on ``data``; one history list per stacked model.

    A row is ``{"epoch", *step.loss_names (epoch means), "train_accuracy" (labeled rows the
    steps saw, with training noise), "test_accuracy" (noise-free, only with ``evals``),
    "seconds" (the epoch's training time)}``. One host sync per epoch. A NaN/inf loss raises
    ``TrainingDivergedError`` at the end of its epoch; ``epoch_callback(epoch, epochs, row)``
    gets model 0's row after every epoch.
    """
    M, device = data.n_models, data.X.device
    histories: list[list[dict]] = [[] for _ in range(M)]
    nets = [v for v in step.fitted_attributes().values() if isinstance(v, nn.Module)]
    for net in nets:
        net.train()
    with step.precision_context():
        for epoch in range(1, int(epochs) + 1):
            t0 = time.perf_counter()
            n_steps, n_seen = step.plan_epoch()
            sums = torch.zeros(len(step.loss_names), M, device=device)
            correct = torch.zeros(M, device=device)
            for t in range(n_steps):
                losses, hits = step.step(t)
                sums += losses
                correct += hits
            seconds = time.perf_counter() - t0
            means = (sums / n_steps).cpu().numpy()
            train_acc = (correct / n_seen).cpu().numpy()
            test_acc = None if evals is None else eval_accuracy(
                step.classifier, evals, device, precision)
            for m, history in enumerate(histories):
                row = {"epoch": epoch}
                row.update({name: float(means[i, m]) for i, name in enumerate(step.loss_names)})
                row["train_accuracy"] = float(train_acc[m])
                if test_acc is not None:
                    row["test_accuracy"] = float(test_acc[m])
                row["seconds"] = seconds
                history.append(row)
                for name in step.loss_names:
                    if not math.isfinite(row[name]):
                        raise TrainingDivergedError(epoch, name, row[name], m)
            if verbose:
                _print_epoch(histories[0][-1], step.loss_names)
            if epoch_callback is not None:
                epoch_callback(epoch, int(epochs), dict(histories[0][-1]))
    for net in nets:
        net.eval()
    return histories


def _print_epoch(row: dict, loss_names: tuple[str, ...]) -> None:
    losses = " ".join(f"{name}={row[name]:.4f}" for name in loss_names)
    extra = f" test_acc={row['test_accuracy']:.4f}" if "test_accuracy" in row else ""
    print(f"epoch {row['epoch']}: {losses} train_acc={row['train_accuracy']:.4f}{extra} "
          f"({row['seconds']:.2f}s)", flush=True)
