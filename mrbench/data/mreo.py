"""Reader and writer of the real MREO processed pickles (PROTOCOL.md, "Processed file format").

One Python 2 pickle per material and window setting,
`processed_0.1sbefore_<material>_times_<ft:.2f>_<mic:.2f>.pkl`, holding
{object name: {"force0": [[float, ...], ...], "force1": ..., "temperature": ...,
"contact": ..., "forceTime": [ndarray, ...], "temperatureTime": ..., "contactTime": ...,
optionally "pressure0", "pressure1", "pressureTime"}}, one list entry per interaction.
Python 2 str objects (numpy's array buffers among them) only load with encoding='latin1'.
The loader checks everything it reads, because a wrong file otherwise surfaces as an
unexplained accuracy number hours later, and it unpickles with `safe_pickle` (numpy arrays
and plain data only), because a pickle from elsewhere could otherwise run code on load.
"""
from __future__ import annotations

import pickle
import struct
from pathlib import Path

import numpy as np

from . import safe_pickle
from .materials import MATERIALS
from .windows import FT_HZ, MIC_HZ, PRE_CONTACT, Windows, n_points

SIGNAL_KEYS = ("force0", "force1", "temperature", "contact")
TIME_KEYS = ("forceTime", "temperatureTime", "contactTime")
TIME_OF = {"forceTime": ("force0", "force1"), "temperatureTime": ("temperature",),
           "contactTime": ("contact",)}  # time array -> the signals sampled on it
REQUIRED_KEYS = SIGNAL_KEYS + TIME_KEYS


class MREODataError(ValueError):
    """The MREO files are missing or not what the paper's processing step writes."""


class UnsafePickleError(MREODataError):
    """A processed file references code outside the format (refused before it could run)."""


REMAKE = ("Re-create the file with the paper's processing step (processdata.py) or "
          "re-download the processed set.")


def file_name(material: str, ft_seconds: float, mic_seconds: float) -> str:
    return f"processed_0.1sbefore_{material}_times_{ft_seconds:.2f}_{mic_seconds:.2f}.pkl"


def _load_pickle(path: Path):
    try:
        with open(path, "rb") as f:
            return safe_pickle.load(f, encoding="latin1")
    except safe_pickle.RefusedGlobal as e:
        raise UnsafePickleError(
            f"{path}: refused to load: the pickle references {e.module}.{e.name}, which a "
            "processed MREO file never holds (only dicts, lists, strings, numbers and numpy "
            "arrays), and unpickling it could run code from the file. Nothing from it was "
            "imported or run. Delete it and re-download the processed set from its original "
            "source, or re-create it with the paper's processdata.py (or `python -m "
            "mrbench.data export`).") from None
    except Exception as e:  # a damaged pickle can fail in any of a dozen ways
        raise MREODataError(
            f"{path}: not a readable processed pickle ({type(e).__name__}: {e}). Re-download "
            "or re-create it with the paper's processdata.py (or `python -m mrbench.data "
            "export`).") from None


def _signal_matrix(values, path: Path, obj: str, key: str, expect: int) -> np.ndarray:
    """Stack one signal's per-interaction lists into [n, L], refusing ragged/empty/non-finite."""
    where = f"{path.name}: object {obj!r}, {key!r}"
    if not isinstance(values, (list, tuple)) or len(values) == 0:
        raise MREODataError(
            f"{where} is empty or not a list (got {type(values).__name__}); each object needs "
            "one entry per interaction. Re-create the file with the processing step.")
    lengths = {len(v) if hasattr(v, "__len__") else -1 for v in values}
    if len(lengths) != 1:
        raise MREODataError(
            f"{where} is ragged: interactions have lengths {sorted(lengths)}; every window of "
            "one setting must have the same number of points. Re-run the processing step for "
            "this window setting.")
    (L,) = lengths
    if L <= 0:
        raise MREODataError(f"{where}: interactions hold empty signals. Re-run the processing "
                            "step; the raw recording may not cover the window.")
    if abs(L - expect) > 1:
        raise MREODataError(
            f"{where}: {L} points per interaction, but this window setting gives {expect}. "
            "The file may belong to another window setting; check its name and contents.")
    try:
        X = np.asarray(values, dtype=np.float32)
    except (TypeError, ValueError) as e:
        raise MREODataError(f"{where}: values are not numbers ({e}).") from None
    bad = ~np.isfinite(X)
    if bad.any():
        i = int(np.flatnonzero(bad.any(axis=1))[0])
        raise MREODataError(
            f"{where}: {int(bad.sum())} NaN/inf values (first in interaction {i}). Fix or drop "
            "those interactions in the processed file.")
    return X


