"""Atomic, checksummed .npz entries: the one way mrbench caches arrays on disk.

Write: a temporary file in the target folder, fsync, then os.replace, so a reader (another
worker) sees either the previous entry or the complete new one, never half a file; entries
get the mode a plain open() would (0666 less the umask), so a group-shared cache works. Read:
every array's shape, dtype and sha256 are checked against the header written with it; an
entry that fails (truncated, corrupt, stale) is deleted and reported as missing, so the
caller rebuilds it rather than trusting it.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)


def current_umask() -> int:
    """The process umask: from /proc (Linux, no side effect), else by setting and restoring
    it (a brief window in which another thread's new file would get 022)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).data).hexdigest()


def save_arrays(path: str | os.PathLike, arrays: dict[str, np.ndarray],
                meta: dict | None = None) -> None:
    """Atomically write `arrays` plus a JSON header (meta, shapes, dtypes, checksums)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = dict(meta or {}, arrays={
        k: dict(shape=list(a.shape), dtype=str(a.dtype), sha256=digest(a))
        for k, a in arrays.items()})
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, __header__=np.array(json.dumps(header)), **arrays)
            f.flush()
            # mkstemp creates 0600; give the entry the mode open() would (0666 & ~umask), so a
            # cache shared by a group is readable by it, before it becomes visible
            os.fchmod(f.fileno(), 0o666 & ~current_umask())
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_arrays(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict] | None:
    """(arrays, meta) of an entry written by `save_arrays`, or None if it is absent or fails
    any check (then it is deleted)."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            header = json.loads(str(z["__header__"]))
            spec = header.pop("arrays")
            arrays = {k: z[k] for k in spec}
        problems = [k for k, s in spec.items()
                    if list(arrays[k].shape) != s["shape"] or str(arrays[k].dtype) != s["dtype"]
                    or digest(arrays[k]) != s["sha256"]]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as e:
        problems = [f"unreadable: {type(e).__name__}: {e}"]
    if problems:
        log.warning("cache entry %s failed its checks (%s): deleting it, it will be rebuilt",
                    path, ", ".join(problems))
        path.unlink(missing_ok=True)
        return None
    return arrays, header
