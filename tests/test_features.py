"""Feature shapes, order, the mel definition, validation and the disk cache."""
import os
import threading

import librosa
import numpy as np
import pytest

import mrbench.features as F
from mrbench.data.simulator import simulate
from mrbench.data.store import load_arrays, save_arrays
from mrbench.data.windows import Windows, cut_windows
from mrbench.features import MODALITIES, FeatureError, cached_features, features, mel_db

PAPER_NAMES = {"force", "temperature", "contact_mic", "force_temperature", "force_contact_mic",
               "temperature_contact_mic", "force_temperature_contact_mic"}


@pytest.fixture(scope="module")
def raw():
    return simulate(objects_per_material=2, touches_per_object=3, seed=0)


@pytest.fixture(scope="module")
def w(raw):
    return cut_windows(raw, 4.0, 0.2)


def test_names_are_the_papers():
    assert set(MODALITIES) == PAPER_NAMES


@pytest.mark.parametrize("modality, d", [
    ("force", 800), ("temperature", 400), ("force_temperature", 1200), ("contact_mic", 2432),
    ("temperature_contact_mic", 2832), ("force_temperature_contact_mic", 3632),
    ("force_contact_mic", 3232)])
def test_shapes_at_the_default_windows(w, modality, d):
    X = features(w, modality)
    assert X.shape == (len(w), d) and X.dtype == np.float32


def test_one_second_of_microphone_gives_12032(raw):
    assert features(cut_windows(raw, 4.0, 1.0), "contact_mic").shape[1] == 12_032


def test_concatenation_order_of_the_authors(w):
    X = features(w, "force_temperature_contact_mic")
    np.testing.assert_array_equal(X[:, :400], w.temperature)
    np.testing.assert_array_equal(X[:, 400:800], w.force0)
    np.testing.assert_array_equal(X[:, 800:1200], w.force1)
    np.testing.assert_array_equal(X[:, 1200:], features(w, "contact_mic"))
    Y = features(w, "force_contact_mic")
    np.testing.assert_array_equal(Y[:, :800], features(w, "force"))


def test_mel_matches_librosa_per_clip(w):
    got = mel_db(w.contact[:3])
    for i in range(3):
        S = librosa.feature.melspectrogram(y=w.contact[i], sr=48000, n_mels=128)
        ref = librosa.power_to_db(S, ref=np.max)  # the authors' logamplitude(ref_power=max)
        np.testing.assert_allclose(got[i], ref.ravel(), atol=1e-3)
    assert got.max() == 0 and got.min() >= -80


def test_unknown_modality(w):
    with pytest.raises(FeatureError, match="unknown modality set 'sound'.*force_temperature"):
        features(w, "sound")


def test_nan_in_features_is_a_clear_error(w):
    bad = Windows(y=w.y, groups=w.groups, force0=w.force0.copy(), force1=w.force1,
                  temperature=w.temperature, contact=w.contact, ft_seconds=4.0,
                  mic_seconds=0.2, source="simulated")
    bad.force0[5, 7] = np.nan
    with pytest.raises(FeatureError, match="force: 1 NaN/inf values in 1 touches.*touch 5"):
        features(bad, "force")


# ---------------------------------------------------------------- cache
def test_cache_hit_computes_nothing(w, tmp_path, monkeypatch):
    X = cached_features(w, "force_temperature_contact_mic", tmp_path)
    np.testing.assert_array_equal(X, features(w, "force_temperature_contact_mic"))
    assert len(list(tmp_path.glob("*.npz"))) == 3  # one entry per part
    calls = []
    monkeypatch.setattr(F, "part_features", lambda *a: calls.append(a) or 1 / 0)
    for m in MODALITIES:  # every set is served from the three cached parts
        assert cached_features(w, m, tmp_path).shape[0] == len(w)
    assert calls == []


def test_mel_computed_once_for_all_sets(w, tmp_path, monkeypatch):
    n = []
    real = F.mel_db
    monkeypatch.setattr(F, "mel_db", lambda c: n.append(1) or real(c))
    for m in MODALITIES:
        cached_features(w, m, tmp_path)
    assert len(n) == 1


def test_key_depends_on_data_and_window(w, raw, tmp_path):
    cached_features(w, "temperature", tmp_path)
    cached_features(cut_windows(raw, 3.0, 0.2), "temperature", tmp_path)
    other = cut_windows(simulate(2, 3, seed=1), 4.0, 0.2)
    cached_features(other, "temperature", tmp_path)
    assert len(list(tmp_path.glob("temperature-*.npz"))) == 3


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage"])
def test_corrupt_entry_is_detected_deleted_and_rebuilt(w, tmp_path, damage):
    good = cached_features(w, "force", tmp_path)
    (path,) = tmp_path.glob("force-*.npz")
    data = bytearray(path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "flip":
        data[len(data) // 2] ^= 0xFF
    else:
        data = b"not an npz"
    path.write_bytes(bytes(data))
    assert load_arrays(path) is None and not path.exists()  # detected and deleted
    path.write_bytes(bytes(data))
    np.testing.assert_array_equal(cached_features(w, "force", tmp_path), good)  # rebuilt
    assert load_arrays(path) is not None


def test_checksum_catches_silent_change(tmp_path):
    p = tmp_path / "x.npz"
    save_arrays(p, {"X": np.arange(10, dtype=np.float32)})
    with np.load(p) as z:
        header = str(z["__header__"])
    np.savez(p, __header__=np.array(header), X=np.arange(10, dtype=np.float32)[::-1].copy())
    assert load_arrays(p) is None and not p.exists()


def test_writes_are_atomic(tmp_path, monkeypatch):
    p = tmp_path / "entry.npz"
    save_arrays(p, {"X": np.ones(5, np.float32)})

    def boom(src, dst):
        raise OSError("disk full")
    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        save_arrays(p, {"X": np.zeros(5, np.float32)})
    monkeypatch.undo()
    np.testing.assert_array_equal(load_arrays(p)[0]["X"], np.ones(5))  # old entry intact
    assert list(tmp_path.iterdir()) == [p]  # no temporary left behind


def test_parallel_writers_leave_one_whole_entry(tmp_path):
    X = np.random.default_rng(0).standard_normal((200, 300)).astype(np.float32)
    p = tmp_path / "shared.npz"
    threads = [threading.Thread(target=save_arrays, args=(p, {"X": X})) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_array_equal(load_arrays(p)[0]["X"], X)
    assert [q.name for q in tmp_path.iterdir()] == ["shared.npz"]


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600),
                                         (0o007, 0o660)])
def test_entries_follow_the_umask(tmp_path, umask, mode):
    """A cache shared by a group (umask 002) must be readable by it: not mkstemp's 0600."""
    old = os.umask(umask)
    try:
        save_arrays(tmp_path / "e.npz", {"X": np.ones(3, np.float32)})
    finally:
        os.umask(old)
    assert (tmp_path / "e.npz").stat().st_mode & 0o777 == mode


def test_feature_cache_files_follow_the_umask(w, tmp_path):
    old = os.umask(0o002)
    try:
        cached_features(w, "force", tmp_path)
    finally:
        os.umask(old)
    files = list(tmp_path.iterdir())
    assert files and all(f.stat().st_mode & 0o777 == 0o664 for f in files)
