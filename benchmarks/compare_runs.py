"""Paired per-fold comparison of grid points that differ in one parameter, from the MLflow store.

Grid points that share everything that can change a result but ``--param`` (e.g.
``model.precision``) are paired fold by fold (same seed and protocol, so the same folds), and the
differences of the accuracies are tested with a paired t-test. How a point was run (threads,
fold processes, stacked folds, experiment name: the runner's keyless settings) does not break a
pair, so a point can be paired with one published from another experiment or machine. The
float32-against-float32 control of the bf16 study pairs its 6-fold float32 points with the
tables' 3-fold ones (folds 1, 3 and 6 of the six), run on other machines:

    python benchmarks/compare_runs.py --experiment mrbench --experiment precision_check \
        --param profile.max_folds.kfold6 --baseline 3

The bf16 settlement the speed issue asks for (cells x all 6 folds x 2 seeds at the quick budget;
bf16 may become a default only if the 95 % interval is inside +-1 point) is driven by
`benchmarks/precision_study.py` (`make precision-study`), whose points sit in their own
experiment so that no table ever shows them:

    python benchmarks/compare_runs.py --experiment precision_check --param model.precision --baseline float32

Two intervals are printed. The plain paired t-interval answers the study's question, whether
bf16 changes the results on this data set: given the data, each fold's two trainings are
independent runs, so the fold differences are independent draws. The Nadeau-Bengio corrected one
(variance term n_test / n_train: 1/5 for 6-fold, 1/(objects - 1) leave-one-object-out; the
largest where protocols mix) would generalise to other data sets drawn alike; its half-width
never falls below 1.96 * sqrt(n_test / n_train) * sd of the fold differences however many pairs
there are (0.88 sd at 6-fold), so with run-to-run differences of a few points no precision could
ever pass it at +-1 point, not float32 against itself. `--verdict-on corrected` judges by it anyway.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

import mrbench.telemetry_off  # noqa: F401  (before MLflow: its telemetry stays off)

# Parameters that describe the point's cell in the printed lines, when present.
CELL_PARAMS = ("table", "modality", "labeled_pct", "window_step", "protocol", "seed")


@dataclass
class Pair:
    """One cell's per-fold accuracies under both values of the parameter."""

    cell: str
    a: np.ndarray
    b: np.ndarray
    ratio: float  # n_test / n_train of one fold


def ignored_params(param: str) -> set[str]:
    """What a pair may differ in: the compared parameter, the fold count (a metric's echo) and
    every setting the runner leaves out of a point's store key (how it ran, not what)."""
    from mrbench.runner import NOT_IN_KEY

    return {param, "n_folds", *NOT_IN_KEY}


def _differs_only_in_how(name: str, ignore: set[str]) -> bool:
    # The profile's model_params are other models' budgets; this model's own is in model.*.
    return name in ignore or name.startswith("profile.model_params.")


def fold_ratio(params: dict[str, str], tags: dict[str, str]) -> float:
    """n_test / n_train of one fold of the point's protocol (Nadeau and Bengio, 2003)."""
    protocol = params.get("protocol.name", params.get("protocol", ""))
    if protocol == "loo":
        return 1 / (int(tags.get("data.n_objects", 72)) - 1)
    if protocol.startswith("kfold") and protocol[5:].isdigit():
        return 1 / (int(protocol[5:]) - 1)
    raise SystemExit(f"unknown protocol {protocol!r}: cannot correct the interval for its folds")


