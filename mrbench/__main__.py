"""`python -m mrbench [overrides]`: one grid point; `python -m mrbench -m +experiment=table1`: a sweep.

A thin shell over `mrbench.runner.run`: Hydra composes the config, the runner does the work.
In a sweep a failing grid point is recorded (FAILED, with the reason) and the sweep goes on;
the sweep then ends with one line per failed point and exit status 1. Unknown keys, bad
values and an unusable store stop with status 2 before any work; Ctrl-C with status 130.
"""
from __future__ import annotations

import logging
import os
import sys

# MLflow's own INFO lines (store migrations, run URLs) would drown the progress lines.
os.environ.setdefault("MLFLOW_LOGGING_LEVEL", "WARNING")

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from mrbench.config import ConfigError, register

register()
for noisy in ("alembic", "urllib3"):
    logging.getLogger(noisy).setLevel(logging.WARNING)

INTERRUPTED = ("mrbench: {how}: the grid point(s) in progress are marked KILLED; run the same command "
               "again to resume (finished points are kept and skipped)")


def _user_errors() -> tuple[type[BaseException], ...]:
    from mrbench.data.mreo import MREODataError
    from mrbench.protocols import ProtocolError
    from mrbench.results_store import StoreError

    return ConfigError, ProtocolError, FileNotFoundError, MREODataError, StoreError


def _outcome(multirun: bool, **fields) -> None:
    if multirun:
        from mrbench import tracking

        tracking.record_outcome(HydraConfig.get().sweep.dir, fields)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    from mrbench.quick_exit import skip_exit_collections
    from mrbench.runner import run

    skip_exit_collections()  # in a launcher's worker process too, which never runs this module's __main__

    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    if multirun:
        os.environ["MRBENCH_GRID_NUM"] = str(hc.job.num)
    model_name = hc.runtime.choices.get("model")
    overrides = " ".join(hc.overrides.task)
    try:
        result = run(cfg, model_name=model_name)
    except _user_errors() as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr, flush=True)
        _outcome(multirun, status="FAILED", name=overrides, key="", reason=f"{type(exc).__name__}: {exc}")
        if multirun:
            return None
        sys.exit(2)
    except Exception as exc:
        result = getattr(exc, "mrbench_result", None)
        where = f" [run {result.run_id}, recorded as FAILED]" if result else ""
        print(f"mrbench: grid point failed: {type(exc).__name__}: {exc}{where}", file=sys.stderr, flush=True)
        _outcome(multirun, status="FAILED", name=result.name if result else overrides,
                 key=result.key if result else "", reason=f"{type(exc).__name__}: {exc}")
        if multirun:
            return None
        sys.exit(1)
    status = "busy" if result.status == "RUNNING" else ("skipped" if result.skipped else "ran")
    _outcome(multirun, status=status, name=result.name, key=result.key, reason="")
    print(result.summary(), flush=True)
    return result.mean


def cli(argv: list[str] | None = None) -> None:
    """Check the command line, then hand it to Hydra; Ctrl-C ends with one line and status 130,
    SIGTERM (`kill`) the same way with status 143."""
    from mrbench.cli_checks import OverrideError, check

    args = sys.argv[1:] if argv is None else argv
    try:
        check(args)
    except OverrideError as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr, flush=True)
        sys.exit(2)
    from mrbench.interrupts import STOPPED, exit_status, terminate_as_interrupt

    try:
        with terminate_as_interrupt():
            main()
    except KeyboardInterrupt as stop:
        print(INTERRUPTED.format(how=STOPPED[exit_status(stop)]), file=sys.stderr, flush=True)
        sys.exit(exit_status(stop))


if __name__ == "__main__":
    from mrbench.quick_exit import skip_exit_collections

    skip_exit_collections()
    cli()
