"""Paired per-fold comparison of grid points that differ in one parameter, from the MLflow store.

Grid points that share everything but ``--param`` (e.g. ``model.precision``) are paired fold by
fold (the folds are the same: same seed, same protocol), and the difference of the accuracies is
tested with a paired t-test. Example, the bfloat16 check quoted in the README:

    python -m mrbench -m model=gan model.precision=float32,bfloat16 seed=0,1 \\
        modality=force_temperature labeled_pct=10 profile=quick profile.model_params.gan.epochs=10 \\
        profile.max_folds.kfold6=6 experiment_name=precision_check \\
        hydra/launcher=joblib hydra.launcher.n_jobs=2 threads=1 fold_jobs=1
    python benchmarks/compare_runs.py --experiment precision_check --param model.precision

The bf16 settlement the speed issue asks for (4 cells x all 6 folds x 2 seeds at the quick
budget; bf16 may become a default only if the corrected 95 % interval is inside +-1 point):

    python -m mrbench -m model=gan model.precision=float32,bfloat16 seed=0,1 \\
        modality=force_temperature,contact_mic,force_temperature_contact_mic labeled_pct=4,100 \\
        profile=quick profile.max_folds.kfold6=6 experiment_name=precision_check \\
        hydra/launcher=joblib hydra.launcher.n_jobs=2 threads=1 fold_jobs=1
    python benchmarks/compare_runs.py --experiment precision_check --param model.precision
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", required=True)
    ap.add_argument("--param", required=True, help="the parameter that differs, e.g. model.precision")
    ap.add_argument("--store", default="sqlite:///mlruns/mlflow.db")
    ap.add_argument("--margin", type=float, default=1.0, help="points the interval must stay within")
    args = ap.parse_args(argv)
    from mlflow import MlflowClient
    from scipy.stats import ttest_rel

    client = MlflowClient(args.store)
    exp = client.get_experiment_by_name(args.experiment)
    if exp is None:
        sys.exit(f"no experiment {args.experiment!r} in {args.store}")
    runs = client.search_runs([exp.experiment_id], "tags.`mrbench.run_kind` = 'grid_point' "
                              "and attributes.status = 'FINISHED'")
    groups: dict = defaultdict(dict)
    ignore = {args.param, "n_folds"}
    for run in runs:
        p = run.data.params
        if args.param not in p:
            continue
        rest = tuple(sorted((k, v) for k, v in p.items() if k not in ignore))
        hist = sorted(client.get_metric_history(run.info.run_id, "fold_accuracy"),
                      key=lambda m: m.step)
        groups[rest][p[args.param]] = np.array([m.value for m in hist])
    values = sorted({v for g in groups.values() for v in g})
    if len(values) != 2:
        sys.exit(f"need exactly two values of {args.param}; found {values}")
    a, b = values
    xs, ys = [], []
    for g in groups.values():
        if a in g and b in g and len(g[a]) == len(g[b]):
            xs.append(g[a])
            ys.append(g[b])
    if not xs:
        sys.exit("no grid points pair up")
    x, y = np.concatenate(xs), np.concatenate(ys)
    d = 100 * (y - x)
    lo, hi = _interval(d, ratio=0.0)
    clo, chi = _interval(d, ratio=1 / 5)
    print(f"{len(xs)} grid point pairs, {len(x)} folds: {args.param}={a}: {100 * x.mean():.2f} %, "
          f"{b}: {100 * y.mean():.2f} %, {b} - {a} = {d.mean():+.2f} points "
          f"(paired t-test p = {ttest_rel(y, x).pvalue:.3f}); 95 % interval {lo:+.2f} to {hi:+.2f} "
          f"(Nadeau-Bengio corrected, 6-fold: {clo:+.2f} to {chi:+.2f})")
    inside = -args.margin <= clo and chi <= args.margin
    print(f"{'within' if inside else 'NOT within'} +-{args.margin:g} points (corrected interval)")
    return 0


def _interval(d: np.ndarray, ratio: float, level: float = 0.95) -> tuple[float, float]:
    """t-interval of the mean paired difference; `ratio` = n_test / n_train inflates the
    variance for overlapping training folds (0: the plain paired interval)."""
    from scipy import stats

    n = len(d)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * np.sqrt((1 / n + ratio) * d.var(ddof=1))
    return d.mean() - half, d.mean() + half


if __name__ == "__main__":
    sys.exit(main())
