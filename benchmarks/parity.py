"""Does mrbench's model score like the authors' own, fold by fold? Paired on the same folds.

Both sides get the folds of ``mrbench.protocols.make_folds`` (stratified 6-fold, one seed per
repetition) on the same features. The original runs unmodified from the user's clone through
``mrbench.original`` (its own scaling and labeled selection, int(10 x p) per material, numpy
seeded per fold); mrbench's model is fitted as the runner fits it (scaler on the fold's training
rows; the SVM on the labeled rows, the GAN on all of them with -1 for unlabeled). Prints per-fold
accuracies, paired differences (original - mrbench) and 95 % intervals: a plain t interval over
folds and the Nadeau-Bengio corrected one (folds of one seed share training rows).

    python -m benchmarks.parity --original /path/to/mr-gan --model svm --labeled-pct 4 --seeds 0 1 2
    python -m benchmarks.parity --original /path/to/mr-gan --model gan --epochs 10 --seeds 0

``--gan-params key=value ...`` adds a second mrbench GAN with those parameters (the original's
options ``adam_steps=shared``, ``labeled_tail=first``), paired with the default one on the same
folds (differences variant - mrbench); ``--original none`` leaves the authors' model out:

    python -m benchmarks.parity --original none --model gan --epochs 10 --gan-params adam_steps=shared
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import OmegaConf
from scipy import stats
from sklearn.preprocessing import StandardScaler

ROOT = Path(__file__).resolve().parents[1]


def load_data(modality: str, cache_dir: str | None, seed: int = 0):
    """The simulator's 7,200 touches and ``modality``'s features (as the runner loads them)."""
    from mrbench.data.sources import load_windows
    from mrbench.features import cached_features

    windows = load_windows("simulated", seed=seed, cache_dir=cache_dir)
    X = cached_features(windows, modality, cache_dir)
    return X, np.asarray(windows.y), np.asarray(windows.groups)


def parse_params(pairs) -> dict:
    """``["key=value", ...]`` -> dict, each value read as YAML (``3`` an int, ``shared`` a str)."""
    import yaml

    out = {}
    for pair in pairs or ():
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--gan-params wants key=value, got {pair!r}")
        out[key] = yaml.safe_load(value)
    return out


def variant_name(params: dict) -> str:
    return "mrbench_" + "_".join(f"{k}_{v}" for k, v in params.items())


def mrbench_arms(model: str, epochs: int, seed: int, gan_params: dict | None = None) -> dict:
    """mrbench's model from its grid config (and, for the SVM, gamma='auto' to isolate (b);
    for the GAN with ``gan_params``, a second GAN with those parameters, same seed)."""
    cfg = OmegaConf.load(ROOT / "conf" / "model" / f"{model}.yaml")
    if model == "svm":
        return {"mrbench": instantiate(cfg), "mrbench_gamma_auto": instantiate(cfg, gamma="auto")}
    arms = {"mrbench": instantiate(cfg, epochs=epochs, random_state=seed, device="cpu")}
    if gan_params:
        arms[variant_name(gan_params)] = instantiate(
            cfg, epochs=epochs, random_state=seed, device="cpu", **gan_params)
    return arms


def fit_mrbench(est, X, y, fold) -> tuple[float, float]:
    """Accuracy and fit seconds, fitted as the runner does."""
    from baselines import is_semi_supervised

    scaler = StandardScaler().fit(X[fold.train])
    labels = fold.fit_labels(y)
    rows, lab = (fold.train, labels) if is_semi_supervised(est) else \
        (fold.train[labels != -1], labels[labels != -1])
    t0 = time.perf_counter()
    est.fit(scaler.transform(X[rows]).astype(np.float32), lab)
    fit_s = time.perf_counter() - t0
    acc = float(np.mean(est.predict(scaler.transform(X[fold.test]).astype(np.float32))
                        == y[fold.test]))
    return acc, fit_s


def interval(d, ratio=None, level=0.95) -> tuple[float, float]:
    """t interval of the mean difference; with ``ratio`` (n_test/n_train) Nadeau-Bengio's."""
    d = np.asarray(d, float)
    n = len(d)
    scale = (1.0 / n + ratio) if ratio is not None else 1.0 / n
    half = stats.t.ppf(0.5 + level / 2, n - 1) * np.sqrt(scale * d.var(ddof=1))
    return float(d.mean() - half), float(d.mean() + half)


def adam_step_ratio(i: int, beta1=0.5, beta2=0.999) -> tuple[float, float]:
    """Difference (a): the original's Adam step size over mrbench's at training iteration i, for
    the discriminator (t = 2i - 1 on the shared counter) and the generator (t = 2i); mrbench
    uses t = i for both. Step size: lr sqrt(1 - beta2^t) / (1 - beta1^t)."""
    def size(t):
        return np.sqrt(1 - beta2 ** t) / (1 - beta1 ** t)
    return float(size(2 * i - 1) / size(i)), float(size(2 * i) / size(i))


def labeled_tail(labeled_pct: float, n_train: int = 6000) -> int:
    """Difference (c): labeled draws per epoch that the original takes from a permutation of
    only its first r labeled rows (ordered by material): r = n_train mod (6 x int(10 p))."""
    return n_train % (6 * int(10 * labeled_pct))


