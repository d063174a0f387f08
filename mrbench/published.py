"""Published results: finished grid points exported from a store into the repository, and
restored into another store, so a profile's tables can be built up over many machines and days.

`make tables` at a converged budget takes a day on a 2-core CPU; no single session or laptop
lid holds that long. `export` writes each finished grid point of one (profile, data source) as
one JSON file (`docs/results/<profile>-<source>/<key>.json`: tags, params, metric histories,
its fold runs with their epoch curves, and the small artifacts the report reads); `make
tables` calls `restore` first, so a fresh checkout starts where the published results stop
and the sweeps run only what is missing.

A file is data, never code: plain JSON, checked field by field, artifacts only from a fixed
list of names. A point is restored only if this checkout's code gives it the same store key
(the key hashes the config, the model's code, the data fingerprint and the noise generator)
and the same data identity: results made by other code or other data are never passed off as
this code's, they are rerun. A restored run says so (tag `mrbench.restored_from`).
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import re
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import mrbench.telemetry_off  # noqa: F401  (before MLflow: its telemetry stays off)
from mrbench import published_folds

FORMAT = 1
ROOT = Path(__file__).resolve().parent.parent
PUBLISHED_DIR = ROOT / "docs" / "results"
RESTORED_TAG = "mrbench.restored_from"
MEASURED_TAG = "mrbench.measured_at"  # when the restored run was measured (its own start time)
ARTIFACTS = ("config.yaml", "folds.csv", "confusion.csv")  # what the report and a reader need
MAX_BYTES = 8 * 2**20
_KEY = re.compile(r"^[0-9a-f]{24}$")
_SKIP_TAGS = ("mlflow.", "mrbench.host", "mrbench.pid", "mrbench.heartbeat", "mrbench.claim_slot")


class PublishedError(ValueError):
    """A published file that cannot be restored; the message names the file and the fix."""


def folder_for(profile: str, source: str, root: Path = PUBLISHED_DIR, experiment: str = "mrbench") -> Path:
    """The tables' points sit in <profile>-<source>; another experiment's (a study kept out of
    the tables, e.g. the bf16 twins) in <experiment>-<profile>-<source>."""
    name = f"{profile}-{source}" if experiment == "mrbench" else f"{experiment}-{profile}-{source}"
    return Path(root) / name


def _kept_tags(tags: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in tags.items() if not k.startswith(_SKIP_TAGS)}


def _histories(client, run) -> dict[str, list[list[float]]]:
    out = {}
    for name in sorted(run.data.metrics):
        hist = sorted(client.get_metric_history(run.info.run_id, name), key=lambda m: (m.step, m.timestamp))
        out[name] = [[int(m.step), float(m.value)] for m in hist]
    return out


def _artifact_text(client, run_id: str, name: str) -> str | None:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            return Path(client.download_artifacts(run_id, name, tmp)).read_text()
        except Exception:  # noqa: BLE001 - a missing artifact: MLflow raises different errors per store
            return None


def _data_identity(config_text: str) -> str | None:
    from mrbench.fingerprints import data_identity

    return data_identity(_config(config_text))


def entry_of(client, run) -> dict:
    """One finished grid-point run (and its fold runs) as the JSON-ready dict `export` writes."""
    from mrbench import tracking

    children = tracking.child_runs(run.info.experiment_id, run.info.run_id, oldest_first=True, mlflow_client=client)
    artifacts = {n: t for n in ARTIFACTS if (t := _artifact_text(client, run.info.run_id, n)) is not None}
    if "config.yaml" not in artifacts:
        raise PublishedError(f"run {run.info.run_id} ({run.info.run_name}) has no config.yaml artifact: "
                             "it cannot be checked against this code, so it is not exported")
    return {
        "format": FORMAT, "key": run.data.tags["mrbench.key"], "run_name": run.info.run_name,
        "start_time": run.info.start_time, "end_time": run.info.end_time,
        "exported_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "data_identity": _data_identity(artifacts["config.yaml"]),
        "tags": _kept_tags(run.data.tags), "params": dict(run.data.params),
        "metrics": _histories(client, run), "artifacts": artifacts,
        "folds": [{"run_name": ch.info.run_name, "tags": _kept_tags(ch.data.tags),
                   "metrics": _histories(client, ch)} for ch in children if ch.info.status == "FINISHED"],
    }


def _write_json(path: Path, obj: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
        fh.write("\n")
    os.replace(tmp, path)


def _tables_tag(tags: dict) -> set[str]:
    return {t for t in str(tags.get("tables", "")).split(",") if t}


def _add_tables(path: Path, run) -> int:
    """Write the tables a published point fills since it was published (another table's sweep
    reused it: `add_table`) into its file; 1 if the file changed. Nothing else in it is touched."""
    try:
        obj = json.loads(path.read_text())
        have = _tables_tag(obj["tags"])
    except (ValueError, OSError, TypeError, KeyError):
        return 0  # an unreadable file is restore's to refuse, not this one's to repair
    new = _tables_tag(run.data.tags) - have
    if not new:
        return 0
    obj["tags"]["tables"] = ",".join(sorted(have | new))
    _write_json(path, obj)
    return 1


def export(profile: str, source: str, out: Path, experiment: str = "mrbench", log=print) -> int:
    """Write every finished grid point of (profile, source) in the store to `out`; returns how many.

    A point already in `out` under the same key is rewritten only if the store holds a newer run;
    a table that has reused it since is added to its `tables` tag.
    A point this checkout would not reuse (another key now, other data) is listed, not written:
    an old budget's or old code's run left in the store is never published as current."""
    from mlflow.entities import ViewType

    from mrbench import tracking

    client = tracking.client()
    exp = client.get_experiment_by_name(experiment)
    if exp is None:
        raise PublishedError(f"no experiment {experiment!r} in the store {tracking.tracking_uri()}: nothing to "
                             "export; fill it first (make tables)")
    runs = client.search_runs([exp.experiment_id], filter_string=(
        f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point' and attributes.status = 'FINISHED' and "
        f"tags.profile = '{profile}' and tags.`data.source` = '{source}'"),
        run_view_type=ViewType.ACTIVE_ONLY, max_results=50000, order_by=["attributes.start_time DESC"])
    finished = {r.data.tags[tracking.KEY_TAG] for r in runs}
    newest: dict[str, object] = {}
    n, stale, restored = 0, [], set()
    for r in runs:
        if RESTORED_TAG in r.data.tags and (out / f"{r.data.tags[tracking.KEY_TAG]}.json").exists():
            restored.add(r.data.tags[tracking.KEY_TAG])
            n += _add_tables(out / f"{r.data.tags[tracking.KEY_TAG]}.json", r)  # the file is its record
            continue
        newest.setdefault(r.data.tags[tracking.KEY_TAG], r)
    for key, run in newest.items():
        path = out / f"{key}.json"
        if path.exists():
            try:
                if int(json.loads(path.read_text()).get("start_time", 0)) >= run.info.start_time:
                    n += _add_tables(path, run)
                    continue
            except (ValueError, OSError, TypeError):
                pass  # unreadable: rewrite it from the store
        obj = entry_of(client, run)
        try:
            why = stale_reason(entry_from(obj, path))
        except PublishedError as exc:  # e.g. a NaN metric: restore would refuse the file
            why = f"restore would refuse its file: {exc}"
        if why:  # publishing it would only add a file that is always rerun
            stale.append(f"{run.info.run_name or key}: {why}")
            continue
        _write_json(path, obj)
        n += 1
    log(f"published: {n} grid point(s) written to {out} ({len(finished)} finished in the store "
        f"for profile={profile} source={source}, {len(restored - newest.keys())} of them restored from this "
        "folder and not run again)")
    published_folds.export(client, exp.experiment_id, profile, source, out, finished, log=log)
    if stale:
        log(f"  {len(stale)} not written: made by other code, config or data than this checkout's, or "
            "not restorable (`make tables` reruns them; publish after that)")
        for line in stale:
            log(f"    {line}")
    return n


# -- reading a published file (untrusted input) -------------------------------------------------
def _fail(path: Path, problem: str) -> PublishedError:
    return PublishedError(f"{path}: {problem}. Delete the file (its grid point is then rerun) or export it again "
                          "from a store that holds the run (python -m mrbench.published export --profile PROFILE)")


def _strings(path: Path, obj, what: str) -> dict[str, str]:
    if not isinstance(obj, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in obj.items()):
        raise _fail(path, f"{what} must map strings to strings")
    return obj


def _metrics(path: Path, obj, what: str) -> dict[str, list[tuple[int, float]]]:
    if not isinstance(obj, dict):
        raise _fail(path, f"{what} must be an object of metric histories")
    out = {}
    for name, hist in obj.items():
        ok = isinstance(name, str) and isinstance(hist, list) and all(
            isinstance(p, list) and len(p) == 2 and isinstance(p[0], int) and not isinstance(p[0], bool)
            and isinstance(p[1], (int, float)) and not isinstance(p[1], bool) and math.isfinite(p[1]) for p in hist)
        if not ok:
            raise _fail(path, f"{what}[{name!r}] must be a list of [step (integer), value (finite number)]")
        out[name] = [(int(s), float(v)) for s, v in hist]
    return out


def _config(text: str):
    """The run's resolved config from its config.yaml: plain YAML data only (no tags, no
    objects, no interpolations, which could read the environment when resolved)."""
    import yaml
    from omegaconf import OmegaConf

    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"config.yaml is not YAML ({str(exc)[:120]})") from None
    if not isinstance(data, dict) or "${" in json.dumps(data, default=str):
        raise ValueError("config.yaml must be a resolved mapping (no ${...} interpolations)")
    return OmegaConf.create(data)


@dataclass
class Entry:
    path: Path
    key: str
    run_name: str
    tags: dict
    params: dict
    metrics: dict
    artifacts: dict
    folds: list
    data_identity: str | None
    start_time: int
    cfg: object = field(repr=False, default=None)


def read_json(path: Path, fail) -> object:
    """A published file's JSON, at most `MAX_BYTES`; `fail(problem)` makes the error raised."""
    try:
        if path.stat().st_size > MAX_BYTES:
            raise fail(f"larger than {MAX_BYTES // 2**20} MiB")
        return json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise fail(f"not a readable JSON file ({type(exc).__name__}: {str(exc)[:120]})") from None


