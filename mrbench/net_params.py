"""The hyper-parameters the GAN and the MLP share, declared once: their scikit-learn
constraints (``SHARED_CONSTRAINTS``), the two constraint types scikit-learn lacks (layer widths,
device names) and their numpydoc entries (``with_shared_docs``)."""

from __future__ import annotations

import inspect
import re
from collections.abc import Sequence
from numbers import Integral, Real

import numpy as np
from sklearn.utils._param_validation import Interval, Options, StrOptions

__all__ = [
    "LayerWidths",
    "DeviceName",
    "SHARED_CONSTRAINTS",
    "SHARED_PARAMETER_DOCS",
    "SHARED_ATTRIBUTE_DOCS",
    "with_shared_docs",
]


class LayerWidths(Options):
    """Constraint: a sequence (list, tuple, Hydra's ListConfig, 1-d array) of at least
    ``min_layers`` positive ints, the layer widths.

    scikit-learn has no constraint for a sequence of sizes; an ``Options`` subclass is one its
    validator accepts as it is (``generate_invalid_param_val`` has no value for it, so
    ``check_param_validation`` tests it with a wrong type only).
    """

    def __init__(self, min_layers: int = 1):
        super().__init__(tuple, set())
        self.min_layers = min_layers

    def is_satisfied_by(self, val) -> bool:
        ordered = isinstance(val, Sequence) or (isinstance(val, np.ndarray) and val.ndim == 1)
        if not ordered or isinstance(val, str | bytes):
            return False
        return len(val) >= self.min_layers and all(
            isinstance(w, Integral) and not isinstance(w, bool) and w >= 1 for w in val)

    def __str__(self) -> str:
        return f"a sequence of at least {self.min_layers} positive ints"


class DeviceName(StrOptions):
    """Constraint: 'auto' (CUDA when present), 'cpu', 'cuda' or 'cuda:N'."""

    def __init__(self):
        super().__init__({"auto", "cpu", "cuda"})

    def is_satisfied_by(self, val) -> bool:
        return super().is_satisfied_by(val) or (
            isinstance(val, str) and re.fullmatch(r"cuda:\d+", val) is not None)

    def __str__(self) -> str:
        return "a str among {'auto', 'cpu', 'cuda', 'cuda:N'}"


SHARED_CONSTRAINTS: dict = {
    "input_noise_std": [Interval(Real, 0, None, closed="left")],
    "hidden_noise_std": [Interval(Real, 0, None, closed="left")],
    "learning_rate": [Interval(Real, 0, None, closed="neither")],
    "beta1": [Interval(Real, 0, 1, closed="left")],
    "beta2": [Interval(Real, 0, 1, closed="left")],
    "adam_epsilon": [Interval(Real, 0, None, closed="left")],
    "batch_size": [Interval(Integral, 1, None, closed="left")],
    "epochs": [Interval(Integral, 0, None, closed="left")],
    "random_state": ["random_state"],
    "device": [DeviceName()],
    "precision": [StrOptions({"float32", "bfloat16"})],
    "verbose": ["verbose"],
}
"""Constraints of the parameters both networks have (Adam, noise, schedule, placement)."""


SHARED_PARAMETER_DOCS: dict[str, tuple[str, str]] = {
    "input_noise_std": ("float >= 0", "Std of the Gaussian noise added to the input while training."),
    "hidden_noise_std": ("float >= 0", "Std of the noise after every hidden layer but the last, "
                                       "while training."),
    "learning_rate": ("float > 0", "Adam's step size."),
    "beta1": ("float in [0, 1)", "Adam's first-moment decay."),
    "beta2": ("float in [0, 1)", "Adam's second-moment decay."),
    "adam_epsilon": ("float >= 0", "Adam's epsilon."),
    "epochs": ("int >= 0", "Training epochs."),
    "random_state": ("int, RandomState instance or None",
                     "Seeds weight init and training noise; the same value and data give the "
                     "same model on CPU."),
    "device": ("{'auto', 'cpu', 'cuda', 'cuda:N'}", "Where to train; 'auto' is CUDA when present."),
    "verbose": ("int or bool", "Print one line per epoch."),
}
"""numpydoc entries of the parameters both networks document alike (defaults: each signature's)."""

SHARED_ATTRIBUTE_DOCS: dict[str, tuple[str, str]] = {
    "classes_": ("ndarray of shape (n_classes,)", "Sorted labels seen in ``fit`` (-1 excluded)."),
    "n_features_in_": ("int", "Number of features seen in ``fit``."),
    "device_": ("torch.device", "Where the networks live."),
    "n_iter_": ("int", "Epochs run."),
}


def _numpydoc_entries(entries: dict, defaults: dict | None = None) -> str:
    lines = []
    for name, (kind, text) in entries.items():
        default = "" if defaults is None else f", default={defaults[name]!r}"
        lines += [f"    {name} : {kind}{default}", f"        {text}"]
    return "\n".join(lines) + "\n"


def with_shared_docs(cls):
    """Class decorator: fill the docstring's ``{shared_parameters}`` and ``{shared_attributes}``
    lines from the tables above, defaults read from ``cls.__init__``, so the text both networks
    share is written once."""
    defaults = {name: p.default for name, p in inspect.signature(cls.__init__).parameters.items()}
    cls.__doc__ = (cls.__doc__
                   .replace("    {shared_parameters}\n",
                            _numpydoc_entries(SHARED_PARAMETER_DOCS, defaults))
                   .replace("    {shared_attributes}\n", _numpydoc_entries(SHARED_ATTRIBUTE_DOCS)))
    return cls
