"""`python -m mrbench.data` subcommands on a tiny simulated set."""
import json
import subprocess
import sys

import pytest

from mrbench.data.__main__ import main
from mrbench.data.mreo import load_mreo
from mrbench.data.sources import clear_memo, load_windows

TINY = ["--objects-per-material", "2", "--touches-per-object", "3", "--seed", "0"]


def test_help_lists_subcommands():
    out = subprocess.run([sys.executable, "-m", "mrbench.data", "--help"], capture_output=True,
                         text=True, check=True).stdout
    for cmd in ("summary", "plot", "export", "calibrate"):
        assert cmd in out


def test_summary(capsys):
    assert main(["summary", *TINY]) == 0
    out = capsys.readouterr().out
    assert "36 touches, 12 objects" in out and "400 points" in out and "9600 points" in out
    for m in ("plastic", "glass", "fabric", "metal", "wood", "ceramic"):
        assert m in out


def test_plot_writes_pngs(tmp_path, capsys):
    assert main(["plot", *TINY, "--out", str(tmp_path)]) == 0
    for name in ("data_force_temperature.png", "data_mel_spectrograms.png"):
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"


def test_export_then_load(tmp_path, capsys):
    assert main(["export", str(tmp_path / "mreo"), *TINY, "--ft-seconds", "1",
                 "--mic-seconds", "0.1"]) == 0
    back = load_mreo(tmp_path / "mreo", 1.0, 0.1, objects_per_material=2)
    sim = load_windows(objects_per_material=2, touches_per_object=3, ft_seconds=1.0,
                       mic_seconds=0.1)
    assert (back.contact == sim.contact).all() and list(back.groups) == list(sim.groups)
    assert main(["summary", "--source", "mreo", "--root", str(tmp_path / "mreo"),
                 "--objects-per-material", "2", "--ft-seconds", "1", "--mic-seconds",
                 "0.1"]) == 0
    assert "source mreo" in capsys.readouterr().out


def test_calibrate_tiny(tmp_path, capsys):
    out = tmp_path / "cal.json"
    assert main(["calibrate", *TINY, "--modalities", "force_temperature", "temperature",
                 "--loo-per-material", "1", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["protocol"], r["modality"]) for r in rows] == [
        ("kfold6", "force_temperature"), ("kfold6", "temperature"), ("loo", "force_temperature")]
    assert rows[0]["n_folds"] == 6 and rows[2]["n_folds"] == 6
    # well above chance (16.7 % over six materials) even on 36 touches: 89, 64, 61 % when written
    assert all(40 < r["accuracy"] <= 100 for r in rows), [r["accuracy"] for r in rows]


def test_bad_source_root_is_a_clear_error(tmp_path, capsys):
    assert main(["summary", "--source", "mreo", "--root", str(tmp_path / "none")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_load_windows_memo_and_disk_cache(tmp_path):
    clear_memo()
    a = load_windows(objects_per_material=1, touches_per_object=2, cache_dir=tmp_path)
    assert load_windows(objects_per_material=1, touches_per_object=2, cache_dir=tmp_path) is a
    assert len(list(tmp_path.glob("windows-sim-*.npz"))) == 1
    clear_memo()  # a new process: served from disk, same content and fingerprint
    b = load_windows(objects_per_material=1, touches_per_object=2, cache_dir=tmp_path)
    assert b is not a and b.fingerprint == a.fingerprint and (b.contact == a.contact).all()
    with pytest.raises(ValueError, match="unknown data source"):
        load_windows("nope")
    with pytest.raises(ValueError, match="data.root"):
        load_windows("mreo")


def test_features_builds_the_cache(tmp_path, capsys):
    assert main(["features", *TINY, "--cache-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "force_temperature_contact_mic" in out and "36 x   3632" in out
    assert len(list(tmp_path.glob("*.npz"))) == 4  # three feature parts + the windows
