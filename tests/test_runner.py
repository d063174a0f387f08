"""One grid point end to end on tiny simulated data: folds, fit/predict, MLflow, the cache."""
from __future__ import annotations

import os
import re

import numpy as np
import pytest
from mlflow.entities import ViewType
from mlflow.tracking import MlflowClient

import spy_models
from stored_runs import grid_points
from mrbench import provenance, runner, time_estimate, tracking
from mrbench.config import ConfigError


def _parents(uri):
    return grid_points(uri, view=ViewType.ALL)


def test_one_point_logs_parent_children_metrics_and_artifacts(store, make_cfg):
    res = runner.run(make_cfg("model=svm"), model_name="svm")
    assert res.status == "FINISHED" and not res.skipped and len(res.accuracies) == 2
    c = MlflowClient(store)
    run = c.get_run(res.run_id)
    assert run.info.status == "FINISHED"
    assert run.info.run_name == "svm F+T kfold6 100%"
    tags = run.data.tags
    assert tags["data.source"] == "simulated" and tags["model"] == "svm" and tags["profile"] == "smoke"
    for t in ("data.fingerprint", "git.commit", "device", "versions.torch", "code.version"):
        assert tags[t]
    assert tags["noise.source"] == provenance.noise_source(make_cfg().device)
    assert run.data.params["labeled_pct"] == "100" and run.data.params["modality.name"] == "force_temperature"
    hist = c.get_metric_history(res.run_id, "fold_accuracy")
    assert len(hist) == 2 and len({m.step for m in hist}) == 2
    assert run.data.metrics["accuracy_mean"] == pytest.approx(np.mean(res.accuracies))
    arts = {a.path for a in c.list_artifacts(res.run_id)}
    assert {"config.yaml", "folds.csv", "predictions.csv", "confusion.csv", "confusion.png"} <= arts
    children = c.search_runs([run.info.experiment_id], f"tags.`mlflow.parentRunId` = '{res.run_id}'")
    assert len(children) == 2 and all(ch.info.status == "FINISHED" for ch in children)
    assert all("accuracy" in ch.data.metrics for ch in children)


def test_neural_model_logs_epoch_curves(store, make_cfg):
    res = runner.run(make_cfg("model=mlp", "profile.model_params.mlp.epochs=3"), model_name="mlp")
    c = MlflowClient(store)
    exp = c.get_run(res.run_id).info.experiment_id
    child = c.search_runs([exp], f"tags.`mlflow.parentRunId` = '{res.run_id}'")[0]
    curves = [k for k in child.data.metrics if k.startswith("curve.")]
    assert curves
    assert len(c.get_metric_history(child.info.run_id, curves[0])) == 3


def test_finished_point_is_skipped_and_force_reruns(store, make_cfg):
    first = runner.run(make_cfg("model=svm"), model_name="svm")
    again = runner.run(make_cfg("model=svm"), model_name="svm")
    assert again.skipped and again.run_id == first.run_id and again.accuracies == first.accuracies
    forced = runner.run(make_cfg("model=svm", "force=true"), model_name="svm")
    assert not forced.skipped and forced.run_id != first.run_id
    assert forced.accuracies == first.accuracies  # same config, same numbers
    assert len(_parents(store)) == 2


def test_other_seed_is_another_point(store, make_cfg):
    a = runner.run(make_cfg("model=svm", "labeled_pct=50"), model_name="svm")
    b = runner.run(make_cfg("model=svm", "labeled_pct=50", "seed=1"), model_name="svm")
    assert not b.skipped and a.run_id != b.run_id


@pytest.mark.parametrize("protocol", ["kfold", "loo"])
def test_no_test_row_ever_reaches_fit(store, make_cfg, protocol):
    spy_models.RECORD["fit"].clear()
    spy_models.RECORD["predict"].clear()
    runner.run(_spy_cfg(make_cfg, protocol), model_name="spy")
    fits, preds = spy_models.RECORD["fit"], spy_models.RECORD["predict"]
    assert len(fits) == len(preds) == 2
    for (X_fit, _), X_test in zip(fits, preds):
        fit_rows = {r.tobytes() for r in X_fit}
        assert not any(r.tobytes() in fit_rows for r in X_test)


