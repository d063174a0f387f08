"""`python -m benchmarks.exit_time`: seconds from a command's last line to its exit, with and
without `mrbench.quick_exit` (the interpreter's teardown collections over what a grid point imports)."""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

# What `python -m mrbench` holds by the time a grid point is recorded (the runner's imports, the store).
PROGRAM = ("import torch, mlflow, mrbench.runner, mrbench.mlflow_store, mrbench.run_artifacts\n"
           "{freeze}print('last line', flush=True)\n")
FREEZE = "from mrbench.quick_exit import skip_exit_collections; skip_exit_collections()\n"


def seconds_after_last_line(freeze: bool) -> float:
    proc = subprocess.Popen([sys.executable, "-c", PROGRAM.format(freeze=FREEZE if freeze else "")],
                            stdout=subprocess.PIPE, text=True)
    proc.stdout.readline()
    t0 = time.perf_counter()
    proc.wait()
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    runs = {False: [], True: []}
    for _ in range(a.repeats):  # interleaved, so a change in the machine's load hits both alike
        for freeze in runs:
            runs[freeze].append(seconds_after_last_line(freeze))
    for freeze, times in runs.items():
        print(f"{'with' if freeze else 'without'} quick_exit: last line to exit "
              f"{statistics.median(times):.2f} s median ({', '.join(f'{t:.2f}' for t in times)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
