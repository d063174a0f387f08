"""The Hydra task of one grid point: join the pure evaluation to the results store.

`run(cfg)` validates the config, finds or claims the grid point in the store, evaluates it
(`mrbench.evaluation`, which knows nothing of MLflow) and records each fold as it arrives.
Usable from Python without Hydra. A point whose finished run has the same key (resolved
config + data fingerprint + its model's code key + noise generator) is skipped.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

from mrbench import fingerprints, fold_resume, provenance, run_artifacts, time_estimate, tracking
from mrbench.code_keys import code_key
from mrbench.config import ConfigError, validate
from mrbench.cpu import bf16_path, cpu_summary
from mrbench.evaluation import batching_applies, evaluate, is_fold_evaluator, parallel_folds
from mrbench.progress import Progress, grid_prefix
from mrbench.protocols import make_folds
from mrbench.interrupts import held_interrupts, recorded_reason
from mrbench.results_store import Busy, Claim, Finished

# `fold_jobs=auto` fits folds in a process pool only on data of at least this many touches: a
# worker's start-up (torch, scikit-learn, MLflow imported afresh, 5-15 s on 2 cores) costs more than
# the folds of a smaller set (the smoke profile's 72 touches fit in a fraction of a second each).
POOL_MIN_TOUCHES = 1000

# Config keys that do not change a result: they are left out of the cache key.
NOT_IN_KEY = ("force", "experiment_name", "cache_dir", "device", "table", "window_step", "threads", "fold_jobs",
              "stale_hours", "batch_folds")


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
    key: str = ""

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
    """Short enough for MLflow's run-name column (about 23 characters): 'T1 gan F+T+M 4%'
    (modality sets abbreviated as the paper's tables do; a table fixes the protocol, so only a
    point outside the tables names it: 'svm F+T kfold6 100%')."""
    axis, value = axis_of(cfg)
    unit = {"labeled_pct": "%", "force_temperature_seconds": " s", "contact_mic_seconds": " s"}.get(axis, "")
    shown = f"u={value}" if axis == "unlabeled_per_class" else f"{value}{unit}"
    prefix = f"T{cfg.table} " if cfg.table is not None else ""
    tokens = cfg.modality.name.replace("contact_mic", "M").split("_")
    short = {"force": "F", "temperature": "T", "M": "M"}
    modality = "+".join(short[t] for t in tokens) if all(t in short for t in tokens) else cfg.modality.name
    protocol = "" if cfg.table is not None else f" {cfg.protocol.name}"
    return f"{prefix}{model_name} {modality}{protocol} {shown}"


def _param_names(target: str) -> set[str] | None:
    try:
        cls = get_class(target)
    except Exception:  # reported by build_estimator with the config's own words
        return None
    if hasattr(cls, "_get_param_names"):
        return set(cls._get_param_names())
    import inspect

    try:
        return {p for p in inspect.signature(cls).parameters if p not in ("self", "args", "kwargs")}
    except (TypeError, ValueError):  # builtins without a signature: build_estimator will refuse them
        return None


AUTO_PRECISION = "auto"


def auto_precision(device: str) -> str:
    """What `precision: auto` trains in: bfloat16 on a CPU with bf16 matmul instructions (1.45-1.9x
    float32's speed there; whether it changes results is what `benchmarks/precision_study.py` tests),
    float32 elsewhere (emulated bf16 is ~10x slower; GPUs were not studied). Resolved here, before
    the store key, so the key and the run's params name the precision actually used."""
    from mrbench.nets import resolve_device

    try:
        on_cpu = resolve_device(device).type == "cpu"
    except ValueError:  # an unusable device is reported by the run itself
        on_cpu = False
    return "bfloat16" if on_cpu and bf16_path() != "none" else "float32"


def model_overrides(overrides) -> set[str]:
    """The model parameters a command line sets itself (`model.epochs=10`, `+model.x=1`,
    `++model.x=1`, or deletes, `~model.epochs`: the model's own default): those are the user's,
    and a profile's budget does not overwrite them."""
    from mrbench import overrides as overrides_of

    return {key[len("model."):] for key in overrides_of.keys(overrides)
            if key.startswith("model.") and key.count(".") == 1}


def hydra_overrides() -> list[str]:
    """This job's command-line overrides when Hydra runs it (each job of a sweep its own), else none."""
    from hydra.core.hydra_config import HydraConfig

    return list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []


def prepare(cfg: DictConfig, model_name: str, overrides=()) -> DictConfig:
    """The grid point's config with its profile's budget applied by name: the profile's
    `model_params.<model>` entries set those top-level parameters of `model` and nothing
    else (a nested estimator's `batch_size` is never touched), except a parameter the command
    line sets itself (`overrides`: `profile=quick model.epochs=10` trains 10 epochs). Also gives
    the model the run's `seed` as `random_state` and `device`, where it has them and its config
    leaves them unset, and turns `precision: auto` into this machine's precision (`auto_precision`)."""
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    if not isinstance(out.get("model"), DictConfig) or "_target_" not in out.model:
        return out
    names = _param_names(str(out.model._target_))
    budget = OmegaConf.select(out, f"profile.model_params.{model_name}") or {}
    users = model_overrides(overrides)
    for k, v in dict(budget).items():
        if names is not None and k not in names:
            raise ConfigError(
                f"profile {out.profile.name} sets model_params.{model_name}.{k}, but {out.model._target_} has no "
                f"parameter {k!r} (it has: {', '.join(sorted(names))}); fix conf/profile/{out.profile.name}.yaml")
        if k not in users:
            out.model[k] = v
    if out.model.get("precision") == AUTO_PRECISION:
        out.model.precision = auto_precision(str(OmegaConf.select(out, "device", default="cpu")))
    if names is not None:
        if "random_state" in names and "random_state" not in out.model:
            out.model.random_state = "${seed}"
        if "device" in names and "device" not in out.model:
            out.model.device = "${device}"
    return out


def run_key(cfg: DictConfig, model_name: str, fingerprint: str | None) -> str | None:
    """The grid point's store key; None when the data's fingerprint is not known yet.

    `cfg` is prepared (`prepare`): its profile's budget for this model is already in `model`,
    so the profile's `model_params` are left out; another model's budget changing (the
    convergence study raising the MLP's epochs) must not rerun this model's points.
    """
    fingerprint = fingerprint or fingerprints.remembered(cfg)
    if fingerprint is None:
        return None
    resolved = OmegaConf.to_container(cfg, resolve=True)
    for k in NOT_IN_KEY:
        resolved.pop(k, None)
    if isinstance(resolved.get("profile"), dict):
        resolved["profile"].pop("model_params", None)
    target = str(OmegaConf.select(cfg, "model._target_"))
    payload = {"config": resolved, "model_name": model_name, "data": fingerprint, "code": code_key(target),
               "noise": provenance.noise_generator(cfg.device)}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:24]


