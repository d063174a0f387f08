"""A grid point's first time estimate, before its first epoch, from finished runs in the store.

A new cell rarely has a finished twin (table 1 alone has 49 cells), but it usually has siblings
of the same model, protocol, profile and labels at other feature widths. Time per fold grows with
the width, but not in proportion (the layers after the first cost the same at every width), so the
estimate interpolates between the siblings' widths, scales in proportion only above the widest
(an upper bound: the fixed part is not scaled away) and takes the narrowest's time as it is below
it (also an upper bound). It is a rough first figure: the epoch ETA replaces it after one epoch.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
from math import ceil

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


@dataclass(frozen=True)
class FinishedRun:
    """What the estimate needs of one finished run."""
    seconds_per_fold: float
    width: int
    labels: str  # labeled fraction and unlabeled pool, e.g. "4|None"


@dataclass(frozen=True)
class Estimate:
    minutes: float
    n_runs: int
    how: str = ""  # "" for runs of the same width, else how their times were carried over


def from_run(metrics: dict[str, float], params: dict[str, str]) -> FinishedRun | None:
    """One finished run's `FinishedRun`; None for a run without the metrics or params it needs."""
    try:
        width = feature_width(params["modality"], float(params["ft_seconds"]), float(params["mic_seconds"]))
        return FinishedRun(metrics["fit_time_mean"] + metrics.get("predict_time_mean", 0.0), width, labels_of(params))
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


def estimate(runs: list[FinishedRun], width: int, labels: str, n_folds: int, workers: int = 1) -> Estimate | None:
    """Minutes for `n_folds` folds in rounds of `workers` fold workers, from the runs with the same
    labels carried over to `width` (see the module docstring). None when no run has those labels."""
    same = [r for r in runs if r.labels == labels]
    if not same:
        return None
    by_width = {w: float(np.mean([r.seconds_per_fold for r in same if r.width == w])) for w in {r.width for r in same}}
    per_fold, how = _seconds_at(width, by_width)
    rounds = ceil(n_folds / max(1, min(workers, n_folds)))
    return Estimate(per_fold * rounds / 60, len(same), how)


def describe(e: Estimate | None, workers: int) -> str:
    """The words after the plan, e.g. 'estimated 58.0 min (from 1 finished run(s) ...)'; seconds
    under a minute."""
    if e is None:
        return "no estimate yet (no finished run of this model, protocol, profile and labels in the store)"
    source = f"{e.n_runs} finished run(s) in the store" + (f", {e.how}" if e.how else "")
    if workers > 1:
        source += f"; {workers} fold workers"
    amount = f"{e.minutes:.1f} min" if e.minutes >= 1 else f"{e.minutes * 60:.0f} s"
    return f"estimated {amount} (from {source})"
