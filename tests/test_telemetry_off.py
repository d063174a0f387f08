"""mrbench's processes do not send MLflow's usage telemetry unless the user allows it."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent  # benchmarks/ imports from the checkout

PROBE = "import mlflow.telemetry.utils as u; print(u.is_telemetry_disabled())"


def _disabled(tmp_path, first_import: str, **env) -> str:
    """MLflow's own verdict in a fresh interpreter with a bare environment (no CI variables,
    which MLflow also reads as 'off'), after `first_import`."""
    bare = {"PATH": os.environ["PATH"], "HOME": str(tmp_path), **env}
    out = subprocess.run([sys.executable, "-c", f"{first_import}; {PROBE}"], env=bare, cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_mlflow_alone_has_it_on(tmp_path):
    """MLflow's default, so the checks below can fail."""
    assert _disabled(tmp_path, "import mlflow") == "False"


@pytest.mark.parametrize("module", ["mrbench.tracking", "mrbench.mlflow_store", "mrbench.report.collect",
                                    "mrbench.ui", "mrbench.published", "benchmarks.compare_runs",
                                    "benchmarks.precision_study"])
def test_importing_mrbench_turns_it_off(tmp_path, module):
    assert _disabled(tmp_path, f"import {module}") == "True"


def test_the_users_choice_stands(tmp_path):
    assert _disabled(tmp_path, "import mrbench.tracking", MLFLOW_DISABLE_TELEMETRY="false") == "False"


BAR = ("import mlflow.environment_variables as e; print(e.MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR.get())")


@pytest.mark.parametrize("env, shown", [({}, "False"), ({"MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR": "true"}, "True")])
def test_artifact_progress_bars_are_off_unless_the_user_wants_them(tmp_path, env, shown):
    bare = {"PATH": os.environ["PATH"], "HOME": str(tmp_path), **env}
    out = subprocess.run([sys.executable, "-c", f"import mrbench.mlflow_store; {BAR}"], env=bare, cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == shown
