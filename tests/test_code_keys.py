"""Code keys per grid point: editing a baseline never reruns the GAN; editing the GAN does."""
from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from mrbench import code_keys, runner

ROOT = Path(__file__).resolve().parent.parent


def test_a_models_key_covers_its_own_code_and_the_pipeline_only():
    gan = code_keys.modules_in_key("mrbench.gan.GANClassifier")
    for needed in ("mrbench.gan", "mrbench.nets", "mrbench.fast_noise", "mrbench.features", "mrbench.protocols",
                   "mrbench.evaluation", "mrbench.data.sources", "mrbench.data.windows"):
        assert needed in gan, needed
    for never in ("baselines.mlp", "mrbench.report", "mrbench.ui", "mrbench.runner", "mrbench.tracking",
                  "mrbench.make_tables", "mrbench.grid", "mrbench.__main__"):
        assert not any(m == never or m.startswith(never + ".") for m in gan), never
    svm = code_keys.modules_in_key("sklearn.svm.SVC")
    assert "mrbench.gan" not in svm and "baselines.mlp" not in svm and "mrbench.features" in svm
    assert "baselines.mlp" in code_keys.modules_in_key("baselines.mlp.MLPClassifier")


@pytest.fixture
def project_copy(tmp_path, monkeypatch):
    """The project's result code copied to tmp_path, with keys computed from the copy."""
    for pkg in ("mrbench", "baselines"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(runner, "code_key", lambda target: code_keys.code_key(target, tmp_path))
    yield tmp_path
    code_keys.code_key.cache_clear()


def _edit(path: Path) -> None:
    path.write_text(path.read_text() + "\n# an edit\n")
    code_keys.code_key.cache_clear()


def test_editing_a_baseline_keeps_the_gans_points_and_editing_the_gan_reruns_them(store, make_cfg, project_copy):
    cfg = make_cfg("model=gan", "labeled_pct=50")
    first = runner.run(cfg, model_name="gan")
    assert not first.skipped
    _edit(project_copy / "baselines" / "mlp.py")
    _edit(project_copy / "mrbench" / "report" / "build.py")
    again = runner.run(cfg, model_name="gan")
    assert again.skipped and again.run_id == first.run_id, "a baseline's edit threw away the GAN's result"
    _edit(project_copy / "mrbench" / "gan.py")
    rerun = runner.run(cfg, model_name="gan")
    assert not rerun.skipped and rerun.run_id != first.run_id
