"""What this CPU is and which bf16 matmul path it has, read from /proc/cpuinfo.

Machines of one kind differ (Intel Xeons with AMX, AMD EPYCs with AVX-512 bf16 and no AMX);
every speed figure names the CPU and code that picks a path asks here.
"""
from __future__ import annotations

import functools
import platform
from pathlib import Path

BF16_PATHS = ("amx", "avx512_bf16", "none")


@functools.lru_cache(maxsize=1)
def _cpuinfo() -> tuple[str, frozenset[str]]:
    name, flags = None, frozenset()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name") and name is None:
                name = line.split(":", 1)[1].strip()
            elif line.startswith("flags") and not flags:
                flags = frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return name or platform.processor() or platform.machine(), flags


def model_name() -> str:
    return _cpuinfo()[0]


def flags() -> frozenset[str]:
    return _cpuinfo()[1]


def bf16_path() -> str:
    """'amx' (AMX tiles: bf16 matmuls several times float32), 'avx512_bf16' (bf16 dot
    products in AVX-512), or 'none' (bf16 would be emulated: slower than float32)."""
    f = flags()
    if "amx_bf16" in f:
        return "amx"
    if "avx512_bf16" in f:
        return "avx512_bf16"
    return "none"


def cpu_summary() -> str:
    """One line naming the CPU and its bf16 path, e.g. 'Intel(R) Xeon(R) Processor [amx]'."""
    return f"{model_name()} [{bf16_path()}]"
