"""Run the study's units, resumably: each finished unit is one CSV in the output folder.

A unit composes its cell exactly as a grid point (`mrbench.grid.points`, profile `paper`,
so the model keeps its own 100-epoch budget), standardises on its training rows as the
runner's pipeline does, and trains with `fit(..., eval_set=...)`, which adds a noise-free
test accuracy per epoch and leaves training untouched. Units run in worker processes, one
torch thread each (on 2 cores two processes beat one process with two threads). A unit whose
file exists with the same config digest is skipped; changing a cell reruns only its units.
Each finished unit is also a child run (per-epoch `curve.test_accuracy`) under one MLflow
parent run of the study.
"""
from __future__ import annotations

import csv
import functools
import hashlib
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from mrbench.convergence.cells import FOLDS, MAX_FOLDS, Unit

COLUMNS = ["cell", "model", "seed", "fold", "epoch", "test_accuracy", "train_accuracy", "seconds",
           "n_features", "protocol", "modality", "labeled_pct", "unlabeled_per_class", "n_train", "n_labeled",
           "n_test", "test_group", "epochs", "precision", "data_source", "config_digest", "cpu", "code_version"]

def unit_config(unit: Unit, extra: tuple[str, ...] = ()):
    """The unit's grid point as the runner would compose it (budget of the paper profile)."""
    from mrbench.grid import points

    found = points([*unit.cell.overrides, f"model={unit.model}", "profile=paper", f"seed={unit.seed}",
                    f"protocol.max_folds={MAX_FOLDS}", *extra])
    if len(found) != 1:
        raise ValueError(f"cell {unit.cell.name}: its overrides give {len(found)} grid points, not one")
    return found[0].cfg


def digest(cfg_container: dict) -> str:
    return hashlib.sha256(json.dumps(cfg_container, sort_keys=True, default=str).encode()).hexdigest()[:16]


def unit_file(out_dir: Path, unit: Unit) -> Path:
    return out_dir / "units" / f"{unit.name}.csv"


def is_done(path: Path, want_digest: str) -> bool:
    if not path.exists():
        return False
    with open(path, newline="") as fh:
        first = next(csv.DictReader(fh), None)
    return first is not None and first.get("config_digest") == want_digest


def train_unit(unit: Unit, cfg_container: dict, out_path: str) -> dict:
    """Worker: train one model on one fold with a per-epoch eval set; write its CSV atomically."""
    import torch
    from omegaconf import OmegaConf
    from sklearn.preprocessing import StandardScaler

    from mrbench import provenance
    from mrbench.cpu import cpu_summary
    from mrbench.evaluation import fit_rows
    from mrbench.runner import build_estimator, folds_of, load_features

    torch.set_num_threads(1)
    cfg = OmegaConf.create(cfg_container)
    windows, X = load_features(cfg)
    if X.shape[1] != unit.cell.features:
        raise ValueError(f"cell {unit.cell.name}: {X.shape[1]} features, the study expects {unit.cell.features}")
    y, groups = np.asarray(windows.y), np.asarray(windows.groups)
    fold = folds_of(cfg, y, groups)[FOLDS.index(unit.fold)]
    est = build_estimator(cfg.model)
    rows, labels = fit_rows(est, fold, y)
    scaler = StandardScaler().fit(X[rows])
    t0 = time.perf_counter()
    est.fit(scaler.transform(X[rows]), labels, eval_set=(scaler.transform(X[fold.test]), y[fold.test]),
            epoch_callback=functools.partial(_say_epoch, unit.name))
    seconds = time.perf_counter() - t0
    final = float(np.mean(est.predict(scaler.transform(X[fold.test])) == y[fold.test]))
    last = est.history_[-1]["test_accuracy"]
    if abs(final - last) > 1e-6:  # the history holds float32 accuracies
        raise AssertionError(f"{unit.name}: predict gives {final}, the last epoch's eval {last}")
    common = {"cell": unit.cell.name, "model": unit.model, "seed": unit.seed, "fold": unit.fold,
              "n_features": X.shape[1], "protocol": cfg.protocol.name, "modality": cfg.modality.name,
              "labeled_pct": cfg.labeled_pct, "unlabeled_per_class": cfg.unlabeled_per_class,
              "n_train": len(rows), "n_labeled": int((labels != -1).sum()), "n_test": len(fold.test),
              "test_group": fold.test_group, "epochs": int(cfg.model.epochs),
              "precision": cfg.model.get("precision", ""), "data_source": cfg.data.source,
              "config_digest": digest(cfg_container), "cpu": cpu_summary(), "code_version": provenance.code_version()}
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for row in est.history_:
            w.writerow({**common, "epoch": row["epoch"], "test_accuracy": 100 * row["test_accuracy"],
                        "train_accuracy": 100 * row["train_accuracy"], "seconds": row["seconds"]})
    os.replace(tmp, out)
    return {"unit": unit.name, "seconds": seconds, "final": 100 * final, "history": est.history_}


