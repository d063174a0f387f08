"""Projected wall time of a profile: every training of the six tables, counted from conf/.

The sweeps of ``conf/experiment/table*.yaml`` and the budgets of ``conf/profile/*.yaml`` give
each training's model, protocol, width and sizes; each is scaled from the bench's measured
seconds at 1,200 features by its FLOPs. With several workers the grid points are packed as
`make tables` launches them (in grid order, each to the first free worker, one table after the
other), so a table that ends on one long point is not projected as if it split evenly; a
published store (``--check``) tells how far each projected point was from its measured time.
"""
from __future__ import annotations

import functools
import heapq
import math

from benchmarks.flops import PAPER, flops_per_iteration, mlp_flops
from mrbench.time_estimate import feature_width


def grid_trainings(profile: str) -> list[dict]:
    """Copies of `_grid_trainings` (composing the grid takes seconds; conf/ is fixed in a process)."""
    return [dict(j) for j in _grid_trainings(profile)]


@functools.lru_cache(maxsize=None)
def _grid_trainings(profile: str) -> tuple[dict, ...]:
    """Every model training of the six tables under a profile: model, protocol, width, sizes.

    The grid points come from `mrbench.grid` (the same enumeration `make tables` launches),
    each with its composed config: model and its epochs after the profile's budget, protocol
    and folds evaluated; sizes are the full data set's (7,200 touches, 72 objects).
    """
    from mrbench import grid
    from mrbench.runner import run_name

    folds_of = {"kfold6": (6, 6000, 1200), "loo": (72, 7100, 100)}
    jobs = []
    for table in grid.TABLES:
        for point in grid.table_points(table, profile):
            cfg = point.cfg
            n_folds, n_train, n_test = folds_of[cfg.protocol.name]
            cap = cfg.protocol.max_folds or (cfg.profile.max_folds or {}).get(cfg.protocol.name)
            pct = float(cfg.labeled_pct)
            jobs.append(dict(table=table, model=point.model_name, name=run_name(cfg, point.model_name), folds=min(n_folds, cap or n_folds),
                             n_features=feature_width(cfg.modality.name, float(cfg.ft_seconds), float(cfg.mic_seconds)),
                             n_train=n_train, n_test=n_test, n_labeled=min(n_train, 6 * int(10 * pct)),
                             epochs=int(cfg.model.get("epochs", 100) or 100)))
    return tuple(jobs)


def two_process_rates(one_s: float, pair_s: float, mlp_s: float, svm_coef: float) -> dict:
    """One process's rates while two run, from the bench: `pair_s` is seconds per model-iteration
    of the pair (two models' iterations per 2 x pair_s), the MLP slowed as the GAN is."""
    per_process = 2 * pair_s
    return {"gan": per_process, "mlp": mlp_s * per_process / one_s, "svm": svm_coef}


def makespan(durations, workers: int) -> float:
    """Wall time of jobs handed out in order, each to the first free worker (joblib's dispatch)."""
    free = [0.0] * max(1, int(workers))
    for d in durations:
        heapq.heappush(free, heapq.heappop(free) + d)
    return max(free)


