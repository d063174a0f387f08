"""Published folds of unfinished grid points, so one point of hours can finish over several sessions.

At the converged budget a single point (table 5's microphone windows: 3 folds of tens of
minutes each on a 2-core CPU) can outlast the machine it runs on. The store keeps the folds an
interrupted attempt completed (`mrbench.fold_resume`), but a fresh checkout starts with an
empty store. `export` therefore also writes, for every point of the profile that has completed
folds but no finished run, one file `<folder>/unfinished/<key>.json` holding those folds' runs
and their `fold.json` records; `restore` logs each such file into the store as a killed attempt
of that key, and the point's next run keeps its folds instead of fitting them again.

Nothing from such a file is trusted: it is plain JSON, checked field by field; an attempt is
logged only under the key the file names, and that key is used only by a grid point whose own
key (config, code, data, noise generator) is the same; each fold is then kept only if
`fold_resume` finds it names exactly that fold's test rows and its recorded accuracy is the one
its predictions give. A file for a key this code no longer makes is never read by anything.
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

from mrbench import fold_resume

SUBFOLDER = "unfinished"
FILE_FORMAT = 1
RESTORED_FOLDS_TAG = "mrbench.restored_folds"  # how many folds a restored attempt brought


def folder_of(published_folder: Path) -> Path:
    return Path(published_folder) / SUBFOLDER


# -- export ---------------------------------------------------------------------------------------
def _fold_files(client, parent) -> list[dict]:
    """The fold runs of one attempt that completed (they carry a readable fold.json), oldest first."""
    from mrbench import tracking
    from mrbench.mlflow_store import _read_fold_file
    from mrbench.published import _histories, _kept_tags

    kids = tracking.child_runs(parent.info.experiment_id, parent.info.run_id, oldest_first=True, mlflow_client=client)
    out = []
    for kid in kids:  # a killed attempt's folds are closed as killed too; the fold.json says it completed
        data = _read_fold_file(client, kid.info.run_id)
        if isinstance(data, dict) and isinstance(data.get("fold"), int):
            out.append({"run_name": kid.info.run_name, "tags": _kept_tags(kid.data.tags),
                        "metrics": _histories(client, kid), "fold_record": data})
    return out


def export(client, experiment_id: str, profile: str, source: str, out: Path, finished_keys: set[str],
           log=print) -> int:
    """Write, for each key of (profile, source) without a finished run, the completed folds of
    its attempts (the newest attempt's record of a fold wins); delete the files of keys that
    have finished since (`<out>/<key>.json` holds them now). Returns how many files were written."""
    from mlflow.entities import ViewType

    from mrbench import tracking
    from mrbench.published import _kept_tags, _write_json

    runs = client.search_runs([experiment_id], filter_string=(
        f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point' and attributes.status != 'FINISHED' and "
        f"tags.profile = '{profile}' and tags.`data.source` = '{source}'"),
        run_view_type=ViewType.ACTIVE_ONLY, max_results=50000, order_by=["attributes.start_time DESC"])
    attempts: dict[str, list] = {}
    for r in runs:
        key = r.data.tags.get(tracking.KEY_TAG)
        if key and key not in finished_keys:
            attempts.setdefault(key, []).append(r)
    written = 0
    for key, tries in attempts.items():
        folds: dict[int, dict] = {}
        for attempt in tries:  # newest first
            for f in _fold_files(client, attempt):
                folds.setdefault(f["fold_record"]["fold"], f)
        if not folds:
            continue
        path = folder_of(out) / f"{key}.json"
        try:
            if len(json.loads(path.read_text()).get("folds", [])) >= len(folds):
                continue  # already published with as many folds
        except (OSError, ValueError, AttributeError):
            pass
        newest = tries[0]
        _write_json(path, {"format": FILE_FORMAT, "key": key, "run_name": newest.info.run_name,
                           "tags": _kept_tags(newest.data.tags), "params": dict(newest.data.params),
                           "folds": [folds[i] for i in sorted(folds)]})
        written += 1
    gone = 0
    for path in sorted(folder_of(out).glob("*.json")) if folder_of(out).is_dir() else []:
        if path.stem in finished_keys or (Path(out) / path.name).exists():
            path.unlink()
            gone += 1
    if written or gone:
        log(f"published: completed folds of {written} unfinished grid point(s) written to {folder_of(out)}"
            + (f"; {gone} file(s) of points finished since removed" if gone else ""))
    return written


# -- reading a file (untrusted input) ---------------------------------------------------------------
def read(path: Path) -> dict:
    """One checked file: key, run_name, tags, params, folds; raises `PublishedError`."""
    from mrbench.published import PublishedError, _kept_tags, _metrics, _strings, grid_point_header, read_json

    def fail(problem: str) -> PublishedError:
        return PublishedError(f"{path}: {problem}. Delete the file (those folds are then fitted again) or "
                              "export it again from the store that ran them (python -m mrbench.published export)")

    obj = read_json(path, fail)
    key, name, tags, params = grid_point_header(obj, path, fail, FILE_FORMAT, "an unfinished grid point's folds")
    folds = obj.get("folds")
    if not isinstance(folds, list) or not folds:
        raise fail("folds must be a non-empty list")
    checked, seen = [], set()
    for i, f in enumerate(folds):
        rec = f.get("fold_record") if isinstance(f, dict) else None
        if not isinstance(f, dict) or not isinstance(f.get("run_name"), str) or not isinstance(rec, dict) \
                or not isinstance(rec.get("fold"), int) or isinstance(rec.get("fold"), bool) or rec["fold"] in seen:
            raise fail(f"folds[{i}] must have a run_name and a fold_record naming a fold not named before")
        seen.add(rec["fold"])
        fold_tags = _kept_tags(_strings(path, f.get("tags"), f"folds[{i}].tags"))
        metrics = _metrics(path, f.get("metrics"), f"folds[{i}].metrics")
        checked.append({"run_name": f["run_name"], "tags": fold_tags, "metrics": metrics, "fold_record": rec})
    return {"key": key, "run_name": name, "tags": _kept_tags(tags), "params": params, "folds": checked}


# -- restore ------------------------------------------------------------------------------------------
def _already_there(store, key: str, origin: str, n_folds: int) -> bool:
    from mrbench import tracking
    from mrbench.published import RESTORED_TAG

    for r in tracking.find_runs(store.experiment_id, key):
        if r.data.tags.get(RESTORED_TAG) == origin and r.data.tags.get(RESTORED_FOLDS_TAG) == str(n_folds):
            return True
    return False


def _log_attempt(store, entry: dict, origin: str) -> None:
    from mlflow.entities import Metric, Param

    from mrbench import tracking
    from mrbench.published import RESTORED_TAG, _log_histories

    c = tracking.client()
    tags = {**entry["tags"], RESTORED_TAG: origin, RESTORED_FOLDS_TAG: str(len(entry["folds"]))}
    parent = tracking.start_run(store.experiment_id, entry["run_name"], tags)
    try:
        params = [Param(k, v) for k, v in entry["params"].items()]
        for i in range(0, len(params), 100):
            c.log_batch(parent, params=params[i : i + 100])
        for f in entry["folds"]:
            child = tracking.start_run(store.experiment_id, f["run_name"], {**f["tags"], RESTORED_TAG: origin},
                                       parent_id=parent)
            _log_histories(c, child, f["metrics"], Metric)
            with tempfile.TemporaryDirectory() as tmp:
                (Path(tmp) / fold_resume.FILE).write_text(json.dumps(f["fold_record"]))
                c.log_artifact(child, str(Path(tmp) / fold_resume.FILE))
            tracking.end_run(child)
    finally:  # killed, as the attempt it stands for: its point's next run keeps these folds
        tracking.end_run(parent, "KILLED", f"completed folds restored from {origin}; the point is unfinished")


def restore(store, folder: Path) -> tuple[int, list[str]]:
    """Log each valid file of `<folder>/unfinished/` whose key has no finished run as a killed
    attempt holding its completed folds (once per file content). Returns (how many logged, the
    problems of the files refused)."""
    from mrbench.published import PublishedError

    sub = folder_of(folder)
    files = sorted(sub.glob("*.json")) if sub.is_dir() else []
    finished = store.finished_runs([p.stem for p in files])
    logged, invalid = 0, []
    for path in files:
        if path.stem in finished or (Path(folder) / path.name).exists():
            continue
        try:
            entry = read(path)
        except PublishedError as exc:
            invalid.append(str(exc))
            continue
        origin = f"{Path(folder).name}/{SUBFOLDER}/{path.name}"
        if _already_there(store, entry["key"], origin, len(entry["folds"])):
            continue
        _log_attempt(store, entry, origin)
        logged += 1
    return logged, invalid
