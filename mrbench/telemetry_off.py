"""MLflow's usage telemetry off, unless the user has set it themselves.

MLflow 3 sends usage events (and fetches its telemetry settings) from every process that
imports it, server and UI included. A benchmark harness should not talk to the internet on its
users' behalf, and on an offline machine it is only a background request that fails, so every
mrbench module that imports MLflow imports this first. `MLFLOW_DISABLE_TELEMETRY=false` in the
environment turns MLflow's telemetry back on; MLflow reads the variable when it is imported.
Its artifact progress bars are off too (one per fold file a rerun reads, or a restore writes:
noise between the harness's own progress lines); `MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR=true`
brings them back.
"""
import os

os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
