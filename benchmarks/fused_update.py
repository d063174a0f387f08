"""What one fused pass would save bf16's optimizer update, measured before any training code changes.

In bfloat16 the GAN's update is three passes over every weight (`mrbench/nets.py`, `gan.py`): the
weight-gradient matmul's bf16 result is cast to float32, fused Adam updates the float32 master
weight and moments, and the bf16 copy is refreshed from the new weight. One pass could do all of
it (read the bf16 gradient, update weight and moments, write the bf16 copy). This times, on the
GAN's own parameters at one thread, today's three passes against the same arithmetic compiled by
`torch.compile` (Inductor's C++ backend: the well-kept tool the speed issue asks to try before
hand-written kernels), checks both give the same weights, and projects bf16's step from the last
`make bench` record (`reports/bench.json`): its measured bf16 time minus the saving, over its floor.

No training code uses the compiled pass: an edit there changes every GAN store key (the published
points would rerun), so the measurement comes first.

    LD_PRELOAD=/usr/lib/x86_64-linux-gnu/libjemalloc.so.2 python -m benchmarks.fused_update
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch

from benchmarks.machine import cpu_label
from mrbench import bench_record
from mrbench.cpu import cpu_summary
from mrbench.nets import Discriminator, Generator

BETAS, LR, EPS = (0.5, 0.999), 3e-4, 1e-8


def gan_parameters(n_features: int) -> list[torch.Tensor]:
    """The float32 parameters of the paper's discriminator and generator (one model each)."""
    nets = (Discriminator(n_features, 6), Generator(n_features))
    return [p.detach().clone() for net in nets for p in net.parameters()]


class Update:
    """One Adam update of `weights` from bf16 gradients, leaving a bf16 copy of each weight."""

    def __init__(self, weights: list[torch.Tensor], grads_low: list[torch.Tensor]):
        self.w = [w.clone() for w in weights]
        self.low = [w.to(torch.bfloat16) for w in weights]
        self.grads_low = grads_low


class ThreePasses(Update):
    """Today's route: cast each gradient, `torch.optim.Adam(fused=True)`, refresh the copies."""

    def __init__(self, weights, grads_low):
        super().__init__(weights, grads_low)
        self.params = [torch.nn.Parameter(w) for w in self.w]
        self.opt = torch.optim.Adam(self.params, lr=LR, betas=BETAS, eps=EPS, fused=True)

    def __call__(self) -> None:
        for p, g in zip(self.params, self.grads_low):
            p.grad = g.float()
        self.opt.step()
        with torch.no_grad():
            for low, p in zip(self.low, self.params):
                low.copy_(p)

    def weights(self) -> list[torch.Tensor]:
        return [p.detach() for p in self.params]


def _adam_pass(ws, grads_low, ms, vs, lows, step_size: torch.Tensor, c2_sqrt: torch.Tensor) -> None:
    """Adam (torch's formula) on float32 masters from bf16 gradients, writing the bf16 copies.
    The bias corrections come in as 0-d tensors: computed inside, Inductor evaluates their `pow`
    once per vector of every weight (measured: slower than the three passes)."""
    b1, b2 = BETAS
    for w, g_low, m, v, low in zip(ws, grads_low, ms, vs, lows):
        g = g_low.float()
        m.lerp_(g, 1 - b1)
        v.mul_(b2).addcmul_(g, g, value=1 - b2)
        w.sub_(step_size * m / (v.sqrt() / c2_sqrt + EPS))
        low.copy_(w)


class OnePass(Update):
    """The same update as one compiled function (`torch.compile`, Inductor), fused per tensor."""

    def __init__(self, weights, grads_low):
        super().__init__(weights, grads_low)
        self.m = [torch.zeros_like(w) for w in weights]  # Adam's moments (ThreePasses: the optimizer's)
        self.v = [torch.zeros_like(w) for w in weights]
        self.step = torch.zeros((), dtype=torch.float32)
        self.fn = torch.compile(_adam_pass, fullgraph=True, dynamic=False)

    def __call__(self) -> None:
        self.step += 1
        b1, b2 = BETAS
        self.fn(self.w, self.grads_low, self.m, self.v, self.low,
                LR / (1 - b1 ** self.step), (1 - b2 ** self.step).sqrt())

    def weights(self) -> list[torch.Tensor]:
        return self.w


def time_update(update, repeats: int) -> list[float]:
    """ms per update, `repeats` updates per sample, 5 samples."""
    samples = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeats):
            update()
        samples.append((time.perf_counter() - t0) / repeats * 1e3)
    return samples


def largest_difference(a: list[torch.Tensor], b: list[torch.Tensor]) -> float:
    return max(float((x - y).abs().max()) for x, y in zip(a, b))


def projection(saved_ms: float, bench: Path | None = None) -> str:
    """bf16's step from this CPU's bench record, less `saved_ms` (a record from another CPU is not used)."""
    record, why = bench_record.load(bench)
    if record is None:
        return f"{why}: no projection"
    roof = (record.get("roofline") or {}).get("bfloat16")
    if not roof:
        return f"the bench record ({cpu_label(record['machine'])}) has no bf16 roofline: no projection"
    now, floor = roof["ms_per_iteration"], roof["floor_ms"]
    after = now - saved_ms
    return (f"projected bf16 step (bench of {record['machine']['date'][:16]} on {cpu_label(record['machine'])}, "
            f"bf16 path {record.get('bf16_path')}): {now:.1f} ms now ({now / floor:.2f}x its floor of "
            f"{floor:.1f} ms), {after:.1f} ms with the one-pass update ({after / floor:.2f}x)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--features", type=int, default=1200, help="input width (the bench's 1,200)")
    ap.add_argument("--repeats", type=int, default=50, help="updates per sample")
    ap.add_argument("--bench", type=Path, default=None, help="bench record (default: reports/bench.json)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    weights = gan_parameters(args.features)
    grads = [(torch.randn_like(w) * 1e-2).to(torch.bfloat16) for w in weights]
    n = sum(w.numel() for w in weights)
    three, one = ThreePasses(weights, grads), OnePass(weights, grads)
    t0 = time.perf_counter()
    one()  # compiles
    compile_s = time.perf_counter() - t0
    three()
    diff = largest_difference(three.weights(), one.weights())
    samples = {}
    for _ in range(2):  # interleaved: a noisy host slows both alike
        for name, update in (("three passes", three), ("one compiled pass", one)):
            samples.setdefault(name, []).extend(time_update(update, args.repeats))
    best = {name: min(s) for name, s in samples.items()}
    print(f"{cpu_summary()}, torch {torch.__version__}, one thread; {len(weights)} tensors, {n / 1e6:.2f} M "
          f"parameters (discriminator + generator at {args.features} features)")
    print(f"weights after one update: largest difference between the routes {diff:.2e}")
    print(f"first compiled call (compiles): {compile_s:.1f} s")
    for name, s in samples.items():
        print(f"{name:>18}: {best[name]:.2f} ms per update (best of {len(s)}; median {sorted(s)[len(s) // 2]:.2f})")
    saved = best["three passes"] - best["one compiled pass"]  # both networks: one GAN iteration's updates
    print(f"saved per GAN iteration (one update of each network): {saved:.2f} ms")
    print(projection(saved, args.bench))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
