"""How many torch threads one run takes when the config leaves `threads` unset.

torch's default (one thread per core) fights whatever else the machine runs: on a busy 2-core
machine one GAN epoch took 43.5 s with the default against 3.7 s with one thread. So the
default is chosen here: the cores the 1-minute load average leaves idle, and no more than the
bench found useful for one process on this CPU (`make bench` records whether a second thread
sped one process up; without a record, every idle core), and never fewer than one. An
OMP_NUM_THREADS in the environment (a batch scheduler's, or yours) is taken as it is.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mrbench import bench_record


@dataclass(frozen=True)
class ThreadChoice:
    threads: int
    why: str


def bench_limit(record: Path | None = None, cores: int | None = None) -> tuple[int | None, str]:
    """Threads worth giving one process per the bench on this CPU, or None without a record."""
    cores = cores or os.cpu_count() or 1
    res, why = bench_record.load(record)
    if res is None:
        return None, why
    one = res.get("variants", {}).get("optimised_float32", {}).get("ms_per_iteration")
    two = res.get("throughput_float32", {}).get("one_process_two_threads_ms_per_iter")
    if not one or not two:
        return None, "bench record without a two-thread measurement"
    if one / two >= bench_record.USEFUL_SPEEDUP:
        return cores, f"bench: 2 threads {one / two:.2f}x faster than 1"
    return 1, f"bench: a second thread gave {one / two:.2f}x"


def choose(cores: int | None = None, load: float | None = None, record: Path | None = None,
           env: dict | None = None) -> ThreadChoice:
    env = os.environ if env is None else env
    if str(env.get("OMP_NUM_THREADS", "")).isdigit() and int(env["OMP_NUM_THREADS"]) >= 1:
        return ThreadChoice(int(env["OMP_NUM_THREADS"]), "OMP_NUM_THREADS is set")  # the scheduler's or user's
    cores = cores or os.cpu_count() or 1
    if load is None:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 0.0
    idle = max(1, int(cores - round(load)))
    limit, why = bench_limit(record, cores)
    threads = max(1, min(idle, limit or cores))
    return ThreadChoice(threads, f"{cores} cores, load {load:.1f} -> {idle} idle; {why}")
