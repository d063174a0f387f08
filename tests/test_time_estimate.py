"""The first time estimate: feature widths computed without data, siblings scaled by width."""
from __future__ import annotations

import pytest

from mrbench.data.simulator import simulate
from mrbench.data.windows import cut_windows
from mrbench.features import MODALITIES, features
from mrbench.time_estimate import (CompletedFold, Estimate, FinishedRun, best, describe, estimate, feature_width,
                                   from_completed)


@pytest.fixture(scope="module")
def raw():
    return simulate(objects_per_material=1, touches_per_object=2, seed=0)


@pytest.mark.parametrize("ft, mic", [(4.0, 0.2), (0.5, 1.0), (0.1, 0.05), (3.0, 0.7)])
def test_width_is_the_feature_matrix_width(raw, ft, mic):
    w = cut_windows(raw, ft, mic)
    for modality in MODALITIES:
        assert feature_width(modality, ft, mic) == features(w, modality).shape[1], modality


def test_same_width_is_taken_as_it_is_and_averaged():
    runs = [FinishedRun(60.0, 1200, "4|None"), FinishedRun(120.0, 1200, "4|None"), FinishedRun(10.0, 150, "100|None")]
    assert estimate(runs, 1200, "4|None", n_folds=3) == Estimate(4.5, 2, "")


def test_between_widths_interpolates():
    runs = [FinishedRun(60.0, 150, "100|None"), FinishedRun(300.0, 3632, "100|None")]
    e = estimate(runs, 1200, "100|None", n_folds=1)
    assert e.how == "interpolated between 150 and 3,632 features"
    assert e.minutes == pytest.approx((60 + 240 * (1200 - 150) / (3632 - 150)) / 60)


def test_beyond_the_widest_scales_in_proportion_and_below_the_narrowest_does_not_shrink():
    runs = [FinishedRun(60.0, 1200, "8|None"), FinishedRun(600.0, 3632, "8|None")]
    above = estimate(runs, 12032, "8|None", n_folds=3)
    assert above.how == "scaled by width from 3,632 features" and above.n_runs == 2
    assert above.minutes == pytest.approx(3 * 600 * 12032 / 3632 / 60)
    below = estimate(runs, 150, "8|None", n_folds=3)
    assert below.how == "at most: the time at 1,200 features" and below.minutes == pytest.approx(3)


@pytest.mark.parametrize("at_1, at_2", [(620.0, 600.0), (3.4, 5.9)])  # GAN-like: flat in the fraction; MLP-like: grows
def test_a_width_run_only_at_other_labels_is_carried_over_by_their_ratio(at_1, at_2):
    # All three modalities ran at 1 %; at 2 % only force+temperature has: the 2 % time at 3,632 is
    # the 1 % time there times the 2 %/1 % ratio at 1,200, not 1,200's time scaled by width.
    runs = [FinishedRun(at_1, 1200, "1|None"), FinishedRun(1166.0, 3632, "1|None"), FinishedRun(at_2, 1200, "2|None")]
    e = estimate(runs, 3632, "2|None", n_folds=3)
    assert e.minutes == pytest.approx(3 * 1166.0 * at_2 / at_1 / 60)
    assert e.n_runs == 3
    assert e.how == "carried over from 1 % labeled at 3,632 features by the ratio at the widths both ran"


def test_several_other_label_sets_are_averaged_and_unlabeled_pools_named():
    runs = [FinishedRun(100.0, 1200, "4|None"), FinishedRun(200.0, 1200, "4|0"), FinishedRun(800.0, 3632, "4|0"),
            FinishedRun(50.0, 1200, "1|None"), FinishedRun(300.0, 3632, "1|None"),
            FinishedRun(40.0, 1200, "100|None"), FinishedRun(120.0, 3632, "100|None")]
    e = estimate(runs, 3632, "4|None", n_folds=1)
    assert e.minutes == pytest.approx((800.0 * 100 / 200 + 300.0 * 100 / 50 + 120.0 * 100 / 40) / 3 / 60)
    assert e.how.startswith("carried over from 1 % labeled, 4 % labeled with 0 unlabeled per class, 100 % labeled at 3,632")


