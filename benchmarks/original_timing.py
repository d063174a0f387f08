"""One epoch of the authors' own ``mr_gan`` timed in the bench's run (``--original CLONE``).

Their function builds and compiles its Theano graph on every call, so one epoch is measured as
a difference inside one process: ``mr_gan(epochs=1 + k)`` minus ``mr_gan(epochs=1)``, over k,
both after a first ``mr_gan(epochs=1)`` that is not counted: on a machine whose Theano cache is
cold, that first call compiles Theano's C modules (127.6 s of one epoch on an AMD EPYC, against
41.4 s for the three-epoch call after it), which would make the difference negative.
Data: standard-normal rows of force+temperature's width (1,200), 6,000 training and 1,200 test
rows of 6 materials (the cost depends on the shapes only); their code runs unmodified from the
user's clone through ``mrbench.original`` with all cores, as the authors ran it.
"""
from __future__ import annotations

import numpy as np

# Shown when the bench runs without --original: a figure measured elsewhere, labelled so; never
# turned into a ratio against this run's numbers.
ELSEWHERE = {
    "s_per_epoch": (8.73, 21.3),
    "source": "measured elsewhere, not in this run: the authors' mr_gan, Keras 2.0.9 + "
              "Theano 0.9.0, 2 OpenBLAS threads, 1,200 features: 8.73 s on a 2-core AMD EPYC "
              "(Zen 2, AVX2), make bench 2026-12-18 10:31 UTC (load 1.3); 9.65 and 21.3 s on "
              "this project's shared 2-core Intel Xeon VM (AMX), 2026-12-15 20:20 UTC (load 2-5) "
              "and 19:49 UTC (load 5-9)",
}


def synthetic_fold(n_features=1200, n_train=6000, n_test=1200, seed=0):
    rs = np.random.RandomState(seed)
    X_train = rs.randn(n_train, n_features)
    X_test = rs.randn(n_test, n_features)
    return X_train, np.arange(n_train) % 6, X_test, np.arange(n_test) % 6


def time_original_epoch(original: str, python: str | None = None, extra_epochs: int = 2,
                        n_features: int = 1200, threads: int | None = None,
                        timeout: float = 3600.0) -> dict:
    """Seconds per epoch of their ``mr_gan`` (graph build and compile excluded)."""
    from mrbench.original.driver import call_original
    from mrbench.original.locate import find_clone, find_python

    clone, py = find_clone(original), find_python(python)
    X_train, y_train, X_test, y_test = synthetic_fold(n_features)
    k = int(extra_epochs)
    out = call_original(clone, py, "mr_gan", "mr_gan", X_train, y_train, X_test, y_test,
                        {"percentlabeled": 10, "_epochs_each": [1, 1, 1 + k]}, seed=0,
                        timeout=timeout, threads=threads)
    _warm_up, short, long_ = out["runs"]
    s_epoch = (long_["seconds"] - short["seconds"]) / k
    iters = len(X_train) // 50
    return {"s_per_epoch": s_epoch, "ms_per_iteration": 1e3 * s_epoch / iters,
            "iterations_per_epoch": iters, "calls": out["runs"], "python": out.get("python"),
            "threads": f"{threads} OpenBLAS threads" if threads else "all cores", "clone": str(clone),
            "source": "measured in this run"}


def compare_with_original(per_model_s_per_iter: dict, original: dict | None) -> dict:
    """Per-model ratios (original seconds / mrbench seconds) when the original ran in this run;
    otherwise only the labelled figure from elsewhere, and no ratio."""
    if original is None:
        return {"original": ELSEWHERE}
    s_iter = original["ms_per_iteration"] / 1e3
    return {"original": original,
            "speedup_vs_original": {name: s_iter / s for name, s in per_model_s_per_iter.items()}}
