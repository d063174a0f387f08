"""The bf16 settlement: bfloat16 twins of float32 GAN points at the quick budget, paired fold by fold.

bf16 may become a default only if, on the simulator, it changes no result beyond noise: the GAN
at the `quick` budget on 4 cells x all 6 folds x 2 seeds, paired against float32, with the
95 % interval of the mean paired difference inside +-1 point (`benchmarks/compare_runs.py`
says which interval, and why not the Nadeau-Bengio corrected one).
The cells are table 1's (6-fold cross-validation, all 6 folds: `profile.max_folds.kfold6=6`,
where `quick` runs 3) at labeled fractions and modalities without the microphone, whose 2-3x
larger input would triple the cost. Leave-one-object-out folds would be cheaper to pair with the
published table-3 points but test one object each: their accuracies move by tens of points
between any two trainings, far too noisy for a +-1 point answer. Every point goes to the
experiment `precision_check`, which no table reads.

Every point is an ordinary grid point, so the study resumes where it stopped: a finished point is
found in the store and skipped. Work takes hours, so it spreads over machines and sessions:
float32 halves run anywhere, bf16 halves only where the CPU has bf16 matmuls (AMX or
avx512_bf16; elsewhere torch emulates them ~10x slower). Publish with `python -m
mrbench.published export --profile quick --experiment precision_check`; `run` restores that folder
into the store before it starts (a fresh checkout: `restore` with the same arguments, then `compare`).

    python -m benchmarks.precision_study run [--precision float32|bfloat16|both] [--stop-after HH:MM]
    python -m benchmarks.precision_study compare
    python -m benchmarks.precision_study check     # does conf/profile/quick.yaml follow the verdict?

The verdict decides `quick`'s GAN precision: until every cell x seed is paired over all 6 folds it
stays float32; then `auto` (bf16 where the CPU has bf16 matmuls) if the interval is inside +-1
point, float32 if not. `check` (and a test on the published points) fails when the profile says
otherwise.
"""
from __future__ import annotations

import argparse
import datetime as dt
import os
import subprocess
import sys
from pathlib import Path

import mrbench.telemetry_off  # noqa: F401  (before MLflow: its telemetry stays off)

ROOT = Path(__file__).resolve().parents[1]
CELLS = (("force_temperature", 4), ("force_temperature", 50), ("force", 16), ("temperature", 100))
SEEDS = (0, 1)
STUDY_EXPERIMENT = "precision_check"


Point = tuple[int, str, int, str]  # seed, modality, labeled %, precision


def points(precision: str) -> list[Point]:
    """The study's grid points in the order that completes pairs soonest: seed 0 first, each
    cell's float32 before its bf16 twin."""
    wanted = ("float32", "bfloat16") if precision == "both" else (precision,)
    return [(seed, modality, pct, p) for seed in SEEDS for modality, pct in CELLS for p in wanted]


def command(point: Point, jobs: int) -> list[str]:
    """The point's `python -m mrbench` command line: folds in `jobs` single-thread processes,
    one fold at a time each (how a point runs does not enter its store key)."""
    seed, modality, pct, precision = point
    return [sys.executable, "-m", "mrbench", "+experiment=table1", f"modality={modality}",
            f"labeled_pct={pct}", f"seed={seed}", "profile=quick", "profile.max_folds.kfold6=6",
            f"model.precision={precision}", f"experiment_name={STUDY_EXPERIMENT}", "threads=1",
            f"fold_jobs={jobs}", "batch_folds=false"]


def verdict(pairs, margin: float = 1.0) -> str:
    """'incomplete' (some cell x seed lacks a pair over all 6 folds), 'holds' (the plain 95 %
    interval of the pooled paired difference is inside +-margin) or 'fails'."""
    import numpy as np

    from benchmarks.compare_runs import interval

    if len(pairs) < len(CELLS) * len(SEEDS) or any(len(q.a) < 6 for q in pairs):
        return "incomplete"
    lo, hi = interval(100 * np.concatenate([q.b - q.a for q in pairs]), ratio=0.0)
    return "holds" if -margin <= lo and hi <= margin else "fails"


def precision_for(outcome: str) -> str:
    """The GAN precision `quick` must name after this study outcome."""
    return "auto" if outcome == "holds" else "float32"


def profile_precision(profile: str = "quick") -> str:
    """The GAN precision the profile sets (`model_params.gan.precision`; the model's default,
    float32, when it sets none)."""
    from mrbench.make_tables import profile_gan_precision

    return profile_gan_precision(profile)


