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
       instance); any third-party estimator can opt in or out this way without tags.
    3. scikit-learn's tags: ``classifier_tags.semi_supervised`` where the estimator's tags carry
       it (``mrbench.net_estimator.SemiSupervisedClassifierTags``: True for
       ``mrbench.gan.GANClassifier``, False for ``baselines.mlp.MLPClassifier``).
    4. Otherwise, an estimator whose class is defined in scikit-learn's ``sklearn.semi_supervised``
       package (``LabelSpreading``, ``LabelPropagation``, ``SelfTrainingClassifier``): that package
       is scikit-learn's own statement that the class reads -1 as "unlabeled", and scikit-learn
       has no estimator tag for it.
    5. Anything else is supervised: a supervised classifier given -1 rows would silently learn
       a seventh class "-1", so the safe default is to hand it the labeled rows only.
    """
    steps = getattr(estimator, "steps", None)
    if isinstance(steps, list) and steps:
        return is_semi_supervised(steps[-1][1])
    declared = getattr(estimator, "_mrbench_semi_supervised", None)
    if declared is not None:
        return bool(declared)
    tagged = _semi_supervised_tag(estimator)
    if tagged is not None:
        return tagged
    cls = estimator if inspect.isclass(estimator) else type(estimator)
    return any(
        (k.__module__ or "").startswith("sklearn.semi_supervised") for k in inspect.getmro(cls)
    )


def _semi_supervised_tag(estimator) -> bool | None:
    """``classifier_tags.semi_supervised`` from an estimator's scikit-learn tags; None where
    there is no such tag (tags need an instance, so a class says nothing here)."""
    if inspect.isclass(estimator) or not hasattr(estimator, "__sklearn_tags__"):
        return None
    from sklearn.utils import get_tags

    flag = getattr(get_tags(estimator).classifier_tags, "semi_supervised", None)
    return None if flag is None else bool(flag)