def _spy_cfg(make_cfg, protocol):
    from omegaconf import OmegaConf

    cfg = make_cfg(f"protocol={protocol}", "labeled_pct=50", "fold_jobs=1")
    OmegaConf.set_struct(cfg, False)
    cfg.model = OmegaConf.create({"_target_": "spy_models.SpyClassifier"})
    return cfg


def test_failure_is_recorded_as_failed_with_the_reason(store, make_cfg):
    from omegaconf import OmegaConf

    cfg = make_cfg()
    OmegaConf.set_struct(cfg, False)
    cfg.model = OmegaConf.create({"_target_": "spy_models.ExplodingClassifier"})
    with pytest.raises(FloatingPointError) as info:
        runner.run(cfg, model_name="exploding")
    result = info.value.mrbench_result
    run = MlflowClient(store).get_run(result.run_id)
    assert run.info.status == "FAILED"
    assert "loss became nan at epoch 3" in run.data.tags[tracking.ERROR_TAG]
    # A failed point is rerun next time, not served from the cache.
    with pytest.raises(FloatingPointError):
        runner.run(cfg, model_name="exploding")
    assert len(_parents(store)) == 2


def test_fold_runs_of_a_failed_point_are_failed_too(store, make_cfg):
    from omegaconf import OmegaConf

    spy_models.SecondFoldFails.FITS[0] = 0
    cfg = make_cfg("fold_jobs=1")
    OmegaConf.set_struct(cfg, False)
    cfg.model = OmegaConf.create({"_target_": "spy_models.SecondFoldFails"})
    with pytest.raises(FloatingPointError) as info:
        runner.run(cfg, model_name="second_fails")
    c = MlflowClient(store)
    parent = c.get_run(info.value.mrbench_result.run_id)
    folds = c.search_runs([parent.info.experiment_id], f"tags.`mlflow.parentRunId` = '{parent.info.run_id}'",
                          run_view_type=ViewType.ALL)
    assert parent.info.status == "FAILED" and len(folds) == 1
    assert folds[0].info.status == "FAILED", "the finished first fold of a failed point still reads FINISHED"


def test_bad_model_target_is_a_config_error_before_any_run(store, make_cfg):
    from omegaconf import OmegaConf

    cfg = make_cfg()
    OmegaConf.set_struct(cfg, False)
    cfg.model = OmegaConf.create({"_target_": "collections.OrderedDict"})
    with pytest.raises(ConfigError, match="not an estimator"):
        runner.run(cfg, model_name="dict")
    assert _parents(store) == []


def test_table6_pool_larger_than_fold_is_refused_before_any_run(store, make_cfg):
    from mrbench.protocols import ProtocolError

    with pytest.raises(ProtocolError, match="unlabeled_per_class"):
        runner.run(make_cfg("unlabeled_per_class=960", "labeled_pct=4", "profile.cap_unlabeled_pool=false"),
                   model_name="gan")
    assert _parents(store) == []


def test_semi_supervised_models_get_unlabeled_rows_and_supervised_do_not(store, make_cfg):
    spy_models.RECORD["fit"].clear()
    runner.run(_spy_cfg(make_cfg, "kfold"), model_name="spy")
    _, y_fit = spy_models.RECORD["fit"][0]
    assert (y_fit == -1).any() and (y_fit != -1).any()
    est = runner.build_estimator(make_cfg("model=svm").model)
    from baselines import is_semi_supervised

    assert not is_semi_supervised(est)


