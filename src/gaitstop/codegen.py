"""Compile CasADi functions to C and load them, cached on disk by content.

The symbolic twin's Lie derivatives evaluate about 2-3 times faster as C than
in CasADi's virtual machine. Compiling with ``-O0`` takes under a second; the
shared object is kept under ``$GAITSTOP_CACHE`` (default
``~/.cache/gaitstop``), named by a hash of the function, so a model is
compiled once per machine.

The cache is never trusted blindly: a library is built in a scratch
directory inside the cache (so the final rename is atomic, whatever
filesystem /tmp is on) and recorded with the SHA-256 of its bytes; a library
whose bytes do not match (truncated, overwritten) is removed and rebuilt
before it is loaded, and one that still fails to load is dropped. Without a
C compiler, or when the cache cannot be created or written, the function
runs in CasADi's VM with a warning. ``gaitstop cache info`` / ``clear``
inspect and empty it.

``$GAITSTOP_FAST_BUILD=1`` builds every function with ``-O0``, also those
asked for optimised (the MPC's iteration: a 4-link chain's takes ~7 s to
build instead of ~70 s, and runs ~2× slower). Without fast-math the
numbers are the same bit for bit; the test suite sets it.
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
FAST_BUILD_VARIABLE = "GAITSTOP_FAST_BUILD"
LIBRARY_SUFFIX = ".so"
DIGEST_SUFFIX = ".sha256"


def cache_directory() -> Path:
    """Where compiled functions are kept."""
    return Path(os.environ.get("GAITSTOP_CACHE", Path.home() / ".cache" / "gaitstop"))


def compiler() -> str | None:
    """The C compiler to use ($CC, else gcc or cc on the PATH), or None."""
    candidate = os.environ.get("CC")
    if candidate and shutil.which(candidate):
        return candidate
    return shutil.which("gcc") or shutil.which("cc")


def build_flags(flags: tuple) -> tuple:
    """``flags`` with every optimisation level ``-O0`` when ``$GAITSTOP_FAST_BUILD`` is set."""
    if os.environ.get(FAST_BUILD_VARIABLE, "0") in ("", "0"):
        return tuple(flags)
    return tuple("-O0" if flag.startswith("-O") else flag for flag in flags)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _is_intact(library: Path) -> bool:
    """Whether ``library`` exists and its bytes match the digest written beside it."""
    record = library.with_suffix(DIGEST_SUFFIX)
    try:
        return library.is_file() and record.read_text().strip() == _digest(library)
    except OSError:
        return False


def _remove(library: Path) -> None:
    for path in (library, library.with_suffix(DIGEST_SUFFIX)):
        path.unlink(missing_ok=True)


def _build(function: ca.Function, command: str, library: Path, flags: tuple) -> str | None:
    """Compile ``function`` into ``library`` atomically; None on success, else why not."""
    name = function.name()
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as scratch:
        source = Path(scratch) / f"{name}.c"
        generated = function.generate(f"{name}.c", {"with_header": False})
        shutil.move(generated, source)
        partial = Path(scratch) / f"{name}{LIBRARY_SUFFIX}"
        completed = subprocess.run(
            [command, *flags, str(source), "-o", str(partial)],
            capture_output=True,
            text=True,
        )
        if completed.returncode != 0:
            return f"the compiler failed: {completed.stderr[:200]}"
        record = Path(scratch) / "digest"
        record.write_text(_digest(partial))
        os.replace(record, library.with_suffix(DIGEST_SUFFIX))
        os.replace(partial, library)
    return None


def compile_function(function: ca.Function, flags: tuple = COMPILER_FLAGS) -> ca.Function:
    """A compiled, loaded copy of ``function`` (or ``function`` itself, with a warning, if not).

    Parameters
    ----------
    function : casadi.Function
    flags : tuple of str
        Compiler flags (part of the cache key).

    Returns
    -------
    casadi.Function
        The C library's function, or ``function`` when there is no C compiler,
        the cache cannot be used, or the library cannot be built or loaded.
    """
    command = compiler()
    if command is None:
        return function
    flags = build_flags(flags)
    key = hashlib.sha256((function.serialize() + " ".join(flags)).encode()).hexdigest()[:20]
    name = function.name()
    library = cache_directory() / f"{name}_{key}{LIBRARY_SUFFIX}"
    for attempt in range(2):
        try:
            if not _is_intact(library):
                _remove(library)
                reason = _build(function, command, library, flags)
                if reason is not None:
                    break
            return ca.external(name, str(library))
        except OSError as error:
            reason = f"the cache {library.parent} cannot be used ({error})"
            break
        except RuntimeError as error:
            reason = f"the library {library.name} did not load ({str(error)[:120]})"
            _remove(library)
            if attempt == 1:
                break
    warnings.warn(f"{name}: {reason}; using CasADi's VM (slower)", stacklevel=2)
    return function


def cache_entries() -> list[Path]:
    """The compiled libraries in the cache."""
    directory = cache_directory()
    return sorted(directory.glob(f"*{LIBRARY_SUFFIX}")) if directory.is_dir() else []


def clear_cache() -> int:
    """Remove every compiled library (and its digest) from the cache; returns how many."""
    entries = cache_entries()
    for library in entries:
        _remove(library)
    return len(entries)


class BufferedFunction:
    """Evaluate a CasADi function through preallocated numpy buffers.

    CasADi's ordinary call converts every argument and result; its buffer
    interface reads and writes numpy memory in place, several times faster.
    CasADi stores dense matrices column by column, so an ``nz × (N+1)``
    argument is the memory of a C-ordered ``(N+1, nz)`` array. The returned
    arrays are the buffers themselves: copy what must outlive the next call.

    Parameters
    ----------
    function : casadi.Function
    arguments, results : list of tuple, optional
        Shapes of the numpy arrays behind each argument and result (each
        holding exactly that argument's or result's nonzeros); default flat
        vectors.

    Raises
    ------
    ValueError
        A shape whose size is not the function's.
    """

    def __init__(self, function: ca.Function, arguments=None, results=None):
        self.function = function
        arguments = arguments or [(function.nnz_in(i),) for i in range(function.n_in())]
        results = results or [(function.nnz_out(i),) for i in range(function.n_out())]
        self.arguments = [np.zeros(shape) for shape in arguments]
        self.results = [np.zeros(shape) for shape in results]
        for kind, arrays, sizes in (
            ("argument", self.arguments, function.nnz_in),
            ("result", self.results, function.nnz_out),
        ):
            for index, array in enumerate(arrays):
                if array.size != sizes(index):
                    raise ValueError(f"{kind} {index} of {function.name()} has the wrong size")
        self._buffer, self._evaluate = function.buffer()
        for index, array in enumerate(self.arguments):
            self._buffer.set_arg(index, memoryview(array))
        for index, array in enumerate(self.results):
            self._buffer.set_res(index, memoryview(array))

    def __call__(self, *values) -> list[np.ndarray]:
        """Copy ``values`` into the arguments, evaluate, return the result buffers."""
        for array, value in zip(self.arguments, values):
            array[...] = value
        self._evaluate()
        return self.results
