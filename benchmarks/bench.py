"""`make bench`: how fast one GAN training runs here, against a plain transcription, the
hardware and (with ``--original CLONE``) the authors' own code, all in the same run.

One run on one machine prints and writes (``reports/bench.json``):

* the *reference loop* (``benchmarks.reference_loop``): the paper's step transcribed literally
  in PyTorch (one model, float32, eager, plain Adam, glibc malloc, torch's default threads);
* the optimised path: ``mrbench.gan.GANClassifier`` (one thread per process, jemalloc when
  installed), float32 and the bfloat16 option; also two single-thread processes side by side
  (what ``make tables`` runs) and one process with two threads;
* with ``--original /path/to/mr-gan`` (``make bench ORIGINAL=...``, after ``make original-env``):
  one epoch of the authors' ``mr_gan`` run unmodified from that clone
  (``benchmarks.original_timing``) and the per-model ratio; without it no ratio is printed, only
  a figure measured elsewhere, labelled with where and when;
* seconds per model-epoch (6,000 rows, batch 50 -> 120 iterations; ``--iterations`` measures
  fewer and scales), interleaved and repeated so that a busy shared machine hits every variant
  alike; FLOPs per iteration (``benchmarks.flops``) against the matmul throughput of exactly
  those shapes; projected wall time of the profiles (``benchmarks.projection``).

Every measurement runs in its own child process (``benchmarks.workers``) so that allocator and
threads can differ between the variants of one run.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from pathlib import Path

from benchmarks import workers
from benchmarks.flops import PAPER, TINY, flops_per_iteration, step_matmuls
from benchmarks.machine import machine_info
from benchmarks.original_timing import compare_with_original, time_original_epoch
from benchmarks.projection import project, two_process_rates
from benchmarks.roofline import parameter_counts, roofline
from mrbench.cpu import bf16_path
from benchmarks.summary import report
from benchmarks.workers import JEMALLOC, ROOT


STACKED_FOLDS = 2  # quick's 6-fold cells; what one make-tables process would stack


def bench(iterations=30, repeats=3, tiny=False, device="cpu", throughput=True, svm=True,
          original=None, original_python=None, original_extra_epochs=2,
          original_threads=None, bf16="auto", log=print) -> dict:
    """Measure every variant ``repeats`` times, interleaved; return all numbers (see module doc).

    ``bf16``: 'auto' trains the bfloat16 option only where the CPU has bf16 matmul instructions
    (`mrbench.cpu.bf16_path`; elsewhere they are emulated, ~10x slower than float32, and the
    measurement would take most of the bench's time to show a path nobody should take);
    'yes' / 'no' force it."""
    machine = machine_info()  # the load at the start, before the bench adds its own
    shape = dict(TINY if tiny else PAPER)
    full_epoch = shape["n_rows"] // shape["batch"]
    cuda = device.startswith("cuda")
    je = os.path.exists(JEMALLOC) and not cuda and not workers.IN_PROCESS
    base = {"task": "train", "shape": shape, "iterations": iterations, "device": device}
    variants = {
        "reference": ({**base, "variant": "reference", "threads": None}, False),
        "reference_1thread": ({**base, "variant": "reference", "threads": 1}, False),
        "optimised_float32": ({**base, "variant": "gan", "precision": "float32",
                               "threads": 1}, je),
        "optimised_bfloat16": ({**base, "variant": "gan", "precision": "bfloat16",
                                "threads": 1}, je),
    }
    if cuda:
        variants = {"reference": ({**base, "variant": "reference", "threads": None}, False),
                    "optimised_float32": ({**base, "variant": "gan", "precision": "float32"},
                                          False),
                    "optimised_bfloat16": ({**base, "variant": "gan", "precision": "bfloat16"},
                                           False)}
    original = None if tiny or cuda else original
    with_bf16 = {"yes": True, "no": False}.get(bf16, cuda or bf16_path() != "none")
    if not with_bf16:
        del variants["optimised_bfloat16"]
    samples = {k: [] for k in variants}
    dtypes = ("float32", "bfloat16") if with_bf16 else ("float32",)
    pair_samples = {dt: [] for dt in dtypes}
    two_thread_samples = {dt: [] for dt in dtypes}
    stacked = {dt: [] for dt in dtypes}
    for r in range(repeats):
        for name, (spec, use_je) in variants.items():
            s = workers.run_one(spec, use_je)["seconds"] / iterations
            samples[name].append(s)
            log(f"  repeat {r + 1}/{repeats} {name:20s} {1e3 * s:8.2f} ms/iter")
        if throughput and not cuda:
            for dt in dtypes:
                spec, use_je = variants[f"optimised_{dt}"]
                procs = [workers._launch(spec, use_je) for _ in range(2)]
                pair = [workers._collect(p)["seconds"] / iterations for p in procs]
                pair_samples[dt].append(statistics.mean(pair) / 2)
                two = workers.run_one({**spec, "threads": 2}, use_je)["seconds"] / iterations
                two_thread_samples[dt].append(two)
                log(f"  repeat {r + 1}/{repeats} {dt:8s} 2 procs x 1 thread "
                    f"{1e3 * pair_samples[dt][-1]:8.2f} ms/iter per model; "
                    f"1 proc x 2 threads {1e3 * two:8.2f}")
        if not cuda:  # a grid point's folds as one stacked model, interleaved with the single-model runs
            for dt in dtypes:
                spec, use_je = variants[f"optimised_{dt}"]
                t = workers.run_one({**spec, "n_models": STACKED_FOLDS}, use_je)["seconds"] / iterations
                stacked[dt].append(t / STACKED_FOLDS)
                log(f"  repeat {r + 1}/{repeats} {dt:8s} {STACKED_FOLDS} folds stacked, 1 thread "
                    f"{1e3 * stacked[dt][-1]:8.2f} ms/iter per model")
    matmuls = step_matmuls(**shape)
    peak = workers.run_one({"task": "peak", "device": device, "matmuls": matmuls,
                            "threads": None if cuda else 1,
                            "seconds_per_shape": 0.05 if tiny else 0.25})
    peak2 = None
    if not cuda and not tiny:
        peak2 = workers.run_one({"task": "peak", "device": device, "matmuls": matmuls,
                                 "threads": 2, "seconds_per_shape": 0.25})
    flops = flops_per_iteration(**shape)
    state_bytes = 16 * sum(parameter_counts(**shape).values())  # weights, gradients, two moments
    bandwidth = workers.run_one({"task": "bandwidth", "bytes": state_bytes, "threads": None if cuda else 1})
    best = {k: min(v) for k, v in samples.items()}
    res = {"machine": machine, "device": device, "shape": shape,
           "iterations_measured": iterations, "iterations_per_epoch": full_epoch,
           "repeats": repeats, "flops_per_iteration": flops, "bandwidth": bandwidth,
           "bf16_path": bf16_path(), "bf16_measured": with_bf16, "variants": {}}
    for name, v in samples.items():
        s = best[name]
        res["variants"][name] = {
            "ms_per_iteration_samples": [1e3 * x for x in v], "ms_per_iteration": 1e3 * s,
            "s_per_epoch": s * full_epoch, "achieved_gflops": flops / s / 1e9,
            "spec": {k: variants[name][0].get(k) for k in ("variant", "precision", "threads")},
            "jemalloc": variants[name][1]}
    for name in res["variants"]:
        if name.startswith("optimised"):
            dt = name.split("_", 1)[1]
            v = res["variants"][name]
            v["matmul_peak_gflops"] = peak[dt]["step_matmul_gflops"]
            v["fraction_of_matmul_peak"] = v["achieved_gflops"] / v["matmul_peak_gflops"]
    res["roofline"] = roofline(res)
    if any(stacked.values()):
        res["fold_batching"] = {dt: {"folds": STACKED_FOLDS, "single_ms_per_iter": 1e3 * best[f"optimised_{dt}"],
                                     "stacked_ms_per_model_iter": 1e3 * min(v),
                                     "samples": [1e3 * x for x in v]} for dt, v in stacked.items() if v}
    res["matmul_peak"] = {"threads_1" if not cuda else "device": peak}
    if peak2:
        res["matmul_peak"]["threads_2"] = peak2
    per_model = {f"{dt}_1_process": best[f"optimised_{dt}"] for dt in dtypes}
    for dt in dtypes:
        if pair_samples[dt]:
            res[f"throughput_{dt}"] = {
                "two_processes_one_thread_ms_per_model_iter": 1e3 * min(pair_samples[dt]),
                "one_process_two_threads_ms_per_iter": 1e3 * min(two_thread_samples[dt]),
                "samples_pair": [1e3 * x for x in pair_samples[dt]],
                "samples_two_threads": [1e3 * x for x in two_thread_samples[dt]]}
            per_model[f"{dt}_2_processes"] = min(pair_samples[dt])
    ref = best["reference"]
    ref1 = best.get("reference_1thread", ref)
    opt = best["optimised_float32"]
    res["speedup"] = {"optimised_float32_vs_reference": ref / opt,
                      "optimised_float32_vs_reference_same_threads": ref1 / opt}
    if with_bf16:
        res["speedup"]["optimised_bfloat16_vs_reference"] = ref / best["optimised_bfloat16"]
    if not cuda and not tiny:
        timed = None
        if original:
            log("  the authors' mr_gan: one graph build + 1 epoch, then 1 + "
                f"{original_extra_epochs} epochs ("
                + (f"{original_threads} threads)" if original_threads else "all cores)"))
            timed = time_original_epoch(original, original_python, original_extra_epochs,
                                        shape["n_features"], threads=original_threads)
            log(f"  the authors' mr_gan: {timed['s_per_epoch']:.2f} s/epoch")
        res.update(compare_with_original(per_model, timed))
    if not tiny:
        mlp_spec = {**base, "variant": "mlp", "threads": None if cuda else 1,
                    "iterations": max(iterations, 20)}
        mlp = workers.run_one(mlp_spec, je)["seconds"] / max(iterations, 20)
        svm_coef = 0.0
        if svm and not cuda:
            svm_coef = workers.svm_coefficient()
        res["mlp_ms_per_iteration_1200"] = 1e3 * mlp
        res["svm_seconds_coefficient"] = svm_coef  # s / (width x labeled x (labeled + test)); 0: not timed
        res["projections"] = {}
        for prof in ("quick", "paper"):
            p = {"reference_serial": project(prof, ref1, mlp, svm_coef),
                 "optimised_float32_serial": project(prof, opt, mlp, svm_coef)}
            for dt in dtypes:
                if pair_samples[dt]:
                    pm = min(pair_samples[dt])
                    rt = two_process_rates(opt, pm, mlp, svm_coef)
                    p[f"optimised_{dt}_two_processes"] = project(prof, rt["gan"], rt["mlp"], rt["svm"], workers=2)
            res["projections"][prof] = p
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench", description=__doc__.split("\n")[0])
    ap.add_argument("--iterations", type=int, default=30,
                    help="iterations timed per measurement (scaled to a 120-iteration epoch)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats (best is kept)")
    ap.add_argument("--tiny", action="store_true", help="tiny networks and data: a seconds-long "
                    "smoke run of the whole pipeline (numbers meaningless)")
    ap.add_argument("--device", default="cpu", help="cpu or cuda (cuda: unmeasured so far)")
    ap.add_argument("--no-throughput", action="store_true",
                    help="skip the 2-processes vs 2-threads measurement")
    ap.add_argument("--no-svm", action="store_true", help="skip the SVM timing (projection)")
    ap.add_argument("--in-process", action="store_true",
                    help="measure in this process (no jemalloc, no 2-process run): for CI")
    ap.add_argument("--original", default=os.environ.get("MRBENCH_ORIGINAL"),
                    help="your clone of the authors' mr-gan: time one epoch of their mr_gan in "
                         "this run (default $MRBENCH_ORIGINAL; needs `make original-env`)")
    ap.add_argument("--original-python", default=None,
                    help="its Python 2.7 (default $MRBENCH_ORIGINAL_PYTHON or .venv-original)")
    ap.add_argument("--original-epochs", type=int, default=2,
                    help="extra epochs of the difference measurement (see original_timing)")
    ap.add_argument("--original-threads", type=int, default=None,
                    help="OpenBLAS threads for the original (default: all cores, as they ran it)")
    ap.add_argument("--bf16", choices=("auto", "yes", "no"), default="auto",
                    help="train the bfloat16 option too (auto: only where the CPU has bf16 "
                         "matmul instructions, see mrbench.cpu)")
    ap.add_argument("--output", default=str(ROOT / "reports" / "bench.json"))
    args = ap.parse_args(argv)
    if args.original and not args.tiny:
        from mrbench.config import ConfigError
        from mrbench.original.locate import find_clone, find_python
        try:  # before minutes of measuring, not after
            find_clone(args.original)
            find_python(args.original_python)
        except ConfigError as e:
            ap.error(str(e))
    workers.IN_PROCESS = bool(args.in_process)
    if args.device.startswith("cuda"):
        import torch
        if not torch.cuda.is_available():
            ap.error("--device cuda but no CUDA device is available here")
    try:
        res = bench(iterations=args.iterations, repeats=args.repeats, tiny=args.tiny,
                    device=args.device, throughput=not (args.no_throughput or args.in_process),
                    svm=not args.no_svm, original=args.original,
                    original_python=args.original_python,
                    original_extra_epochs=args.original_epochs,
                    original_threads=args.original_threads, bf16=args.bf16,
                    log=lambda s: print(s, flush=True))
    finally:
        workers.IN_PROCESS = False
    text = report(res)
    print(text)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    res["report"] = text
    out.write_text(json.dumps(res, indent=2, default=str))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
