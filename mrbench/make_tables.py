"""`make tables`: run every table's sweep (finished grid points are skipped), then compile the report.

Each table is one Hydra multirun (`python -m mrbench -m +experiment=tableN ...`) in its own
process, so it is exactly what a user would type; this driver adds the overall progress and
ETA across the six sweeps and calls the report compiler at the end.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

# Grid points per paper table (PROTOCOL.md): used for the overall ETA only.
GRID_POINTS = {1: 49, 2: 28, 3: 10, 4: 20, 5: 28, 6: 14}


def _fmt(seconds: float) -> str:
    m, s = divmod(int(max(0, seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def sweep_command(table: int, profile: str, data: str, data_root: str | None, extra: list[str]) -> list[str]:
    cmd = [sys.executable, "-m", "mrbench", "-m", f"+experiment=table{table}", f"profile={profile}"]
    if data == "mreo":
        cmd += ["data=mreo", f"data.root={data_root}"]
    return cmd + list(extra)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrbench.make_tables", description=__doc__)
    ap.add_argument("--profile", default="quick", choices=["paper", "quick", "smoke"])
    ap.add_argument("--data", default="sim", choices=["sim", "mreo"])
    ap.add_argument("--data-root", default=None, help="folder of the real MREO processed pickles (with --data mreo)")
    ap.add_argument("--tables", default="1,2,3,4,5,6", help="comma list of tables to run")
    ap.add_argument("--no-report", action="store_true", help="run the sweeps only")
    ap.add_argument("overrides", nargs="*", help="extra Hydra overrides for every sweep, e.g. hydra/launcher=joblib")
    args = ap.parse_args(argv)
    if args.data == "mreo" and not args.data_root:
        ap.error("--data mreo needs --data-root DIR (make tables DATA=mreo DATA_ROOT=/path/to/processed)")
    tables = [int(t) for t in args.tables.split(",") if t]
    total = sum(GRID_POINTS[t] for t in tables)
    done, t0 = 0, time.perf_counter()
    failed = []
    for i, table in enumerate(tables):
        elapsed = time.perf_counter() - t0
        eta = f", ETA {_fmt(elapsed / done * (total - done))}" if done else ""
        print(f"== make tables: table {table} ({i + 1}/{len(tables)}), grid points {done}/{total} done, "
              f"elapsed {_fmt(elapsed)}{eta}", flush=True)
        cmd = sweep_command(table, args.profile, args.data, args.data_root, args.overrides)
        rc = subprocess.call(cmd, env=os.environ.copy())
        if rc != 0:
            failed.append(table)
            print(f"== make tables: table {table} sweep exited with status {rc}", file=sys.stderr, flush=True)
        done += GRID_POINTS[table]
    print(f"== make tables: sweeps done in {_fmt(time.perf_counter() - t0)}", flush=True)
    if not args.no_report:
        from mrbench.report import compile_report

        paths = compile_report(profile=args.profile, source="mreo" if args.data == "mreo" else "simulated")
        for p in (paths.markdown, paths.latex, paths.results, *paths.figures):
            print(f"wrote {p}")
        print(f"report logged to MLflow run {paths.run_id}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
