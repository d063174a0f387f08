"""`make install` installs torch before the rest (the CPU build: PyPI's plain torch is the CUDA
one), then the package under requirements.lock: both steps must name the locked build, or the
second would swap torch. Read from the commands make would run (`make -n -B install`)."""
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _install_commands() -> str:
    out = subprocess.run(["make", "-n", "-B", "install"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_makefile_torch_is_the_locked_cpu_build():
    lock = (ROOT / "requirements.lock").read_text(encoding="utf-8")
    locked = re.search(r"^torch==(\S+)", lock, re.M)
    made = re.search(r"pip install -q 'torch==([^']*)'", _install_commands())
    assert made and locked, "the Makefile's torch install or requirements.lock's torch pin is missing"
    assert made.group(1) == locked.group(1)
    assert made.group(1).endswith("+cpu"), "the Makefile must install the CPU build, not PyPI's CUDA one"


def test_makefile_falls_back_to_pytorchs_cpu_index():
    """Where the configured indexes lack the +cpu build (plain PyPI), PyTorch's CPU index has it."""
    version = re.search(r"^torch==(\S+)", (ROOT / "requirements.lock").read_text(encoding="utf-8"), re.M).group(1)
    assert (f"|| .venv/bin/python -m pip install -q 'torch=={version}' "
            "--extra-index-url https://download.pytorch.org/whl/cpu") in _install_commands()
