"""A grid point's first time estimate, before its first epoch, from finished runs in the store.

A new cell rarely has a finished twin (table 1 alone has 49 cells), but it usually has siblings
of the same model, protocol, profile and labels at other feature widths. Time per fold grows with
the width, but not in proportion (the layers after the first cost the same at every width), so the
estimate first looks for runs at this very width with other labels and carries their time over by
the ratio the two label sets show at a width both ran (the GAN's time barely moves with the labeled
fraction, the MLP's grows in proportion to it: the ratio holds either). Failing that, it
interpolates between the siblings' widths, scales in proportion only above the widest (an upper
bound: the fixed part is not scaled away) and takes the narrowest's time as it is below it (also
an upper bound). A protocol's first cell at new labels (table 3's first 1 % point, with only its
4 % point run) is carried over the same way, by the ratio the labels show under another protocol
(6-fold); a protocol's very first cell takes another protocol's time per fold at its labels. It is
a rough first figure: the epoch ETA replaces it after one epoch.

A point resumed from an unfinished attempt has better evidence: the folds that attempt completed
ran this very key (width, labels, epochs, precision), so their seconds per fold, measured on this
CPU, come before any sibling's (`from_completed`, `best`).

Times are of the CPU that measured them (published points come from many machines, and one
2-core CPU can be twice as fast as another): runs measured on this CPU are used when they give an
estimate, and an estimate from other CPUs names them. The same holds for the model's arithmetic
precision (a bfloat16 GAN point takes about two thirds of a float32 one's time where the CPU has
bf16 matmuls): runs of this point's precision come first, and an estimate drawn from the other's
says so.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, replace
from math import ceil
from operator import attrgetter

import numpy as np


def feature_width(modality: str, ft_seconds: float = 4.0, mic_seconds: float = 0.2) -> int:
    """Columns of the feature matrix of `modality` (e.g. force_temperature at 4 s: 1,200), from the
    window and mel settings the features are cut with, without data."""
    from mrbench.data.windows import FT_HZ, MIC_HZ, n_points
    from mrbench.features import MEL, modality_parts

    n_ft = n_points(ft_seconds, FT_HZ)
    width = {"force": 2 * n_ft, "temperature": n_ft,  # force: two axes
             "contact_mic": MEL["n_mels"] * (1 + n_points(mic_seconds, MIC_HZ) // MEL["hop_length"])}  # centred frames
    return sum(width[p] for p in modality_parts(modality))


def labels_of(params: dict[str, str]) -> str:
    """A run's labels as the estimate matches them: labeled fraction and unlabeled pool as
    `tracking.flatten` writes them into params, e.g. "4|None"."""
    return f"{params['labeled_pct']}|{params.get('unlabeled_per_class', 'None')}"


def labels_of_config(cfg) -> str:
    """`labels_of` a grid point's config, before it has params."""
    from mrbench import tracking

    return labels_of(tracking.flatten({"labeled_pct": cfg.labeled_pct, "unlabeled_per_class": cfg.unlabeled_per_class}))


def precision_of_config(cfg) -> str:
    """A grid point's model precision as its run records it (`model.precision`); "" for a model
    without one (the SVM)."""
    return str(cfg.model.get("precision", "") or "")


@dataclass(frozen=True)
class FinishedRun:
    """What the estimate needs of one finished run."""
    seconds_per_fold: float
    width: int
    labels: str  # labeled fraction and unlabeled pool, e.g. "4|None"
    protocol: str = ""  # e.g. "kfold6", "loo"
    cpu: str = ""  # the CPU that measured it (`mrbench.cpu.cpu_summary`, the run's `machine.cpu` tag)
    precision: str = ""  # the model's `precision` param ("float32", "bfloat16"); "" for models without one

    @property
    def place(self) -> tuple[str, int]:
        """Where labels are compared: the same protocol and feature width."""
        return self.protocol, self.width


@dataclass(frozen=True)
class Estimate:
    minutes: float
    n_runs: int
    how: str = ""  # "" for runs of the same width, else how their times were carried over
    other_cpus: tuple[str, ...] = ()  # other CPUs whose runs it draws on (this CPU's alone gave none)
    other_precisions: tuple[str, ...] = ()  # precisions it draws on (this point's alone gave none)
    own_folds: bool = False  # from the point's own completed folds (n_runs counts them), not other runs


