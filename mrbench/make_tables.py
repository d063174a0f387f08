"""`make tables`: run what is missing of every table's sweep, then compile the report.

For each table the grid (`mrbench.grid`) lists its points; the store is asked once which of
them are finished; only the rest is launched, as Hydra multiruns (`python -m mrbench -m
+experiment=tableN ...`: exactly what a user would type), each in its own process. With
nothing left to do a table costs one query. Failed points are listed per table, the report
is compiled from whatever finished, and the command then exits non-zero.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from mrbench import overrides as overrides_of
from mrbench.interrupts import STOPPED
from mrbench.tables_eta import Eta, launcher_workers, store_completed, store_runs, sweeps_eta


STOP_GRACE_S = 10.0  # a sweep that had the terminal's Ctrl-C too gets this long to record its point KILLED
STOP_WAIT_S = 120.0  # after which a sweep that has not ended is killed


def run_sweep(cmd: list[str]) -> int:
    """One sweep as a child process, stopped cleanly with this one. A Ctrl-C at a terminal
    reaches both: the child gets `STOP_GRACE_S` to record its point KILLED and end by itself. A
    `kill` reaches only this process: it is passed on as SIGTERM at once. Returns the child's
    status (130 for Ctrl-C, 143 for SIGTERM, negative when a signal ended it)."""
    from mrbench.interrupts import Terminated, held_interrupts

    child = subprocess.Popen(cmd, env=os.environ.copy())
    try:
        return child.wait()
    except KeyboardInterrupt as stop:
        with held_interrupts():  # repeated Ctrl-C while the child records its point changes nothing
            print("== make tables: stopping: waiting for the sweep to record its point as KILLED", file=sys.stderr,
                  flush=True)
            if not isinstance(stop, Terminated):
                try:
                    return child.wait(timeout=STOP_GRACE_S)
                except subprocess.TimeoutExpired:
                    pass  # the Ctrl-C was sent to this process alone, or the child ignores SIGINT
            child.terminate()
            try:
                return child.wait(timeout=STOP_WAIT_S)
            except subprocess.TimeoutExpired:
                child.kill()
                return child.wait()


def _fmt(seconds: float) -> str:
    m, s = divmod(int(max(0, seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def data_overrides(data: str, data_root: str | None) -> list[str]:
    return ["data=mreo", f"data.root={data_root}"] if data == "mreo" else []


def sweep_command(table: int, profile: str, extra: list[str]) -> list[str]:
    return [sys.executable, "-m", "mrbench", "-m", f"+experiment=table{table}", f"profile={profile}", *extra]


def _config_overrides(extra: list[str]) -> list[str]:
    """The overrides that change grid points (Hydra's launcher settings do not)."""
    return [o for o, key in zip(extra, overrides_of.keys(extra)) if not overrides_of.is_hydra_setting(key)]


def with_original(table: int, profile: str, extra: list[str]) -> list[str]:
    """The table's model axis plus the authors' own counterpart of each of its models
    (`original_gan` beside `gan`, ...), run on the same folds (their code from $MRBENCH_ORIGINAL).
    Not table 6: its pools and the paper's epoch length are mrbench's `iterations_per_epoch`, which
    the original's `mr_gan` (it picks its own pool with `percentunlabeled`) has no counterpart of."""
    from mrbench import grid

    if table == 6:
        return []
    models = list(dict.fromkeys(p.model_name for p in grid.table_points(table, profile, _config_overrides(extra))))
    have = {p.stem for p in (grid.CONF_DIR / "model").glob("original_*.yaml")}
    return [f"model={','.join(models + [f'original_{m}' for m in models if f'original_{m}' in have])}"]


PRECISIONS = ("published", "profile", "auto", "float32", "bfloat16")


def profile_gan_precision(profile: str) -> str:
    """The GAN precision `conf/profile/<profile>.yaml` asks for (the model's own default if none)."""
    from omegaconf import OmegaConf

    from mrbench import grid

    own = OmegaConf.select(OmegaConf.load(grid.CONF_DIR / "profile" / f"{profile}.yaml"),
                           "profile.model_params.gan.precision")
    return str(own if own is not None else OmegaConf.load(grid.CONF_DIR / "model" / "gan.yaml").precision)


def _device_of(extra: list[str]) -> str:
    return overrides_of.value_of(extra, "device") or "auto"


def gan_precision(choice: str, profile: str, published_counts: dict[str, int], extra: list[str],
                  say=lambda text: None) -> list[str]:
    """The override that sets the GAN's precision for every sweep (`make tables PRECISION=...`).

    `published` (the default): where the profile says `auto` (bfloat16 on a CPU with bf16 matmuls)
    and the published points of its GAN all trained in one precision, the missing points train in
    that one, so the published points are reused, not retrained, and each table is one precision;
    anything else leaves the profile's choice. `profile` always leaves it; `auto`, `float32`,
    `bfloat16` set it (an explicit precision other than the published one reruns those points)."""
    from mrbench.runner import AUTO_PRECISION, auto_precision

    if choice == "profile":
        return []
    own = [o for o, key in zip(extra, overrides_of.keys(extra))
           if key in ("model.precision", "profile.model_params.gan.precision")]
    if own:  # the user's own overrides say it; theirs win
        say(f"the GAN's precision is set by {own[-1]}, so PRECISION={choice} is not applied")
        return []
    if choice != "published":
        return [f"++profile.model_params.gan.precision={choice}"]
    if profile_gan_precision(profile) != AUTO_PRECISION or len(published_counts) != 1:
        return []
    (precision, n), here = next(iter(published_counts.items())), auto_precision(_device_of(extra))
    if precision == here:
        return []
    say(f"the {n} published GAN point(s) of {profile} trained in {precision}; {profile}'s precision is auto "
        f"({here} here), so the GAN points left train in {precision} too: the published ones are reused and "
        f"each table is one precision (make tables PRECISION=auto trains in {here} and reruns them)")
    return [f"++profile.model_params.gan.precision={precision}"]


def table_points(table: int, profile: str, extra: list[str]) -> list:
    """The table's grid points (`mrbench.grid`), composed once for the whole run."""
    from mrbench import grid

    return grid.table_points(table, profile, _config_overrides(extra))


def pending_groups(table: int, points: list, store) -> tuple[int, int, list[tuple[list[str], list]]]:
    """(points in the table, points already finished, the sweeps launching the rest: each its
    override block and its points)."""
    from mrbench import grid

    finished = store.finished_runs([p.key for p in points if p.key])
    for run in finished.values():  # a point reused from another table (table 5 from table 1)
        if str(table) not in run.data.tags.get("tables", "").split(","):
            store.add_table(run.info.run_id, table)
    pending = [p for p in points if p.key not in finished]
    return len(points), len(points) - len(pending), grid.block_groups(pending, points)


def _eta(groups: list[tuple[list[str], list]], workers: int, runs_for, done: dict | None = None) -> Eta:
    """`tables_eta`'s estimate of these sweeps from `runs_for` (`tables_eta.store_runs`) and the
    resumed points' completed folds (`tables_eta.store_completed`); an estimate that fails is no
    estimate, never a stop."""
    from mrbench.provenance import cpu_description

    try:
        return sweeps_eta([pts for _, pts in groups], workers, runs_for, cpu_description(), done)
    except Exception:
        return Eta(n_points=sum(len(pts) for _, pts in groups))


def _failed_lines(output_dirs: list[str]) -> list[str]:
    from mrbench import tracking

    lines = []
    for d in output_dirs:
        for o in tracking.read_outcomes(d):
            if o.get("status") == "FAILED":
                lines.append(f"{o.get('name')} [key {o.get('key') or '-'}]: {o.get('reason')}")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mrbench.make_tables", description=__doc__)
    ap.add_argument("--profile", default="quick", choices=["paper", "quick", "smoke"])
    ap.add_argument("--data", default="sim", choices=["sim", "mreo"])
    ap.add_argument("--data-root", default=None, help="folder of the real MREO processed pickles (with --data mreo)")
    ap.add_argument("--tables", default="1,2,3,4,5,6", help="comma list of tables to run")
    ap.add_argument("--no-report", action="store_true", help="run the sweeps only")
    ap.add_argument("--with-original", action="store_true",
                    help="add the authors' own models (original_gan, ...) to each table, on the same folds; "
                         "needs $MRBENCH_ORIGINAL (make tables ORIGINAL=/path/to/mr-gan) and `make original-env`")
    ap.add_argument("--no-published", action="store_true",
                    help="do not restore the published results (docs/results/<profile>-<source>/) first")
    ap.add_argument("--gan-precision", default="published", choices=PRECISIONS,
                    help="the GAN's precision: 'published' (default) trains the missing points in the published "
                         "points' precision where the profile says auto, so those are reused (with --no-published: "
                         "the profile's); 'profile' keeps the profile's; auto|float32|bfloat16 set it "
                         "(make tables PRECISION=...); a precision in the overrides wins over all of these")
    ap.add_argument("overrides", nargs="*", help="extra Hydra overrides for every sweep, e.g. hydra/launcher=joblib")
    args = ap.parse_args(argv)
    if args.data == "mreo" and not args.data_root:
        ap.error("--data mreo needs --data-root DIR (make tables DATA=mreo DATA_ROOT=/path/to/processed)")
    if args.with_original and not os.environ.get("MRBENCH_ORIGINAL"):
        ap.error("--with-original runs the authors' code from your clone: set MRBENCH_ORIGINAL=/path/to/mr-gan "
                 "(make tables ORIGINAL=/path/to/mr-gan)")
    from mrbench import grid
    from mrbench.config import register
    from mrbench.mlflow_store import MlflowStore
    from mrbench.results_store import StoreError

    register()
    store = MlflowStore()
    try:
        store.check()
    except StoreError as exc:
        print(f"mrbench: error: {exc}", file=sys.stderr)
        return 2
    source = "mreo" if args.data == "mreo" else "simulated"

    def say(text: str) -> None:
        print(f"== make tables: {text}", flush=True)

    counts: dict[str, int] = {}
    if not args.no_published:
        from mrbench import published

        folder = published.folder_for(args.profile, source)
        restored = published.restore(store, folder, log=say)
        if restored.stale:
            say(f"{len(restored.stale)} published point(s) not reused, e.g. {restored.stale[0]}")
        counts = published.precisions(folder, "gan")
    tables = [int(t) for t in args.tables.split(",") if t]
    extra = data_overrides(args.data, args.data_root) + list(args.overrides)
    extra += gan_precision(args.gan_precision, args.profile, counts, extra, say)
    table_extra = {t: extra + (with_original(t, args.profile, extra) if args.with_original else []) for t in tables}
    points = {t: table_points(t, args.profile, table_extra[t]) for t in tables}
    grid.fill_keys([p for t in tables for p in points[t]], say=say)
    workers = launcher_workers(extra)
    plans = {t: pending_groups(t, points[t], store) for t in tables}
    runs_now = store_runs(store)  # one query per model and profile for the whole first estimate
    done_now = store_completed(store, [p for t in tables for _, pts in plans[t][2] for p in pts])
    etas = {t: _eta(plans[t][2], workers, runs_now, done_now) for t in tables}
    if tables:
        n_all, done_all = sum(p[0] for p in plans.values()), sum(p[1] for p in plans.values())
        print(f"== make tables: {len(tables)} table(s), {n_all} grid points, {done_all} already finished, "
              f"{n_all - done_all} to run; {sum(etas.values(), Eta()).describe()} with {workers} point(s) at a time "
              "(from the finished runs in the store and the folds unfinished attempts completed; each point's own "
              "estimate and epoch ETA follow)", flush=True)
    t0 = time.perf_counter()
    failures: dict[int, list[str]] = {}
    for i, table in enumerate(tables):
        if i:  # asked again: other workers may have finished points since
            plans[table] = pending_groups(table, points[table], store)
            etas[table] = _eta(plans[table][2], workers, store_runs(store),
                               store_completed(store, [p for _, pts in plans[table][2] for p in pts]))
        n, done, groups = plans[table]
        left = sum((etas[t] for t in tables[i:]), Eta())
        ahead = f", all tables left: {left.describe(lead='')}" if i + 1 < len(tables) else ""
        print(f"== make tables: table {table} ({i + 1}/{len(tables)}): {n} grid points, {done} already finished, "
              f"{n - done} to run; {etas[table].describe()}{ahead}; elapsed {_fmt(time.perf_counter() - t0)}",
              flush=True)
        dirs = []
        for j, (block, _) in enumerate(groups):
            sweep_dir = os.path.abspath(f"multirun/make-tables/{time.strftime('%Y-%m-%d_%H-%M-%S')}-t{table}-{j}")
            cmd = sweep_command(table, args.profile, [*table_extra[table], *block, f"hydra.sweep.dir={sweep_dir}"])
            rc = run_sweep(cmd)
            dirs.append(sweep_dir)
            if rc in STOPPED or rc < 0:
                rc = rc if rc in STOPPED else 128 - rc  # -15 (killed by SIGTERM) reads 143
                print(f"== make tables: {STOPPED.get(rc, 'stopped')}; run it again to resume", file=sys.stderr)
                return rc
            if rc not in (0, 1):
                failures.setdefault(table, []).append(f"the sweep `{' '.join(cmd[2:])}` exited with status {rc}")
        failures.setdefault(table, []).extend(_failed_lines(dirs))
        for line in failures[table]:
            print(f"== make tables: table {table}: FAILED {line}", file=sys.stderr, flush=True)
    print(f"== make tables: sweeps done in {_fmt(time.perf_counter() - t0)}", flush=True)
    if not args.no_report:
        from mrbench.report import compile_report

        paths = compile_report(profile=args.profile, source=source)
        for p in paths.files():  # every file the report wrote, index.html included
            print(f"wrote {p}")
        print(f"report logged to MLflow run {paths.run_id}")
    n_failed = sum(len(v) for v in failures.values())
    if n_failed:
        print(f"== make tables: {n_failed} grid point(s) failed (listed above); the report shows what finished",
              file=sys.stderr)
        return 1
    return 0


def cli(argv: list[str] | None = None) -> int:
    """`main`, with Ctrl-C and SIGTERM between sweeps ending in one line (130 and 143), as inside them."""
    from mrbench.interrupts import exit_status, terminate_as_interrupt

    try:
        with terminate_as_interrupt():
            return main(argv)
    except KeyboardInterrupt as stop:
        print(f"== make tables: {STOPPED[exit_status(stop)]}; run it again to resume", file=sys.stderr)
        return exit_status(stop)


if __name__ == "__main__":
    from mrbench.quick_exit import skip_exit_collections

    skip_exit_collections()
    raise SystemExit(cli())
