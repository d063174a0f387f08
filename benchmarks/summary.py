"""The bench's printed report: one line per variant, speed-ups, peaks, projections."""
from __future__ import annotations

from benchmarks.machine import cpu_label
from mrbench.bench_record import USEFUL_SPEEDUP, stacking_gain


def _fmt_h(s):
    return f"{s / 3600:.1f} h" if s >= 3600 else f"{s / 60:.1f} min"


def report(res: dict) -> str:
    m, v = res["machine"], res["variants"]
    lines = [f"mrbench bench {m['date']}  {cpu_label(m)}, {m['cores']} cores, torch {m['torch']}, "
             f"device {res['device']}, ISA {'+'.join(m['isa'])}, jemalloc "
             f"{'yes' if m['jemalloc'] else 'no'}, load at start {m['loadavg_at_start']}",
             f"work: {res['flops_per_iteration'] / 1e9:.3f} GFLOP per iteration "
             f"({res['shape']['n_features']} features, batch {res['shape']['batch']}); "
             f"{res['iterations_measured']} iterations measured x {res['repeats']} repeats "
             f"(best), scaled to {res['iterations_per_epoch']} per epoch",
             f"{'variant':22s} {'ms/iter':>8s} {'s/epoch':>8s} {'GFLOP/s':>8s}  of matmul peak"]
    for name, d in v.items():
        extra = ""
        if "fraction_of_matmul_peak" in d:
            extra = f"  {100 * d['fraction_of_matmul_peak']:.0f} % of {d['matmul_peak_gflops']:.0f}"
        th = d["spec"]["threads"] or f"default({m['torch_default_threads']})"
        lines.append(f"{name:22s} {d['ms_per_iteration']:8.2f} {d['s_per_epoch']:8.2f} "
                     f"{d['achieved_gflops']:8.1f}{extra}   [threads {th}"
                     f"{', jemalloc' if d['jemalloc'] else ''}]")
    if res.get("roofline"):
        rf = res["roofline"]
        lines.append("roofline: " + ", ".join(f"{dt} {r['times_floor']:.2f}x" for dt, r in rf.items())
                     + ("" if "bfloat16" in rf else ", bfloat16 not measured (no bf16 matmul here)")
                     + " (time per iteration over its floor, one thread; floor = matmuls at their peak + "
                     + "; ".join(f"{dt} {r['matmul_ms']:.1f} + {r['memory_ms']:.1f} ms for "
                                 f"{r['bytes_per_iteration'] / 1e6:.0f} MB" for dt, r in rf.items())
                     + f" at {res['bandwidth']['gb_per_s']:.1f} GB/s copy bandwidth); bf16 path "
                     + f"{res.get('bf16_path', '?')}")
    if not res.get("bf16_measured", True):
        pk = res["matmul_peak"].get("threads_1", {})
        rate = (f": its bf16 matmuls run at {pk['bfloat16']['step_matmul_gflops']:.0f} GFLOP/s against "
                f"float32's {pk['float32']['step_matmul_gflops']:.0f}" if "bfloat16" in pk else "")
        lines.append(f"bfloat16: not trained (bf16 path {res.get('bf16_path', '?')}: no bf16 matmul "
                     f"instructions on this CPU{rate}; float32 is the path here; `--bf16 yes` times it anyway)")
    for dt, fb in res.get("fold_batching", {}).items():
        gain = stacking_gain(fb)
        lines.append(f"{dt} stacked folds: {fb['folds']} folds as one model {fb['stacked_ms_per_model_iter']:.2f} "
                     f"ms/iter per model vs one at a time {fb['single_ms_per_iter']:.2f} ({gain:.2f}x): the runner "
                     f"{'stacks' if gain >= USEFUL_SPEEDUP else 'does not stack'} folds on this CPU (batch_folds=auto)")
    sp = res["speedup"]
    lines.append(f"speed-up float32 optimised vs reference: {sp['optimised_float32_vs_reference']:.2f}x "
                 f"(same threads: {sp['optimised_float32_vs_reference_same_threads']:.2f}x)"
                 + (f"; bfloat16 option vs reference: {sp['optimised_bfloat16_vs_reference']:.2f}x"
                    if "optimised_bfloat16_vs_reference" in sp else ""))
    for dt in ("float32", "bfloat16"):
        if f"throughput_{dt}" in res:
            t = res[f"throughput_{dt}"]
            lines.append(f"{dt} throughput: 2 processes x 1 thread "
                         f"{t['two_processes_one_thread_ms_per_model_iter']:.2f} ms/iter per model; "
                         f"1 process x 2 threads {t['one_process_two_threads_ms_per_iter']:.2f}")
    if "original" in res:
        o = res["original"]
        if "speedup_vs_original" in res:
            lines.append(f"the authors' mr_gan (Keras 2.0.9 + Theano, {o['threads']}): "
                         f"{o['s_per_epoch']:.2f} s/epoch, {o['ms_per_iteration']:.1f} ms/iter "
                         f"({o['source']}); per model, mrbench is faster by: "
                         + ", ".join(f"{n.replace('_', ' ')} {x:.1f}x"
                                     for n, x in res["speedup_vs_original"].items()))
        else:
            lo, hi = o["s_per_epoch"]
            lines.append(f"the authors' mr_gan: {lo:g}-{hi:g} s/epoch ({o['source']}); no ratio: "
                         "run `make bench ORIGINAL=/path/to/mr-gan` to time it in this run")
    for key, pk in res["matmul_peak"].items():
        lines.append(f"matmul peak of the step's shapes ({key}): float32 "
                     f"{pk['float32']['step_matmul_gflops']:.0f} GFLOP/s, bfloat16 "
                     f"{pk['bfloat16']['step_matmul_gflops']:.0f} GFLOP/s")
    for prof, p in res.get("projections", {}).items():
        parts = [f"{name.replace('_', ' ')} {_fmt_h(q.get('wall_seconds', q['total_seconds']))}" for name, q in p.items()]
        c = next(iter(p.values()))["trainings"]
        lines.append(f"projection {prof} ({c['gan']} GAN, {c['mlp']} MLP, {c['svm']} SVM "
                     f"trainings): " + "; ".join(parts))
    return "\n".join(lines)
