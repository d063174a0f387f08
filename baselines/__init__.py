"""Comparison models for mrbench: each one a scikit-learn estimator."""

from __future__ import annotations

import inspect

__all__ = ["is_semi_supervised"]


def is_semi_supervised(estimator) -> bool:
    """Whether ``estimator`` learns from rows labeled -1 (True) or must get labeled rows only.

    Decided from the estimator itself, never from a list of names, in this order:

    1. A pipeline (anything with ``steps``, e.g. ``sklearn.pipeline.Pipeline``) is what its final
       step is: the earlier steps only transform X.
    2. An explicit declaration wins: a ``_mrbench_semi_supervised`` attribute (class or
       instance), True for ``mrbench.gan.GANClassifier``, False for ``baselines.mlp.MLPClassifier``.
       Any third-party estimator can opt in or out the same way.
    3. Otherwise, an estimator whose class is defined in scikit-learn's ``sklearn.semi_supervised``
       package (``LabelSpreading``, ``LabelPropagation``, ``SelfTrainingClassifier``): that package
       is scikit-learn's own statement that the class reads -1 as "unlabeled", and scikit-learn
       has no estimator tag for it.
    4. Anything else is supervised: a supervised classifier given -1 rows would silently learn
       a seventh class "-1", so the safe default is to hand it the labeled rows only.
    """
    steps = getattr(estimator, "steps", None)
    if isinstance(steps, list) and steps:
        return is_semi_supervised(steps[-1][1])
    declared = getattr(estimator, "_mrbench_semi_supervised", None)
    if declared is not None:
        return bool(declared)
    cls = estimator if inspect.isclass(estimator) else type(estimator)
    return any(
        (k.__module__ or "").startswith("sklearn.semi_supervised") for k in inspect.getmro(cls)
    )
