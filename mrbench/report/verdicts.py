"""The paper's headline claims (docs/PROTOCOL.md, last section), checked against this report's cells.

Each verdict is one of: holds, partly, does not hold, not measured (a needed cell has no
finished run), not comparable (a run time on a reduced profile), or inconclusive: the cells
exist but cannot carry the claim, because
- a cell has fewer than MIN_FOLDS folds (two folds give no usable spread), or
- a model trained for fewer epochs than the convergence study found it needs
  (`mrbench.convergence.thresholds`; the paper's 100 when no study is published), or
- the data are too small to hold the protocol (fewer labeled touches per material than the
  paper's int(10 p), e.g. the smoke profile's single labeled touch).
Every row says what it stands on: profile, data source, epochs per model and folds.

How a claim is read, so a verdict can be argued with (TOLERANCE and the floors below):
- a stated accuracy ("96.2 %") holds when the measured mean is at least the paper's number
  minus TOLERANCE points; "> 95 %" when the mean is above 95;
- GAN vs SVM and MLP: the GAN beats the better of the two in every 6-fold cell at <= 16 %
  labeled, by at least GAIN_FLOOR points somewhere (the paper: up to ~10); partly when it beats
  them in some; the paired tests are counted beside it;
- leave-one-object-out far below 6-fold: the GAN's LOO cell is below its 6-fold cell in every
  matched (modality, labeled %) and by at least FAR_BELOW points on average (the paper: ~18);
- force+temperature best at few labels: the best of the seven modality sets at 1 % and 2 %
  labeled and within TOLERANCE of the best at 4 % (the paper ties all three modalities there);
  a fraction is read only once every set ran at it, and one not read counts neither way;
- more unlabeled data helps: per modality set, accuracy rises from the smallest to the largest
  pool by at least POOL_GAIN points with Spearman's rho >= POOL_RHO over the pools;
- short windows hurt force/temperature more than the microphone: at every window <= 0.5 s that
  both schedules share, force+temperature loses more points from its longest window (4 s) than
  the microphone loses from its own (1 s); both longest windows must have run;
- little benefit for leave-one-object-out: the GAN's mean gain over the better supervised model
  across the leave-one-object-out cells is at most TOLERANCE points.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from mrbench import time_estimate

TOLERANCE = 2.0
GAIN_FLOOR = 5.0
FAR_BELOW = 10.0
POOL_GAIN = 5.0
POOL_RHO = 0.7
FEW_LABELS = 16.0
MIN_FOLDS = 3
ALL3 = "force_temperature_contact_mic"
FT = "force_temperature"
MIC = "contact_mic"
INCONCLUSIVE_RULE = (f"A verdict is inconclusive when its cells have fewer than {MIN_FOLDS} folds, a budget below "
                     "the convergence study's threshold, or data too small for the protocol")
COLUMNS = ["claim", "status", "evidence", "paper", "reason", "profile", "data_source", "epochs", "n_folds"]


def _measured(cells: pd.DataFrame) -> pd.DataFrame:
    return cells[cells["n"] > 0]


def _pick(cells, table, model="gan", modality=None, protocol=None) -> pd.DataFrame:
    c = cells[(cells["table"] == table) & (cells["model"] == model)]
    if modality is not None:
        c = c[c["modality"] == modality]
    if protocol is not None:
        c = c[c["protocol"] == protocol]
    return c


def _cell(cells: pd.DataFrame, table: int, model: str, modality: str, value: str) -> pd.Series | None:
    hit = cells[(cells["table"] == table) & (cells["model"] == model) & (cells["modality"] == modality)
                & (cells["value"] == value)]
    return hit.iloc[0] if len(hit) else None


def _fmt(c: pd.Series) -> str:
    ci = "" if np.isnan(c["ci95_low"]) else f", 95 % CI {c['ci95_low']:.1f} to {c['ci95_high']:.1f}"
    return f"{c['mean']:.1f} % (n={c['n']}{ci})"


def _row(claim, status, evidence, paper="", used=None):
    return {"claim": claim, "status": status, "evidence": evidence, "paper": paper,
            "_used": used if used is not None else pd.DataFrame()}


def _accuracy_claim(cells, claim, table, modality, value, above=None):
    c = _cell(cells, table, "gan", modality, value)
    if c is None or c["n"] == 0:
        return _row(claim, "not measured", f"no finished GAN run for table {table}, {modality}, {value}",
                    "" if c is None else f"{c['paper']:.1f} %")
    if above is not None:
        ok, rule = c["mean"] > above, f"> {above:g} %"
    else:
        ok, rule = c["mean"] >= c["paper"] - TOLERANCE, f">= paper - {TOLERANCE:g} = {c['paper'] - TOLERANCE:.1f} %"
    return _row(claim, "holds" if ok else "does not hold", f"measured {_fmt(c)}; rule {rule}",
                f"{c['paper']:.1f} %", c.to_frame().T)


def _gains(cells, gan_table, base_table, max_pct=None):
    """GAN minus the better of SVM/MLP per (modality, labeled %) where all three were measured;
    also returns the cells used."""
    g = _measured(_pick(cells, gan_table))
    b = _measured(cells[(cells["table"] == base_table) & cells["model"].isin(["svm", "mlp"])])
    if max_pct is not None:
        g = g[g["value"].astype(float) <= max_pct]
    both = b.groupby(["modality", "value"]).filter(lambda x: x["model"].nunique() == 2)
    best = both.groupby(["modality", "value"]).agg(best=("mean", "max"), paper_best=("paper", "max"))
    m = g.set_index(["modality", "value"])[["mean", "paper"]].join(best, how="inner")
    m["gain"] = m["mean"] - m["best"]
    m["paper_gain"] = m["paper"] - m["paper_best"]
    keys = set(m.index)
    used = pd.concat([g, both])
    used = used[[k in keys for k in zip(used["modality"], used["value"])]]
    return m, used


def _significant(comparisons, protocol, max_pct=None):
    c = comparisons[(comparisons["protocol"] == protocol) & comparisons["baseline"].isin(["svm", "mlp"])]
    if max_pct is not None:
        c = c[c["labeled_pct"] <= max_pct]
    if not len(c):
        return "no paired comparisons"
    better = int((c["mark"] == "*").sum())
    return f"GAN significantly better in {better} of {len(c)} paired comparisons (5 %)"


def _ft_headline(comparisons) -> str:
    """The headline cell's paired result: GAN minus SVM and MLP, force+temperature, 4 %, 6-fold."""
    if comparisons.empty or "modality" not in comparisons:
        return ""
    c = comparisons[(comparisons["protocol"] == "kfold6") & (comparisons["modality"] == FT)
                    & (comparisons["labeled_pct"] == 4) & comparisons["baseline"].isin(["svm", "mlp"])]
    parts = [f"GAN - {r['baseline'].upper()} {r['difference']:+.1f} points ({r['test']}, p={r['p']:.3g}, n={r['n']})"
             for _, r in c.iterrows()]
    return ("; force+temperature at 4 %: " + ", ".join(parts)) if parts else ""


