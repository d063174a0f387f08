"""One measurement per child process, so that allocator (LD_PRELOAD) and threads can differ
between the variants of one bench run; ``python -m benchmarks.workers SPEC_JSON`` is the child.

Tasks: 'train' (seconds for some iterations of the reference loop, ``GANClassifier``, M folds
stacked into one ``GANClassifier.fit_folds`` model, or the MLP), 'bandwidth' (copy GB/s),
'peak' (matmul throughput of the step's own shapes), 'svm' (one RBF-SVM fit + predict).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
JEMALLOC = "/usr/lib/x86_64-linux-gnu/libjemalloc.so.2"


def _synthetic(shape, seed=0):
    """Standard-normal features, 10 % labeled rows of 6 classes: the cost does not depend on
    the values, only on the shapes (every batch has B rows whatever the labeled fraction)."""
    rs = np.random.RandomState(seed)
    X = rs.randn(shape["n_rows"], shape["n_features"]).astype(np.float32)
    y = np.full(shape["n_rows"], -1)
    n_lab = max(shape["n_classes"] * 2, shape["n_rows"] // 10)
    y[:n_lab] = np.arange(n_lab) % shape["n_classes"]
    return X, y


def _sync(device):
    import torch
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _worker_train(spec):
    """Seconds for ``iterations`` steps of one variant, after a short warm-up run."""
    shape, it, device = spec["shape"], int(spec["iterations"]), spec["device"]
    X, y = _synthetic(shape)
    kw = dict(noise_dim=shape["noise_dim"], gen_hidden=shape["gen_hidden"],
              disc_hidden=shape["disc_hidden"])
    if spec["variant"] == "reference":
        times = []
        from benchmarks.reference_loop import reference_fit
        reference_fit(X, y, iterations=2, batch=shape["batch"], device=device, **kw)
        reference_fit(X, y, iterations=it, batch=shape["batch"], device=device, timings=times,
                      **kw)
        return {"seconds": times[0]}
    if spec["variant"] == "mlp":
        from baselines.mlp import MLPClassifier
        def fit(e):
            return MLPClassifier(hidden=shape["disc_hidden"], epochs=1, random_state=0,
                                 device=device).fit(X[:e], y[:e] % shape["n_classes"])
        fit(3 * 20)
        m = fit(it * 20)
        return {"seconds": m.history_[0]["seconds"]}
    from mrbench.gan import GANClassifier

    stacked = int(spec.get("n_models", 1))

    def fit(n_it):
        est = GANClassifier(epochs=1, iterations_per_epoch=n_it, batch_size=shape["batch"],
                            random_state=0, device=device, precision=spec["precision"], **kw)
        if stacked > 1:  # the folds of one grid point as one stacked model (fit_folds)
            rows = np.arange(len(X))
            return est.fit_folds(X, [rows] * stacked, [y] * stacked)[0]
        return est.fit(X, y)
    fit(2)
    _sync(device)
    t0 = time.perf_counter()
    g = fit(it)
    _sync(device)
    wall = time.perf_counter() - t0
    return {"seconds": wall if device.startswith("cuda") else g.history_[0]["seconds"]}


def _worker_peak(spec):
    """GFLOP/s of each distinct matmul of the step, in the op and layout autograd uses."""
    import torch
    device = spec["device"]
    budget = float(spec.get("seconds_per_shape", 0.25))
    out = {}
    for dtype_name, dtype in (("float32", torch.float32), ("bfloat16", torch.bfloat16)):
        rates = {}
        for kind, m, k, n in sorted(set(map(tuple, spec["matmuls"]))):
            if kind == "fwd":
                a = torch.randn(1, m, k, device=device, dtype=dtype)
                b = torch.randn(1, k, n, device=device, dtype=dtype)
                bias = torch.zeros(1, 1, n, device=device, dtype=dtype)
                op = lambda a=a, b=b, bias=bias: torch.baddbmm(bias, a, b)  # noqa: E731
            elif kind == "dgrad":  # grad[m, k] @ W[n, k]^T-style: W stored [out, in]
                a = torch.randn(1, m, k, device=device, dtype=dtype)
                w = torch.randn(1, n, k, device=device, dtype=dtype)
                op = lambda a=a, w=w: torch.bmm(a, w.transpose(1, 2))  # noqa: E731
            else:  # wgrad: x^T [k_in, m_rows] @ grad [m_rows, n]
                x = torch.randn(1, k, m, device=device, dtype=dtype)
                g = torch.randn(1, k, n, device=device, dtype=dtype)
                op = lambda x=x, g=g: torch.bmm(x.transpose(1, 2), g)  # noqa: E731
            for _ in range(3):
                op()
            _sync(device)
            count, t0 = 0, time.perf_counter()
            while True:
                for _ in range(5):
                    op()
                count += 5
                _sync(device)
                el = time.perf_counter() - t0
                if el > budget:
                    break
            rates[f"{kind} {m}x{k}@{k}x{n}"] = 2 * m * k * n * count / el / 1e9
        total = sum(2 * m * k * n for _, m, k, n in spec["matmuls"])
        seconds = sum(2 * m * k * n / (rates[f"{kd} {m}x{k}@{k}x{n}"] * 1e9)
                      for kd, m, k, n in spec["matmuls"])
        out[dtype_name] = {"step_matmul_gflops": total / seconds / 1e9,
                           "step_matmul_ms": seconds * 1e3, "per_shape_gflops": rates}
    return out


def _worker_bandwidth(spec):
    """Copy bandwidth (read + write bytes per second) of a buffer the size of the optimizer's
    state, best of several timed copies: what Adam's pass over the weights can hope for."""
    import torch
    n = int(spec["bytes"]) // 4
    src = torch.randn(n)
    dst = torch.empty_like(src)
    for _ in range(3):
        dst.copy_(src)
    best = float("inf")
    for _ in range(int(spec.get("repeats", 20))):
        t0 = time.perf_counter()
        dst.copy_(src)
        best = min(best, time.perf_counter() - t0)
    return {"gb_per_s": 2 * 4 * n / best / 1e9, "bytes": 4 * n, "seconds": best}


