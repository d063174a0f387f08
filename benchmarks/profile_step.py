"""Where one paper-sized GAN iteration spends its time, and what the noise costs per value.

Prints (1) ns per value of ``torch.randn`` + add against mrbench's C noise kernel on a
150 x 1,000 activation, and (2) a ``torch.profiler`` table of ``GANClassifier`` on 6,000 x 1,200
synthetic rows, one thread, grouped by op and divided by the iterations profiled: the numbers the
README's Speed section quotes for matmuls, casts (``aten::copy_``), noise, and Adam.

    LD_PRELOAD=/usr/lib/x86_64-linux-gnu/libjemalloc.so.2 \\
        python benchmarks/profile_step.py --precision bfloat16 --iterations 40
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch


def noise_ns_per_value(n: int = 150_000, repeats: int = 200) -> dict:
    from mrbench import fast_noise

    x = torch.zeros(n)
    g = torch.Generator().manual_seed(0)

    def torch_randn():
        return torch.add(x, torch.randn(n, generator=g), alpha=0.5)

    def kernel():
        return fast_noise.add_gaussian_noise(x, 0.5, g)

    out = {}
    for name, fn in (("torch.randn + add", torch_randn), ("mrbench kernel", kernel)):
        fn()
        t0 = time.perf_counter()
        for _ in range(repeats):
            fn()
        out[name] = (time.perf_counter() - t0) / repeats / n * 1e9
    out["kernel status"] = fast_noise.kernel_status()["reason"]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--precision", default="float32", choices=("float32", "bfloat16"))
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--rows", type=int, default=25, help="ops shown")
    ap.add_argument("--copies-by-shape", action="store_true",
                    help="also list aten::copy_ (casts and copies) per input shape")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    from torch.profiler import ProfilerActivity, profile

    from mrbench.gan import GANClassifier

    try:
        noise = noise_ns_per_value()
    except ImportError:  # a checkout from before the kernel (comparing against old code)
        noise = {"kernel": "not in this checkout"}
    for name, value in noise.items():
        print(f"noise: {name}: {value:.2f} ns/value" if isinstance(value, float)
              else f"noise: {name}: {value}")
    rng = np.random.default_rng(0)
    X = rng.standard_normal((6000, 1200)).astype(np.float32)
    y = rng.integers(0, 6, 6000)
    y[300:] = -1
    gan = GANClassifier(epochs=1, iterations_per_epoch=args.iterations, precision=args.precision,
                        random_state=0, device="cpu")
    gan.fit(X, y)  # warm-up
    t0 = time.perf_counter()
    gan.fit(X, y)
    print(f"{args.precision}: {1e3 * (time.perf_counter() - t0) / args.iterations:.1f} ms/iteration "
          "(unprofiled)")
    with profile(activities=[ProfilerActivity.CPU], record_shapes=args.copies_by_shape) as prof:
        gan.fit(X, y)
    rows = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)
    total = sum(e.self_cpu_time_total for e in rows) / 1e3 / args.iterations
    print(f"profiled: {total:.1f} ms/iteration of self CPU time; per iteration, by op:")
    for e in rows[: args.rows]:
        print(f"  {e.key[:48]:48s} {e.self_cpu_time_total / 1e3 / args.iterations:7.2f} ms "
              f"{e.count / args.iterations:6.1f} calls")
    if args.copies_by_shape:
        copies = [e for e in prof.key_averages(group_by_input_shape=True) if e.key == "aten::copy_"]
        print("aten::copy_ per iteration, by input shapes:")
        for e in sorted(copies, key=lambda e: e.self_cpu_time_total, reverse=True)[: args.rows]:
            print(f"  {e.self_cpu_time_total / 1e3 / args.iterations:7.3f} ms "
                  f"{e.count / args.iterations:6.1f} calls  {str(e.input_shapes)[:100]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