def _beats_baselines(cells, comparisons):
    claim = f"semi-supervised GAN beats supervised SVM and MLP with <= {FEW_LABELS:g} % labeled (6-fold), by up to ~10 points"
    m, used = _gains(cells, 1, 2, max_pct=FEW_LABELS)
    if m.empty:
        return _row(claim, "not measured", f"no 6-fold cell at <= {FEW_LABELS:g} % labeled with the GAN, SVM and MLP "
                    "all measured")
    wins = int((m["gain"] > 0).sum())
    status = "holds" if wins == len(m) and m["gain"].max() >= GAIN_FLOOR else "partly" if wins else "does not hold"
    return _row(claim, status, f"GAN minus the better of SVM/MLP: {m['gain'].min():+.1f} to {m['gain'].max():+.1f} "
                f"points, positive in {wins} of {len(m)} cells; {_significant(comparisons, 'kfold6', FEW_LABELS)}"
                f"{_ft_headline(comparisons)}",
                f"{m['paper_gain'].min():+.1f} to {m['paper_gain'].max():+.1f} points", used)


def _loo_little_benefit(cells, comparisons):
    claim = "little benefit from the GAN for leave-one-object-out"
    m, used = _gains(cells, 3, 4)
    if m.empty:
        return _row(claim, "not measured", "no leave-one-object-out cell with the GAN, SVM and MLP all measured")
    ok = m["gain"].mean() <= TOLERANCE
    return _row(claim, "holds" if ok else "does not hold",
                f"mean gain over the better of SVM/MLP {m['gain'].mean():+.1f} points (range {m['gain'].min():+.1f} "
                f"to {m['gain'].max():+.1f}, {len(m)} cells); {_significant(comparisons, 'loo')}",
                f"mean {m['paper_gain'].mean():+.1f} points", used)


