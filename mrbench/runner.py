"""Run one grid point: data -> windows -> features -> folds -> fit/predict per fold -> MLflow.

`run(cfg)` is the whole pipeline for one point of a table's grid and is usable from Python
without Hydra. The MLflow store doubles as the result cache: a point whose finished run has
the same key (resolved config + data fingerprint + code version) is skipped.
"""
from __future__ import annotations

import hashlib
import inspect
import json
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from sklearn.metrics import confusion_matrix
from sklearn.preprocessing import StandardScaler

from mrbench import provenance, tracking
from mrbench.config import ConfigError, validate
from mrbench.progress import Progress
from mrbench.protocols import Fold, make_folds

# Config keys that do not change a result: they are left out of the cache key.
_NOT_IN_KEY = ("force", "experiment_name", "cache_dir", "device", "table", "window_step", "threads", "fold_jobs",
               "stale_hours")


@dataclass
class RunResult:
    """What one grid point produced (or found already finished in the store)."""

    run_id: str
    name: str
    accuracies: list[float] = field(default_factory=list)
    status: str = "FINISHED"
    skipped: bool = False
    wall_time: float = 0.0
    error: str | None = None

    @property
    def mean(self) -> float:
        return float(np.mean(self.accuracies)) if self.accuracies else float("nan")

    @property
    def std(self) -> float:
        return float(np.std(self.accuracies)) if self.accuracies else float("nan")

    def summary(self) -> str:
        if self.status != "FINISHED":
            return f"{self.name}: {self.status} ({self.error}) [run {self.run_id}]"
        verb = "already in the store, skipped" if self.skipped else f"{self.wall_time:.1f} s"
        return (f"{self.name}: accuracy {100 * self.mean:.1f} +- {100 * self.std:.1f} % over "
                f"{len(self.accuracies)} fold(s) ({verb}); logged to {tracking.tracking_uri()} run {self.run_id}")


def axis_of(cfg: DictConfig) -> tuple[str, str]:
    """The table column this grid point fills: which scalar varies, and its value."""
    if cfg.table == 5:
        if cfg.modality.name == "contact_mic":
            return "contact_mic_seconds", f"{cfg.mic_seconds:g}"
        return "force_temperature_seconds", f"{cfg.ft_seconds:g}"
    if cfg.unlabeled_per_class is not None:
        return "unlabeled_per_class", str(cfg.unlabeled_per_class)
    return "labeled_pct", f"{cfg.labeled_pct:g}"


def run_name(cfg: DictConfig, model_name: str) -> str:
    axis, value = axis_of(cfg)
    unit = {"labeled_pct": "%", "force_temperature_seconds": " s", "contact_mic_seconds": " s mic"}.get(axis, "")
    shown = f"u={value}" if axis == "unlabeled_per_class" else f"{value}{unit}"
    prefix = f"table{cfg.table} " if cfg.table is not None else ""
    modality = cfg.modality.name.replace("contact_mic", "microphone").replace("_", "+")
    return f"{prefix}{model_name} {modality} {cfg.protocol.name} {shown}"


def run_key(cfg: DictConfig, model_name: str, data_fingerprint: str) -> str:
    resolved = OmegaConf.to_container(cfg, resolve=True)
    for k in _NOT_IN_KEY:
        resolved.pop(k, None)
    payload = {"config": resolved, "model_name": model_name, "data": data_fingerprint,
               "code": provenance.code_version(), "noise": provenance.noise_generator(cfg.device)}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:24]


def profile_overrides(cfg: DictConfig, model_name: str) -> dict:
    """The profile's budget for this model: `estimator_params`, then `model_params.<model>`."""
    out = dict(cfg.profile.estimator_params or {})
    per_model = OmegaConf.select(cfg, f"profile.model_params.{model_name}") or {}
    out.update(dict(per_model))
    return out


