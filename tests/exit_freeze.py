"""What each process of a command looks like at its very end: a `sitecustomize` that every
Python process started with it on PYTHONPATH imports first, so its exit handler runs last."""
from __future__ import annotations

import os
from pathlib import Path

SITECUSTOMIZE = ("import atexit, gc, os, sys\n"
                 "atexit.register(lambda: sys.stderr.write(f'pid {os.getpid()} frozen at the end: "
                 "{gc.get_freeze_count()}\\n'))\n")


def with_freeze_report(folder: Path, env: dict) -> dict:
    """`env` with PYTHONPATH starting at `folder`, where the reporting `sitecustomize` is written."""
    (folder / "sitecustomize.py").write_text(SITECUSTOMIZE)
    return dict(env, PYTHONPATH=os.pathsep.join(p for p in (str(folder), env.get("PYTHONPATH")) if p))


def frozen_at_exit(stderr: str) -> dict[int, int]:
    """pid -> objects frozen when that process's last exit handler ran (0: the teardown collected)."""
    return {int(line.split()[1]): int(line.rsplit(" ", 1)[1]) for line in stderr.splitlines()
            if line.startswith("pid ") and " frozen at the end: " in line}