def build_estimator(model_cfg: DictConfig | dict):
    """Instantiate the model's `_target_` exactly as configured."""
    est = instantiate(model_cfg, _convert_="all")
    if is_fold_evaluator(est):
        if hasattr(est, "check_ready"):
            est.check_ready()
        return est
    if not hasattr(est, "fit") or not hasattr(est, "predict"):
        raise ConfigError(f"{model_cfg['_target_']} is not an estimator: it needs fit(X, y) and predict(X)")
    return est


def load_windows_of(cfg: DictConfig):
    """This grid point's windows (cached on disk), their fingerprint remembered for its key."""
    from mrbench.data.sources import load_windows

    windows = load_windows(
        cfg.data.source, root=cfg.data.root, ft_seconds=float(cfg.ft_seconds), mic_seconds=float(cfg.mic_seconds),
        objects_per_material=cfg.data.objects_per_material, touches_per_object=cfg.data.touches_per_object,
        seed=int(cfg.data.seed), cache_dir=cfg.cache_dir,
    )
    fingerprints.remember(cfg, windows.fingerprint)
    return windows


def load_features(cfg: DictConfig):
    """Windows and the feature matrix for this grid point (both cached on disk)."""
    from mrbench.features import cached_features

    windows = load_windows_of(cfg)
    X = cached_features(windows, cfg.modality.name, cfg.cache_dir)
    return windows, X


def max_folds_of(cfg: DictConfig) -> int | None:
    """How many of the protocol's folds a grid point evaluates: the protocol's own cap, else its
    profile's (None: all)."""
    max_folds = cfg.protocol.max_folds
    if max_folds is None:
        max_folds = (cfg.profile.max_folds or {}).get(cfg.protocol.name)
    return max_folds


