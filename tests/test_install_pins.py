"""`make install` pins torch twice (the Makefile installs the CPU build first, the lock file
constrains the rest): the two must name the same build, or the second step would swap torch."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_makefile_torch_is_the_locked_cpu_build():
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    lock = (ROOT / "requirements.lock").read_text(encoding="utf-8")
    made = re.search(r"^TORCH_VERSION\s*:?=\s*(\S+)", makefile, re.M)
    locked = re.search(r"^torch==(\S+)", lock, re.M)
    assert made and locked, "Makefile's TORCH_VERSION or requirements.lock's torch pin is missing"
    assert made.group(1) == locked.group(1)
    assert made.group(1).endswith("+cpu"), "the Makefile must install the CPU build, not PyPI's CUDA one"


def test_makefile_falls_back_to_pytorchs_cpu_index():
    """Where the configured indexes lack the +cpu build (plain PyPI), PyTorch's CPU index has it."""
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^TORCH_INDEX\s*\?=\s*https://download\.pytorch\.org/whl/cpu\s*$", makefile, re.M)
    assert "|| $(PY) -m pip install -q 'torch==$(TORCH_VERSION)' --extra-index-url $(TORCH_INDEX)" in makefile
