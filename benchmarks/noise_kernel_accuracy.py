"""Does mrbench's C noise kernel train the GAN like torch.randn's noise? Paired over seeds.

The kernel (``mrbench/fast_noise.py``) draws N(0, std^2) from another generator than torch.randn,
so single runs differ; what must not differ is the distribution of results. This trains the
semi-supervised GAN and the same network without the unlabeled loss on the elongated-cluster
problem of ``tests/test_gan.py`` (one labeled row per class), for seeds [first, last), once with
each noise source (``MRBENCH_FAST_NOISE=0`` selects torch.randn), two processes side by side,
and prints the paired comparison.

    python benchmarks/noise_kernel_accuracy.py 30 90      # ~5 min on 2 cores
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KW = dict(disc_hidden=(64, 32, 32), gen_hidden=(64, 64), noise_dim=16, epochs=40, device="cpu")


def scores(first: int, last: int) -> dict:
    """Test accuracies of the GAN ('semi') and the labels-only network ('sup') per seed."""
    import torch

    torch.set_num_threads(1)
    sys.path.insert(0, str(ROOT / "tests"))
    from test_gan import _elongated_clusters

    from mrbench import fast_noise
    from mrbench.gan import GANClassifier

    out = {"semi": [], "sup": [], "noise": fast_noise.kernel_status()}
    for seed in range(first, last):
        X, y_semi, X_test, y_test = _elongated_clusters(seed)
        out["semi"].append(GANClassifier(random_state=seed, **KW).fit(X, y_semi).score(X_test, y_test))
        out["sup"].append(GANClassifier(random_state=seed, unlabeled_weight=0.0, **KW)
                          .fit(X, y_semi).score(X_test, y_test))
    return out


def main(argv: list[str]) -> int:
    if argv and argv[0] == "--worker":
        print(json.dumps(scores(int(argv[1]), int(argv[2]))))
        return 0
    first, last = (int(a) for a in argv[:2]) if len(argv) >= 2 else (30, 90)
    procs = {}
    for name, flag in (("kernel", "1"), ("torch.randn", "0")):
        env = {**os.environ, "MRBENCH_FAST_NOISE": flag, "OMP_NUM_THREADS": "1"}
        procs[name] = subprocess.Popen([sys.executable, __file__, "--worker", str(first), str(last)],
                                       env=env, stdout=subprocess.PIPE, text=True, cwd=ROOT)
    res = {name: json.loads(p.communicate()[0].strip().splitlines()[-1]) for name, p in procs.items()}
    from scipy.stats import ttest_rel

    k, t = (np.array(res[n]["semi"]) for n in ("kernel", "torch.randn"))
    for name, r in res.items():
        semi, sup = np.array(r["semi"]), np.array(r["sup"])
        print(f"{name:12s} GAN {semi.mean():.4f}  labels only {sup.mean():.4f}  "
              f"margin {np.mean(semi - sup):+.4f}  [{r['noise']['reason']}]")
    print(f"seeds {first}..{last - 1}: GAN kernel - torch.randn = {np.mean(k - t):+.4f} "
          f"(paired t-test p = {ttest_rel(k, t).pvalue:.3f}; kernel higher on {(k > t).sum()}, "
          f"lower on {(k < t).sum()} seeds)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
