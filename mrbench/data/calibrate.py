"""How hard is the simulated data? The paper's own yardstick, measured on it.

With every training touch labeled, an RBF SVC (C=1) on standardised features: stratified
6-fold (paper, table 2: 88.8 % on force+temperature) and leave-one-object-out (table 4:
72.6 %), plus single modalities on 6-fold (the paper's fully labeled single-modality
numbers are 80-88 %). Leave-one-object-out takes ~1 min per held-out object, so by default
it holds out a seeded sample of `loo_per_material` objects per material (12 of the 72 folds);
`loo_per_material=12` runs all 72. As in the authors' code, the labeled set of a
leave-one-object-out split is int(10 * 100) = 1,000 touches per material of the shuffled
training objects.
"""
from __future__ import annotations

import time

import numpy as np
from sklearn.model_selection import StratifiedKFold
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from threadpoolctl import threadpool_limits

from mrbench.features import cached_features

LABELED_PER_MATERIAL = 1000  # int(10 * 100 %)


def svm_accuracy(X_train, y_train, X_test, y_test, seed: int, cap: int | None = None) -> float:
    """The authors' mr_svm: scale on the training part, keep `cap` labeled per material of
    the shuffled training part, fit SVC(rbf, C=1), score the test part."""
    rng = np.random.default_rng(seed)
    scaler = StandardScaler().fit(X_train)
    Xtr, Xte = scaler.transform(X_train), scaler.transform(X_test)
    order = rng.permutation(len(y_train))
    keep = np.concatenate([order[y_train[order] == m][:cap] for m in np.unique(y_train)])
    svm = SVC(kernel="rbf", C=1.0, cache_size=1000).fit(Xtr[keep], y_train[keep])
    return float(np.mean(svm.predict(Xte) == y_test))


def kfold6(windows, modality: str, seed: int = 0, cache_dir=None, folds=None) -> list[float]:
    X = cached_features(windows, modality, cache_dir)
    skf = StratifiedKFold(n_splits=6, shuffle=True, random_state=seed)
    accs = []
    for i, (tr, te) in enumerate(skf.split(X, windows.y)):
        if folds is None or i in folds:
            accs.append(svm_accuracy(X[tr], windows.y[tr], X[te], windows.y[te], seed + i))
    return accs


def held_out_objects(windows, per_material: int, seed: int = 0) -> list[str]:
    """A seeded sample of `per_material` objects of each material (all when >= their count)."""
    rng = np.random.default_rng(seed)
    chosen = []
    for m in np.unique(windows.y):
        objs = list(dict.fromkeys(windows.groups[windows.y == m]))
        k = min(per_material, len(objs))
        chosen += [objs[i] for i in sorted(rng.choice(len(objs), k, replace=False))]
    return chosen


def leave_one_object_out(windows, modality: str, per_material: int = 2, seed: int = 0,
                         cache_dir=None) -> dict[str, float]:
    """Accuracy per held-out object (LeaveOneGroupOut restricted to the sampled objects)."""
    X = cached_features(windows, modality, cache_dir)
    out = {}
    for i, obj in enumerate(held_out_objects(windows, per_material, seed)):
        te = windows.groups == obj
        out[obj] = svm_accuracy(X[~te], windows.y[~te], X[te], windows.y[te], seed + i,
                                cap=LABELED_PER_MATERIAL)
    return out


def calibrate(windows, *, modalities=("force_temperature", "force", "temperature",
                                      "contact_mic"),
              loo_modalities=("force_temperature",), loo_per_material: int = 2,
              seed: int = 0, cache_dir=None, folds=None, log=print) -> list[dict]:
    """Rows of {protocol, modality, accuracy, n_folds, seconds} (accuracy in %)."""
    rows = []
    with threadpool_limits(1):
        for m in modalities:
            t = time.time()
            accs = kfold6(windows, m, seed, cache_dir, folds)
            rows.append(dict(protocol="kfold6", modality=m, accuracy=100 * np.mean(accs),
                             n_folds=len(accs), seconds=time.time() - t))
            log(_fmt(rows[-1]))
        for m in loo_modalities if loo_per_material > 0 else ():
            t = time.time()
            per = leave_one_object_out(windows, m, loo_per_material, seed, cache_dir)
            rows.append(dict(protocol="loo", modality=m, accuracy=100 * np.mean(list(per.values())),
                             n_folds=len(per), seconds=time.time() - t,
                             per_object={k: round(100 * v, 1) for k, v in per.items()}))
            log(_fmt(rows[-1]))
    return rows


def _fmt(r: dict) -> str:
    s = (f"{r['protocol']:7s} {r['modality']:30s} {r['accuracy']:5.1f} %  "
         f"({r['n_folds']} folds, {r['seconds']:.0f} s)")
    if "per_object" in r:
        s += "\n    " + ", ".join(f"{k} {v:.0f}" for k, v in r["per_object"].items())
    return s
