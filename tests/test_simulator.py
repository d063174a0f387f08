"""Physics-level properties of the embedded simulator, on a tiny set (2 objects x 3 touches)."""
import numpy as np
import pytest

from mrbench.data.materials import MATERIALS, OBJECT_SPECS, OBJECTS, SUBSTANCES
from mrbench.data.simulator import FORCE_HZ, MIC_HZ, TEMPERATURE_HZ, simulate


@pytest.fixture(scope="module")
def raw():
    return simulate(objects_per_material=2, touches_per_object=3, seed=0)


def _rows(raw, material):
    return raw.material == MATERIALS.index(material)


def _at(raw, times, values, t_after):
    """Value per touch at `t_after` s after contact (nearest sample)."""
    i = np.argmin(np.abs(times - (raw.contact_at[:, None] + t_after)), axis=1)
    return values[np.arange(len(values)), i]


def test_design_six_materials_twelve_objects():
    assert MATERIALS == ("plastic", "glass", "fabric", "metal", "wood", "ceramic")
    assert all(len(OBJECTS[m]) == 12 for m in MATERIALS)
    assert {"metal_frying_pan_teflon", "glass_wide_jar", "fabric_khaki_shorts"} <= set(OBJECT_SPECS)
    assert OBJECT_SPECS["plastic_water_bottle_full"].backing == "water"  # a look-alike
    assert OBJECT_SPECS["metal_frying_pan_teflon"].coating == "ptfe"


def test_shapes_size_and_labels(raw):
    n = 6 * 2 * 3
    assert len(raw) == n
    assert raw.force0.shape == raw.force1.shape == raw.force_time.shape
    assert raw.temperature.shape == raw.temperature_time.shape
    assert raw.contact.shape == raw.contact_time_stamps.shape
    assert raw.contact.dtype == np.float32 and raw.contact_time_stamps.dtype == np.float32
    assert np.bincount(raw.material).tolist() == [6] * 6
    assert len(set(raw.object)) == 12
    assert all(o.startswith(MATERIALS[m]) for o, m in zip(raw.object, raw.material))


def test_sampling_rates_and_irregular_mic_stamps(raw):
    assert np.median(np.diff(raw.force_time, axis=1)) == pytest.approx(1 / FORCE_HZ, rel=0.02)
    assert np.median(np.diff(raw.temperature_time, axis=1)) == pytest.approx(
        1 / TEMPERATURE_HZ, rel=0.02)
    d = np.diff(raw.contact_time_stamps.astype(np.float64), axis=1)
    assert np.all(d > 0)  # strictly increasing
    assert 1 / d.mean() == pytest.approx(MIC_HZ, rel=0.03)
    assert d.std() / d.mean() > 0.1  # host stamps are irregular


def test_recordings_cover_every_paper_window(raw):
    c = raw.contact_at
    assert np.all(raw.force_time[:, 0] <= c - 0.1) and np.all(raw.force_time[:, -1] >= c + 4)
    assert np.all(raw.temperature_time[:, 0] <= c - 0.1)
    assert np.all(raw.temperature_time[:, -1] >= c + 4)
    assert np.all(raw.contact_time_stamps[:, 0] <= c - 0.5)
    assert np.all(raw.contact_time_stamps[:, -1] >= c + 0.5)


def test_metal_draws_more_heat_than_fabric(raw):
    drop = 55 - _at(raw, raw.temperature_time, raw.temperature, 4.0)
    assert drop[_rows(raw, "metal")].mean() > 3 * drop[_rows(raw, "fabric")].mean()
    assert np.all(drop > 0)  # heat flows from the 55 C sensor into every object
    before = _at(raw, raw.temperature_time, raw.temperature, -0.09)
    assert np.allclose(before, 55, atol=0.8)  # reheated to the set point before each poke


def test_effusivity_order_of_substances():
    e = {k: s.effusivity for k, s in SUBSTANCES.items()}
    assert e["aluminium"] > e["soda_lime"] > e["pp"] > e["pine"] > e["cotton"] > e["fleece"]


def test_fabric_microphone_energy_lowest(raw):
    post = (raw.contact_time_stamps > raw.contact_at[:, None]) & (
        raw.contact_time_stamps < raw.contact_at[:, None] + 0.1)
    energy = np.array([np.var(raw.contact[i][post[i]]) for i in range(len(raw))])
    means = {m: energy[_rows(raw, m)].mean() for m in MATERIALS}
    assert min(means, key=means.get) == "fabric"
    assert means["metal"] > 10 * means["fabric"]
    assert np.all(np.abs(raw.contact) <= 2048)  # ADC full scale


def test_force_taxels_split_a_sensible_total(raw):
    total = _at(raw, raw.force_time, raw.force0 + raw.force1, 3.0)
    assert np.all((total > 1.0) & (total < 20.0))  # holding force of a few newtons
    f0 = _at(raw, raw.force_time, raw.force0, 3.0)
    assert np.all(f0 > -0.5) and np.all(f0 < total + 0.5)  # a share of the total, not more
    pre = _at(raw, raw.force_time, raw.force0 + raw.force1, -0.1)
    assert np.all(np.abs(pre) < 0.7)  # zeroed before contact
    soft = total[_rows(raw, "fabric")].mean()
    assert soft < total[_rows(raw, "glass")].mean()  # fabric is the compliant contact


def test_same_seed_identical_different_seed_differs(raw):
    again = simulate(objects_per_material=2, touches_per_object=3, seed=0)
    for name in ("force0", "temperature", "contact", "contact_time_stamps", "contact_at"):
        assert np.array_equal(getattr(raw, name), getattr(again, name)), name
    assert raw.fingerprint() == again.fingerprint()
    other = simulate(objects_per_material=2, touches_per_object=3, seed=1)
    assert not np.array_equal(raw.temperature, other.temperature)
    assert not np.array_equal(raw.contact, other.contact)
    assert raw.fingerprint() != other.fingerprint()


def test_objects_of_one_material_differ(raw):
    for m in MATERIALS:
        objs = list(dict.fromkeys(raw.object[_rows(raw, m)]))
        a, b = (raw.object == objs[0]), (raw.object == objs[1])
        drop_a = (55 - _at(raw, raw.temperature_time, raw.temperature, 4.0))[a].mean()
        drop_b = (55 - _at(raw, raw.temperature_time, raw.temperature, 4.0))[b].mean()
        force_a = _at(raw, raw.force_time, raw.force0, 3.0)[a].mean()
        force_b = _at(raw, raw.force_time, raw.force0, 3.0)[b].mean()
        assert abs(drop_a - drop_b) > 0.02 or abs(force_a - force_b) > 0.05, m


def test_size_is_configurable_and_checked():
    r = simulate(objects_per_material=1, touches_per_object=2, seed=3)
    assert len(r) == 12
    with pytest.raises(ValueError, match="objects_per_material"):
        simulate(objects_per_material=13, touches_per_object=1)
    with pytest.raises(ValueError, match="touches_per_object"):
        simulate(objects_per_material=1, touches_per_object=0)