def test_batched_folds_path_trains_every_fold_and_never_sees_test_rows(store, make_cfg, monkeypatch):
    """`batch_folds=true`: the GAN trains both folds as one stacked model (mrbench.fold_batching)."""
    import mrbench.fold_batching as fb

    calls = []
    real = fb.fit_fold_pipelines

    def spy(pipeline, X, train_rows, y_train, **kwargs):
        calls.append([np.asarray(r) for r in train_rows])
        return real(pipeline, X, train_rows, y_train, **kwargs)

    monkeypatch.setattr(fb, "fit_fold_pipelines", spy)
    cfg = make_cfg("model=gan", "batch_folds=true", "labeled_pct=50", "profile.model_params.gan.epochs=2")
    res = runner.run(cfg, model_name="gan")
    assert res.status == "FINISHED" and len(res.accuracies) == 2
    assert len(calls) == 1 and len(calls[0]) == 2
    from mrbench.protocols import make_folds

    windows, _ = runner.load_features(cfg)
    folds = make_folds(windows.y, windows.groups, "kfold6", 50, 0, max_folds=2)
    for rows, fold in zip(calls[0], folds):
        assert not np.isin(rows, fold.test).any()
        assert np.array_equal(np.sort(rows), fold.train)


def test_stacked_folds_progress_names_them_together(store, make_cfg, monkeypatch):
    """Stacked folds print one epoch line for all of them (not `fold 1/2` for both) and each
    fold's time is its share of the stacked fit, not the few milliseconds of its predictions.
    The stacked fit is slowed by a fixed 0.6 s: two epochs of this tiny GAN take a few hundredths
    of a second on a fast CPU, which the log's 0.1 s rounding cannot tell from predictions alone."""
    import io
    import re
    import time

    from mrbench import fold_batching

    fit = fold_batching.fit_fold_pipelines

    def slow_fit(*args, **kwargs):
        time.sleep(0.6)
        return fit(*args, **kwargs)

    monkeypatch.setattr(fold_batching, "fit_fold_pipelines", slow_fit)
    out = io.StringIO()
    cfg = make_cfg("model=gan", "batch_folds=true", "labeled_pct=50", "profile.model_params.gan.epochs=2")
    res = runner.run(cfg, model_name="gan", progress_stream=out)
    assert res.status == "FINISHED"
    log = out.getvalue()
    assert "2 fold(s), 2 trained together as one stacked model" in log, log
    assert re.search(r"folds 1,2/2 stacked epoch 2/2 \[#+\] ETA 00:00", log), log
    assert not re.search(r"fold \d/2 epoch", log), log
    times = [float(t) for t in re.findall(r"fold \d/2 accuracy [\d.]+ % \(([\d.]+) s, ETA 00:00\)", log)]
    assert len(times) == 2 and abs(times[0] - times[1]) < 0.5, log
    assert all(t >= 0.3 for t in times), log  # half of the 0.6 s each, at least


def test_stacked_progress_eta_counts_the_folds_once(monkeypatch):
    """Three stacked folds a quarter through: the ETA is 3x the elapsed time, not 11x (as it
    read when the folds were counted one after the other)."""
    import io

    from mrbench import progress as progress_mod

    clock = iter([0.0])  # the start; every later reading is 100 s on
    monkeypatch.setattr(progress_mod.time, "perf_counter", lambda: next(clock, 100.0))
    out = io.StringIO()
    p = progress_mod.Progress("T1 gan", 3, stream=out, interactive=False, stacked=True)
    p.epoch_callback(25, 100)
    assert out.getvalue().strip() == "folds 1,2,3/3 stacked epoch 25/100 [######..................] ETA 05:00"


def test_table6_epoch_length_is_an_explicit_config_value(make_cfg):
    """Table 6 sets the GAN's `iterations_per_epoch` in its experiment file: floor(training
    fold / batch), the training fold being 5/6 of the data, with the profile's batch size."""
    cfg = runner.prepare(make_cfg("+experiment=table6", "unlabeled_per_class=2"), "gan")
    n_train = 6 * cfg.data.objects_per_material * cfg.data.touches_per_object * 5 // 6
    est = runner.build_estimator(cfg.model)
    assert est.batch_size == 10  # smoke's budget, applied before the interpolation resolves
    assert est.iterations_per_epoch == n_train // 10
    assert runner.build_estimator(runner.prepare(make_cfg("model=gan"), "gan").model).iterations_per_epoch is None


