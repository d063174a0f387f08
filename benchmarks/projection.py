"""Projected wall time of a profile: every training of the six tables, counted from conf/.

The sweeps of ``conf/experiment/table*.yaml`` and the budgets of ``conf/profile/*.yaml`` give
each training's model, protocol, width and sizes; each is scaled from the bench's measured
seconds at 1,200 features by its FLOPs.
"""
from __future__ import annotations

import math
from pathlib import Path

from benchmarks.flops import PAPER, flops_per_iteration, mlp_flops

ROOT = Path(__file__).resolve().parents[1]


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
    mlp_ref = mlp_flops(1200, shape)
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
            s = it * mlp_s_per_iter_1200 * mlp_flops(j["n_features"], shape) / mlp_ref
        else:
            s = svm_coef * j["n_features"] * j["n_labeled"] * (j["n_labeled"] + j["n_test"])
        totals[j["model"]] += s * n_runs
        counts[j["model"]] += n_runs
    return {"trainings": counts, "seconds": totals, "total_seconds": sum(totals.values())}