def _time_matrix(values, path: Path, obj: str, key: str, length: int, span: float,
                 tol: float) -> None:
    """Check one time key: n arrays of `length` finite, strictly increasing times spanning
    the window (`span` s, give or take `tol`; the offset is not checked, so times relative
    to contact and absolute clocks both pass)."""
    where = f"{path.name}: object {obj!r}, {key!r}"
    fix = ("Re-create the file with the processing step (its time arrays are the regular "
           "grid the signals were resampled onto), or drop that interaction from every list "
           "of the object.")
    rows = []
    for i, t in enumerate(values):
        try:
            a = np.asarray(t, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise MREODataError(f"{where}, interaction {i}: times are not numbers ({e}). "
                                + fix) from None
        if a.ndim != 1 or len(a) != length:
            raise MREODataError(
                f"{where}, interaction {i}: {a.shape[0] if a.ndim else 0} time stamps for "
                f"{length} signal points ({', '.join(TIME_OF[key])}); each time array must "
                "hold one time per signal point. " + fix)
        rows.append(a)
    T = np.stack(rows) if rows else np.empty((0, length))
    bad = ~np.isfinite(T)
    if bad.any():
        i = int(np.flatnonzero(bad.any(axis=1))[0])
        raise MREODataError(
            f"{where}: {int(bad.sum())} NaN/inf time stamps (first in interaction {i}); times "
            "must be finite. " + fix)
    if length > 1:
        step = np.diff(T, axis=1)
        down = (step <= 0).any(axis=1)
        if down.any():
            i = int(np.flatnonzero(down)[0])
            j = int(np.flatnonzero(step[i] <= 0)[0])
            raise MREODataError(
                f"{where}: times are not strictly increasing ({int(down.sum())} interactions; "
                f"first interaction {i}, {T[i, j]:.6g} s followed by {T[i, j + 1]:.6g} s). "
                + fix)
        got = T[:, -1] - T[:, 0]
        off = np.abs(got - span) > tol
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise MREODataError(
                f"{where}: interaction {i} spans {got[i]:.4f} s, but this window setting "
                f"covers {span:.4f} s ({int(off.sum())} interactions off by more than "
                f"{tol:g} s). The file may belong to another window setting (check its name) "
                "or its recording did not cover the window. " + fix)


def load_mreo(root: str | Path, ft_seconds: float = 4.0, mic_seconds: float = 0.2, *,
              objects_per_material: int | None = 12,
              touches_per_object: int | None = None) -> Windows:
    """Load the six processed pickles for one window setting into `Windows`.

    `objects_per_material` / `touches_per_object`: the counts to insist on (MREO: 12 and
    100); None accepts any count. Every material must hold the same number of objects;
    with touches_per_object=None, objects may hold different numbers of interactions."""
    root = Path(root)
    if not root.is_dir():
        raise MREODataError(
            f"MREO data folder {root} does not exist. Point data.root at the folder holding "
            f"the processed pickles (e.g. {file_name('metal', ft_seconds, mic_seconds)}).")
    expect_ft = n_points(ft_seconds, FT_HZ)
    expect_mic = n_points(mic_seconds, MIC_HZ)
    y, groups, blocks = [], [], {k: [] for k in SIGNAL_KEYS}
    counts, owner, touches = {}, {}, {}
    for label, material in enumerate(MATERIALS):
        path = root / file_name(material, ft_seconds, mic_seconds)
        if not path.exists():
            present = sorted(p.name for p in root.glob("processed_0.1sbefore_*.pkl"))[:8]
            raise MREODataError(
                f"missing MREO file {path.name} in {root} (material {material!r}, window "
                f"{ft_seconds:.2f} s force/temperature, {mic_seconds:.2f} s microphone). "
                f"Found: {present or 'no processed files'}. Download the processed set or "
                "choose a window setting that is present.")
        data = _load_pickle(path)
        if not isinstance(data, dict) or not data:
            raise MREODataError(
                f"{path.name}: expected a non-empty dict of object name -> dict of lists, got "
                f"{type(data).__name__}{' (empty)' if isinstance(data, dict) else ''}. This is "
                "not a processed MREO file: check that data.root points at the processed "
                f"pickles (not the raw recordings). {REMAKE}")
        counts[material] = len(data)
        for obj in data:  # file order, as the authors iterate it
            entry = data[obj]
            if obj in owner:
                raise MREODataError(
                    f"object name {obj!r} appears in the {owner[obj]} and {material} files; "
                    "object names must be unique (they are the leave-one-object-out groups).")
            owner[obj] = material
            if not isinstance(entry, dict):
                raise MREODataError(
                    f"{path.name}: object {obj!r} maps to {type(entry).__name__}, expected a "
                    f"dict with keys {', '.join(REQUIRED_KEYS)}. {REMAKE}")
            missing = [k for k in REQUIRED_KEYS if k not in entry]
            if missing:
                raise MREODataError(
                    f"{path.name}: object {obj!r} lacks keys {missing} (has "
                    f"{sorted(entry)}). Expected the processing step's keys "
                    f"{', '.join(REQUIRED_KEYS)}. {REMAKE}")
            bad = [k for k in TIME_KEYS if not isinstance(entry[k], (list, tuple))]
            if bad:
                raise MREODataError(
                    f"{path.name}: object {obj!r}, {bad[0]!r} is a "
                    f"{type(entry[bad[0]]).__name__}, expected a list with one time array "
                    f"per interaction. {REMAKE}")
            sig = {k: _signal_matrix(entry[k], path, obj, k,
                                     expect_mic if k == "contact" else expect_ft)
                   for k in SIGNAL_KEYS}
            n = {len(v) for v in sig.values()} | {len(entry[k]) for k in TIME_KEYS}
            if len(n) != 1:
                raise MREODataError(
                    f"{path.name}: object {obj!r} has lists of different lengths "
                    f"{ {k: len(entry[k]) for k in REQUIRED_KEYS} }; they must be parallel, "
                    f"one entry per interaction. {REMAKE}")
            (n,) = n
            for k in TIME_KEYS:
                lengths = {s: sig[s].shape[1] for s in TIME_OF[k]}
                if len(set(lengths.values())) != 1:
                    raise MREODataError(
                        f"{path.name}: object {obj!r}: {lengths} points per interaction, but "
                        f"these signals share the time array {k!r} and must be equally long. "
                        f"{REMAKE}")
                length = sig[TIME_OF[k][0]].shape[1]
                if k == "contactTime":
                    span, tol = mic_seconds, max(0.002, 0.05 * mic_seconds)
                else:  # raw force is 25 Hz: the grid may start and end up to a sample inside
                    span, tol = PRE_CONTACT + ft_seconds, 0.1
                _time_matrix(entry[k], path, obj, k, length, span, tol)
            touches[obj] = (material, n)
            for k in SIGNAL_KEYS:
                blocks[k].append(sig[k])
            y += [label] * n
            groups += [str(obj)] * n
    if touches_per_object is not None:
        wrong = {o: n for o, (m, n) in touches.items() if n != touches_per_object}
        if wrong:
            found = sorted(set(n for _, n in touches.values()))
            first = next(iter(wrong))
            where = (f"object {first!r} in {file_name(touches[first][0], ft_seconds, mic_seconds)}"
                     f" has {wrong[first]} interactions")
            if len(found) == 1:
                fix = (f"Every object holds {found[0]}: set data.touches_per_object={found[0]} "
                       "to accept that count.")
            else:
                fix = (f"Objects hold {found} interactions: set data.touches_per_object=null to "
                       "accept uneven counts.")
            raise MREODataError(
                f"{where}, expected {touches_per_object} ({len(wrong)} of {len(touches)} "
                f"objects differ) in {root}. {fix}")
    found = sorted(set(counts.values()))
    if objects_per_material is not None:
        wrong = {m: c for m, c in counts.items() if c != objects_per_material}
        if wrong and len(found) == 1:
            raise MREODataError(
                f"object counts {wrong} differ from the expected {objects_per_material} per "
                f"material in {root}. Every material holds {found[0]}: set "
                f"data.objects_per_material={found[0]} (python -m mrbench.data: "
                f"--objects-per-material {found[0]}) to accept that count.")
    if len(found) != 1:
        raise MREODataError(
            f"materials hold different numbers of objects {counts} in {root}"
            + (f" (expected {objects_per_material} each)" if objects_per_material else "")
            + "; the protocols need the same design for every material, so no setting accepts "
            "this. Put the same number of objects in every material's file (re-run the "
            "processing step on the same object list).")
    return Windows(
        y=np.asarray(y, np.int64), groups=np.asarray(groups).astype(str),
        **{k: np.concatenate(blocks[k]) for k in SIGNAL_KEYS},
        ft_seconds=float(ft_seconds), mic_seconds=float(mic_seconds), source="mreo")


# ---------------------------------------------------------------- writing
class _Py2Pickler(pickle._Pickler):
    """Protocol-2 pickler whose output Python 2 reads as the authors' files: byte buffers
    and ASCII text become Python 2 `str` (so Python 3 needs encoding='latin1', like the real
    files) and numpy is referenced by its Python-2-era module path `numpy.core`."""

    dispatch = pickle._Pickler.dispatch.copy()

    def _write_py2_str(self, data: bytes) -> None:
        if len(data) < 256:
            self.write(pickle.SHORT_BINSTRING + bytes([len(data)]) + data)
        else:
            self.write(pickle.BINSTRING + struct.pack("<i", len(data)) + data)

    def save_bytes(self, obj):
        self._write_py2_str(obj)
        self.memoize(obj)

    def save_str(self, obj):
        if obj.isascii():
            self._write_py2_str(obj.encode("ascii"))
        else:
            pickle._Pickler.save_str(self, obj)

    def save_global(self, obj, name=None):
        module = getattr(obj, "__module__", "") or ""
        if module.startswith("numpy._core"):
            name = name or obj.__qualname__
            self.write(pickle.GLOBAL + module.replace("numpy._core", "numpy.core").encode()
                       + b"\n" + name.encode() + b"\n")
            self.memoize(obj)
        else:
            pickle._Pickler.save_global(self, obj, name)

    dispatch[bytes] = save_bytes
    dispatch[str] = save_str


def dump_py2(obj, path: Path) -> None:
    with open(path, "wb") as f:
        _Py2Pickler(f, protocol=2).dump(obj)


def export_mreo(windows: Windows, directory: str | Path) -> list[Path]:
    """Write `windows` as the six processed pickles of their window setting (protocol 2,
    lists of floats plus numpy time arrays). Time arrays are relative to contact; the
    pressure entries are the taxel forces in raw counts (600 counts per newton)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    ft, mic = windows.ft_seconds, windows.mic_seconds
    t_ft = np.linspace(-PRE_CONTACT, ft, windows.force0.shape[1])
    t_mic = np.linspace(-mic / 2, mic / 2, windows.contact.shape[1])
    paths = []
    for label, material in enumerate(MATERIALS):
        data = {}
        rows = np.flatnonzero(windows.y == label)
        for obj in dict.fromkeys(windows.groups[rows]):
            r = rows[windows.groups[rows] == obj]
            n = len(r)
            lists = {k: getattr(windows, k)[r].astype(np.float64).tolist() for k in SIGNAL_KEYS}
            data[str(obj)] = dict(
                lists,
                forceTime=[t_ft.copy() for _ in range(n)],
                temperatureTime=[t_ft.copy() for _ in range(n)],
                contactTime=[t_mic.copy() for _ in range(n)],
                pressure0=(windows.force0[r].astype(np.float64) * 600).tolist(),
                pressure1=(windows.force1[r].astype(np.float64) * 600).tolist(),
                pressureTime=[t_ft.copy() for _ in range(n)],
            )
        path = directory / file_name(material, ft, mic)
        dump_py2(data, path)
        paths.append(path)
    return paths
