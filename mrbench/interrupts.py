"""Hold Ctrl-C across a store write that must not be cut in half.

A SIGINT that lands while a grid point is being claimed leaves a RUNNING run that no
`except KeyboardInterrupt` ever closes (the claim has not returned yet); the next sweep then
reads it as a process that died. One that lands while a finished point is being written can
turn a result already stored into KILLED. Inside `held_interrupts()` the signal is noted and
delivered once the block has ended, with whatever disposition SIGINT had before.
"""
from __future__ import annotations

import contextlib
import signal
import threading


@contextlib.contextmanager
def held_interrupts():
    """Delay SIGINT until the block ends (main thread only: signals are delivered there)."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is None:
        yield  # no Python-level handler to put back (installed from C): leave SIGINT alone
        return
    pending: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if pending:  # delivered as it would have been: KeyboardInterrupt, the default kill, or nothing
            signal.raise_signal(signal.SIGINT)
