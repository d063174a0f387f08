"""The GAN against every other model on the same folds (beyond the paper).

Two runs are paired when they share protocol, modality set, labeled fraction, unlabeled pool,
windows, seed and data fingerprint: their fold k then has the same test rows. The test is
chosen by protocol (see `mrbench.report.stats`); marks: `*` the reference model (the GAN) is
significantly better on those folds, `†` significantly worse (two-sided p < ALPHA).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd
from scipy import stats as sps

from mrbench.report.cells import n_groups
from mrbench.report.stats import paired_test

ALPHA = 0.05
BETTER, WORSE = "*", "†"
CONDITION = ["protocol", "modality", "labeled_pct", "unlabeled_per_class", "ft_seconds", "mic_seconds", "seed",
             "fingerprint"]
COLUMNS = CONDITION + ["reference", "baseline", "n", "reference_mean", "baseline_mean", "difference", "test",
                       "statistic", "p", "q", "mark", "reference_run", "baseline_run"]
PAPER_DIFFERENCE = "paper_difference"  # the same margin in the paper's tables, where it prints both cells


def mark(p: float, diff: float) -> str:
    if not np.isfinite(p) or p >= ALPHA or diff == 0:
        return ""
    return BETTER if diff > 0 else WORSE


def compare(runs: pd.DataFrame, run_ids, folds: Callable[[str], pd.Series], reference: str = "gan") -> pd.DataFrame:
    """One row per (condition, baseline): the paired difference reference - baseline in points."""
    used = runs[runs["run_id"].isin(set(run_ids))].copy()
    key = ["|".join(map(str, row)) for row in used[CONDITION].itertuples(index=False)]  # NaN-safe key
    used = used.assign(_key=key).sort_values("start_time", ascending=False, kind="stable")
    used = used.drop_duplicates(["_key", "model"])
    rows = []
    for _, group in used.groupby("_key", sort=False):
        refs = group[group["model"] == reference]
        if refs.empty:
            continue
        ref = refs.iloc[0]
        a_all = folds(ref["run_id"])
        for _, base in group[group["model"] != reference].iterrows():
            b_all = folds(base["run_id"])
            common = a_all.index.intersection(b_all.index)
            if len(common) < 2:
                continue
            a, b = 100 * a_all.loc[common].to_numpy(), 100 * b_all.loc[common].to_numpy()
            res = paired_test(a, b, ref["protocol"], n_groups(ref))
            rows.append({**{c: ref[c] for c in CONDITION}, "reference": reference, "baseline": base["model"],
                         "n": res.n, "reference_mean": a.mean(), "baseline_mean": b.mean(),
                         "difference": res.mean_diff, "test": res.test, "statistic": res.statistic, "p": res.p,
                         "reference_run": ref["run_id"], "baseline_run": base["run_id"]})
    df = pd.DataFrame(rows, columns=[c for c in COLUMNS if c not in ("q", "mark")])
    ok = df["p"].notna()
    df["q"] = np.nan
    if ok.any():
        df.loc[ok, "q"] = sps.false_discovery_control(df.loc[ok, "p"].to_numpy(), method="bh")
    df["mark"] = [mark(p, d) for p, d in zip(df["p"], df["difference"])]
    return df[COLUMNS].sort_values(["protocol", "modality", "baseline", "labeled_pct"], kind="stable",
                                   ignore_index=True)


def with_paper_difference(comparisons: pd.DataFrame, cells: pd.DataFrame) -> pd.DataFrame:
    """Add the paper's margin beside each measured one: the paper's value of the reference run's
    cell minus that of the baseline run's cell (the GAN's rows and the baselines' sit in different
    tables, e.g. 1 and 2; a run placed in several takes its lowest-numbered table's value)."""
    placed = cells.dropna(subset=["run_id", "paper"]).sort_values("table", kind="stable")
    paper = placed.drop_duplicates("run_id").set_index("run_id")["paper"]
    out = comparisons.copy()
    out[PAPER_DIFFERENCE] = [paper.get(a, np.nan) - paper.get(b, np.nan)
                             for a, b in zip(out["reference_run"], out["baseline_run"])]
    cols = list(COLUMNS)
    cols.insert(cols.index("difference") + 1, PAPER_DIFFERENCE)
    return out[cols]


def annotate(cells: pd.DataFrame, comparisons: pd.DataFrame) -> pd.DataFrame:
    """Add to each baseline cell its paired test against the reference (test, p, q, mark) and the
    margin reference - this model, measured and in the paper."""
    c = comparisons.rename(columns={"baseline_run": "run_id", "p": "p_vs_reference", "q": "q_vs_reference",
                                    "difference": "reference_margin", PAPER_DIFFERENCE: "paper_reference_margin"})
    c = c[["run_id", "test", "p_vs_reference", "q_vs_reference", "mark", "reference_margin",
           "paper_reference_margin"]].drop_duplicates("run_id")
    out = cells.merge(c, on="run_id", how="left")
    for col in ("mark", "test"):
        out[col] = [v if isinstance(v, str) else "" for v in out[col]]
    return out