@dataclass(frozen=True)
class CompletedFold:
    """A fold that an unfinished earlier attempt at the same key completed (`MlflowStore.completed_folds`)."""
    fold: int  # the fold's index in the protocol
    seconds: float  # fit and predict
    cpu: str = ""  # the attempt's `machine.cpu` tag


def from_run(metrics: dict[str, float], params: dict[str, str], cpu: str = "") -> FinishedRun | None:
    """One finished run's `FinishedRun`; None for a run without the metrics or params it needs."""
    try:
        width = feature_width(params["modality"], float(params["ft_seconds"]), float(params["mic_seconds"]))
        return FinishedRun(metrics["fit_time_mean"] + metrics.get("predict_time_mean", 0.0), width, labels_of(params),
                           params.get("protocol.name", ""), cpu, params.get("model.precision", ""))
    except (KeyError, ValueError):
        return None


def _seconds_at(width: int, by_width: dict[int, float]) -> tuple[float, str]:
    """Per-fold seconds at `width` from the mean seconds at the known widths, and how."""
    known = sorted(by_width)
    if width in by_width:
        return by_width[width], ""
    if width > known[-1]:
        return by_width[known[-1]] * width / known[-1], f"scaled by width from {known[-1]:,} features"
    if width < known[0]:
        return by_width[known[0]], f"at most: the time at {known[0]:,} features"
    i = bisect.bisect(known, width)
    s = float(np.interp(width, known, [by_width[w] for w in known]))
    return s, f"interpolated between {known[i - 1]:,} and {known[i]:,} features"


def _mean_by(runs: list[FinishedRun], where) -> dict:
    """Mean seconds per fold for each value of `where(run)` (a width, or a place)."""
    return {k: float(np.mean([r.seconds_per_fold for r in runs if where(r) == k])) for k in {where(r) for r in runs}}


def _label_words(labels: str) -> str:
    """ "4|None" -> "4 % labeled"; "4|960" -> "4 % labeled with 960 unlabeled per class"."""
    pct, pool = labels.split("|", 1)
    return f"{pct} % labeled" + ("" if pool == "None" else f" with {pool} unlabeled per class")


def _label_order(labels: str) -> tuple[float, str]:
    pct, pool = labels.split("|", 1)
    return float(pct), pool


def _carried_over(runs: list[FinishedRun], place: tuple[str, int], labels: str,
                  same: dict[tuple[str, int], float]) -> tuple[float, int, str] | None:
    """Per-fold seconds at `place` (protocol, width) from other label sets that ran it, each scaled
    by its ratio to `labels` at the places both ran; with the number of runs used and how. None if
    no set qualifies."""
    guesses, used, names, elsewhere = [], 0, [], set()
    for other in sorted({r.labels for r in runs} - {labels}, key=_label_order):
        theirs = [r for r in runs if r.labels == other]
        by_place = _mean_by(theirs, attrgetter("place"))
        shared = sorted(set(by_place) & set(same))
        if place not in by_place or not shared:
            continue
        ratio = float(np.mean([same[p] / by_place[p] for p in shared]))
        guesses.append(by_place[place] * ratio)
        used += sum(r.place in shared or r.place == place for r in theirs)
        names.append(_label_words(other))
        elsewhere |= {p[0] for p in shared if p[0] != place[0]}
    if not guesses:
        return None
    where = f"the ratio they show under {', '.join(sorted(elsewhere))}" if elsewhere else "the ratio at the widths both ran"
    return float(np.mean(guesses)), used, f"carried over from {', '.join(names)} at {place[1]:,} features by {where}"


def estimate(runs: list[FinishedRun], width: int, labels: str, n_folds: int, workers: int = 1,
             protocol: str = "", cpu: str = "", precision: str = "") -> Estimate | None:
    """Minutes for `n_folds` folds of `protocol` in rounds of `workers` fold workers, from the runs
    with the same labels carried over to `width` (see the module docstring): those of `precision`
    if they give one, else all (the estimate then names the precisions); within them, those
    measured on `cpu` if they give one, else all (the estimate then names their CPUs). None when
    no run has those labels under any protocol."""
    def on_this_cpu(some: list[FinishedRun]) -> Estimate | None:
        return _preferring(some, "cpu", cpu, "other_cpus", "an unrecorded CPU",
                           lambda these: _estimate(these, width, labels, n_folds, workers, protocol))

    return _preferring(runs, "precision", precision, "other_precisions", "unrecorded", on_this_cpu)


