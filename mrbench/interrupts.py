"""Ctrl-C and `kill` end a sweep the same way, and neither cuts a store write in half.

A background job (`cmd &`, `nohup`, a scheduler) is stopped with SIGTERM, and its SIGINT is
often ignored; Python's default for SIGTERM ends the process on the spot, leaving its grid
point RUNNING until a later sweep reads it as a process that died. `terminate_as_interrupt()`
turns SIGTERM into `Terminated`, a KeyboardInterrupt, so the runner records the point KILLED
exactly as for Ctrl-C.

A stop signal that lands while a grid point is being claimed leaves a RUNNING run that no
`except KeyboardInterrupt` ever closes (the claim has not returned yet); one that lands while
a finished point is being written can turn a result already stored into KILLED. Inside
`held_interrupts()` the signal is noted and delivered once the block has ended, with whatever
disposition it had before.

Python swallows an exception raised where it cannot propagate (a weakref callback run by the
garbage collector, a `__del__`): a stop signal that lands there is printed as "Exception
ignored" and lost, and the sweep trains on. Inside `terminate_as_interrupt()` such a swallowed
stop is sent again, to be raised where the program runs.
"""
from __future__ import annotations

import contextlib
import signal
import sys
import threading
import time

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
STOPPED = {130: "interrupted", 143: "terminated (SIGTERM)"}  # a stopped command's exit status -> its words


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Python raises KeyboardInterrupt for SIGINT."""


def _raise_terminated(signum, frame):
    raise Terminated(f"terminated ({signal.Signals(signum).name})")


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _send_again(signum: int, main_thread_id: int) -> None:
    time.sleep(0.01)  # let the main thread leave the place that swallowed it
    signal.pthread_kill(main_thread_id, signum)


@contextlib.contextmanager
def _swallowed_stops_sent_again():
    """A Ctrl-C or `Terminated` that Python could only report as ignored is delivered again, from
    a helper thread, so that the main thread raises it at its next step; any other ignored
    exception goes to the hook that was there before."""
    previous = sys.unraisablehook
    main_thread_id = threading.main_thread().ident

    def hook(unraisable):
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            return previous(unraisable)
        signum = signal.SIGTERM if isinstance(unraisable.exc_value, Terminated) else signal.SIGINT
        threading.Thread(target=_send_again, args=(signum, main_thread_id), daemon=True).start()

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous


@contextlib.contextmanager
def terminate_as_interrupt():
    """Within the block, SIGTERM raises `Terminated` (main thread, and only where SIGTERM has
    Python's default disposition: a handler someone else installed is left alone), and a stop
    that lands where Python would swallow it is raised again."""
    if not _main_thread():
        yield
        return
    with _swallowed_stops_sent_again():
        if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            yield
            return
        signal.signal(signal.SIGTERM, _raise_terminated)
        try:
            yield
        finally:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


def exit_status(stop: BaseException) -> int:
    """A stopped command's exit status, as a shell reports a signal: 143 for SIGTERM, 130 for Ctrl-C."""
    return 143 if isinstance(stop, Terminated) else 130


def recorded_reason(stop: BaseException) -> str:
    """How a point stopped, as the store records it: "terminated (SIGTERM)" or "interrupted (SIGINT)"."""
    return STOPPED[143] if isinstance(stop, Terminated) else f"{STOPPED[130]} (SIGINT)"


@contextlib.contextmanager
def held_interrupts():
    """Delay SIGINT and SIGTERM until the block ends (main thread only: signals are delivered there)."""
    if not _main_thread():
        yield
        return
    # A disposition installed from C reads as None: there is nothing to put back, so leave it alone.
    held = [s for s in STOP_SIGNALS if signal.getsignal(s) is not None]
    pending: list[int] = []
    previous = {s: signal.signal(s, lambda signum, frame: pending.append(signum)) for s in held}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(pending):  # delivered as it would have been: an exception, the default, or nothing
            signal.raise_signal(s)