def _loo_far_below(cells):
    claim = "leave-one-object-out accuracy far below 6-fold (the GAN, same modality set and labels)"
    k = _measured(_pick(cells, 1, protocol="kfold6"))
    lo = _measured(_pick(cells, 3, protocol="loo"))
    m = k[["modality", "value", "mean", "paper"]].merge(lo[["modality", "value", "mean", "paper"]],
                                                        on=["modality", "value"], suffixes=("", "_loo"))
    m = m.set_index(["modality", "value"])
    if m.empty:
        return _row(claim, "not measured", "no (modality, labeled %) with both a 6-fold and a leave-one-object-out GAN cell")
    gap = m["mean"] - m["mean_loo"]
    paper_gap = m["paper"] - m["paper_loo"]
    status = ("holds" if (gap > 0).all() and gap.mean() >= FAR_BELOW else "partly" if (gap > 0).any()
              else "does not hold")
    keys = set(m.index)
    used = pd.concat([k, lo])
    used = used[[x in keys for x in zip(used["modality"], used["value"])]]
    return _row(claim, status, f"6-fold minus leave-one-object-out {gap.min():+.1f} to {gap.max():+.1f} points, mean "
                f"{gap.mean():+.1f} over {len(m)} cells; rule: below in every cell, by >= {FAR_BELOW:g} on average",
                f"{paper_gap.min():+.1f} to {paper_gap.max():+.1f}, mean {paper_gap.mean():+.1f} points", used)


def _ft_best_few_labels(cells):
    claim = "force+temperature is the best modality set with few labels (1-4 %, 6-fold)"
    grid = _pick(cells, 1, protocol="kfold6")
    grid = grid[grid["value"].isin(["1", "2", "4"])]
    t = _measured(grid)
    # "Best" is against every set of the table: a fraction counts only once all of them ran there.
    complete = [v for v, g in grid.groupby("value", sort=False)
                if set(g["modality"]) == set(t[t["value"] == v]["modality"])]
    if not complete:
        have = "; ".join(f"{v} %: {t[t['value'] == v]['modality'].nunique()} of "
                         f"{grid[grid['value'] == v]['modality'].nunique()} sets"
                         for v in ("1", "2", "4") if v in set(grid["value"]))
        return _row(claim, "not measured", "table 1 has no fraction of 1-4 % labeled with every modality set "
                    f"measured ({have or 'no cells'})")
    t = t[t["value"].isin(complete)]
    parts, best_at, close_at_4 = [], [], None  # None: 4 % not read (not every set ran there)
    for value, g in t.groupby("value", sort=False):
        if FT not in set(g["modality"]):
            continue
        ft = g[g["modality"] == FT]["mean"].iloc[0]
        rival = g[g["modality"] != FT].sort_values("mean").iloc[-1]
        parts.append(f"{value} %: {ft:.1f} vs best other {rival['modality']} {rival['mean']:.1f}")
        if value == "4":
            close_at_4 = ft >= rival["mean"] - TOLERANCE
        elif ft > rival["mean"]:
            best_at.append(value)
    lows = [v for v in ("1", "2") if v in set(t[t["modality"] == FT]["value"])]
    status = ("holds" if lows and len(best_at) == len(lows) and close_at_4 is not False else
              "partly" if best_at or close_at_4 else "does not hold")
    p = cells[(cells["table"] == 1) & cells["value"].isin(["1", "2", "4"])]
    paper = "; ".join(f"{v} %: {p[(p['value'] == v) & (p['modality'] == FT)]['paper'].iloc[0]:.1f} vs "
                      f"{p[(p['value'] == v) & (p['modality'] != FT)]['paper'].max():.1f}"
                      for v in ("1", "2", "4") if len(p[(p["value"] == v) & (p["modality"] == FT)]))
    return _row(claim, status, "; ".join(parts) + f" (rule: best at 1 and 2 %, within {TOLERANCE:g} at 4 %)", paper, t)


def _pool_helps(cells):
    claim = "accuracy rises with the unlabeled pool (table 6, 40 labeled per material)"
    t = _measured(_pick(cells, 6))
    if t.empty:
        return _row(claim, "not measured", "no table 6 cell measured")
    parts, verdict, paper = [], [], []
    for mod, g in t.groupby("modality", sort=False):
        g = g.assign(u=g["value"].astype(float)).sort_values("u")
        if len(g) < 3:
            parts.append(f"{mod}: {len(g)} pools measured (need 3)")
            verdict.append(None)
            continue
        rise = g["mean"].iloc[-1] - g["mean"].iloc[0]
        rho = stats.spearmanr(g["u"], g["mean"]).statistic
        parts.append(f"{mod}: {rise:+.1f} points from u={g['u'].iloc[0]:g} to u={g['u'].iloc[-1]:g}, "
                     f"Spearman rho {rho:.2f}")
        verdict.append("strong" if rise >= POOL_GAIN and rho >= POOL_RHO else "weak" if rise > 0 else "none")
        paper.append(f"{mod}: {g['paper'].iloc[-1] - g['paper'].iloc[0]:+.1f} points")
    known = [v for v in verdict if v is not None]
    if not known:
        return _row(claim, "not measured", "; ".join(parts))
    status = ("holds" if all(v == "strong" for v in known) else
              "partly" if any(v != "none" for v in known) else "does not hold")
    return _row(claim, status, "; ".join(parts) + f" (rule: >= {POOL_GAIN:g} points and rho >= {POOL_RHO:g})",
                "; ".join(paper), t)