def grid_point_header(obj, path: Path, fail, fmt: int, what: str) -> tuple[str, str, dict, dict]:
    """(key, run_name, tags, params) of a file describing one grid point's run, checked: its
    format, a key equal to the file name, string tags and params that name the key and run kind."""
    if not isinstance(obj, dict) or obj.get("format") != fmt:
        raise fail(f"not {what} of format {fmt}")
    key, name = obj.get("key"), obj.get("run_name")
    if not isinstance(key, str) or not _KEY.match(key) or path.stem != key:
        raise fail("its key must be 24 hex digits and equal the file name")
    if not isinstance(name, str):
        raise fail("run_name must be a string")
    tags, params = _strings(path, obj.get("tags"), "tags"), _strings(path, obj.get("params"), "params")
    if tags.get("mrbench.key") != key or tags.get("mrbench.run_kind") != "grid_point":
        raise fail("its tags must name this key and run kind grid_point")
    return key, name, tags, params


def read_entry(path: Path) -> Entry:
    """Parse and check one published file; raises `PublishedError` naming the problem."""
    path = Path(path)
    return entry_from(read_json(path, lambda problem: _fail(path, problem)), path)


def entry_from(obj, path: Path) -> Entry:
    """Check one parsed entry (a file's JSON, or what `export` is about to write to `path`)."""
    path = Path(path)
    key, name, tags, params = grid_point_header(obj, path, lambda problem: _fail(path, problem), FORMAT,
                                                "a published grid point")
    metrics = _metrics(path, obj.get("metrics"), "metrics")
    arts = obj.get("artifacts")
    if not isinstance(arts, dict) or set(arts) - set(ARTIFACTS) or "config.yaml" not in arts \
            or not all(isinstance(v, str) for v in arts.values()):
        raise _fail(path, f"artifacts must be texts named among {', '.join(ARTIFACTS)}, config.yaml included")
    folds = obj.get("folds")
    if not isinstance(folds, list):
        raise _fail(path, "folds must be a list")
    checked = []
    for i, f in enumerate(folds):
        if not isinstance(f, dict) or not isinstance(f.get("run_name"), str):
            raise _fail(path, f"folds[{i}] must have a run_name")
        checked.append({"run_name": f["run_name"],
                        "tags": _kept_tags(_strings(path, f.get("tags"), f"folds[{i}].tags")),
                        "metrics": _metrics(path, f.get("metrics"), f"folds[{i}].metrics")})
    ident = obj.get("data_identity")
    if ident is not None and not isinstance(ident, str):
        raise _fail(path, "data_identity must be a string or null")
    start = obj.get("start_time")
    if not isinstance(start, int) or isinstance(start, bool):
        raise _fail(path, "start_time must be an integer (milliseconds since 1970)")
    try:
        cfg = _config(arts["config.yaml"])
    except ValueError as exc:
        raise _fail(path, str(exc)) from None
    # MLflow's own tags (a parent run id, a user) and the live-process tags are never taken from a file
    return Entry(path, key, name, _kept_tags(tags), params, metrics, arts, checked, ident, start, cfg)