def folds_of(cfg: DictConfig, y: np.ndarray, groups: np.ndarray):
    return make_folds(y, groups, cfg.protocol.name, float(cfg.labeled_pct), int(cfg.seed),
                      unlabeled_per_class=cfg.unlabeled_per_class, max_folds=max_folds_of(cfg),
                      cap_pool=bool(cfg.profile.get("cap_unlabeled_pool", False)))


def _tags(cfg, model_name, key, windows, groups, y) -> dict[str, str]:
    axis, axis_value = axis_of(cfg)
    target = str(cfg.model._target_)
    return {
        tracking.RUN_KIND_TAG: "grid_point", tracking.KEY_TAG: key,
        "model": model_name, "modality": cfg.modality.name, "protocol": cfg.protocol.name,
        "profile": cfg.profile.name, "table": "" if cfg.table is None else str(cfg.table),
        "tables": "" if cfg.table is None else str(cfg.table),
        "axis": axis, "axis_value": axis_value,
        "data.source": windows.source, "data.fingerprint": windows.fingerprint,
        "data.n_objects": str(len(np.unique(groups))), "data.n_touches": str(len(y)),
        "code.version": code_key(target), "git.commit": provenance.git_commit(),
        "device": provenance.device_description(cfg.device),
        tracking.CPU_TAG: provenance.cpu_description(),
        "noise.source": provenance.noise_source(cfg.device),
        **{f"versions.{k}": v for k, v in provenance.package_versions().items()},
    }


def _skipped(found, cfg, store, key: str) -> RunResult:
    if isinstance(found, Busy):
        return RunResult(found.run_id, "", status="RUNNING", skipped=True, key=key,
                         error=f"already running in another process ({found.where}); not started twice")
    if cfg.table is not None:
        store.add_table(found.run_id, int(cfg.table))
    return RunResult(found.run_id, found.name, found.accuracies, skipped=True, key=key)


def _say(stream, text: str) -> None:
    import sys

    print(f"{grid_prefix()}{text}", file=stream or sys.stderr, flush=True)


def _data_words(cfg: DictConfig) -> str:
    if cfg.data.source == "simulated":
        return f"{6 * cfg.data.objects_per_material} objects x {cfg.data.touches_per_object} touches, seed {cfg.data.seed}"
    return f"files in {cfg.data.root}"


def _plan(cfg: DictConfig, model_name: str, n_folds: int, width: int, workers: int, store,
          key: str = "", kept=()) -> str:
    """What is about to run, and how long it should take: from the folds `kept` from this key's
    unfinished attempts where they were timed on this CPU, else from other finished runs in the store."""
    what = (f"profile {cfg.profile.name}: {n_folds} fold(s) of {model_name} on {cfg.modality.name} "
            f"({width:,} features), {cfg.protocol.name}")
    labels = time_estimate.labels_of_config(cfg)
    cpu = provenance.cpu_description()
    try:
        runs = store.finished_fold_times({"model": model_name, "profile": cfg.profile.name})  # every protocol
        guess = time_estimate.estimate(runs, width, labels, n_folds, workers, protocol=cfg.protocol.name,
                                       cpu=cpu, precision=time_estimate.precision_of_config(cfg))
    except Exception:  # an estimate is a nicety; never a reason to stop
        guess = None
    try:
        done = [d for d in store.completed_folds([key]).get(key, []) if d.fold in kept] if kept else []
        guess = time_estimate.best(time_estimate.from_completed(done, n_folds, workers, cpu), guess)
    except Exception:
        pass
    return f"{what}; {time_estimate.describe(guess, workers)}"


def _kept_folds(cfg, store, key: str, folds, y) -> dict:
    """Folds an unfinished earlier attempt at this key completed (`mrbench.fold_resume`); none
    with force=true, and none from a store that cannot say."""
    if cfg.force or not hasattr(store, "earlier_folds"):
        return {}
    try:
        return fold_resume.keep(store.earlier_folds(key), folds, y)
    except Exception:  # keeping folds saves time; failing to is never a reason to stop
        return {}


