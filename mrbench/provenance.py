"""What produced a number: code version, git commit, package versions, device.

`code_version` hashes the source that computes results (not the report or the CLI glue), so a
cached result is reused exactly as long as the code that made it is unchanged.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import platform
import subprocess
from pathlib import Path

_ROOT = Path(__file__).resolve().parent.parent
_RESULT_CODE = ("mrbench", "baselines")
_NOT_RESULT_CODE = ("report", "progress.py", "__main__.py", "ui")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    h = hashlib.sha256()
    for pkg in _RESULT_CODE:
        for path in sorted([*(_ROOT / pkg).rglob("*.py"), *(_ROOT / pkg).rglob("*.c")]):
            rel = path.relative_to(_ROOT).as_posix()
            if any(part in rel for part in _NOT_RESULT_CODE):
                continue
            h.update(rel.encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=_ROOT, capture_output=True, text=True, timeout=5)
        commit = out.stdout.strip() or "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=_ROOT,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return commit + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in ("mrbench", "torch", "scikit-learn", "numpy", "librosa", "mlflow", "hydra-core"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


@functools.lru_cache(maxsize=1)
def cpu_description() -> str:
    """The CPU a grid point's times were measured on (its `machine.cpu` tag, and what time
    estimates match runs by): the model name, its family and model numbers, and the bf16 path,
    e.g. 'AMD EPYC (family 23 model 1) [none]'. A virtual machine's model name alone ('AMD EPYC')
    covers CPU generations whose float32 speeds differ several times."""
    from mrbench.cpu import bf16_path, model_name

    ids = {}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            field, _, value = line.partition(":")
            if field.strip() in ("cpu family", "model") and field.strip() not in ids:
                ids[field.strip()] = value.strip()
            if len(ids) == 2:
                break
    except OSError:
        pass
    numbers = f" (family {ids['cpu family']} model {ids['model']})" if len(ids) == 2 else ""
    return f"{model_name()}{numbers} [{bf16_path()}]"


def device_description(device: str = "auto") -> str:
    import torch

    if device in ("cuda", "auto") and torch.cuda.is_available():
        return f"cuda:{torch.cuda.get_device_name(0)}"
    return f"cpu:{platform.processor() or platform.machine()} x{torch.get_num_threads()} threads"


def noise_generator(device: str = "auto") -> str:
    """'kernel' or 'torch.randn': which generator the noise layers of a run on ``device`` draw
    from. Part of a grid point's key: the two give the same distribution but other numbers."""
    import torch

    from mrbench import fast_noise

    on_gpu = str(device).startswith("cuda") or (device == "auto" and torch.cuda.is_available())
    if on_gpu:
        return "torch.randn"
    return "kernel" if fast_noise.kernel_available() else "torch.randn"


def noise_source(device: str = "auto") -> str:
    """``noise_generator`` in words, with the reason for torch.randn (the run's tag)."""
    from mrbench import fast_noise

    if noise_generator(device) == "kernel":
        return "mrbench C kernel (xoshiro128++)"
    status = fast_noise.kernel_status()
    return f"torch.randn ({'GPU' if status['available'] else status['reason']})"