def stale_reason(entry: Entry) -> str | None:
    """Why this checkout must not reuse the entry (None: it may): another key or other data."""
    from mrbench.fingerprints import data_identity
    from mrbench.runner import run_key

    try:
        now = run_key(entry.cfg, entry.tags.get("model", ""), entry.tags.get("data.fingerprint") or None)
        ident = data_identity(entry.cfg)
    except Exception as exc:  # noqa: BLE001 - a config this code cannot read is stale by definition
        return f"this code cannot read its config ({type(exc).__name__}: {str(exc)[:120]})"
    if now != entry.key:
        return "this code gives it another key (code, config or noise generator changed since it was measured)"
    if entry.data_identity is not None and ident != entry.data_identity:
        return "its data are not the data here (simulator version or data files differ)"
    return None


def precisions(folder: Path, model: str) -> dict[str, int]:
    """How many of `folder`'s readable points of `model` trained in each precision (their
    `model.precision`): `make tables` trains the points still missing in the published one, so
    they join the published points instead of retraining them (`make_tables.gan_precision`)."""
    counts: dict[str, int] = {}
    for path in sorted(Path(folder).glob("*.json")) if Path(folder).is_dir() else []:
        try:
            entry = read_entry(path)
        except PublishedError:
            continue  # restore lists it; it is rerun either way
        if entry.params.get("model") == model and entry.params.get("model.precision"):
            counts[entry.params["model.precision"]] = counts.get(entry.params["model.precision"], 0) + 1
    return counts