def _say_epoch(name: str, epoch: int, epochs: int, logs: dict) -> None:
    if epoch % 10 == 0 or epoch == epochs:
        print(f"  {name}: epoch {epoch}/{epochs}, test {100 * logs.get('test_accuracy', float('nan')):.1f} %, "
              f"{logs.get('seconds', 0):.1f} s/epoch", flush=True)


def cost(unit: Unit) -> float:
    """Relative training time of a unit, for the ETA: the GAN scales with its input size, the
    MLP (labeled rows only, no generator) costs a fraction of it."""
    return unit.cell.features * (1.0 if unit.model == "gan" else 0.15)


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)


def restore(units: list[Unit], configs: dict, out_dir: Path, published: Path | None) -> int:
    """Units recorded in the published study CSV (same config digest) are written back into
    `out_dir`, so a fresh checkout resumes where the published study stopped."""
    import pandas as pd

    if published is None or not Path(published).exists():
        return 0
    df = pd.read_csv(published)
    n = 0
    for u in units:
        path, want = unit_file(out_dir, u), digest(configs[u.name])
        if is_done(path, want):
            continue
        rows = df[(df["cell"] == u.cell.name) & (df["model"] == u.model) & (df["seed"] == u.seed)
                  & (df["fold"] == u.fold) & (df["config_digest"] == want)]
        if rows.empty or int(rows["epoch"].max()) != int(rows["epochs"].iloc[0]):
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        rows.sort_values("epoch")[COLUMNS].to_csv(tmp, index=False)
        os.replace(tmp, path)
        n += 1
    return n


def run(units: list[Unit], out_dir: Path, workers: int = 2, extra: tuple[str, ...] = (),
        log_mlflow: bool = True, published: Path | None = None) -> int:
    """Train every unit not already in `out_dir` (or in the `published` CSV); returns the
    number of failures."""
    from omegaconf import OmegaConf
    from tqdm import tqdm

    from mrbench.convergence.tracking import StudyRun

    out_dir.mkdir(parents=True, exist_ok=True)
    configs = {u.name: OmegaConf.to_container(unit_config(u, extra), resolve=True) for u in units}
    restored = restore(units, configs, out_dir, published)
    todo = [u for u in units if not is_done(unit_file(out_dir, u), digest(configs[u.name]))]
    if restored:
        print(f"convergence study: {restored} unit(s) restored from {published}", flush=True)
    print(f"convergence study: {len(units)} units, {len(units) - len(todo)} already recorded in {out_dir}, "
          f"{len(todo)} to train on {workers} worker(s)", flush=True)
    if not todo:
        return 0
    tracker = StudyRun(out_dir) if log_mlflow else None
    failures = 0
    tty = sys.stderr.isatty()
    bar = tqdm(total=len(todo), unit="unit", desc="convergence", dynamic_ncols=True, disable=not tty)
    t0, total_cost, done_cost, n_done = time.perf_counter(), sum(cost(u) for u in todo), 0.0, 0
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init) as ex:
        futures = {ex.submit(train_unit, u, configs[u.name], str(unit_file(out_dir, u))): u for u in todo}
        for fut in as_completed(futures):
            u = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # one bad unit must not lose the others' work
                failures += 1
                (bar.write if tty else print)(f"FAILED {u.name}: {type(exc).__name__}: {exc}")
            else:
                (bar.write if tty else print)(f"done {u.name}: epoch-{len(res['history'])} accuracy {res['final']:.1f} % "
                          f"in {res['seconds'] / 60:.1f} min")
                if tracker is not None:
                    tracker.log_unit(u, configs[u.name], res)
            bar.update(1)
            done_cost, n_done = done_cost + cost(u), n_done + 1
            if not tty:
                elapsed = time.perf_counter() - t0
                eta = elapsed / done_cost * (total_cost - done_cost)
                print(f"[{n_done}/{len(todo)} units] elapsed {elapsed / 60:.0f} min, ETA {eta / 60:.0f} min", flush=True)
    bar.close()
    return failures
