"""The report's statistics, paper data and verdict rules on constructed numbers (no store)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from mrbench.report.paper import layouts, load_paper, modality_label, value_key
from mrbench.report.stats import bounded_ci, corrected_ci, corrected_ttest, paired_test, sign_flip_test, split_ratio
from mrbench.report.verdicts import verdicts


def test_paper_numbers_ship_as_package_data_with_the_papers_shapes():
    paper = load_paper()
    assert len(paper) == 149 and paper["accuracy"].between(40, 100).all()
    shapes = {t: [(len(b.rows), len(b.columns)) for b in lay.blocks] for t, lay in layouts(paper).items()}
    assert shapes == {1: [(7, 7)], 2: [(4, 7)], 3: [(2, 5)], 4: [(4, 5)], 5: [(3, 7), (1, 7)], 6: [(2, 7)]}
    lay1 = layouts(paper)[1]
    assert lay1.blocks[0].columns == ("1", "2", "4", "8", "16", "50", "100")
    assert layouts(paper)[5].blocks[1].columns[-1] == "0.05"
    assert modality_label("force_temperature_contact_mic") == "force + temperature + microphone"
    assert value_key("0.50") == "0.5" and value_key(960) == "960"


def test_corrected_t_test_clear_difference_is_significant_identical_is_not():
    rng = np.random.default_rng(0)
    b = 70 + rng.normal(0, 1, 6)
    a = b + 5 + rng.normal(0, 0.5, 6)
    t, p = corrected_ttest(a - b, split_ratio("kfold6"))
    assert t > 0 and p < 0.01
    assert corrected_ttest(b - b, 0.2) == (0.0, 1.0)
    assert paired_test(b, b, "kfold6").p == 1.0


def test_corrected_t_test_is_more_cautious_than_the_plain_paired_t_test():
    rng = np.random.default_rng(1)
    b = 80 + rng.normal(0, 1, 6)
    a = b + 1 + rng.normal(0, 1, 6)
    plain = sps.ttest_rel(a, b).pvalue
    _, corrected = corrected_ttest(a - b, 1 / 5)
    assert corrected > plain
    # the variance factor (1/k + 1/5) vs 1/k: t shrinks by sqrt(1 + k/5)
    t_plain = sps.ttest_rel(a, b).statistic
    t_corr, _ = corrected_ttest(a - b, 1 / 5)
    assert t_corr == pytest.approx(t_plain / np.sqrt(1 + 6 / 5))


def test_noise_only_difference_is_not_significant():
    rng = np.random.default_rng(2)
    b = 75 + rng.normal(0, 2, 6)
    a = b + rng.normal(0, 2, 6)
    assert paired_test(a, b, "kfold6").p > 0.05
    b = 70 + rng.normal(0, 15, 72)
    a = b + rng.normal(0, 15, 72)
    assert paired_test(a, b, "loo").p > 0.05


def test_sign_flip_exact_and_monte_carlo():
    assert sign_flip_test([1, 2, 3, 4, 5, 6]) == pytest.approx(2 / 64)  # only all-+ and all-- are as extreme
    assert sign_flip_test(np.zeros(72)) == 1.0
    d = np.array([3.0, -1.0, 2.0, 5.0, -0.5, 4.0, 1.0, 2.5, -2.0, 3.5])
    ref = sps.permutation_test((d,), lambda x, axis: np.mean(x, axis=axis), permutation_type="samples",
                               n_resamples=2 ** 10, vectorized=True).pvalue
    assert sign_flip_test(d) == pytest.approx(ref)
    rng = np.random.default_rng(3)
    b = np.clip(70 + rng.normal(0, 20, 72), 0, 100)
    a = np.clip(b + 8 + rng.normal(0, 5, 72), 0, 100)
    res = paired_test(a, b, "loo")
    assert res.test == "sign-flip permutation" and res.n == 72 and res.p < 0.001 and res.mean_diff > 0
    # Seeded Monte Carlo (n > 16): the same answer every time, another seed another estimate; on
    # differences whose p lies well inside (0, 1), where a resample can reach the observed mean.
    d72 = np.random.default_rng(5).normal(0.3, 5, 72)
    p0 = sign_flip_test(d72, seed=0)
    assert 0.05 < p0 < 0.95 and sign_flip_test(d72, seed=0) == p0 and sign_flip_test(d72, seed=1) != p0
    with pytest.raises(ValueError, match="same folds"):
        paired_test(a, b[:5], "loo")


@pytest.mark.parametrize("folds", [[0.05, 0.99], [0.0, 1.0], [0.2, 0.3, 0.25], [0.6, 0.9, 0.7, 0.8, 0.75, 0.65]])
def test_bounded_interval_stays_in_0_1_and_holds_the_mean(folds):
    lo, hi = bounded_ci(folds, 1200, 0.2)
    assert 0.0 <= lo <= np.mean(folds) <= hi <= 1.0


def test_bounded_interval_near_100_percent_stays_near_it():
    """Folds of 99.7, 100.0 and 99.3 % (1,200 rows each): the logit scale gave 73.5-100 %."""
    lo, hi = bounded_ci([1196 / 1200, 1.0, 1192 / 1200], 1200, 0.2)
    assert 0.95 < lo < 1196 / 1200 and hi == 1.0


def test_bounded_interval_of_identical_folds_is_the_binomial_error():
    lo, hi = bounded_ci([0.9, 0.9, 0.9], 1200, 0.2)
    wider = bounded_ci([0.9, 0.9, 0.9], 120, 0.2)
    assert 0.8 < lo < 0.9 < hi < 0.95 and wider[0] < lo and wider[1] > hi
    assert bounded_ci([1.0, 1.0, 1.0], 1200, 0.2)[1] == 1.0 and 0.99 < bounded_ci([1.0, 1.0, 1.0], 1200, 0.2)[0] < 1


def test_corrected_interval_is_wider_than_the_naive_one():
    x = np.array([80.0, 82, 81, 79, 83, 80])
    lo, hi = corrected_ci(x, 1 / 5)
    naive = sps.t.interval(0.95, 5, loc=x.mean(), scale=sps.sem(x))
    assert lo < naive[0] < x.mean() < naive[1] < hi
    assert np.isnan(corrected_ci([80.0], 0.2)[0])


def _paper_cells(shift_gan=0.0):
    """A results frame whose measured means are the paper's own numbers (optionally shifted)."""
    c = load_paper().rename(columns={"accuracy": "paper"})
    c["mean"] = c["paper"] + np.where(c["model"] == "gan", shift_gan, 0.0)
    c["n"], c["ci95_low"], c["ci95_high"] = 6, c["mean"] - 1, c["mean"] + 1
    c["epochs"] = np.where(c["model"].isin(["gan", "mlp"]), 100.0, np.nan)
    c["run_id"] = [f"r{i}" for i in range(len(c))]
    runs = pd.DataFrame({"run_id": c["run_id"], "wall_time": 100.0, "device": "cuda:NVIDIA H100"})
    empty = pd.DataFrame(columns=["protocol", "baseline", "labeled_pct", "mark"])
    return c, empty, runs


