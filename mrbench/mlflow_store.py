"""`ResultsStore` on MLflow: one parent run per grid point, one child run per fold.

The claim. MLflow has no compare-and-swap on runs, but one write it refuses is atomic on
every backend: a run's params are immutable, and the database's primary key on
(run, param key) makes two concurrent `log_param` calls with different values end with one
accepted and one refused. So each experiment has a *claims ledger*, one run in the
companion experiment `<name>-claims`, and claiming grid point `key` means writing param
`<key>.<n>` = my run id there, where n counts earlier attempts whose runs ended without a
result (failed, killed, process dead). Exactly one starter wins each slot; the others read
the winner and yield (finished: skip; alive: not started twice; dead: try slot n + 1).
The ledger itself is created by whoever wins `create_experiment` (names are unique too).
"""
from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path
from urllib.parse import urlparse

import mrbench.telemetry_off  # noqa: F401  (before MLflow: its telemetry stays off)
from mlflow.entities import ViewType
from mlflow.exceptions import MlflowException

from mrbench import fold_resume, tracking
from mrbench.results_store import Busy, Claim, Finished, StoreError

LEDGER_TAG = "mrbench.claims_ledger_run"
KEPT_FROM_TAG = "mrbench.kept_from"  # on a fold run: the earlier attempt whose result it keeps
CLAIMED_TAG = "mrbench.claim_slot"
YIELDED = "yielded: another process owns this grid point"
UNFINISHED = ("KILLED", "FAILED")  # an attempt that ended without a result: its completed folds can be kept


def _defaults_for_http() -> None:
    """MLflow retries an unreachable server for minutes by default; fail in seconds instead
    (users may still override these variables)."""
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "3")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR", "1")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_TIMEOUT", "20")


def _explain(uri: str, exc: BaseException) -> StoreError:
    """A store failure as one message naming the store and the fix."""
    text = f"{type(exc).__name__}: {exc}"
    low = text.lower()
    if uri.startswith("sqlite:///"):
        db = Path(uri[len("sqlite:///"):])
        if "not a database" in low or "malformed" in low or "no such table" in low:
            return StoreError(
                f"the results store {uri} is not a readable MLflow database ({text.splitlines()[0][:200]}). "
                f"Move it aside and start a new one: mv {db} {db}.broken (its results cannot be read), "
                "or point MLFLOW_TRACKING_URI at a working store.")
        if isinstance(exc, OSError) or any(w in low for w in ("readonly", "read-only", "unable to open", "permission")):
            return StoreError(
                f"the results store {uri} cannot be written ({text.splitlines()[0][:200]}). Make {db.parent} "
                "writable for this user (chmod/chown), or set MLFLOW_TRACKING_URI=sqlite:////a/writable/folder/mlflow.db.")
    if "401" in text or "403" in text or "unauthorized" in low or "permission_denied" in low:
        return StoreError(
            f"the tracking server {uri} refused these credentials ({text.splitlines()[0][:200]}). Set "
            "MLFLOW_TRACKING_USERNAME and MLFLOW_TRACKING_PASSWORD to an account of that server.")
    return StoreError(f"the results store {uri} failed: {text.splitlines()[0][:300]}. Check the store, "
                      "or unset MLFLOW_TRACKING_URI to use the project's own SQLite store.")