def test_profile_budgets_are_set_by_name_never_inside_a_nested_estimator(make_cfg):
    """smoke sets `batch_size` for the GAN and the MLP; a scikit-learn MLP nested in another
    estimator keeps its own batch_size, and a budget naming a parameter the model lacks stops."""
    from omegaconf import OmegaConf

    cfg = make_cfg("model=svm")
    OmegaConf.set_struct(cfg, False)
    cfg.model = OmegaConf.create({"_target_": "sklearn.ensemble.BaggingClassifier", "n_estimators": 2,
                                  "estimator": {"_target_": "sklearn.neural_network.MLPClassifier",
                                                "batch_size": 7, "max_iter": 3}})
    cfg.profile.model_params["bagging"] = {"n_estimators": 3}
    est = runner.build_estimator(runner.prepare(cfg, "bagging").model)
    assert est.n_estimators == 3 and est.estimator.batch_size == 7
    gan = runner.build_estimator(runner.prepare(make_cfg("model=gan"), "gan").model)
    assert gan.batch_size == 10 and gan.epochs == 1 and gan.random_state == 0
    cfg.profile.model_params["bagging"] = {"batch_size": 5}
    with pytest.raises(ConfigError, match="has no parameter 'batch_size'"):
        runner.prepare(cfg, "bagging")


def test_a_command_lines_model_parameter_beats_the_profiles_budget(make_cfg):
    """`profile=quick model.epochs=10` trains 10 epochs: a parameter the user sets on the command
    line is theirs (the profile's budget used to overwrite it silently), in the runner and in the
    grid `make tables` keys, so both name the same point; the rest of the budget still applies."""
    from mrbench import grid

    cfg = runner.prepare(make_cfg("model=gan", "model.epochs=7"), "gan", ["model.epochs=7", "model=gan"])
    assert cfg.model.epochs == 7 and cfg.model.batch_size == 10  # batch_size: still smoke's
    assert runner.prepare(make_cfg("model=gan", "model.epochs=7"), "gan").model.epochs == 1
    assert runner.model_overrides(["+model.a=1", "++model.b=2", "model=gan", "model.c.d=3", "seed=1"]) == {"a", "b"}
    (point,) = grid.points(["profile=smoke", "model=gan", "model.epochs=7", "cache_dir=unused"])
    assert point.cfg.model.epochs == 7
    # a force-add into the profile (what `make tables PRECISION=...` passes) composes through Hydra
    (added,) = grid.points(["profile=smoke", "model=gan", "++profile.model_params.gan.precision=bfloat16"])
    assert added.cfg.model.precision == "bfloat16"
    for both in (["model.epochs=7", "++model.epochs=3"], ["++model.epochs=3", "model.epochs=7"]):
        (point,) = grid.points(["profile=smoke", "model=gan", *both])  # one key set two ways: Hydra's order
        assert point.cfg.model.epochs == make_cfg("model=gan", *both).model.epochs == int(both[1][-1])
    assert runner.run_key(point.cfg, "gan", "fp") == runner.run_key(cfg, "gan", "fp")


def test_real_data_path_runs_end_to_end_and_is_tagged_as_such(store, make_cfg, tmp_path):
    """Simulated touches exported in the real processed-file format go through `data=mreo`,
    and the run says which data produced it."""
    from mrbench.data.mreo import export_mreo

    windows, _ = runner.load_features(make_cfg())
    export_mreo(windows, tmp_path / "mreo")
    cfg = make_cfg("data=mreo", f"data.root={tmp_path / 'mreo'}", "data.objects_per_material=2",
                   "data.touches_per_object=6", "model=svm")
    res = runner.run(cfg, model_name="svm")
    run = MlflowClient(store).get_run(res.run_id)
    assert run.data.tags["data.source"] == "mreo" and run.data.params["data.source"] == "mreo"
    assert len(res.accuracies) == 2


