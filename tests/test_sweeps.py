"""Sweeps end to end through the real CLI (Hydra multirun): the store holds exactly the grid,
a killed sweep resumes with nothing run twice or lost, and the joblib and submitit launchers
record every point once."""
from __future__ import annotations

import itertools
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from mlflow.entities import ViewType
from mlflow.tracking import MlflowClient

from exit_freeze import frozen_at_exit, with_freeze_report

ROOT = Path(__file__).resolve().parent.parent
TABLE1 = set(itertools.product(
    ["force", "temperature", "contact_mic", "force_temperature", "force_contact_mic", "temperature_contact_mic",
     "force_temperature_contact_mic"], ["1", "2", "4", "8", "16", "50", "100"]))
TABLE3 = set(itertools.product(["force_temperature", "force_temperature_contact_mic"],
                               ["1", "4", "16", "50", "100"]))


@pytest.fixture
def env(tmp_path, empty_store_file):
    (tmp_path / "mlruns").mkdir()
    shutil.copy(empty_store_file, tmp_path / "mlruns" / "mlflow.db")
    e = dict(os.environ, MRBENCH_HOME=str(tmp_path), MLFLOW_TRACKING_URI=f"sqlite:///{tmp_path}/mlruns/mlflow.db",
             PYTHONPATH=str(ROOT / "tests"), PYTHONUNBUFFERED="1")
    e.pop("MRBENCH_EXPERIMENT_ID", None)
    return e


def _cmd(tmp_path, *args):
    return [sys.executable, "-m", "mrbench", "-m", f"hydra.sweep.dir={tmp_path}/multirun",
            f"cache_dir={tmp_path}/cache", "profile=smoke", *args]


def _parents(env, status=None):
    c = MlflowClient(env["MLFLOW_TRACKING_URI"])
    exps = {e.experiment_id: e.name for e in c.search_experiments()}
    runs = c.search_runs(list(exps), "tags.`mrbench.run_kind` = 'grid_point'", run_view_type=ViewType.ALL,
                         max_results=5000)
    assert all(exps[r.info.experiment_id] == "mrbench" for r in runs), "a run landed outside the mrbench experiment"
    return [r for r in runs if status is None or r.info.status == status]


def _cells(runs):
    return Counter((r.data.params["modality.name"], r.data.params["labeled_pct"]) for r in runs)


def test_the_grid_make_tables_launches_is_exactly_tables_1_and_3(tmp_path):
    """In process, through Hydra's own sweep parser (`mrbench.grid`): the cells below are what
    the CLI sweeps record (the slow test and the joblib one check the store end to end)."""
    from mrbench import grid, runner

    extra = [f"cache_dir={tmp_path}/cache"]  # its own cache: not what other tests left in the repo's
    unloaded = grid.table_points(1, "smoke", extra)
    assert {p.key for p in unloaded} == {None}  # data never loaded: keys unknown
    runner.load_features(unloaded[0].cfg)  # all 59 read the same smoke windows
    t1, t3 = grid.table_points(1, "smoke", extra), grid.table_points(3, "smoke", extra)
    assert Counter((p.cfg.modality.name, f"{p.cfg.labeled_pct:g}") for p in t1) == Counter({c: 1 for c in TABLE1})
    assert {(p.model_name, p.cfg.protocol.name) for p in t1} == {("gan", "kfold6")}
    assert Counter((p.cfg.modality.name, f"{p.cfg.labeled_pct:g}") for p in t3) == Counter({c: 1 for c in TABLE3})
    assert {p.cfg.protocol.name for p in t3} == {"loo"} and len({p.key for p in t1 + t3}) == 59


