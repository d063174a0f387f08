"""The raw -> processed windowing, against hand-computed cases."""
import numpy as np
import pytest

from mrbench.data.simulator import RawRecordings, simulate
from mrbench.data.windows import cut_windows, interp_rows, n_points


def _raw(contact_at=1.0, n=2):
    """Linear ramps on known clocks: every interpolated value is computable by hand."""
    tf = np.tile(np.arange(0, 6.0, 0.04), (n, 1))  # 25 Hz
    tt = np.tile(np.arange(0, 6.0, 0.01), (n, 1))  # 100 Hz
    tm = np.tile(np.cumsum(np.r_[0.4, np.tile([1 / 20000, 2 / 20000], 20000)]), (n, 1))
    return RawRecordings(
        material=np.arange(n), object=np.array([f"o{i}" for i in range(n)]),
        touch=np.zeros(n, int), force_time=tf, force0=(2 * tf).astype(np.float32),
        force1=(3 - tf).astype(np.float32), temperature_time=tt,
        temperature=(55 - tt).astype(np.float32), contact_time_stamps=tm.astype(np.float32),
        contact=(1000 * tm).astype(np.float32), contact_at=np.full(n, contact_at), seed=0,
        objects_per_material=1, touches_per_object=1)


def test_points_and_grid_by_hand():
    w = cut_windows(_raw(contact_at=1.0), ft_seconds=4.0, mic_seconds=0.2)
    assert w.force0.shape == (2, 400) and w.contact.shape == (2, 9600)
    grid = np.linspace(0.9, 5.0, 400)  # 0.1 s before contact to 4 s after
    np.testing.assert_allclose(w.force0[0], 2 * grid, rtol=1e-6)
    np.testing.assert_allclose(w.force1[1], 3 - grid, rtol=1e-6)
    np.testing.assert_allclose(w.temperature[0], 55 - grid, rtol=1e-6)
    mic_grid = np.linspace(0.9, 1.1, 9600)  # centred on contact
    np.testing.assert_allclose(w.contact[0], 1000 * mic_grid, rtol=1e-5)
    assert w.force0.dtype == np.float32 and w.y.dtype == np.int64
    assert list(w.groups) == ["o0", "o1"]


def test_linear_interpolation_between_samples():
    xp = np.array([[0.0, 1.0, 3.0], [10.0, 11.0, 12.0]])
    fp = np.array([[0.0, 10.0, 30.0], [5.0, 7.0, 3.0]], np.float32)
    x = np.array([[0.5, 2.0], [10.25, 11.5]])
    np.testing.assert_allclose(interp_rows(x, xp, fp), [[5.0, 20.0], [5.5, 5.0]])


@pytest.mark.parametrize("ft, mic, n_ft, n_mic", [(0.1, 0.05, 10, 2400), (0.5, 0.3, 50, 14400),
                                                  (3.0, 0.7, 300, 33600), (4.0, 1.0, 400, 48000)])
def test_every_paper_duration(ft, mic, n_ft, n_mic):
    assert n_points(ft, 100) == n_ft and n_points(mic, 48000) == n_mic
    w = cut_windows(_raw(), ft, mic)
    assert w.temperature.shape[1] == n_ft and w.contact.shape[1] == n_mic
    np.testing.assert_allclose(w.temperature[0, [0, -1]], [55 - 0.9, 55 - 1 - ft], rtol=1e-6)


def test_window_longer_than_recording_is_a_clear_error():
    with pytest.raises(ValueError, match="longer than its recording"):
        cut_windows(_raw(contact_at=1.0), ft_seconds=5.5)  # force ends at 5.96 s
    with pytest.raises(ValueError, match="contact.*longer than its recording"):
        cut_windows(_raw(contact_at=1.0), mic_seconds=2.0)
    with pytest.raises(ValueError, match="positive"):
        cut_windows(_raw(), ft_seconds=0)


def test_simulated_windows_start_near_set_point():
    w = cut_windows(simulate(1, 2, seed=0), 4.0, 0.2)
    assert np.allclose(w.temperature[:, 0], 55, atol=0.8)
    assert np.all(np.abs(w.force0[:, 0]) < 0.5)
    assert len(w.fingerprint) == 20
    assert w.fingerprint == cut_windows(simulate(1, 2, seed=0), 4.0, 0.2).fingerprint
    assert w.fingerprint != cut_windows(simulate(1, 2, seed=0), 3.0, 0.2).fingerprint
