"""The paired precision comparison: which points pair up, and what interval it reports."""
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks import compare_runs  # noqa: E402


def _run(params, folds, n_objects="72", steps=None):
    history = [SimpleNamespace(step=i, value=v) for i, v in zip(steps or range(len(folds)), folds)]
    return SimpleNamespace(info=SimpleNamespace(run_id=str(id(history))), history=history,
                           data=SimpleNamespace(params=params, tags={"data.n_objects": n_objects}))


class FakeClient:
    """The three MlflowClient calls compare_runs makes, over runs given per experiment."""

    def __init__(self, experiments):
        self.experiments = experiments
        self.by_id = {r.info.run_id: r for runs in experiments.values() for r in runs}

    def get_experiment_by_name(self, name):
        return SimpleNamespace(experiment_id=name) if name in self.experiments else None

    def search_runs(self, ids, query, max_results):
        return [r for i in ids for r in self.experiments[i]]

    def get_metric_history(self, run_id, key):
        return list(reversed(self.by_id[run_id].history))  # the order must come from the steps


def _params(precision, pct="1", protocol="loo", **how):
    return {"model.precision": precision, "modality": "force_temperature", "labeled_pct": pct, "seed": "0",
            "protocol": protocol, "protocol.name": protocol, "table": "3", **how}


def test_points_pair_across_experiments_whatever_ran_them_but_not_across_cells():
    f32 = [0.70, 0.80, 0.60, 0.90, 0.75, 0.65]
    client = FakeClient({
        "mrbench": [_run(_params("float32", threads="1", fold_jobs="auto", experiment_name="mrbench",
                                 **{"profile.model_params.mlp.epochs": "98"}), f32),
                    _run(_params("float32", pct="4"), f32)],  # no bfloat16 twin: left out
        "precision_check": [_run(_params("bfloat16", threads="1", fold_jobs="2", batch_folds="false",
                                         experiment_name="precision_check",
                                         **{"profile.model_params.mlp.epochs": "60"}),
                                 [v + 0.01 for v in f32]),
                            _run(_params("bfloat16", pct="16"), f32[:3])],  # other cell
    })
    values, pairs = compare_runs.collect(client, ["mrbench", "precision_check"], "model.precision")
    assert values == ["bfloat16", "float32"]
    assert len(pairs) == 1 and "labeled_pct=1" in pairs[0].cell
    np.testing.assert_allclose(pairs[0].a, [v + 0.01 for v in f32])  # in fold order
    assert pairs[0].ratio == pytest.approx(1 / 71)
    values, (pair,) = compare_runs.collect(client, ["mrbench", "precision_check"], "model.precision", "float32")
    assert values == ["float32", "bfloat16"] and np.allclose(pair.b - pair.a, 0.01)
    with pytest.raises(SystemExit, match="--baseline float16 is not a value"):
        compare_runs.collect(client, ["mrbench", "precision_check"], "model.precision", "float16")


def test_a_result_parameter_that_differs_keeps_points_apart():
    client = FakeClient({"x": [_run(_params("float32"), [0.5, 0.6]),
                               _run({**_params("bfloat16"), "model.epochs": "10"}, [0.5, 0.6])]})
    assert compare_runs.collect(client, ["x"], "model.precision")[1] == []


def test_points_pair_on_the_folds_both_ran():
    six = [0.80, 0.81, 0.82, 0.83, 0.84, 0.85]
    client = FakeClient({"x": [_run({**_params("float32"), "profile.max_folds.kfold6": "6"}, six),
                               _run({**_params("float32"), "profile.max_folds.kfold6": "3"}, [0.7, 0.8, 0.9],
                                    steps=[0, 2, 5])]})
    (pair,) = compare_runs.collect(client, ["x"], "profile.max_folds.kfold6")[1]
    np.testing.assert_allclose(pair.a, [0.7, 0.8, 0.9])  # "3" sorts before "6"
    np.testing.assert_allclose(pair.b, [0.80, 0.82, 0.85])


def test_the_corrected_interval_is_wider_and_the_verdict_reads_the_interval_asked_for():
    rng = np.random.default_rng(0)
    a = rng.uniform(0.6, 0.9, 48)
    pairs = [compare_runs.Pair("c", a, a + rng.normal(0.001, 0.01, 48), ratio=1 / 5)]
    d = 100 * (pairs[0].b - pairs[0].a)
    plain, corrected = compare_runs.interval(d, 0.0), compare_runs.interval(d, 1 / 5)
    assert corrected[0] < plain[0] < d.mean() < plain[1] < corrected[1]
    assert -1 <= plain[0] and plain[1] <= 1 and not (-1 <= corrected[0] and corrected[1] <= 1)
    assert compare_runs.report("p", ["bfloat16", "float32"], pairs, 1.0)[-1] == "within +-1 points (plain interval)"
    assert compare_runs.report("p", ["bfloat16", "float32"], pairs, 1.0, "corrected")[-1] == \
        "NOT within +-1 points (corrected interval)"
    shifted = [compare_runs.Pair("c", a, a + rng.normal(0.02, 0.01, 48), ratio=1 / 5)]
    assert compare_runs.report("p", ["bfloat16", "float32"], shifted, 1.0)[-1].startswith("NOT within")


def test_the_fold_ratio_follows_the_protocol():
    assert compare_runs.fold_ratio({"protocol.name": "kfold6"}, {}) == pytest.approx(1 / 5)
    assert compare_runs.fold_ratio({"protocol.name": "loo"}, {"data.n_objects": "36"}) == pytest.approx(1 / 35)
    with pytest.raises(SystemExit, match="unknown protocol"):
        compare_runs.fold_ratio({"protocol.name": "bootstrap"}, {})


def test_the_report_prints_each_folds_difference_and_their_spread():
    """The per-fold differences and their sd that the README quotes come from the report itself."""
    pairs = [compare_runs.Pair("cell a", np.array([0.80, 0.70]), np.array([0.81, 0.69]), 0.2),
             compare_runs.Pair("cell b", np.array([0.50, 0.60]), np.array([0.53, 0.60]), 0.2)]
    lines = compare_runs.report("p", ["x", "y"], pairs, 1.0)
    assert lines[0].endswith("y - x = +0.00 points over 2 folds (per fold +1.0, -1.0)")
    assert lines[1].endswith("(per fold +3.0, +0.0)")
    sd = np.std([1.0, -1.0, 3.0, 0.0], ddof=1)
    assert lines[2].endswith(f"; fold differences -1.0 to +3.0, sd {sd:.2f}")
