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
before it is loaded, and one that still fails to load is dropped. Processes
that need the same library at once (a sweep's workers, two experiments)
build it once: the others wait on a lock file beside it and load what the
first built. Without a
C compiler, or when the cache cannot be created or written, the function
runs in CasADi's VM with a warning. ``gaitstop cache info`` / ``clear`` /
``prune`` inspect it, empty it, and drop what was not used for a while;
they touch only gaitstop's own files (a library named ``<function>_<20 hex
digits>.so`` with its ``.sha256`` digest beside it, a recovery library
``library_*.npz``, a scratch ``.build-*`` folder of a compile that was
killed), never another ``*.so`` of a folder the variable points at. An
empty ``$GAITSTOP_CACHE`` is the default, not the current folder.

``$GAITSTOP_FAST_BUILD=1`` builds every function with ``-O0``, also those
asked for optimised (the MPC's iteration: a 4-link chain's takes ~7 s to
build instead of ~70 s, and runs ~2× slower). Without fast-math the
numbers are the same bit for bit; the test suite sets it.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import logging
import os
import re
import shutil
import subprocess
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO

import casadi as ca
import numpy as np

from gaitstop.errors import SettingError

LOGGER = logging.getLogger("gaitstop")
"""gaitstop's logger: what is being built, and how long it took (the CLI prints INFO)."""
COMPILER_FLAGS = ("-O0", "-shared", "-fPIC")
FAST_BUILD_VARIABLE = "GAITSTOP_FAST_BUILD"
LIBRARY_SUFFIX = ".so"
DIGEST_SUFFIX = ".sha256"
LOCK_SUFFIX = ".lock"


ABANDONED_BUILD_AGE = 3600.0
"""Seconds after which a ``.build-*`` scratch folder is a killed compile's, not a running one's."""
_OWN_LIBRARY = re.compile(r"^.+_[0-9a-f]{20}\.so$")


def cache_directory() -> Path:
    """Where compiled functions are kept: ``$GAITSTOP_CACHE`` if set and not empty."""
    chosen = os.environ.get("GAITSTOP_CACHE", "").strip()
    return Path(chosen).expanduser() if chosen else Path.home() / ".cache" / "gaitstop"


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


@contextlib.contextmanager
def _building(library: Path) -> Iterator[None]:
    """Hold the lock of ``library``'s build: one process (or thread) builds, the others wait.

    The lock file is removed by the holder when it is done; a waiter then holds
    the removed file's lock and re-checks the library, which is what it waited for.
    """
    lock = library.with_suffix(LOCK_SUFFIX)
    descriptor = os.open(lock, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        lock.unlink(missing_ok=True)
        os.close(descriptor)


def _remove(library: Path) -> None:
    for path in (library, library.with_suffix(DIGEST_SUFFIX)):
        path.unlink(missing_ok=True)


def _build(functions: list[ca.Function], name: str, command: str, library: Path, flags: tuple):
    """Compile ``functions`` into ``library`` atomically; None on success, else why not.

    Says so on the ``gaitstop`` logger (INFO) before and after: a build takes
    from a second to minutes, and the command line shows these lines.
    """
    started = time.perf_counter()
    LOGGER.info(
        "compiling %s to C (%s, first use; kept in %s) ...", name, " ".join(flags), library.parent
    )
    reason = _compile(functions, name, command, library, flags)
    LOGGER.info(
        "compiled %s in %.1f s" if reason is None else "compiling %s failed after %.1f s",
        name,
        time.perf_counter() - started,
    )
    return reason


def _compile(
    functions: list[ca.Function], name: str, command: str, library: Path, flags: tuple
) -> str | None:
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as scratch:
        # generated straight into the scratch folder: an interrupted build leaves
        # nothing in the working directory
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for function in functions:
            generator.add(function)
        source = Path(generator.generate(f"{scratch}{os.sep}"))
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


def _cached(
    name: str,
    content: str,
    functions: Callable[[], list[ca.Function]],
    load: Callable[[str], ca.Function],
    flags: tuple,
) -> ca.Function | str:
    """``load`` of the cached library of ``functions`` (built first if it is not there), or
    why not.

    ``content`` identifies what the functions compute (with the flags, the
    cache key); ``functions`` gives them only when a build is needed.
    """
    command = compiler()
    if command is None:
        return "no C compiler"
    key = hashlib.sha256((content + " ".join(flags)).encode()).hexdigest()[:20]
    library = cache_directory() / f"{name}_{key}{LIBRARY_SUFFIX}"
    for _attempt in range(2):
        try:
            if not _is_intact(library):
                library.parent.mkdir(parents=True, exist_ok=True)
                with _building(library):
                    reason = None
                    if not _is_intact(library):  # not built while this one waited
                        _remove(library)
                        reason = _build(functions(), name, command, library, flags)
                if reason is not None:
                    return reason
            loaded = load(str(library))
            with contextlib.suppress(OSError):
                os.utime(library)  # last use, for prune_cache
            return loaded
        except OSError as error:
            return f"the cache {library.parent} cannot be used ({error})"
        except RuntimeError as error:
            reason = f"the library {library.name} did not load ({str(error)[:120]})"
            _remove(library)
    return reason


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
    if compiler() is None:
        return function
    name = function.name()
    loaded = _cached(
        name,
        function.serialize(),
        lambda: [function],
        lambda library: ca.external(name, library),
        build_flags(flags),
    )
    if isinstance(loaded, str):
        warnings.warn(f"{name}: {loaded}; using CasADi's VM (slower)", stacklevel=2)
        return function
    return loaded


NLP_DERIVATIVES = ("nlp_f", "nlp_g", "nlp_grad", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
"""The functions of an IPOPT ``nlpsol`` its compiled library holds beside the problem
``nlp`` itself (as CasADi's ``generate_dependencies`` writes them): cost, constraints,
gradients, the constraints' Jacobian and the Lagrangian's Hessian."""


def compile_nlp(name: str, nlp: dict, options: dict, flags: tuple = COMPILER_FLAGS) -> ca.Function:
    """An IPOPT solver of ``nlp`` whose functions and derivatives are compiled C, cached.

    The problem and its :data:`NLP_DERIVATIVES` (as CasADi's VM solver of
    ``nlp`` makes them) are compiled once per machine, keyed by the
    problem's expressions and the flags, so bounds, parameters and IPOPT's
    options can change without a rebuild; the solver is made from the
    library. It iterates as the VM's does.

    Parameters
    ----------
    name : str
        The solver's name (and the library's).
    nlp : dict
        ``x``, ``p``, ``f``, ``g`` as for ``casadi.nlpsol``.
    options : dict
        ``nlpsol`` options (``expand`` is the VM solver's only).
    flags : tuple of str
        Compiler flags (part of the cache key).

    Returns
    -------
    casadi.Function
        The compiled solver; the VM's when there is no C compiler, and (with a
        warning) when the cache cannot be used or the library cannot be built or loaded.
    """

    def in_the_vm() -> ca.Function:
        return ca.nlpsol(name, "ipopt", nlp, options)

    if compiler() is None:
        return in_the_vm()
    problem = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])
    loaded_options = {key: value for key, value in options.items() if key != "expand"}

    def functions() -> list[ca.Function]:
        solver = in_the_vm()
        return [problem, *(solver.get_function(part) for part in NLP_DERIVATIVES)]

    loaded = _cached(
        name,
        problem.serialize(),
        functions,
        lambda library: ca.nlpsol(name, "ipopt", library, loaded_options),
        build_flags(flags),
    )
    if isinstance(loaded, str):
        warnings.warn(f"{name}: {loaded}; using CasADi's VM (slower)", stacklevel=2)
        return in_the_vm()
    return loaded


