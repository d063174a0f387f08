"""Cross-validation protocols of the paper: which rows train, which test, which are labeled.

Folds come from scikit-learn's splitters so they are the ones any researcher would get:
stratified 6-fold (the paper's random folds) and leave-one-object-out (groups = objects).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.model_selection import LeaveOneGroupOut, StratifiedKFold

PROTOCOLS = ("kfold6", "loo")


@dataclass(frozen=True)
class Fold:
    """One train/test split with its labeled selection.

    `train` are indices of the rows handed to `fit` (labeled or not), `labeled` the subset of
    `train` whose labels the model may see, `test` the held-out rows; `test_group` names the
    held-out object under leave-one-object-out.
    """

    index: int
    train: np.ndarray
    test: np.ndarray
    labeled: np.ndarray
    test_group: str = ""
    fold_size: int = 0  # rows in the whole training fold (larger than `train` for table 6's pools)

    def fit_labels(self, y: np.ndarray) -> np.ndarray:
        """Labels for `X[train]`: the true class on labeled rows, -1 elsewhere."""
        out = np.full(len(self.train), -1, dtype=np.int64)
        out[np.isin(self.train, self.labeled)] = y[self.labeled]
        return out


class ProtocolError(ValueError):
    """A protocol setting that cannot be honoured on this data."""


def split(y: np.ndarray, groups: np.ndarray, protocol: str, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Train/test index pairs for `protocol` ('kfold6' or 'loo')."""
    X_dummy = np.zeros((len(y), 1))
    if protocol == "kfold6":
        counts = np.bincount(y)
        if counts[counts > 0].min() < 6:
            raise ProtocolError(
                f"stratified 6-fold needs at least 6 touches per material, the data has {counts.min()}; "
                "use more touches per object (data.touches_per_object)"
            )
        splitter = StratifiedKFold(n_splits=6, shuffle=True, random_state=seed)
        return list(splitter.split(X_dummy, y))
    if protocol == "loo":
        if len(np.unique(groups)) < 2:
            raise ProtocolError("leave-one-object-out needs at least two objects")
        return list(LeaveOneGroupOut().split(X_dummy, y, groups))
    raise ProtocolError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}")


def labeled_per_class(y: np.ndarray, labeled_pct: float) -> int:
    """How many labeled touches per material `labeled_pct` % means.

    The paper's rule is int(10 * p) per material: p % of the 1,000 touches a material has in a
    6-fold training set. We keep that reference (5/6 of a material's touches) on any data size,
    so the full data set reproduces the paper exactly and leave-one-object-out uses the same count.
    """
    per_class = np.bincount(y).max()
    return max(1, int(labeled_pct * per_class * 5 / 6 / 100 + 1e-9))


def choose_fold_subset(n_folds: int, max_folds: int | None) -> list[int]:
    """Indices of the folds to evaluate when a profile caps their number.

    Evenly spaced over the splitter's order, so under leave-one-object-out the kept folds span
    all materials (LeaveOneGroupOut orders groups by name, i.e. by material prefix).
    """
    if max_folds is None or max_folds >= n_folds:
        return list(range(n_folds))
    return sorted({int(round(i)) for i in np.linspace(0, n_folds - 1, max_folds)})


def make_folds(
    y: np.ndarray,
    groups: np.ndarray,
    protocol: str,
    labeled_pct: float,
    seed: int,
    unlabeled_per_class: int | None = None,
    max_folds: int | None = None,
    labeled_count: int | None = None,
    cap_pool: bool = False,
) -> list[Fold]:
    """The folds of one grid point, each with its labeled rows and (table 6) unlabeled pool.

    Within each training fold the rows are shuffled with `seed`; per material the first
    `labeled_count` are labeled. With `unlabeled_per_class = u` (table 6) the training rows
    handed to the model are only the first `labeled + u` per material, so the pool contains
    the labeled ones, as in the paper. `cap_pool` (the smoke profile's tiny folds) shrinks a
    pool larger than the training fold to the whole fold instead of refusing it, so every
    point of table 6's grid runs; the report then says those pools were capped.
    """
    y = np.asarray(y)
    groups = np.asarray(groups)
    n_lab = labeled_count if labeled_count is not None else labeled_per_class(y, labeled_pct)
    pairs = split(y, groups, protocol, seed)
    keep = choose_fold_subset(len(pairs), max_folds)
    folds = []
    for k in keep:
        train, test = pairs[k]
        rng = np.random.default_rng([seed, k])
        shuffled = rng.permutation(train)
        labeled, pool = [], []
        for c in np.unique(y):
            rows = shuffled[y[shuffled] == c]
            labeled.append(rows[:n_lab])
            if unlabeled_per_class is not None:
                need = n_lab + unlabeled_per_class
                if need > len(rows) and cap_pool:
                    need = len(rows)
                if need > len(rows):
                    raise ProtocolError(
                        f"the unlabeled pool asks for {n_lab} labeled + {unlabeled_per_class} unlabeled "
                        f"touches of material {c}, but its training fold has only {len(rows)}; "
                        "lower unlabeled_per_class, use more data or set profile.cap_unlabeled_pool"
                    )
                pool.append(rows[:need])
        labeled_idx = np.sort(np.concatenate(labeled))
        train_idx = np.sort(np.concatenate(pool)) if unlabeled_per_class is not None else np.sort(train)
        test_group = str(groups[test[0]]) if protocol == "loo" else ""
        folds.append(Fold(k, train_idx, np.sort(test), labeled_idx, test_group, fold_size=len(train)))
    return folds