def point_seconds(job: dict, gan_s: float, mlp_s: float, svm_coef: float, shape=PAPER) -> float:
    """Seconds of one grid point (all its folds, one after another in one worker).

    GAN: epochs x floor(n_train / 50) iterations x (s/iter at 1,200 features) x FLOPs(width) /
    FLOPs(1,200). MLP: epochs x ceil(n_labeled / 20) batches, same scaling. SVM: fit + predict
    ~ svm_coef x width x n_labeled x (n_labeled + n_test), an upper bound fitted on random labels
    (every row a support vector).
    """
    if job["model"] == "gan":
        it = job["epochs"] * (job["n_train"] // shape["batch"])
        s = it * gan_s * flops_per_iteration(**{**shape, "n_features": job["n_features"]}) / flops_per_iteration(**shape)
    elif job["model"] == "mlp":
        it = job["epochs"] * math.ceil(job["n_labeled"] / 20)
        s = it * mlp_s * mlp_flops(job["n_features"], shape) / mlp_flops(1200, shape)
    else:
        s = svm_coef * job["n_features"] * job["n_labeled"] * (job["n_labeled"] + job["n_test"])
    return s * job["folds"]


def project(profile: str, gan_s_per_iter_1200: float, mlp_s_per_iter_1200: float,
            svm_coef: float, shape=PAPER, workers: int = 1, jobs: list[dict] | None = None) -> dict:
    """Projected seconds of a profile's six tables on this machine.

    The rates are one process's while `workers` processes run at once (with 1: the serial
    rates). ``total_seconds`` is the work spread evenly over the workers (a lower bound);
    ``wall_seconds`` packs each table's grid points as `make tables` launches them, tables one
    after the other (``wall_seconds_by_table``).
    """
    jobs = grid_trainings(profile) if jobs is None else jobs
    totals = {"gan": 0.0, "mlp": 0.0, "svm": 0.0}
    counts = {"gan": 0, "mlp": 0, "svm": 0}
    per_table: dict[int, list[float]] = {}
    for j in jobs:
        s = point_seconds(j, gan_s_per_iter_1200, mlp_s_per_iter_1200, svm_coef, shape)
        totals[j["model"]] += s / workers
        counts[j["model"]] += j["folds"]
        per_table.setdefault(j["table"], []).append(s)
    by_table = {t: sum(d) / workers for t, d in per_table.items()}
    wall_by_table = {t: makespan(d, workers) for t, d in per_table.items()}
    return {"trainings": counts, "seconds": totals, "total_seconds": sum(totals.values()),
            "seconds_by_table": by_table, "workers": workers,
            "wall_seconds_by_table": wall_by_table, "wall_seconds": sum(wall_by_table.values())}


def measured_points(folder) -> list[dict]:
    """Published grid points (docs/results/<profile>-<source>/): run name, table, model, wall
    seconds (the runner's `wall_time`), start and end (epoch ms), read through the published
    format's own checks; points without a wall time are left out."""
    from pathlib import Path

    from mrbench.published import read_entry
    from mrbench.tracking import CPU_TAG

    out = []
    for path in sorted(Path(folder).glob("*.json")):
        e = read_entry(path)
        wall = e.metrics.get("wall_time")
        if not wall:
            continue
        seconds = float(wall[-1][1])
        out.append({"name": e.run_name, "table": int(e.tags["table"]), "model": e.tags["model"],
                    "seconds": seconds, "start": e.start_time, "end": e.start_time + 1e3 * seconds,
                    "cpu": e.tags.get(CPU_TAG, "?")})
    return out


def busy_seconds(intervals) -> float:
    """Seconds during which at least one of the (start, end) intervals runs: a table's wall time
    even when it was built in several runs hours apart (the idle gaps between them left out)."""
    total, reach = 0.0, float("-inf")
    for start, end in sorted(intervals):
        if end > reach:
            total += end - max(start, reach)
            reach = end
    return total


def check(profile: str, folder, rates: dict, workers: int) -> list[str]:
    """Lines comparing each published point's measured wall time with its projection, per model
    and per table (a table whole in the folder also gets its measured span, the time with at least
    one of its points running, against the packed projection)."""
    jobs = {j["name"]: j for j in grid_trainings(profile)}
    got = [m for m in measured_points(folder) if m["name"] in jobs]
    lines = [f"{len(got)} published points of {profile} in {folder} "
             f"(CPU: {', '.join(sorted({m['cpu'] for m in got})) or '-'})"]
    ratios: dict[str, list[float]] = {}
    for m in got:
        p = point_seconds(jobs[m["name"]], rates["gan"], rates["mlp"], rates["svm"])
        ratios.setdefault(m["model"], []).append(m["seconds"] / p if p else float("nan"))
    for model, r in sorted(ratios.items()):
        r = sorted(r)
        lines.append(f"  {model}: measured / projected per point, median {r[len(r) // 2]:.2f} "
                     f"(range {r[0]:.2f}-{r[-1]:.2f}, {len(r)} points)")
    for table in sorted({m["table"] for m in got}):
        in_table = [j for j in jobs.values() if j["table"] == table]
        mine = [m for m in got if m["table"] == table]
        if len(mine) < len(in_table):
            lines.append(f"  table {table}: {len(mine)} of {len(in_table)} points published, no span")
            continue
        span = busy_seconds((m["start"], m["end"]) for m in mine) / 1e3
        proj = project(profile, rates["gan"], rates["mlp"], rates["svm"], workers=workers, jobs=in_table)
        lines.append(f"  table {table}: measured span {span / 60:.1f} min (time with a point running); projected, packed "
                     f"{proj['wall_seconds'] / 60:.1f} min, spread evenly {proj['total_seconds'] / 60:.1f} min")
    return lines


def main(argv=None) -> int:
    """`python -m benchmarks.projection`: the profiles' projected hours from a saved bench record
    (reports/bench.json: per-model times of two single-thread processes, float32), with the grid
    and budgets as `conf/` has them now; the SVM's coefficient from the record, else timed now
    (a few seconds)."""
    import argparse
    import json
    from pathlib import Path

    from benchmarks import workers
    from benchmarks.machine import cpu_label

    ap = argparse.ArgumentParser(prog="python -m benchmarks.projection", description=main.__doc__.split("\n")[0])
    ap.add_argument("--bench", default=str(workers.ROOT / "reports" / "bench.json"))
    ap.add_argument("--check", metavar="FOLDER", help="compare with the measured points published in "
                    "FOLDER (e.g. docs/results/quick-simulated)")
    a = ap.parse_args(argv)
    if not Path(a.bench).is_file():
        raise SystemExit(f"benchmarks.projection: no bench record at {a.bench}; run `make bench` first "
                         "(it writes reports/bench.json) or pass --bench PATH")
    r = json.loads(Path(a.bench).read_text())
    svm_coef = r.get("svm_seconds_coefficient") or 0.0
    if not svm_coef:  # a record from before the bench kept it, or one run with --no-svm: time it now
        svm_coef = workers.svm_coefficient()
    rates = two_process_rates(r["variants"]["optimised_float32"]["ms_per_iteration"] / 1e3,
                              r["throughput_float32"]["two_processes_one_thread_ms_per_model_iter"] / 1e3,
                              r["mlp_ms_per_iteration_1200"] / 1e3, svm_coef)
    print(f"bench record {a.bench}: {cpu_label(r['machine'])}, {r['machine']['date']}; two single-thread processes")
    for profile in ("quick", "paper"):
        p = project(profile, rates["gan"], rates["mlp"], rates["svm"], workers=2)
        tables = ", ".join(f"table {t} {s / 3600:.1f} h" for t, s in sorted(p["wall_seconds_by_table"].items()))
        print(f"{profile}: {p['wall_seconds'] / 3600:.1f} h packed as launched ({tables}); "
              f"{p['total_seconds'] / 3600:.1f} h spread evenly; trainings {p['trainings']}")
    if a.check:
        profile = Path(a.check).resolve().name.rsplit("-", 1)[0]  # <profile>-<source>, as `make publish` names it
        print("\n".join(check(profile, a.check, rates, 2)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
