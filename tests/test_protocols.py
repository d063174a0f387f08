"""Folds: scikit-learn's splitters, the paper's labeled counts, table 6's pools, seeding."""
import numpy as np
import pytest

from mrbench.protocols import ProtocolError, labeled_per_class, make_folds


def _design(n_obj=12, n_touch=100):
    y = np.repeat(np.arange(6), n_obj * n_touch)
    groups = np.array([f"m{m}_o{o}" for m in range(6) for o in range(n_obj) for _ in range(n_touch)])
    return y, groups


def test_paper_labeled_counts_at_full_size():
    y, _ = _design()
    assert [labeled_per_class(y, p) for p in (1, 2, 4, 8, 16, 50, 100)] == [10, 20, 40, 80, 160, 500, 1000]


def test_kfold_is_stratified_6fold_with_200_per_material_in_test():
    y, g = _design()
    folds = make_folds(y, g, "kfold6", 4, seed=0)
    assert len(folds) == 6
    for f in folds:
        assert len(f.test) == 1200 and len(f.train) == 6000
        assert np.all(np.bincount(y[f.test]) == 200)
        assert not np.intersect1d(f.train, f.test).size
        assert np.all(np.bincount(y[f.labeled]) == 40)
        assert np.isin(f.labeled, f.train).all()
    assert np.array_equal(np.sort(np.concatenate([f.test for f in folds])), np.arange(len(y)))


def test_loo_holds_out_one_object_per_fold():
    y, g = _design()
    folds = make_folds(y, g, "loo", 1, seed=0)
    assert len(folds) == 72
    for f in folds:
        assert len(np.unique(g[f.test])) == 1 and f.test_group == g[f.test[0]]
        assert f.test_group not in set(g[f.train])
        assert len(f.train) == 7100
        assert np.all(np.bincount(y[f.labeled]) == 10)


def test_same_seed_same_folds_other_seed_other_labeled():
    y, g = _design(4, 30)
    a = make_folds(y, g, "kfold6", 8, seed=3)
    b = make_folds(y, g, "kfold6", 8, seed=3)
    c = make_folds(y, g, "kfold6", 8, seed=4)
    assert all(np.array_equal(x.test, z.test) and np.array_equal(x.labeled, z.labeled) for x, z in zip(a, b))
    assert not all(np.array_equal(x.labeled, z.labeled) for x, z in zip(a, c))


def test_table6_pool_contains_the_labeled_and_u_more_per_material():
    y, g = _design()
    for u in (0, 40, 960):
        folds = make_folds(y, g, "kfold6", 4, seed=0, unlabeled_per_class=u, max_folds=1)
        f = folds[0]
        assert np.all(np.bincount(y[f.train]) == 40 + u)
        assert np.isin(f.labeled, f.train).all()
        labels = f.fit_labels(y)
        assert (labels != -1).sum() == 240


def test_table6_pool_larger_than_fold_is_a_clear_error():
    y, g = _design(2, 10)
    with pytest.raises(ProtocolError, match="unlabeled_per_class"):
        make_folds(y, g, "kfold6", 50, seed=0, unlabeled_per_class=960)


def test_max_folds_spreads_loo_over_materials():
    y, g = _design()
    folds = make_folds(y, g, "loo", 4, seed=0, max_folds=6)
    assert len(folds) == 6
    assert len({f.test_group[:2] for f in folds}) == 6


def test_fit_labels_mark_unlabeled_rows():
    y, g = _design(2, 12)
    f = make_folds(y, g, "kfold6", 10, seed=0)[0]
    labels = f.fit_labels(y)
    assert set(np.unique(labels)) <= set(range(6)) | {-1}
    assert np.array_equal(labels[labels != -1], y[f.train][labels != -1])
