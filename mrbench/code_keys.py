"""Per-model code keys: a hash of exactly the source that can change one grid point's result.

A grid point's result depends on its model's module and on what that module and the shared
pipeline (data, windows, features, protocols, evaluation) import from this project, followed
transitively through the import statements (read with `ast`, never executed). The report,
UI, CLI, tracking, grid enumeration and benchmarks are never part of a key, and neither is
another model's file: fixing a typo in a baseline leaves the GAN's finished points valid.

Rule of thumb (also in the README): edit a file and exactly the grid points whose model
imports it, directly or through other project modules, rerun.
"""
from __future__ import annotations

import ast
import functools
import hashlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("mrbench", "baselines")

# Modules every grid point runs through, whatever its model.
PIPELINE_ROOTS = ("mrbench.evaluation", "mrbench.protocols", "mrbench.features", "mrbench.data.sources")

# Project modules that cannot change a number: recording, presentation, orchestration.
NOT_RESULT_CODE = (
    "mrbench.config", "mrbench.progress", "mrbench.tracking", "mrbench.results_store",
    "mrbench.mlflow_store", "mrbench.report", "mrbench.ui", "mrbench.__main__", "mrbench.make_tables",
    "mrbench.grid", "mrbench.plots", "mrbench.provenance", "mrbench.code_keys", "mrbench.cli_checks",
    "mrbench.runner", "mrbench.fingerprints", "mrbench.data.__main__", "mrbench.data.calibrate", "mrbench.telemetry_off",
)

# Non-Python sources a module compiles or loads at run time.
EXTRA_SOURCES = {"mrbench.fast_noise": ("mrbench/csrc/gaussian_noise.c",)}


def _excluded(module: str) -> bool:
    return any(module == m or module.startswith(m + ".") for m in NOT_RESULT_CODE)


def _module_file(module: str, root: Path) -> Path | None:
    parts = module.split(".")
    if parts[0] not in PACKAGES:
        return None
    base = root.joinpath(*parts)
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def _parents(module: str) -> list[str]:
    """`a.b.c` -> ['a', 'a.b']: importing a submodule runs its packages' __init__ first."""
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts))]


def _imports(module: str, path: Path) -> set[str]:
    """Project modules named by any import statement in `path` (top level or inside functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_pkg = path.name == "__init__.py"
    package = module if is_pkg else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base_parts = package.split(".")
                base_parts = base_parts[: len(base_parts) - (node.level - 1)]
                base = ".".join(base_parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            found.add(base)
            # `from pkg import sub` may name a submodule
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {m for m in found if m.split(".")[0] in PACKAGES}


def closure(roots: tuple[str, ...], root: Path = ROOT) -> list[str]:
    """Every project module reachable from `roots` through imports, minus non-result code."""
    seen: set[str] = set()
    todo = [m for r in roots for m in (*_parents(r), r)]
    while todo:
        mod = todo.pop()
        if mod in seen or _excluded(mod):
            continue
        path = _module_file(mod, root)
        if path is None:
            continue
        seen.add(mod)
        for dep in _imports(mod, path):
            todo.extend((*_parents(dep), dep))
    return sorted(seen)


def _hash_files(modules: list[str], root: Path) -> str:
    h = hashlib.sha256()
    for mod in modules:
        files = [_module_file(mod, root), *(root / f for f in EXTRA_SOURCES.get(mod, ()))]
        for f in files:
            if f is not None and f.is_file():
                h.update(f.relative_to(root).as_posix().encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def model_module(target: str) -> str:
    """The module of a `_target_` (`mrbench.gan.GANClassifier` -> `mrbench.gan`)."""
    return target.rpartition(".")[0] or target


@functools.lru_cache(maxsize=64)
def code_key(target: str, root: Path = ROOT) -> str:
    """Hash of the project code a grid point with model `_target_` runs: the pipeline plus its
    model's module and their project imports. Models outside the project (scikit-learn) add
    nothing but the pipeline; their package versions are recorded as tags."""
    return _hash_files(closure((*PIPELINE_ROOTS, model_module(target)), root), root)


def modules_in_key(target: str, root: Path = ROOT) -> list[str]:
    """The modules `code_key(target)` hashes (for the README and for users asking why)."""
    return closure((*PIPELINE_ROOTS, model_module(target)), root)