# -- restoring -----------------------------------------------------------------------------------
@dataclass
class RestoreSummary:
    restored: int = 0
    present: int = 0
    stale: list[str] = field(default_factory=list)
    invalid: list[str] = field(default_factory=list)
    tables_added: int = 0  # present points told a table their published file names
    unfinished: int = 0  # unfinished points whose completed folds were logged (`published_folds`)

    def line(self, folder: Path) -> str:
        parts = [f"{self.restored} restored", f"{self.present} already in the store"]
        if self.tables_added:
            parts.append(f"{self.tables_added} of those given a table their file names")
        if self.unfinished:
            parts.append(f"completed folds of {self.unfinished} unfinished point(s) (kept by their next run)")
        if self.stale:
            parts.append(f"{len(self.stale)} made by other code or data (rerun)")
        if self.invalid:
            parts.append(f"{len(self.invalid)} unreadable (rerun; listed below)")
        return f"published results {folder}: " + ", ".join(parts)


def _log_entry(store, entry: Entry, origin: str, curves: bool = True, folds: bool = True) -> None:
    from mlflow.entities import Metric

    from mrbench import tracking
    from mrbench.results_store import Claim

    measured = entry.tags.get(MEASURED_TAG) or _dt.datetime.fromtimestamp(
        entry.start_time / 1000, _dt.timezone.utc).isoformat(timespec="seconds")
    tags = {**entry.tags, RESTORED_TAG: origin, MEASURED_TAG: measured}
    found = store.claim(entry.key, entry.run_name, tags, entry.params)
    if not isinstance(found, Claim):
        raise FileExistsError(entry.key)  # finished or busy meanwhile: nothing to do
    c = tracking.client()
    try:
        for f in entry.folds if folds else ():
            child = tracking.start_run(store.experiment_id, f["run_name"], {**f["tags"], RESTORED_TAG: origin},
                                       parent_id=found.run_id)
            metrics = f["metrics"] if curves else {k: v for k, v in f["metrics"].items()
                                                   if not k.startswith(tracking.CURVE_PREFIX)}
            _log_histories(c, child, metrics, Metric)
            tracking.end_run(child)
        _log_histories(c, found.run_id, entry.metrics, Metric)
        with tempfile.TemporaryDirectory() as tmp:
            for name, text in entry.artifacts.items():
                (Path(tmp) / name).write_text(text)
                c.log_artifact(found.run_id, str(Path(tmp) / name))
        tracking.end_run(found.run_id)
    except BaseException:
        store.fail(found, f"restoring {origin} did not complete; rerun make tables")
        raise


