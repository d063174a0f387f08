"""The raw -> processed step of PROTOCOL.md: cut fixed windows around the contact and
resample them linearly onto regular grids, so simulated and real data meet in one form.

Force and temperature: from 0.1 s before contact to `ft` s after, onto round(100 * ft)
evenly spaced points (end points included). Microphone: centred on contact, from mic/2
before to mic/2 after, onto round(48000 * mic) points. (The authors' script spans the grid
between the first and last recorded samples inside the window instead of the exact window
edges; at 25-100 Hz and ~35 kHz the difference is below one sample period.)
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

PRE_CONTACT = 0.1  # s of force/temperature kept before contact
FT_HZ = 100  # force/temperature output points per second
MIC_HZ = 48_000  # microphone output rate


@dataclass
class Windows:
    """Processed windows of n touches, the one form every feature path reads."""

    y: np.ndarray  # int64[n], material label (index into MATERIALS)
    groups: np.ndarray  # str[n], object name (the leave-one-object-out group)
    force0: np.ndarray  # float32[n, 100*ft]
    force1: np.ndarray  # float32[n, 100*ft]
    temperature: np.ndarray  # float32[n, 100*ft]
    contact: np.ndarray  # float32[n, 48000*mic]
    ft_seconds: float
    mic_seconds: float
    source: str  # "simulated" | "mreo"
    fingerprint: str = ""

    SIGNALS = ("force0", "force1", "temperature", "contact")

    def __post_init__(self):
        if not self.fingerprint:
            self.fingerprint = content_fingerprint(self)

    def __len__(self) -> int:
        return len(self.y)


def content_fingerprint(w: Windows) -> str:
    """Stable hash of labels, groups, signals, source and window setting: identical data
    gives an identical fingerprint whatever produced it."""
    h = hashlib.sha256()
    h.update(f"{w.source}|{w.ft_seconds:.4f}|{w.mic_seconds:.4f}|".encode())
    h.update(np.ascontiguousarray(w.y, np.int64).tobytes())
    h.update("\x00".join(map(str, w.groups)).encode())
    for name in Windows.SIGNALS:
        a = np.ascontiguousarray(getattr(w, name), np.float32)
        h.update(str(a.shape).encode())
        h.update(a.data)
    return h.hexdigest()[:20]


def n_points(seconds: float, hz: int) -> int:
    """Output points of a window; `round`, since e.g. 48000 * 0.3 is 14399.999... in floats."""
    if not seconds > 0:
        raise ValueError(f"window of {seconds} s: durations must be positive.")
    return int(round(seconds * hz))


def interp_rows(x: np.ndarray, xp: np.ndarray, fp: np.ndarray, *, what: str = "signal",
                chunk: int = 256) -> np.ndarray:
    """Row-wise `np.interp(x[i], xp[i], fp[i])`, vectorised: rows are shifted apart on
    one time axis so a single np.interp call serves a whole chunk of rows.

    Raises ValueError if any target time lies outside its row's recording (extrapolating
    would silently invent signal)."""
    x = np.asarray(x, np.float64)
    xp = np.asarray(xp)
    if x.shape[0] != xp.shape[0] or xp.shape != fp.shape:
        raise ValueError(f"{what}: shapes x {x.shape}, xp {xp.shape}, fp {fp.shape} disagree.")
    first, last = xp[:, 0].astype(np.float64), xp[:, -1].astype(np.float64)
    early = x[:, 0] < first - 1e-9
    late = x[:, -1] > last + 1e-9
    if early.any() or late.any():
        i = int(np.flatnonzero(early | late)[0])
        raise ValueError(
            f"{what}: the window {x[i, 0]:.4f}..{x[i, -1]:.4f} s of touch {i} is longer than "
            f"its recording {first[i]:.4f}..{last[i]:.4f} s ({int(early.sum())} touches start "
            f"too early, {int(late.sum())} end too late). Use a shorter window or record "
            "longer signals.")
    out = np.empty(x.shape, np.float32)
    for lo in range(0, len(x), chunk):
        sl = slice(lo, lo + chunk)
        xs, xps = x[sl], xp[sl].astype(np.float64)
        base = xps[:, :1]
        span = float((xps[:, -1:] - base).max()) + 1.0
        shift = base - np.arange(len(xps))[:, None] * span  # row r lives in its own interval
        out[sl] = np.interp((xs - shift).ravel(), (xps - shift).ravel(),
                            fp[sl].astype(np.float64).ravel()).reshape(xs.shape)
    return out


def cut_windows(raw, ft_seconds: float = 4.0, mic_seconds: float = 0.2, *,
                source: str = "simulated") -> Windows:
    """Window and resample `raw` (a RawRecordings) as PROTOCOL.md's processing step does."""
    n_ft = n_points(ft_seconds, FT_HZ)
    n_mic = n_points(mic_seconds, MIC_HZ)
    c = np.asarray(raw.contact_at, np.float64)[:, None]
    grid_ft = c + np.linspace(-PRE_CONTACT, ft_seconds, n_ft)[None, :]
    grid_mic = c + np.linspace(-mic_seconds / 2, mic_seconds / 2, n_mic)[None, :]
    return Windows(
        y=np.asarray(raw.material, np.int64),
        groups=np.asarray(raw.object).astype(str),
        force0=interp_rows(grid_ft, raw.force_time, raw.force0, what="force0"),
        force1=interp_rows(grid_ft, raw.force_time, raw.force1, what="force1"),
        temperature=interp_rows(grid_ft, raw.temperature_time, raw.temperature,
                                what="temperature"),
        contact=interp_rows(grid_mic, raw.contact_time_stamps, raw.contact, what="contact"),
        ft_seconds=float(ft_seconds), mic_seconds=float(mic_seconds), source=source)
