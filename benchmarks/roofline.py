"""The floor under one GAN iteration: its matmuls at their measured peak plus the bytes it
must move at the measured memory bandwidth.

"Percent of the matmul peak" cannot reach 100 % for this step: every iteration Adam reads and
writes each weight and both moments of both networks, which is memory traffic, not FLOPs.
The floor used here (README, "Speed: the roofline"):

    floor = sum(matmul FLOPs) / (peak of exactly those shapes, one thread)
          + unavoidable bytes / (copy bandwidth, one thread)

Unavoidable bytes per iteration (`step_bytes`), per parameter of each network updated once
(D, then G): its gradient written by the weight-gradient matmul (4 B) and Adam's pass
(read weight, gradient, both moments: 16 B; write weight and moments: 12 B); with bfloat16,
also the bf16 weight copy written (2 B). Per activation element of every forward: written once,
read once by the next layer and once by its backward (3 x the element size). Everything else
(casts, noise, losses, the D passes' repeated weight reads) is what fusion can remove, so it
is not in the floor.
"""
from __future__ import annotations

from benchmarks.flops import PAPER


def _params(widths) -> int:
    return sum(a * b + b for a, b in zip(widths[:-1], widths[1:]))


def parameter_counts(n_features, n_classes=6, disc_hidden=PAPER["disc_hidden"], gen_hidden=PAPER["gen_hidden"],
                     noise_dim=100, **_) -> dict[str, int]:
    d = _params([int(n_features), *map(int, disc_hidden), int(n_classes)])
    g = _params([int(noise_dim), *map(int, gen_hidden), int(n_features)]) + 2 * sum(map(int, gen_hidden))  # BN
    return {"discriminator": d, "generator": g}


def activation_elements(n_features, n_classes=6, disc_hidden=PAPER["disc_hidden"], gen_hidden=PAPER["gen_hidden"],
                        batch=50, **_) -> int:
    """Layer outputs of one iteration's forwards: D on 3B rows, then on B + B rows in the G step;
    G on B rows twice."""
    B = int(batch)
    d_out = sum(map(int, disc_hidden)) + int(n_classes)
    g_out = sum(map(int, gen_hidden)) + int(n_features)
    return 3 * B * d_out + 2 * B * d_out + 2 * B * g_out


def step_bytes(precision: str, **shape) -> float:
    params = sum(parameter_counts(**shape).values())
    per_param = 4 + 16 + 12 + (2 if precision == "bfloat16" else 0)
    elem = 2 if precision == "bfloat16" else 4
    return float(params * per_param + 3 * elem * activation_elements(**shape))


def floor_seconds(flops: float, matmul_gflops: float, bytes_moved: float, bandwidth_gbs: float) -> float:
    return flops / (matmul_gflops * 1e9) + bytes_moved / (bandwidth_gbs * 1e9)


def roofline(res: dict) -> dict:
    """Per precision: floor parts and time / floor, from a bench result (`bench.bench`)."""
    shape, bw = res["shape"], res["bandwidth"]["gb_per_s"]
    out = {}
    for dt in ("float32", "bfloat16"):
        v = res["variants"].get(f"optimised_{dt}")
        if v is None:
            continue
        moved = step_bytes(dt, **shape)
        compute = res["flops_per_iteration"] / (v["matmul_peak_gflops"] * 1e9)
        memory = moved / (bw * 1e9)
        floor = compute + memory
        out[dt] = {"floor_ms": 1e3 * floor, "matmul_ms": 1e3 * compute, "memory_ms": 1e3 * memory,
                   "bytes_per_iteration": moved, "ms_per_iteration": v["ms_per_iteration"],
                   "times_floor": v["ms_per_iteration"] / (1e3 * floor)}
    return out