def _status(v) -> dict:
    return dict(zip(v["claim"], v["status"]))


def _evidence(v) -> dict:
    return dict(zip(v["claim"], v["evidence"]))


def _find(v: dict, words: str) -> str:
    [hit] = [s for c, s in v.items() if words in c]
    return hit


def test_the_papers_own_numbers_support_its_claims():
    cells, comp, runs = _paper_cells()
    v = verdicts(cells, comp, runs, "paper", thresholds={"gan": 30, "mlp": 40})
    assert len(v) == 11 and list(v["status"]) == ["holds"] * 11, v[["claim", "status", "evidence"]]
    assert set(v["reason"]) == {""} and set(v["n_folds"]) == {"6"}


def test_a_resumed_gan_point_counts_the_training_of_its_kept_folds():
    # A point resumed from 5 kept folds logs the wall time of its last attempt only (one fold).
    cells, comp, runs = _paper_cells()
    gan = cells[cells["table"].isin([1, 3, 6]) & (cells["model"] == "gan")]
    runs["n_folds"], runs["fit_time_mean"] = 6.0, 10.0  # 60 s of folds, 100 s of wall each
    resumed = gan["run_id"].iloc[0]
    runs.loc[runs["run_id"] == resumed, ["wall_time", "fit_time_mean"]] = [1_000.0, 1_000.0]
    evidence = _find(_evidence(verdicts(cells, comp, runs, "paper", thresholds={})), "several hours")
    hours = (100.0 * (len(gan) - 1) + 6_000.0) / 3600  # the resumed point's 6 folds, not its 1,000 s
    assert evidence.startswith(f"{hours:.2f} h for {len(gan)} runs"), evidence
    # Six folds in two processes at once took half their summed fit time.
    runs["fold_jobs"] = np.where(runs["run_id"] == resumed, "2", "auto")
    evidence = _find(_evidence(verdicts(cells, comp, runs, "paper", thresholds={})), "several hours")
    hours = (100.0 * (len(gan) - 1) + 3_000.0) / 3600
    assert evidence.startswith(f"{hours:.2f} h for {len(gan)} runs"), evidence


