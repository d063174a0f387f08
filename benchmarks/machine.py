"""What machine a bench ran on: CPU, ISA, threads, allocator, noise kernel, load."""
from __future__ import annotations

import datetime as _dt
import os
import platform

from benchmarks.workers import JEMALLOC


def machine_info() -> dict:
    import torch

    from mrbench import cpu, fast_noise, provenance
    flags = cpu.flags()
    return {
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        # "cpu" (the model name) is what mrbench.bench_record matches a record by; the
        # description adds family/model numbers, since a VM's name ("AMD EPYC") spans generations.
        "cpu": cpu.model_name(), "cpu_description": provenance.cpu_description(), "cores": os.cpu_count(), "torch": torch.__version__,
        "torch_default_threads": torch.get_num_threads(), "python": platform.python_version(),
        "isa": [f for f in ("avx2", "avx512f", "avx512_bf16", "amx_bf16") if f in flags],
        "jemalloc": os.path.exists(JEMALLOC),
        "noise_kernel": fast_noise.kernel_status(),
        "loadavg_at_start": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "cuda": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
    }


def cpu_label(machine: dict) -> str:
    """The CPU a record's `machine` entry names for people: its description where the record
    has one (family/model numbers), else the model name older records kept."""
    return machine.get("cpu_description", machine["cpu"])
