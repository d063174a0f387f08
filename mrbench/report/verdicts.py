"""The paper's headline claims (docs/PROTOCOL.md, last section), checked against this report's cells.

Each verdict is one of: holds, partly, does not hold, not measured (a needed cell has no
finished run), not comparable (the measurement exists but cannot speak to the claim, e.g. a
run time on a reduced profile). How a claim is read, so a verdict can be argued with:
- a stated accuracy ("96.2 %", "~90 %") holds when the measured mean is at least the paper's
  own number for that cell minus TOLERANCE points;
- "> 95 %" holds when the measured mean is above 95;
- "improves by up to ~10 points when less than half is labeled" holds when the GAN beats the
  better of SVM and MLP in every measured k-fold cell below 50 % labeled and the largest gain
  is at least GAIN_FLOOR points (same order as 10); partly when it beats them somewhere;
- "little benefit for leave-one-object-out" holds when the GAN's mean gain over the better
  supervised model across the leave-one-object-out cells is at most TOLERANCE points.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

TOLERANCE = 2.0
GAIN_FLOOR = 5.0
ALL3 = "force_temperature_contact_mic"
FT = "force_temperature"


def _cell(cells: pd.DataFrame, table: int, model: str, modality: str, value: str) -> pd.Series | None:
    hit = cells[(cells["table"] == table) & (cells["model"] == model) & (cells["modality"] == modality)
                & (cells["value"] == value)]
    return hit.iloc[0] if len(hit) else None


def _fmt(c: pd.Series) -> str:
    ci = "" if np.isnan(c["ci95_low"]) else f", 95 % CI {c['ci95_low']:.1f} to {c['ci95_high']:.1f}"
    return f"{c['mean']:.1f} % (n={c['n']}{ci})"


def _accuracy_claim(cells, claim, table, modality, value, above=None):
    c = _cell(cells, table, "gan", modality, value)
    if c is None or c["n"] == 0:
        return {"claim": claim, "status": "not measured", "evidence": f"no finished GAN run for table {table}, "
                f"{modality}, {value}", "paper": "" if c is None else f"{c['paper']:.1f} %"}
    if above is not None:
        ok = c["mean"] > above
        rule = f"> {above:g} %"
    else:
        ok = c["mean"] >= c["paper"] - TOLERANCE
        rule = f">= paper - {TOLERANCE:g} = {c['paper'] - TOLERANCE:.1f} %"
    return {"claim": claim, "status": "holds" if ok else "does not hold",
            "evidence": f"measured {_fmt(c)}; rule {rule}", "paper": f"{c['paper']:.1f} %"}


def _gains(cells, gan_table, base_table, only_below_50):
    """GAN minus the better of SVM/MLP per (modality, labeled %) where all three were measured."""
    g = cells[(cells["table"] == gan_table) & (cells["model"] == "gan") & (cells["n"] > 0)]
    b = cells[(cells["table"] == base_table) & cells["model"].isin(["svm", "mlp"]) & (cells["n"] > 0)]
    if only_below_50:
        g = g[g["value"].astype(float) < 50]
    both = b.groupby(["modality", "value"]).filter(lambda x: x["model"].nunique() == 2)
    best = both.groupby(["modality", "value"]).agg(best=("mean", "max"), paper_best=("paper", "max"))
    m = g.set_index(["modality", "value"])[["mean", "paper"]].join(best, how="inner")
    m["gain"] = m["mean"] - m["best"]
    m["paper_gain"] = m["paper"] - m["paper_best"]
    return m


def _significant(comparisons, protocol, below_50):
    c = comparisons[(comparisons["protocol"] == protocol) & comparisons["baseline"].isin(["svm", "mlp"])]
    if below_50:
        c = c[c["labeled_pct"] < 50]
    return f"{(c['mark'] != '').sum()} of {len(c)} paired comparisons significant at 5 %" if len(c) else \
        "no paired comparisons"


def verdicts(cells: pd.DataFrame, comparisons: pd.DataFrame, runs: pd.DataFrame, profile: str) -> pd.DataFrame:
    """One row per headline claim: claim, status, evidence (the numbers), paper (its numbers)."""
    out = [
        _accuracy_claim(cells, "~90 % with 92 % of the training data unlabeled (8 % labeled, all modalities)",
                        1, ALL3, "8"),
        _accuracy_claim(cells, "96.2 % with all three modalities fully labeled", 1, ALL3, "100"),
        _accuracy_claim(cells, "> 95 % with half of the data unlabeled (all modalities)", 1, ALL3, "50", above=95),
        _accuracy_claim(cells, "92.4 % with 0.5 s of force + temperature (fully labeled)", 5, FT, "0.5"),
    ]
    claim = "semi-supervised GAN beats supervised SVM/MLP by up to ~10 points with < 50 % labeled (6-fold)"
    m = _gains(cells, 1, 2, only_below_50=True)
    if m.empty:
        out.append({"claim": claim, "status": "not measured", "evidence": "no k-fold cell below 50 % labeled "
                    "with the GAN, SVM and MLP all measured", "paper": ""})
    else:
        wins = int((m["gain"] > 0).sum())
        status = ("holds" if wins == len(m) and m["gain"].max() >= GAIN_FLOOR else
                  "partly" if wins else "does not hold")
        out.append({"claim": claim, "status": status,
                    "evidence": f"GAN minus the better of SVM/MLP: {m['gain'].min():+.1f} to {m['gain'].max():+.1f} "
                                f"points, positive in {wins} of {len(m)} cells; "
                                f"{_significant(comparisons, 'kfold6', True)}",
                    "paper": f"{m['paper_gain'].min():+.1f} to {m['paper_gain'].max():+.1f} points"})
    claim = "little benefit from the GAN for leave-one-object-out"
    m = _gains(cells, 3, 4, only_below_50=False)
    if m.empty:
        out.append({"claim": claim, "status": "not measured", "evidence": "no leave-one-object-out cell with the "
                    "GAN, SVM and MLP all measured", "paper": ""})
    else:
        ok = m["gain"].mean() <= TOLERANCE
        out.append({"claim": claim, "status": "holds" if ok else "does not hold",
                    "evidence": f"mean gain over the better of SVM/MLP {m['gain'].mean():+.1f} points "
                                f"(range {m['gain'].min():+.1f} to {m['gain'].max():+.1f}, {len(m)} cells); "
                                f"{_significant(comparisons, 'loo', False)}",
                    "paper": f"mean {m['paper_gain'].mean():+.1f} points"})
    out.append(_runtime(cells, runs, profile))
    return pd.DataFrame(out, columns=["claim", "status", "evidence", "paper"])


def _runtime(cells, runs, profile):
    claim = "the GAN runs of tables 1, 3 and 6 take several hours with a GPU"
    used = cells[cells["table"].isin([1, 3, 6]) & (cells["model"] == "gan")]
    measured = used[used["n"] > 0]
    if measured.empty:
        return {"claim": claim, "status": "not measured", "evidence": "no GAN run in tables 1, 3, 6", "paper": ""}
    r = runs[runs["run_id"].isin(set(measured["run_id"]))]
    hours = r["wall_time"].sum() / 3600
    devices = ", ".join(sorted(set(r["device"]))) or "unknown device"
    text = f"{hours:.2f} h for {len(r)} runs ({len(measured)} of {len(used)} cells) on {devices}"
    gpu = all(str(d).startswith("cuda") for d in r["device"])
    if profile != "paper" or len(measured) < len(used) or not gpu:
        why = ("profile " + profile if profile != "paper" else
               "cells missing" if len(measured) < len(used) else "not on a GPU")
        return {"claim": claim, "status": "not comparable", "evidence": f"{text} ({why})", "paper": "several hours"}
    return {"claim": claim, "status": "holds" if hours >= 1 else "does not hold (faster)",
            "evidence": text, "paper": "several hours"}
