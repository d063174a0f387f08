"""The convergence study: eval sets do not touch training, units resume, the analysis reads
its numbers right, and the quick profile's budget is checked against the published study."""
import numpy as np
import pandas as pd
import pytest

from baselines.mlp import MLPClassifier
from mrbench.convergence import analysis
from mrbench.convergence.__main__ import PUBLISHED, check, main, quick_epochs
from mrbench.convergence.cells import CELLS, units
from mrbench.gan import GANClassifier

SMALL_GAN = dict(disc_hidden=[32, 16], gen_hidden=[16, 16], noise_dim=8, batch_size=10, epochs=3)
SMALL_MLP = dict(hidden=[32, 16], batch_size=10, epochs=3)
SMOKE = ["profile=smoke", "profile.model_params.gan.epochs=3", "profile.model_params.mlp.epochs=2"]


def _blobs(n=240, d=10, seed=0):
    rs = np.random.RandomState(seed)
    y = rs.randint(6, size=n)
    X = (rs.randn(6, d)[y] * 1.5 + rs.randn(n, d)).astype(np.float32)
    y_semi = np.full(n, -1)
    for c in range(6):
        y_semi[np.flatnonzero(y == c)[:4]] = c
    return X, y, y_semi


@pytest.mark.parametrize("make,semi", [(lambda: GANClassifier(random_state=3, **SMALL_GAN), True),
                                       (lambda: MLPClassifier(random_state=3, **SMALL_MLP), False)])
def test_an_eval_set_leaves_training_untouched(make, semi):
    X, y, y_semi = _blobs()
    labels = y_semi if semi else y
    plain = make().fit(X[:200], labels[:200])
    watched = make().fit(X[:200], labels[:200], eval_set=(X[200:], y[200:]))
    assert np.array_equal(plain.predict_proba(X), watched.predict_proba(X))
    drop = {"test_accuracy", "seconds"}
    assert [{k: v for k, v in r.items() if k not in drop} for r in plain.history_] == \
           [{k: v for k, v in r.items() if k not in drop} for r in watched.history_]
    assert all("test_accuracy" in r for r in watched.history_)


def test_the_cells_cover_what_the_tables_use():
    sizes = {c.features for c in CELLS}
    assert {1200, 2432, 3632, 12032} <= sizes
    pcts = {float(o.split("=")[1]) for c in CELLS for o in c.overrides if o.startswith("labeled_pct=")}
    assert min(pcts) <= 4 and max(pcts) >= 50
    protocols = {o for c in CELLS for o in c.overrides if o.startswith("protocol=")}
    assert protocols == {"protocol=kfold", "protocol=loo"}
    pools = {o for c in CELLS for o in c.overrides if o.startswith("unlabeled_per_class=")}
    assert pools == {"unlabeled_per_class=0", "unlabeled_per_class=960"}
    per_cell = pd.Series([(u.cell.name, u.model) for u in units()]).value_counts()
    assert (per_cell == 4).all()  # 2 seeds x 2 folds for every (cell, model)


def _frame(curves: dict[str, list[float]], model="gan") -> pd.DataFrame:
    rows = []
    for cell, ys in curves.items():
        for fold in (0, 1):
            for e, acc in enumerate(ys, 1):
                rows.append({"cell": cell, "model": model, "seed": 0, "fold": fold, "epoch": e, "test_accuracy": acc,
                             "epochs": len(ys), "n_features": 1200})
    return pd.DataFrame(rows)


def test_budget_holds_for_every_cell_at_that_same_epoch():
    """One cell's first good epoch can be another's noisy dip: at the budget every cell is close
    (the study had given the MLP 96 epochs, where leave-one-object-out sat 5 points low)."""
    settles_late = [70, 75, 78, 80, 82, 83, 84, 84, 84, 84]   # its running mean stays close from epoch 8
    dips = [84, 84, 84, 84, 84, 84, 84, 78, 84, 84]           # fine from epoch 1, but 6 points low at 8
    df = _frame({"late": settles_late, "dips": dips})
    b = analysis.budget(df, "gan", tolerance=1.5)
    assert b == 9  # not 8, the first epoch of the later cell alone
    gaps = analysis.gap_at(df, "gan", b)
    assert (gaps["gap"].abs() <= 1.5).all()


def test_budget_is_the_first_epoch_every_cell_stays_close():
    slow = [70, 75, 80, 82, 83.5, 84, 84, 84.2, 84, 84]
    lucky = [84, 60, 70, 80, 83, 84, 84, 84, 84, 84]  # passes at epoch 1 by chance, then fails
    df = _frame({"slow": slow, "lucky": lucky})
    # References: the last 5 epochs' mean (84.04 and 84). With 1.5 points, slow's running mean
    # (5 epochs) first stays close at epoch 7, lucky's at 8; with 0.3 both at 9.
    assert analysis.budget(df, "gan", tolerance=1.5) == 8
    assert analysis.budget(df, "gan", tolerance=0.3) == 9
    s = analysis.summary(df).set_index("cell")
    assert s.loc["slow", "reference"] == pytest.approx(84.04) and s.loc["slow", "epoch_1"] == 70
    assert s.loc["slow", "settle_epoch"] == 8  # running mean within 1 point of 84.04 from epoch 8
    gaps = analysis.gap_at(df, "gan", 5).set_index("cell")["gap"]
    assert gaps["slow"] == pytest.approx(-0.54) and gaps["lucky"] == pytest.approx(-1.0)