def _preferring(runs: list, field: str, value: str, names: str, blank: str,
                compute) -> Estimate | None:
    """`compute` over the runs (or completed folds) whose `field` is `value` where that gives an
    estimate, else over all of them, with the other values of `field` (a blank one as `blank`) in
    the estimate's `names`; all runs, nothing named, when `value` is ""."""
    if value:
        found = compute([r for r in runs if getattr(r, field) == value])
        if found is not None:
            return found
    found = compute(runs)
    if found is None or not value:
        return found
    others = {getattr(r, field) or blank for r in runs if getattr(r, field) != value}
    return replace(found, **{names: tuple(sorted(others))})


def _estimate(runs: list[FinishedRun], width: int, labels: str, n_folds: int, workers: int,
              protocol: str) -> Estimate | None:
    mine = [r for r in runs if r.labels == labels]
    if not mine:
        return None
    place = (protocol, width)
    same = _mean_by(mine, attrgetter("place"))
    here = {w: t for (p, w), t in same.items() if p == protocol}
    carried = None if place in same else _carried_over(runs, place, labels, same)
    if carried is not None:
        per_fold, n_others, how = carried
        n_runs = len(mine) + n_others
    elif here:
        (per_fold, how), n_runs = _seconds_at(width, here), sum(r.protocol == protocol for r in mine)
    else:  # these labels never ran under this protocol: another protocol's time per fold
        others = sorted({r.protocol for r in mine})
        by_width = _mean_by(mine, attrgetter("width"))
        per_fold, how = _seconds_at(width, by_width)
        how = f"per fold as under {', '.join(others)}" + (f", {how}" if how else "")
        n_runs = len(mine)
    return Estimate(per_fold * _rounds(n_folds, workers) / 60, n_runs, how)


def fold_processes(setting) -> int:
    """Processes a point's folds are fitted in, from its `fold_jobs` setting: the number when it is
    one; `auto` (or no setting, in older stores) counts as one, which is right for the networks and
    an upper bound for the baselines."""
    choice = str(setting)
    return max(1, int(choice)) if choice.isdigit() else 1


def _rounds(n_folds: int, workers: int) -> int:
    """Rounds of `workers` fold workers that `n_folds` folds take."""
    return ceil(n_folds / max(1, min(workers, n_folds)))


def from_completed(done: list[CompletedFold], n_folds: int, workers: int = 1, cpu: str = "") -> Estimate | None:
    """Minutes for `n_folds` more folds in rounds of `workers`, at the mean time of the folds the
    point's earlier attempts completed: those measured on `cpu` if there are any, else all (the
    estimate then names their CPUs). None without any."""
    def timed(some: list[CompletedFold]) -> Estimate | None:
        if not some:
            return None
        per_fold = float(np.mean([d.seconds for d in some]))
        return Estimate(per_fold * _rounds(n_folds, workers) / 60, len(some), own_folds=True)

    return _preferring(list(done), "cpu", cpu, "other_cpus", "an unrecorded CPU", timed)


def best(own: Estimate | None, siblings: Estimate | None) -> Estimate | None:
    """The better of a point's estimate from its own completed folds and the one from other finished
    runs: its own folds where they were measured on this CPU, else the siblings' where theirs were,
    else its own folds (the same key on another CPU), else the siblings'."""
    for e in (own, siblings):
        if e is not None and not e.other_cpus:
            return e
    return own if own is not None else siblings


def describe(e: Estimate | None, workers: int) -> str:
    """The words after the plan, e.g. 'estimated 58.0 min (from 1 finished run(s) ...)'; seconds
    under a minute."""
    if e is None:
        return "no estimate yet (no finished run of this model, profile and labels in the store)"
    if e.own_folds:
        source = f"{e.n_runs} fold(s) its unfinished earlier attempt(s) completed"
    else:
        source = f"{e.n_runs} finished run(s) in the store" + (f", {e.how}" if e.how else "")
    if workers > 1:
        source += f"; {workers} fold workers"
    if e.other_precisions:
        source += f"; measured in {', '.join(e.other_precisions)}, not this point's precision"
    if e.other_cpus:
        source += f"; measured on other CPUs ({', '.join(e.other_cpus)}): this one may take another time"
    amount = f"{e.minutes:.1f} min" if e.minutes >= 1 else f"{e.minutes * 60:.0f} s"
    return f"estimated {amount} (from {source})"
