"""Published results: export a store's finished grid points, restore them into a fresh store,
and refuse files that are not plain, current results."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pandas as pd
import pytest
from mlflow.entities import ViewType
from mlflow.tracking import MlflowClient

from stored_runs import grid_points
from mrbench import published, runner
from mrbench.mlflow_store import MlflowStore
from mrbench.report import compile_report

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def points(store, make_cfg):
    """Two finished smoke grid points (an SVM; an MLP with epoch curves) in the test's store."""
    cfgs = [make_cfg("model=svm", "table=2"), make_cfg("model=mlp", "table=2", "profile.model_params.mlp.epochs=2")]
    results = [runner.run(c, model_name=m) for c, m in zip(cfgs, ("svm", "mlp"))]
    return cfgs, results


@pytest.fixture(scope="module")
def exported(tmp_path_factory, fresh_store):
    """One exported smoke grid point (an SVM), made once for the tests that only read the file."""
    from hydra import compose, initialize_config_dir

    from mrbench.config import register

    tmp = tmp_path_factory.mktemp("exported")
    with pytest.MonkeyPatch.context() as mp:
        fresh_store(tmp / "source", mp)
        register()
        with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
            cfg = compose("config", overrides=["profile=smoke", f"cache_dir={tmp}/cache", "model=svm", "table=2"])
        runner.run(cfg, model_name="svm")
        published.export("smoke", "simulated", tmp / "published", log=lambda s: None)
    (path,) = (tmp / "published").glob("*.json")
    return path


def _export(folder):
    assert published.export("smoke", "simulated", folder, log=lambda s: None) == 2
    return sorted(folder.glob("*.json"))


def test_exported_points_restore_into_a_fresh_store_and_are_not_rerun(points, store, tmp_path, monkeypatch,
                                                                         fresh_store):
    cfgs, first = points
    first_uri = store
    folder = tmp_path / "published"
    files = _export(folder)
    assert {f.stem for f in files} == {r.key for r in first}
    entry = json.loads(files[0].read_text())
    assert set(entry["artifacts"]) == {"config.yaml", "folds.csv", "confusion.csv"}

    uri = fresh_store(tmp_path / "other", monkeypatch)
    s = published.restore(MlflowStore(), folder, log=lambda s: None)
    assert (s.restored, s.present, s.stale, s.invalid) == (2, 0, [], [])
    for cfg, before, model in zip(cfgs, first, ("svm", "mlp")):
        again = runner.run(cfg, model_name=model)
        assert again.skipped and again.accuracies == before.accuracies and again.run_id != before.run_id
    c = MlflowClient(uri)
    exp = c.get_experiment_by_name("mrbench")
    parents = grid_points(uri, view=ViewType.ALL)
    assert len(parents) == 2 and all(p.info.status == "FINISHED" for p in parents)
    for p in parents:
        assert p.data.tags[published.RESTORED_TAG] == f"published/{p.data.tags['mrbench.key']}.json"
        assert p.data.tags[published.MEASURED_TAG].startswith("20")
        assert {a.path for a in c.list_artifacts(p.info.run_id)} == {"config.yaml", "folds.csv", "confusion.csv"}
        kids = c.search_runs([exp.experiment_id], f"tags.`mlflow.parentRunId` = '{p.info.run_id}'")
        assert len(kids) == 2 and all(k.info.status == "FINISHED" for k in kids)
        if p.data.tags["model"] == "mlp":  # the epoch curves came along
            curves = [m for m in kids[0].data.metrics if m.startswith("curve.")]
            assert curves and len(c.get_metric_history(kids[0].info.run_id, curves[0])) == 2
    # the report reads restored runs as it reads measured ones
    report = compile_report(out=tmp_path / "r2", log_to_mlflow=False, make_figures=False)
    assert any("2 of the 2 runs shown were restored from published results (published, measured 20" in n
               for n in report.notes), report.notes
    restored = pd.read_csv(report.results)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", first_uri)
    measured = pd.read_csv(compile_report(out=tmp_path / "r1", log_to_mlflow=False, make_figures=False).results)
    cols = ["model", "modality", "value", "n", "mean", "std"]
    key = ["model", "modality", "value"]
    pd.testing.assert_frame_equal(restored[cols].sort_values(key).reset_index(drop=True),
                                  measured[cols].sort_values(key).reset_index(drop=True))
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    # a second restore finds everything there; exporting the restored store leaves the files alone
    assert published.restore(MlflowStore(), folder, log=lambda s: None).present == 2
    before = {f: f.read_text() for f in files}
    published.export("smoke", "simulated", folder, log=lambda s: None)
    assert {f: f.read_text() for f in files} == before