def _fake_running(cfg, model_name, tags):
    """A RUNNING parent run with this grid point's key, as another worker would leave it."""
    windows, _ = runner.load_features(cfg)
    key = runner.run_key(runner.prepare(cfg, model_name), model_name, windows.fingerprint)
    exp = tracking.experiment_id(cfg.experiment_name)
    run_id = tracking.start_run(exp, "elsewhere", {tracking.RUN_KIND_TAG: "grid_point", tracking.KEY_TAG: key})
    for k, v in tags.items():
        tracking.client().set_tag(run_id, k, v)
    return run_id


@pytest.mark.parametrize("host, pid, age_hours, expect", [
    ("this", "parent", 0, "skipped"),        # a live process here is running it: not twice
    ("other-node", "1", 1, "skipped"),       # another host, fresh heartbeat: still running there
    ("other-node", "1", 30, "rerun"),        # another host, no heartbeat for 30 h: dead, rerun
    ("this", "dead", 0, "rerun"),            # this host, process gone (SIGKILL): rerun
])
def test_running_points_are_not_started_twice_and_dead_ones_are_rerun(store, make_cfg, host, pid, age_hours,
                                                                       expect):
    import os
    import socket
    import time

    cfg = make_cfg("model=svm")
    pid_value = {"parent": str(os.getppid()), "dead": "999999", "1": "1"}[pid]
    other = _fake_running(cfg, "svm", {
        tracking.HOST_TAG: socket.gethostname() if host == "this" else host,
        tracking.PID_TAG: pid_value,
        tracking.HEARTBEAT_TAG: str(int(time.time() - age_hours * 3600))})
    res = runner.run(cfg, model_name="svm")
    status = MlflowClient(store).get_run(other).info.status
    if expect == "skipped":
        assert res.skipped and res.status == "RUNNING" and res.run_id == other and status == "RUNNING"
        assert "not started twice" in res.summary()
    else:
        assert res.status == "FINISHED" and not res.skipped and status == "KILLED"


def test_the_noise_generator_is_part_of_a_grid_points_key(make_cfg, monkeypatch):
    """A torch.randn run (no compiler, MRBENCH_FAST_NOISE=0, GPU) must not be served from a
    kernel run of the same config, nor the other way round: same distribution, other numbers."""
    cfg = make_cfg("model=gan")
    keys = {}
    for gen in ("kernel", "torch.randn"):
        monkeypatch.setattr(provenance, "noise_generator", lambda device="auto", g=gen: g)
        keys[gen] = runner.run_key(cfg, "gan", "fingerprint")
    assert keys["kernel"] != keys["torch.randn"]
    monkeypatch.undo()
    assert provenance.noise_generator("cuda:0") == "torch.randn"  # the kernel is CPU-only


def test_one_models_budget_is_in_its_own_key_only(make_cfg):
    """Raising the MLP's epochs in the profile (as the convergence study may) reruns the MLP's
    points and no other model's; the GAN's own budget is in its key."""
    def key(model, *extra):
        return runner.run_key(runner.prepare(make_cfg(f"model={model}", *extra), model), model, "fingerprint")

    raise_mlp = "profile.model_params.mlp.epochs=7"
    assert key("mlp", raise_mlp) != key("mlp")
    assert key("svm", raise_mlp) == key("svm") and key("gan", raise_mlp) == key("gan")
    assert key("gan", "profile.model_params.gan.epochs=3") != key("gan")


