"""The paper's supervised baseline: the GAN's discriminator trained on the labeled rows alone.

Same network and noise as the GAN (``mrbench.nets.Discriminator``, one definition for both);
the original fitted it with Keras' ``model.compile(loss='mse', optimizer='adam')`` against
one-hot targets on the linear outputs, batch 20, 100 epochs, reshuffled every epoch. This file
holds its losses and its step (``_MLPStep``); the loop is ``mrbench.training.train_stacked``.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from sklearn.utils._param_validation import StrOptions

from mrbench.net_estimator import NetClassifierBase
from mrbench.net_params import SHARED_CONSTRAINTS, LayerWidths, with_shared_docs
from mrbench.nets import Discriminator, autocast
from mrbench.training import StackedRows, TrainingStep, adam, epoch_positions

__all__ = ["MLPClassifier", "one_hot_mse", "cross_entropy"]


def one_hot_mse(out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Keras' 'mse' on a classifier: mean squared error of the outputs ``[M, b, K]`` against
    one-hot targets of ``y [M, b]``, per model ``[M]``."""
    target = F.one_hot(y, out.shape[-1]).to(out.dtype)
    return (out - target).square().mean(dim=(1, 2))


def cross_entropy(out: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Softmax cross-entropy of the outputs ``[M, b, K]`` against ``y [M, b]``, per model ``[M]``."""
    return F.cross_entropy(out.transpose(1, 2), y, reduction="none").mean(-1)


_LOSSES = {"mse": one_hot_mse, "cross_entropy": cross_entropy}


@with_shared_docs
class MLPClassifier(NetClassifierBase):
    """The "supervised discriminator" as a scikit-learn classifier (defaults = the paper's values).

    Supervised: rows labeled -1 are dropped, so handing it a semi-supervised ``y`` trains it on
    the labeled part only, exactly what the runner would give it.

    Parameters
    ----------
    hidden : list or tuple of int, default=(1000, 500, 250, 250, 250)
        Hidden widths, ReLU: the GAN's discriminator (paper: 1000, 500, 250, 250, 250, with
        its noise, input 0.3, hidden 0.5).
    loss : {'mse', 'cross_entropy'}, default='mse'
        'mse' (paper: Keras' mean squared error against one-hot targets on the linear
        outputs) or softmax cross-entropy.
    batch_size : int >= 1, default=20
        Rows per batch; an epoch's last batch may be smaller, as in Keras (paper: 20).
    precision : {'float32', 'bfloat16'}, default='float32'
        'bfloat16' autocasts the forward pass; the loss stays float32.
    {shared_parameters}

    Attributes
    ----------
    {shared_attributes}
    discriminator_ : mrbench.nets.Discriminator
        The trained network (one model on the model axis).
    history_ : list of dict
        Per epoch: ``epoch``, ``loss``, ``train_accuracy`` (over the epoch's batches, with
        training noise), ``seconds``, and ``test_accuracy`` with ``eval_set``.

    Notes
    -----
    The paper fits it with Keras' default Adam (learning rate 1e-3, beta1 0.9, beta2 0.999,
    epsilon 1e-8) for 100 epochs, with the GAN's noise (0.3, 0.5): the defaults.
    ``predict_proba`` is the softmax of the outputs; with 'mse' they are regression scores,
    so these are a ranking more than calibrated probabilities.

    Examples
    --------
    >>> from sklearn.datasets import make_blobs
    >>> from baselines.mlp import MLPClassifier
    >>> X, y = make_blobs(n_samples=60, n_features=4, centers=3, random_state=0)
    >>> mlp = MLPClassifier(hidden=(8, 8), epochs=1, random_state=0, device="cpu").fit(X, y)
    >>> mlp.classes_, mlp.predict(X[:4]).shape, sorted(mlp.history_[0])
    (array([0, 1, 2]), (4,), ['epoch', 'loss', 'seconds', 'train_accuracy'])
    """

    _parameter_constraints: dict = {
        **SHARED_CONSTRAINTS,
        "hidden": [LayerWidths(min_layers=1)],
        "loss": [StrOptions(set(_LOSSES))],
    }

    def __init__(self, *, hidden=(1000, 500, 250, 250, 250), loss="mse", batch_size=20,
                 precision="float32", input_noise_std=0.3, hidden_noise_std=0.5,
                 learning_rate=1e-3, beta1=0.9, beta2=0.999, adam_epsilon=1e-8, epochs=100,
                 random_state=None, device="auto", verbose=False):
        self._store_init_arguments(locals())

    def _make_step(self, data, n_classes, init_gen, rng, device) -> _MLPStep:
        return _MLPStep(self, data, n_classes, init_gen, rng, device)


class _MLPStep(TrainingStep):
    """Keras-style epochs for M stacked networks: each epoch one fresh order of the labeled
    rows, cut into batches; one Adam step per batch."""

    loss_names = ("loss",)

    def __init__(self, mlp: MLPClassifier, data: StackedRows, n_classes: int,
                 init_gen: torch.Generator, rng: torch.Generator, device: torch.device):
        self.data, self.rng, self.device = data, rng, device
        self.disc = Discriminator(
            data.X.shape[1], n_classes, n_models=data.n_models, hidden=mlp.hidden,
            input_noise_std=mlp.input_noise_std, hidden_noise_std=mlp.hidden_noise_std,
            generator=init_gen,
        ).to(device)
        self.classifier = self.disc
        self.opt = adam(self.disc.parameters(), mlp, device)
        self.amp = autocast(device, mlp.precision)
        self.loss = _LOSSES[mlp.loss]
        self.batch = int(mlp.batch_size)
        self.n_rows = data.labeled.shape[1]

    def fitted_attributes(self) -> dict:
        return {"discriminator_": self.disc}

    def plan_epoch(self) -> tuple[int, int]:
        self.order = epoch_positions(self.data.n_models, self.n_rows, self.n_rows, self.rng,
                                     self.device)
        return math.ceil(self.n_rows / self.batch), self.n_rows

    def step(self, t: int) -> tuple[torch.Tensor, torch.Tensor]:
        idx = self.order[:, t * self.batch : (t + 1) * self.batch]
        x = self.data.take(self.data.labeled.gather(1, idx))
        y = self.data.codes.gather(1, idx)
        with self.amp:
            out, _ = self.disc(x, self.rng)
        out = out.float()
        loss = self.loss(out, y)
        self.opt.zero_grad(set_to_none=True)
        loss.sum().backward()
        self.opt.step()
        with torch.no_grad():
            return loss.detach()[None], (out.argmax(-1) == y).sum(-1)