def collect(client, experiments: list[str], param: str, baseline: str | None = None) -> tuple[list, list[Pair]]:
    """Finished grid points of `experiments`, grouped by everything but `param`; returns the
    two values of `param` (`baseline`, the one subtracted, first) and one Pair per cell that holds
    both, over the folds both ran (a point's folds are logged by fold index, so a profile's fold
    subset pairs with the full set)."""
    groups: dict = defaultdict(dict)
    ignore = ignored_params(param)
    for name in experiments:
        exp = client.get_experiment_by_name(name)
        if exp is None:
            raise SystemExit(f"no experiment {name!r} in the store")
        runs = client.search_runs([exp.experiment_id], "tags.`mrbench.run_kind` = 'grid_point' "
                                  "and attributes.status = 'FINISHED'", max_results=50000)
        for run in runs:
            p = run.data.params
            if param not in p:
                continue
            rest = tuple(sorted((k, v) for k, v in p.items() if not _differs_only_in_how(k, ignore)))
            folds = {m.step: m.value for m in client.get_metric_history(run.info.run_id, "fold_accuracy")}
            cell = " ".join(f"{k}={p[k]}" for k in CELL_PARAMS if p.get(k, "None") != "None")
            groups[rest].setdefault(p[param], (cell, folds, fold_ratio(p, run.data.tags)))
    values = sorted({v for g in groups.values() for v in g})
    if len(values) != 2:
        raise SystemExit(f"need exactly two values of {param}; found {values}")
    if baseline is not None:
        if baseline not in values:
            raise SystemExit(f"--baseline {baseline} is not a value of {param} in the store ({values})")
        values = [baseline, *(v for v in values if v != baseline)]
    a, b = values
    pairs = []
    for g in groups.values():
        if a in g and b in g:
            common = sorted(set(g[a][1]) & set(g[b][1]))  # fold indices: a 3-fold subset pairs with its 6
            if common:
                pairs.append(Pair(g[a][0], np.array([g[a][1][k] for k in common]),
                                  np.array([g[b][1][k] for k in common]), max(g[a][2], g[b][2])))
    return values, sorted(pairs, key=lambda q: q.cell)


def interval(d: np.ndarray, ratio: float, level: float = 0.95) -> tuple[float, float]:
    """t-interval of the mean paired difference; `ratio` = n_test / n_train inflates the
    variance for overlapping training folds (0: the plain paired interval)."""
    from scipy import stats

    n = len(d)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * np.sqrt((1 / n + ratio) * d.var(ddof=1))
    return d.mean() - half, d.mean() + half


def report(param: str, values: list, pairs: list[Pair], margin: float, verdict_on: str = "plain") -> list[str]:
    """The lines printed: one per cell, then the pooled difference, its intervals and the verdict."""
    from scipy.stats import ttest_rel

    a, b = values
    lines = [f"{q.cell}: {a} {100 * q.a.mean():.2f} %, {b} {100 * q.b.mean():.2f} %, "
             f"{b} - {a} = {100 * (q.b - q.a).mean():+.2f} points over {len(q.a)} folds "
             f"(per fold {', '.join(f'{v:+.1f}' for v in 100 * (q.b - q.a))})" for q in pairs]
    x, y = np.concatenate([q.a for q in pairs]), np.concatenate([q.b for q in pairs])
    d = 100 * (y - x)
    if len(d) < 2:
        return lines + ["one fold pairs up: no interval"]
    ratio = max(q.ratio for q in pairs)
    lo, hi = interval(d, ratio=0.0)
    clo, chi = interval(d, ratio=ratio)
    lines.append(f"{len(pairs)} grid point pairs, {len(x)} folds: {param}={a}: {100 * x.mean():.2f} %, "
                 f"{b}: {100 * y.mean():.2f} %, {b} - {a} = {d.mean():+.2f} points "
                 f"(paired t-test p = {ttest_rel(y, x).pvalue:.3f}); 95 % interval {lo:+.2f} to {hi:+.2f} "
                 f"(Nadeau-Bengio corrected, n_test/n_train {ratio:.3f}: {clo:+.2f} to {chi:+.2f}); "
                 f"fold differences {d.min():+.1f} to {d.max():+.1f}, sd {d.std(ddof=1):.2f}")
    vlo, vhi = (lo, hi) if verdict_on == "plain" else (clo, chi)
    inside = -margin <= vlo and vhi <= margin
    lines.append(f"{'within' if inside else 'NOT within'} +-{margin:g} points ({verdict_on} interval)")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", action="append", required=True,
                    help="an experiment to read; repeat it to pair points across experiments")
    ap.add_argument("--param", required=True, help="the parameter that differs, e.g. model.precision")
    ap.add_argument("--baseline", help="the value subtracted (default: the first in sort order), e.g. float32")
    ap.add_argument("--store", default="sqlite:///mlruns/mlflow.db")
    ap.add_argument("--margin", type=float, default=1.0, help="points the interval must stay within")
    ap.add_argument("--verdict-on", choices=("plain", "corrected"), default="plain",
                    help="the interval the verdict reads (default: plain, given this data set)")
    args = ap.parse_args(argv)
    from mlflow import MlflowClient

    values, pairs = collect(MlflowClient(args.store), args.experiment, args.param, args.baseline)
    if not pairs:
        sys.exit("no grid points pair up")
    print("\n".join(report(args.param, values, pairs, args.margin, args.verdict_on)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
