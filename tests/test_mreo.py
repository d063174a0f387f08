"""The real-data loader: round trip, the Python 2 file format, and every error message."""
import pickle
import pickletools

import numpy as np
import pytest

from mrbench.data.materials import MATERIALS
from mrbench.data.mreo import MREODataError, dump_py2, export_mreo, file_name, load_mreo
from mrbench.data.simulator import simulate
from mrbench.data.windows import cut_windows

FT, MIC = 0.5, 0.05  # small windows keep fixtures tiny: 50 and 2400 points


@pytest.fixture(scope="module")
def windows():
    return cut_windows(simulate(objects_per_material=2, touches_per_object=3, seed=0), FT, MIC)


def _entry(n=3, n_ft=50, n_mic=2400, value=1.0):
    """One object's dict exactly as processdata.py writes it: lists of float lists plus
    lists of numpy time arrays."""
    t_ft, t_mic = np.linspace(-0.1, FT, n_ft), np.linspace(-MIC / 2, MIC / 2, n_mic)
    return dict(force0=[[value] * n_ft for _ in range(n)], force1=[[value] * n_ft] * n,
                temperature=[[50.0] * n_ft] * n, contact=[[0.5] * n_mic] * n,
                forceTime=[t_ft] * n, temperatureTime=[t_ft] * n, contactTime=[t_mic] * n,
                pressure0=[[600.0] * n_ft] * n, pressure1=[[600.0] * n_ft] * n,
                pressureTime=[t_ft] * n)


def _write_set(root, objects=2, **overrides):
    for m in MATERIALS:
        data = {f"{m}_thing{j}": _entry() for j in range(objects)}
        data.update(overrides.get(m, {}))
        dump_py2(data, root / file_name(m, FT, MIC))


def _load(root, **kw):
    kw.setdefault("objects_per_material", 2)
    return load_mreo(root, FT, MIC, **kw)


def test_file_name_matches_the_compact_set():
    assert file_name("metal", 4, 0.2) == "processed_0.1sbefore_metal_times_4.00_0.20.pkl"


def test_round_trip_gives_the_same_windows(windows, tmp_path):
    paths = export_mreo(windows, tmp_path)
    assert [p.name for p in paths] == [file_name(m, FT, MIC) for m in MATERIALS]
    back = _load(tmp_path, touches_per_object=3)
    for k in ("y", "groups", "force0", "force1", "temperature", "contact"):
        np.testing.assert_array_equal(getattr(back, k), getattr(windows, k), err_msg=k)
    assert back.source == "mreo" and back.ft_seconds == FT and back.mic_seconds == MIC


def test_export_is_protocol_2_python2_style(windows, tmp_path):
    export_mreo(windows, tmp_path)
    raw = (tmp_path / file_name("glass", FT, MIC)).read_bytes()
    assert raw[:2] == b"\x80\x02"  # protocol 2
    ops = {op.name for op, _, _ in pickletools.genops(raw)}
    assert "BINUNICODE" not in ops and "SHORT_BINSTRING" in ops  # Python 2 str, as the originals
    assert b"numpy.core.multiarray" in raw and b"numpy._core" not in raw
    with pytest.raises(UnicodeDecodeError):  # like the real files: latin1 is required
        pickle.loads(raw)
    d = pickle.loads(raw, encoding="latin1")
    entry = d["glass_wide_jar"]
    assert isinstance(entry["force0"], list) and isinstance(entry["force0"][0], list)
    assert isinstance(entry["force0"][0][0], float)
    assert isinstance(entry["forceTime"][0], np.ndarray)
    assert {"pressure0", "pressure1", "pressureTime"} <= set(entry)


def test_fixture_in_the_exact_format_loads(tmp_path):
    _write_set(tmp_path)
    w = _load(tmp_path, touches_per_object=3)
    assert len(w) == 6 * 2 * 3 and w.force0.shape == (36, 50) and w.contact.shape == (36, 2400)
    assert np.bincount(w.y).tolist() == [6] * 6 and w.force0.dtype == np.float32


