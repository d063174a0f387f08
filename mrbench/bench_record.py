"""What `make bench` measured on this CPU (reports/bench.json), for choices that depend on the
machine: the default thread count (mrbench.threads) and whether folds train as one stacked
model on CPU (mrbench.evaluation.batching_applies). A record from another CPU is ignored."""
from __future__ import annotations

import json
import os
from pathlib import Path

from mrbench.cpu import model_name

DEFAULT = Path(__file__).resolve().parents[1] / "reports" / "bench.json"
USEFUL_SPEEDUP = 1.1  # a route must be this much faster than the plain one to be taken


def path() -> Path:
    return Path(os.environ.get("MRBENCH_BENCH_RECORD", DEFAULT))


def load(record: Path | None = None) -> tuple[dict | None, str]:
    """(the record, '') or (None, why there is none usable)."""
    try:
        res = json.loads(Path(record or path()).read_text())
    except (OSError, ValueError):
        return None, "no bench record (make bench writes one)"
    if res.get("machine", {}).get("cpu") != model_name() or res.get("device", "cpu") != "cpu":
        return None, "bench record from another machine"
    return res, ""


def stacking_gain(fold_batching: dict) -> float:
    """Per-model speed-up of stacked folds over one model at a time, from one precision's
    `fold_batching` entry of a bench result."""
    return fold_batching["single_ms_per_iter"] / fold_batching["stacked_ms_per_model_iter"]


def stacking_pays(precision: str, record: Path | None = None) -> tuple[bool, str]:
    """Whether the bench found folds stacked into one model faster per model than one model at
    a time (one thread, this precision) on this CPU."""
    res, why = load(record)
    if res is None:
        return False, why
    fb = res.get("fold_batching", {}).get(precision)
    if not fb:
        return False, f"bench record without a stacked-folds measurement for {precision}"
    gain = stacking_gain(fb)
    return gain >= USEFUL_SPEEDUP, f"bench: stacked folds {gain:.2f}x per model ({precision})"
