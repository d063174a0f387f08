"""Commands skip the interpreter's last full garbage collections, and every exit handler still runs."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# Registered by `sitecustomize` before the command starts, so it runs after the command's own exit
# handlers (last registered, first run): it sees what the interpreter looks like at the very end.
SITECUSTOMIZE = ("import atexit, gc, sys\n"
                 "atexit.register(lambda: sys.stderr.write(f'frozen at the end: {gc.get_freeze_count()}\\n'))\n")


def _run(tmp_path, *args):
    (tmp_path / "sitecustomize.py").write_text(SITECUSTOMIZE)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("module", ["mrbench", "mrbench.make_tables", "mrbench.report", "mrbench.published",
                                    "mrbench.data"])
def test_every_command_freezes_its_objects_before_the_teardown(tmp_path, module):
    out = _run(tmp_path, "-m", module, "--help")
    assert out.returncode == 0, out.stderr[-2000:]
    frozen = int(out.stderr.rsplit("frozen at the end: ", 1)[1].split()[0])
    assert frozen > 1000, out.stderr[-2000:]  # torch, MLflow, Hydra: tens of thousands (0 without it)


def test_handlers_registered_later_run_first_on_a_whole_interpreter(tmp_path):
    code = ("import atexit, gc, sys\n"
            "from mrbench.quick_exit import skip_exit_collections\n"
            "skip_exit_collections()\n"
            "atexit.register(lambda: print(f'handler sees {gc.get_freeze_count()} frozen', flush=True))\n")
    out = _run(tmp_path, "-c", code)
    assert out.returncode == 0, out.stderr
    assert "handler sees 0 frozen" in out.stdout  # ran before the freeze
    assert int(out.stderr.rsplit("frozen at the end: ", 1)[1].split()[0]) > 0  # and the freeze did happen
