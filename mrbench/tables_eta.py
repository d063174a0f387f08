"""How long the rest of `make tables` should take, said before its sweeps and before each table.

A quick `make tables` is a job of hours to days, so it says up front what is left: every pending
grid point gets the runner's own first estimate (`time_estimate.estimate` over the store's
finished runs of its model and profile, this CPU's runs first: published points count too; a point
resumed from an unfinished attempt counts only its folds left, timed by the folds that attempt
completed where they ran on this CPU: `time_estimate.best`), the
points of each sweep are dealt, in the sweep's order, to whichever of the launcher's workers is
free first (as joblib hands them out), and sweeps and tables run one after another. A point no
finished run can estimate is counted, never guessed. It is a first figure: each point's plan line
and its epoch ETA say more as the sweeps run.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Callable, Iterable

from mrbench import time_estimate

PROTOCOL_FOLDS = {"kfold6": 6}  # leave-one-object-out: one fold per object


@dataclass(frozen=True)
class Eta:
    """Estimated minutes for `n_estimated` of `n_points` points (the others have no estimate)."""

    minutes: float = 0.0
    n_points: int = 0
    n_estimated: int = 0
    other_cpus: bool = False  # some estimate rests on runs measured on other CPUs only

    def __add__(self, other: Eta) -> Eta:
        return Eta(self.minutes + other.minutes, self.n_points + other.n_points,
                   self.n_estimated + other.n_estimated, self.other_cpus or other.other_cpus)

    def describe(self, lead: str = "estimated ") -> str:
        """e.g. 'estimated 5.2 h', 'estimated 40 min for 3 of its 4 points (1 without ...)'."""
        if not self.n_points:
            return "nothing to run"
        if not self.n_estimated:
            return "no estimate yet (no finished run like its points in the store)"
        text = f"{lead}{duration(self.minutes)}"
        if self.n_estimated < self.n_points:
            missing = self.n_points - self.n_estimated
            text += (f" for {self.n_estimated} of its {self.n_points} points ({missing} without a finished run "
                     "like it in the store)")
        if self.other_cpus:
            text += " (partly from runs on other CPUs)"
        return text


def duration(minutes: float) -> str:
    return f"{minutes:.0f} min" if minutes < 60 else f"{minutes / 60:.1f} h"


def launcher_workers(overrides: Iterable[str]) -> int:
    """Points a sweep runs at once: Hydra's joblib `n_jobs`, else one (the basic launcher)."""
    from mrbench import overrides as overrides_of

    n_jobs = overrides_of.value_of(overrides, "hydra.launcher.n_jobs")
    try:
        return max(1, int(n_jobs or 1))
    except ValueError:  # an interpolation, say: Hydra resolves it, the estimate assumes one
        return 1


def n_folds(cfg) -> int | None:
    """Folds the runner will evaluate: the protocol's, cut to `runner.max_folds_of`; None for
    leave-one-object-out on files whose objects are not known before loading them."""
    from mrbench.runner import max_folds_of

    cap = max_folds_of(cfg)
    total = PROTOCOL_FOLDS.get(cfg.protocol.name)
    if total is None and cfg.data.source == "simulated":
        total = 6 * int(cfg.data.objects_per_material)  # one fold per object
    if total is None:
        return int(cap) if cap else None
    return min(total, int(cap)) if cap else total


def fold_workers(cfg) -> int:
    """Fold processes per point (`make tables` sets `fold_jobs=1`): `time_estimate.fold_processes`."""
    return time_estimate.fold_processes(cfg.get("fold_jobs", 1))


def point_estimate(point, runs: list, cpu: str, done: list = ()) -> time_estimate.Estimate | None:
    """The runner's first estimate for one grid point (`grid.GridPoint`), from `runs` and the
    folds its unfinished attempts completed (`done`: `time_estimate.CompletedFold`s)."""
    cfg = point.cfg
    folds = n_folds(cfg)
    if folds is None:
        return None
    left = max(0, folds - len(done))
    width = time_estimate.feature_width(cfg.modality.name, float(cfg.ft_seconds), float(cfg.mic_seconds))
    labels = time_estimate.labels_of_config(cfg)
    siblings = time_estimate.estimate(runs, width, labels, left, fold_workers(cfg), protocol=cfg.protocol.name,
                                      cpu=cpu, precision=time_estimate.precision_of_config(cfg))
    return time_estimate.best(time_estimate.from_completed(done, left, fold_workers(cfg), cpu), siblings)


def makespan(minutes: list[float], workers: int) -> float:
    """Minutes until the last job ends when each, in order, goes to the worker free first."""
    free_at = [0.0] * max(1, workers)
    for m in minutes:
        heapq.heappush(free_at, heapq.heappop(free_at) + m)
    return max(free_at)


def sweeps_eta(groups: list[list], workers: int, runs_for: Callable[[str, str], list], cpu: str,
               done: dict[str, list] | None = None) -> Eta:
    """The estimate for sweeps run one after another, each a list of grid points for `workers`;
    `done`: {key: completed folds} of resumed points. A point without an estimate takes no
    worker time here (so a sweep with some is a floor)."""
    total, done = Eta(), done or {}
    for points in groups:
        found = [point_estimate(p, runs_for(p.model_name, str(p.cfg.profile.name)), cpu, done.get(p.key, []))
                 for p in points]
        known = [e for e in found if e is not None]
        total = total + Eta(makespan([e.minutes for e in known], workers), len(points), len(known),
                            any(e.other_cpus for e in known))
    return total


def store_completed(store, points: list) -> dict[str, list]:
    """{key: completed folds} of those `points` that resume an unfinished attempt, from one store
    query (`completed_folds`); a store that cannot say gives none."""
    try:
        return store.completed_folds([p.key for p in points if p.key])
    except Exception:
        return {}


def store_runs(store) -> Callable[[str, str], list]:
    """`runs_for(model, profile)`: the store's finished runs of that model and profile, asked
    once each; a store that cannot say gives none (an estimate never stops `make tables`)."""
    cache: dict[tuple[str, str], list] = {}

    def runs_for(model: str, profile: str) -> list:
        if (model, profile) not in cache:
            try:
                cache[model, profile] = store.finished_fold_times({"model": model, "profile": profile}, max_runs=1000)
            except Exception:
                cache[model, profile] = []
        return cache[model, profile]

    return runs_for
