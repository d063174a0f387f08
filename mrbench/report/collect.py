"""Read the MLflow store into a tidy frame: one row per grid-point run, nothing recomputed.

The report reads the store alone (never the code that made it), through `MlflowClient`:
`search_runs` for tags, params and last metric values; `get_metric_history` for the per-fold
accuracies (`search_runs` keeps only the last value); artifacts (`folds.csv`, `confusion.csv`)
only where a figure needs them.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import mrbench.telemetry_off  # noqa: F401  (before MLflow: its telemetry stays off)
from mlflow.entities import ViewType
from mlflow.tracking import MlflowClient

from mrbench import tracking

GRID_POINT = "grid_point"
FILL_HINT = ("fill it with `make tables` (all six tables), or one sweep, e.g. "
             "`python -m mrbench -m +experiment=table1 profile=quick`")


class ReportError(RuntimeError):
    """The store cannot give a report; the message says which store was read and how to fill it."""


@dataclass(frozen=True)
class Store:
    client: MlflowClient
    uri: str
    experiment_name: str
    experiment_id: str


def open_store(experiment: str = "mrbench", tracking_uri: str | None = None) -> Store:
    """Connect to the store (MLFLOW_TRACKING_URI, else the project's SQLite) and find the experiment."""
    uri = tracking_uri or tracking.tracking_uri()
    if uri.startswith("sqlite:///") and not Path(uri[len("sqlite:///"):]).exists():
        raise ReportError(f"there is no MLflow store at {uri} (set MLFLOW_TRACKING_URI to read another); "
                          f"{FILL_HINT}")  # checked first: opening a missing SQLite store would create it
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        names = sorted(e.name for e in client.search_experiments())
        raise ReportError(f"no experiment {experiment!r} in the MLflow store {uri} (it has: "
                          f"{', '.join(names) or 'none'}); {FILL_HINT}, or choose one with --experiment")
    return Store(client, uri, experiment, exp.experiment_id)


def _float(value, default=np.nan) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return default


def _tables(tags: dict) -> tuple[int, ...]:
    raw = [tags.get("table", "")] + tags.get("tables", "").split(",")
    return tuple(sorted({int(t) for t in raw if t.strip().isdigit()}))


def _row(run) -> dict:
    tags, params, metrics = run.data.tags, run.data.params, run.data.metrics
    return {
        "run_id": run.info.run_id, "run_name": run.info.run_name, "status": run.info.status,
        "start_time": pd.to_datetime(run.info.start_time, unit="ms", utc=True),
        "model": tags.get("model", params.get("model", "")),
        "modality": tags.get("modality", params.get("modality", "")),
        "protocol": tags.get("protocol", params.get("protocol", "")),
        "profile": tags.get("profile", params.get("profile.name", "")),
        "source": tags.get("data.source", params.get("data.source", "")),
        "fingerprint": tags.get("data.fingerprint", ""),
        "git_commit": tags.get("git.commit", ""), "code_version": tags.get("code.version", ""),
        "device": tags.get("device", ""), "cpu": tags.get(tracking.CPU_TAG, ""), "tables": _tables(tags),
        "restored_from": tags.get("mrbench.restored_from", ""), "measured_at": tags.get("mrbench.measured_at", ""),
        "axis": tags.get("axis", ""), "axis_value": tags.get("axis_value", ""),
        "labeled_pct": _float(params.get("labeled_pct")),
        "unlabeled_per_class": _float(params.get("unlabeled_per_class")),  # 'None' -> NaN
        "ft_seconds": _float(params.get("ft_seconds")), "mic_seconds": _float(params.get("mic_seconds")),
        "seed": _float(params.get("seed")), "epochs": _float(params.get("model.epochs")),
        "precision": params.get("model.precision", ""),  # "" for models without one
        "objects_per_material": _float(params.get("data.objects_per_material")),
        "touches_per_object": _float(params.get("data.touches_per_object")),
        "cap_unlabeled_pool": params.get("profile.cap_unlabeled_pool", "False") == "True",
        "n_folds": _float(metrics.get("n_folds", params.get("n_folds"))),
        "fold_jobs": params.get("fold_jobs", ""),  # "auto", a count, or "" in stores older than the setting
        "accuracy_mean": _float(metrics.get("accuracy_mean")),
        "accuracy_std": _float(metrics.get("accuracy_std")),
        "wall_time": _float(metrics.get("wall_time")), "fit_time_mean": _float(metrics.get("fit_time_mean")),
    }


def grid_runs(store: Store) -> pd.DataFrame:
    """Every grid-point parent run of the experiment (any status), newest first."""
    rows, token = [], None
    while True:
        page = store.client.search_runs(
            [store.experiment_id], filter_string=f"tags.`{tracking.RUN_KIND_TAG}` = '{GRID_POINT}'",
            run_view_type=ViewType.ACTIVE_ONLY, max_results=1000, page_token=token,
            order_by=["attributes.start_time DESC"])
        rows.extend(_row(r) for r in page)
        token = page.token
        if not token:
            break
    df = pd.DataFrame(rows)
    if df.empty:
        raise ReportError(f"the experiment {store.experiment_name!r} in {store.uri} holds no grid-point runs; "
                          f"{FILL_HINT}")
    return df.sort_values("start_time", ascending=False, kind="stable").reset_index(drop=True)


def choose_slice(runs: pd.DataFrame, profile: str | None, source: str | None) -> tuple[pd.DataFrame, list[str]]:
    """FINISHED runs of one (profile, data source): the report never mixes profiles or data.

    Unset choices default to the combination with the most finished runs; the notes say which
    was taken and what else the store holds.
    """
    notes = []
    done = runs[runs["status"] == "FINISHED"]
    skipped = runs["status"].value_counts().drop("FINISHED", errors="ignore")
    if len(skipped):
        notes.append("ignored runs that did not finish: " + ", ".join(f"{n} {s}" for s, n in skipped.items()))
    if done.empty:
        raise ReportError(f"no FINISHED grid-point run in the store ({len(runs)} run(s), none finished); {FILL_HINT}")
    combos = done.groupby(["profile", "source"]).size().sort_values(ascending=False, kind="stable")
    pick = combos
    if profile is not None:
        pick = pick[pick.index.get_level_values("profile") == profile]
    if source is not None:
        pick = pick[pick.index.get_level_values("source") == source]
    have = ", ".join(f"profile={p} source={s} ({n} runs)" for (p, s), n in combos.items())
    if pick.empty:
        raise ReportError(f"no FINISHED run with profile={profile or 'any'} source={source or 'any'}; "
                          f"the store has: {have}. Run that sweep, e.g. `make tables PROFILE={profile or 'quick'}`")
    (p, s) = pick.index[0]
    if len(combos) > 1:
        notes.append(f"the store holds {have}; this report uses profile={p} source={s} "
                     "(choose with --profile/--source)")
    return done[(done["profile"] == p) & (done["source"] == s)].copy(), notes


def fold_accuracies(store: Store, run_id: str) -> pd.Series:
    """Per-fold accuracy (fraction) indexed by fold number, from the `fold_accuracy` history."""
    hist = store.client.get_metric_history(run_id, "fold_accuracy")
    if not hist:
        return pd.Series(dtype=float, name="accuracy")
    df = pd.DataFrame([(m.step, m.timestamp, m.value) for m in hist], columns=["fold", "ts", "accuracy"])
    df = df.sort_values(["fold", "ts"]).drop_duplicates("fold", keep="last")
    return df.set_index("fold")["accuracy"]


def read_csv_artifact(store: Store, run_id: str, name: str, **read_kw) -> pd.DataFrame | None:
    """One CSV artifact of a run, or None when the run has none by that name."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            path = store.client.download_artifacts(run_id, name, tmp)
        except Exception:  # missing artifact: MLflow raises various errors depending on the store
            return None
        return pd.read_csv(Path(path), **read_kw)
