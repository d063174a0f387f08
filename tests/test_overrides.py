"""One reading of command-line overrides (mrbench/overrides.py), Hydra's own, for every caller."""
import pytest

from mrbench import overrides
from mrbench.make_tables import _config_overrides, _device_of
from mrbench.runner import model_overrides
from mrbench.tables_eta import launcher_workers


def test_keys_drop_every_prefix():
    assert overrides.keys(["a=1", "+b.c=2", "++d=3", "~e", "~f=4", "hydra/launcher=joblib"]) == [
        "a", "b.c", "d", "e", "f", "hydra/launcher"]


def test_value_of_is_the_last_setting_as_the_command_line_reads():
    assert overrides.value_of(["device=cpu", "++device=cuda:0"], "device") == "cuda:0"
    assert overrides.value_of(["device='cuda:1'"], "device") == "cuda:1"  # quotes are Hydra's, not the value's
    assert overrides.value_of(["x=a", "~x"], "x") is None  # deleted: the config's own default
    assert overrides.value_of(["labeled_pct=4,8"], "labeled_pct") is None  # a sweep has no one value
    assert overrides.value_of(["model.flag=true", "n=4"], "model.flag") == "true"
    assert overrides.value_of(["n=4"], "m") is None


def test_a_bad_override_names_itself_and_the_forms():
    with pytest.raises(ValueError, match=r"'model\.epochs=\[1'.*key=value.*~key"):
        overrides.keys(["model.epochs=[1"])


def test_callers_agree_on_prefixes():
    line = ["+model.width=8", "~model.epochs", "++model.precision=float32", "model=gan", "model.original=/x"]
    assert model_overrides(line) == {"width", "epochs", "precision", "original"}
    assert model_overrides(["model.a.b=1", "modelx.c=1", "profile.model_params.gan.epochs=3"]) == set()
    assert _device_of(["++device='cuda:0'"]) == "cuda:0"
    assert _device_of(["~device"]) == "auto"
    assert launcher_workers(["hydra/launcher=joblib", "++hydra.launcher.n_jobs=3"]) == 3
    assert launcher_workers(["hydra.launcher.n_jobs=${oc.env:N}"]) == 1  # not a number here: one
    kept = ["labeled_pct=4", "+x=1", "hydrate=2"]
    assert _config_overrides(["hydra/launcher=joblib", "~hydra.sweep.dir", "++hydra.launcher.n_jobs=2", *kept]) == kept


def test_config_dirs_of_a_searchpath_in_any_form(tmp_path):
    from mrbench.cli_checks import _extra_conf_dirs

    a, b = tmp_path / "a", tmp_path / "b c"
    a.mkdir(), b.mkdir()
    assert _extra_conf_dirs([f"++hydra.searchpath=[file://{a},'file://{b}']", "model=svm"]) == [a, b]
    assert _extra_conf_dirs([f"hydra.searchpath=[file://{a}]", "hydra.searchpath=[("]) == [a]  # bad: Hydra's to report
