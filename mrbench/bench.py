"""`make bench`: how fast one GAN training runs here, against a plain transcription and the hardware.

One run on one machine prints and writes (``reports/bench.json``):

* the *reference loop* (``reference_fit``): a literal PyTorch transcription of the paper's step,
  one model, float32, eager, ``nn.Linear``, plain per-tensor Adam, glibc malloc, torch's default
  threads; the loss functions are ``mrbench.gan``'s, so only the engineering differs;
* the optimised path: ``mrbench.gan.GANClassifier`` (fused Adam, per-epoch index arrays, generator
  step that skips the discriminator's weight gradients, vectorised C noise kernel, bf16 weight
  copies refreshed once per step), one thread per process, jemalloc when the library is
  installed; float32 (the default) and bfloat16 (an option); also two single-thread processes
  side by side (what ``make tables`` runs) and one process with two threads;
* the original's structure in Keras 2.0.9 + Theano (``benchmarks/keras_original``, all cores),
  timed in the same run when its environment exists (``make keras-env``); otherwise the figure
  measured elsewhere is shown and labelled so;
* seconds per model-epoch (6,000 rows, batch 50 -> 120 iterations; ``--iterations`` measures fewer
  and scales), interleaved and repeated so that a busy shared machine hits every variant alike;
* FLOPs per iteration counted from the layer shapes, and the matmul throughput of exactly those
  shapes (float32 and bfloat16) measured in this run: achieved FLOP/s against that peak;
* projected wall time of the paper and quick profiles, with trainings counted from
  ``conf/experiment/*.yaml`` and ``conf/profile/*.yaml``.

Every measurement runs in its own child process (``--worker``) so that the allocator (LD_PRELOAD)
and the thread count can differ between variants measured in the same run.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
JEMALLOC = "/usr/lib/x86_64-linux-gnu/libjemalloc.so.2"

# The original's structure in Keras 2.0.9 + Theano, timed in the same run when its environment
# exists (benchmarks/keras_original/, `make keras-env`). Without it, the figure measured
# elsewhere is shown instead, labelled so: CPU_PERF.md, 2026-12-12, a 2-core Sapphire Rapids VM,
# the authors' code unmodified, 1,200 features, 6,000 training rows.
KERAS_SCRIPT = ROOT / "benchmarks" / "keras_original" / "keras_gan_step.py"
KERAS_ENV_DEFAULT = ROOT / ".venv-keras"
KERAS_ELSEWHERE = {
    "ms_per_iteration": (85.0, 97.0),
    "s_per_epoch": (10.2, 11.6),
    "source": "measured elsewhere (CPU_PERF.md, 2026-12-12, 2-core Sapphire Rapids VM with AMX), "
              "not in this run",
}


def keras_python(choice: str | None = "auto") -> str | None:
    """The Keras+Theano interpreter: an explicit path, or 'auto' (``$MRBENCH_KERAS_PYTHON``, then
    ``.venv-keras``, then ``/opt/keras-env``), or None / 'none' to skip."""
    if choice in (None, "none", ""):
        return None
    if choice != "auto":
        if not os.access(choice, os.X_OK):
            raise SystemExit(f"--keras {choice}: no such interpreter; run `make keras-env` or "
                             "pass the python of an environment made by "
                             "benchmarks/keras_original/setup.sh")
        return choice
    for cand in (os.environ.get("MRBENCH_KERAS_PYTHON"), KERAS_ENV_DEFAULT / "bin" / "python",
                 Path("/opt/keras-env/bin/python")):
        if cand and os.access(str(cand), os.X_OK):
            return str(cand)
    return None

PAPER = dict(noise_dim=100, gen_hidden=(500, 500), disc_hidden=(1000, 500, 250, 250, 250),
             batch=50, n_classes=6, n_features=1200, n_rows=6000)
TINY = dict(noise_dim=8, gen_hidden=(16, 16), disc_hidden=(32, 16), batch=10, n_classes=6,
            n_features=40, n_rows=200)


# ----------------------------------------------------------------------------- work per step


def step_matmuls(n_features, n_classes=6, disc_hidden=PAPER["disc_hidden"],
                 gen_hidden=PAPER["gen_hidden"], noise_dim=100, batch=50, **_):
    """The matmuls one GAN iteration needs, as ``(kind, m, k, n)`` with FLOPs ``2 m k n``.

    kind: 'fwd' ``x[m,k] @ W[k,n]``, 'dgrad' (gradient to a layer's input), 'wgrad' (to its
    weight). D step: G forward on B rows (no grad), D forward on 3B rows (labeled, unlabeled,
    generated), D weight gradients and input gradients of every layer but the first (the data
    needs none). G step: G forward, D forward of B generated and B real rows, gradients back
    through D's hidden layers to the generated rows (no D weight gradients, no logits layer:
    the loss reads the last hidden layer), G weight gradients and input gradients but the first.
    """
    d_w = [int(n_features), *map(int, disc_hidden), int(n_classes)]
    g_w = [int(noise_dim), *map(int, gen_hidden), int(n_features)]
    d_layers = list(zip(d_w[:-1], d_w[1:]))
    g_layers = list(zip(g_w[:-1], g_w[1:]))
    B = int(batch)
    out = []
    # discriminator step
    out += [("fwd", B, a, b) for a, b in g_layers]
    out += [("fwd", 3 * B, a, b) for a, b in d_layers]
    out += [("wgrad", a, 3 * B, b) for a, b in d_layers]
    out += [("dgrad", 3 * B, b, a) for a, b in d_layers[1:]]
    # generator step
    out += [("fwd", B, a, b) for a, b in g_layers]
    out += [("fwd", B, a, b) for a, b in d_layers] * 2
    out += [("dgrad", B, b, a) for a, b in d_layers[:-1]]
    out += [("wgrad", a, B, b) for a, b in g_layers]
    out += [("dgrad", B, b, a) for a, b in g_layers[1:]]
    return out


def flops_per_iteration(**shape) -> float:
    return float(sum(2 * m * k * n for _, m, k, n in step_matmuls(**shape)))


# ----------------------------------------------------------------------------- reference loop


def _reference_nets(n_features, n_classes, disc_hidden, gen_hidden, noise_dim):
    """nn.Linear networks as the paper gives them (Keras defaults: Glorot-uniform, zero bias)."""
    import torch
    from torch import nn

    class Noise(nn.Module):
        def __init__(self, std):
            super().__init__()
            self.std = std

        def forward(self, x):
            return x + self.std * torch.randn_like(x) if self.training else x

    body, width = [Noise(0.3)], n_features
    for i, h in enumerate(disc_hidden):
        body += [nn.Linear(width, h), nn.ReLU()]
        if i < len(disc_hidden) - 1:
            body.append(Noise(0.5))
        width = h
    d_body, d_head = nn.Sequential(*body), nn.Linear(width, n_classes)
    layers, width = [], noise_dim
    for i, h in enumerate(gen_hidden):
        layers += [nn.Linear(width, h), nn.Softplus()]
        if i == 0:
            layers.append(nn.BatchNorm1d(h, eps=2e-5, momentum=0.1))
        width = h
    gen = nn.Sequential(*layers, nn.Linear(width, n_features))
    for m in [*d_body, d_head, *gen]:
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)
            nn.init.zeros_(m.bias)
    return d_body, d_head, gen


def reference_fit(X, y_semi, *, epochs=1, iterations=None, seed=0, batch=50, noise_dim=100,
                  gen_hidden=PAPER["gen_hidden"], disc_hidden=PAPER["disc_hidden"],
                  device="cpu", timings=None):
    """The paper's training, transcribed literally: returns ``predict(X_new) -> class codes``.

    Labels in ``y_semi`` are 0..K-1 or -1 (unlabeled; every row is unlabeled data). Each
    iteration: a labeled batch (the labeled set re-permuted and repeated to fill the epoch),
    an unlabeled batch for D, another for G; D sees the three batches in three forward passes;
    the G step is a plain ``backward()``. ``timings`` (a list) receives seconds per epoch.
    """
    import torch

    from mrbench.gan import discriminator_loss, feature_matching_loss

    torch.manual_seed(seed)
    rs = np.random.RandomState(seed)
    dev = torch.device(device)
    X_t = torch.as_tensor(np.asarray(X, np.float32), device=dev)
    y_semi = np.asarray(y_semi)
    lab = np.flatnonzero(y_semi >= 0)
    y_t = torch.as_tensor(y_semi, device=dev)
    n_classes = int(y_semi.max()) + 1
    d_body, d_head, gen = (m.to(dev) for m in _reference_nets(
        X_t.shape[1], n_classes, disc_hidden, gen_hidden, noise_dim))
    d_params = [*d_body.parameters(), *d_head.parameters()]
    d_opt = torch.optim.Adam(d_params, lr=6e-4, betas=(0.5, 0.999), foreach=False, fused=False)
    g_opt = torch.optim.Adam(gen.parameters(), lr=6e-4, betas=(0.5, 0.999),
                             foreach=False, fused=False)
    n = len(X_t)
    iters = int(iterations or max(1, n // batch))

    def disc(x):
        h = d_body(x)
        return d_head(h), h

    for _ in range(int(epochs)):
        t0 = time.perf_counter()
        reps = math.ceil(iters * batch / len(lab))
        lab_order = np.concatenate([rs.permutation(lab) for _ in range(reps)])
        reps_u = math.ceil(iters * batch / n)
        unl_d = np.concatenate([rs.permutation(n) for _ in range(reps_u)])
        unl_g = np.concatenate([rs.permutation(n) for _ in range(reps_u)])
        for t in range(iters):
            s = slice(t * batch, (t + 1) * batch)
            i_lab = torch.as_tensor(lab_order[s], device=dev)
            x_lab, y_lab = X_t[i_lab], y_t[i_lab]
            x_unl = X_t[torch.as_tensor(unl_d[s], device=dev)]
            fake = gen(torch.randn(batch, noise_dim, device=dev)).detach()
            l_lab, _ = disc(x_lab)
            l_unl, _ = disc(x_unl)
            l_fake, _ = disc(fake)
            d_loss, _, _ = discriminator_loss(l_lab[None], y_lab[None], l_unl[None], l_fake[None])
            d_opt.zero_grad()
            d_loss.sum().backward()
            d_opt.step()
            x_g = X_t[torch.as_tensor(unl_g[s], device=dev)]
            _, f_fake = disc(gen(torch.randn(batch, noise_dim, device=dev)))
            _, f_real = disc(x_g)
            g_loss = feature_matching_loss(f_fake[None], f_real.detach()[None])
            g_opt.zero_grad()
            g_loss.sum().backward()
            g_opt.step()
        if dev.type == "cuda":
            torch.cuda.synchronize()
        if timings is not None:
            timings.append(time.perf_counter() - t0)

    d_body.eval()
    d_head.eval()

    def predict(X_new):
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(X_new, np.float32), device=dev)
            return disc(x)[0].argmax(-1).cpu().numpy()

    return predict


# ----------------------------------------------------------------------------- workers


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

    def fit(n_it):
        return GANClassifier(epochs=1, iterations_per_epoch=n_it, batch_size=shape["batch"],
                             random_state=0, device=device, precision=spec["precision"],
                             **kw).fit(X, y)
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
    fn = {"train": _worker_train, "peak": _worker_peak, "svm": _worker_svm}[spec["task"]]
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
    return subprocess.Popen([sys.executable, "-m", "mrbench.bench", "--worker", json.dumps(spec)],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)


def _collect(proc):
    out, _ = proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f"bench worker failed (exit {proc.returncode})")
    return json.loads(out.strip().splitlines()[-1])


def run_keras(python: str, iterations: int) -> dict:
    """One timed epoch of ``iterations`` iterations of the Keras+Theano transcription (all cores,
    as the original ran), after its own warm-up epoch; compilation is not counted."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "keras.json"
        env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "OMP_NUM_THREADS")}
        proc = subprocess.run([python, str(KERAS_SCRIPT), "--iterations", str(iterations),
                               "--repeats", "1", "--out", str(out)],
                              cwd=ROOT, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            tail = "\n".join(proc.stderr.strip().splitlines()[-5:])
            raise RuntimeError(f"Keras reference failed (exit {proc.returncode}):\n{tail}")
        return json.loads(out.read_text())


_IN_PROCESS = False


def run_one(spec, jemalloc=False):
    """One measurement in a child process (its own allocator and threads), or here if
    ``--in-process`` (CI smoke runs: no allocator choice, seconds instead of a minute)."""
    if not _IN_PROCESS:
        return _collect(_launch(spec, jemalloc))
    import torch
    before = torch.get_num_threads()
    try:
        return _worker(spec)
    finally:
        torch.set_num_threads(before)


# ----------------------------------------------------------------------------- projections


def _sweep(path: Path) -> tuple[dict, dict]:
    import yaml
    doc = yaml.safe_load(path.read_text())
    params = ((doc.get("hydra") or {}).get("sweeper") or {}).get("params") or {}
    params = {k: [v.strip() for v in str(p).split(",")] for k, p in params.items()}
    fixed = {}
    for entry in doc.get("defaults", []):
        if isinstance(entry, dict):
            for key, val in entry.items():
                fixed[key.split("/")[-1]] = val
    fixed.update({k: v for k, v in doc.items() if k not in ("defaults", "hydra")})
    return params, fixed


def _n_features(modality: str, ft: float = 4.0, mic: float = 0.2) -> int:
    """Feature width: force 2 x 100 ft, temperature 100 ft, mel 128 x (1 + 48000 mic // 512)."""
    from mrbench.features import modality_parts
    size = {"force": 2 * round(100 * ft), "temperature": round(100 * ft),
            "contact_mic": 128 * (1 + int(round(48000 * mic)) // 512)}
    return sum(size[p] for p in modality_parts(modality))


def grid_trainings(profile: str) -> list[dict]:
    """Every model training of the six tables under a profile: model, protocol, width, sizes.

    Read from conf/experiment/*.yaml (sweeps, model and protocol) and conf/profile/<profile>.yaml
    (folds evaluated, epochs, per-model budgets); dataset sizes are the paper's (7,200 touches, 72 objects).
    """
    import yaml

    from mrbench.config import TABLE5_FT_SECONDS, TABLE5_MIC_SECONDS
    prof = yaml.safe_load((ROOT / "conf/profile" / f"{profile}.yaml").read_text())["profile"]
    max_folds = prof.get("max_folds") or {}
    epochs_override = (prof.get("estimator_params") or {}).get("epochs")
    per_model = prof.get("model_params") or {}
    folds_of = {"kfold": ("kfold6", 6, 6000, 1200), "loo": ("loo", 72, 7100, 100)}
    jobs = []
    for path in sorted((ROOT / "conf/experiment").glob("table*.yaml")):
        params, fixed = _sweep(path)
        models = params.get("model", [fixed.get("model")])
        name, n_folds, n_train, n_test = folds_of[fixed["protocol"]]
        folds = min(n_folds, max_folds.get(name) or n_folds)
        keys = [k for k in params if k != "model"]
        combos = [{}]
        for k in keys:
            combos = [{**c, k: v} for c in combos for v in params[k]]
        for model in models:
            for c in combos:
                modality = c.get("modality", fixed.get("modality"))
                pct = float(c.get("labeled_pct", fixed.get("labeled_pct", 100)))
                ft, mic = 4.0, 0.2
                if "window_step" in c:
                    step = int(c["window_step"])
                    if modality == "contact_mic":
                        mic = TABLE5_MIC_SECONDS[step]
                    else:
                        ft = TABLE5_FT_SECONDS[step]
                model_cfg = yaml.safe_load((ROOT / "conf/model" / f"{model}.yaml").read_text())
                epochs = ((per_model.get(model) or {}).get("epochs") or epochs_override
                          or model_cfg.get("epochs") or 100)
                jobs.append(dict(table=fixed.get("table"), model=model, folds=folds,
                                 n_features=_n_features(modality, ft, mic), n_train=n_train,
                                 n_test=n_test, n_labeled=min(n_train, 6 * int(10 * pct)),
                                 epochs=int(epochs)))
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
    mlp_ref = _mlp_flops(1200, shape)
    totals = {"gan": 0.0, "mlp": 0.0, "svm": 0.0}
    counts = {"gan": 0, "mlp": 0, "svm": 0}
    for j in grid_trainings(profile):
        n_runs = j["folds"]
        if j["model"] == "gan":
            it = j["epochs"] * (j["n_train"] // shape["batch"])
            s = it * gan_s_per_iter_1200 * flops_per_iteration(**{**shape,
                                                                  "n_features": j["n_features"]}) / ref
        elif j["model"] == "mlp":
            it = j["epochs"] * math.ceil(j["n_labeled"] / 20)
            s = it * mlp_s_per_iter_1200 * _mlp_flops(j["n_features"], shape) / mlp_ref
        else:
            s = svm_coef * j["n_features"] * j["n_labeled"] * (j["n_labeled"] + j["n_test"])
        totals[j["model"]] += s * n_runs
        counts[j["model"]] += n_runs
    return {"trainings": counts, "seconds": totals, "total_seconds": sum(totals.values())}


def _mlp_flops(n_features, shape=PAPER, batch=20):
    w = [n_features, *shape["disc_hidden"], shape["n_classes"]]
    layers = list(zip(w[:-1], w[1:]))
    return float(sum(2 * batch * a * b for a, b in layers) * 2
                 + sum(2 * batch * a * b for a, b in layers[1:]))


# ----------------------------------------------------------------------------- orchestration


def machine_info() -> dict:
    import torch

    from mrbench import fast_noise
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        flags = next((ln.split(":", 1)[1].split() for ln in
                      Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("flags")), [])
    except OSError:
        flags = []
    return {
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu": cpu, "cores": os.cpu_count(), "torch": torch.__version__,
        "torch_default_threads": torch.get_num_threads(), "python": platform.python_version(),
        "isa": [f for f in ("avx2", "avx512f", "avx512_bf16", "amx_bf16") if f in flags],
        "jemalloc": os.path.exists(JEMALLOC),
        "noise_kernel": fast_noise.kernel_status(),
        "loadavg_at_start": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }


def bench(iterations=30, repeats=3, tiny=False, device="cpu", throughput=True, svm=True,
          keras=None, log=print) -> dict:
    """Measure every variant ``repeats`` times, interleaved; return all numbers (see module doc)."""
    shape = dict(TINY if tiny else PAPER)
    full_epoch = shape["n_rows"] // shape["batch"]
    cuda = device.startswith("cuda")
    je = os.path.exists(JEMALLOC) and not cuda and not _IN_PROCESS
    base = {"task": "train", "shape": shape, "iterations": iterations, "device": device}
    variants = {
        "reference": ({**base, "variant": "reference", "threads": None}, False),
        "reference_1thread": ({**base, "variant": "reference", "threads": 1}, False),
        "optimised_float32": ({**base, "variant": "gan", "precision": "float32",
                               "threads": 1}, je),
        "optimised_bfloat16": ({**base, "variant": "gan", "precision": "bfloat16",
                                "threads": 1}, je),
    }
    if cuda:
        variants = {"reference": ({**base, "variant": "reference", "threads": None}, False),
                    "optimised_float32": ({**base, "variant": "gan", "precision": "float32"},
                                          False),
                    "optimised_bfloat16": ({**base, "variant": "gan", "precision": "bfloat16"},
                                           False)}
    keras = None if tiny or cuda else keras
    samples = {k: [] for k in variants}
    keras_samples, keras_info = [], None
    dtypes = ("float32", "bfloat16")
    pair_samples = {dt: [] for dt in dtypes}
    two_thread_samples = {dt: [] for dt in dtypes}
    for r in range(repeats):
        for name, (spec, use_je) in variants.items():
            s = run_one(spec, use_je)["seconds"] / iterations
            samples[name].append(s)
            log(f"  repeat {r + 1}/{repeats} {name:20s} {1e3 * s:8.2f} ms/iter")
        if keras:
            keras_info = run_keras(keras, iterations)
            keras_samples.append(keras_info["ms_per_iteration_median"] / 1e3)
            log(f"  repeat {r + 1}/{repeats} {'keras_original':20s} "
                f"{1e3 * keras_samples[-1]:8.2f} ms/iter (Keras 2.0.9 + Theano, all cores)")
        if throughput and not cuda:
            for dt in dtypes:
                spec, use_je = variants[f"optimised_{dt}"]
                procs = [_launch(spec, use_je) for _ in range(2)]
                pair = [_collect(p)["seconds"] / iterations for p in procs]
                pair_samples[dt].append(statistics.mean(pair) / 2)
                two = run_one({**spec, "threads": 2}, use_je)["seconds"] / iterations
                two_thread_samples[dt].append(two)
                log(f"  repeat {r + 1}/{repeats} {dt:8s} 2 procs x 1 thread "
                    f"{1e3 * pair_samples[dt][-1]:8.2f} ms/iter per model; "
                    f"1 proc x 2 threads {1e3 * two:8.2f}")
    matmuls = step_matmuls(**shape)
    peak = run_one({"task": "peak", "device": device, "matmuls": matmuls,
                    "threads": None if cuda else 1,
                    "seconds_per_shape": 0.05 if tiny else 0.25}, False)
    peak2 = None
    if not cuda and not tiny:
        peak2 = run_one({"task": "peak", "device": device, "matmuls": matmuls, "threads": 2,
                         "seconds_per_shape": 0.25}, False)
    flops = flops_per_iteration(**shape)
    best = {k: min(v) for k, v in samples.items()}
    res = {"machine": machine_info(), "device": device, "shape": shape,
           "iterations_measured": iterations, "iterations_per_epoch": full_epoch,
           "repeats": repeats, "flops_per_iteration": flops,
           "variants": {}}
    for name, v in samples.items():
        s = best[name]
        res["variants"][name] = {
            "ms_per_iteration_samples": [1e3 * x for x in v], "ms_per_iteration": 1e3 * s,
            "s_per_epoch": s * full_epoch, "achieved_gflops": flops / s / 1e9,
            "spec": {k: variants[name][0].get(k) for k in ("variant", "precision", "threads")},
            "jemalloc": variants[name][1]}
    for name in res["variants"]:
        if name.startswith("optimised"):
            dt = name.split("_", 1)[1]
            v = res["variants"][name]
            v["matmul_peak_gflops"] = peak[dt]["step_matmul_gflops"]
            v["fraction_of_matmul_peak"] = v["achieved_gflops"] / v["matmul_peak_gflops"]
    res["matmul_peak"] = {"threads_1" if not cuda else "device": peak}
    if peak2:
        res["matmul_peak"]["threads_2"] = peak2
    per_model = {f"{dt}_1_process": best[f"optimised_{dt}"] for dt in dtypes}
    for dt in dtypes:
        if pair_samples[dt]:
            res[f"throughput_{dt}"] = {
                "two_processes_one_thread_ms_per_model_iter": 1e3 * min(pair_samples[dt]),
                "one_process_two_threads_ms_per_iter": 1e3 * min(two_thread_samples[dt]),
                "samples_pair": [1e3 * x for x in pair_samples[dt]],
                "samples_two_threads": [1e3 * x for x in two_thread_samples[dt]]}
            per_model[f"{dt}_2_processes"] = min(pair_samples[dt])
    ref = best["reference"]
    ref1 = best.get("reference_1thread", ref)
    opt = best["optimised_float32"]
    res["speedup"] = {"optimised_float32_vs_reference": ref / opt,
                      "optimised_float32_vs_reference_same_threads": ref1 / opt,
                      "optimised_bfloat16_vs_reference": ref / best["optimised_bfloat16"]}
    if not cuda and not tiny:
        res.update(compare_with_keras(per_model, keras_samples, keras_info, full_epoch))
    if not tiny:
        mlp = run_one({**base, "variant": "mlp", "threads": None if cuda else 1,
                       "iterations": max(iterations, 20)}, je)["seconds"] / max(iterations, 20)
        svm_coef = 0.0
        if svm and not cuda:
            n, n_test, d = 1000, 1200, 1200
            t = run_one({"task": "svm", "n": n, "n_test": n_test, "d": d, "threads": 1}, False)
            svm_coef = t["seconds"] / (d * n * (n + n_test))
        res["mlp_ms_per_iteration_1200"] = 1e3 * mlp
        res["projections"] = {}
        for prof in ("quick", "paper"):
            p = {"reference_serial": project(prof, ref1, mlp, svm_coef),
                 "optimised_float32_serial": project(prof, opt, mlp, svm_coef)}
            for dt in dtypes:
                if pair_samples[dt]:
                    pm = min(pair_samples[dt])
                    p[f"optimised_{dt}_two_processes"] = project(prof, pm, mlp * pm / opt,
                                                                 svm_coef / 2)
            res["projections"][prof] = p
    return res


def compare_with_keras(per_model: dict, keras_samples: list, keras_info: dict | None,
                       iterations_per_epoch: int) -> dict:
    """Per-model speed-ups over the original's structure: against the Keras run of this bench
    when there was one (best of its repeats), else against the figure measured elsewhere."""
    if keras_samples:
        k = min(keras_samples)
        info = keras_info or {}
        return {"keras_original": {
                    "ms_per_iteration": 1e3 * k,
                    "ms_per_iteration_samples": [1e3 * x for x in keras_samples],
                    "s_per_epoch": k * iterations_per_epoch, "source": "measured in this run",
                    "versions": {n: info.get(n) for n in ("keras_version", "theano_version",
                                                          "numpy_version", "THEANO_FLAGS",
                                                          "OMP_NUM_THREADS")}},
                "speedup_vs_keras_original": {name: k / s for name, s in per_model.items()}}
    lo, hi = (x / 1e3 for x in KERAS_ELSEWHERE["ms_per_iteration"])
    return {"keras_original": KERAS_ELSEWHERE,
            "speedup_vs_keras_original": {name: [lo / s, hi / s]
                                          for name, s in per_model.items()}}


def _fmt_h(s):
    return f"{s / 3600:.1f} h" if s >= 3600 else f"{s / 60:.1f} min"


def report(res: dict) -> str:
    m, v = res["machine"], res["variants"]
    lines = [f"mrbench bench {m['date']}  {m['cpu']}, {m['cores']} cores, torch {m['torch']}, "
             f"device {res['device']}, ISA {'+'.join(m['isa'])}, jemalloc "
             f"{'yes' if m['jemalloc'] else 'no'}, load at start {m['loadavg_at_start']}",
             f"work: {res['flops_per_iteration'] / 1e9:.3f} GFLOP per iteration "
             f"({res['shape']['n_features']} features, batch {res['shape']['batch']}); "
             f"{res['iterations_measured']} iterations measured x {res['repeats']} repeats "
             f"(best), scaled to {res['iterations_per_epoch']} per epoch",
             f"{'variant':22s} {'ms/iter':>8s} {'s/epoch':>8s} {'GFLOP/s':>8s}  of matmul peak"]
    for name, d in v.items():
        extra = ""
        if "fraction_of_matmul_peak" in d:
            extra = f"  {100 * d['fraction_of_matmul_peak']:.0f} % of {d['matmul_peak_gflops']:.0f}"
        th = d["spec"]["threads"] or f"default({m['torch_default_threads']})"
        lines.append(f"{name:22s} {d['ms_per_iteration']:8.2f} {d['s_per_epoch']:8.2f} "
                     f"{d['achieved_gflops']:8.1f}{extra}   [threads {th}"
                     f"{', jemalloc' if d['jemalloc'] else ''}]")
    sp = res["speedup"]
    lines.append(f"speed-up float32 optimised vs reference: {sp['optimised_float32_vs_reference']:.2f}x "
                 f"(same threads: {sp['optimised_float32_vs_reference_same_threads']:.2f}x); "
                 f"bfloat16 option vs reference: {sp['optimised_bfloat16_vs_reference']:.2f}x")
    for dt in ("float32", "bfloat16"):
        if f"throughput_{dt}" in res:
            t = res[f"throughput_{dt}"]
            lines.append(f"{dt} throughput: 2 processes x 1 thread "
                         f"{t['two_processes_one_thread_ms_per_model_iter']:.2f} ms/iter per model; "
                         f"1 process x 2 threads {t['one_process_two_threads_ms_per_iter']:.2f}")
    if "keras_original" in res:
        k, vs = res["keras_original"], res["speedup_vs_keras_original"]
        ms = k["ms_per_iteration"]
        ms = f"{ms:.1f}" if isinstance(ms, float) else f"{ms[0]:.0f}-{ms[1]:.0f}"
        fmt = (lambda x: f"{x:.1f}x") if k["source"] == "measured in this run" else \
            (lambda x: f"{x[0]:.1f}-{x[1]:.1f}x")
        lines.append(f"original Keras 2.0.9 + Theano: {ms} ms/iter ({k['source']}); per model, "
                     "mrbench is faster by: " + ", ".join(f"{n.replace('_', ' ')} {fmt(x)}"
                                                          for n, x in vs.items()))
    for key, pk in res["matmul_peak"].items():
        lines.append(f"matmul peak of the step's shapes ({key}): float32 "
                     f"{pk['float32']['step_matmul_gflops']:.0f} GFLOP/s, bfloat16 "
                     f"{pk['bfloat16']['step_matmul_gflops']:.0f} GFLOP/s")
    for prof, p in res.get("projections", {}).items():
        parts = [f"{name.replace('_', ' ')} {_fmt_h(q['total_seconds'])}" for name, q in p.items()]
        c = next(iter(p.values()))["trainings"]
        lines.append(f"projection {prof} ({c['gan']} GAN, {c['mlp']} MLP, {c['svm']} SVM "
                     f"trainings): " + "; ".join(parts))
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrbench.bench", description=__doc__.split("\n")[0])
    ap.add_argument("--iterations", type=int, default=30,
                    help="iterations timed per measurement (scaled to a 120-iteration epoch)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats (best is kept)")
    ap.add_argument("--tiny", action="store_true", help="tiny networks and data: a seconds-long "
                    "smoke run of the whole pipeline (numbers meaningless)")
    ap.add_argument("--device", default="cpu", help="cpu or cuda (cuda: unmeasured so far)")
    ap.add_argument("--no-throughput", action="store_true",
                    help="skip the 2-processes vs 2-threads measurement")
    ap.add_argument("--no-svm", action="store_true", help="skip the SVM timing (projection)")
    ap.add_argument("--in-process", action="store_true",
                    help="measure in this process (no jemalloc, no 2-process run): for CI")
    ap.add_argument("--keras", default="auto",
                    help="python of a Keras 2.0.9 + Theano environment (`make keras-env`) to time "
                         "the original's structure in the same run; 'auto' (default) finds "
                         ".venv-keras or /opt/keras-env, 'none' skips it")
    ap.add_argument("--output", default=str(ROOT / "reports" / "bench.json"))
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(_worker(json.loads(args.worker))))
        return 0
    global _IN_PROCESS
    _IN_PROCESS = bool(args.in_process)
    if args.device.startswith("cuda"):
        import torch
        if not torch.cuda.is_available():
            ap.error("--device cuda but no CUDA device is available here")
    try:
        res = bench(iterations=args.iterations, repeats=args.repeats, tiny=args.tiny,
                    device=args.device, throughput=not (args.no_throughput or args.in_process),
                    svm=not args.no_svm, keras=keras_python(args.keras),
                    log=lambda s: print(s, flush=True))
    finally:
        _IN_PROCESS = False
    text = report(res)
    print(text)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    res["report"] = text
    out.write_text(json.dumps(res, indent=2, default=str))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
