"""`python -m mrbench.data`: look at, plot, export and calibrate the data.

    summary    objects, touches, signal lengths, per-material physics statistics
    plot       example force/temperature signals and mel spectrograms per material (PNG)
    export DIR write the windows as MREO processed pickles (protocol 2)
    features   build (warm) the feature cache for modality sets and time it
    calibrate  RBF-SVM accuracy on 6-fold and leave-one-object-out (the simulator's yardstick)

Every subcommand takes the data options: --source, --root, --objects-per-material,
--touches-per-object, --seed, --ft-seconds, --mic-seconds, --cache-dir.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .materials import MATERIALS


def _data_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("data")
    g.add_argument("--source", default="simulated", choices=("simulated", "mreo"))
    g.add_argument("--root", help="folder of MREO processed pickles (--source mreo)")
    g.add_argument("--objects-per-material", type=int, default=12)
    g.add_argument("--touches-per-object", type=int, default=100)
    g.add_argument("--seed", type=int, default=0, help="simulator seed")
    g.add_argument("--ft-seconds", type=float, default=4.0, help="force/temperature window")
    g.add_argument("--mic-seconds", type=float, default=0.2, help="microphone window")
    g.add_argument("--cache-dir", default=None,
                   help="store simulated windows / features here (default: no disk cache)")


def _windows(a):
    from .sources import load_windows

    tpo = a.touches_per_object if a.source == "simulated" else None
    return load_windows(a.source, root=a.root, ft_seconds=a.ft_seconds,
                        mic_seconds=a.mic_seconds, objects_per_material=a.objects_per_material,
                        touches_per_object=tpo, seed=a.seed, cache_dir=a.cache_dir)


def cmd_summary(a) -> int:
    t = time.time()
    w = _windows(a)
    print(f"source {w.source}, fingerprint {w.fingerprint}, loaded in {time.time() - t:.1f} s")
    print(f"{len(w)} touches, {len(set(w.groups))} objects; windows: force/temperature "
          f"{w.ft_seconds:g} s -> {w.force0.shape[1]} points, microphone {w.mic_seconds:g} s "
          f"-> {w.contact.shape[1]} points")
    base = int(round(0.1 * 100))  # contact sits 0.1 s into the force/temperature window
    print(f"\n{'material':9s} {'objects':>7s} {'touches':>7s} {'T drop 1s':>10s} "
          f"{'T drop end':>10s} {'F hold N':>9s} {'F share 0':>9s} {'mic rms':>8s}")
    for m, name in enumerate(MATERIALS):
        s = w.y == m
        if not s.any():
            continue
        T = w.temperature[s]
        T0 = T[:, :base].mean(1)
        i1 = min(base + 100, T.shape[1] - 1)
        F = w.force0[s] + w.force1[s]
        hold = F[:, -max(1, T.shape[1] // 8):].mean(1)
        share = w.force0[s][:, -1] / np.maximum(F[:, -1], 1e-3)
        rms = w.contact[s].std(1)
        print(f"{name:9s} {len(set(w.groups[s])):7d} {int(s.sum()):7d} "
              f"{np.mean(T0 - T[:, i1]):10.2f} {np.mean(T0 - T[:, -1]):10.2f} "
              f"{hold.mean():9.2f} {np.median(share):9.2f} {np.median(rms):8.1f}")
    print("\nobjects:", ", ".join(dict.fromkeys(w.groups)))
    return 0


def cmd_plot(a) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mrbench.features import MEL, mel_db

    w = _windows(a)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    picks = [int(rng.choice(np.flatnonzero(w.y == m))) for m in range(len(MATERIALS))
             if (w.y == m).any()]
    t_ft = np.linspace(-0.1, w.ft_seconds, w.force0.shape[1])
    fig, ax = plt.subplots(2, len(picks), figsize=(3 * len(picks), 5), sharex=True)
    ax = np.atleast_2d(ax).reshape(2, -1)
    for j, i in enumerate(picks):
        ax[0, j].plot(t_ft, w.force0[i], label="taxel 3")
        ax[0, j].plot(t_ft, w.force1[i], label="taxel 4")
        ax[0, j].set_title(f"{MATERIALS[w.y[i]]}\n{w.groups[i]}", fontsize=8)
        ax[1, j].plot(t_ft, w.temperature[i], color="C3")
        ax[1, j].set_xlabel("time after contact (s)")
    ax[0, 0].set_ylabel("force (N)")
    ax[1, 0].set_ylabel("temperature (C)")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    p1 = out / "data_force_temperature.png"
    fig.savefig(p1, dpi=110)
    plt.close(fig)
    S = mel_db(w.contact[picks]).reshape(len(picks), MEL["n_mels"], -1)
    fig, ax = plt.subplots(1, len(picks), figsize=(3 * len(picks), 3.2), squeeze=False,
                           constrained_layout=True)
    for j, i in enumerate(picks):
        im = ax[0, j].imshow(S[j], origin="lower", aspect="auto", vmin=-80, vmax=0,
                             extent=[-w.mic_seconds / 2, w.mic_seconds / 2, 0, MEL["n_mels"]])
        ax[0, j].set_title(f"{MATERIALS[w.y[i]]}", fontsize=8)
        ax[0, j].set_xlabel("time (s)")
    ax[0, 0].set_ylabel("mel band")
    fig.colorbar(im, ax=ax.ravel().tolist(), label="dB re clip max")
    p2 = out / "data_mel_spectrograms.png"
    fig.savefig(p2, dpi=110)
    plt.close(fig)
    print(f"wrote {p1} and {p2}")
    return 0


def cmd_export(a) -> int:
    from .mreo import export_mreo

    w = _windows(a)
    for p in export_mreo(w, a.dir):
        print(p)
    return 0


def cmd_features(a) -> int:
    import tempfile

    from mrbench.features import MODALITIES, cached_features

    t = time.time()
    w = _windows(a)
    print(f"data ({w.source}, {len(w)} touches): {time.time() - t:.1f} s")
    cache = a.cache_dir or tempfile.mkdtemp(prefix="mrbench-features-")
    t0 = time.time()
    for m in a.modalities or list(MODALITIES):
        t = time.time()
        X = cached_features(w, m, cache)
        print(f"{m:30s} {X.shape[0]} x {X.shape[1]:6d}  {time.time() - t:6.1f} s")
    print(f"all: {time.time() - t0:.1f} s (cache {cache})")
    return 0


def cmd_calibrate(a) -> int:
    from .calibrate import calibrate

    w = _windows(a)
    per = 12 if a.loo_all else a.loo_per_material
    rows = calibrate(w, modalities=a.modalities, loo_modalities=a.loo_modalities,
                     loo_per_material=per, seed=a.seed, cache_dir=a.cache_dir,
                     log=lambda s: print(s, flush=True))
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(dict(fingerprint=w.fingerprint, rows=rows), indent=1))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrbench.data", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("summary", help="objects, touches, lengths, physics statistics")
    _data_args(p)
    p.set_defaults(fn=cmd_summary)
    p = sub.add_parser("plot", help="example signals and mel spectrograms per material")
    _data_args(p)
    p.add_argument("--out", default="reports/figures", help="folder for the PNG files")
    p.set_defaults(fn=cmd_plot)
    p = sub.add_parser("export", help="write MREO-format processed pickles to DIR")
    p.add_argument("dir")
    _data_args(p)
    p.set_defaults(fn=cmd_export)
    p = sub.add_parser("features", help="build the feature cache and time it")
    _data_args(p)
    p.add_argument("--modalities", nargs="*", help="sets to build (default: all seven)")
    p.set_defaults(fn=cmd_features)
    p = sub.add_parser("calibrate", help="SVM accuracy on 6-fold and leave-one-object-out")
    _data_args(p)
    p.add_argument("--modalities", nargs="+",
                   default=["force_temperature", "force", "temperature", "contact_mic"],
                   help="modality sets scored on stratified 6-fold")
    p.add_argument("--loo-modalities", nargs="*", default=["force_temperature"])
    p.add_argument("--loo-per-material", type=int, default=2,
                   help="held-out objects per material (seeded sample; 0 skips LOO)")
    p.add_argument("--loo-all", action="store_true", help="all 72 leave-one-object-out folds")
    p.add_argument("--json", help="also write the rows as JSON here")
    p.set_defaults(fn=cmd_calibrate)
    a = ap.parse_args(argv)
    try:
        return a.fn(a)
    except ValueError as e:  # our data errors carry the problem and the fix
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    from mrbench.quick_exit import skip_exit_collections

    skip_exit_collections()
    sys.exit(main())
