"""Batched folds vs one fold at a time, at many seeds: do the per-fold accuracies agree?

The test (tests/test_fold_batching.py) runs 6 seeds; this runs more and prints both routes'
mean and sd and a Kolmogorov-Smirnov p-value. Usage: python benchmarks/fold_batching_agreement.py
[n_seeds, default 30]; MRBENCH_FAST_NOISE=0 compares with torch.randn noise.
"""

import sys
from pathlib import Path

import numpy as np
import torch
from scipy.stats import ks_2samp

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    torch.set_num_threads(1)
    sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
    from test_fold_batching import agreement_accuracies

    n_seeds = int(argv[0]) if argv else 30
    batched, alone = agreement_accuracies(range(n_seeds))
    for name, acc in (("batched", batched), ("one at a time", alone)):
        print(f"{name:14s} mean {acc.mean():.3f} sd {acc.std():.3f} per fold {np.round(acc.mean(0), 3)}")
    print(f"Kolmogorov-Smirnov p = {ks_2samp(batched.ravel(), alone.ravel()).pvalue:.2f} "
          f"({n_seeds} seeds x {batched.shape[1]} folds)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