def run(original, model="svm", modality="force_temperature", labeled_pct=4.0, seeds=(0,),
        epochs=10, cache_dir=".cache/mrbench", threads=1, log=print, gan_params=None) -> dict:
    """Per-fold accuracies of both sides and the paired summary. ``threads`` pins torch and
    OpenBLAS for both (accuracy does not depend on it; a shared machine runs faster so).
    ``original`` None or 'none': mrbench's arms only; ``gan_params``: see ``mrbench_arms``."""
    import torch

    from mrbench.original.models import OriginalGAN, OriginalSVM
    from mrbench.protocols import make_folds

    if threads:
        torch.set_num_threads(int(threads))
    if model == "svm" and gan_params:
        raise ValueError("gan_params apply to --model gan only")
    if original in (None, "", "none"):
        theirs = None
    else:
        theirs = OriginalSVM(original=original, threads=threads) if model == "svm" else \
            OriginalGAN(original=original, epochs=epochs, threads=threads)
        theirs.check_ready()
    X, y, groups = load_data(modality, cache_dir)
    rows = []
    for seed in seeds:
        for fold in make_folds(y, groups, "kfold6", labeled_pct, seed):
            row = {"seed": seed, "fold": fold.index}
            if theirs is not None:
                out = theirs.evaluate_fold(X[fold.train], y[fold.train], X[fold.test],
                                           y[fold.test], labeled_pct=labeled_pct,
                                           seed=1000 * seed + fold.index)
                row["original"], row["original_fit_s"] = out["accuracy"], out["fit_time"]
            for name, est in mrbench_arms(model, epochs, seed, gan_params).items():
                row[name], row[f"{name}_fit_s"] = fit_mrbench(est, X, y, fold)
            rows.append(row)
            log("  " + "  ".join(f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}"
                                 for k, v in row.items()))
    arms = [k for k in rows[0] if k not in ("seed", "fold", "original") and not k.endswith("_s")]
    summary = {} if theirs is None else {"original": float(np.mean([r["original"] for r in rows]))}

    def paired(d) -> dict:
        return {"mean": float(np.mean(d)), "ci95_t": interval(d),
                "ci95_nadeau_bengio": interval(d, ratio=1 / 5), "folds": len(d),
                "per_fold": [float(v) for v in d]}

    for arm in arms:
        summary[arm] = float(np.mean([r[arm] for r in rows]))
        if theirs is not None:
            summary[f"original_minus_{arm}"] = paired([r["original"] - r[arm] for r in rows])
    if gan_params:
        arm = variant_name(gan_params)
        summary[f"{arm}_minus_mrbench"] = paired([r[arm] - r["mrbench"] for r in rows])
    return {"model": model, "modality": modality, "labeled_pct": labeled_pct,
            "seeds": list(seeds), "epochs": epochs if model == "gan" else None,
            "gan_params": gan_params or {}, "rows": rows, "summary": summary}


def main(argv=None) -> int:
    import os

    ap = argparse.ArgumentParser(prog="python -m benchmarks.parity",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--original", default=os.environ.get("MRBENCH_ORIGINAL"),
                    help="your clone of mr-gan (default $MRBENCH_ORIGINAL); 'none': mrbench only")
    ap.add_argument("--model", choices=("svm", "gan"), default="svm")
    ap.add_argument("--modality", default="force_temperature")
    ap.add_argument("--labeled-pct", type=float, default=4.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--epochs", type=int, default=10, help="GAN epochs, both sides")
    ap.add_argument("--cache-dir", default=".cache/mrbench")
    ap.add_argument("--threads", type=int, default=1, help="torch and OpenBLAS threads, both sides")
    ap.add_argument("--gan-params", nargs="+", default=None, metavar="KEY=VALUE",
                    help="a second mrbench GAN with these parameters, paired with the default")
    ap.add_argument("--output", default=None, help="JSON (default reports/parity_<model>.json)")
    ap.add_argument("--known", action="store_true",
                    help="print the sizes of differences (a) and (c) and exit (runs nothing)")
    a = ap.parse_args(argv)
    if a.known:
        print("(a) original / mrbench Adam step size, discriminator and generator, by iteration:")
        for i in (1, 2, 10, 120, 600, 1200, 3600, 6000, 12000):
            d, g = adam_step_ratio(i)
            print(f"  iteration {i:6d} (epoch {i / 120:6.2f}): D {d:.3f}  G {g:.3f}")
        print("(c) labeled draws per epoch from the first r labeled rows only, 6-fold / LOO:")
        for p in (1, 2, 4, 8, 16, 50, 100):
            print(f"  {p:3d} %: {labeled_tail(p):4d} of 6000 / {labeled_tail(p, 7100):4d} of 7100")
        return 0
    t0 = time.time()
    res = run(a.original, a.model, a.modality, a.labeled_pct, a.seeds, a.epochs, a.cache_dir,
              a.threads, log=lambda s: print(s, flush=True),
              gan_params=parse_params(a.gan_params))
    from benchmarks.machine import cpu_label
    from mrbench.cpu import model_name
    from mrbench.provenance import cpu_description

    res["machine"] = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "cpu": model_name(),
                      "cpu_description": cpu_description(), "cores": os.cpu_count(), "seconds": time.time() - t0}
    for k, v in res["summary"].items():
        if isinstance(v, dict):
            print(f"{k}: per fold " + " ".join(f"{100 * x:+.2f}" for x in v["per_fold"]))
            print(f"{k}: mean {100 * v['mean']:+.2f} points over {v['folds']} folds; 95 % t "
                  f"[{100 * v['ci95_t'][0]:+.2f}, {100 * v['ci95_t'][1]:+.2f}], Nadeau-Bengio "
                  f"[{100 * v['ci95_nadeau_bengio'][0]:+.2f}, "
                  f"{100 * v['ci95_nadeau_bengio'][1]:+.2f}]")
        else:
            print(f"{k}: mean accuracy {100 * v:.2f} %")
    out = Path(a.output or ROOT / "reports" / f"parity_{a.model}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(f"wrote {out} ({res['machine']['date']}, {cpu_label(res['machine'])}, {res['machine']['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
