"""Compile CasADi functions to C and load them, cached on disk by content.

The symbolic twin's Lie derivatives evaluate about 2-3 times faster as C than
in CasADi's virtual machine. Compiling with ``-O0`` takes under a second; the
shared object is kept under ``$GAITSTOP_CACHE`` (default
``~/.cache/gaitstop``), named by a hash of the function, so a model is
compiled once per machine. Without a C compiler the function is returned as
it is.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

COMPILER_FLAGS = ("-O0", "-shared", "-fPIC")


def cache_directory() -> Path:
    """Where compiled functions are kept."""
    return Path(os.environ.get("GAITSTOP_CACHE", Path.home() / ".cache" / "gaitstop"))


def compiler() -> str | None:
    """The C compiler to use ($CC, else gcc or cc on the PATH), or None."""
    candidate = os.environ.get("CC")
    if candidate and shutil.which(candidate):
        return candidate
    return shutil.which("gcc") or shutil.which("cc")


def compile_function(function: ca.Function) -> ca.Function:
    """A compiled, loaded copy of ``function`` (or ``function`` itself if compiling fails).

    Parameters
    ----------
    function : casadi.Function

    Returns
    -------
    casadi.Function
    """
    command = compiler()
    if command is None:
        return function
    key = hashlib.sha256(function.serialize().encode()).hexdigest()[:20]
    name = function.name()
    library = cache_directory() / f"{name}_{key}.so"
    if not library.exists():
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as scratch:
            source = Path(scratch) / f"{name}.c"
            generated = function.generate(f"{name}.c", {"with_header": False})
            shutil.move(generated, source)
            partial = Path(scratch) / f"{name}.so"
            completed = subprocess.run(
                [command, *COMPILER_FLAGS, str(source), "-o", str(partial)],
                capture_output=True,
                text=True,
            )
            if completed.returncode != 0:
                warnings.warn(
                    f"compiling {name} failed; using CasADi's VM: {completed.stderr[:200]}",
                    stacklevel=2,
                )
                return function
            os.replace(partial, library)
    return ca.external(name, str(library))


class BufferedFunction:
    """Evaluate a single-input CasADi function through preallocated numpy buffers.

    CasADi's ordinary call converts every argument and result; its buffer
    interface reads and writes numpy memory in place, several times faster.
    The returned arrays are the buffers themselves: copy what must outlive
    the next call.
    """

    def __init__(self, function: ca.Function):
        self.function = function
        self.argument = np.zeros(function.size1_in(0))
        self.results = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        self._buffer, self._evaluate = function.buffer()
        self._buffer.set_arg(0, memoryview(self.argument))
        for index, result in enumerate(self.results):
            self._buffer.set_res(index, memoryview(result))

    def __call__(self, argument: np.ndarray) -> list[np.ndarray]:
        """The function's results at ``argument`` (views into the buffers)."""
        self.argument[:] = argument
        self._evaluate()
        return self.results
