"""Progress for long work: grid point n/N, fold k/K and an epoch bar with an ETA.

On a terminal the epoch bar redraws in place; when output is a log (CI, SLURM), it prints a
few plain lines per fold instead, so logs stay readable.
"""
from __future__ import annotations

import os
import sys
import time


def _fmt(seconds: float) -> str:
    seconds = max(0, int(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


def grid_prefix() -> str:
    """`[grid n/N] ` inside a sweep (the job number and total the launcher exported), else ''."""
    num = os.environ.get("MRBENCH_GRID_NUM")
    total = os.environ.get("MRBENCH_GRID_TOTAL")
    return f"[grid {int(num) + 1}/{total}] " if num is not None and total else ""


class Progress:
    """Prints where a grid point is; `epoch_callback` plugs into the neural models' fit."""

    def __init__(self, label: str, n_folds: int, stream=None, interactive: bool | None = None,
                 numbers: list[int] | None = None, total: int | None = None, stacked: bool = False):
        """`n_folds` folds to fit now; `numbers` (1-based) and `total` name them among all the
        point's folds when some were kept from an earlier attempt (fold 3/3 fitted, 1-2 kept).
        `stacked`: the folds train together as one stacked model (`batch_folds`), so each epoch
        advances all of them and the ETA must not count them one after the other."""
        self.label = label
        self.n_folds = n_folds
        self.numbers = list(numbers) if numbers is not None else list(range(1, n_folds + 1))
        self.total = n_folds if total is None else total
        self.stacked = bool(stacked) and n_folds > 1
        self.stream = stream or sys.stderr
        self.interactive = self.stream.isatty() if interactive is None else interactive
        self.fold = 0
        self.t0 = time.perf_counter()
        self._fold_t0 = self.t0
        self._last_line = 0.0
        self.prefix = grid_prefix()

    def _write(self, text: str, end: str = "\n") -> None:
        self.stream.write(text + end)
        self.stream.flush()

    def _fold_name(self, k: int) -> str:
        return f"fold {self.numbers[k]}/{self.total}"

    def _epoch_name(self) -> str:
        if self.stacked:
            return f"folds {','.join(map(str, self.numbers))}/{self.total} stacked"
        return self._fold_name(self.fold)

    def start(self) -> None:
        kept = self.total - self.n_folds
        self._write(f"{self.prefix}{self.label}: {self.total} fold(s)"
                    + (f", {kept} kept from an earlier attempt, {self.n_folds} to fit" if kept else "")
                    + (f", {self.n_folds} trained together as one stacked model" if self.stacked else ""))

    def kept_fold(self, number: int, accuracy: float, run_id: str) -> None:
        self._write(f"{self.prefix}fold {number}/{self.total} accuracy {100 * accuracy:.1f} % "
                    f"(kept: fitted by the unfinished run {run_id})")

    def start_fold(self, k: int) -> None:
        self.fold = k
        self._fold_t0 = time.perf_counter()

    def epoch_callback(self, epoch: int, n_epochs: int, logs: dict | None = None) -> None:
        """Called by a model after each epoch (1-based `epoch`)."""
        now = time.perf_counter()
        elapsed = now - self.t0
        # Work done and to do, in folds' worth; stacked folds all stand at this epoch, as one fit.
        done, whole = (epoch / n_epochs, 1) if self.stacked else (self.fold + epoch / n_epochs, self.n_folds)
        eta = elapsed / done * (whole - done) if done else 0.0
        width = 24
        filled = int(width * epoch / n_epochs)
        extra = ""
        if logs:
            extra = " " + " ".join(f"{k}={v:.3g}" for k, v in logs.items() if isinstance(v, float))
        line = (f"{self.prefix}{self._epoch_name()} epoch {epoch}/{n_epochs} "
                f"[{'#' * filled}{'.' * (width - filled)}] ETA {_fmt(eta)}{extra}")
        if self.interactive:
            self._write("\r" + line[:150].ljust(150), end="")
            if epoch == n_epochs:
                self._write("")
        elif epoch == n_epochs or now - self._last_line > 30:
            self._last_line = now
            self._write(line)

    def worker_callback(self, k: int) -> "WorkerEpochLog":
        """An epoch callback for fold k (0-based) fitted in another process (fold_jobs > 1)."""
        return WorkerEpochLog(self.prefix, self.numbers[k] - 1, self.total)

    def end_fold(self, accuracy: float, seconds: float | None = None) -> None:
        """`seconds`: the fold's own time where it ran beside others (else since start_fold)."""
        now = time.perf_counter()
        done = self.fold + 1
        # Stacked folds finished training together: only their predictions are left.
        eta = 0.0 if self.stacked else (now - self.t0) / done * (self.n_folds - done)
        took = now - self._fold_t0 if seconds is None else seconds
        self._write(f"{self.prefix}{self._fold_name(self.fold)} accuracy {100 * accuracy:.1f} % "
                    f"({took:.1f} s, ETA {_fmt(eta)})")


class WorkerEpochLog:
    """Epoch lines from a fold fitted in a worker process: plain lines on the worker's stderr
    (the parent's log), one per `interval` seconds and at the last epoch, with the fold's ETA.
    Picklable (holds no stream), so it travels to joblib's workers with the fold's task."""

    def __init__(self, prefix: str, k: int, n_folds: int, interval: float = 30.0):
        self.prefix, self.k, self.n_folds, self.interval = prefix, k, n_folds, interval
        self._first = self._last = None

    def __call__(self, epoch: int, n_epochs: int, logs: dict | None = None) -> None:
        now = time.perf_counter()
        if self._first is None:
            self._first, self._first_epoch = now, epoch
        if epoch != n_epochs and self._last is not None and now - self._last < self.interval:
            return
        self._last = now
        done = epoch - self._first_epoch
        eta = (now - self._first) / done * (n_epochs - epoch) if done else None
        sys.stderr.write(f"{self.prefix}fold {self.k + 1}/{self.n_folds} epoch {epoch}/{n_epochs} "
                         f"(in a worker) fold ETA {'--:--' if eta is None else _fmt(eta)}\n")
        sys.stderr.flush()