@pytest.mark.slow  # ~100 s: 59 grid points through the CLI; the grid itself is checked above, by default
def test_table1_and_table3_sweeps_fill_exactly_their_grids(tmp_path, env):
    out = subprocess.run(_cmd(tmp_path, "+experiment=table1"), cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "[grid 49/49]" in out.stderr
    t1 = [r for r in _parents(env, "FINISHED") if r.data.tags["table"] == "1"]
    assert _cells(t1) == Counter({cell: 1 for cell in TABLE1})
    assert all(r.data.tags["model"] == "gan" and r.data.tags["protocol"] == "kfold6" for r in t1)

    out = subprocess.run(_cmd(tmp_path, "+experiment=table3"), cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    t3 = [r for r in _parents(env, "FINISHED") if r.data.tags["table"] == "3"]
    assert _cells(t3) == Counter({cell: 1 for cell in TABLE3})
    assert all(r.data.tags["protocol"] == "loo" and r.data.metrics["n_folds"] == 2 for r in t3)

    # A second call finds everything finished: nothing runs twice.
    again = subprocess.run(_cmd(tmp_path, "+experiment=table3"), cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=600)
    assert again.returncode == 0
    assert again.stdout.count("already in the store, skipped") == 10
    assert len(_parents(env)) == 59

    # The report compiles from this store alone: tables 1 and 3 full, the others missing.
    import pandas as pd

    from mrbench.report import compile_report

    with pytest.MonkeyPatch.context() as mp:  # restores whatever was set before
        mp.setenv("MLFLOW_TRACKING_URI", env["MLFLOW_TRACKING_URI"])
        paths = compile_report(out=tmp_path / "reports", profile="smoke", source="simulated",
                               tracking_uri=env["MLFLOW_TRACKING_URI"], make_figures=False, log_to_mlflow=False)
    res = pd.read_csv(paths.results)
    filled = res.dropna(subset=["mean"])
    assert set(filled.table) == {1, 3}  # a run fills only the tables whose sweeps asked for it
    assert len(res[(res.table == 1)]) == 49 and res[res.table == 1]["mean"].notna().all()
    assert len(res[(res.table == 3)]) == 10 and res[res.table == 3]["mean"].notna().all()
    assert res[res.table == 2]["mean"].isna().all()
    md = paths.markdown.read_text()
    assert "SIMULATED" in md and "—" in md


def _wait_for(predicate, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if predicate():
            return True
        time.sleep(0.5)
    return False


# SIGKILL (a dead process's run found and rerun) is also covered in-process by test_runner's
# dead-pid case; the end-to-end version is slow (`make test-slow`).
@pytest.mark.parametrize("sig", [pytest.param(signal.SIGKILL, marks=pytest.mark.slow), signal.SIGINT])
def test_killed_sweep_resumes_with_nothing_lost_or_run_twice(tmp_path, env, sig):
    # Three of table 3's points, long enough each (60 epochs, seconds per fold) for the kill to
    # land inside one: one finished before the kill, one killed in its folds, one not started.
    args = ("+experiment=table3", "modality=force_temperature", "labeled_pct=1,4,16",
            "profile.model_params.gan.epochs=60")
    log = open(tmp_path / "first.log", "w")
    # A shell that starts pytest in the background ignores SIGINT, and children inherit that:
    # give the sweep the default disposition, as a terminal's Ctrl-C would find it.
    proc = subprocess.Popen(_cmd(tmp_path, *args), cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        def running_after_some_finished():
            try:
                runs = _parents(env)
            except Exception:
                return False
            return (sum(r.info.status == "FINISHED" for r in runs) >= 1
                    and any(r.info.status == "RUNNING" for r in runs))
        assert _wait_for(running_after_some_finished, 300), "the sweep never got going"
        os.killpg(proc.pid, sig)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()
    if sig == signal.SIGINT:  # Ctrl-C: one line saying what happened and how to resume, no traceback
        text = (tmp_path / "first.log").read_text()
        assert proc.returncode == 130, text[-2000:]
        assert "mrbench: interrupted" in text and "Traceback" not in text, text[-2000:]
    before = _parents(env)
    finished_before = {r.info.run_id for r in before if r.info.status == "FINISHED"}
    assert any(r.info.status in ("RUNNING", "KILLED") for r in before)

    out = subprocess.run(_cmd(tmp_path, *args), cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    after = _parents(env)
    finished = [r for r in after if r.info.status == "FINISHED"]
    three = {("force_temperature", pct) for pct in ("1", "4", "16")}
    assert _cells(finished) == Counter({cell: 1 for cell in three}), "a point was lost or run twice"
    assert finished_before <= {r.info.run_id for r in finished}, "a finished point was rerun"
    killed = [r for r in after if r.info.status == "KILLED"]
    assert len(killed) == 1, [r.data.tags.get("mrbench.error") for r in killed]
    reason = killed[0].data.tags["mrbench.error"].lower()
    assert ("interrupted" if sig == signal.SIGINT else "process died") in reason
    assert not [r for r in after if r.info.status == "RUNNING"]
    c = MlflowClient(env["MLFLOW_TRACKING_URI"])
    folds = c.search_runs([killed[0].info.experiment_id], f"tags.`mlflow.parentRunId` = '{killed[0].info.run_id}'",
                          run_view_type=ViewType.ALL)
    assert all(f.info.status == "KILLED" for f in folds), "a fold of a killed grid point still counts"


def test_joblib_launcher_with_two_workers_records_each_point_once(tmp_path, env):
    """Four of table 3's points (force+temperature: no microphone features to compute) for two
    workers; each worker process, not only the command, ends without the teardown collections
    (`mrbench.quick_exit`), which the command would otherwise wait for."""
    env = with_freeze_report(tmp_path, env)
    out = subprocess.run(_cmd(tmp_path, "+experiment=table3", "modality=force_temperature", "labeled_pct=1,4,16,50",
                              "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"),
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    finished = _parents(env, "FINISHED")
    assert _cells(finished) == Counter({cell: 1 for cell in TABLE3 if cell[0] == "force_temperature"
                                        and cell[1] != "100"})
    assert len(_parents(env)) == 4
    # the command and its two workers freeze (the pool's resource tracker runs no grid point)
    assert sum(n > 1000 for n in frozen_at_exit(out.stderr).values()) >= 3, out.stderr[-3000:]


@pytest.mark.slow  # ~40 s of submitit's polling for two SVM points; the joblib launcher runs by default
def test_submitit_local_launcher_records_each_point(tmp_path, env):
    out = subprocess.run(_cmd(tmp_path, "model=svm", "labeled_pct=4,100", "hydra/launcher=submitit_local",
                              "hydra.launcher.timeout_min=10"),
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    finished = _parents(env, "FINISHED")
    assert sorted(r.data.params["labeled_pct"] for r in finished) == ["100", "4"]


def test_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, env):
    conf = tmp_path / "extra_conf" / "model"
    conf.mkdir(parents=True)
    (conf / "exploding.yaml").write_text("_target_: spy_models.ExplodingClassifier\n")
    out = subprocess.run(_cmd(tmp_path, f"hydra.searchpath=[file://{tmp_path}/extra_conf]", "model=exploding,svm"),
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 1, out.stderr[-3000:]
    assert "recorded as FAILED" in out.stderr
    runs = _parents(env)
    status = {r.data.tags["model"]: r.info.status for r in runs}
    assert status == {"exploding": "FAILED", "svm": "FINISHED"}
    failed = next(r for r in runs if r.info.status == "FAILED")
    summary = [line for line in out.stderr.splitlines() if line.startswith("mrbench: FAILED")]
    assert len(summary) == 1, out.stderr[-3000:]
    assert failed.data.tags["mrbench.key"] in summary[0] and "FloatingPointError" in summary[0]
    assert "1 ran" in out.stderr and "1 failed" in out.stderr
    # a sweep named on the command line alone (no experiment's sweeper params) is counted too
    assert "[grid 2/2]" in out.stdout + out.stderr and "Callback" not in out.stderr, out.stderr[-3000:]
