"""One entry point for processed windows, whatever their source.

`simulated` (default) runs the embedded simulator and cuts the windows; `mreo` reads the
real processed pickles. Simulating all 7,200 touches takes seconds and ~2.5 GB, so results
are memoised in this process (the last recording set, the last few window settings) and,
with `cache_dir`, stored on disk as checksummed windows keyed by the simulator's code
version, seed, size and window setting, so other processes skip the simulation entirely.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

from .mreo import load_mreo
from .simulator import RawRecordings, simulate, simulation_key
from .store import load_arrays, save_arrays
from .windows import Windows, cut_windows

SOURCES = ("simulated", "mreo")
_ALIASES = {"sim": "simulated", "simulated": "simulated", "mreo": "mreo", "real": "mreo"}


@functools.lru_cache(maxsize=1)
def simulated_recordings(objects_per_material: int = 12, touches_per_object: int = 100,
                         seed: int = 0) -> RawRecordings:
    """Memoised `simulate` (one recording set kept: it is the large object)."""
    return simulate(objects_per_material, touches_per_object, seed)


@functools.lru_cache(maxsize=4)
def _simulated_windows(opm: int, tpo: int, seed: int, ft: float, mic: float,
                       cache_dir: str | None) -> Windows:
    path = None
    if cache_dir is not None:
        key = simulation_key(seed, opm, tpo)
        path = Path(cache_dir) / f"windows-sim-{key}-{ft:.2f}-{mic:.2f}.npz"
        entry = load_arrays(path)
        if entry is not None:
            arrays, meta = entry
            return Windows(**arrays, ft_seconds=ft, mic_seconds=mic, source="simulated",
                           fingerprint=meta["fingerprint"])
    w = cut_windows(simulated_recordings(opm, tpo, seed), ft, mic, source="simulated")
    if path is not None:
        save_arrays(path, {k: getattr(w, k) for k in ("y", "groups", *Windows.SIGNALS)},
                    dict(fingerprint=w.fingerprint, seed=seed, objects_per_material=opm,
                         touches_per_object=tpo, ft_seconds=ft, mic_seconds=mic))
    return w


@functools.lru_cache(maxsize=2)
def _mreo_windows(root: str, ft: float, mic: float, opm: int | None,
                  tpo: int | None) -> Windows:
    return load_mreo(root, ft, mic, objects_per_material=opm, touches_per_object=tpo)


def load_windows(source: str = "simulated", *, root: str | os.PathLike | None = None,
                 ft_seconds: float = 4.0, mic_seconds: float = 0.2,
                 objects_per_material: int | None = 12, touches_per_object: int | None = 100,
                 seed: int = 0, cache_dir: str | os.PathLike | None = None) -> Windows:
    """Windows of `source` ("simulated" | "mreo") for one window setting.

    For "mreo", `root` is the folder of processed pickles and the two counts are checked
    (None: accept any); `seed` and `cache_dir` only apply to simulated data. The returned
    object is shared between calls: treat it as read-only."""
    kind = _ALIASES.get(str(source).lower())
    ft, mic = float(ft_seconds), float(mic_seconds)
    if kind == "simulated":
        if objects_per_material is None or touches_per_object is None:
            raise ValueError(
                "simulated data needs both counts: set data.objects_per_material and "
                "data.touches_per_object to numbers (the MREO design: 12 and 100); null "
                "(accept any count) only applies to real files, data=mreo.")
        return _simulated_windows(int(objects_per_material), int(touches_per_object),
                                  int(seed), ft, mic,
                                  None if cache_dir is None else str(cache_dir))
    if kind == "mreo":
        if root is None:
            raise ValueError("data source 'mreo' needs root: the folder of processed pickles "
                             "(on the command line: data=mreo data.root=DIR).")
        return _mreo_windows(str(Path(root).expanduser().resolve()), ft, mic,
                             objects_per_material, touches_per_object)
    raise ValueError(f"unknown data source {source!r}; choose one of {', '.join(SOURCES)}.")


def clear_memo() -> None:
    """Drop the in-process memos (tests, or to free memory)."""
    simulated_recordings.cache_clear()
    _simulated_windows.cache_clear()
    _mreo_windows.cache_clear()


__all__ = ["SOURCES", "load_windows", "simulated_recordings", "clear_memo"]