def _short_windows(cells):
    claim = "short contact windows hurt force+temperature more than the microphone (table 5, fully labeled)"
    ft_grid, mic_grid = _pick(cells, 5, modality=FT), _pick(cells, 5, modality=MIC)
    ft, mic = _measured(ft_grid), _measured(mic_grid)
    if len(ft) < 2 or len(mic) < 2:
        return _row(claim, "not measured", "table 5 needs at least two windows of force+temperature and of the microphone")
    # A loss is counted from the set's longest window of the table, not from its longest one measured so far.
    missing = [f"{name} {g['value'].astype(float).max():g} s" for name, g, m in
               (("force+temperature", ft_grid, ft), ("microphone", mic_grid, mic))
               if g["value"].astype(float).max() not in set(m["value"].astype(float))]
    if missing:
        return _row(claim, "not measured", "table 5 lacks the longest window the losses are counted from: "
                    + ", ".join(missing))

    def drops(g):
        g = g.assign(s=g["value"].astype(float)).set_index("s").sort_index()
        return g["mean"].iloc[-1] - g["mean"], g["paper"].iloc[-1] - g["paper"]

    d_ft, p_ft = drops(ft)
    d_mic, p_mic = drops(mic)
    shared = sorted(s for s in set(d_ft.index) & set(d_mic.index) if s <= 0.5)
    if not shared:
        return _row(claim, "not measured", "no window <= 0.5 s measured for both force+temperature and the microphone")
    worse = [s for s in shared if d_ft[s] > d_mic[s]]
    status = "holds" if len(worse) == len(shared) else "partly" if worse else "does not hold"
    # Signed changes from the longest window: a set that gains reads "+", never "--".
    ev = "; ".join(f"{s:g} s: force+temperature {-d_ft[s]:+.1f}, microphone {-d_mic[s]:+.1f} points" for s in shared)
    paper = "; ".join(f"{s:g} s: {-p_ft[s]:+.1f} vs {-p_mic[s]:+.1f}" for s in shared if s in p_ft and s in p_mic)
    return _row(claim, status, ev + " (change from each set's longest window)", paper, pd.concat([ft, mic]))


def _gan_seconds(runs: pd.DataFrame) -> pd.Series:
    """Each point's GAN time: its wall time, or its folds' fit time where that is larger.

    A point resumed from the folds an interrupted attempt completed logs only its last attempt's
    wall time; its folds' fit times (kept ones included) still hold all the training. The GAN fits
    its folds one after another (or as one batched model, each fold then logging its share) unless
    `fold_jobs` asked for several processes, so the folds' fit time is their sum over that count.
    """
    wall = runs["wall_time"].astype(float)
    if not {"fit_time_mean", "n_folds"} <= set(runs.columns):
        return wall
    jobs = runs.get("fold_jobs", pd.Series("", index=runs.index)).map(time_estimate.fold_processes)
    folds = runs["fit_time_mean"].astype(float) * runs["n_folds"].astype(float) / jobs
    return np.fmax(wall, folds)  # a Series: NaN on one side takes the other


def _runtime(cells, runs, profile):
    claim = "the GAN runs of tables 1, 3 and 6 take several hours with a GPU"
    used = cells[cells["table"].isin([1, 3, 6]) & (cells["model"] == "gan")]
    measured = used[used["n"] > 0]
    if measured.empty:
        return _row(claim, "not measured", "no GAN run in tables 1, 3, 6")
    r = runs[runs["run_id"].isin(set(measured["run_id"]))]
    hours = _gan_seconds(r).sum() / 3600
    devices = ", ".join(sorted(set(r["device"]))) or "unknown device"
    text = f"{hours:.2f} h for {len(r)} runs ({len(measured)} of {len(used)} cells) on {devices}"
    gpu = all(str(d).startswith("cuda") for d in r["device"])
    if profile != "paper" or len(measured) < len(used) or not gpu:
        why = ("profile " + profile if profile != "paper" else
               "cells missing" if len(measured) < len(used) else "not on a GPU")
        row = _row(claim, "not comparable", f"{text} ({why})", "several hours", measured)
        row["_timing"] = True
        return row
    row = _row(claim, "holds" if hours >= 1 else "does not hold (faster)", text, "several hours", measured)
    row["_timing"] = True
    return row


