"""The Examples sections of the estimator and fold-batching docstrings run as written."""

import doctest
import importlib

import pytest

MODULES = ["mrbench.gan", "baselines.mlp", "mrbench.fold_batching"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no examples"
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in {name} failed"
