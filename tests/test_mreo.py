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
    for opm in (2, None):  # uneven across materials: no setting accepts it, and it says so
        with pytest.raises(MREODataError, match=r"different numbers of objects .*'metal': 3"
                           r".*no setting accepts this"):
            _load(tmp_path, objects_per_material=opm)


def test_touch_count_differs(tmp_path):
    _write_set(tmp_path, glass={"glass_thing0": _entry(n=2)})
    with pytest.raises(MREODataError, match="2 interactions, expected 3.*touches_per_object=null"):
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


# ---------------------------------------------------------------- files from elsewhere
import os  # noqa: E402
import re  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from mrbench.data import safe_pickle  # noqa: E402
from mrbench.data.mreo import TIME_KEYS, UnsafePickleError  # noqa: E402


class _Payload:
    """What a malicious file holds: unpickling it calls `fn(*args)`."""

    def __init__(self, fn, *args):
        self.fn, self.args = fn, args

    def __reduce__(self):
        return self.fn, self.args


def _payloads(marker: Path):
    cmd = f"touch {marker}"
    return {
        "os.system": _Payload(os.system, cmd),
        "subprocess.call": _Payload(subprocess.call, ["touch", str(marker)]),
        "subprocess.Popen": _Payload(subprocess.Popen, ["touch", str(marker)]),
        "builtins.exec": _Payload(exec, f"open({str(marker)!r}, 'w').close()"),
    }


@pytest.mark.parametrize("kind", ["os.system", "subprocess.call", "subprocess.Popen",
                                  "builtins.exec"])
@pytest.mark.parametrize("where", ["whole file", "inside an object"])
def test_code_in_a_pickle_is_refused_before_it_runs(tmp_path, kind, where):
    marker = tmp_path / "pwned"
    payload = _payloads(marker)[kind]
    _write_set(tmp_path)
    path = tmp_path / file_name("metal", FT, MIC)
    if where == "whole file":
        data = payload
    else:  # a genuine-looking file with the payload hidden in one signal list
        entry = _entry()
        entry["force0"] = [entry["force0"][0], payload, entry["force0"][2]]
        data = {"metal_thing0": entry, "metal_thing1": _entry()}
    raw = pickle.dumps(data, protocol=2)
    path.write_bytes(raw)
    # the global as the file spells it (protocol 2 writes subprocess.call as commands.call)
    named = next(a for op, a, _ in pickletools.genops(raw) if op.name == "GLOBAL"
                 and not a.startswith("numpy")).replace(" ", ".")
    with pytest.raises(UnsafePickleError) as e:
        _load(tmp_path, touches_per_object=3)
    msg = str(e.value)
    assert str(path) in msg and f"references {named}," in msg
    assert "re-download" in msg and isinstance(e.value, MREODataError)
    assert not marker.exists()


