"""One grid: the grid points of a table, enumerated by Hydra's own sweep machinery.

`jobs` expands a sweep exactly as `python -m mrbench -m ...` would (the experiment's
`hydra.sweeper.params` plus command-line sweeps, through Hydra's override parser and its
basic sweeper's cartesian product); `points` composes each job's config and its store key.
`make tables`, the progress/ETA total and the bench's projections all count from here.
"""
from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from mrbench import overrides as overrides_of

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
TABLES = (1, 2, 3, 4, 5, 6)


def count_jobs(sweeper_params: dict | None, task_overrides: list[str]) -> int:
    """Jobs a multirun launches for these sweeper params and command-line overrides."""
    return len(_split(sweeper_params, task_overrides))


def _split(sweeper_params: dict | None, task_overrides: list[str]) -> list[list[str]]:
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    args = [f"{k}={v}" for k, v in (sweeper_params or {}).items()] + list(task_overrides)
    overrides = OverridesParser.create().parse_overrides(args)
    return BasicSweeper.split_arguments(overrides, None)[0]


@contextlib.contextmanager
def _hydra():
    """Hydra's compose API on the project's conf/ (outside a running Hydra app)."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from mrbench.config import register

    register()
    if GlobalHydra.instance().is_initialized():
        yield
        return
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield


def table_overrides(table: int, profile: str, extra: list[str] = ()) -> list[str]:
    return [f"+experiment=table{table}", f"profile={profile}", *extra]


def _base(overrides: list[str]) -> DictConfig:
    """The sweep's config without its swept values, Hydra's own node included."""
    from hydra import compose

    with _hydra():
        return compose(config_name="config", overrides=[o for o in overrides if not _is_sweep(o)],
                       return_hydra_config=True)


def _jobs_of(base: DictConfig, overrides: list[str]) -> list[list[str]]:
    params = OmegaConf.select(base, "hydra.sweeper.params")
    swept = OmegaConf.to_container(params, resolve=False) if isinstance(params, DictConfig) else None
    return _split(swept, overrides)  # no experiment: no sweeper params, one job


def jobs(overrides: list[str]) -> list[list[str]]:
    """Each job's override list for a multirun with these command-line overrides."""
    return _jobs_of(_base(overrides), overrides)


def _is_sweep(override: str) -> bool:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_override(override).is_sweep_override()


@dataclass
class GridPoint:
    """One job of a sweep: its overrides, composed config, model choice and store key (None
    when the key cannot be known without loading the data)."""

    overrides: list[str]
    cfg: DictConfig
    model_name: str
    key: str | None


def points(overrides: list[str]) -> list[GridPoint]:
    """The grid points of a multirun, composed as its jobs would be, with their keys."""
    from mrbench.runner import prepare, run_key

    out = []
    with _hydra():
        base = _base(overrides)
        default_model = str(base.hydra.runtime.choices.get("model"))
        composed: dict[tuple[str, ...], DictConfig] = {}
        for job in _jobs_of(base, overrides):
            model_name = overrides_of.value_of(job, "model") or default_model
            cfg = prepare(_compose_job(job, composed), model_name, job)
            out.append(GridPoint(job, cfg, model_name, run_key(cfg, model_name, fingerprint=None)))
    return out


def fill_keys(points: list[GridPoint], say=lambda text: None) -> int:
    """Give the points whose key waits on their data's fingerprint (windows this machine has
    never read: a fresh clone, a new window length) their key, reading each such data set once,
    into the same on-disk cache the point itself reads, so the store can say which points are
    finished before any sweep starts. Data that cannot be read is left to the point's own run,
    which reports it. Returns how many data sets were read."""
    from mrbench.data.sources import clear_memo
    from mrbench.fingerprints import data_identity
    from mrbench.runner import load_windows_of, run_key

    waiting: dict[str, list[GridPoint]] = {}
    for p in points:
        ident = data_identity(p.cfg) if p.key is None else None
        if ident is not None:
            waiting.setdefault(ident, []).append(p)
    for i, group in enumerate(waiting.values()):
        cfg = group[0].cfg
        say(f"reading the {cfg.data.source} windows of {float(cfg.ft_seconds):g} s force/temperature, "
            f"{float(cfg.mic_seconds):g} s microphone ({i + 1}/{len(waiting)}) for the store keys of "
            f"{len(group)} grid point(s): once per machine")
        try:
            fingerprint = load_windows_of(cfg).fingerprint
        except Exception:  # noqa: BLE001 - its own run says what is wrong with the data
            continue
        for p in group:
            p.key = run_key(p.cfg, p.model_name, fingerprint)
    if waiting:
        clear_memo()  # the simulated recordings are gigabytes; the sweeps read the cached windows
    return len(waiting)


def _compose_job(job: list[str], cache: dict) -> DictConfig:
    """Hydra's composition of one job, composing each distinct set of config-group choices
    once and setting the job's scalar values on a copy (what Hydra's own merge does)."""
    from hydra import compose
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(job)
    plain = [o for o in parsed if not (o.is_add() or o.is_force_add() or o.is_delete())]  # +, ++, ~: Hydra's
    scalars = [o for o in plain if "." not in o.key_or_group and o.key_or_group not in GROUPS
               and o.package is None] + [o for o in plain if "." in o.key_or_group]
    if {o.key_or_group for o in scalars} & {o.key_or_group for o in parsed if o not in plain}:
        scalars = []  # a key set both plainly and by +/++/~: only Hydra's own order says which wins
    structural = [text for text, o in zip(job, parsed) if o not in scalars]
    base = cache.get(tuple(structural))
    if base is None:
        base = cache[tuple(structural)] = compose(config_name="config", overrides=structural)
    cfg = base.copy()
    for o in scalars:
        OmegaConf.update(cfg, o.key_or_group, o.value(), merge=True)
    return cfg


GROUPS = tuple(p.name for p in CONF_DIR.iterdir() if p.is_dir())


def table_points(table: int, profile: str, extra: list[str] = ()) -> list[GridPoint]:
    return points(table_overrides(table, profile, extra))


def _swept_keys(all_points: list[GridPoint]) -> list[str]:
    """Keys whose value differs between jobs, in the sweep's own order."""
    values: dict[str, set[str]] = {}
    for p in all_points:
        for o in p.overrides:
            k, _, v = o.partition("=")
            values.setdefault(k, set()).add(v)
    return [k for k, v in values.items() if len(v) > 1]


def block_groups(pending: list[GridPoint], all_points: list[GridPoint]) -> list[tuple[list[str], list[GridPoint]]]:
    """Command-line override lists that launch exactly `pending` as Hydra sweeps, each with the
    points it launches (in the sweep's order): the whole sweep (one empty list) when nothing is
    finished, else one sweep per group of points that differ only in their last swept value (a
    command-line value replaces the experiment's sweep of that key)."""
    if len(pending) == len(all_points):
        return [([], list(pending))]
    swept = _swept_keys(all_points)
    if not swept:
        return [([], list(pending))] if pending else []
    groups: dict[tuple[str, ...], tuple[list[str], list[GridPoint]]] = {}
    for p in pending:
        chosen = dict(o.partition("=")[::2] for o in p.overrides)
        head = tuple(f"{k}={chosen[k]}" for k in swept[:-1])
        lasts, members = groups.setdefault(head, ([], []))
        lasts.append(chosen[swept[-1]])
        members.append(p)
    return [([*head, f"{swept[-1]}={','.join(lasts)}"], members) for head, (lasts, members) in groups.items()]
