"""Projected wall time of a profile: every training of the six tables, counted from conf/.

The sweeps of ``conf/experiment/table*.yaml`` and the budgets of ``conf/profile/*.yaml`` give
each training's model, protocol, width and sizes; each is scaled from the bench's measured
seconds at 1,200 features by its FLOPs.
"""
from __future__ import annotations

import math

from benchmarks.flops import PAPER, flops_per_iteration, mlp_flops

def _n_features(modality: str, ft: float = 4.0, mic: float = 0.2) -> int:
    """Feature width: force 2 x 100 ft, temperature 100 ft, mel 128 x (1 + 48000 mic // 512)."""
    from mrbench.features import modality_parts
    size = {"force": 2 * round(100 * ft), "temperature": round(100 * ft),
            "contact_mic": 128 * (1 + int(round(48000 * mic)) // 512)}
    return sum(size[p] for p in modality_parts(modality))


def grid_trainings(profile: str) -> list[dict]:
    """Every model training of the six tables under a profile: model, protocol, width, sizes.

    The grid points come from `mrbench.grid` (the same enumeration `make tables` launches),
    each with its composed config: model and its epochs after the profile's budget, protocol
    and folds evaluated; sizes are the full data set's (7,200 touches, 72 objects).
    """
    from mrbench import grid

    folds_of = {"kfold6": (6, 6000, 1200), "loo": (72, 7100, 100)}
    jobs = []
    for table in grid.TABLES:
        for point in grid.table_points(table, profile):
            cfg = point.cfg
            n_folds, n_train, n_test = folds_of[cfg.protocol.name]
            cap = cfg.protocol.max_folds or (cfg.profile.max_folds or {}).get(cfg.protocol.name)
            pct = float(cfg.labeled_pct)
            jobs.append(dict(table=table, model=point.model_name, folds=min(n_folds, cap or n_folds),
                             n_features=_n_features(cfg.modality.name, float(cfg.ft_seconds), float(cfg.mic_seconds)),
                             n_train=n_train, n_test=n_test, n_labeled=min(n_train, 6 * int(10 * pct)),
                             epochs=int(cfg.model.get("epochs", 100) or 100)))
    return jobs


def project(profile: str, gan_s_per_iter_1200: float, mlp_s_per_iter_1200: float,
            svm_coef: float, shape=PAPER) -> dict:
    """Serial seconds of a profile on this machine, scaling each training by its FLOPs.

    GAN: epochs x floor(n_train / 50) iterations x (measured s/iter at 1,200 features) x
    FLOPs(width) / FLOPs(1,200). MLP: epochs x ceil(n_labeled / 20) batches, same scaling.
    SVM: fit + predict ~ svm_coef x width x n_labeled x (n_labeled + n_test), an upper bound
    fitted on random labels (every row a support vector).
    """
    ref = flops_per_iteration(**shape)
    mlp_ref = mlp_flops(1200, shape)
    totals = {"gan": 0.0, "mlp": 0.0, "svm": 0.0}
    counts = {"gan": 0, "mlp": 0, "svm": 0}
    by_table: dict[int, float] = {}
    for j in grid_trainings(profile):
        n_runs = j["folds"]
        if j["model"] == "gan":
            it = j["epochs"] * (j["n_train"] // shape["batch"])
            s = it * gan_s_per_iter_1200 * flops_per_iteration(**{**shape,
                                                                  "n_features": j["n_features"]}) / ref
        elif j["model"] == "mlp":
            it = j["epochs"] * math.ceil(j["n_labeled"] / 20)
            s = it * mlp_s_per_iter_1200 * mlp_flops(j["n_features"], shape) / mlp_ref
        else:
            s = svm_coef * j["n_features"] * j["n_labeled"] * (j["n_labeled"] + j["n_test"])
        totals[j["model"]] += s * n_runs
        counts[j["model"]] += n_runs
        by_table[j["table"]] = by_table.get(j["table"], 0.0) + s * n_runs
    return {"trainings": counts, "seconds": totals, "total_seconds": sum(totals.values()),
            "seconds_by_table": by_table}


def main(argv=None) -> int:
    """`python -m benchmarks.projection`: the profiles' projected hours from a saved bench record
    (reports/bench.json: per-model times of two single-thread processes, float32), with the grid
    and budgets as `conf/` has them now; the SVM's coefficient is timed again (a few seconds)."""
    import argparse
    import json
    from pathlib import Path

    from benchmarks import workers

    ap = argparse.ArgumentParser(prog="python -m benchmarks.projection", description=main.__doc__.split("\n")[0])
    ap.add_argument("--bench", default=str(workers.ROOT / "reports" / "bench.json"))
    a = ap.parse_args(argv)
    r = json.loads(Path(a.bench).read_text())
    n, n_test, d = 1000, 1200, 1200
    svm_coef = workers.run_one({"task": "svm", "n": n, "n_test": n_test, "d": d, "threads": 1})["seconds"] / (
        d * n * (n + n_test))
    one = r["variants"]["optimised_float32"]["ms_per_iteration"] / 1e3
    pair = r["throughput_float32"]["two_processes_one_thread_ms_per_model_iter"] / 1e3
    mlp = r["mlp_ms_per_iteration_1200"] / 1e3
    print(f"bench record {a.bench}: {r['machine']['cpu']}, {r['machine']['date']}; two single-thread processes")
    for profile in ("quick", "paper"):
        p = project(profile, pair, mlp * pair / one, svm_coef / 2)
        tables = ", ".join(f"table {t} {s / 3600:.1f} h" for t, s in sorted(p["seconds_by_table"].items()))
        print(f"{profile}: {p['total_seconds'] / 3600:.1f} h ({tables}); trainings {p['trainings']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