def test_claims_fail_and_go_unmeasured_when_the_numbers_say_so():
    cells, comp, runs = _paper_cells(shift_gan=-20)
    v = _status(verdicts(cells, comp, runs, "quick", thresholds={}))
    for words in ("~90 %", "96.2 %", "> 95 %", "92.4 %", "beats supervised"):
        assert _find(v, words) == "does not hold", words
    assert _find(v, "several hours") == "not comparable"
    cells, comp, runs = _paper_cells()
    gone = (cells["table"] == 1) & (cells["modality"] == "force_temperature_contact_mic") & (cells["value"] == "8")
    cells.loc[gone, ["n", "mean"]] = [0, np.nan]
    cells = cells[~((cells["table"] == 4) | (cells["table"] == 6))]
    v = verdicts(cells, comp, runs, "paper", thresholds={})
    s = _status(v)
    assert _find(s, "~90 %") == "not measured" and _find(s, "little benefit") == "not measured"
    assert _find(s, "unlabeled pool") == "not measured"
    assert "89.4" in v["paper"].iloc[0]


def test_pool_and_window_claims_read_the_trend():
    cells, comp, runs = _paper_cells()
    t6 = cells["table"] == 6
    cells.loc[t6, "mean"] = 80.0 - cells.loc[t6, "value"].astype(float) / 100  # falls with the pool
    t5 = (cells["table"] == 5) & (cells["modality"] == "contact_mic")
    cells.loc[t5, "mean"] = 90.0 - 40 * (1 - cells.loc[t5, "value"].astype(float))  # the microphone collapses
    t1 = cells[cells["table"] == 1].set_index(["modality", "value"])["mean"]
    t3 = cells["table"] == 3
    cells.loc[t3, "mean"] = [t1[k] + 1 for k in zip(cells.loc[t3, "modality"], cells.loc[t3, "value"])]
    s = _status(verdicts(cells, comp, runs, "paper", thresholds={}))
    assert _find(s, "far below") == "does not hold"
    assert _find(s, "unlabeled pool") == "does not hold"
    assert _find(s, "short contact windows") == "does not hold"


def test_verdicts_are_inconclusive_on_few_folds_short_budgets_and_tiny_data():
    cells, comp, runs = _paper_cells()
    two = cells.assign(n=2)
    v = verdicts(two, comp, runs, "quick", thresholds={})
    science = v[~v["claim"].str.contains("several hours")]
    assert set(science["status"]) == {"inconclusive"}
    assert science["reason"].str.contains("fewer than 3 folds").all() and set(science["n_folds"]) == {"2"}
    assert science["evidence"].str.contains(r"\[would read: ").all()
    short = cells.assign(epochs=np.where(cells["model"] == "gan", 1.0, np.nan))
    v = verdicts(short, comp, runs, "smoke", thresholds={"gan": 25, "mlp": 40})
    gan_claims = v[v["claim"].str.contains("GAN|%|modality|pool|windows") & ~v["claim"].str.contains("several hours")]
    assert set(gan_claims["status"]) == {"inconclusive"}
    assert gan_claims["reason"].str.contains("gan 1 epochs \\(study threshold 25\\)").all()
    assert (gan_claims["epochs"] == "gan 1").all()
    tiny = cells.assign(labeled_per_material=1.0)
    v = verdicts(tiny, comp, runs, "smoke", thresholds={})
    assert v.loc[v["claim"].str.contains("~90 %"), "reason"].str.contains("data too small").all()


