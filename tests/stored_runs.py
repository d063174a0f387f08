"""The grid-point and fold runs a test's MLflow store holds: the queries the tests that count them share."""
from __future__ import annotations

from mlflow.entities import ViewType
from mlflow.tracking import MlflowClient

from mrbench import tracking


def grid_points(uri: str, where: str = "", view: int = ViewType.ACTIVE_ONLY) -> list:
    """Grid-point runs in the store at `uri` (experiment "mrbench"), optionally narrowed by a
    further MLflow filter `where`; [] when the experiment was never made."""
    c = MlflowClient(uri)
    exp = c.get_experiment_by_name("mrbench")
    if exp is None:  # nothing was ever opened: the error came before the store
        return []
    query = f"tags.`{tracking.RUN_KIND_TAG}` = 'grid_point'" + (f" and {where}" if where else "")
    return c.search_runs([exp.experiment_id], query, run_view_type=view, max_results=5000)


def fold_runs(uri: str, parent_id: str) -> list:
    """The fold runs of one grid-point run, whatever their status."""
    c = MlflowClient(uri)
    exp = c.get_experiment_by_name("mrbench")
    return c.search_runs([exp.experiment_id], f"tags.`mlflow.parentRunId` = '{parent_id}'", run_view_type=ViewType.ALL)