def test_missing_file_names_it_and_the_root(tmp_path):
    _write_set(tmp_path)
    (tmp_path / file_name("wood", FT, MIC)).unlink()
    with pytest.raises(MREODataError) as e:
        _load(tmp_path)
    assert file_name("wood", FT, MIC) in str(e.value) and str(tmp_path) in str(e.value)


def test_missing_root(tmp_path):
    with pytest.raises(MREODataError, match="does not exist.*data.root"):
        _load(tmp_path / "nowhere")


def test_object_count_differs(tmp_path):
    _write_set(tmp_path, metal={"metal_extra": _entry()})
    with pytest.raises(MREODataError, match=r"object counts \{'metal': 3\}.*expected 2"):
        _load(tmp_path)
    with pytest.raises(MREODataError, match="different numbers of objects"):
        _load(tmp_path, objects_per_material=None)


def test_touch_count_differs(tmp_path):
    _write_set(tmp_path, glass={"glass_thing0": _entry(n=2)})
    with pytest.raises(MREODataError, match="2 interactions, expected 3"):
        _load(tmp_path, touches_per_object=3)


def test_ragged_signal(tmp_path):
    bad = _entry()
    bad["temperature"] = [[50.0] * 50, [50.0] * 49, [50.0] * 50]
    _write_set(tmp_path, fabric={"fabric_thing1": bad})
    with pytest.raises(MREODataError, match="'temperature' is ragged.*49, 50"):
        _load(tmp_path)


def test_empty_signal(tmp_path):
    bad = _entry()
    bad["contact"] = []
    _write_set(tmp_path, plastic={"plastic_thing0": bad})
    with pytest.raises(MREODataError, match="'contact' is empty"):
        _load(tmp_path)


def test_wrong_window_length(tmp_path):
    _write_set(tmp_path, wood={"wood_thing0": _entry(n_ft=400)})
    with pytest.raises(MREODataError, match="400 points per interaction.*gives 50"):
        _load(tmp_path)


def test_nan_and_inf(tmp_path):
    bad = _entry()
    bad["force1"] = [[1.0] * 50, [1.0] * 49 + [float("nan")], [float("inf")] * 50]
    _write_set(tmp_path, ceramic={"ceramic_thing0": bad})
    with pytest.raises(MREODataError, match="51 NaN/inf values.*interaction 1"):
        _load(tmp_path)


def test_lists_not_parallel(tmp_path):
    bad = _entry()
    bad["contactTime"] = bad["contactTime"][:2]
    _write_set(tmp_path, metal={"metal_thing0": bad})
    with pytest.raises(MREODataError, match="different lengths.*parallel"):
        _load(tmp_path)


def test_missing_keys(tmp_path):
    bad = _entry()
    del bad["forceTime"]
    _write_set(tmp_path, glass={"glass_thing1": bad})
    with pytest.raises(MREODataError, match=r"lacks keys \['forceTime'\]"):
        _load(tmp_path)


@pytest.mark.parametrize("payload, match", [
    ([1, 2, 3], "expected a non-empty dict.*got list"),
    ({}, "expected a non-empty dict.*empty"),
    ({"plastic_a": [1.0]}, "maps to list, expected a dict"),
])
def test_wrong_structure(tmp_path, payload, match):
    _write_set(tmp_path)
    dump_py2(payload, tmp_path / file_name("plastic", FT, MIC))
    with pytest.raises(MREODataError, match=match):
        _load(tmp_path)


def test_not_a_pickle(tmp_path):
    _write_set(tmp_path)
    (tmp_path / file_name("fabric", FT, MIC)).write_bytes(b"\x80\x02}q\x00(truncated")
    with pytest.raises(MREODataError, match="not a readable processed pickle"):
        _load(tmp_path)


def test_duplicate_object_names(tmp_path):
    _write_set(tmp_path, glass={"plastic_thing0": _entry()}, )
    with pytest.raises(MREODataError, match="appears in the plastic and glass files"):
        _load(tmp_path, objects_per_material=None)


def test_error_is_a_value_error():
    assert issubclass(MREODataError, ValueError)
