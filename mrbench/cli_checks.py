"""Command-line overrides checked before Hydra composes anything.

Hydra accepts `+anything=value` (it adds a key nobody reads) and, for a typo without `+`,
suggests adding the `+`. A misspelt `+labled_pct=4` would then run at 100 % labeled under a
new key, silently. Here every override's key must be one the configuration knows (the
schema, the config groups, and the keys of every file in them); otherwise the run stops
with the close names. Numbers are checked too, so `labeled_pct=abc` names the valid form.
"""
from __future__ import annotations

import difflib
from pathlib import Path

import yaml

from mrbench.config import MRBenchConfig

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"
# Keys added with `+` on purpose: the experiment group is not in the defaults list.
ALLOWED_ADDITIONS = ("experiment",)
NUMBER_FORMS = {
    "labeled_pct": "a percentage in (0, 100], e.g. labeled_pct=4 (a sweep: labeled_pct=1,4,16)",
    "seed": "an integer, e.g. seed=1 (a sweep: seed=0,1,2)",
    "ft_seconds": "seconds in (0, 4], e.g. ft_seconds=0.5",
    "mic_seconds": "seconds in (0, 1], e.g. mic_seconds=0.2",
    "unlabeled_per_class": "an integer >= 0 or null, e.g. unlabeled_per_class=160",
    "stale_hours": "hours, e.g. stale_hours=12",
    "threads": "an integer >= 1 or null, e.g. threads=1",
    "window_step": "an integer 0-6 or null",
    "table": "an integer 1-6 or null",
}


class OverrideError(ValueError):
    """A command-line override naming no known key, or a value of the wrong type."""


def _flatten(d, prefix="") -> set[str]:
    out = set()
    for k, v in (d or {}).items():
        if not isinstance(k, str):
            continue
        key = f"{prefix}{k}"
        out.add(key)
        if isinstance(v, dict):
            out |= _flatten(v, key + ".")
    return out


def _schema_keys() -> set[str]:
    from dataclasses import asdict, fields

    keys = set()
    for f in fields(MRBenchConfig):
        keys.add(f.name)
        default = f.default_factory() if callable(f.default_factory) else None
        if default is not None and hasattr(default, "__dataclass_fields__"):
            keys |= {f"{f.name}.{k}" for k in _flatten(asdict(default))}
    return keys


def _file_keys(conf_dirs: list[Path]) -> tuple[set[str], set[str]]:
    """(keys, groups) declared by the config files: a group file's keys sit under its group
    name unless it is `@package _global_`."""
    keys, groups = set(), set()
    for conf in conf_dirs:
        for path in conf.rglob("*.yaml"):
            rel = path.relative_to(conf)
            group = ".".join(rel.parts[:-1])
            text = path.read_text(encoding="utf-8")
            try:
                data = yaml.safe_load(text) or {}
            except yaml.YAMLError:
                continue
            if not isinstance(data, dict):
                continue
            if group:
                groups.add(group)
            data.pop("defaults", None)
            data.pop("hydra", None)
            if "@package _global_" in text or not group:
                keys |= _flatten(data)
            else:
                keys |= {f"{group}.{k}" for k in _flatten(data)}
    return keys, groups


def _extra_conf_dirs(args: list[str]) -> list[Path]:
    dirs = []
    for i, a in enumerate(args):
        if a in ("--config-dir", "-cd") and i + 1 < len(args):
            dirs.append(Path(args[i + 1]))
        elif a.startswith("--config-dir="):
            dirs.append(Path(a.split("=", 1)[1]))
        elif not a.startswith("-") and "searchpath" in a:
            dirs += _searchpath_dirs(a)
    return [d for d in dirs if d.is_dir()]


def _searchpath_dirs(text: str) -> list[Path]:
    """The `file://` folders of a `hydra.searchpath=[...]` override (`+`/`++` too), as Hydra parses it."""
    from mrbench import overrides as overrides_of

    try:
        (ov,) = overrides_of.parse([text])
    except ValueError:
        return []  # Hydra reports its own grammar errors
    if ov.key_or_group != "hydra.searchpath" or ov.is_delete() or ov.is_sweep_override():
        return []
    items = ov.value() if isinstance(ov.value(), list) else [ov.value()]
    return [Path(str(i)[len("file://"):]) for i in items if str(i).startswith("file://")]


def _overrides(args: list[str]) -> list[str]:
    """The `key=value` overrides among the arguments (flags and their values dropped)."""
    out, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("--config-dir", "-cd", "--config-name", "-cn", "--config-path", "-cp", "--info", "-i"):
            skip = a not in ("--info", "-i")
            continue
        if a.startswith("-") or "=" not in a:
            continue
        out.append(a)
    return out


def _check_choice(group: str, ov, conf_dirs: list[Path]) -> None:
    """`model=nope`: name the choices (Hydra would too, in a traceback-like block, exit 1)."""
    choices = sorted({p.stem for d in conf_dirs for p in (d / group.replace(".", "/")).glob("*.yaml")})
    values = list(ov.sweep_string_iterator()) if ov.is_sweep_override() else [ov.get_value_element_as_str()]
    for value in values:
        if value not in choices and value not in ("null", "None"):
            close = difflib.get_close_matches(value, choices, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]}?)" if close else ""
            new = (f"; a new model is one file, conf/model/{value}.yaml (README: Adding a baseline)"
                   if group == "model" else "")
            raise OverrideError(f"unknown {group} {value!r}{hint}: choose one of {', '.join(choices)}, e.g. "
                                f"{group}={choices[0] if choices else '...'}{new}")


def check(args: list[str]) -> None:
    """Raise `OverrideError` for the first override whose key is unknown or whose number is not one."""
    from mrbench import overrides as overrides_of

    conf_dirs = [CONF_DIR, *_extra_conf_dirs(args)]
    file_keys, groups = _file_keys(conf_dirs)
    known = _schema_keys() | file_keys | groups
    for text in _overrides(args):
        try:
            (ov,) = overrides_of.parse([text])
        except ValueError:
            continue  # Hydra reports its own grammar errors
        key = ov.key_or_group
        if key in groups and not ov.is_delete():
            _check_choice(key, ov, conf_dirs)
            continue
        if overrides_of.is_hydra_setting(key) or key.startswith("profile.model_params.") or ov.is_delete():
            continue  # Hydra's own settings, a deletion
        if key not in known:
            close = difflib.get_close_matches(key, sorted(known), n=4, cutoff=0.6)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise OverrideError(
                f"unknown key {key!r} in {text!r}: the configuration has no such setting, so it would be "
                f"ignored. {hint}Keys are listed by `python -m mrbench --cfg job`; a `+` only adds "
                f"{', '.join('+' + k + '=' for k in ALLOWED_ADDITIONS)}.")
        if key in NUMBER_FORMS and not ov.is_sweep_override():
            value = ov.value()
            if isinstance(value, str) and value.lower() not in ("null", "none"):
                try:
                    float(value)
                except ValueError:
                    raise OverrideError(f"{key}={value} is not a number: {key} takes {NUMBER_FORMS[key]}") from None
