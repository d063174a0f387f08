"""Commands skip the interpreter's last full garbage collections, and every exit handler still runs."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from exit_freeze import frozen_at_exit, with_freeze_report

ROOT = Path(__file__).resolve().parent.parent


def _run(tmp_path, *args):
    env = with_freeze_report(tmp_path, dict(os.environ, PYTHONPATH=str(ROOT)))
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)


def _frozen(out) -> int:
    (count,) = frozen_at_exit(out.stderr).values()  # one process
    return count


@pytest.mark.parametrize("module", ["mrbench", "mrbench.make_tables", "mrbench.report", "mrbench.published",
                                    "mrbench.data"])
def test_every_command_freezes_its_objects_before_the_teardown(tmp_path, module):
    out = _run(tmp_path, "-m", module, "--help")
    assert out.returncode == 0, out.stderr[-2000:]
    assert _frozen(out) > 1000, out.stderr[-2000:]  # torch, MLflow, Hydra: tens of thousands (0 without it)


def test_full_teardown_switch_leaves_pythons_own_teardown(tmp_path, monkeypatch):
    """`MRBENCH_FULL_TEARDOWN=1`: what `benchmarks.exit_time` runs the commands with to time the difference."""
    monkeypatch.setenv("MRBENCH_FULL_TEARDOWN", "1")
    out = _run(tmp_path, "-c", "from mrbench.quick_exit import skip_exit_collections; skip_exit_collections()")
    assert out.returncode == 0, out.stderr
    assert _frozen(out) == 0


def test_handlers_registered_later_run_first_on_a_whole_interpreter(tmp_path):
    code = ("import atexit, gc, sys\n"
            "from mrbench.quick_exit import skip_exit_collections\n"
            "skip_exit_collections()\n"
            "atexit.register(lambda: print(f'handler sees {gc.get_freeze_count()} frozen', flush=True))\n")
    out = _run(tmp_path, "-c", code)
    assert out.returncode == 0, out.stderr
    assert "handler sees 0 frozen" in out.stdout  # ran before the freeze
    assert _frozen(out) > 0  # and the freeze did happen


def test_a_second_call_in_the_same_process_registers_nothing(monkeypatch):
    """The command's `__main__` and the grid point's function both call it; one handler is enough."""
    import gc

    from mrbench import quick_exit

    registered = []
    monkeypatch.setattr(quick_exit, "_registered", False)
    monkeypatch.setattr(quick_exit.atexit, "register", registered.append)
    quick_exit.skip_exit_collections()
    quick_exit.skip_exit_collections()
    assert registered == [gc.freeze]