def test_best_modality_and_window_claims_wait_for_the_cells_they_compare_against():
    """With only some rivals or without the longest window, the claims are not read (a
    force+temperature 'best' against one rival, or a loss counted from 0.5 s, would overclaim)."""
    cells, comp, runs = _paper_cells()
    t1 = (cells["table"] == 1) & cells["value"].isin(["1", "2", "4"])
    rivals = t1 & ~cells["modality"].isin(["force_temperature", "force"])
    cells.loc[rivals, ["n", "mean"]] = [0, np.nan]
    t5_long = (cells["table"] == 5) & (cells["modality"] == "force_temperature") & (cells["value"] == "4")
    cells.loc[t5_long, ["n", "mean"]] = [0, np.nan]
    v = verdicts(cells, comp, runs, "paper", thresholds={})
    best = v[v["claim"].str.contains("best modality")].iloc[0]
    assert best["status"] == "not measured" and "1 %: 2 of 7 sets" in best["evidence"], best["evidence"]
    win = v[v["claim"].str.contains("short contact windows")].iloc[0]
    assert win["status"] == "not measured" and "force+temperature 4 s" in win["evidence"], win["evidence"]
    assert "microphone" not in win["evidence"].split(":")[-1]


def test_best_modality_claim_read_at_one_fraction_says_what_that_fraction_shows():
    """Only 1 % has every set: force+temperature behind another set there does not hold (4 %,
    unread, is no evidence for it); ahead of all there, it holds."""
    cells, comp, runs = _paper_cells()
    t1 = cells["table"] == 1
    cells.loc[t1 & cells["value"].isin(["2", "4"]), ["n", "mean"]] = [0, np.nan]
    at1 = t1 & (cells["value"] == "1")
    cells.loc[at1, "mean"] = 60.0
    ft = at1 & (cells["modality"] == "force_temperature")
    cells.loc[ft, "mean"] = 70.0
    cells.loc[at1 & (cells["modality"] == "force_temperature_contact_mic"), "mean"] = 75.0
    def best(c):
        v = verdicts(c, comp, runs, "paper", thresholds={})
        return v[v["claim"].str.contains("best modality")].iloc[0]

    behind = best(cells)
    assert behind["status"] == "does not hold", behind["evidence"]
    assert "1 %: 70.0 vs best other force_temperature_contact_mic 75.0" in behind["evidence"]
    cells.loc[ft, "mean"] = 80.0
    assert best(cells)["status"] == "holds"


def test_a_window_that_helps_reads_as_a_gain_not_a_double_minus():
    # As on the simulator: the microphone is better at 0.2 s than at 1 s; only the two windows of
    # each set that the claim reads are measured.
    cells, comp, runs = _paper_cells()
    t5 = cells["table"] == 5
    keep = t5 & (((cells["modality"] == "force_temperature") & cells["value"].isin(["4", "0.2"]))
                 | ((cells["modality"] == "contact_mic") & cells["value"].isin(["1", "0.2"])))
    cells.loc[t5 & ~keep, ["n", "mean"]] = [0, np.nan]
    at = {("force_temperature", "4"): 94.5, ("force_temperature", "0.2"): 81.9,
          ("contact_mic", "1"): 93.8, ("contact_mic", "0.2"): 97.0}
    for (m, w), mean in at.items():
        cells.loc[t5 & (cells["modality"] == m) & (cells["value"] == w), "mean"] = mean
    v = verdicts(cells, comp, runs, "paper", thresholds={})
    row = v[v["claim"].str.contains("short contact windows")].iloc[0]
    assert row["status"] == "holds"
    assert "0.2 s: force+temperature -12.6, microphone +3.2 points" in row["evidence"], row["evidence"]
    assert "--" not in row["evidence"] and row["paper"] == "0.2 s: -6.7 vs -1.5"