def cache_entries() -> list[Path]:
    """gaitstop's files in the cache: compiled libraries (with a digest) and recovery libraries."""
    directory = cache_directory()
    if not directory.is_dir():
        return []
    compiled = [
        path
        for path in directory.glob(f"*{LIBRARY_SUFFIX}")
        if _OWN_LIBRARY.match(path.name) and path.with_suffix(DIGEST_SUFFIX).is_file()
    ]
    return sorted(compiled + list(directory.glob("library_*.npz")))


def abandoned_builds(age: float = ABANDONED_BUILD_AGE) -> list[Path]:
    """Scratch ``.build-*`` folders older than ``age`` seconds (a compile that was killed)."""
    directory = cache_directory()
    if not directory.is_dir():
        return []
    now = time.time()
    return sorted(
        path
        for path in directory.glob(".build-*")
        if path.is_dir() and now - path.stat().st_mtime > age
    )


def _discard(entry: Path) -> None:
    if entry.suffix == LIBRARY_SUFFIX:
        _remove(entry)
    else:
        entry.unlink(missing_ok=True)


def clear_cache() -> int:
    """Remove gaitstop's files and abandoned builds from the cache; returns how many entries."""
    entries = cache_entries()
    for entry in entries:
        _discard(entry)
    for scratch in abandoned_builds():
        shutil.rmtree(scratch, ignore_errors=True)
    return len(entries)


def prune_cache(days: float) -> int:
    """Remove gaitstop's files not used for ``days`` days, and abandoned builds; how many entries.

    A compiled library counts as used when it is loaded (its time stamp is
    renewed then); a recovery library when it is written.

    Raises
    ------
    SettingError
        ``days`` is negative or not a finite number.
    """
    if not (isinstance(days, (int, float)) and np.isfinite(days) and days >= 0.0):
        raise SettingError("days", days, "a non-negative, finite number of days")
    cutoff = time.time() - 86400.0 * days
    stale = [entry for entry in cache_entries() if entry.stat().st_mtime < cutoff]
    for entry in stale:
        _discard(entry)
    for scratch in abandoned_builds():
        shutil.rmtree(scratch, ignore_errors=True)
    return len(stale)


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


def write_atomically(path: Path, write: Callable[[BinaryIO], None]) -> Path:
    """Write ``path`` through ``write(stream)`` into a private file, then rename it into place.

    A reader sees the old file or the new one, never a partial one; the folder is made if
    it does not exist yet (a new ``$GAITSTOP_LIBRARIES``, an empty cache). Returns the path.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    with open(partial, "wb") as stream:
        write(stream)
    os.replace(partial, path)
    return path