def test_a_restore_without_curves_or_fold_runs_leaves_out_only_those_and_the_report_is_unchanged(
        points, tmp_path, monkeypatch, fresh_store):
    """The README's check restores the lightest way (`benchmarks.readme_results`): the report must not see it."""
    folder = tmp_path / "published"
    _export(folder)
    tables = {}
    for curves, folds in ((True, True), (False, True), (False, False)):
        uri = fresh_store(tmp_path / f"curves_{curves}_{folds}", monkeypatch)
        assert published.restore(MlflowStore(), folder, log=lambda s: None, curves=curves,
                                 folds=folds).restored == 2
        c = MlflowClient(uri)
        exp = c.get_experiment_by_name("mrbench")
        (mlp,) = [p for p in grid_points(uri) if p.data.tags["model"] == "mlp"]
        kids = c.search_runs([exp.experiment_id], f"tags.`mlflow.parentRunId` = '{mlp.info.run_id}'")
        assert len(kids) == (int(mlp.data.params["n_folds"]) if folds else 0)
        if folds:
            names = set().union(*(k.data.metrics for k in kids))
            assert any(n.startswith("curve.") for n in names) == curves
            assert {"accuracy", "fit_time", "n_test"} <= names
        assert len(c.get_metric_history(mlp.info.run_id, "fold_accuracy")) == int(mlp.data.params["n_folds"])
        tables[curves, folds] = pd.read_csv(compile_report(out=tmp_path / f"r_{curves}_{folds}", log_to_mlflow=False,
                                                           make_figures=False).results).drop(columns="run_id")
    pd.testing.assert_frame_equal(tables[True, True], tables[False, True])  # every column but the runs' own ids
    pd.testing.assert_frame_equal(tables[True, True], tables[False, False])


def test_mlflow_and_process_tags_are_never_taken_from_a_file(points, tmp_path, monkeypatch, fresh_store):
    folder = tmp_path / "published"
    path = _export(folder)[0]
    entry = json.loads(path.read_text())
    entry["tags"].update({"mlflow.parentRunId": "0" * 32, "mrbench.pid": "1", "mlflow.user": "mallory"})
    path.write_text(json.dumps(entry))
    uri = fresh_store(tmp_path / "other", monkeypatch)
    assert published.restore(MlflowStore(), folder, log=lambda s: None).restored == 2
    c = MlflowClient(uri)
    run = c.search_runs([c.get_experiment_by_name("mrbench").experiment_id], f"tags.`mrbench.key` = '{path.stem}'")[0]
    assert "mlflow.parentRunId" not in run.data.tags and run.data.tags.get("mlflow.user") != "mallory"
    assert run.data.tags["mrbench.pid"] != "1"


def test_points_of_other_code_or_config_are_not_reused(points, tmp_path, monkeypatch, fresh_store):
    folder = tmp_path / "published"
    path = _export(folder)[0]
    entry = json.loads(path.read_text())
    entry["artifacts"]["config.yaml"] = entry["artifacts"]["config.yaml"].replace("seed: 0", "seed: 7", 1)
    assert "seed: 7" in entry["artifacts"]["config.yaml"]
    path.write_text(json.dumps(entry))
    fresh_store(tmp_path / "other", monkeypatch)
    s = published.restore(MlflowStore(), folder, log=lambda s: None)
    assert s.restored == 1 and len(s.stale) == 1 and "another key" in s.stale[0]