def test_other_labels_without_a_shared_width_leave_the_width_scaling():
    runs = [FinishedRun(1166.0, 3632, "1|None"), FinishedRun(600.0, 1200, "2|None")]
    assert estimate(runs, 3632, "2|None", n_folds=1).how == "scaled by width from 1,200 features"
    runs = [FinishedRun(60.0, 1200, "2|None")]  # and a width the labels ran is never carried over
    assert estimate(runs + [FinishedRun(999.0, 1200, "1|None")], 1200, "2|None", n_folds=1) == Estimate(1.0, 1, "")


def test_other_labels_give_no_estimate():
    assert estimate([FinishedRun(60.0, 1200, "100|None")], 1200, "4|None", n_folds=3) is None
    assert estimate([FinishedRun(60.0, 1200, "4|0")], 1200, "4|960", n_folds=3) is None


@pytest.mark.parametrize("folds, workers, rounds", [(3, 1, 3), (3, 2, 2), (6, 2, 3), (2, 8, 1)])
def test_fold_workers_run_folds_in_rounds(folds, workers, rounds):
    e = estimate([FinishedRun(60.0, 1200, "4|None")], 1200, "4|None", n_folds=folds, workers=workers)
    assert e.minutes == pytest.approx(rounds)


def test_description_names_its_source():
    assert describe(None, 1).startswith("no estimate yet")
    assert describe(Estimate(58.04, 1, "scaled by width from 1,200 features"), 2) == (
        "estimated 58.0 min (from 1 finished run(s) in the store, scaled by width from 1,200 features; 2 fold workers)")
    assert describe(Estimate(3.0, 2), 1) == "estimated 3.0 min (from 2 finished run(s) in the store)"
    assert describe(Estimate(0.25, 1), 1) == "estimated 15 s (from 1 finished run(s) in the store)"


def test_a_protocols_first_cell_at_new_labels_is_carried_over_by_another_protocols_ratio():
    # Table 3 at 1 % with only its 4 % point run: the leave-one-object-out 4 % time times the
    # 1 %/4 % ratio the 6-fold runs show at the same width.
    runs = [FinishedRun(730.0, 1200, "4|None", "loo"), FinishedRun(670.0, 1200, "4|None", "kfold6"),
            FinishedRun(620.0, 1200, "1|None", "kfold6")]
    e = estimate(runs, 1200, "1|None", n_folds=6, protocol="loo")
    assert e.minutes == pytest.approx(6 * 730.0 * 620.0 / 670.0 / 60)
    assert e.n_runs == 3
    assert e.how == "carried over from 4 % labeled at 1,200 features by the ratio they show under kfold6"


def test_a_protocols_very_first_cell_takes_another_protocols_time_per_fold():
    runs = [FinishedRun(600.0, 1200, "4|None", "kfold6"), FinishedRun(1800.0, 3632, "4|None", "kfold6")]
    e = estimate(runs, 1200, "4|None", n_folds=6, protocol="loo")
    assert e == Estimate(60.0, 2, "per fold as under kfold6")
    wider = estimate(runs, 12032, "4|None", n_folds=1, protocol="loo")
    assert wider.how == "per fold as under kfold6, scaled by width from 3,632 features"


def test_the_protocols_own_runs_come_before_another_protocols():
    runs = [FinishedRun(730.0, 1200, "4|None", "loo"), FinishedRun(100.0, 3632, "4|None", "kfold6")]
    e = estimate(runs, 3632, "4|None", n_folds=1, protocol="loo")
    assert e.how == "scaled by width from 1,200 features" and e.n_runs == 1
    assert estimate(runs, 1200, "4|None", n_folds=1, protocol="loo") == Estimate(730.0 / 60, 1, "")


def test_this_cpus_runs_come_first_and_an_estimate_from_other_cpus_names_them():
    fast, slow = "AMD EPYC 7B13 [none]", "Intel(R) Xeon(R) Processor @ 2.00GHz [none]"
    runs = [FinishedRun(600.0, 1200, "4|None", "kfold6", fast), FinishedRun(1200.0, 1200, "4|None", "kfold6", slow)]
    assert estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6", cpu=slow) == Estimate(20.0, 1, "")
    assert estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6", cpu=fast) == Estimate(10.0, 1, "")
    # This CPU ran only other labels: every run is used, and the words say whose times they are.
    elsewhere = estimate(runs + [FinishedRun(50.0, 1200, "1|None", "kfold6", "Mine [amx]")], 1200, "4|None",
                         n_folds=1, protocol="kfold6", cpu="Mine [amx]")
    assert elsewhere.minutes == pytest.approx(15.0) and elsewhere.other_cpus == (fast, slow)
    assert describe(elsewhere, 1).endswith(
        f"(from 2 finished run(s) in the store; measured on other CPUs ({fast}, {slow}): this one may take another time)")
    # Runs from before the tag: no CPU recorded, and said so.
    old = estimate([FinishedRun(600.0, 1200, "4|None", "kfold6")], 1200, "4|None", n_folds=1, protocol="kfold6",
                   cpu=slow)
    assert old.other_cpus == ("an unrecorded CPU",)
    # No CPU given (a caller that does not know it): all runs, nothing said.
    assert estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6") == Estimate(15.0, 2, "")


