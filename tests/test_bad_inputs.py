"""Every bad input on the issue's list: the exit status, a message that names the problem and
the fix, and a results store left byte for byte as it was (it already holds a finished grid
point). Through the real command line, except the malformed-file cases below `CLI_FILE_CASES`:
those run `runner.run`, the call the command line makes, in this process (each is a data-layer
error the command line prints the same way; an interpreter per case cost ~10 s of imports)."""
from __future__ import annotations

import hashlib
import pickle
import sys
from pathlib import Path

import numpy as np
import pytest

from test_mreo import FT, MIC, _entry, _Payload, _write_set  # the real-format fixtures
from mrbench.data.materials import MATERIALS
from mrbench.data.mreo import dump_py2, file_name

MREO = ["data=mreo", "data.objects_per_material=2", f"ft_seconds={FT}", f"mic_seconds={MIC}"]


def _bad_set(root: Path, kind: str, marker: Path) -> None:
    """A folder of processed files with exactly one thing wrong."""
    root.mkdir(parents=True, exist_ok=True)
    if kind == "empty folder":
        return
    if kind == "missing signal key":
        e = _entry()
        del e["temperature"]
        _write_set(root, glass={"glass_thing0": e})
    elif kind == "NaN in a signal":
        e = _entry()
        e["force0"][1] = [float("nan")] * 50
        _write_set(root, glass={"glass_thing0": e})
    elif kind == "NaN in a time array":
        e = _entry()
        t = np.array(e["forceTime"][0])
        t[10] = np.nan
        e["forceTime"] = [t] * 3
        _write_set(root, metal={"metal_thing0": e})
    elif kind == "decreasing time array":
        e = _entry()
        e["forceTime"] = [np.array(e["forceTime"][0])[::-1]] * 3
        _write_set(root, wood={"wood_thing0": e})
    else:
        _write_set(root)
        target = root / file_name(MATERIALS[1], FT, MIC)
        if kind == "truncated pickle":
            target.write_bytes(target.read_bytes()[:200])
        elif kind == "pickle of the wrong structure":
            dump_py2([1, 2, 3], target)
        elif kind == "pickle that runs code":
            target.write_bytes(pickle.dumps({"glass_thing0": _Payload(__import__("os").system, f"touch {marker}")},
                                            protocol=2))


# (name, overrides or a data folder to build, exit status, words of the problem, words of the fix)
CASES = [
    ("labeled_pct=0", ["labeled_pct=0"], 2, "labeled_pct=0.0 is out of range", "e.g. labeled_pct=4"),
    ("labeled_pct=-5", ["labeled_pct=-5"], 2, "labeled_pct=-5.0 is out of range", "e.g. labeled_pct=4"),
    ("labeled_pct=101", ["labeled_pct=101"], 2, "labeled_pct=101.0 is out of range", "(0, 100]"),
    ("labeled_pct=abc", ["labeled_pct=abc"], 2, "labeled_pct=abc is not a number", "e.g. labeled_pct=4"),
    ("unknown model", ["model=nope"], 2, "unknown model 'nope'", "choose one of gan"),
    ("unknown modality", ["modality=smell"], 2, "unknown modality 'smell'", "choose one of contact_mic"),
    ("unknown protocol", ["protocol=xyz"], 2, "unknown protocol 'xyz'", "choose one of kfold, loo"),
    ("ft_seconds=0", ["ft_seconds=0"], 2, "ft_seconds=0.0 is outside the recordings", "0 < ft_seconds <= 4"),
    ("ft_seconds=5", ["ft_seconds=5"], 2, "ft_seconds=5.0 is outside the recordings", "0 < ft_seconds <= 4"),
    ("mic_seconds=2", ["mic_seconds=2"], 2, "mic_seconds=2.0 is outside the recordings", "0 < mic_seconds <= 1"),
    ("data=mreo without data.root", ["data=mreo"], 2, "data=mreo needs the folder", "data.root=/path/to/processed"),
    ("empty folder", "empty folder", 2, "no processed files", "download the processed set"),
    ("missing folder", "missing folder", 2, "does not exist", "data.root"),
    ("truncated pickle", "truncated pickle", 2, "truncated", "processed"),
    ("pickle of the wrong structure", "pickle of the wrong structure", 2, "dict", "processed"),
    ("missing signal key", "missing signal key", 2, "temperature", "processed"),
    ("NaN in a signal", "NaN in a signal", 2, "force0", "NaN"),
    ("NaN in a time array", "NaN in a time array", 2, "forceTime", "NaN"),
    ("decreasing time array", "decreasing time array", 2, "forceTime", "increasing"),
    ("pickle that runs code", "pickle that runs code", 2, "refused", "posix.system"),
    ("table-6 pool larger than the fold",  # the smoke profile caps pools; refused where it does not
     ["unlabeled_per_class=960", "labeled_pct=4", "profile.cap_unlabeled_pool=false"], 2, "unlabeled pool asks",
     "lower unlabeled_per_class"),
]