def build_estimator(model_cfg: DictConfig, seed: int, overrides: dict, device: str):
    """Instantiate the model's `_target_`, then apply the profile's budget and the seed to
    whichever of those parameters the estimator (or an estimator nested in it) has."""
    est = instantiate(model_cfg, _convert_="all")
    if not hasattr(est, "fit") or not hasattr(est, "predict"):
        raise ConfigError(f"{model_cfg._target_} is not an estimator: it needs fit(X, y) and predict(X)")
    params = est.get_params(deep=True) if hasattr(est, "get_params") else {}
    updates = {}
    for name in params:
        leaf = name.rsplit("__", 1)[-1]
        if leaf == "random_state":
            updates[name] = seed
        elif leaf == "device" and "__" not in name:
            updates[name] = device
        elif leaf in overrides:
            updates[name] = overrides[leaf]
    if updates:
        est.set_params(**updates)
    return est


def keep_paper_epoch_length(est, fold: Fold) -> None:
    """Table 6 hands the model only its pool, but the paper's epoch stays floor(fold / batch)
    iterations (the small pool is repeated), so models with an epoch length get it set."""
    params = est.get_params() if hasattr(est, "get_params") else {}
    if fold.fold_size > len(fold.train) and params.get("iterations_per_epoch", 0) is None and "batch_size" in params:
        est.set_params(iterations_per_epoch=max(1, fold.fold_size // int(params["batch_size"])))


def use_batched_folds(est, cfg: DictConfig, folds: list[Fold]) -> bool:
    """Whether to train all folds as one stacked model (`fit_folds`): only where the model
    offers it, the folds have equal sizes, and it is asked for (auto: on a GPU)."""
    if not hasattr(est, "fit_folds") or len(folds) < 2:
        return False
    choice = str(cfg.batch_folds).lower()
    if choice == "false":
        return False
    if choice == "auto":
        import torch

        if not (cfg.device in ("cuda", "auto") and torch.cuda.is_available()):
            return False
    return len({(len(f.train), len(f.labeled)) for f in folds}) == 1


def fit_rows(est, fold: Fold, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows and labels handed to `fit`: semi-supervised models get the whole training fold
    with -1 for unlabeled rows, supervised ones only the labeled rows."""
    from baselines import is_semi_supervised

    labels = fold.fit_labels(y)
    if is_semi_supervised(est):
        return fold.train, labels
    keep = labels != -1
    return fold.train[keep], labels[keep]


def _fit(est, X, y, progress: Progress | None, eval_set=None) -> None:
    params = inspect.signature(est.fit).parameters
    kwargs = {}
    if progress is not None and "epoch_callback" in params:
        kwargs["epoch_callback"] = progress.epoch_callback
    if eval_set is not None and "eval_set" in params:
        kwargs["eval_set"] = eval_set
    est.fit(X, y, **kwargs)


def _log_artifacts(run_id: str, cfg: DictConfig, title: str, rows: list[dict], fold_rows: list[dict],
                   n_classes: int) -> None:
    import pandas as pd

    from mrbench.plots import confusion_figure

    c = tracking.client()
    c.log_text(run_id, OmegaConf.to_yaml(cfg, resolve=True), "config.yaml")
    preds = pd.DataFrame(rows)
    folds = pd.DataFrame(fold_rows)
    cm = confusion_matrix(preds.y_true, preds.y_pred, labels=list(range(n_classes)))
    with tempfile.TemporaryDirectory() as tmp:
        preds.to_csv(Path(tmp) / "predictions.csv", index=False)
        folds.to_csv(Path(tmp) / "folds.csv", index=False)
        from mrbench.data.materials import MATERIALS

        names = list(MATERIALS)[:n_classes]
        pd.DataFrame(cm, index=names, columns=names).to_csv(Path(tmp) / "confusion.csv")
        fig = confusion_figure(cm, names, title=title)
        fig.savefig(Path(tmp) / "confusion.png", dpi=100, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(fig)
        for f in ("predictions.csv", "folds.csv", "confusion.csv", "confusion.png"):
            c.log_artifact(run_id, str(Path(tmp) / f))


def _skip_or_clean(exp_id: str, key: str, force: bool, stale_seconds: float):
    """The run that makes this one unnecessary (finished, or still running in another live
    process), if any; runs that were killed are closed as KILLED so they get rerun."""
    for r in tracking.find_runs(exp_id, key):
        status = r.info.status
        if status == "RUNNING":
            if tracking.is_orphaned(r, stale_seconds):
                tracking.mark_killed(r, "its process died before it finished (killed); rerun")
            elif not force:
                return r
        elif status == "FINISHED" and not force:
            return r
    return None


def load_features(cfg: DictConfig):
    """Windows and the feature matrix for this grid point (features cached on disk)."""
    from mrbench.data.sources import load_windows
    from mrbench.features import cached_features

    windows = load_windows(
        cfg.data.source, root=cfg.data.root, ft_seconds=float(cfg.ft_seconds), mic_seconds=float(cfg.mic_seconds),
        objects_per_material=int(cfg.data.objects_per_material),
        touches_per_object=int(cfg.data.touches_per_object), seed=int(cfg.data.seed),
    )
    X = cached_features(windows, cfg.modality.name, cfg.cache_dir)
    return windows, X


def _train_folds(cfg: DictConfig, folds: list[Fold], X: np.ndarray, y: np.ndarray, overrides: dict,
                 progress: Progress, probe):
    """Yield (fold, fitted model, its test features, n fit rows, n labeled, fit seconds) per fold.

    One fold at a time by default; all folds as one batched model (`fit_folds`) where
    `use_batched_folds` says so. Either way, standardisation is fitted on the fold's training
    rows only, and a fold's model never sees its test rows.
    """
    if use_batched_folds(probe, cfg, folds):
        keep_paper_epoch_length(probe, folds[0])
        fit_sets = [fit_rows(probe, f, y) for f in folds]
        for f, (rows_idx, _) in zip(folds, fit_sets):
            assert not np.isin(rows_idx, f.test).any(), "a test row reached fit"
        t_fit = time.perf_counter()
        models = probe.fit_folds(X, [r for r, _ in fit_sets], [lab for _, lab in fit_sets], standardize=True)
        fit_time = (time.perf_counter() - t_fit) / len(folds)
        for i, (f, est, (rows_idx, labels)) in enumerate(zip(folds, models, fit_sets)):
            progress.start_fold(i)
            yield f, est, X[f.test], len(rows_idx), int((labels != -1).sum()), fit_time
        return
    jobs = fold_jobs(cfg, probe, folds)
    if jobs > 1:
        from joblib import Parallel, delayed

        tasks = (delayed(_fit_one)(cfg.model, int(cfg.seed), overrides, cfg.device, X, y, f) for f in folds)
        for i, out in enumerate(Parallel(n_jobs=jobs, return_as="generator")(tasks)):
            progress.start_fold(i)
            yield out
        return
    for i, fold in enumerate(folds):
        progress.start_fold(i)
        yield _fit_one(cfg.model, int(cfg.seed), overrides, cfg.device, X, y, fold, progress)


def fold_jobs(cfg: DictConfig, probe, folds: list[Fold]) -> int:
    """Processes to fit folds in parallel: CPU baselines (no batched path of their own) use
    the machine's cores; neural models manage their own threads, so they get one."""
    choice = cfg.fold_jobs
    if choice is None:
        return 1
    if str(choice) == "auto":
        if hasattr(probe, "fit_folds"):
            return 1
        return max(1, min(len(folds), os.cpu_count() or 1))
    return max(1, int(choice))


def _fit_one(model_cfg, seed: int, overrides: dict, device: str, X: np.ndarray, y: np.ndarray, fold: Fold,
             progress: Progress | None = None):
    """Fit one fold's model on its training rows, standardised with their own statistics."""
    est = build_estimator(model_cfg, seed, overrides, device)
    keep_paper_epoch_length(est, fold)
    rows_idx, labels = fit_rows(est, fold, y)
    assert not np.isin(rows_idx, fold.test).any(), "a test row reached fit"
    scaler = StandardScaler().fit(X[fold.train])
    X_fit = scaler.transform(X[rows_idx]).astype(np.float32)
    X_test = scaler.transform(X[fold.test]).astype(np.float32)
    t_fit = time.perf_counter()
    _fit(est, X_fit, labels, progress)
    return fold, est, X_test, len(rows_idx), int((labels != -1).sum()), time.perf_counter() - t_fit


def run(cfg: DictConfig, model_name: str | None = None, progress_stream=None) -> RunResult:
    """Run (or reuse) one grid point and log it; raises on failure after recording it FAILED."""
    validate(cfg)
    if cfg.threads:
        import torch

        torch.set_num_threads(int(cfg.threads))
    model_name = model_name or str(cfg.model._target_).rsplit(".", 1)[-1].lower()
    t0 = time.perf_counter()
    exp_id = tracking.experiment_id(cfg.experiment_name)
    windows, X = load_features(cfg)
    y = np.asarray(windows.y)
    groups = np.asarray(windows.groups)
    name = run_name(cfg, model_name)
    key = run_key(cfg, model_name, windows.fingerprint)

    done = _skip_or_clean(exp_id, key, bool(cfg.force), float(cfg.stale_hours) * 3600)
    if done is not None and done.info.status == "RUNNING":
        where = f"{done.data.tags.get(tracking.HOST_TAG)} pid {done.data.tags.get(tracking.PID_TAG)}"
        return RunResult(done.info.run_id, done.info.run_name, status="RUNNING", skipped=True,
                         error=f"already running in another process ({where}); not started twice")
    if done is not None:
        if cfg.table is not None:
            tables = set(filter(None, done.data.tags.get("tables", "").split(",")))
            if str(cfg.table) not in tables:
                tables.add(str(cfg.table))
                tracking.client().set_tag(done.info.run_id, "tables", ",".join(sorted(tables)))
        hist = tracking.client().get_metric_history(done.info.run_id, "fold_accuracy")
        accs = [m.value for m in sorted(hist, key=lambda m: m.step)]
        return RunResult(done.info.run_id, done.info.run_name, accs, skipped=True)

    max_folds = cfg.protocol.max_folds
    if max_folds is None:
        max_folds = (cfg.profile.max_folds or {}).get(cfg.protocol.name)
    folds = make_folds(y, groups, cfg.protocol.name, float(cfg.labeled_pct), int(cfg.seed),
                       unlabeled_per_class=cfg.unlabeled_per_class, max_folds=max_folds)
    overrides = profile_overrides(cfg, model_name)
    # Built up front so a bad model config fails before a run is recorded; it also decides
    # how the folds are trained (batched, parallel processes or one by one).
    probe = build_estimator(cfg.model, int(cfg.seed), overrides, cfg.device)

    axis, axis_value = axis_of(cfg)
    versions = provenance.package_versions()
    tags = {
        tracking.RUN_KIND_TAG: "grid_point", tracking.KEY_TAG: key,
        "model": model_name, "modality": cfg.modality.name, "protocol": cfg.protocol.name,
        "profile": cfg.profile.name, "table": "" if cfg.table is None else str(cfg.table),
        "tables": "" if cfg.table is None else str(cfg.table),
        "axis": axis, "axis_value": axis_value,
        "data.source": windows.source, "data.fingerprint": windows.fingerprint,
        "data.n_objects": str(len(np.unique(groups))), "data.n_touches": str(len(y)),
        "code.version": provenance.code_version(), "git.commit": provenance.git_commit(),
        "device": provenance.device_description(cfg.device),
        "noise.source": provenance.noise_source(cfg.device),
        **{f"versions.{k}": v for k, v in versions.items()},
    }
    parent = tracking.start_run(exp_id, name, tags)
    params = tracking.flatten(OmegaConf.to_container(cfg, resolve=True))
    params.update({"model": model_name, "modality": cfg.modality.name, "protocol": cfg.protocol.name,
                   "n_folds": str(len(folds))})
    tracking.log_params(parent, params)

    progress = Progress(name, len(folds), stream=progress_stream)
    progress.start()
    accs, fit_times, pred_times, rows, fold_rows = [], [], [], [], []
    n_classes = int(y.max()) + 1
    try:
        for i, (fold, est, X_test, n_fit, n_labeled, fit_time) in enumerate(
                _train_folds(cfg, folds, X, y, overrides, progress, probe)):
            child = tracking.start_run(exp_id, f"{name} fold {fold.index}", {
                tracking.RUN_KIND_TAG: "fold", "fold": str(fold.index), "test_group": fold.test_group,
                "model": model_name}, parent_id=parent)
            t_pred = time.perf_counter()
            pred = np.asarray(est.predict(X_test))
            pred_time = time.perf_counter() - t_pred
            acc = float(np.mean(pred == y[fold.test]))
            accs.append(acc)
            fit_times.append(fit_time)
            pred_times.append(pred_time)
            tracking.log_metrics(child, {"accuracy": acc, "fit_time": fit_time, "predict_time": pred_time,
                                         "n_train": n_fit, "n_labeled": n_labeled, "n_test": len(fold.test)})
            tracking.log_curves(child, list(getattr(est, "history_", []) or []))
            tracking.log_metrics(parent, {"fold_accuracy": acc}, step=fold.index)
            tracking.end_run(child)
            tracking.heartbeat(parent)
            fold_rows.append({"fold": fold.index, "test_group": fold.test_group, "accuracy": acc,
                              "n_test": len(fold.test), "n_train": n_fit, "n_labeled": n_labeled,
                              "fit_time": fit_time})
            rows.extend({"fold": fold.index, "row": int(r), "object": str(groups[r]), "y_true": int(y[r]),
                         "y_pred": int(p)} for r, p in zip(fold.test, pred))
            progress.end_fold(acc)
    except KeyboardInterrupt:
        _close_open_children(exp_id, parent)
        tracking.end_run(parent, "KILLED", "interrupted (SIGINT) before it finished; rerun")
        raise
    except Exception as exc:  # recorded, then re-raised for the caller to decide
        _close_open_children(exp_id, parent, "FAILED")
        tracking.end_run(parent, "FAILED", f"{type(exc).__name__}: {exc}")
        result = RunResult(parent, name, accs, status="FAILED", error=f"{type(exc).__name__}: {exc}",
                           wall_time=time.perf_counter() - t0)
        exc.mrbench_result = result
        raise

    wall = time.perf_counter() - t0
    tracking.log_metrics(parent, {
        "accuracy_mean": float(np.mean(accs)), "accuracy_std": float(np.std(accs)), "n_folds": len(accs),
        "fit_time_mean": float(np.mean(fit_times)), "predict_time_mean": float(np.mean(pred_times)),
        "wall_time": wall})
    _log_artifacts(parent, cfg, name, rows, fold_rows, n_classes)
    tracking.end_run(parent)
    return RunResult(parent, name, accs, wall_time=wall)


def _close_open_children(exp_id: str, parent: str, status: str = "KILLED") -> None:
    from mlflow.entities import ViewType

    c = tracking.client()
    for child in c.search_runs([exp_id], filter_string=f"tags.`mlflow.parentRunId` = '{parent}'",
                               run_view_type=ViewType.ACTIVE_ONLY):
        if child.info.status == "RUNNING":
            c.set_terminated(child.info.run_id, status=status)