def test_this_precisions_runs_come_first_and_an_estimate_from_the_other_says_so():
    """A float32 point is not estimated from bf16 runs (about two thirds of its time) while float32
    runs give an estimate; within a precision, this CPU's runs still come first."""
    cpu, other = "AMD EPYC [avx512_bf16]", "Intel(R) Xeon(R) [amx]"
    runs = [FinishedRun(600.0, 1200, "4|None", "kfold6", cpu, "float32"),
            FinishedRun(400.0, 1200, "4|None", "kfold6", cpu, "bfloat16"),
            FinishedRun(300.0, 1200, "4|None", "kfold6", other, "bfloat16")]
    f32 = estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6", cpu=cpu, precision="float32")
    assert f32 == Estimate(10.0, 1, "")
    bf16 = estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6", cpu=cpu, precision="bfloat16")
    assert bf16.minutes == pytest.approx(400 / 60) and not bf16.other_cpus and not bf16.other_precisions
    bf16_there = estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6", cpu=other, precision="bfloat16")
    assert bf16_there == Estimate(5.0, 1, "")
    # Only bf16 runs for these labels: all runs are used, and the words name the precision used.
    only_bf16 = [r for r in runs if r.precision == "bfloat16"]
    guess = estimate(only_bf16, 1200, "4|None", n_folds=1, protocol="kfold6", cpu=cpu, precision="float32")
    assert guess.minutes == pytest.approx(400 / 60) and guess.other_precisions == ("bfloat16",)
    assert "measured in bfloat16, not this point's precision" in describe(guess, 1)
    # A model without a precision (the SVM) matches every run.
    svm = estimate(runs, 1200, "4|None", n_folds=1, protocol="kfold6")
    assert svm.minutes == pytest.approx(1300 / 3 / 60) and svm.n_runs == 3 and not svm.other_precisions


def test_a_resumed_point_is_timed_by_its_own_completed_folds_on_this_cpu_first():
    done = [CompletedFold(0, 4800.0, "here"), CompletedFold(1, 3000.0, "there"), CompletedFold(2, 5400.0, "here")]
    mine = from_completed(done, n_folds=2, cpu="here")
    assert mine == Estimate(2 * 5100.0 / 60, 2, own_folds=True)  # this CPU's two folds, averaged
    assert from_completed(done, n_folds=3, workers=2, cpu="here").minutes == pytest.approx(2 * 5100.0 / 60)  # 2 rounds
    assert from_completed(done, n_folds=0, cpu="here").minutes == 0
    elsewhere = from_completed(done[1:2], n_folds=2, cpu="here")
    assert elsewhere.minutes == pytest.approx(100.0) and elsewhere.other_cpus == ("there",)
    assert from_completed([CompletedFold(0, 60.0)], 1, cpu="here").other_cpus == ("an unrecorded CPU",)
    assert from_completed([], 2, cpu="here") is None
    assert "from 2 fold(s) its unfinished earlier attempt(s) completed)" in describe(mine, 1)


def test_own_folds_and_sibling_runs_are_ranked_by_where_they_were_measured():
    own_here, own_there = Estimate(160.0, 1, own_folds=True), Estimate(160.0, 1, other_cpus=("x",), own_folds=True)
    sib_here, sib_there = Estimate(55.0, 29), Estimate(55.0, 29, other_cpus=("x",))
    assert best(own_here, sib_here) is own_here
    assert best(own_there, sib_here) is sib_here  # the same key timed elsewhere < siblings timed here
    assert best(own_there, sib_there) is own_there  # both elsewhere: the same key wins
    assert best(None, sib_there) is sib_there and best(own_there, None) is own_there and best(None, None) is None