def test_check_reads_the_profile_and_the_csv(tmp_path):
    df = _frame({"a": [70, 80, 84, 84.5, 85, 85, 85, 85, 85, 85]})
    csv = tmp_path / "study.csv"
    df.to_csv(csv, index=False)
    prof = tmp_path / "quick.yaml"
    prof.write_text("profile:\n  model_params:\n    gan:\n      epochs: 3\n")
    ok, text = check(csv, prof)
    assert ok and "gap -1.00" in text  # 84 at epoch 3 against the last five epochs' 85
    prof.write_text("profile:\n  model_params:\n    gan:\n      epochs: 2\n")
    ok, text = check(csv, prof)
    assert not ok and text.startswith("FAIL gan a")


def test_study_runs_resumes_and_reports(tmp_path, capsys, monkeypatch, fresh_store):
    fresh_store(tmp_path, monkeypatch)  # the default store's path, migrated once per session
    out = tmp_path / "study"
    args = ["run", "--out", str(out), "--cells", "ft_kfold_4", "ft_pool_960", "--workers", "2", "--fresh",
            "--set", *SMOKE, f"cache_dir={tmp_path / 'cache'}"]
    assert main(args) == 0
    files = sorted((out / "units").glob("*.csv"))
    assert len(files) == 12  # (GAN + MLP) x 4 on the first cell, GAN x 4 on the pool cell
    unit = pd.read_csv(out / "units" / "ft_kfold_4__gan__seed1__fold1.csv")
    assert list(unit["epoch"]) == [1, 2, 3] and unit["test_accuracy"].between(0, 100).all()
    assert set(unit["cpu"]) and unit["n_labeled"].iloc[0] < unit["n_train"].iloc[0]
    capsys.readouterr()
    stamp = {f: f.stat().st_mtime_ns for f in files}
    assert main(args) == 0
    assert "12 already recorded" in capsys.readouterr().out
    assert {f: f.stat().st_mtime_ns for f in files} == stamp  # nothing retrained
    assert main(["report", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| gan | ft_kfold_4 | 1,200 | 4 |" in table
    assert (out / "convergence.png").stat().st_size > 10_000
    combined = pd.read_csv(out / "convergence.csv")
    assert len(combined) == 8 * 3 + 4 * 2
    # A fresh checkout resumes from the published CSV: nothing is retrained.
    again = tmp_path / "again"
    capsys.readouterr()
    assert main(["run", "--out", str(again), "--cells", "ft_kfold_4", "ft_pool_960", "--no-mlflow",
                 "--published", str(out / "convergence.csv"), "--set", *SMOKE,
                 f"cache_dir={tmp_path / 'cache'}"]) == 0
    said = capsys.readouterr().out
    assert "12 unit(s) restored" in said and "0 to train" in said
    restored = pd.read_csv(again / "units" / "ft_kfold_4__gan__seed1__fold1.csv")
    pd.testing.assert_frame_equal(restored, unit)

    from mrbench import tracking
    from mrbench.convergence.tracking import EXPERIMENT

    c = tracking.client()
    exp = c.get_experiment_by_name(EXPERIMENT)
    runs = c.search_runs([exp.experiment_id])
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId")]
    assert len(children) == 12
    hist = c.get_metric_history(children[0].info.run_id, "curve.test_accuracy")
    assert len(hist) in (2, 3)


def test_quick_is_within_tolerance_of_the_published_study():
    """The quick profile's budgets against the study's own CSV (no number typed in here)."""
    csv = PUBLISHED / "convergence.csv"
    if not csv.exists():
        pytest.fail(f"{csv} is missing: run `python -m mrbench.convergence report --publish`")
    ok, text = check(csv)
    assert ok, text
    assert set(quick_epochs()) == {"gan", "mlp"}


def test_the_figure_title_names_every_cpu_that_trained_units():
    import pandas as pd

    from mrbench.convergence.__main__ import _cpus

    rows = [{"cell": "a", "model": "gan", "seed": s, "fold": 0, "epoch": e, "cpu": cpu}
            for s, cpu in ((0, "Intel X [amx]"), (1, "AMD EPYC [none]"), (2, "AMD EPYC [none]")) for e in (1, 2)]
    assert _cpus(pd.DataFrame(rows)) == "CPUs AMD EPYC [none] (2 units), Intel X [amx] (1 units)"
    assert _cpus(pd.DataFrame(rows[:2])) == "CPU Intel X [amx]"


def test_the_readme_and_docs_tables_are_the_published_csvs():
    """The per-cell table the README shows is recomputed from the published CSV, not typed in."""
    from pathlib import Path

    from mrbench.convergence.__main__ import study_table

    _, _, table = study_table(pd.read_csv(PUBLISHED / "convergence.csv"))
    fix = "run `python -m mrbench.convergence report --publish` and paste docs/convergence/summary.md into the README"
    assert (PUBLISHED / "summary.md").read_text().strip() == table.strip(), fix
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    assert table.strip() in readme, fix
