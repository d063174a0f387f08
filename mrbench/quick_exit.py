"""A command ends when its work is written, not seconds later in the interpreter's teardown."""
from __future__ import annotations

import atexit
import gc
import os

FULL_TEARDOWN = "MRBENCH_FULL_TEARDOWN"  # set to 1 for Python's own teardown (e.g. to see ResourceWarnings)

_registered = False


def skip_exit_collections() -> None:
    """At exit, move every live object out of the garbage collector's reach (`gc.freeze`).

    A mrbench command holds hundreds of thousands of objects (torch, MLflow, SQLAlchemy, Hydra,
    pandas); while tearing the modules down Python runs full collections over all of them, after
    every result is already on disk (`python -m benchmarks.exit_time`: 1.9 s -> 0.4 s on a quiet
    2-core Xeon). Call it first thing: exit handlers run last-registered first, so every handler
    registered later (MLflow's, temporary folders', loggers') still runs on a whole interpreter, and
    objects freed by reference counting are freed as before; only reference cycles are left to the OS.
    Once per process: the grid point's own function calls it too, for the launchers' worker
    processes (joblib's), whose teardown the sweep's command otherwise waits for.
    `MRBENCH_FULL_TEARDOWN=1` turns it off (`benchmarks.exit_time` measures both ways).
    """
    global _registered
    if os.environ.get(FULL_TEARDOWN, "") not in ("", "0"):
        return
    if not _registered:
        atexit.register(gc.freeze)
        _registered = True
