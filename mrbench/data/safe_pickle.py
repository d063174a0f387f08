"""Load processed pickles without letting them run code.

A pickle names the callables that rebuild its objects (`module.name` globals), and plain
`pickle.load` imports and calls whatever it names: a file whose `__reduce__` returns
`(os.system, ("...",))` runs that command on load. The MREO processed files only hold dicts,
lists, strings and numbers (pickle opcodes that call nothing) plus numpy arrays, dtypes and
scalars, so `SafeUnpickler` resolves only the handful of numpy globals those need, as numpy
1.x / Python 2 (`numpy.core...`) and numpy 2 (`numpy._core...`) write them, and refuses every
other global *before* importing or calling it.
"""
from __future__ import annotations

import io
import pickle
from typing import BinaryIO

# (module, name) a processed file may reference. Each only builds data: an array from its
# buffer, a dtype from its code, a numpy scalar from its bytes.
ALLOWED_GLOBALS = frozenset({
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("numpy.core.multiarray", "_reconstruct"),  # numpy 1.x and Python 2 writers
    ("numpy.core.multiarray", "scalar"),
    ("numpy.core.numeric", "_frombuffer"),  # protocol 5 arrays
    ("numpy._core.multiarray", "_reconstruct"),  # numpy 2 writers
    ("numpy._core.multiarray", "scalar"),
    ("numpy._core.numeric", "_frombuffer"),
    ("_codecs", "encode"),  # Python 3 protocol-2 writers pickle bytes as encode(str, latin1)
})


class RefusedGlobal(pickle.UnpicklingError):
    """The pickle references a global outside ALLOWED_GLOBALS (nothing was imported)."""

    def __init__(self, module: str, name: str):
        self.module, self.name = module, name
        super().__init__(f"refused global {module}.{name}")


def _latin1_encode(text, encoding="latin1", errors="strict"):
    """`_codecs.encode` as Python 3 pickles bytes (text, 'latin1'); no other codec."""
    if encoding not in ("latin1", "latin-1", "iso-8859-1") or not isinstance(text, str):
        raise pickle.UnpicklingError(f"refused _codecs.encode with codec {encoding!r}")
    return text.encode("latin1", errors)


class SafeUnpickler(pickle.Unpickler):
    """`pickle.Unpickler` that resolves only ALLOWED_GLOBALS."""

    def find_class(self, module: str, name: str):
        if (module, name) not in ALLOWED_GLOBALS:
            raise RefusedGlobal(module, name)
        if (module, name) == ("_codecs", "encode"):
            return _latin1_encode
        if module.startswith("numpy.core."):  # numpy 2 keeps numpy.core only as a warning shim
            import numpy as np

            if int(np.__version__.split(".")[0]) >= 2:
                module = "numpy._core." + module[len("numpy.core."):]
        return super().find_class(module, name)

    def persistent_load(self, pid):
        raise pickle.UnpicklingError("persistent ids are not part of the format")


def load(file: BinaryIO, *, encoding: str = "latin1"):
    """`pickle.load(file, encoding=...)` restricted to ALLOWED_GLOBALS."""
    return SafeUnpickler(file, encoding=encoding).load()


def loads(data: bytes, *, encoding: str = "latin1"):
    return load(io.BytesIO(data), encoding=encoding)
