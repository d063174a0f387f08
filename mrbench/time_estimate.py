"""A grid point's first time estimate, before its first epoch, from finished runs in the store.

A new cell rarely has a finished twin (table 1 alone has 49 cells), but it usually has a sibling
of the same model, protocol, profile and labels at another feature width. A network's step is
dominated by its first layer, so its time grows about linearly with the width (the convergence
study's GAN: 4.2 s per epoch at 1,200 features, 13-15 s at 3,632, 41.7 s at 12,032 on one AMD
EPYC), and the estimate scales the nearest sibling's per-fold time by the width ratio. It is a
rough first figure: the epoch ETA replaces it after one epoch.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import ceil

# Feature width of each modality part for a window of `s` seconds (force: 2 axes at 100 Hz,
# temperature: 100 Hz, microphone: a 128-band mel spectrogram, hop 512 at 48 kHz).
_PART_WIDTH = {
    "force": lambda ft, mic: 2 * round(100 * ft),
    "temperature": lambda ft, mic: round(100 * ft),
    "contact_mic": lambda ft, mic: 128 * (1 + int(round(48000 * mic)) // 512),
}


def feature_width(modality: str, ft_seconds: float = 4.0, mic_seconds: float = 0.2) -> int:
    """Columns of the feature matrix of `modality` (e.g. force_temperature at 4 s: 1,200)."""
    from mrbench.features import modality_parts

    return sum(_PART_WIDTH[p](ft_seconds, mic_seconds) for p in modality_parts(modality))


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
    from_width: int | None  # None: runs of the same width, no scaling


def estimate(runs: list[FinishedRun], width: int, labels: str, n_folds: int, workers: int = 1) -> Estimate | None:
    """Minutes for `n_folds` folds on `workers` fold workers, from the runs with the same labels:
    those of the same width if any, else those of the nearest width, scaled by the width ratio.
    None when no run has the same labels."""
    same = [r for r in runs if r.labels == labels]
    if not same:
        return None
    nearest = min({r.width for r in same}, key=lambda w: (abs(w - width), w))
    used = [r for r in same if r.width == nearest]
    per_fold = sum(r.seconds_per_fold for r in used) / len(used) * width / nearest
    rounds = ceil(n_folds / max(1, min(workers, n_folds)))
    return Estimate(per_fold * rounds / 60, len(used), None if nearest == width else nearest)


def describe(e: Estimate | None, workers: int) -> str:
    """The words after the plan, e.g. 'estimated 58.0 min (from 1 finished run(s) ...)'; seconds
    under a minute."""
    if e is None:
        return "no estimate yet (no finished run of this model, protocol, profile and labels in the store)"
    source = f"{e.n_runs} finished run(s) in the store"
    if e.from_width is not None:
        source += f" at {e.from_width:,} features, scaled by width"
    if workers > 1:
        source += f"; {workers} fold workers"
    amount = f"{e.minutes:.1f} min" if e.minutes >= 1 else f"{e.minutes * 60:.0f} s"
    return f"estimated {amount} (from {source})"
