"""`python -m benchmarks.readme_results [--write]`: the README's verdict table, from the published points.

The README shows what the report says on the points published in docs/results/ (the ones any
checkout restores), not on whatever a maintainer's store holds. This restores them into a
throw-away store, compiles the report there (no figures, no MLflow run) and prints the verdict
table; `--write` puts it in place of the README's. tests/test_readme_results.py fails when the two
differ, so a new published point that moves a verdict is caught until this is rerun.
"""
from __future__ import annotations

import argparse
import os
import re
import tempfile
from pathlib import Path
from unittest.mock import patch

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
VERDICTS_START = "**The paper's claims at quick, as the report reads them**"


def compile_published(profile: str, source: str, out: Path):
    """Restore the published points of `profile` into the store the environment names and compile
    the report into `out`: (the restore's summary, the report's paths)."""
    from mrbench import published
    from mrbench.mlflow_store import MlflowStore
    from mrbench.report import compile_report

    # Without the epoch curves: the report never reads them, and they are over half the restore.
    summary = published.restore(MlflowStore(), published.folder_for(profile, source), log=lambda s: None,
                                curves=False)
    paths = compile_report(out=out, profile=profile, source=source, log_to_mlflow=False, make_figures=False)
    return summary, paths


def compiled(profile: str = "quick", source: str = "simulated") -> tuple[pd.DataFrame, pd.DataFrame]:
    """(results, verdicts) of the report on the published points of `profile` alone, in a
    throw-away store."""
    from mrbench import published

    with tempfile.TemporaryDirectory(prefix="mrbench-readme-") as tmp:
        (Path(tmp) / "mlruns").mkdir()
        with patch.dict(os.environ, MLFLOW_TRACKING_URI=f"sqlite:///{tmp}/mlruns/mlflow.db", MRBENCH_HOME=tmp):
            os.environ.pop("MRBENCH_EXPERIMENT_ID", None)  # restored with the rest on the way out
            s, paths = compile_published(profile, source, Path(tmp) / "report")
            if s.stale or s.invalid:
                raise SystemExit(f"published points that do not restore under this checkout: {s.stale + s.invalid}; "
                                 f"delete those files from {published.folder_for(profile, source)}, rerun their "
                                 "points (make tables) and `make publish` before writing the README")
            return pd.read_csv(paths.results), pd.read_csv(paths.verdicts)


def replace_verdicts(readme: str, table: str) -> str:
    """`readme` with the table that follows VERDICTS_START replaced by `table`."""
    i = readme.index(VERDICTS_START)
    m = re.compile(r"^\|.*\|\n(?:\|.*\|\n)*", re.M).search(readme, i)
    if m is None:
        raise ValueError(f"no table after {VERDICTS_START!r} in the README")
    return readme[:m.start()] + table + "\n" + readme[m.end():]


def main(argv=None) -> None:
    from mrbench.report.tables import verdicts_table

    p = argparse.ArgumentParser(prog="python -m benchmarks.readme_results", description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="replace the README's verdict table")
    args = p.parse_args(argv)
    _, verdicts = compiled()
    table = verdicts_table(verdicts)
    if args.write:
        README.write_text(replace_verdicts(README.read_text(), table))
        print(f"wrote the verdict table ({len(verdicts)} claims) into {README}")
    else:
        print(table)


if __name__ == "__main__":
    main()
