"""python -m mrbench.convergence run | report | check  (see the README, "Convergence study")."""
from __future__ import annotations

import argparse
from collections import Counter
import shutil
import sys
from pathlib import Path

import pandas as pd
import yaml

from mrbench.convergence import analysis
from mrbench.convergence.cells import by_name, units
from mrbench.convergence.thresholds import PUBLISHED_CSV

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_OUT = Path("studies/convergence")
PUBLISHED = PUBLISHED_CSV.parent
QUICK = ROOT / "conf" / "profile" / "quick.yaml"


def _expected(cells, models) -> dict:
    """(model, cell) -> units the study holds for it."""
    return Counter((u.model, u.cell.name) for u in units(cells, models))


def _markdown(summary, budgets) -> str:
    """The README's table: every (cell, model) of the study in CELLS order, run or not."""
    lines = ["| model | cell | features | units | epoch 1 | epoch-100 level | within 1 point from epoch |",
             "|---|---|---:|---:|---:|---:|---:|"]
    found = {(r["model"], r["cell"]): r for _, r in summary.iterrows()}
    for cell in by_name(None):
        for model in cell.models:
            r = found.get((model, cell.name))
            if r is None:
                lines.append(f"| {model} | {cell.name} | {cell.features:,} | 0 | | | not run yet |")
                continue
            settle = "never" if pd.isna(r["settle_epoch"]) else int(r["settle_epoch"])
            done = "" if r["complete"] else " (incomplete)"
            lines.append(f"| {model} | {cell.name}{done} | {r['n_features']:,} | {r['units']} | {r['epoch_1']:.1f} | "
                         f"{r['reference']:.1f} | {settle} |")
    lines.append("")
    lines.append("; ".join(f"{m.upper()}: every recorded cell within {analysis.BUDGET_POINTS:g} points of its "
                           f"epoch-100 level from epoch {b}" for m, b in budgets.items() if b is not None))
    return "\n".join(lines)


def study_table(df):
    """Per-cell summary, each model's budget and the README's table, from the study's rows."""
    summary = analysis.summary(df, _expected(by_name(None), ("gan", "mlp")))
    budgets = {m: analysis.budget(df, m) for m in ("gan", "mlp") if m in set(df["model"])}
    return summary, budgets, _markdown(summary, budgets)


def _cpus(df) -> str:
    """Which CPUs trained the units (a study resumed on another machine has several)."""
    per = df.drop_duplicates(["cell", "model", "seed", "fold"])["cpu"].value_counts()
    if len(per) == 1:
        return f"CPU {per.index[0]}"
    return "CPUs " + ", ".join(f"{cpu} ({n} units)" for cpu, n in per.items())


def cmd_run(a) -> int:
    from mrbench.convergence.study import run

    published = None if a.fresh else Path(a.published)
    fails = run(units(by_name(a.cells), tuple(a.models)), Path(a.out), workers=a.workers, extra=tuple(a.set),
                log_mlflow=not a.no_mlflow, published=published)
    return 1 if fails else 0


def cmd_report(a) -> int:
    from mrbench.convergence.figure import draw

    out = Path(a.out)
    df = analysis.load(out)
    summary, budgets, table = study_table(df)
    csv_path = out / "convergence.csv"
    df.to_csv(csv_path, index=False)
    summary.to_csv(out / "summary.csv", index=False)
    n, want = int(summary["complete"].sum()), len(_expected(by_name(None), ("gan", "mlp")))
    fig = draw(df, budgets, out / "convergence.png",
               f"convergence study on {df['data_source'].iloc[0]} data: {n} of the study's {want} (cell, model) "
               f"pairs recorded; {_cpus(df)}")
    (out / "summary.md").write_text(table + "\n")
    print(table)
    if not a.no_mlflow:
        from mrbench.convergence.tracking import StudyRun

        StudyRun(out).attach([csv_path, out / "summary.csv", fig], finished=n == want)
    if a.publish:
        PUBLISHED.mkdir(parents=True, exist_ok=True)
        for p in (csv_path, fig, out / "summary.md"):
            shutil.copy(p, PUBLISHED / p.name)
        print(f"copied the CSV, figure and table to {PUBLISHED}/")
    return 0


def quick_epochs(profile: Path = QUICK) -> dict[str, int]:
    params = yaml.safe_load(profile.read_text())["profile"]["model_params"]
    return {m: int(params[m]["epochs"]) for m in ("gan", "mlp") if m in params and "epochs" in params[m]}


def check(csv_path: Path, profile: Path = QUICK) -> tuple[bool, str]:
    """Every recorded cell at the profile's epochs within BUDGET_POINTS of its epoch-100 mean."""
    df = pd.read_csv(csv_path)
    lines, ok = [], True
    for model, epochs in quick_epochs(profile).items():
        if model not in set(df["model"]):
            continue
        gaps = analysis.gap_at(df, model, epochs)
        for _, g in gaps.iterrows():
            bad = abs(g["gap"]) > analysis.BUDGET_POINTS
            ok &= not bad
            lines.append(f"{'FAIL' if bad else 'ok  '} {model} {g['cell']}: {g['at_budget']:.2f} % at {epochs} epochs, "
                         f"{g['reference']:.2f} % at epoch 100, gap {g['gap']:+.2f} points")
    return ok, "\n".join(lines)


def cmd_check(a) -> int:
    ok, text = check(Path(a.csv), Path(a.profile))
    print(text)
    print(f"{'PASS' if ok else 'FAIL'}: {a.profile} budgets against {a.csv} (tolerance {analysis.BUDGET_POINTS:g} points)")
    return 0 if ok else 1


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m mrbench.convergence", description=__doc__)
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="train the study's units not yet recorded (resumable)")
    r.add_argument("--cells", nargs="*", help="cell names (default: all, see mrbench/convergence/cells.py)")
    r.add_argument("--models", nargs="*", default=["gan", "mlp"], choices=["gan", "mlp"])
    r.add_argument("--out", default=str(DEFAULT_OUT))
    r.add_argument("--workers", type=int, default=2, help="processes, one torch thread each")
    r.add_argument("--set", nargs="*", default=[], help="extra Hydra overrides for every unit (tests)")
    r.add_argument("--no-mlflow", action="store_true")
    r.add_argument("--published", default=str(PUBLISHED / "convergence.csv"),
                   help="a study CSV whose finished units are reused (default: the one in docs/)")
    r.add_argument("--fresh", action="store_true", help="retrain every unit not in --out, ignoring --published")
    r.set_defaults(fn=cmd_run)
    s = sub.add_parser("report", help="combined CSV, per-cell table, figure (and MLflow artifacts)")
    s.add_argument("--out", default=str(DEFAULT_OUT))
    s.add_argument("--publish", action="store_true", help=f"copy the CSV, figure and table to {PUBLISHED}/")
    s.add_argument("--no-mlflow", action="store_true")
    s.set_defaults(fn=cmd_report)
    c = sub.add_parser("check", help="the quick profile's budgets against a study CSV")
    c.add_argument("--csv", default=str(PUBLISHED / "convergence.csv"))
    c.add_argument("--profile", default=str(QUICK))
    c.set_defaults(fn=cmd_check)
    a = p.parse_args(argv)
    return a.fn(a)


if __name__ == "__main__":
    sys.exit(main())
