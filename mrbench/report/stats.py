"""Statistics over cross-validation folds: intervals for one cell, paired tests between models.

Why these tests:

- Stratified 6-fold (`kfold6`): the Nadeau-Bengio corrected resampled t-test
  (Nadeau & Bengio 2003; Bouckaert & Frank 2004). Any two training folds share 4/5 of
  their rows, so fold scores are positively correlated and a plain paired t-test (variance
  / k) is overconfident: its type-I error is far above the nominal 5 %. The correction
  inflates the variance of the mean difference to (1/k + n_test/n_train) * s^2, with
  n_test/n_train = 1/5 for 6-fold, and keeps Student's t with k - 1 degrees of freedom.
- Leave-one-object-out (`loo`): an exact sign-flip (paired permutation) test of the mean
  per-object difference. Each fold tests one held-out object, so a fold's accuracy is a
  per-object score: bounded, often 0 or 100 %, far from normal, with many ties; a t-test's
  normality assumption fails and the Wilcoxon signed-rank test tests a median shift and has
  to drop zero differences. Flipping the sign of each object's difference tests exactly
  the quantity the table reports (the mean over objects) under the null that either model
  is as likely to win on an object; it is exact (all 2^n sign patterns) up to 2^16 and a
  seeded Monte-Carlo over 200,000 patterns beyond (72 folds). It conditions on the training
  data, i.e. asks whether the gap generalises over objects.

Both are two-sided; p-values are per comparison (the report also gives Benjamini-Hochberg
q-values over all comparisons it makes).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

KFOLD_SPLITS = 6
EXACT_UP_TO = 16
MONTE_CARLO_RESAMPLES = 200_000


def split_ratio(protocol: str, n_groups: float | None = None) -> float:
    """n_test / n_train of one split: 1/5 for 6-fold, 1/(objects - 1) for leave-one-object-out."""
    if protocol == "loo":
        g = n_groups if n_groups and np.isfinite(n_groups) and n_groups > 1 else 72
        return 1.0 / (g - 1)
    return 1.0 / (KFOLD_SPLITS - 1)


def corrected_ci(values, ratio: float, level: float = 0.95) -> tuple[float, float]:
    """Student-t interval for the mean fold score with the Nadeau-Bengio variance correction."""
    x = np.asarray(values, dtype=float)
    n = len(x)
    if n < 2:
        return (np.nan, np.nan)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * np.sqrt((1.0 / n + ratio) * x.var(ddof=1))
    return (x.mean() - half, x.mean() + half)


def bounded_ci(accuracies, n_test: float, ratio: float, level: float = 0.95) -> tuple[float, float]:
    """Interval for a mean fold accuracy (fractions) that cannot leave [0, 1].

    A t-interval on the accuracies themselves is symmetric and unbounded: on 2 folds
    (t = 12.7) it ran from -217 % to 284 %. Here the same Nadeau-Bengio corrected t is applied
    on the arcsine-square-root scale, asin(sqrt(p)), the variance-stabilising scale of a binomial
    proportion (one fold of n test rows has variance 1 / (4 n) there at every accuracy), centred at
    the mean accuracy's transform, its spread the folds' variance on that scale, and mapped back:
    bounded by construction and finite at 0 and 1. (The logit scale used before blew up near 100 %:
    folds of 99.7, 100.0 and 99.3 % gave 73.5-100 %, a 1,200-row fold at 100 % sitting ~2 logits
    above one at 99.7 %.) When every fold scores the same, the spread is the binomial 1 / (4 n).
    """
    x = np.asarray(accuracies, dtype=float)
    k = len(x)
    if k < 2:
        return (np.nan, np.nan)
    scaled = np.arcsin(np.sqrt(np.clip(x, 0.0, 1.0)))
    var = scaled.var(ddof=1)
    if var == 0:
        var = 1.0 / (4.0 * float(n_test))
    half = stats.t.ppf(0.5 + level / 2, k - 1) * np.sqrt((1.0 / k + ratio) * var)
    centre = np.arcsin(np.sqrt(np.clip(x.mean(), 0.0, 1.0)))
    lo, hi = np.clip([centre - half, centre + half], 0.0, np.pi / 2)
    return (float(np.sin(lo) ** 2), float(np.sin(hi) ** 2))


def corrected_ttest(diffs, ratio: float) -> tuple[float, float]:
    """Nadeau-Bengio corrected resampled t-test on per-fold differences: (t, two-sided p)."""
    d = np.asarray(diffs, dtype=float)
    n = len(d)
    if n < 2:
        return (np.nan, np.nan)
    var = d.var(ddof=1)
    if var == 0:
        return (0.0, 1.0) if d.mean() == 0 else (np.copysign(np.inf, d.mean()), 0.0)
    t = d.mean() / np.sqrt((1.0 / n + ratio) * var)
    return (float(t), float(2 * stats.t.sf(abs(t), n - 1)))


def sign_flip_test(diffs, seed: int = 0) -> float:
    """Two-sided sign-flip permutation p-value for the mean of paired differences.

    Exact enumeration of all 2^n sign patterns for n <= 16; beyond, a seeded Monte-Carlo
    sample with the (count + 1) / (B + 1) estimate, which never returns 0. (Written with
    numpy rather than `scipy.stats.permutation_test`, which gives the same p-values but
    takes seconds per 72-fold comparison.)
    """
    d = np.asarray(diffs, dtype=float)
    n = len(d)
    if n == 0:
        return np.nan
    if not np.any(d):
        return 1.0
    observed = abs(d.mean()) * (1 - 1e-12)
    if n <= EXACT_UP_TO:
        bits = (np.arange(2 ** n)[:, None] >> np.arange(n)) & 1
        means = np.abs((1 - 2 * bits) @ d) / n
        return float(np.mean(means >= observed))
    rng = np.random.default_rng(seed)
    hits, done = 0, 0
    while done < MONTE_CARLO_RESAMPLES:
        b = min(20_000, MONTE_CARLO_RESAMPLES - done)
        signs = rng.integers(0, 2, size=(b, n)) * 2 - 1
        hits += int(np.sum(np.abs(signs @ d) / n >= observed))
        done += b
    return (hits + 1) / (done + 1)


@dataclass(frozen=True)
class PairedResult:
    test: str
    n: int
    mean_diff: float  # a - b, in the units of the inputs
    statistic: float
    p: float


def paired_test(a, b, protocol: str, n_groups: float | None = None) -> PairedResult:
    """Compare two models' scores on the same folds (a[i] and b[i] from fold i)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired scores need the same folds: {a.shape} vs {b.shape}")
    d = a - b
    mean = float(d.mean()) if len(d) else np.nan
    if protocol == "loo":
        return PairedResult("sign-flip permutation", len(d), mean, mean, sign_flip_test(d))
    t, p = corrected_ttest(d, split_ratio(protocol, n_groups))
    return PairedResult("Nadeau-Bengio corrected t", len(d), mean, t, p)
