"""`python -m mrbench.report`: compile the paper's tables and figures from the MLflow store alone.

Runs nothing; reads whatever store MLFLOW_TRACKING_URI names (else ./mlruns/mlflow.db).
"""
from __future__ import annotations

import argparse
import logging
import sys

from mrbench import tracking


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrbench.report", description=__doc__.splitlines()[0])
    ap.add_argument("--experiment", default="mrbench", help="MLflow experiment to read (default: mrbench)")
    ap.add_argument("--out", default="reports", help="output folder (default: reports)")
    ap.add_argument("--profile", default=None, help="paper | quick | smoke (default: the one with most runs)")
    ap.add_argument("--source", default=None, help="simulated | mreo (default: the one with most runs)")
    ap.add_argument("--no-mlflow", action="store_true", help="do not log the report as an MLflow run")
    ap.add_argument("--no-figures", action="store_true", help="tables only (faster)")
    ap.add_argument("--ui-url", default=None, help="MLflow UI address for run links in index.html, e.g. the one "
                    "`make ui` prints (default: $MRBENCH_UI_URL; none: no links)")
    args = ap.parse_args(argv)
    for noisy in ("mlflow", "alembic", "urllib3"):
        logging.getLogger(noisy).setLevel(logging.WARNING)

    from mrbench.report.build import compile_report
    from mrbench.report.collect import ReportError

    try:
        paths = compile_report(args.experiment, args.out, args.profile, args.source,
                               log_to_mlflow=not args.no_mlflow, make_figures=not args.no_figures,
                               ui_url=args.ui_url)
    except ReportError as exc:
        print(f"mrbench.report: {exc}", file=sys.stderr)
        return 2
    for note in paths.notes:
        print(f"note: {note}")
    for p in paths.files():
        print(f"wrote {p}")
    print(f"open {paths.index.resolve().as_uri()} to see the tables, verdicts and figures together")
    if paths.run_id:
        print(f"logged as MLflow run {paths.run_id} in {tracking.tracking_uri()}")
    return 0


if __name__ == "__main__":
    from mrbench.quick_exit import skip_exit_collections

    skip_exit_collections()
    sys.exit(main())
