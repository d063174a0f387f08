"""Adding a baseline is one YAML file: from a config folder outside the package (Hydra's
search path), with no code change, and any scikit-learn classifier through `_target_` alone."""
import os
import subprocess
import sys
from pathlib import Path

from stored_runs import grid_points
from mrbench import runner

ROOT = Path(__file__).resolve().parent.parent


def test_baseline_from_an_outside_config_folder_runs_with_no_code_change(tmp_path, store):
    model_dir = tmp_path / "my_conf" / "model"
    model_dir.mkdir(parents=True)
    (model_dir / "knn.yaml").write_text("_target_: sklearn.neighbors.KNeighborsClassifier\nn_neighbors: 3\n")
    env = dict(os.environ, MLFLOW_TRACKING_URI=store, MRBENCH_HOME=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-m", "mrbench", f"hydra.searchpath=[file://{tmp_path}/my_conf]", "model=knn",
         "protocol=loo", "profile=smoke", f"cache_dir={tmp_path}/cache", f"hydra.run.dir={tmp_path}/out"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    line = out.stdout.strip().splitlines()[-1]
    assert line.startswith("knn F+T loo 100%: accuracy") and "over 2 fold(s)" in line
    (run,) = grid_points(store, "tags.model = 'knn'")
    assert run.info.status == "FINISHED" and run.data.params["model._target_"].endswith("KNeighborsClassifier")


def test_random_forest_config_is_supervised_and_gets_labeled_rows_only(store, make_cfg):
    cfg = make_cfg("model=random_forest", "labeled_pct=50")
    est = runner.build_estimator(runner.prepare(cfg, "random_forest").model)
    assert est.n_estimators == 10 and est.random_state == 0  # profile budget and seed applied
    from mrbench.protocols import make_folds
    from mrbench.evaluation import fit_rows
    from mrbench.runner import load_features

    windows, _ = load_features(cfg)
    fold = make_folds(windows.y, windows.groups, "kfold6", 50, 0)[0]
    rows, labels = fit_rows(est, fold, windows.y)
    assert (labels != -1).all() and set(rows) <= set(fold.labeled)
    res = runner.run(cfg, model_name="random_forest")
    assert res.status == "FINISHED" and len(res.accuracies) == 2