def test_export_leaves_out_points_this_checkout_would_rerun_and_names_them(points, tmp_path):
    """A run whose key this code no longer gives (an old budget, old code) stays in the store but is
    never published as current: restore would refuse it anyway."""
    _, (svm, mlp) = points
    MlflowClient().set_tag(mlp.run_id, "mrbench.key", "0" * 24)  # what an older key scheme left
    lines: list[str] = []
    folder = tmp_path / "published"
    assert published.export("smoke", "simulated", folder, log=lines.append) == 1
    assert [f.stem for f in folder.glob("*.json")] == [svm.key]
    assert "1 not written: made by other code, config or data" in lines[1]
    assert "T2 mlp" in lines[2] and "another key" in lines[2], lines


@pytest.mark.parametrize("tamper, words", [
    (lambda e: "not json {", "not a readable JSON file"),
    (lambda e: {**e, "artifacts": {**e["artifacts"], "../../evil.sh": "rm -rf /"}}, "artifacts must be texts"),
    (lambda e: {**e, "tags": {**e["tags"], "x": 3}}, "tags must map strings to strings"),
    (lambda e: {**e, "metrics": {"accuracy_mean": [[0, float("nan")]]}}, "finite number"),
    (lambda e: {**e, "artifacts": {**e["artifacts"], "config.yaml": "!!python/object/apply:os.system ['touch PWNED']"}},
     "config.yaml is not YAML"),
    (lambda e: {**e, "artifacts": {**e["artifacts"], "config.yaml": "seed: ${oc.env:HOME}"}}, "interpolations"),
    (lambda e: {**e, "key": "0" * 24}, "equal the file name"),
    (lambda e: {**e, "format": 99}, "format 1"),
    (lambda e: {**e, "start_time": "yesterday"}, "start_time must be an integer"),
])
def test_a_tampered_file_is_refused_with_its_name_and_the_fix(exported, tmp_path, tamper, words):
    path = tmp_path / exported.name
    bad = tamper(json.loads(exported.read_text()))
    path.write_text(bad if isinstance(bad, str) else json.dumps(bad))
    with pytest.raises(published.PublishedError) as err:
        published.read_entry(path)
    msg = str(err.value)
    assert str(path) in msg and words in msg and "Delete the file" in msg
    assert not (tmp_path / "PWNED").exists() and not (ROOT / "PWNED").exists()


def test_the_projection_is_checked_against_published_measured_points(exported):
    """`python -m benchmarks.projection --check FOLDER`: each published point's measured wall time
    over its projection, per model; a table only partly published gets no span."""
    import sys

    sys.path.insert(0, str(ROOT))  # benchmarks/ is not installed
    from benchmarks import projection

    (m,) = projection.measured_points(exported.parent)
    assert m["model"] == "svm" and m["table"] == 2 and m["seconds"] > 0 and m["end"] > m["start"]
    lines = projection.check("smoke", exported.parent, {"gan": 1.0, "mlp": 1.0, "svm": 1e-9}, workers=2)
    assert lines[0].startswith("1 published points of smoke")
    assert re.match(r"  svm: measured / projected per point, median \d+\.\d\d \(range .*, 1 points\)", lines[1])
    assert re.match(r"  table 2: 1 of \d+ points published, no span", lines[2])


def test_restore_skips_an_unreadable_file_restores_the_rest_and_the_fix_works(points, tmp_path, monkeypatch,
                                                                              fresh_store):
    folder = tmp_path / "published"
    path = _export(folder)[0]
    path.write_text("not json {")
    fresh_store(tmp_path / "other", monkeypatch)
    s = published.restore(MlflowStore(), folder, log=lambda s: None)
    assert s.restored == 1 and len(s.invalid) == 1 and str(path) in s.invalid[0]
    path.unlink()  # the fix the message gives: the point is then simply rerun by its sweep
    assert published.restore(MlflowStore(), folder, log=lambda s: None).invalid == []


