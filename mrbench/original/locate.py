"""Where the user's clone of the original and its Python 2.7 environment are, and how to run it.

The authors' code carries no licence, so mrbench never ships it: the user points at their own
clone (``model.original=...``, ``$MRBENCH_ORIGINAL`` or ``make ... ORIGINAL=...``) and mrbench
runs it unmodified there, with the interpreter ``make original-env`` built.
"""
from __future__ import annotations

import os
from pathlib import Path

from mrbench.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_ENV = ROOT / ".venv-original"
ENV_ORIGINAL = "MRBENCH_ORIGINAL"
ENV_PYTHON = "MRBENCH_ORIGINAL_PYTHON"
ENV_THEANO_CACHE = "MRBENCH_THEANO_CACHE"


def theano_cache() -> Path:
    """Theano's compile cache: persistent, because the first compile of their graph takes minutes."""
    return Path(os.environ.get(ENV_THEANO_CACHE) or Path.home() / ".cache" / "mrbench" / "theano")


def find_clone(original: str | os.PathLike | None, module: str = "mr_gan") -> Path:
    """The clone's folder; ConfigError saying what to set when it is missing or not a clone."""
    where = original or os.environ.get(ENV_ORIGINAL)
    if not where:
        raise ConfigError(
            "the original's code is not bundled: clone Healthcare-Robotics/mr-gan yourself and point "
            f"mrbench at it with model.original=/path/to/mr-gan, ${ENV_ORIGINAL}, or "
            "`make ... ORIGINAL=/path/to/mr-gan`")
    path = Path(where).expanduser()
    if not path.is_dir():
        raise ConfigError(f"original={where}: no such folder; set it to your clone of mr-gan "
                          f"(model.original or ${ENV_ORIGINAL})")
    if not (path / f"{module}.py").is_file() or not (path / "mr_gan.py").is_file():
        raise ConfigError(f"original={where} is not a clone of mr-gan: it has no {module}.py "
                          "(and mr_gan.py) at its top level")
    return path.resolve()


def find_python(python: str | os.PathLike | None) -> str:
    """The interpreter to run their code with; ConfigError pointing at `make original-env`."""
    choice = python or os.environ.get(ENV_PYTHON)
    if choice:
        if not os.access(str(choice), os.X_OK):
            raise ConfigError(f"python={choice}: not an executable interpreter; run "
                              "`make original-env` or point model.python / "
                              f"${ENV_PYTHON} at a Python 2.7 with the original's packages")
        return str(choice)
    default = DEFAULT_ENV / "bin" / "python"
    if not os.access(default, os.X_OK):
        raise ConfigError(f"the original's Python 2.7 environment is missing ({DEFAULT_ENV}): "
                          "run `make original-env` once (or set model.python / "
                          f"${ENV_PYTHON})")
    return str(default)


def child_env(threads: int | None = None) -> dict:
    """Environment for their process: Keras on Theano, OpenBLAS, float32, the persistent cache.
    ``threads`` pins OpenBLAS/OpenMP; None leaves all cores to it, as the authors ran it."""
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    cache = theano_cache()
    cache.mkdir(parents=True, exist_ok=True)
    flags = f"blas.ldflags=-lopenblas,floatX=float32,base_compiledir={cache}"
    if env.get("THEANO_FLAGS"):
        flags += "," + env["THEANO_FLAGS"]  # later entries win: the user's own flags
    env.update(KERAS_BACKEND="theano", THEANO_FLAGS=flags)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        if threads:
            env[var] = str(threads)
        else:
            env.pop(var, None)
    return env