def _basis(used: pd.DataFrame, thresholds: dict[str, int]) -> tuple[str, str, str, str, list[str]]:
    """(profile, data source, epochs, folds, reasons it cannot carry a claim) of the cells used."""
    if used is None or used.empty:
        return "", "", "", "", []
    col = lambda name: used[name] if name in used else pd.Series([np.nan] * len(used), index=used.index)  # noqa: E731
    epochs = {}
    for model, g in used.groupby("model"):
        e = pd.to_numeric(col("epochs").loc[g.index], errors="coerce").dropna()
        if len(e):
            epochs[model] = (int(e.min()), int(e.max()))
    ep_text = ", ".join(f"{m} {lo}" + (f"-{hi}" if hi != lo else "") for m, (lo, hi) in sorted(epochs.items()))
    n = used["n"].astype(int)
    n_text = f"{n.min()}" if n.min() == n.max() else f"{n.min()}-{n.max()}"
    reasons = []
    if n.min() < MIN_FOLDS:
        reasons.append(f"{int((n < MIN_FOLDS).sum())} of its {len(used)} cells have fewer than {MIN_FOLDS} folds")
    short = [f"{m} {lo} epochs (study threshold {thresholds[m]})" for m, (lo, _) in sorted(epochs.items())
             if m in thresholds and lo < thresholds[m]]
    unknown = sorted(set(used["model"]) & set(thresholds) - set(epochs))
    if unknown:
        short += [f"{m} epochs not recorded" for m in unknown]
    if short:
        reasons.append("budget below the convergence study's threshold: " + ", ".join(short))
    per = pd.to_numeric(col("labeled_per_material"), errors="coerce")
    pct = pd.to_numeric(used["value"], errors="coerce").where(used["axis"] == "labeled_pct")
    want = np.floor(10 * pct + 1e-9)
    small = (per < want) & per.notna() & want.notna()
    if "table" in used and (used["table"] == 6).any():
        small |= (used["table"] == 6) & (per < 40)
    if small.any():
        reasons.append(f"data too small for the protocol: {int(small.sum())} cell(s) have fewer labeled touches per "
                       f"material than the paper's int(10 p) (as few as {int(per[small].min())})")
    profiles = ", ".join(sorted(set(col("profile").dropna().astype(str))))
    sources = ", ".join(sorted(set(col("data_source").dropna().astype(str))))
    return profiles, sources, ep_text, n_text, reasons


def verdicts(cells: pd.DataFrame, comparisons: pd.DataFrame, runs: pd.DataFrame, profile: str,
             thresholds: dict[str, int] | None = None) -> pd.DataFrame:
    """One row per headline claim with what it stands on (COLUMNS). `thresholds`: the least
    epochs per model the convergence study accepts (default: the published study's)."""
    if thresholds is None:
        from mrbench.convergence.thresholds import study_thresholds

        thresholds = study_thresholds()
    rows = [
        _accuracy_claim(cells, "~90 % with 92 % of the training data unlabeled (8 % labeled, all modalities)",
                        1, ALL3, "8"),
        _accuracy_claim(cells, "96.2 % with all three modalities fully labeled", 1, ALL3, "100"),
        _accuracy_claim(cells, "> 95 % with half of the data unlabeled (all modalities)", 1, ALL3, "50", above=95),
        _accuracy_claim(cells, "92.4 % with 0.5 s of force + temperature (fully labeled)", 5, FT, "0.5"),
        _beats_baselines(cells, comparisons),
        _loo_little_benefit(cells, comparisons),
        _loo_far_below(cells),
        _ft_best_few_labels(cells),
        _pool_helps(cells),
        _short_windows(cells),
        _runtime(cells, runs, profile),
    ]
    out = []
    for r in rows:
        prof, src, ep, n, reasons = _basis(r.pop("_used"), thresholds)
        timing = r.pop("_timing", False)
        if reasons and r["status"] not in ("not measured",) and not timing:
            r["evidence"] = f"{r['evidence']} [would read: {r['status']}]"
            r["status"] = "inconclusive"
        out.append({**r, "reason": "; ".join(reasons) if not timing else "", "profile": prof or profile,
                    "data_source": src, "epochs": ep, "n_folds": n})
    return pd.DataFrame(out, columns=COLUMNS)