def test_the_command_line_exports_and_restores(points, tmp_path, monkeypatch, fresh_store, capsys):
    folder = tmp_path / "pub"
    assert published.main(["export", "--profile", "smoke", "--folder", str(folder)]) == 0
    assert "2 grid point(s) written" in capsys.readouterr().out
    fresh_store(tmp_path / "other", monkeypatch)
    assert published.main(["restore", "--profile", "smoke", "--folder", str(folder)]) == 0
    assert "2 restored" in capsys.readouterr().out
    # exporting the restored store again writes nothing and still counts both points as finished
    assert published.main(["export", "--profile", "smoke", "--folder", str(folder)]) == 0
    assert "0 grid point(s) written" in (out := capsys.readouterr().out)
    assert "(2 finished in the store for profile=smoke source=simulated, 2 of them restored" in out


def test_a_study_kept_out_of_the_tables_round_trips_in_its_own_experiment(points, tmp_path, monkeypatch,
                                                                         fresh_store, capsys):
    assert published.folder_for("quick", "simulated").name == "quick-simulated"
    assert published.folder_for("quick", "simulated", experiment="precision_check").name == \
        "precision_check-quick-simulated"
    folder, again = tmp_path / "study", tmp_path / "study-again"
    assert published.main(["export", "--profile", "smoke", "--folder", str(folder)]) == 0
    uri = fresh_store(tmp_path / "other", monkeypatch)
    assert published.main(["restore", "--profile", "smoke", "--experiment", "precision_check",
                           "--folder", str(folder)]) == 0
    assert "2 restored" in capsys.readouterr().out
    assert grid_points(uri) == []  # nothing in the tables' experiment
    assert published.main(["export", "--profile", "smoke", "--experiment", "precision_check",
                           "--folder", str(again)]) == 0
    assert "2 grid point(s) written" in capsys.readouterr().out
    assert sorted(p.name for p in again.iterdir()) == sorted(p.name for p in folder.iterdir())


def test_make_tables_restores_the_published_points_before_its_sweeps(points, tmp_path, monkeypatch,
                                                                      fresh_store, capsys):
    from mrbench import make_tables

    folder = tmp_path / "docs-results"
    _export(folder / "smoke-simulated")
    monkeypatch.setattr(published, "PUBLISHED_DIR", folder)
    monkeypatch.setattr(published, "folder_for", lambda p, s: folder / f"{p}-{s}")
    uri = fresh_store(tmp_path / "other", monkeypatch)
    assert make_tables.main(["--profile", "smoke", "--tables", "", "--no-report"]) == 0
    assert "== make tables: published results" in capsys.readouterr().out
    assert len(grid_points(uri)) == 2
    assert published.precisions(folder / "smoke-simulated", "mlp") == {"float32": 1}
    assert published.precisions(folder / "smoke-simulated", "gan") == {}
    fresh_store(tmp_path / "third", monkeypatch)
    assert make_tables.main(["--profile", "smoke", "--tables", "", "--no-report", "--no-published"]) == 0
    assert "published" not in capsys.readouterr().out


