"""The paper's supervised baseline: the GAN's discriminator trained on the labeled rows alone.

Same network and noise as the GAN (``mrbench.nets.Discriminator``, one definition for both);
the original fitted it with Keras' ``model.compile(loss='mse', optimizer='adam')`` against
one-hot targets on the linear outputs, batch 20, 100 epochs, reshuffled every epoch.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import torch
import torch.nn.functional as F


from mrbench.gan import TrainingDivergedError
from mrbench.nets import (
    Discriminator,
    NetClassifierBase,
    autocast,
    epoch_positions,
    eval_accuracy,
    fused_adam_supported,
    gather_rows,
    resolve_device,
)

__all__ = ["MLPClassifier"]

_LOSSES = ("mse", "cross_entropy")


class MLPClassifier(NetClassifierBase):
    """The "supervised discriminator" as a scikit-learn classifier (defaults = the paper).

    Supervised: rows marked -1 (or -2) are dropped, so handing it a semi-supervised ``y`` trains
    it on the labeled part only, exactly what the runner would give it.

    Parameters: ``hidden`` (1000, 500, 250, 250, 250) ReLU, ``input_noise_std`` 0.3,
    ``hidden_noise_std`` 0.5 (after all hidden layers but the last; training only),
    ``loss`` 'mse' (paper: mean squared error against one-hot targets on the linear outputs) or
    'cross_entropy', Adam ``learning_rate`` 1e-3, ``beta1`` 0.9, ``beta2`` 0.999,
    ``adam_epsilon`` 1e-8 (Keras defaults), ``batch_size`` 20 (the last batch of an epoch may be
    smaller, as in Keras), ``epochs`` 100, ``random_state``, ``device`` ('auto'|'cpu'|'cuda'),
    ``precision`` ('float32'|'bfloat16'), ``verbose``.

    Attributes: ``classes_``, ``discriminator_``, ``device_``, ``n_iter_`` (epochs run),
    ``history_`` (per-epoch dicts: ``epoch``, ``loss``, ``train_accuracy`` over the epoch's
    batches with training noise, ``seconds``, ``test_accuracy`` when ``eval_set`` is given).
    ``predict_proba`` is the softmax of the outputs (with 'mse' they are regression scores, so
    these are a ranking more than calibrated probabilities).
    """

    _mrbench_semi_supervised = False

    def __init__(
        self,
        *,
        hidden: Sequence[int] = (1000, 500, 250, 250, 250),
        input_noise_std: float = 0.3,
        hidden_noise_std: float = 0.5,
        loss: str = "mse",
        learning_rate: float = 1e-3,
        beta1: float = 0.9,
        beta2: float = 0.999,
        adam_epsilon: float = 1e-8,
        batch_size: int = 20,
        epochs: int = 100,
        random_state=None,
        device: str = "auto",
        precision: str = "float32",
        verbose: bool = False,
    ):
        self.hidden = hidden
        self.input_noise_std = input_noise_std
        self.hidden_noise_std = hidden_noise_std
        self.loss = loss
        self.learning_rate = learning_rate
        self.beta1 = beta1
        self.beta2 = beta2
        self.adam_epsilon = adam_epsilon
        self.batch_size = batch_size
        self.epochs = epochs
        self.random_state = random_state
        self.device = device
        self.precision = precision
        self.verbose = verbose

    def fit(self, X, y, eval_set=None, epoch_callback=None):
        """Train on the labeled rows of (X, y); ``eval_set=(X, y)`` adds per-epoch test accuracy;
        ``epoch_callback(epoch, n_epochs, logs)`` is called after each epoch (progress display)."""
        self._check_params()
        X, _, labeled, y_enc = self._validate_fit_data(X, y)
        eval_data = self._encode_eval(eval_set)
        device = resolve_device(self.device)
        X_t = torch.as_tensor(X[labeled], device=device)
        rows = torch.arange(len(X_t), device=device)[None]
        evals = None
        if eval_data is not None:
            X_e = torch.as_tensor(eval_data[0], device=device)
            evals = (X_e, torch.arange(len(X_e), device=device)[None],
                     torch.as_tensor(eval_data[1], device=device)[None])
        self.history_ = self._train(device, X_t, rows, torch.as_tensor(y_enc, device=device)[None],
                                    evals, epoch_callback=epoch_callback)[0]
        self.feature_mean_ = self.feature_scale_ = None  # the caller standardises (see fit_folds)
        return self

    def fit_folds(self, X, train_rows, y_train, eval_rows=None, y_eval=None, *,
                  standardize=False) -> list[MLPClassifier]:
        """One model per fold as one batched model from one shared copy of X (issue 7).

        Same contract as ``mrbench.gan.GANClassifier.fit_folds``: equivalent to ``fit`` per fold
        on ``X[train_rows[f]], y_train[f]`` (identical for a single fold, in distribution
        otherwise); unlabeled rows are dropped; every fold needs the same number of labeled
        rows and the same classes; ``standardize`` uses each fold's own training rows.
        """
        f = self._fold_inputs(X, train_rows, y_train, eval_rows, y_eval, standardize)
        histories = f["stack"]._train(f["device"], f["X_t"], f["rows"]("lab"), f["rows"]("lab_y"),
                                      f["evals"], f["center"], f["inv_scale"])
        return self._per_fold_models(f["stack"], histories, ("discriminator_",), f["center"],
                                     f["inv_scale"])

    def _check_params(self) -> None:
        if self.loss not in _LOSSES:
            raise ValueError(f"loss must be one of {_LOSSES}; got {self.loss!r}.")
        if int(self.batch_size) < 1 or int(self.epochs) < 0:
            raise ValueError(
                f"batch_size must be >= 1 and epochs >= 0; got {self.batch_size!r}, {self.epochs!r}."
            )

    def _batch_loss(self, out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Per-model loss ``[M]`` of outputs ``[M, b, K]`` against labels ``[M, b]``."""
        if self.loss == "mse":
            target = F.one_hot(y, out.shape[-1]).to(out.dtype)
            return (out - target).square().mean(dim=(1, 2))
        return F.cross_entropy(out.transpose(1, 2), y, reduction="none").mean(-1)

    def _train(self, device, X_t, rows, y_t, evals, center=None, inv_scale=None,
               epoch_callback=None):
        """Keras-style epochs for M stacked models; one history per model.

        ``X_t [N, d]`` is shared; ``rows [M, n]`` are each model's labeled rows in it, ``y_t
        [M, n]`` their codes; ``center``/``inv_scale`` ``[M, 1, d]`` standardise per model.
        """
        init_seed, train_seed = self._seeds()
        rng = torch.Generator(device=device).manual_seed(train_seed)
        M, n = rows.shape
        d = X_t.shape[1]
        disc = Discriminator(
            d, len(self.classes_), n_models=M, hidden=self.hidden,
            input_noise_std=self.input_noise_std, hidden_noise_std=self.hidden_noise_std,
            generator=torch.Generator().manual_seed(init_seed),
        ).to(device)
        self.discriminator_, self.device_ = disc, device
        opt = torch.optim.Adam(
            disc.parameters(), lr=self.learning_rate, betas=(self.beta1, self.beta2),
            eps=self.adam_epsilon, fused=fused_adam_supported(device),
        )
        amp = autocast(device, self.precision)
        B = int(self.batch_size)
        n_batches = math.ceil(n / B)
        histories: list[list[dict]] = [[] for _ in range(M)]
        self.n_iter_ = 0
        disc.train()
        for epoch in range(1, int(self.epochs) + 1):
            t0 = time.perf_counter()
            order = epoch_positions(M, n, n, rng, device)
            loss_sum = torch.zeros(M, device=device)
            correct = torch.zeros(M, device=device)
            for b in range(n_batches):
                idx = order[:, b * B : (b + 1) * B]
                x = gather_rows(X_t, rows.gather(1, idx), center, inv_scale)
                yb = y_t.gather(1, idx)
                with amp:
                    out, _ = disc(x, rng)
                out = out.float()
                loss = self._batch_loss(out, yb)
                opt.zero_grad(set_to_none=True)
                loss.sum().backward()
                opt.step()
                with torch.no_grad():
                    loss_sum += loss.detach()
                    correct += (out.argmax(-1) == yb).sum(-1)
            self.n_iter_ = epoch
            self._end_epoch(epoch, histories, loss_sum / n_batches, correct / n, evals,
                            center, inv_scale, time.perf_counter() - t0)
            if epoch_callback is not None:
                epoch_callback(epoch, int(self.epochs), dict(histories[0][-1]))
        disc.eval()
        return histories

    def _end_epoch(self, epoch, histories, loss, train_acc, evals, center, inv_scale, seconds):
        """One host sync per epoch: record the history, stop on NaN/inf."""
        loss, train_acc = loss.cpu().numpy(), train_acc.cpu().numpy()
        test_acc = None
        if evals is not None:
            test_acc = eval_accuracy(self.discriminator_, evals, center, inv_scale,
                                     self.device_, self.precision)
        for m, hist in enumerate(histories):
            row = {"epoch": epoch, "loss": float(loss[m]), "train_accuracy": float(train_acc[m])}
            if test_acc is not None:
                row["test_accuracy"] = float(test_acc[m])
            row["seconds"] = seconds
            hist.append(row)
            if not math.isfinite(row["loss"]):
                raise TrainingDivergedError(epoch, f"{self.loss} loss", row["loss"], m)
        if self.verbose:
            r = histories[0][-1]
            extra = f" test_acc={r['test_accuracy']:.4f}" if "test_accuracy" in r else ""
            print(f"epoch {epoch}: loss={r['loss']:.4f} train_acc={r['train_accuracy']:.4f}"
                  f"{extra} ({seconds:.2f}s)", flush=True)
