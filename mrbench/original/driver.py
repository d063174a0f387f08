"""Py3 side of the driver: hand one fold to the original in its own interpreter, read its answer.

The fold's arrays go to a temporary folder as .npy files; ``call_original.py`` (ours) runs in the
user's Python 2.7 environment, imports their module from their clone and calls their function
once; its last ``MRBENCH_RESULT`` line is parsed here. A crash, a timeout or a missing answer
raises RuntimeError with the tail of the child's stderr.
"""
from __future__ import annotations

import json
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from mrbench.original.locate import child_env

SCRIPT = Path(__file__).with_name("call_original.py")
PREFIX = "MRBENCH_RESULT "


def write_fold(folder: Path, X_train, y_train, X_test, y_test) -> None:
    """Raw features (float64, as their code loaded them) and integer labels, one file each."""
    for name, a, dtype in (("X_train", X_train, np.float64), ("X_test", X_test, np.float64),
                           ("y_train", y_train, np.int64), ("y_test", y_test, np.int64)):
        np.save(folder / f"{name}.npy", np.ascontiguousarray(a, dtype=dtype), allow_pickle=False)


def parse_result(stdout: str) -> dict | None:
    """The child's answer: the last line starting with the prefix (their code may print too)."""
    for line in reversed(stdout.splitlines()):
        if line.startswith(PREFIX):
            return json.loads(line[len(PREFIX):])
    return None


def _tail(text: str, lines: int = 20) -> str:
    return "\n".join((text or "").strip().splitlines()[-lines:])


def call_original(clone: Path, python: str, module: str, function: str, X_train, y_train,
                  X_test, y_test, kwargs: dict, *, seed: int | None = None,
                  timeout: float | None = None, threads: int | None = None) -> dict:
    """Run ``module.function(None, None, trainTestSets=[...], **kwargs)`` in the clone; returns
    the child's JSON (``error`` = their test error, ``seconds`` = the call, ``runs``)."""
    with tempfile.TemporaryDirectory(prefix="mrbench-original-") as tmp:
        write_fold(Path(tmp), X_train, y_train, X_test, y_test)
        cmd = [python, str(SCRIPT), str(clone), module, function, tmp, json.dumps(kwargs),
               "none" if seed is None else str(int(seed))]
        try:
            proc = subprocess.run(cmd, cwd=clone, env=child_env(threads), capture_output=True,
                                  text=True, timeout=timeout)
        except subprocess.TimeoutExpired as e:
            err = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else e.stderr
            raise RuntimeError(f"the original's {module}.{function} ran past {timeout} s "
                               f"(model timeout); its stderr ended:\n{_tail(err)}") from None
    result = parse_result(proc.stdout)
    if proc.returncode != 0 or result is None:
        raise RuntimeError(
            f"the original's {module}.{function} failed (exit {proc.returncode}) in {clone} "
            f"with {python}; its stderr ended:\n{_tail(proc.stderr) or _tail(proc.stdout)}")
    return result
