"""Completed folds of an unfinished grid point, published and restored into a fresh store, are kept
by the point's next run there; a file that is not sound keeps nothing."""
from __future__ import annotations

import json

import pytest

from mrbench import published, published_folds, runner
from mrbench.mlflow_store import KEPT_FROM_TAG, MlflowStore
from store_faults import after_store_call, fitted_folds
from stored_runs import fold_runs


def _ctrl_c():
    raise KeyboardInterrupt


def _quiet(_):
    pass


@pytest.fixture
def interrupted(store, make_cfg, monkeypatch, tmp_path):
    """A smoke SVM point stopped by Ctrl-C after its first of two folds, exported to a folder."""
    real = after_store_call(monkeypatch, "record_fold", _ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm")
    monkeypatch.setattr(MlflowStore, "record_fold", real)
    folder = tmp_path / "published"
    assert published.export("smoke", "simulated", folder, log=_quiet) == 0  # nothing finished
    (path,) = published_folds.folder_of(folder).glob("*.json")
    return folder, path


def test_a_fresh_store_keeps_the_published_folds_and_the_finished_point_replaces_them(
        interrupted, make_cfg, monkeypatch, tmp_path, fresh_store):
    folder, path = interrupted
    (kept,) = json.loads(path.read_text())["folds"]
    uri = fresh_store(tmp_path / "other", monkeypatch)
    s = published.restore(MlflowStore(), folder, log=_quiet)
    assert (s.restored, s.unfinished, s.invalid) == (0, 1, [])
    assert published.restore(MlflowStore(), folder, log=_quiet).unfinished == 0, "restored twice"
    calls = fitted_folds(monkeypatch)
    again = runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm")
    full = runner.run(make_cfg("model=svm", "fold_jobs=1", "force=true"), model_name="svm")
    assert len(calls[0]) == 1 and calls[0][0] != kept["fold_record"]["fold"], "the published fold was fitted again"
    assert again.accuracies == full.accuracies
    kids = {int(r.data.tags["fold"]): r for r in fold_runs(uri, again.run_id)}
    assert KEPT_FROM_TAG in kids[kept["fold_record"]["fold"]].data.tags
    published.export("smoke", "simulated", folder, log=_quiet)
    assert (folder / path.name).exists() and not path.exists(), "the finished point's file replaces its folds"


def test_the_folds_of_a_point_still_running_are_published(store, make_cfg, monkeypatch, tmp_path):
    folder = tmp_path / "published"
    counts = []

    def export_now():
        published.export("smoke", "simulated", folder, log=_quiet)
        counts.append([len(json.loads(p.read_text())["folds"]) for p in published_folds.folder_of(folder).glob("*")])

    real = after_store_call(monkeypatch, "record_fold", export_now)
    runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm")
    assert counts == [[1], [2]]
    monkeypatch.setattr(MlflowStore, "record_fold", real)
    published.export("smoke", "simulated", folder, log=_quiet)
    assert list(published_folds.folder_of(folder).glob("*.json")) == [] and len(list(folder.glob("*.json"))) == 1


@pytest.mark.parametrize("tamper, words", [
    (lambda o: "not json {", "not a readable JSON file"),
    (lambda o: {**o, "key": "0" * 24}, "equal the file name"),
    (lambda o: {**o, "folds": []}, "non-empty list"),
    (lambda o: {**o, "folds": [{**o["folds"][0], "fold_record": "x"}]}, "fold_record"),
    (lambda o: {**o, "tags": {**o["tags"], "mrbench.run_kind": "fold"}}, "run kind grid_point"),
])
def test_an_unreadable_file_is_named_with_its_fix_and_nothing_is_kept(interrupted, make_cfg, monkeypatch,
                                                                     tmp_path, fresh_store, tamper, words):
    folder, path = interrupted
    bad = tamper(json.loads(path.read_text()))
    path.write_text(bad if isinstance(bad, str) else json.dumps(bad))
    fresh_store(tmp_path / "other", monkeypatch)
    s = published.restore(MlflowStore(), folder, log=_quiet)
    assert s.unfinished == 0 and len(s.invalid) == 1
    assert str(path) in s.invalid[0] and words in s.invalid[0] and "Delete the file" in s.invalid[0]
    path.unlink()  # the fix the message gives
    assert published.restore(MlflowStore(), folder, log=_quiet).invalid == []


def test_a_fold_whose_record_was_altered_is_fitted_again(interrupted, make_cfg, monkeypatch, tmp_path, fresh_store):
    folder, path = interrupted
    obj = json.loads(path.read_text())
    rec = obj["folds"][0]["fold_record"]
    rec["accuracy"] = 1.0 if rec["accuracy"] < 1.0 else 0.0  # no longer what its predictions give
    path.write_text(json.dumps(obj))
    fresh_store(tmp_path / "other", monkeypatch)
    assert published.restore(MlflowStore(), folder, log=_quiet).unfinished == 1
    calls = fitted_folds(monkeypatch)
    runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm")
    assert len(calls) == 1 and len(calls[0]) == 2


def test_a_store_for_the_report_alone_takes_no_unfinished_folds(interrupted, monkeypatch, tmp_path, fresh_store):
    folder, _ = interrupted
    fresh_store(tmp_path / "other", monkeypatch)
    assert published.restore(MlflowStore(), folder, log=_quiet, folds=False).unfinished == 0
