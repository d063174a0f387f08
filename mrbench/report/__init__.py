"""The report: the paper's six tables, paired comparisons, verdicts and figures, from MLflow.

`python -m mrbench.report` or `compile_report(...)`; see `mrbench.report.build`.
"""
from __future__ import annotations


def compile_report(*args, **kwargs):
    """See `mrbench.report.build.compile_report` (imported lazily: MLflow and matplotlib are slow)."""
    from mrbench.report.build import compile_report as _compile

    return _compile(*args, **kwargs)


__all__ = ["compile_report"]