def test_refused_file_through_the_data_cli(tmp_path):
    marker = tmp_path / "pwned"
    _write_set(tmp_path)
    path = tmp_path / file_name("wood", FT, MIC)
    path.write_bytes(pickle.dumps(_payloads(marker)["os.system"], protocol=2))
    r = subprocess.run([sys.executable, "-m", "mrbench.data", "summary", "--source", "mreo",
                        "--root", str(tmp_path), "--objects-per-material", "2",
                        "--ft-seconds", str(FT), "--mic-seconds", str(MIC)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "refused to load" in r.stderr and path.name in r.stderr and ".system" in r.stderr
    assert not marker.exists()


def test_refusal_imports_nothing(monkeypatch):
    """The check comes before the import: a module named by a file is never imported."""
    raw = b"\x80\x02cmrbench_not_imported_module\nboom\nq\x00)Rq\x01."
    monkeypatch.delitem(sys.modules, "mrbench_not_imported_module", raising=False)
    with pytest.raises(safe_pickle.RefusedGlobal, match="mrbench_not_imported_module.boom"):
        safe_pickle.loads(raw)
    assert "mrbench_not_imported_module" not in sys.modules


def _same(a, b):
    assert type(a) is type(b)
    if isinstance(a, dict):
        assert list(a) == list(b)
        for k in a:
            _same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _same(x, y)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    else:
        assert a == b or (a != a and b != b)


def test_own_export_loads_bit_for_bit_with_the_safe_loader(windows, tmp_path):
    for path in export_mreo(windows, tmp_path):
        raw = path.read_bytes()
        _same(safe_pickle.loads(raw), pickle.loads(raw, encoding="latin1"))


def test_numpy_pickles_of_both_numpy_generations_load():
    arrays = {"f": np.linspace(0, 1, 7), "i": np.arange(5, dtype=np.int32),
              "s": np.float64(1.5), "u": np.array(["ab", "c"]), "2d": np.eye(3, dtype=np.float32)}
    for proto in (2, 3, 4, 5):  # this numpy (numpy._core...), every protocol
        raw = pickle.dumps(arrays, protocol=proto)
        _same(safe_pickle.loads(raw), pickle.loads(raw))
    raw = pickle.dumps(arrays, protocol=2)  # numpy 1.x spelling of the same globals
    old = raw.replace(b"numpy._core.", b"numpy.core.")
    assert old != raw and b"numpy._core" not in old
    _same(safe_pickle.loads(old), arrays)


# numpy 1.x on Python 2, as it writes `[np.array([0., .5, 1.]), np.float64(1.5)]` with
# protocol 2: GLOBAL opcodes for numpy.core.multiarray._reconstruct / scalar, dtype('f8', 0, 1)
# with ints for bools, the array buffer as a Python 2 str (SHORT_BINSTRING).
_PY2_NUMPY = (
    b"\x80\x02]q\x00(cnumpy.core.multiarray\n_reconstruct\nq\x01cnumpy\nndarray\nq\x02K\x00"
    b"\x85q\x03U\x01bq\x04\x87q\x05Rq\x06(K\x01K\x03\x85q\x07cnumpy\ndtype\nq\x08U\x02f8K\x00"
    b"K\x01\x87q\tRq\n(K\x03U\x01<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tq\x0bb\x89U\x18"
    b"\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xe0?\x00\x00\x00\x00\x00\x00"
    b"\xf0?q\x0ctq\rbcnumpy.core.multiarray\nscalar\nq\x0eh\x08U\x02f8K\x00K\x01\x87Rq\x0f(K"
    b"\x03U\x01<NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00tbU\x08\x00\x00\x00\x00\x00\x00\xf8?"
    b"\x86Rq\x10e.")


def test_python2_numpy_bytes_load():
    got = safe_pickle.loads(_PY2_NUMPY)
    want = pickle.loads(_PY2_NUMPY, encoding="latin1")
    _same(got, want)
    assert got[0].tolist() == [0.0, 0.5, 1.0] and got[0].dtype == np.float64
    assert got[1] == 1.5 and isinstance(got[1], np.float64)


# Written by CPython 2.7.18: pickle.dumps(D, 2) of
# D = {'plastic_a': {'force0': [[1.5, -2.25e-3], [0.0, 3.0]], 'name': 'caf\xe9',
#      'u': u'\u00e9t\u00e9', 'n': 7, 'big': 12345678901234567890L, 'neg': -5L, 'f': 0.1,
#      'flag': True, 'none': None, 't': (1, 'x')}}
_PY2_SOURCE = (
    "{'plastic_a': {'force0': [[1.5, -2.25e-3], [0.0, 3.0]], 'name': 'caf\\xe9', "
    "'u': u'\\u00e9t\\u00e9', 'n': 7, 'big': 12345678901234567890L, 'neg': -5L, 'f': 0.1, "
    "'flag': True, 'none': None, 't': (1, 'x')}}")
_PY2_BYTES = (
    b'\x80\x02}q\x00U\tplastic_aq\x01}q\x02(U\x04flagq\x03\x88U\x01fq\x04G?\xb9\x99\x99\x99'
    b'\x99\x99\x9aU\x01uq\x05X\x05\x00\x00\x00\xc3\xa9t\xc3\xa9q\x06U\x06force0q\x07]q\x08(]'
    b'q\t(G?\xf8\x00\x00\x00\x00\x00\x00G\xbfbn\x97\x8dO\xdf;e]q\n(G\x00\x00\x00\x00\x00\x00'
    b'\x00\x00G@\x08\x00\x00\x00\x00\x00\x00eeU\x03negq\x0b\x8a\x01\xfbU\x03bigq\x0c\x8a\t'
    b'\xd2\n\x1f\xeb\x8c\xa9T\xab\x00U\x01tq\rK\x01U\x01xq\x0e\x86q\x0fU\x01nq\x10K\x07U'
    b'\x04noneq\x11NU\x04nameq\x12U\x04caf\xe9q\x13us.')
_PY2_VALUE = {"plastic_a": {"force0": [[1.5, -2.25e-3], [0.0, 3.0]], "name": "caf\xe9",
                            "u": "\u00e9t\u00e9", "n": 7, "big": 12345678901234567890,
                            "neg": -5, "f": 0.1, "flag": True, "none": None, "t": (1, "x")}}
PY2 = Path.home() / ".pyenv/versions/2.7.18/bin/python"


def test_genuine_python2_pickle_embedded():
    got = safe_pickle.loads(_PY2_BYTES)
    _same(got, pickle.loads(_PY2_BYTES, encoding="latin1"))
    assert got == _PY2_VALUE


@pytest.mark.skipif(not PY2.exists(), reason="no Python 2.7 (pyenv 2.7.18)")
@pytest.mark.parametrize("proto", [0, 1, 2])
def test_genuine_python2_pickle_live(proto):
    code = f"import pickle, sys; sys.stdout.write(pickle.dumps({_PY2_SOURCE}, {proto}))"
    raw = subprocess.run([str(PY2), "-c", code], capture_output=True, check=True,
                         timeout=60).stdout
    if proto == 2:
        assert raw == _PY2_BYTES
    assert safe_pickle.loads(raw) == _PY2_VALUE == pickle.loads(raw, encoding="latin1")


# ---------------------------------------------------------------- input checks
def test_truncated_pickle(windows, tmp_path):
    export_mreo(windows, tmp_path)
    path = tmp_path / file_name("glass", FT, MIC)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(MREODataError, match=f"{path.name}: not a readable processed pickle "
                       r"\(.*(EOF|truncated|UnpicklingError).*Re-download"):
        _load(tmp_path, touches_per_object=3)


def test_missing_signal_key(tmp_path):
    bad = _entry()
    del bad["force1"]
    _write_set(tmp_path, wood={"wood_thing1": bad})
    with pytest.raises(MREODataError, match=r"wood.*'wood_thing1' lacks keys \['force1'\].*"
                       "Re-create the file"):
        _load(tmp_path)


def test_time_key_not_a_list(tmp_path):
    bad = _entry()
    bad["temperatureTime"] = 3.0
    _write_set(tmp_path, glass={"glass_thing0": bad})
    with pytest.raises(MREODataError, match="'temperatureTime' is a float, expected a list"):
        _load(tmp_path)


@pytest.mark.parametrize("key", ["forceTime", "temperatureTime", "contactTime"])
def test_nan_in_a_time_array(tmp_path, key):
    bad = _entry()
    t = [a.copy() for a in bad[key]]
    t[1][7] = np.nan
    bad[key] = t
    _write_set(tmp_path, fabric={"fabric_thing1": bad})
    with pytest.raises(MREODataError) as e:
        _load(tmp_path)
    msg = str(e.value)
    assert file_name("fabric", FT, MIC) in msg and "'fabric_thing1'" in msg and repr(key) in msg
    assert "1 NaN/inf time stamps (first in interaction 1)" in msg and "Re-create" in msg


@pytest.mark.parametrize("key", ["forceTime", "contactTime"])
def test_decreasing_time_array(tmp_path, key):
    bad = _entry()
    t = [a.copy() for a in bad[key]]
    t[2][10], t[2][11] = t[2][11], t[2][10]
    bad[key] = t
    _write_set(tmp_path, plastic={"plastic_thing1": bad})
    with pytest.raises(MREODataError, match=rf"'plastic_thing1', '{key}': times are not strictly "
                       r"increasing \(1 interactions; first interaction 2.*Re-create"):
        _load(tmp_path)


def test_constant_time_array_is_not_increasing(tmp_path):
    bad = _entry()
    bad["forceTime"] = [np.zeros(50)] * 3
    _write_set(tmp_path, metal={"metal_thing0": bad})
    with pytest.raises(MREODataError, match="not strictly increasing"):
        _load(tmp_path)


def test_time_array_of_another_window(tmp_path):
    bad = _entry()
    bad["forceTime"] = [np.linspace(-0.1, 4.0, 50)] * 3  # 4 s of times on a 0.5 s file
    _write_set(tmp_path, ceramic={"ceramic_thing1": bad})
    with pytest.raises(MREODataError, match=r"'forceTime': interaction 0 spans 4.1000 s, but "
                       r"this window setting covers 0.6000 s.*another window setting"):
        _load(tmp_path)


def test_time_array_length_differs_from_its_signal(tmp_path):
    bad = _entry()
    bad["contactTime"] = [np.linspace(-MIC / 2, MIC / 2, 2000)] * 3
    _write_set(tmp_path, wood={"wood_thing0": bad})
    with pytest.raises(MREODataError, match="'contactTime', interaction 0: 2000 time stamps "
                       "for 2400 signal points"):
        _load(tmp_path)


def test_absolute_clock_times_are_accepted(tmp_path):
    """Only the span is checked: times on the recording's own clock (ROS stamps) pass."""
    e = _entry()
    for k in TIME_KEYS:
        e[k] = [a + 1.5e9 for a in e[k]]
    _write_set(tmp_path, metal={"metal_thing0": e})
    assert len(_load(tmp_path, touches_per_object=3)) == 36


def test_errors_reach_callers_through_load_windows(tmp_path):
    from mrbench.data.sources import clear_memo, load_windows

    bad = _entry()
    bad["forceTime"] = [a[::-1].copy() for a in bad["forceTime"]]
    _write_set(tmp_path, glass={"glass_thing0": bad})
    clear_memo()
    with pytest.raises(MREODataError, match="not strictly increasing"):
        load_windows("mreo", root=tmp_path, ft_seconds=FT, mic_seconds=MIC,
                     objects_per_material=2, touches_per_object=3)


# ---------------------------------------------------------------- every printed fix works
def _override(msg: str, key: str) -> str:
    m = re.search(rf"data\.{key}=(\w+)", msg)
    assert m, msg
    return m.group(1)


def _value(v: str):
    return None if v == "null" else int(v)


def test_touch_count_fix_same_count_everywhere(tmp_path):
    for m in MATERIALS:
        dump_py2({f"{m}_thing{j}": _entry(n=4) for j in range(2)}, tmp_path / file_name(m, FT, MIC))
    with pytest.raises(MREODataError) as e:
        _load(tmp_path, touches_per_object=100)
    v = _override(str(e.value), "touches_per_object")
    assert v == "4"
    assert len(_load(tmp_path, touches_per_object=_value(v))) == 6 * 2 * 4


def test_touch_count_fix_uneven_counts(tmp_path, make_cfg):
    from mrbench.data.sources import clear_memo, load_windows

    _write_set(tmp_path, glass={"glass_thing0": _entry(n=2)})
    with pytest.raises(MREODataError) as e:
        _load(tmp_path, touches_per_object=100)
    v = _override(str(e.value), "touches_per_object")
    assert v == "null"
    # the override is accepted by the schema (it used to fail: "is not Optional") ...
    cfg = make_cfg("data=mreo", f"data.root={tmp_path}", f"data.touches_per_object={v}")
    assert cfg.data.touches_per_object is None
    # ... and the loader takes it
    clear_memo()
    w = load_windows("mreo", root=cfg.data.root, ft_seconds=FT, mic_seconds=MIC,
                     objects_per_material=2, touches_per_object=cfg.data.touches_per_object)
    assert len(w) == 6 * 2 * 3 - 1


def test_object_count_fix(tmp_path, make_cfg):
    from mrbench.data.__main__ import main

    _write_set(tmp_path, objects=3)
    with pytest.raises(MREODataError) as e:
        _load(tmp_path, objects_per_material=12)
    msg = str(e.value)
    v = _override(msg, "objects_per_material")
    assert v == "3"
    assert len(_load(tmp_path, objects_per_material=_value(v), touches_per_object=3)) == 54
    cfg = make_cfg("data=mreo", f"data.root={tmp_path}", f"data.objects_per_material={v}",
                   "data.touches_per_object=null")
    assert cfg.data.objects_per_material == 3 and cfg.data.touches_per_object is None
    assert len(_load(tmp_path, objects_per_material=None)) == 54  # null accepts it as well
    # the data tool's spelling of the same fix
    flag = re.search(r"--objects-per-material (\d+)", msg).group(1)
    argv = ["summary", "--source", "mreo", "--root", str(tmp_path), "--ft-seconds", str(FT),
            "--mic-seconds", str(MIC)]
    assert main(argv) == 2
    assert main(argv + ["--objects-per-material", flag]) == 0


def test_missing_root_fix(tmp_path):
    _write_set(tmp_path)
    with pytest.raises(MREODataError, match="Point data.root at the folder"):
        _load(tmp_path / "nowhere")
    assert len(_load(tmp_path, touches_per_object=3)) == 36


def test_missing_file_fix_choose_a_present_window(tmp_path):
    _write_set(tmp_path)
    with pytest.raises(MREODataError) as e:
        load_mreo(tmp_path, 4.0, 0.2, objects_per_material=2)
    found = re.search(r"_times_([\d.]+)_([\d.]+)\.pkl", str(e.value).split("Found:")[1])
    assert "choose a window setting that is present" in str(e.value)
    w = load_mreo(tmp_path, float(found.group(1)), float(found.group(2)), objects_per_material=2)
    assert len(w) == 36


def test_unreadable_file_fix_export(tmp_path):
    from mrbench.data.__main__ import main

    _write_set(tmp_path)
    (tmp_path / file_name("fabric", FT, MIC)).write_bytes(b"\x80\x02}q\x00(truncated")
    with pytest.raises(MREODataError, match=r"`python -m mrbench.data export`"):
        _load(tmp_path)
    assert main(["export", str(tmp_path), "--objects-per-material", "2", "--touches-per-object",
                 "3", "--ft-seconds", str(FT), "--mic-seconds", str(MIC)]) == 0
    assert len(_load(tmp_path, touches_per_object=3)) == 36


def test_unsafe_file_fix_export(tmp_path):
    from mrbench.data.__main__ import main

    marker = tmp_path / "pwned"
    _write_set(tmp_path)
    (tmp_path / file_name("metal", FT, MIC)).write_bytes(
        pickle.dumps(_payloads(marker)["os.system"], protocol=2))
    with pytest.raises(UnsafePickleError, match=r"`python -m mrbench.data export`"):
        _load(tmp_path)
    assert main(["export", str(tmp_path), "--objects-per-material", "2", "--touches-per-object",
                 "3", "--ft-seconds", str(FT), "--mic-seconds", str(MIC)]) == 0
    assert len(_load(tmp_path, touches_per_object=3)) == 36 and not marker.exists()


def test_mreo_without_root_fix(tmp_path, make_cfg):
    from mrbench.data.sources import clear_memo, load_windows

    with pytest.raises(ValueError, match=r"data=mreo data.root=DIR"):
        load_windows("mreo")
    _write_set(tmp_path)
    cfg = make_cfg("data=mreo", f"data.root={tmp_path}")
    clear_memo()
    assert len(load_windows(cfg.data.source, root=cfg.data.root, ft_seconds=FT, mic_seconds=MIC,
                            objects_per_material=2, touches_per_object=3)) == 36


def test_simulated_needs_counts_fix(make_cfg):
    from mrbench.data.sources import clear_memo, load_windows

    with pytest.raises(ValueError) as e:
        load_windows(objects_per_material=None, touches_per_object=3)
    a, b = re.findall(r"data\.(objects_per_material|touches_per_object)", str(e.value))
    assert (a, b) == ("objects_per_material", "touches_per_object") and "12 and 100" in str(e.value)
    clear_memo()
    assert len(load_windows(objects_per_material=2, touches_per_object=3, ft_seconds=FT,
                            mic_seconds=MIC)) == 36


def test_window_longer_than_recording_fix():
    """cut_windows says: use a shorter window; a shorter one then works."""
    from types import SimpleNamespace

    t = np.tile(np.arange(0, 1.0, 0.01), (2, 1))  # 1 s recorded, contact at 0.2 s
    tm = np.tile(np.arange(0, 1.0, 1 / 48000), (2, 1))
    raw = SimpleNamespace(contact_at=[0.2, 0.2], force_time=t, force0=t * 0, force1=t * 0,
                          temperature_time=t, temperature=t * 0 + 30, contact_time_stamps=tm,
                          contact=tm * 0, material=[0, 1], object=["a", "b"])
    with pytest.raises(ValueError, match="Use a shorter window"):
        cut_windows(raw, 4.0, MIC)
    assert cut_windows(raw, 0.5, MIC).force0.shape == (2, 50)


def test_touches_null_through_the_runner(tmp_path, make_cfg):
    from mrbench.config import validate
    from mrbench.runner import load_features

    _write_set(tmp_path, glass={"glass_thing0": _entry(n=2)})
    cfg = make_cfg("data=mreo", f"data.root={tmp_path}", "data.objects_per_material=2",
                   "data.touches_per_object=null", f"ft_seconds={FT}", f"mic_seconds={MIC}",
                   "modality=force")
    validate(cfg)
    windows, X = load_features(cfg)
    assert len(windows) == 35


def test_codecs_encode_only_rebuilds_latin1_bytes():
    assert safe_pickle.loads(pickle.dumps(b"\x00\xffab", protocol=2)) == b"\x00\xffab"
    raw = pickle.dumps(b"ab", protocol=2).replace(b"latin1", b"rot_13")
    with pytest.raises(pickle.UnpicklingError, match="codec 'rot_13'"):
        safe_pickle.loads(raw)


def test_grid_between_recorded_samples_is_accepted(tmp_path):
    """The authors span the grid between the first and last recorded samples inside the
    window: at 25 Hz force that starts and ends up to one sample (0.04 s) inside it."""
    e = _entry()
    e["forceTime"] = [np.linspace(-0.1 + 0.039, FT - 0.039, 50)] * 3
    e["contactTime"] = [np.linspace(-MIC / 2 + 2.8e-5, MIC / 2 - 2.8e-5, 2400)] * 3
    _write_set(tmp_path, wood={"wood_thing0": e})
    assert len(_load(tmp_path, touches_per_object=3)) == 36