def _worker_svm(spec):
    """SVC(rbf, C=1) fit + predict seconds at a modest size (scaled up in the projection)."""
    from sklearn.svm import SVC
    rs = np.random.RandomState(0)
    n, n_test, d = spec["n"], spec["n_test"], spec["d"]
    X = rs.randn(n + n_test, d).astype(np.float32)
    y = rs.randint(6, size=n)
    t0 = time.perf_counter()
    SVC(kernel="rbf", C=1.0, cache_size=1000).fit(X[:n], y).predict(X[n:])
    return {"seconds": time.perf_counter() - t0}


def _worker(spec):
    import torch
    if spec.get("threads"):
        torch.set_num_threads(int(spec["threads"]))
    fn = {"train": _worker_train, "peak": _worker_peak, "svm": _worker_svm,
          "bandwidth": _worker_bandwidth}[spec["task"]]
    result = fn(spec)
    result["torch_threads"] = torch.get_num_threads()
    result["jemalloc"] = "jemalloc" in os.environ.get("LD_PRELOAD", "")
    return result


def _launch(spec, jemalloc: bool):
    env = dict(os.environ)
    env.pop("LD_PRELOAD", None)
    if jemalloc and os.path.exists(JEMALLOC):
        env["LD_PRELOAD"] = JEMALLOC
    if spec.get("threads"):
        env["OMP_NUM_THREADS"] = str(spec["threads"])
    else:
        env.pop("OMP_NUM_THREADS", None)
    return subprocess.Popen([sys.executable, "-m", "benchmarks.workers", json.dumps(spec)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)


def _collect(proc):
    out, _ = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"bench worker failed (exit {proc.returncode})")
    return json.loads(out.strip().splitlines()[-1])


IN_PROCESS = False  # set by the bench for --in-process (CI smoke runs)


def run_one(spec, jemalloc=False):
    """One measurement in a child process (its own allocator and threads), or here if
    ``--in-process`` (CI smoke runs: no allocator choice, seconds instead of a minute)."""
    if not IN_PROCESS:
        return _collect(_launch(spec, jemalloc))
    import torch
    before = torch.get_num_threads()
    try:
        return _worker(spec)
    finally:
        torch.set_num_threads(before)


def svm_coefficient() -> float:
    """Seconds per (width x labeled x (labeled + test)) of the RBF SVM, timed once at a modest
    size in a worker process (the projection's SVM rate)."""
    n, n_test, d = 1000, 1200, 1200
    return run_one({"task": "svm", "n": n, "n_test": n_test, "d": d, "threads": 1})["seconds"] / (
        d * n * (n + n_test))


if __name__ == "__main__":
    print(json.dumps(_worker(json.loads(sys.argv[1]))))
