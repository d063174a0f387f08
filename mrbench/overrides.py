"""Command-line overrides read by Hydra's own parser, so every module that asks "what does this
command line set?" (the runner, the grid, `make tables`, the ETA) reads `+key=`, `++key=`,
`~key`, quoting and sweeps the way the Hydra run itself will."""
from __future__ import annotations

from functools import lru_cache
from typing import Iterable

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import HydraException


@lru_cache(maxsize=1)
def _parser() -> OverridesParser:
    return OverridesParser.create()


@lru_cache(maxsize=4096)
def _parse_one(line: str) -> Override:
    try:
        return _parser().parse_override(line)
    except HydraException as e:  # OverrideParseException, or the grammar's own HydraException
        raise ValueError(f"cannot read the override {line!r}: {e}. Write it as Hydra does: key=value, "
                         "+key=value (add), ++key=value (add or replace) or ~key (delete); quote a "
                         "value with spaces or special characters, e.g. key='a b'") from None


def parse(overrides: Iterable) -> list[Override]:
    """Each override as Hydra parses it (a ValueError naming the bad one otherwise)."""
    return [_parse_one(str(o)) for o in overrides or ()]


def keys(overrides: Iterable) -> list[str]:
    """The key (or config group) of each override, without its `+`, `++` or `~`, in order."""
    return [o.key_or_group for o in parse(overrides)]


def value_of(overrides: Iterable, key: str) -> str | None:
    """The value the overrides leave `key` at, as a string: the last one that names it, None if
    none does, if the last one deletes it (`~key`) or sweeps it (`key=a,b`)."""
    value = None
    for o in parse(overrides):
        if o.key_or_group == key:
            value = None if o.is_delete() or o.is_sweep_override() else _as_text(o.value())
    return value


def _as_text(value) -> str:
    """A parsed value as it reads on the command line (`4`, `cuda:0`, `a b`)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return "null" if value is None else str(value)


def is_hydra_setting(key: str) -> bool:
    """Hydra's own settings (`hydra.launcher.n_jobs`, `hydra/launcher=joblib`): they choose how a
    sweep runs, never what a grid point computes."""
    return key == "hydra" or key.startswith(("hydra.", "hydra/"))