def check(client) -> int:
    """0 when quick's GAN precision follows the study's verdict on the store's points, else 1."""
    from benchmarks.compare_runs import collect

    try:
        _, pairs = collect(client, [STUDY_EXPERIMENT], "model.precision", "float32")
    except SystemExit:  # fewer than two precisions in the store: nothing pairs yet
        pairs = []
    outcome, have = verdict(pairs), profile_precision()
    want = precision_for(outcome)
    print(f"precision study: {outcome} ({len(pairs)} of {len(CELLS) * len(SEEDS)} cell x seed pairs); quick's GAN "
          f"precision is {have}, the verdict asks for {want}")
    if have != want:
        print(f"fix: set profile.model_params.gan.precision: {want} in conf/profile/quick.yaml")
        return 1
    return 0


def clock(text: str) -> tuple[int, int]:
    """'HH:MM' (UTC) as (hour, minute); argparse's type for --stop-after (`deadline` dates it)."""
    try:
        hh, mm = (int(x) for x in text.split(":"))
        dt.time(hh, mm)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a time of day as HH:MM, e.g. 18:25") from None
    return hh, mm


def deadline(stop_after: tuple[int, int], start: dt.datetime) -> dt.datetime:
    """The first HH:MM UTC at or after `start`: a study begun at 23:30 with --stop-after 00:30
    stops after midnight, and one begun at 21:47 with 23:40 must not start points at 00:13
    (comparing clock readings did: 00:13 is "before" 23:40)."""
    at = start.replace(hour=stop_after[0], minute=stop_after[1], second=0, microsecond=0)
    return at if at >= start.replace(second=0, microsecond=0) else at + dt.timedelta(days=1)


def _now() -> dt.datetime:
    return dt.datetime.now(dt.timezone.utc)


def run(precision: str, jobs: int, stop_after: tuple[int, int] | None, bf16_path: str,
        launch=subprocess.call) -> int:
    """Run the study's points in order; returns how many were launched."""
    todo = points(precision)
    if bf16_path == "none" and any(t[3] == "bfloat16" for t in todo):
        print("this CPU has no bf16 matmuls (bf16 path none): its bfloat16 would be emulated ~10x slower, so "
              "only the float32 halves run here; run --precision bfloat16 on a CPU with avx512_bf16 or AMX")
        todo = [t for t in todo if t[3] == "float32"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    stop_at = deadline(stop_after, _now()) if stop_after is not None else None
    launched = 0
    for i, point in enumerate(todo, 1):
        if stop_at is not None and _now() > stop_at:
            print(f"stop-after {stop_after[0]:02d}:{stop_after[1]:02d} UTC reached: {len(todo) - i + 1} point(s) "
                  "not started")
            break
        seed, modality, pct, half = point
        print(f"== precision study {i}/{len(todo)}: seed {seed}, {modality} {pct} % labeled, {half}",
              flush=True)
        rc = launch(command(point, jobs), cwd=ROOT, env=env)
        launched += 1
        if rc != 0:
            print(f"the point exited with {rc}; the study goes on with the next")
    return launched


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run (or skip, when finished) the study's grid points")
    r.add_argument("--precision", choices=("float32", "bfloat16", "both"), default="both")
    r.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="fold processes per point")
    r.add_argument("--no-published", action="store_true",
                   help="do not restore docs/results/precision_check-quick-simulated/ into the store first")
    r.add_argument("--stop-after", type=clock,
                   help="HH:MM UTC, its next occurrence: start no point after it (a session's end)")
    sub.add_parser("compare", help="pair the finished points and print the difference and its interval")
    c = sub.add_parser("check", help="does quick's GAN precision follow the verdict on the store's points?")
    c.add_argument("--store", default="sqlite:///mlruns/mlflow.db")
    args = ap.parse_args(argv)
    if args.cmd == "check":
        from mlflow import MlflowClient

        return check(MlflowClient(args.store))
    if args.cmd == "compare":
        from benchmarks import compare_runs

        return compare_runs.main(["--experiment", STUDY_EXPERIMENT, "--param", "model.precision",
                                  "--baseline", "float32"])
    from mrbench.cpu import bf16_path

    if not args.no_published:  # as `make tables` does: nothing already measured is trained again
        from mrbench import published

        rc = published.main(["restore", "--profile", "quick", "--experiment", STUDY_EXPERIMENT])
        if rc:
            return rc
    run(args.precision, args.jobs, args.stop_after, bf16_path())
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