# Malformed-file cases that still go through a fresh interpreter and the command line.
CLI_FILE_CASES = ("empty folder", "pickle that runs code")


@pytest.fixture(scope="module")
def filled_store(tmp_path_factory, empty_store_file):
    """A store holding one finished grid point, and a snapshot of every byte in it."""
    import shutil
    import subprocess

    tmp = tmp_path_factory.mktemp("bad_inputs")
    (tmp / "mlruns").mkdir()
    shutil.copy(empty_store_file, tmp / "mlruns" / "mlflow.db")
    env = _env(tmp)
    r = subprocess.run([sys.executable, "-m", "mrbench", "profile=smoke", "model=svm", f"cache_dir={tmp}/cache",
                        f"hydra.run.dir={tmp}/out"], cwd=Path(__file__).resolve().parent.parent, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return tmp


def _env(tmp: Path) -> dict:
    import os

    env = dict(os.environ, MRBENCH_HOME=str(tmp), MLFLOW_TRACKING_URI=f"sqlite:///{tmp}/mlruns/mlflow.db")
    env.pop("MRBENCH_EXPERIMENT_ID", None)
    return env


def _snapshot(tmp: Path) -> dict[str, str]:
    return {str(p.relative_to(tmp)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted((tmp / "mlruns").rglob("*")) if p.is_file()}


@pytest.mark.parametrize("name, given, status, problem, fix", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused_with_problem_and_fix_and_the_store_untouched(filled_store, tmp_path, make_cfg,
                                                                           monkeypatch, name, given, status,
                                                                           problem, fix):
    import subprocess

    marker = tmp_path / "code_ran"
    if isinstance(given, str):
        root = tmp_path / "processed"
        if given != "missing folder":
            _bad_set(root, given, marker)
        overrides = [*MREO, f"data.root={root}"]
    else:
        overrides = given
    before = _snapshot(filled_store)
    if isinstance(given, str) and given not in CLI_FILE_CASES:
        message = _refused_in_process(filled_store, make_cfg, monkeypatch, overrides)
        assert problem.lower() in message.lower() and fix.lower() in message.lower(), message
        assert _snapshot(filled_store) == before, "the store changed"
        assert not marker.exists(), "a data file ran code"
        return
    r = subprocess.run([sys.executable, "-m", "mrbench", "profile=smoke", "model=svm",
                        f"cache_dir={filled_store}/cache", f"hydra.run.dir={tmp_path}/out", *overrides],
                       cwd=Path(__file__).resolve().parent.parent, env=_env(filled_store), capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == status, r.stderr[-2000:]
    assert problem.lower() in r.stderr.lower() and fix.lower() in r.stderr.lower(), r.stderr[-2000:]
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert _snapshot(filled_store) == before, "the store changed"
    assert not marker.exists(), "a data file ran code"


def _refused_in_process(store_home: Path, make_cfg, monkeypatch, overrides: list[str]) -> str:
    """What the command line would print after `mrbench: error:`: the run must raise one of the
    errors it turns into that line and exit status 2 (`mrbench.__main__._user_errors`)."""
    from mrbench import runner
    from mrbench.__main__ import _user_errors

    for k, v in _env(store_home).items():
        monkeypatch.setenv(k, v)
    monkeypatch.delenv("MRBENCH_EXPERIMENT_ID", raising=False)
    with pytest.raises(Exception) as caught:
        runner.run(make_cfg("model=svm", *overrides), model_name="svm")
    assert isinstance(caught.value, _user_errors()), f"{type(caught.value).__name__}: {caught.value}"
    return str(caught.value)