def test_make_tables_trains_the_missing_gan_points_in_the_published_precision(monkeypatch, tmp_path):
    """Where a profile's GAN says `precision: auto` (bfloat16 on a bf16 CPU) and its published GAN
    points all trained in one precision, `make tables` trains the rest in that one (said on a line
    naming the way out), so the published points are reused instead of retrained; `PRECISION=`
    overrides it, and nothing changes where auto already agrees or the published points disagree."""
    from mrbench import grid, make_tables

    monkeypatch.setattr(runner, "bf16_path", lambda: "avx512_bf16")
    monkeypatch.setattr(make_tables, "profile_gan_precision", lambda profile: "auto")
    said = []
    f32 = ["++profile.model_params.gan.precision=float32"]
    assert make_tables.gan_precision("published", "quick", {"float32": 73}, [], said.append) == f32
    assert "the 73 published GAN point(s) of quick trained in float32" in said[0]
    assert "(bfloat16 here)" in said[0] and "make tables PRECISION=auto" in said[0]
    for counts in ({}, {"float32": 2, "bfloat16": 1}, {"bfloat16": 5}):
        assert make_tables.gan_precision("published", "quick", counts, []) == []
    assert make_tables.gan_precision("profile", "quick", {"float32": 1}, []) == []
    for own in ("model.precision=bfloat16", "++profile.model_params.gan.precision=bfloat16"):  # the user's wins
        assert make_tables.gan_precision("published", "quick", {"float32": 73}, [own], said.append) == []
        assert said[-1] == f"the GAN's precision is set by {own}, so PRECISION=published is not applied"
    assert make_tables.gan_precision("bfloat16", "quick", {"float32": 1}, []) == [f32[0].replace("float32", "bfloat16")]
    monkeypatch.setattr(runner, "bf16_path", lambda: "none")  # auto is float32 here already
    assert make_tables.gan_precision("published", "quick", {"float32": 73}, []) == []
    monkeypatch.undo()
    assert make_tables.profile_gan_precision("paper") == "float32"  # the model's own default
    # the repository's own: quick's published GAN points are one precision, and the default
    # `make tables` composes quick's GAN points in it on a bf16 CPU (so they are the same points)
    monkeypatch.setattr(runner, "bf16_path", lambda: "amx")
    counts = published.precisions(published.folder_for("quick", "simulated"), "gan")
    assert len(counts) == 1 and sum(counts.values()) > 70, counts
    extra = make_tables.gan_precision("published", "quick", counts, [])
    (point,) = grid.points(["profile=quick", "model=gan", f"cache_dir={tmp_path}", *extra])
    assert point.cfg.model.precision == next(iter(counts))


def test_a_table_that_reuses_a_published_point_is_added_to_its_file(points, tmp_path, monkeypatch, fresh_store):
    # Table 5's 4 s cell is table 1's fully labeled point: its sweep tags the run, and the file must say so.
    _, first = points
    folder = tmp_path / "published"
    _export(folder)
    MlflowStore().add_table(first[0].run_id, 4)
    assert published.export("smoke", "simulated", folder, log=lambda s: None) == 1
    tags = {json.loads(f.read_text())["key"]: json.loads(f.read_text())["tags"] for f in folder.glob("*.json")}
    assert tags[first[0].key]["tables"] == "2,4" and tags[first[1].key]["tables"] == "2"
    assert published.export("smoke", "simulated", folder, log=lambda s: None) == 0  # nothing new: nothing written
    fresh_store(tmp_path / "other", monkeypatch)  # and a store restored from the folder brings it back
    published.restore(MlflowStore(), folder, log=lambda s: None)
    MlflowStore().add_table(grid_points(f"sqlite:///{tmp_path}/other/mlruns/mlflow.db", "tags.model = 'svm'")[0].info.run_id, 6)
    assert published.export("smoke", "simulated", folder, log=lambda s: None) == 1
    assert json.loads((folder / f"{first[0].key}.json").read_text())["tags"]["tables"] == "2,4,6"


def test_restore_gives_a_point_already_in_the_store_the_tables_its_file_names(points, tmp_path, monkeypatch):
    # A store that measured table 1's fully labeled point for table 1 alone, restoring a file that
    # also names table 5 (whose 4 s cell it is): the store's run learns table 5, once.
    _, first = points
    folder = tmp_path / "published"
    _export(folder)
    path = folder / f"{first[0].key}.json"
    obj = json.loads(path.read_text())
    obj["tags"]["tables"] = "2,5"
    path.write_text(json.dumps(obj))
    s = published.restore(MlflowStore(), folder, log=lambda s: None)
    assert (s.restored, s.present, s.tables_added) == (0, 2, 1)
    assert "1 of those given a table their file names" in s.line(folder)
    assert MlflowClient().get_run(first[0].run_id).data.tags["tables"] == "2,5"
    assert published.restore(MlflowStore(), folder, log=lambda s: None).tables_added == 0
    obj["key"] = "0" * 24  # a file that is not this run's record is not believed
    obj["tags"]["tables"] = "2,5,6"
    path.write_text(json.dumps(obj))
    assert published.restore(MlflowStore(), folder, log=lambda s: None).tables_added == 0