def test_auto_precision_resolves_to_the_cpus_before_the_key(make_cfg, monkeypatch):
    """`precision: auto` (a profile's choice) becomes bfloat16 where the CPU has bf16 matmuls and
    float32 where it would be emulated or on a GPU; the key and the estimator see the resolved
    value, so an auto point and an explicit one of the same precision are the same point."""
    def prepared(path, *extra):
        monkeypatch.setattr(runner, "bf16_path", lambda: path)
        return runner.prepare(make_cfg("model=gan", "device=cpu", *extra), "gan")

    auto = "++profile.model_params.gan.precision=auto"
    for path, want in (("amx", "bfloat16"), ("avx512_bf16", "bfloat16"), ("none", "float32")):
        cfg = prepared(path, auto)
        assert cfg.model.precision == want and runner.build_estimator(cfg.model).precision == want
        explicit = prepared(path, f"model.precision={want}")
        assert runner.run_key(cfg, "gan", "fp") == runner.run_key(explicit, "gan", "fp")
    assert prepared("amx", "model.precision=auto").model.precision == "bfloat16"
    assert runner.auto_precision("cpu") == "bfloat16"
    monkeypatch.setattr("mrbench.nets.resolve_device", lambda d: __import__("torch").device("cuda"))
    assert runner.auto_precision("cuda") == "float32"


def test_a_run_says_what_it_loads_and_plans_before_the_work(store, make_cfg, monkeypatch):
    import io

    out = io.StringIO()
    runner.run(make_cfg("model=svm", "labeled_pct=50"), model_name="svm", progress_stream=out)
    first = out.getvalue()
    assert "loading data: simulated" in first and "loaded 72 touches" in first
    assert "profile smoke: 2 fold(s) of svm" in first and "no estimate yet" in first
    assert first.index("loading data") < first.index("profile smoke") < first.index("fold 1/2 accuracy")
    width = int(first.split(" features), ")[0].rsplit("(", 1)[1].replace(",", ""))
    assert width == time_estimate.feature_width("force_temperature", 4.0, 0.2)
    out = io.StringIO()  # other labels: the finished run says nothing about this one's time
    runner.run(make_cfg("model=svm", "labeled_pct=4"), model_name="svm", progress_stream=out)
    assert "no estimate yet" in out.getvalue()
    out = io.StringIO()  # same labels, another seed: the same width, taken as it is
    runner.run(make_cfg("model=svm", "labeled_pct=50", "seed=1"), model_name="svm", progress_stream=out)
    assert "from 1 finished run(s) in the store" in out.getvalue() and "scaled" not in out.getvalue()
    out = io.StringIO()  # same labels, a narrower modality set: the narrowest width's time, as a bound
    runner.run(make_cfg("model=svm", "labeled_pct=50", "modality=force"), model_name="svm", progress_stream=out)
    assert "(800 features)" in out.getvalue()
    assert "from 2 finished run(s) in the store, at most: the time at 1,200 features" in out.getvalue()
    out = io.StringIO()  # the protocol's first cell: the 6-fold runs' time per fold, said so
    runner.run(make_cfg("model=svm", "labeled_pct=50", "protocol=loo"), model_name="svm", progress_stream=out)
    assert "from 3 finished run(s) in the store, per fold as under kfold6" in out.getvalue()
    assert "other CPUs" not in out.getvalue()  # all measured here
    here = runner.provenance.cpu_description()
    assert re.fullmatch(r".+ \(family \d+ model \d+\) \[(amx|avx512_bf16|none)\]", here), here
    monkeypatch.setattr(runner.provenance, "cpu_description", lambda: "Another CPU [amx]")  # the store elsewhere
    out = io.StringIO()
    runner.run(make_cfg("model=svm", "labeled_pct=50", "seed=2"), model_name="svm", progress_stream=out)
    assert f"; measured on other CPUs ({here}): this one may take another time)" in out.getvalue()


@pytest.mark.parametrize("path, precision, warned, via", [
    ("none", "bfloat16", True, "model"), ("none", "bfloat16", True, "++profile.model_params.mlp"),
    ("amx", "bfloat16", False, "model"), ("none", "float32", False, "model")])