def _log_histories(client, run_id: str, metrics: dict, metric_cls) -> None:
    import time

    now = int(time.time() * 1000)
    ms = [metric_cls(name, v, now + i, step) for name, hist in metrics.items() for i, (step, v) in enumerate(hist)]
    for i in range(0, len(ms), 1000):
        client.log_batch(run_id, metrics=ms[i : i + 1000])


def _merge_tables(store, run, path: Path) -> int:
    """A point already in the store learns the tables its published file names (table 5's 4 s cell
    reuses table 1's point: a store that measured it for table 1 alone would leave table 5's cell
    empty); 1 if its tag changed. A file that names nothing new is left unchecked (nothing is taken
    from it; `make tables` restores on every start); one that does is believed only if valid."""
    try:
        new = _tables_tag(json.loads(path.read_text())["tags"]) - _tables_tag(run.data.tags)
    except (ValueError, OSError, TypeError, KeyError):
        return 0
    if not new:
        return 0
    try:
        read_entry(path)  # its key equals its name, the run's key: the file is this run's record
    except PublishedError:
        return 0
    for table in sorted(new):
        store.add_table(run.info.run_id, int(table))
    return 1


def restore(store, folder: Path, log=print, curves: bool = True, folds: bool = True) -> RestoreSummary:
    """Log every valid, current entry of `folder` not yet finished in `store` as a finished run.
    For a throw-away store that only the report reads: `curves=False` leaves out the fold runs'
    per-epoch curves (`curve.*`, over half the restore's time), `folds=False` the fold runs
    themselves (the report reads a point's `fold_accuracy` history and files, never its fold runs)."""
    folder = Path(folder)
    summary = RestoreSummary()
    files = sorted(folder.glob("*.json")) if folder.is_dir() else []
    finished = store.finished_runs([p.stem for p in files])
    for path in files:
        if path.stem in finished:
            summary.present += 1
            summary.tables_added += _merge_tables(store, finished[path.stem], path)
            continue
        try:
            entry = read_entry(path)
        except PublishedError as exc:
            summary.invalid.append(str(exc))
            continue
        why = stale_reason(entry)
        if why:
            summary.stale.append(f"{path.name} ({entry.run_name}): {why}")
            continue
        try:
            _log_entry(store, entry, f"{folder.name}/{path.name}", curves, folds)
        except FileExistsError:
            summary.present += 1
            continue
        summary.restored += 1
    if folds:  # a throw-away store for the report has no use for unfinished points' folds
        summary.unfinished, refused = published_folds.restore(store, folder)
        summary.invalid += refused
    if not (files or summary.unfinished or summary.invalid):
        return summary  # nothing published here
    log(summary.line(folder))
    for line in summary.invalid:
        log(f"  {line}")
    return summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrbench.published", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name, text in (("export", "write the store's finished grid points of a profile to docs/results/"),
                       ("restore", "log a published folder's grid points into the store (make tables does this)")):
        p = sub.add_parser(name, help=text)
        p.add_argument("--profile", default="quick", choices=["paper", "quick", "smoke"])
        p.add_argument("--source", default="simulated", choices=["simulated", "mreo"])
        p.add_argument("--experiment", default="mrbench",
                       help="the store's experiment: mrbench (the tables'), or a study's own, e.g. precision_check")
        p.add_argument("--folder", type=Path, default=None,
                       help="default: docs/results/<profile>-<source>, or <experiment>-<profile>-<source>")
    args = ap.parse_args(argv)
    folder = args.folder or folder_for(args.profile, args.source, experiment=args.experiment)
    try:
        if args.cmd == "export":
            export(args.profile, args.source, folder, experiment=args.experiment)
            return 0
        from mrbench.config import register
        from mrbench.mlflow_store import MlflowStore

        register()
        store = MlflowStore(experiment_name=args.experiment)
        store.check()
        s = restore(store, folder)
        if not (s.restored or s.present or s.stale or s.invalid):
            print(f"published results: nothing in {folder}")
        for line in s.stale:
            print(f"  stale: {line}")
        return 0
    except (PublishedError, RuntimeError) as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    from mrbench.quick_exit import skip_exit_collections

    skip_exit_collections()
    raise SystemExit(main())
