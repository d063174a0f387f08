"""The Hydra callback of every `python -m mrbench` command, run in the launching process.

It checks the results store and creates the experiment once, before any job (local or remote
worker) touches them, and ends a sweep with one line per failed grid point. It lives apart from
`mrbench.tracking` and imports MLflow only once the config has passed `validate`: a command
line refused for a bad value answers in 2 s on a slow 2-core CPU instead of 6 (MLflow's and
scikit-learn's imports).
"""
from __future__ import annotations

import os
import sys
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf


class StoreCallback(Callback):
    """Open the store before the jobs; at a sweep's end, report its failures (exit status 1)."""

    def _prepare(self, config: DictConfig) -> None:
        from mrbench import tracking
        from mrbench.mlflow_store import MlflowStore
        from mrbench.results_store import StoreError

        exp_name = OmegaConf.select(config, "experiment_name") or "mrbench"
        store = MlflowStore(exp_name, float(OmegaConf.select(config, "stale_hours") or 12))
        try:
            store.check()
        except StoreError as exc:
            print(f"mrbench: error: {exc}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None
        os.environ[tracking.EXPERIMENT_ENV] = store.experiment_id

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        from mrbench.config import ConfigError, validate

        try:  # a bad value stops before the store is even opened
            validate(config)
        except ConfigError as exc:
            print(f"mrbench: error: {exc}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None
        self._prepare(config)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        from mrbench import tracking
        from mrbench.grid import count_jobs

        self._prepare(config)
        swept = config.hydra.sweeper.params  # None for a sweep named on the command line alone
        params = OmegaConf.to_container(swept, resolve=False) if swept is not None else {}
        os.environ[tracking.GRID_TOTAL_ENV] = str(count_jobs(params, list(config.hydra.overrides.task)))

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from mrbench import tracking

        outcomes = tracking.read_outcomes(config.hydra.sweep.dir)
        failed = [o for o in outcomes if o.get("status") == "FAILED"]
        counts = {s: sum(o.get("status") == s for o in outcomes) for s in ("ran", "skipped", "busy", "FAILED")}
        print(f"mrbench: sweep done: {counts['ran']} ran, {counts['skipped']} already finished, "
              f"{counts['busy']} running elsewhere, {counts['FAILED']} failed", file=sys.stderr, flush=True)
        for o in failed:
            print(f"mrbench: FAILED {o.get('name')} [key {o.get('key') or '-'}]: {o.get('reason')}", file=sys.stderr,
                  flush=True)
        if failed:
            raise SystemExit(1)
