"""The bf16 study's driver: which points it runs, in which experiment, and where bf16 is refused."""
import argparse
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from benchmarks import precision_study  # noqa: E402


def _launched(precision, path, stop_after=None):
    calls = []
    precision_study.run(precision, 2, stop_after, path, launch=lambda cmd, **kw: calls.append(cmd) or 0)
    return [dict(a.split("=", 1) for a in cmd[3:] if "=" in a) for cmd in calls]


def test_the_study_is_4_cells_by_all_6_folds_by_2_seeds_each_float32_before_its_twin_seed_0_first():
    runs = _launched("both", "avx512_bf16")
    assert len(runs) == 16
    assert [(r["seed"], r["model.precision"]) for r in runs[:2]] == [("0", "float32"), ("0", "bfloat16")]
    assert runs[0]["modality"] == runs[1]["modality"] and runs[0]["labeled_pct"] == runs[1]["labeled_pct"]
    assert {r["seed"] for r in runs[:8]} == {"0"}
    cells = {(r["modality"], r["labeled_pct"]) for r in runs}
    assert len(cells) == 4 and {(c, r["seed"]) for r in runs for c in [(r["modality"], r["labeled_pct"])]} == \
        {(c, s) for c in cells for s in "01"}
    for r in runs:  # table 1's 6-fold points at the quick budget, all six folds, out of the tables' experiment
        assert r["+experiment"] == "table1" and r["profile"] == "quick" and r["profile.max_folds.kfold6"] == "6"
        assert r["experiment_name"] == "precision_check" and r["threads"] == "1" and r["fold_jobs"] == "2"


def test_a_cpu_without_bf16_matmuls_runs_only_the_float32_halves(capsys):
    runs = _launched("both", "none")
    assert len(runs) == 8 and {r["model.precision"] for r in runs} == {"float32"}
    assert "no bf16 matmuls" in capsys.readouterr().out


def test_no_point_starts_after_the_stop_time_even_across_midnight(capsys, monkeypatch):
    import datetime as dt

    utc = dt.timezone.utc
    clock = iter([dt.datetime(2026, 12, 21, 21, 47, tzinfo=utc), dt.datetime(2026, 12, 21, 22, 41, tzinfo=utc),
                  dt.datetime(2026, 12, 22, 0, 13, tzinfo=utc)])
    monkeypatch.setattr(precision_study, "_now", lambda: next(clock))
    assert len(_launched("float32", "amx", stop_after=(23, 40))) == 1  # 22:41 starts one; 00:13 is past 23:40
    assert "7 point(s) not started" in capsys.readouterr().out
    start = dt.datetime(2026, 12, 21, 23, 30, 20, tzinfo=utc)
    assert precision_study.deadline((0, 30), start) == dt.datetime(2026, 12, 22, 0, 30, tzinfo=utc)
    assert precision_study.deadline((23, 30), start) == dt.datetime(2026, 12, 21, 23, 30, tzinfo=utc)


def test_a_stop_time_that_is_not_a_time_of_day_is_refused():
    assert precision_study.clock("18:25") == (18, 25)
    for bad in ("25:00", "18:60", "1825", "noon"):
        with pytest.raises(argparse.ArgumentTypeError, match="not a time of day as HH:MM"):
            precision_study.clock(bad)
    with pytest.raises(SystemExit) as stop:  # reached only when clock refuses 25:00 (above)
        precision_study.main(["run", "--stop-after", "25:00"])
    assert stop.value.code == 2  # argparse's usage error: nothing ran


def test_the_published_study_restores_and_the_readme_quotes_its_pooled_difference(tmp_path, monkeypatch,
                                                                                   fresh_store):
    """The study's points in docs/results/ are this checkout's (nothing stale or unreadable), and the
    README's interim figures are what they give, not typed in by hand."""
    import numpy as np
    from mlflow import MlflowClient

    from benchmarks import compare_runs
    from mrbench import published
    from mrbench.config import register
    from mrbench.mlflow_store import MlflowStore

    folder = published.folder_for("quick", "simulated", experiment=precision_study.STUDY_EXPERIMENT)
    if not any(folder.glob("*.json")):
        pytest.skip("no study point published yet")
    uri = fresh_store(tmp_path, monkeypatch)
    register()
    s = published.restore(MlflowStore(experiment_name=precision_study.STUDY_EXPERIMENT), folder, log=lambda m: None)
    assert s.restored > 0 and not s.stale and not s.invalid, (s.stale, s.invalid)
    _, pairs = compare_runs.collect(MlflowClient(uri), [precision_study.STUDY_EXPERIMENT], "model.precision",
                                    "float32")
    outcome = precision_study.verdict(pairs)
    assert precision_study.profile_precision("quick") == precision_study.precision_for(outcome), outcome
    assert precision_study.check(MlflowClient(uri)) == 0
    if not pairs:
        pytest.skip("no cell has both halves yet")
    d = 100 * np.concatenate([q.b - q.a for q in pairs])
    lo, hi = compare_runs.interval(d, 0.0)
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = " ".join(readme[readme.index("**bf16's accuracy"):].split())
    assert f"bf16 - float32 = **{d.mean():+.2f} points** over {len(d)} folds" in section
    assert f"plain 95 % interval **{lo:+.2f} to {hi:+.2f}**" in section


def test_the_verdict_needs_every_cell_and_seed_over_all_six_folds_and_sets_quicks_precision():
    import numpy as np

    from benchmarks.compare_runs import Pair

    rng = np.random.default_rng(0)

    def pairs(n_pairs, folds=6, shift=0.0, sd=0.01):
        out = []
        for i in range(n_pairs):
            a = rng.uniform(0.6, 0.9, folds)
            out.append(Pair(f"cell {i}", a, a + shift + rng.normal(0, sd, folds), 0.2))
        return out

    assert precision_study.verdict(pairs(7)) == "incomplete"
    assert precision_study.verdict(pairs(7) + pairs(1, folds=3)) == "incomplete"
    assert precision_study.verdict(pairs(8)) == "holds"
    assert precision_study.verdict(pairs(8, shift=0.02)) == "fails"  # +2 points
    assert precision_study.verdict(pairs(8, sd=0.05)) == "fails"  # unbiased, but too noisy to bound within +-1
    assert [precision_study.precision_for(o) for o in ("incomplete", "holds", "fails")] == \
        ["float32", "auto", "float32"]
