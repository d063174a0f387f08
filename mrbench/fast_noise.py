"""Fast Gaussian noise for the networks' noise layers on CPU (``csrc/gaussian_noise.c``).

``torch.randn`` on CPU draws from a scalar Mersenne twister: ~3.6 ns per value with the add,
~3 ms of every paper-sized GAN iteration (``benchmarks/profile_step.py``). The C kernel draws the
same distribution (N(0, 1), Box-Muller) from 16 vectorised xoshiro128++ generators and adds it in
one pass, in float32 or bfloat16: ~1.3 ns per value including the call. The kernel is compiled once per machine
with the system C compiler (``$CC``, default ``cc``) into ``$MRBENCH_KERNEL_DIR`` (default
``~/.cache/mrbench/kernels``). On a GPU, with ``MRBENCH_FAST_NOISE=0``, or where the kernel
cannot be built (then with one warning naming the fix), the noise is ``torch.randn``'s.

Reproducible: each call takes one 63-bit key from the caller's ``torch.Generator``, and the noise
is a function of that key alone, so a seeded run gives the same numbers on the same machine.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import subprocess
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path

import torch

__all__ = ["add_gaussian_noise", "kernel_available", "kernel_status"]

SOURCE = Path(__file__).with_name("csrc") / "gaussian_noise.c"
# -ffast-math lets GCC call libmvec's vector logf/sinf/cosf. It is given to the compile step
# only: linking with it adds crtfastmath.o, which switches on flush-to-zero for the whole
# process the moment the library is loaded (GCC < 13), silently changing every torch result.
# Without libmvec (not glibc) the second build uses scalar math; --no-undefined makes a missing
# vector library fail at link time instead of at load time.
BUILDS = (
    (["-O3", "-march=native", "-ffast-math", "-fopenmp-simd"], ["-lmvec", "-lm"]),
    (["-O3", "-march=native"], ["-lm"]),
)
COMPILE_FLAGS = ["-fPIC", "-c"]
LINK_FLAGS = ["-shared", "-Wl,--no-undefined"]
FLAGS = [f for opts, libs in BUILDS for f in opts + libs] + COMPILE_FLAGS + LINK_FLAGS
_KEY_HIGH = 2**63 - 1
_status = {"available": False, "reason": "not loaded yet", "library": None}


def _kernel_dir() -> Path:
    return Path(os.environ.get("MRBENCH_KERNEL_DIR")
                or Path.home() / ".cache" / "mrbench" / "kernels")


def _machine_tag(cc: list[str]) -> str:
    """Compiler version + CPU flags: ``-march=native`` output is only valid on a CPU like this."""
    try:
        version = subprocess.run([*cc, "--version"], capture_output=True, text=True,
                                 timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    flags = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(("flags", "Features")):
                flags = line
                break
    except OSError:
        pass
    return version + flags


def _compile(cc: list[str], target: Path) -> None:
    """Compile to a temporary file and rename it into place (safe with parallel workers)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, suffix=".so.tmp")
    os.close(fd)
    obj = tmp + ".o"

    def run(cmd):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        return proc.returncode == 0, (proc.stderr.strip().splitlines() or ["(no output)"])[-1]

    try:
        err = "no build tried"
        for opts, libs in BUILDS:
            ok, err = run([*cc, *opts, *COMPILE_FLAGS, "-o", obj, str(SOURCE)])
            if ok:
                ok, err = run([*cc, *LINK_FLAGS, "-o", tmp, obj, *libs])
            if ok:
                os.replace(tmp, target)
                return
        raise RuntimeError(f"{' '.join(cc)} failed: {err}")
    finally:
        for path in (tmp, obj):
            if os.path.exists(path):
                os.unlink(path)


def _load(target: Path):
    lib = ctypes.CDLL(str(target))
    for name in ("noise_add_f32", "noise_add_bf16"):
        fn = getattr(lib, name)
        fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64, ctypes.c_float,
                       ctypes.c_uint64]
        fn.restype = None
    return lib


def _compiler() -> list[str]:
    return shlex.split(os.environ.get("CC", "cc")) or ["cc"]


def _target(cc: list[str]) -> Path:
    """The library's path: one per source, flags, compiler and CPU."""
    digest = hashlib.sha256(SOURCE.read_bytes() + " ".join(FLAGS).encode()
                            + _machine_tag(cc).encode()).hexdigest()[:16]
    return _kernel_dir() / f"gaussian_noise-{digest}.so"


@lru_cache(maxsize=1)
def _library():
    """The loaded kernel, or None (and the reason in ``kernel_status()``)."""
    if os.environ.get("MRBENCH_FAST_NOISE", "1") == "0":
        _status.update(reason="disabled by MRBENCH_FAST_NOISE=0")
        return None
    cc = _compiler()
    try:
        target = _target(cc)
        if not target.exists():
            _compile(cc, target)
        try:
            lib = _load(target)
        except OSError:  # a damaged cached build: build it again once
            _compile(cc, target)
            lib = _load(target)
    except (OSError, RuntimeError, subprocess.SubprocessError) as err:
        _status.update(reason=f"could not build the C kernel ({err})")
        warnings.warn(
            f"mrbench: fast CPU noise unavailable, using torch.randn (slower, same distribution): "
            f"{err}. Fix: install a C compiler (Debian: apt-get install gcc) or set CC; make "
            f"the kernel folder writable or point MRBENCH_KERNEL_DIR elsewhere "
            f"(now {_kernel_dir()}); MRBENCH_FAST_NOISE=0 uses torch.randn without this warning.",
            RuntimeWarning, stacklevel=3,
        )
        return None
    _status.update(available=True, reason="compiled", library=str(target))
    return lib


def kernel_available() -> bool:
    """True when the C kernel is built and loaded (compiling it on first call)."""
    return _library() is not None


def kernel_status() -> dict:
    """``{'available', 'reason', 'library'}``: for ``make bench`` and the run's tags."""
    _library()
    return dict(_status)


class _NoiseAdd(torch.autograd.Function):
    """x + std * z with the kernel; the gradient passes through unchanged (z is a constant)."""

    @staticmethod
    def forward(ctx, x, std, key):
        out = torch.empty_like(x, memory_format=torch.contiguous_format)
        fn = _library().noise_add_f32 if x.dtype == torch.float32 else _library().noise_add_bf16
        fn(x.data_ptr(), out.data_ptr(), x.numel(), std, key)
        return out

    @staticmethod
    def backward(ctx, grad):
        return grad, None, None


def add_gaussian_noise(x: torch.Tensor, std: float,
                       generator: torch.Generator | None = None) -> torch.Tensor:
    """``x + N(0, std^2)`` elementwise, in x's dtype; the C kernel for CPU float32/bfloat16."""
    if x.device.type == "cpu" and x.dtype in (torch.float32, torch.bfloat16) and _library():
        key = int(torch.randint(0, _KEY_HIGH, (), generator=generator))
        return _NoiseAdd.apply(x.contiguous(), float(std), key)
    noise = torch.randn(x.shape, generator=generator, device=x.device, dtype=torch.float32)
    if x.dtype == torch.float32:
        return torch.add(x, noise, alpha=std)
    return torch.add(x.float(), noise, alpha=std).to(x.dtype)  # one rounding, as the kernel