def _evaluate_and_record(cfg, model_name, probe, X, y, folds, claim, store, progress_stream) -> list:
    """Evaluate every fold not kept from an unfinished earlier attempt, recording each in the
    store as it completes."""
    make_estimator = functools.partial(build_estimator, OmegaConf.to_container(cfg.model, resolve=True))
    number = {f.index: i + 1 for i, f in enumerate(folds)}
    kept = _kept_folds(cfg, store, claim.key, folds, y)
    todo = [f for f in folds if f.index not in kept]
    batch = batching_applies(probe, cfg.batch_folds, cfg.device, todo)
    jobs = 1 if batch else parallel_folds(probe, cfg.fold_jobs, len(todo))
    if jobs > 1 and str(cfg.fold_jobs) == "auto" and len(y) < POOL_MIN_TOUCHES:
        jobs = 1  # each pool worker is a fresh interpreter: seconds of imports for folds that fit in less
    _say(progress_stream, _plan(cfg, model_name, len(todo), X.shape[1], jobs, store, claim.key, set(kept)))
    progress = Progress(claim.name, len(todo), stream=progress_stream, numbers=[number[f.index] for f in todo],
                        total=len(folds), stacked=batch)
    progress.start()
    records = []

    def record(rec, kept_from=None):
        rec = dataclasses.replace(rec, fold_number=number[rec.fold])
        records.append(rec)
        store.record_fold(claim, {**rec.summary(), "model": model_name, "n_folds": len(folds)}, rec.history,
                          fold_resume.payload(rec), kept_from=kept_from)
        return rec

    try:
        for index in sorted(kept, key=number.get):
            rec = record(kept[index].record, kept_from=kept[index].run_id)
            progress.kept_fold(rec.fold_number, rec.accuracy, kept[index].run_id)
        if jobs > 1 and not is_fold_evaluator(probe):
            fold_records, seconds = _folds_in_workers(make_estimator, X, y, todo, jobs, progress), True
        else:
            fold_records = evaluate(make_estimator, X, y, todo, batch=batch, jobs=jobs, progress=progress,
                                    context={"labeled_pct": float(cfg.labeled_pct), "seed": int(cfg.seed)})
            seconds = False
        for rec in fold_records:
            record(rec)
            progress.end_fold(rec.accuracy, rec.fit_time + rec.predict_time if seconds or batch else None)
    except Exception as exc:
        exc.mrbench_records = records  # the folds that did finish, for the failure's summary
        raise
    return sorted(records, key=lambda r: r.fold_number)


def _folds_in_workers(make_estimator, X, y, folds, jobs: int, progress):
    """Folds fitted `jobs` at a time in joblib's processes, as `evaluate(jobs=...)` fits them
    (the same `_fit_one` per fold), but each with an epoch callback that prints its progress:
    evaluation.py is part of every grid point's code key, so this lives here."""
    from joblib import Parallel, delayed

    tasks = (delayed(_fit_in_worker)(make_estimator, X, y, f, i + 1, progress.worker_callback(i))
             for i, f in enumerate(folds))
    for i, rec in enumerate(Parallel(n_jobs=jobs, return_as="generator")(tasks)):
        progress.start_fold(i)
        yield rec


def _fit_in_worker(*args):
    """`evaluation._fit_one` in a pool's worker, which also ends without the teardown collections
    (`mrbench.quick_exit`): the pool's workers are shut down when the command exits, which waits for them."""
    from mrbench.evaluation import _fit_one
    from mrbench.quick_exit import skip_exit_collections

    skip_exit_collections()
    return _fit_one(*args)


def open_store(cfg: DictConfig):
    """The results store this grid point records in (checked: a broken store stops here)."""
    from mrbench.mlflow_store import MlflowStore

    store = MlflowStore(cfg.experiment_name, float(cfg.stale_hours))
    store.check()
    return store


def _set_threads(cfg: DictConfig, progress_stream) -> None:
    """`threads` as configured, else chosen from the machine's load and bench (mrbench.threads)."""
    import torch

    from mrbench import threads

    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
        return
    choice = threads.choose()
    torch.set_num_threads(choice.threads)
    _say(progress_stream, f"threads: {choice.threads} ({choice.why}; set threads=N to choose)")


def _warn_emulated_bf16(cfg: DictConfig, progress_stream) -> None:
    """bf16 on a CPU without bf16 matmul instructions is emulated, ~10x slower than float32:
    say so before hours are spent on it (the run still does what it was told)."""
    from mrbench.nets import resolve_device

    if OmegaConf.select(cfg, "model.precision") != "bfloat16" or bf16_path() != "none":
        return
    if resolve_device(str(cfg.device)).type != "cpu":
        return
    _say(progress_stream, f"warning: precision=bfloat16 on {cpu_summary()}, which has no bf16 matmul instructions: "
                          "torch emulates them, about 10x slower than float32 here (make bench measures it); "
                          "use model.precision=float32")


