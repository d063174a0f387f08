"""A rerun of an interrupted grid point keeps the folds it completed, and only sound ones."""
from __future__ import annotations

import io
import json

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from mrbench import fold_resume, runner
from mrbench.evaluation import FoldRecord
from mrbench.mlflow_store import KEPT_FROM_TAG, MlflowStore
from mrbench.protocols import Fold
from store_faults import after_store_call, fitted_folds
from stored_runs import fold_runs, grid_points


def _fold(index=0):
    return Fold(index, train=np.arange(6, 12), test=np.arange(6), labeled=np.arange(6, 12))


Y = np.array([0, 1, 2, 0, 1, 2] * 2)


def _record(preds=(0, 1, 2, 0, 1, 1), index=0):
    preds = np.asarray(preds)
    return FoldRecord(index, 1, "", float(np.mean(preds == Y[:6])), 1.5, 0.1, 6, 6, 6, np.arange(6), preds,
                      [{"epoch": 1.0, "loss": 0.5}])


def _through_json(rec):
    return json.loads(json.dumps(fold_resume.payload(rec)))


def test_a_fold_goes_through_its_file_unchanged():
    rec = _record()
    back = fold_resume.from_payload(_through_json(rec), _fold(), Y)
    assert back.accuracy == rec.accuracy == pytest.approx(5 / 6)
    assert np.array_equal(back.predictions, rec.predictions) and np.array_equal(back.test_rows, rec.test_rows)
    assert (back.fit_time, back.n_labeled, back.history) == (1.5, 6, rec.history)


@pytest.mark.parametrize("damage", [
    lambda d: d.update(accuracy=1.0),                       # a recorded accuracy its predictions do not give
    lambda d: d.update(test_rows=[0, 1, 2, 3, 4, 7]),       # another fold's rows
    lambda d: d.update(predictions=d["predictions"][:-1]),  # cut short
    lambda d: d.update(predictions=[True] * 6),             # not class numbers
    lambda d: d.update(fold=1),                             # another fold
    lambda d: d.update(format=99),                          # a file this version cannot read
    lambda d: d.update(fit_time=float("nan")),
    lambda d: d.update(history="rm -rf /"),
    lambda d: d.pop("n_test"),
])
def test_an_unsound_file_is_not_kept(damage):
    data = _through_json(_record())
    damage(data)
    assert fold_resume.from_payload(data, _fold(), Y) is None
    assert fold_resume.keep([("run", data)], [_fold()], Y) == {}


def test_the_newest_attempt_wins_and_junk_is_skipped():
    older, newer = _through_json(_record((0, 1, 2, 0, 0, 0))), _through_json(_record())
    kept = fold_resume.keep([("junk", "not a dict"), ("new", newer), ("old", older)], [_fold()], Y)
    assert kept[0].run_id == "new" and kept[0].record.accuracy == pytest.approx(5 / 6)


def test_a_fold_without_predictions_writes_no_file():
    assert fold_resume.payload(FoldRecord(0, 1, "", 0.5, 1.0, 0.0, 6, 6, 6)) is None


# -- end to end in one process: the SVM on smoke's folds -----------------------------------

def _ctrl_c():
    raise KeyboardInterrupt


def test_a_rerun_fits_only_the_folds_the_killed_attempt_left(store, make_cfg, monkeypatch):
    real = after_store_call(monkeypatch, "record_fold", _ctrl_c)  # the first fold is recorded, then Ctrl-C
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm", "fold_jobs=1", "force=true"), model_name="svm")
    monkeypatch.setattr(MlflowStore, "record_fold", real)
    killed = next(r for r in grid_points(store) if r.info.status == "KILLED")
    key = killed.data.tags["mrbench.key"]
    (done,) = MlflowStore().completed_folds([key, "no-such-key"])[key]  # what the estimates read
    (kid,) = fold_runs(store, killed.info.run_id)
    assert done.fold == int(kid.data.tags["fold"]) and done.cpu == killed.data.tags["machine.cpu"]
    assert done.seconds == pytest.approx(kid.data.metrics["fit_time"] + kid.data.metrics["predict_time"])
    calls = fitted_folds(monkeypatch)
    said = io.StringIO()
    again = runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm", progress_stream=said)
    assert "1 fold(s) of svm" in said.getvalue() and "from 1 fold(s) its unfinished earlier attempt(s) completed)" \
        in said.getvalue(), "a resumed point's plan is not timed by the fold it kept"
    first = runner.run(make_cfg("model=svm", "fold_jobs=1", "force=true"), model_name="svm")  # every fold fitted here
    (one, two), (fitted,) = calls[1], calls[0]
    assert fitted == two, "the fold the killed attempt had completed was fitted again"
    assert again.accuracies == first.accuracies and len(again.accuracies) == 2, "force=true keeps nothing"
    kids = {int(r.data.tags["fold"]): r for r in fold_runs(store, again.run_id)}
    assert kids[one].data.tags[KEPT_FROM_TAG] == killed.info.run_id and KEPT_FROM_TAG not in kids[two].data.tags


def test_a_tampered_fold_file_is_fitted_again(store, make_cfg, monkeypatch, tmp_path):
    real = after_store_call(monkeypatch, "record_fold", _ctrl_c)  # the first fold is recorded, then Ctrl-C
    with pytest.raises(KeyboardInterrupt):
        runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm")
    monkeypatch.setattr(MlflowStore, "record_fold", real)
    (killed,) = grid_points(store)
    (child,) = fold_runs(store, killed.info.run_id)
    c = MlflowClient(store)
    data = json.loads(open(c.download_artifacts(child.info.run_id, fold_resume.FILE, str(tmp_path))).read())
    data["accuracy"] = 1.0 if data["accuracy"] < 1.0 else 0.0
    c.log_dict(child.info.run_id, data, fold_resume.FILE)
    calls = fitted_folds(monkeypatch)
    runner.run(make_cfg("model=svm", "fold_jobs=1"), model_name="svm")
    assert len(calls) == 1 and len(calls[0]) == 2, "a fold whose file was altered was kept"

