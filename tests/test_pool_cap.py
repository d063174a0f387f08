"""Smoke's table 6: pools larger than the tiny training fold are capped, not refused."""
from __future__ import annotations

import numpy as np

from mrbench.protocols import make_folds


def _design(objects: int = 2, touches: int = 6):
    y = np.repeat(np.arange(6), objects * touches)
    g = np.array([f"m{c}_{i // touches}" for c in range(6) for i in range(objects * touches)])
    return y, g


def test_capped_pool_is_the_whole_training_fold():
    y, g = _design()
    for u in (40, 960):
        f = make_folds(y, g, "kfold6", 4, seed=0, unlabeled_per_class=u, max_folds=1, cap_pool=True)[0]
        assert len(f.train) == f.fold_size  # every training row, none refused
        assert np.all(np.bincount(y[f.train]) == 10)


def test_smoke_profile_caps_and_others_do_not(make_cfg):
    assert make_cfg().profile.cap_unlabeled_pool is True
    assert make_cfg(profile="quick").profile.cap_unlabeled_pool is False
    assert make_cfg(profile="paper").profile.cap_unlabeled_pool is False