def _read_fold_file(c, run_id: str):
    """A fold run's fold.json, parsed as JSON (never unpickled), or None."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            path = Path(c.download_artifacts(run_id, fold_resume.FILE, tmp))
            if path.stat().st_size > fold_resume.MAX_BYTES:
                return None
            return json.loads(path.read_text())
        except Exception:  # missing (an older run, a fold evaluator), unreadable or not JSON: fit it again
            return None


def check_server(uri: str, timeout: float = 5.0) -> None:
    """A tracking server must answer its health check within seconds."""
    import requests

    try:
        r = requests.get(uri.rstrip("/") + "/health", timeout=timeout)
    except requests.RequestException as exc:
        raise StoreError(
            f"the tracking server {uri} does not answer ({type(exc).__name__}). Start it "
            f"(make server PORT={urlparse(uri).port or 5000}), fix MLFLOW_TRACKING_URI, or unset it to use "
            "the project's own SQLite store.") from None
    if r.status_code >= 500:
        raise StoreError(f"the tracking server {uri} answers its health check with HTTP {r.status_code}; "
                         "look at the server's log, or unset MLFLOW_TRACKING_URI to use the project's own store.")


class MlflowStore:
    """The MLflow results store of one experiment (embedded SQLite or a server)."""

    def __init__(self, experiment_name: str = "mrbench", stale_hours: float = 12.0):
        self.experiment_name = experiment_name
        self.stale_hours = float(stale_hours)
        self.uri = tracking.tracking_uri()
        self._exp_id: str | None = None
        self._ledger: str | None = None

    # -- set-up ------------------------------------------------------------------------
    def check(self) -> None:
        if self.uri.startswith(("http://", "https://")):
            _defaults_for_http()
            check_server(self.uri)
        try:
            self.experiment_id
        except StoreError:
            raise
        except Exception as exc:  # sqlalchemy, mlflow, OS errors: the store, not the grid point
            raise _explain(self.uri, exc) from None

    @property
    def experiment_id(self) -> str:
        if self._exp_id is None:
            self._exp_id = tracking.experiment_id(self.experiment_name)
        return self._exp_id

    @property
    def ledger_run(self) -> str:
        """The claims ledger's run id (created once per experiment, by exactly one process)."""
        if self._ledger is None:
            self._ledger = self._find_or_create_ledger()
        return self._ledger

    def _find_or_create_ledger(self) -> str:
        c = tracking.client()
        name = f"{self.experiment_name}-claims"
        try:
            exp_id = c.create_experiment(name, artifact_location=tracking.artifact_location(name),
                                         tags={"mrbench.note": "internal: which process owns each grid point"})
        except MlflowException:
            exp_id = None
        if exp_id is not None:
            run = c.create_run(exp_id, run_name="claims ledger", tags={tracking.RUN_KIND_TAG: "claims"})
            c.set_experiment_tag(exp_id, LEDGER_TAG, run.info.run_id)
            return run.info.run_id
        deadline = time.time() + 30
        while time.time() < deadline:
            exp = c.get_experiment_by_name(name)
            if exp is not None and exp.lifecycle_stage != "active":
                raise StoreError(f"the experiment {name!r} in {self.uri} (mrbench's claims ledger) was deleted; "
                                 f"restore it: mlflow experiments restore --experiment-id {exp.experiment_id}")
            if exp is not None and LEDGER_TAG in exp.tags:
                return exp.tags[LEDGER_TAG]
            time.sleep(0.2)
        raise StoreError(f"the claims ledger of {self.uri} was never completed (a process died while "
                         f"creating it): delete experiment {name!r} permanently (mlflow gc) and rerun.")

    # -- reading -----------------------------------------------------------------------
    def _finished(self, run) -> Finished:
        hist = tracking.client().get_metric_history(run.info.run_id, "fold_accuracy")
        return Finished(run.info.run_id, run.info.run_name, [m.value for m in sorted(hist, key=lambda m: m.step)])

    @staticmethod
    def _where(run) -> str:
        return f"{run.data.tags.get(tracking.HOST_TAG)} pid {run.data.tags.get(tracking.PID_TAG)}"

    def stale_seconds(self) -> float:
        return self.stale_hours * 3600

    def lookup(self, key: str) -> Finished | Busy | None:
        runs = tracking.find_runs(self.experiment_id, key)
        for r in runs:
            if r.info.status == "FINISHED":
                return self._finished(r)
        for r in runs:
            if r.info.status == "RUNNING":
                if tracking.is_orphaned(r, self.stale_seconds()):
                    tracking.mark_killed(r, "its process died before it finished (killed); rerun")
                else:
                    return Busy(r.info.run_id, self._where(r))
        return None

    def finished_runs(self, keys: list[str]) -> dict:
        """{key: its finished run} for those of `keys` that have one (one query)."""
        wanted = set(keys)
        if not wanted:
            return {}
        runs = tracking.client().search_runs(
            [self.experiment_id], filter_string=f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point' "
            "and attributes.status = 'FINISHED'", run_view_type=ViewType.ACTIVE_ONLY, max_results=50000)
        return {r.data.tags[tracking.KEY_TAG]: r for r in runs if r.data.tags.get(tracking.KEY_TAG) in wanted}

    def finished_fold_times(self, tags: dict[str, str], max_runs: int = 200) -> list:
        """`time_estimate.FinishedRun`s (seconds per fold, feature width, labels) of finished runs
        with these tag values, for a first estimate of a grid point's time."""
        from mrbench.time_estimate import from_run

        where = " and ".join(f"tags.`{k}` = '{v}'" for k, v in tags.items())
        runs = tracking.client().search_runs(
            [self.experiment_id], filter_string=f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point' and "
            f"attributes.status = 'FINISHED' and {where}", run_view_type=ViewType.ACTIVE_ONLY, max_results=max_runs)
        found = (from_run(r.data.metrics, r.data.params, r.data.tags.get(tracking.CPU_TAG, "")) for r in runs)
        return [f for f in found if f is not None]  # runs from before these params give none

    # -- the claim ---------------------------------------------------------------------
    def claim(self, key, name, tags, params, force=False):
        c = tracking.client()
        if not force:
            found = self.lookup(key)
            if found is not None:
                return found
        mine = tracking.start_run(self.experiment_id, name, tags)
        n = 0
        while True:
            slot = f"{key}.{n}"
            holder = c.get_run(self.ledger_run).data.params.get(slot)
            if holder is None:
                try:
                    c.log_param(self.ledger_run, slot, mine)
                    holder = mine
                except MlflowException:
                    # refused: somebody else took the slot just now (read who), or a real error
                    if c.get_run(self.ledger_run).data.params.get(slot) is None:
                        raise
                    continue
            if holder == mine:
                tracking.log_params(mine, params, tags={CLAIMED_TAG: slot})
                return Claim(mine, key, name)
            outcome = self._judge(holder, force)
            if outcome is None:
                n += 1
                continue
            c.set_tag(mine, tracking.ERROR_TAG, YIELDED)
            c.delete_run(mine)
            return outcome

    def _judge(self, holder: str, force: bool) -> Finished | Busy | None:
        """What a slot's holder means for a newcomer: Finished/Busy to yield to, None if the
        holder's attempt is over without a result (or force asks for a new one)."""
        c = tracking.client()
        try:
            run = c.get_run(holder)
        except MlflowException:
            return None  # its run was deleted by hand: that attempt is void
        status = run.info.status
        if run.info.lifecycle_stage != "active":
            return None
        if status == "FINISHED":
            return None if force else self._finished(run)
        if status == "RUNNING":
            if tracking.is_orphaned(run, self.stale_seconds()):
                tracking.mark_killed(run, "its process died before it finished (killed); rerun")
                return None
            return Busy(run.info.run_id, self._where(run))
        return None  # FAILED, KILLED, SCHEDULED

    # -- recording ---------------------------------------------------------------------
    def record_fold(self, claim: Claim, fold: dict, history: list[dict], detail: dict | None = None,
                    kept_from: str | None = None) -> None:
        of = f"/{fold['n_folds']}" if fold.get("n_folds") else ""  # "fold 1/2", as the terminal counts
        tags = {tracking.RUN_KIND_TAG: "fold", "fold": str(fold["fold"]), "test_group": fold.get("test_group", ""),
                "model": fold.get("model", "")}
        if kept_from:
            tags[KEPT_FROM_TAG] = kept_from
        child = tracking.start_run(self.experiment_id, f"{claim.name} fold {fold['fold_number']}{of}", tags,
                                   parent_id=claim.run_id)
        values = {k: fold[k] for k in ("accuracy", "fit_time", "predict_time", "n_train", "n_labeled", "n_test")
                  if fold.get(k) is not None}
        tracking.log_metrics(child, values, curves=history)
        if detail is not None:  # what a rerun needs to keep this fold if the point never finishes
            tracking.client().log_dict(child, detail, fold_resume.FILE)
        tracking.end_run(child)
        tracking.log_metrics(claim.run_id, {"fold_accuracy": fold["accuracy"]}, step=int(fold["fold"]),
                             tags={tracking.HEARTBEAT_TAG: str(int(time.time()))})

    def earlier_folds(self, key: str, max_attempts: int = 10) -> list[tuple[str, object]]:
        """(grid-point run id, parsed fold.json) for every fold that earlier attempts at `key`
        completed without the point finishing (killed or failed), newest attempt first. A file
        that is missing, too large or not JSON is left out (`fold_resume` checks the rest)."""
        c = tracking.client()
        attempts = [r for r in tracking.find_runs(self.experiment_id, key) if r.info.status in UNFINISHED][:max_attempts]
        found = []
        for parent in attempts:
            for kid in tracking.child_runs(self.experiment_id, parent.info.run_id):
                data = _read_fold_file(c, kid.info.run_id)
                if data is not None:
                    found.append((parent.info.run_id, data))
        return found

    def completed_folds(self, keys: list[str], max_attempts: int = 10) -> dict[str, list]:
        """{key: its `time_estimate.CompletedFold`s} for those of `keys` whose earlier, unfinished
        (killed or failed) attempts completed folds: seconds and CPU per fold, one per fold, the
        newest attempt's, for a resumed point's time estimate. One query for the attempts, one
        per attempt found; fold runs' metrics only (no file is read)."""
        from mrbench.time_estimate import CompletedFold

        c, wanted = tracking.client(), {k for k in keys if k}
        attempts: dict[str, list] = {}
        if wanted:
            for r in c.search_runs([self.experiment_id], f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point' and "
                                   "attributes.status != 'FINISHED'", run_view_type=ViewType.ACTIVE_ONLY,
                                   max_results=50000, order_by=["attributes.start_time DESC"]):
                key = r.data.tags.get(tracking.KEY_TAG)
                if key in wanted and r.info.status in UNFINISHED:
                    attempts.setdefault(key, []).append(r)
        out: dict[str, list] = {}
        for key, tries in attempts.items():
            found: dict[int, CompletedFold] = {}
            for parent in tries[:max_attempts]:  # newest first
                cpu = parent.data.tags.get(tracking.CPU_TAG, "")
                for kid in tracking.child_runs(self.experiment_id, parent.info.run_id):
                    m, fold = kid.data.metrics, kid.data.tags.get("fold", "")
                    if fold.isdigit() and "fit_time" in m and int(fold) not in found:
                        found[int(fold)] = CompletedFold(int(fold), m["fit_time"] + m.get("predict_time", 0.0), cpu)
            if found:
                out[key] = sorted(found.values(), key=lambda d: d.fold)
        return out

    def finish(self, claim: Claim, metrics: dict[str, float], artifacts: list[Path]) -> None:
        tracking.log_metrics(claim.run_id, metrics)
        c = tracking.client()
        for path in artifacts:
            c.log_artifact(claim.run_id, str(path))
        tracking.end_run(claim.run_id)

    def _close(self, claim: Claim, status: str, reason: str) -> None:
        c = tracking.client()
        for child in tracking.child_runs(self.experiment_id, claim.run_id):
            c.set_terminated(child.info.run_id, status=status)
        tracking.end_run(claim.run_id, status, reason)

    def fail(self, claim: Claim, reason: str) -> None:
        self._close(claim, "FAILED", reason)

    def kill(self, claim: Claim, reason: str) -> None:
        self._close(claim, "KILLED", reason)

    def add_table(self, run_id: str, table: int) -> None:
        c = tracking.client()
        run = c.get_run(run_id)
        tables = set(filter(None, run.data.tags.get("tables", "").split(",")))
        if str(table) not in tables:
            tables.add(str(table))
            c.set_tag(run_id, "tables", ",".join(sorted(tables)))