def run(cfg: DictConfig, model_name: str | None = None, progress_stream=None, store=None,
        overrides: list[str] | None = None) -> RunResult:
    """Run (or reuse) one grid point and record it; raises on failure after recording it FAILED.
    `overrides`: the command line the config was composed with (what `prepare` keeps from the
    profile's budget); by default the running Hydra job's, none outside one."""
    validate(cfg)
    _set_threads(cfg, progress_stream)
    model_name = model_name or str(cfg.model._target_).rsplit(".", 1)[-1].lower()
    cfg = prepare(cfg, model_name, hydra_overrides() if overrides is None else overrides)
    _warn_emulated_bf16(cfg, progress_stream)  # after prepare: a profile's precision counts too
    t0 = time.perf_counter()
    probe = build_estimator(cfg.model)  # a bad model config fails before anything is recorded
    store = store or open_store(cfg)
    key = run_key(cfg, model_name, None)
    if key is not None and not cfg.force:
        found = store.lookup(key)
        if found is not None:
            return _skipped(found, cfg, store, key)

    _say(progress_stream, f"loading data: {cfg.data.source} ({_data_words(cfg)}), windows {cfg.ft_seconds:g} s "
                          f"force/temperature, {cfg.mic_seconds:g} s microphone, features {cfg.modality.name} ...")
    t_load = time.perf_counter()
    windows, X = load_features(cfg)
    _say(progress_stream, f"loaded {len(windows.y)} touches x {X.shape[1]} features in "
                          f"{time.perf_counter() - t_load:.1f} s")
    y, groups = np.asarray(windows.y), np.asarray(windows.groups)
    key = run_key(cfg, model_name, windows.fingerprint)
    folds = folds_of(cfg, y, groups)
    name = run_name(cfg, model_name)
    params = tracking.flatten(OmegaConf.to_container(cfg, resolve=True))
    params.update({"model": model_name, "modality": cfg.modality.name, "protocol": cfg.protocol.name,
                   "n_folds": str(len(folds))})
    claim, records, finished = None, [], False
    try:  # from the claim on, any way out records the point: finished, failed or killed
        with held_interrupts():  # a Ctrl-C here would leave a half-made claim nobody closes
            claim = store.claim(key, name, _tags(cfg, model_name, key, windows, groups, y), params, bool(cfg.force))
        if isinstance(claim, (Finished, Busy)):
            return _skipped(claim, cfg, store, key)
        records = _evaluate_and_record(cfg, model_name, probe, X, y, folds, claim, store, progress_stream)
        accs = [r.accuracy for r in records]
        wall = time.perf_counter() - t0
        metrics = {"accuracy_mean": float(np.mean(accs)), "accuracy_std": float(np.std(accs)),
                   "n_folds": len(accs), "fit_time_mean": float(np.mean([r.fit_time for r in records])),
                   "predict_time_mean": float(np.mean([r.predict_time for r in records])), "wall_time": wall}
        with tempfile.TemporaryDirectory() as tmp, held_interrupts():  # never a stored result turned KILLED
            store.finish(claim, metrics, run_artifacts.write(Path(tmp), cfg, name, records, y, groups))
            finished = True  # set before a held Ctrl-C is delivered
    except KeyboardInterrupt as stop:  # Ctrl-C, or SIGTERM as `interrupts.Terminated`
        if isinstance(claim, Claim) and not finished:
            with held_interrupts():  # a second Ctrl-C must not leave the point RUNNING
                store.kill(claim, f"{recorded_reason(stop)} before it finished; rerun")
        raise
    except Exception as exc:  # recorded, then re-raised for the caller to decide
        if not isinstance(claim, Claim):
            raise  # the store refused the claim: nothing of this point was recorded
        reason = f"{type(exc).__name__}: {exc}"
        store.fail(claim, reason)
        done = getattr(exc, "mrbench_records", records)
        exc.mrbench_result = RunResult(claim.run_id, name, [r.accuracy for r in done], status="FAILED",
                                       error=reason, wall_time=time.perf_counter() - t0, key=key)
        raise
    return RunResult(claim.run_id, name, accs, wall_time=wall, key=key)
