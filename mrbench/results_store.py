"""The results store as the runner sees it: look up, claim, record, fail, kill.

The runner never calls MLflow itself; it talks to a `ResultsStore`. `mrbench.mlflow_store`
is the implementation behind it (SQLite file or tracking server). Another backend (a
database of your own, a dry run) implements these few methods.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol


class StoreError(RuntimeError):
    """The store itself is unusable (corrupt, unwritable, unreachable): not a grid point's
    failure. The message names the store URI and the fix."""


@dataclass
class Finished:
    """A grid point already done: its run and per-fold accuracies."""

    run_id: str
    name: str
    accuracies: list[float] = field(default_factory=list)


@dataclass
class Busy:
    """A grid point another live process is running now."""

    run_id: str
    where: str


@dataclass
class Claim:
    """This process owns the grid point: it alone runs it and records it in `run_id`."""

    run_id: str
    key: str
    name: str


class ResultsStore(Protocol):
    uri: str

    def check(self) -> None:
        """Raise `StoreError` if the store cannot be read and written (before any work)."""

    def lookup(self, key: str) -> Finished | Busy | None:
        """The finished (or live running) run of `key`, if any; no side effects but closing
        runs whose process died."""

    def finished_runs(self, keys: list[str]) -> dict:
        """{key: its finished run (MLflow's `Run`: `.info.run_id`, `.data.tags`)} for those of
        `keys` that have one, in one query (`make tables` skips finished sweeps, `published
        restore` skips present points)."""

    def finished_fold_times(self, tags: dict[str, str]) -> list:
        """`time_estimate.FinishedRun`s of finished runs with these tag values (optional: a store
        without it gives no first time estimate)."""

    def claim(self, key: str, name: str, tags: dict[str, str], params: dict[str, str],
              force: bool = False) -> Claim | Finished | Busy:
        """Atomically become the one process that runs `key`, or learn who did."""

    def record_fold(self, claim: Claim, fold: dict, history: list[dict], detail: dict | None = None,
                    kept_from: str | None = None) -> None:
        """Record one evaluated fold (metrics, curves) under the claim; `detail` (JSON: test
        rows, predictions) lets a rerun keep it, `kept_from` names the attempt it was kept from."""

    def earlier_folds(self, key: str) -> list[tuple[str, object]]:
        """(run id, fold detail) of folds that unfinished earlier attempts at `key` completed,
        newest first (optional: a store without it makes every rerun fit every fold)."""

    def completed_folds(self, keys: list[str]) -> dict[str, list]:
        """{key: seconds and CPU of each fold its unfinished earlier attempts completed}
        (`time_estimate.CompletedFold`s) for those of `keys` that have any (optional: without it
        a resumed point is estimated from other runs only)."""

    def finish(self, claim: Claim, metrics: dict[str, float], artifacts: list[Path]) -> None:
        """Close the claim as FINISHED with summary metrics and artifact files."""

    def fail(self, claim: Claim, reason: str) -> None:
        """Close the claim (and its fold runs) as FAILED with the reason."""

    def kill(self, claim: Claim, reason: str) -> None:
        """Close the claim (and its fold runs) as KILLED: it will be rerun."""

    def add_table(self, run_id: str, table: int) -> None:
        """Note that a finished run also fills `table` (a reused grid point)."""
