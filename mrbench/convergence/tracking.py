"""The study in MLflow: one parent run per output folder, one child run per finished unit
with its per-epoch `curve.test_accuracy`; `report` attaches the CSV and the figure."""
from __future__ import annotations

from pathlib import Path

from mrbench import tracking

EXPERIMENT = "mrbench-convergence"
STUDY_TAG = "mrbench.study"


class StudyRun:
    def __init__(self, out_dir: Path):
        self.exp_id = tracking.init_store(EXPERIMENT)
        self.folder = str(Path(out_dir).resolve())
        found = tracking.client().search_runs(
            [self.exp_id], filter_string=f"tags.`{STUDY_TAG}` = 'convergence' and tags.`study.folder` = '{self.folder}'",
            order_by=["attributes.start_time DESC"], max_results=1)
        if found:
            self.run_id = found[0].info.run_id
        else:
            self.run_id = tracking.start_run(self.exp_id, "convergence study",
                                             {STUDY_TAG: "convergence", "study.folder": self.folder})

    def log_unit(self, unit, cfg_container: dict, result: dict) -> None:
        run_id = tracking.start_run(self.exp_id, unit.name, {STUDY_TAG: "convergence-unit"}, parent_id=self.run_id)
        tracking.log_params(run_id, {"cell": unit.cell.name, "model": unit.model, "seed": str(unit.seed),
                                     "fold": str(unit.fold), **tracking.flatten(cfg_container)})
        tracking.log_metrics(run_id, {"test_accuracy_final": result["final"], "fit_seconds": result["seconds"]},
                             curves=result["history"])
        tracking.end_run(run_id)

    def attach(self, paths: list[Path], finished: bool) -> None:
        c = tracking.client()
        for p in paths:
            c.log_artifact(self.run_id, str(p))
        if finished:
            tracking.end_run(self.run_id)
