"""`make tables` says what is left before it starts: finished points counted right on a machine
that never read their data, and the rest estimated from the store's finished runs."""
from __future__ import annotations

import pytest

from mrbench import grid, make_tables, runner, tables_eta
from mrbench.time_estimate import FinishedRun, feature_width
from mrbench.tables_eta import Eta, launcher_workers, makespan, n_folds, sweeps_eta


def test_makespan_deals_jobs_in_order_to_the_worker_free_first():
    assert makespan([], 2) == 0
    assert makespan([3, 3, 2, 2, 2], 2) == 7
    assert makespan([1, 1, 4], 2) == 5  # in the sweep's order, not longest first (that would give 4)
    assert makespan([1, 1, 4], 1) == 6


def test_launcher_workers_from_the_overrides():
    assert launcher_workers(["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "threads=1"]) == 2
    assert launcher_workers(["threads=1"]) == 1
    assert launcher_workers(["hydra.launcher.n_jobs=zero"]) == 1


@pytest.mark.parametrize("profile, overrides, expected", [
    ("quick", ["protocol=kfold"], 3), ("quick", ["protocol=loo"], 6), ("paper", ["protocol=kfold"], 6),
    ("paper", ["protocol=loo"], 72), ("paper", ["protocol=loo", "protocol.max_folds=4"], 4),
    ("smoke", ["protocol=loo"], 2),
    ("paper", ["protocol=loo", "data=mreo", "data.root=/nowhere"], None),  # objects unknown before reading
])
def test_fold_count_is_the_runners(make_cfg, profile, overrides, expected):
    assert n_folds(make_cfg(*overrides, profile=profile)) == expected


def test_describe_says_what_it_could_not_estimate():
    assert Eta().describe() == "nothing to run"
    assert Eta(0, 3, 0).describe().startswith("no estimate yet")
    assert Eta(90, 2, 2).describe() == "estimated 1.5 h"
    assert Eta(40, 4, 3).describe() == ("estimated 40 min for 3 of its 4 points (1 without a finished run like it "
                                        "in the store)")
    assert (Eta(30, 1, 1, True) + Eta(30, 2, 1)).describe(lead="") == (
        "1.0 h for 2 of its 3 points (1 without a finished run like it in the store) (partly from runs on "
        "other CPUs)")


def _gan_points(make_cfg, *pcts):
    return [grid.GridPoint([], make_cfg("model=gan", "modality=force_temperature", f"labeled_pct={p}",
                                        "fold_jobs=1", profile="quick"), "gan", None) for p in pcts]


def test_points_are_estimated_from_the_runs_and_packed_over_the_workers(make_cfg):
    from mrbench.cpu import cpu_summary

    runs = [FinishedRun(60.0, feature_width("force_temperature"), "4|None", "kfold6", cpu_summary())]
    asked = []

    def runs_for(model, profile):
        asked.append((model, profile))
        return runs

    points = _gan_points(make_cfg, 4, 4, 50)  # 50 %: no finished run at those labels
    one = sweeps_eta([points], 1, runs_for, cpu_summary())
    assert (one.n_points, one.n_estimated) == (3, 2) and not one.other_cpus
    assert one.minutes == pytest.approx(2 * 3 * 60 / 60)  # two points of 3 folds, 60 s each
    assert sweeps_eta([points], 2, runs_for, cpu_summary()).minutes == pytest.approx(3.0)
    assert sweeps_eta([points[:1], points[1:2]], 2, runs_for, cpu_summary()).minutes == pytest.approx(6.0)  # sweeps in turn
    assert set(asked) == {("gan", "quick")}
    elsewhere = sweeps_eta([points[:1]], 1, runs_for, "another CPU")
    assert elsewhere.other_cpus and elsewhere.minutes == pytest.approx(3.0)


def test_keys_waiting_on_unread_data_are_filled_once(tmp_path):
    fresh = [f"cache_dir={tmp_path}/fresh"]
    points = grid.table_points(3, "smoke", fresh)
    assert {p.key for p in points} == {None}
    said = []
    assert grid.fill_keys(points, said.append) == 1  # every point of the table reads the same windows
    assert len(said) == 1 and "for the store keys of 10 grid point(s)" in said[0]
    windows, _ = runner.load_features(points[0].cfg)
    assert [p.key for p in points] == [runner.run_key(p.cfg, p.model_name, windows.fingerprint) for p in points]
    again = grid.table_points(3, "smoke", fresh)
    assert [p.key for p in again] == [p.key for p in points] and grid.fill_keys(again) == 0  # remembered


def test_make_tables_counts_a_finished_point_this_machine_never_read_and_launches_the_rest(
        tmp_path, store, monkeypatch, capsys):
    done = grid.table_points(3, "smoke", [f"cache_dir={tmp_path}/elsewhere"])[0]
    assert runner.run(done.cfg, model_name=done.model_name).accuracies  # measured "on another machine"
    launched = []
    monkeypatch.setattr(make_tables, "run_sweep", lambda cmd: launched.append(cmd) or 0)
    assert make_tables.main(["--profile", "smoke", "--tables", "3", "--no-report", "--no-published",
                             f"cache_dir={tmp_path}/fresh", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]) == 0
    out = capsys.readouterr().out
    assert "reading the simulated windows of 4 s force/temperature, 0.2 s microphone (1/1)" in out
    assert "1 table(s), 10 grid points, 1 already finished, 9 to run; estimated" in out
    assert "with 2 point(s) at a time" in out
    assert "table 3 (1/1): 10 grid points, 1 already finished, 9 to run; estimated" in out
    chosen = dict(o.partition("=")[::2] for o in done.overrides)
    combos = set()
    for cmd in launched:  # each sweep: one modality, a list of labeled fractions (the table's last swept key)
        values = dict(o.partition("=")[::2] for o in cmd if o.startswith(("modality=", "labeled_pct=")))
        combos |= {(values["modality"], pct) for pct in values["labeled_pct"].split(",")}
    assert len(combos) == 9 and (chosen["modality"], chosen["labeled_pct"]) not in combos


def test_an_estimate_that_fails_never_stops_make_tables(monkeypatch):
    monkeypatch.setattr(make_tables, "sweeps_eta", lambda *a: 1 / 0)
    pts = [object(), object()]
    assert make_tables._eta([([], pts)], 2, runs_for=None) == Eta(n_points=2)
    assert tables_eta.duration(59) == "59 min" and tables_eta.duration(150) == "2.5 h"


def test_a_resumed_point_counts_only_its_folds_left_at_its_own_folds_time(make_cfg):
    from mrbench.cpu import cpu_summary
    from mrbench.time_estimate import CompletedFold

    here = cpu_summary()
    runs = [FinishedRun(60.0, feature_width("force_temperature"), "4|None", "kfold6", here)]
    (plain,) = _gan_points(make_cfg, 4)
    resumed = grid.GridPoint(plain.overrides, plain.cfg, "gan", "k1")
    ran = {"k1": [CompletedFold(0, 600.0, here)]}  # one of its 3 folds done, 10 min on this CPU
    assert sweeps_eta([[resumed]], 1, lambda *a: runs, here, ran).minutes == pytest.approx(2 * 10.0)
    assert sweeps_eta([[resumed]], 1, lambda *a: runs, here).minutes == pytest.approx(3 * 1.0)  # nothing kept
    elsewhere = {"k1": [CompletedFold(0, 600.0, "another CPU")]}  # the siblings, timed here, come first
    assert sweeps_eta([[resumed]], 1, lambda *a: runs, here, elsewhere).minutes == pytest.approx(2 * 1.0)
    only = sweeps_eta([[resumed]], 1, lambda *a: [], here, elsewhere)  # nothing else: its own folds, named
    assert only.minutes == pytest.approx(2 * 10.0) and only.other_cpus and only.n_estimated == 1
