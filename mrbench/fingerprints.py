"""Remembered data fingerprints, so a finished grid point is recognised without loading data.

A grid point's key holds the content fingerprint of its windows. Computing it means
simulating or reading the recordings (seconds); a sweep that only has to skip finished
points should not pay that. After any load, the fingerprint is remembered under the data's
*identity* (simulated: the simulator's key and the windows; real files: their paths, sizes
and modification times and the windows), in `<cache_dir>/fingerprints.json`. If the identity
is unknown, the caller loads the data as before: a stale memo can only cost time, never
give a wrong key, because any change to the files changes their identity.
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from filelock import FileLock
from omegaconf import DictConfig


def data_identity(cfg: DictConfig) -> str | None:
    """A string that names the exact windows a grid point reads, or None if unknown."""
    ft, mic = float(cfg.ft_seconds), float(cfg.mic_seconds)
    if cfg.data.source == "simulated":
        from mrbench.data.simulator import simulation_key

        return f"sim:{simulation_key(int(cfg.data.seed), int(cfg.data.objects_per_material), int(cfg.data.touches_per_object))}:{ft:.3f}:{mic:.3f}"
    root = cfg.data.root
    if not root or not Path(str(root)).is_dir():
        return None
    files = sorted(Path(str(root)).expanduser().resolve().glob("*.pkl"))
    stats = [f"{f.name}:{f.stat().st_size}:{f.stat().st_mtime_ns}" for f in files]
    return (f"mreo:{Path(str(root)).resolve()}:{cfg.data.objects_per_material}:{cfg.data.touches_per_object}:"
            f"{ft:.3f}:{mic:.3f}:{'|'.join(stats)}")


def _memo_path(cfg: DictConfig) -> Path:
    return Path(str(cfg.cache_dir)) / "fingerprints.json"


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def remembered(cfg: DictConfig) -> str | None:
    """The fingerprint last seen for this grid point's data, if its identity is known."""
    ident = data_identity(cfg)
    return None if ident is None else _read(_memo_path(cfg)).get(ident)


def remember(cfg: DictConfig, fingerprint: str) -> None:
    """Store the fingerprint of this grid point's data (atomic, safe between processes)."""
    ident = data_identity(cfg)
    if ident is None:
        return
    path = _memo_path(cfg)
    path.parent.mkdir(parents=True, exist_ok=True)
    with FileLock(str(path) + ".lock", timeout=60):
        memo = _read(path)
        if memo.get(ident) == fingerprint:
            return
        memo[ident] = fingerprint
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".fingerprints.", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump(memo, fh, indent=0, sort_keys=True)
        os.replace(tmp, path)
