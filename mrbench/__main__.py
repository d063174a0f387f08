"""`python -m mrbench [overrides]`: one grid point; `python -m mrbench -m +experiment=table1`: a sweep.

A thin shell over `mrbench.runner.run`: Hydra composes the config, the runner does the work.
In a sweep a failing grid point is recorded (FAILED, with the reason) and the sweep goes on.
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

def _user_errors() -> tuple[type[BaseException], ...]:
    from mrbench.protocols import ProtocolError

    errors = [ConfigError, ProtocolError, FileNotFoundError]
    try:
        from mrbench.data.mreo import MREODataError

        errors.append(MREODataError)
    except ImportError:  # pragma: no cover - data layer always present in a checkout
        pass
    return tuple(errors)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> float | None:
    from mrbench.runner import run

    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    if multirun:
        os.environ["MRBENCH_GRID_NUM"] = str(hc.job.num)
    model_name = hc.runtime.choices.get("model")
    try:
        result = run(cfg, model_name=model_name)
    except _user_errors() as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr, flush=True)
        if multirun:
            return None
        sys.exit(2)
    except KeyboardInterrupt:
        print("mrbench: interrupted; the run is marked KILLED and will rerun next time", file=sys.stderr)
        raise
    except Exception as exc:
        result = getattr(exc, "mrbench_result", None)
        where = f" [run {result.run_id}, recorded as FAILED]" if result else ""
        print(f"mrbench: grid point failed: {type(exc).__name__}: {exc}{where}", file=sys.stderr, flush=True)
        if multirun:
            return None
        sys.exit(1)
    print(result.summary(), flush=True)
    return result.mean


if __name__ == "__main__":
    main()
