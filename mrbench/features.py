"""Feature vectors of the paper's seven modality sets, with a disk cache.

Parts (PROTOCOL.md): force = force0 then force1; temperature = the temperature window;
contact_mic = the flattened mel power spectrogram in dB relative to the clip's own maximum
(sr 48 kHz, 128 mels, librosa's defaults n_fft 2048, hop 512, centred frames, top_db 80).
A modality set concatenates its parts in the authors' order (temperature before force, the
microphone last). The cache stores each *part* once per data fingerprint and window setting,
so the seven sets share one mel spectrogram computation; writes are atomic and every entry
carries a checksum, so a torn or corrupt file is detected, deleted and rebuilt.
"""
from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path

import numpy as np

from mrbench.data.store import load_arrays, save_arrays
from mrbench.data.windows import Windows

log = logging.getLogger(__name__)

MEL = dict(sr=48_000, n_mels=128, n_fft=2048, hop_length=512)
TOP_DB = 80.0
AMIN = 1e-10
FEATURE_VERSION = "1"  # bump when a part's definition changes

# name -> ordered parts, names as in paper/tables.csv, order as the authors' code
MODALITIES: dict[str, tuple[str, ...]] = {
    "force": ("force",),
    "temperature": ("temperature",),
    "force_temperature": ("temperature", "force"),
    "contact_mic": ("contact_mic",),
    "temperature_contact_mic": ("temperature", "contact_mic"),
    "force_temperature_contact_mic": ("temperature", "force", "contact_mic"),
    "force_contact_mic": ("force", "contact_mic"),
}
PARTS = ("force", "temperature", "contact_mic")


class FeatureError(ValueError):
    """Features that cannot be used (unknown modality, NaN/inf values)."""


def modality_parts(modality: str) -> tuple[str, ...]:
    try:
        return MODALITIES[modality]
    except KeyError:
        raise FeatureError(
            f"unknown modality set {modality!r}; choose one of {', '.join(MODALITIES)}."
        ) from None


def mel_db(clips: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Per-clip `power_to_db(melspectrogram(clip), ref=np.max)` flattened, for a batch.

    librosa takes the batch as one multi-dimensional call; `ref=np.max` must be applied per
    clip (on a batch it would use the batch maximum), so the dB step is done here with
    librosa's own formula: 10 log10(max(S, amin)) minus the clip's max, floored at -top_db.
    """
    import librosa

    clips = np.asarray(clips, np.float32)
    out = None
    for lo in range(0, len(clips), chunk):
        S = librosa.feature.melspectrogram(y=clips[lo:lo + chunk], **MEL)
        db = librosa.power_to_db(S, ref=1.0, amin=AMIN, top_db=None)
        db -= db.max(axis=(1, 2), keepdims=True)
        np.maximum(db, -TOP_DB, out=db)
        flat = db.reshape(len(db), -1)
        if out is None:
            out = np.empty((len(clips), flat.shape[1]), np.float32)
        out[lo:lo + chunk] = flat
    return out


def part_features(windows: Windows, part: str) -> np.ndarray:
    """One part's [n, d] float32 block (no cache)."""
    if part == "force":
        X = np.concatenate([windows.force0, windows.force1], axis=1)
    elif part == "temperature":
        X = windows.temperature
    elif part == "contact_mic":
        X = mel_db(windows.contact)
    else:
        raise FeatureError(f"unknown feature part {part!r}; parts are {', '.join(PARTS)}.")
    return np.ascontiguousarray(X, np.float32)


def _check_finite(X: np.ndarray, what: str, windows: Windows) -> np.ndarray:
    bad = ~np.isfinite(X)
    if bad.any():
        rows = np.flatnonzero(bad.any(axis=1))
        raise FeatureError(
            f"{what}: {int(bad.sum())} NaN/inf values in {len(rows)} touches (first: touch "
            f"{rows[0]}, object {windows.groups[rows[0]]}) of {windows.source} data "
            f"{windows.fingerprint}. Check the input signals for gaps or overflow.")
    return X


def features(windows: Windows, modality: str) -> np.ndarray:
    """The [n, d] float32 feature matrix of a modality set, computed without a cache."""
    parts = [part_features(windows, p) for p in modality_parts(modality)]
    return _check_finite(np.concatenate(parts, axis=1), modality, windows)


# ---------------------------------------------------------------- disk cache
def cache_key(windows: Windows, part: str) -> str:
    text = (f"{FEATURE_VERSION}|{windows.fingerprint}|{windows.ft_seconds:.4f}|"
            f"{windows.mic_seconds:.4f}|{part}")
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def cached_part(windows: Windows, part: str, cache_dir: str | os.PathLike) -> np.ndarray:
    path = Path(cache_dir) / f"{part}-{cache_key(windows, part)}.npz"
    entry = load_arrays(path)
    if entry is not None and entry[0]["X"].shape[0] == len(windows):
        return entry[0]["X"]
    X = _check_finite(part_features(windows, part), part, windows)
    save_arrays(path, {"X": X}, dict(part=part, fingerprint=windows.fingerprint,
                                     ft_seconds=windows.ft_seconds,
                                     mic_seconds=windows.mic_seconds))
    return X


def cached_features(windows: Windows, modality: str,
                    cache_dir: str | os.PathLike | None) -> np.ndarray:
    """`features(windows, modality)` through the disk cache under `cache_dir` (None: no
    cache). Keyed by data fingerprint + window setting + part; the modality set is the
    concatenation of its cached parts, so e.g. the mel spectrogram is computed once."""
    if cache_dir is None:
        return features(windows, modality)
    parts = [cached_part(windows, p, cache_dir) for p in modality_parts(modality)]
    return _check_finite(np.concatenate(parts, axis=1), modality, windows)
