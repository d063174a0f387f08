"""Test-only estimators reached through `_target_` (tests/ is on sys.path under pytest)."""
import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

RECORD: dict[str, list] = {"fit": [], "predict": []}


class SpyClassifier(ClassifierMixin, BaseEstimator):
    """Predicts the majority class and remembers every row it was shown."""

    _mrbench_semi_supervised = True

    def __init__(self, random_state=None):
        self.random_state = random_state

    def fit(self, X, y):
        RECORD["fit"].append((np.asarray(X).copy(), np.asarray(y).copy()))
        lab = y[y != -1]
        self.classes_ = np.unique(lab)
        self.majority_ = np.bincount(lab).argmax()
        return self

    def predict(self, X):
        RECORD["predict"].append(np.asarray(X).copy())
        return np.full(len(X), self.majority_)


class ExplodingClassifier(ClassifierMixin, BaseEstimator):
    """Fails in fit, like a diverging GAN, to check failures are recorded and sweeps go on."""

    def __init__(self, when_labeled_pct_above=None):
        self.when_labeled_pct_above = when_labeled_pct_above

    def fit(self, X, y):
        raise FloatingPointError("loss became nan at epoch 3 (d_loss=nan)")

    def predict(self, X):  # pragma: no cover - never fitted
        raise RuntimeError("not fitted")


class SecondFoldFails(ClassifierMixin, BaseEstimator):
    """Fits its first fold, then fails on the next one (a fold run already recorded)."""

    FITS = [0]

    def __init__(self, random_state=None):
        self.random_state = random_state

    def fit(self, X, y):
        SecondFoldFails.FITS[0] += 1
        if SecondFoldFails.FITS[0] % 2 == 0:
            raise FloatingPointError("loss became nan in the second fold")
        self.classes_ = np.unique(y)
        return self

    def predict(self, X):
        return np.full(len(X), self.classes_[0])
