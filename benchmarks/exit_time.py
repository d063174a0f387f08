"""`python -m benchmarks.exit_time`: seconds from a command's last line to its exit, with and
without `mrbench.quick_exit` (the interpreter's teardown collections over what a grid point imports).

Three things to time (`--what`, default all):
- `imports`: a bare interpreter holding a grid point's imports (no store, no data);
- `point`: one smoke grid point through `python -m mrbench` (the SVM, rerun with `force=true`);
- `sweep`: a two-point smoke sweep on the joblib launcher with two workers, whose command waits
  for its workers' exit after its "sweep done" line.
"Without" sets `MRBENCH_FULL_TEARDOWN=1`, so the same commands run with Python's own teardown.
"""
from __future__ import annotations

import argparse
import collections
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mrbench.quick_exit import FULL_TEARDOWN

# What `python -m mrbench` holds by the time a grid point is recorded (the runner's imports, the store).
PROGRAM = ("import torch, mlflow, mrbench.runner, mrbench.mlflow_store, mrbench.run_artifacts\n"
           "from mrbench.quick_exit import skip_exit_collections; skip_exit_collections()\n"
           "print('last line', flush=True)\n")
POINT = ["profile=smoke", "model=svm", "force=true"]
SWEEP = ["profile=smoke", "model=svm", "labeled_pct=4,100", "force=true", "hydra/launcher=joblib",
         "hydra.launcher.n_jobs=2"]


def _commands(home: Path) -> dict[str, tuple[list[str], str]]:
    """what -> (argv, the text of its last line)."""
    cli, cache = [sys.executable, "-m", "mrbench"], f"cache_dir={home}/cache"
    return {"imports": ([sys.executable, "-c", PROGRAM], "last line"),
            "point": ([*cli, cache, *POINT, f"hydra.run.dir={home}/run"], "logged to"),
            "sweep": ([*cli, "-m", cache, *SWEEP, f"hydra.sweep.dir={home}/sweep"], "sweep done")}


def seconds_after_last_line(argv: list[str], last: str, env: dict) -> float:
    """Runs `argv` and times from the line containing `last` to the process's exit."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    t0, tail = None, collections.deque(maxlen=20)  # the last lines, for the error message
    for line in proc.stdout:
        tail.append(line)
        if last in line:
            t0 = time.perf_counter()
    proc.wait()
    if proc.returncode != 0 or t0 is None:
        raise SystemExit(f"exit_time: {' '.join(argv[:4])} ... failed (status {proc.returncode}):\n{''.join(tail)}")
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--what", choices=["imports", "point", "sweep", "all"], default="all")
    a = ap.parse_args(argv)
    whats = ["imports", "point", "sweep"] if a.what == "all" else [a.what]
    with tempfile.TemporaryDirectory(prefix="mrbench-exit-") as tmp:
        home = Path(tmp)
        (home / "mlruns").mkdir()
        base = dict(os.environ, MRBENCH_HOME=str(home), MLFLOW_TRACKING_URI=f"sqlite:///{home}/mlruns/mlflow.db",
                    PYTHONUNBUFFERED="1")
        base.pop("MRBENCH_EXPERIMENT_ID", None)
        modes = {"without": dict(base, **{FULL_TEARDOWN: "1"}), "with": dict(base, **{FULL_TEARDOWN: "0"})}
        for what in whats:
            cmd, last = _commands(home)[what]
            if what != "imports":
                seconds_after_last_line(cmd, last, modes["with"])  # creates the store and the feature cache
            runs = {mode: [] for mode in modes}
            for _ in range(a.repeats):  # interleaved, so a change in the machine's load hits both alike
                for mode, env in modes.items():
                    runs[mode].append(seconds_after_last_line(cmd, last, env))
            for mode, times in runs.items():
                print(f"{what}: {mode} quick_exit: last line to exit {statistics.median(times):.2f} s median "
                      f"({', '.join(f'{t:.2f}' for t in times)})", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