def test_bf16_on_a_cpu_without_bf16_matmuls_is_flagged_before_training(store, make_cfg, monkeypatch,
                                                                        path, precision, warned, via):
    """Flagged whether the command line or a profile's budget (`make tables PRECISION=bfloat16`) asks."""
    import io

    monkeypatch.setattr(runner, "bf16_path", lambda: path)
    out = io.StringIO()
    runner.run(make_cfg("model=mlp", f"{via}.precision={precision}", "profile.model_params.mlp.epochs=1",
                        "device=cpu"), model_name="mlp", progress_stream=out)
    text = out.getvalue()
    assert ("no bf16 matmul instructions" in text) is warned
    if warned:
        assert "use model.precision=float32" in text


def test_auto_fold_jobs_uses_a_process_pool_only_on_data_big_enough_to_pay_for_it(store, make_cfg, monkeypatch):
    """A pool worker starts a fresh interpreter (seconds of imports): on the smoke profile's 72
    touches `fold_jobs=auto` fits the folds here; at or above `POOL_MIN_TOUCHES` in a pool, and
    an explicit `fold_jobs=2` always gets one."""
    from mrbench import evaluation

    pools = []

    def fake_pool(make_estimator, X, y, folds, jobs, progress):
        pools.append(jobs)
        return evaluation.evaluate(make_estimator, X, y, folds, progress=progress)

    monkeypatch.setattr(runner, "_folds_in_workers", fake_pool)
    first = runner.run(make_cfg("model=svm", "labeled_pct=50"), model_name="svm")
    assert pools == [] and len(first.accuracies) == 2
    runner.run(make_cfg("model=svm", "labeled_pct=50", "fold_jobs=2", "force=true"), model_name="svm")
    assert pools == [2]
    monkeypatch.setattr(runner, "POOL_MIN_TOUCHES", 72)
    again = runner.run(make_cfg("model=svm", "labeled_pct=50", "force=true"), model_name="svm")
    assert pools == ([2, 2] if (os.cpu_count() or 1) >= 2 else [2])  # auto: one worker per core, 2 folds
    assert again.accuracies == first.accuracies  # the route never changes a number


def test_folds_fitted_in_workers_print_their_epochs_and_own_fold_times(store, tmp_path):
    """fold_jobs=2: each worker's fold prints epoch lines with its ETA (there were none for the
    whole fit before), and a finished fold reports its own time, not ~0 s; the workers end
    without the teardown collections, as the command does (`mrbench.quick_exit`). `model.epochs=4`
    on the command line beats the profile's budget (smoke: 1) in the Hydra-run job."""
    import os
    import re
    import subprocess
    import sys
    from pathlib import Path

    from exit_freeze import frozen_at_exit, with_freeze_report

    env = with_freeze_report(tmp_path, dict(os.environ, PYTHONUNBUFFERED="1"))
    r = subprocess.run([sys.executable, "-m", "mrbench", "profile=smoke", "model=mlp", "fold_jobs=2", "device=cpu",
                        "model.epochs=4", f"cache_dir={tmp_path}/cache",  # beats smoke's epochs: 1
                        f"hydra.run.dir={tmp_path}/out"], cwd=Path(__file__).resolve().parent.parent, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    log = r.stdout + r.stderr
    for k in (1, 2):
        assert re.search(rf"fold {k}/2 epoch 4/4 \(in a worker\) fold ETA 00:00", log), log[-2000:]
    times = [float(t) for t in re.findall(r"fold \d/2 accuracy [\d.]+ % \(([\d.]+) s", log)]
    assert len(times) == 2 and all(t > 0.05 for t in times), log[-2000:]
    assert sum(n > 1000 for n in frozen_at_exit(r.stderr).values()) >= 3, r.stderr[-2000:]  # command + 2 workers


def test_worker_epoch_log_is_picklable_and_rate_limited(capsys):
    import pickle

    from mrbench.progress import Progress

    cb = pickle.loads(pickle.dumps(Progress("T1 gan", 3).worker_callback(1)))
    for e in range(1, 6):
        cb(e, 5)
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0] == "fold 2/3 epoch 1/5 (in a worker) fold ETA --:--"
    assert lines[-1] == "fold 2/3 epoch 5/5 (in a worker) fold ETA 00:00" and len(lines) == 2
