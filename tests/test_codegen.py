"""The compiled-function cache: atomic builds, content checks, rebuilds, fallbacks, clearing."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from gaitstop import codegen
from gaitstop.cli import main

POINT = np.array([0.3, -1.2])


@pytest.fixture
def function():
    x = ca.SX.sym("x", 2)
    return ca.Function("cache_probe", [x], [ca.sumsqr(x) + ca.cos(x[1])])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITSTOP_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _library(cache: Path) -> Path:
    (library,) = cache.glob("cache_probe_*.so")
    return library


def _agrees(loaded, function) -> bool:
    return float(loaded(POINT)) == pytest.approx(float(function(POINT)), rel=1e-14)


def test_builds_inside_the_cache_and_renames_atomically(cache, function, monkeypatch):
    renames = []
    real = codegen.os.replace

    def recording(source, target):
        renames.append((Path(source), Path(target)))
        real(source, target)

    monkeypatch.setattr(codegen.os, "replace", recording)
    work = cache.parent / "work"
    work.mkdir()
    monkeypatch.chdir(work)  # the working directory is never written (an interrupted build)
    loaded = codegen.compile_function(function)
    assert not list(work.iterdir())
    assert loaded is not function and _agrees(loaded, function)
    assert renames and all(source.parent.parent == cache for source, _ in renames)
    assert not list(cache.glob(".build-*"))
    assert _library(cache).with_suffix(".sha256").is_file()


def test_two_at_once_build_the_library_once_and_both_load_it(cache, function, monkeypatch):
    """Two threads (separate lock descriptions, as two processes) ask for it together: one
    compiles while the other waits on the lock, then loads what the first built."""
    import threading
    import time

    builds = []
    real = codegen._compile

    def slow(*arguments):
        builds.append(threading.get_ident())
        time.sleep(0.5)  # long enough for the other to arrive while this one builds
        return real(*arguments)

    monkeypatch.setattr(codegen, "_compile", slow)
    loaded = []
    threads = [
        threading.Thread(target=lambda: loaded.append(codegen.compile_function(function)))
        for _ in range(2)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(builds) == 1
    assert len(loaded) == 2 and all(f is not function and _agrees(f, function) for f in loaded)
    assert not list(cache.glob("*.lock"))


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_a_damaged_library_is_rebuilt_before_loading(cache, function, damage):
    codegen.compile_function(function)
    library = _library(cache)
    good = library.read_bytes()
    if damage == "truncate":
        library.write_bytes(good[: len(good) // 3])
    else:
        library.write_bytes(np.random.default_rng(3).bytes(len(good)))
    loaded = codegen.compile_function(function)
    assert loaded is not function and _agrees(loaded, function)
    assert _library(cache).stat().st_size == len(good)


def test_an_unusable_cache_warns_and_falls_back_to_the_vm(tmp_path, function, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("GAITSTOP_CACHE", str(blocker / "cache"))
    with pytest.warns(UserWarning, match="cannot be used"):
        assert codegen.compile_function(function) is function


def _rosenbrock_nlp() -> dict:
    """A parametric NLP with a nonlinear constraint: Rosenbrock's valley inside a disc."""
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p")
    return {
        "x": x,
        "p": p,
        "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2,
        "g": ca.sumsqr(x) - p,
    }


NLP_OPTIONS = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}


def test_a_compiled_nlp_iterates_as_the_vms_and_is_built_once(cache):
    """The compiled solver's functions are the VM's: same iterations, same solution (the
    constraint active), for two values of the parameter; a second solver loads the library."""
    nlp = _rosenbrock_nlp()
    vm = ca.nlpsol("probe_nlp", "ipopt", nlp, NLP_OPTIONS)
    compiled = codegen.compile_nlp("probe_nlp", nlp, NLP_OPTIONS)
    (library,) = cache.glob("probe_nlp_*.so")
    for radius in (0.5, 2.0):
        arguments = {"x0": [-1.0, 1.5], "p": radius, "ubg": 0.0}
        want, got = vm(**arguments), compiled(**arguments)
        assert compiled.stats()["iter_count"] == vm.stats()["iter_count"]
        assert compiled.stats()["success"]
        np.testing.assert_allclose(np.asarray(got["x"]), np.asarray(want["x"]), atol=1e-12)
    assert float(ca.sumsqr(got["x"])) <= 2.0 + 1e-8
    built = library.stat().st_mtime_ns
    codegen.compile_nlp("probe_nlp", _rosenbrock_nlp(), NLP_OPTIONS)
    assert cache.glob("probe_nlp_*.so") and library.stat().st_mtime_ns >= built
    assert len(list(cache.glob("probe_nlp_*.so"))) == 1


def test_an_nlp_without_a_usable_cache_warns_and_solves_in_the_vm(tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("GAITSTOP_CACHE", str(blocker / "cache"))
    with pytest.warns(UserWarning, match="cannot be used"):
        solver = codegen.compile_nlp("probe_nlp", _rosenbrock_nlp(), NLP_OPTIONS)
    solution = solver(x0=[-1.0, 1.5], p=2.0, ubg=0.0)
    assert solver.stats()["success"] and float(ca.sumsqr(solution["x"])) <= 2.0 + 1e-8


def test_cache_info_and_clear(cache, function, capsys):
    codegen.compile_function(function)
    assert main(["cache", "info"]) == 0
    assert "1 compiled libraries" in capsys.readouterr().out
    assert main(["cache", "clear"]) == 0
    assert "removed 1" in capsys.readouterr().out
    assert codegen.cache_entries() == []
    assert not list(cache.glob("*.sha256"))


def test_clear_and_prune_touch_only_gaitstops_files(cache, function, monkeypatch, capsys):
    """A user's own ``.so`` beside the cache's is kept; a killed compile's scratch goes."""
    import os
    import time

    codegen.compile_function(function)
    theirs = [cache / "mylib.so", cache / "other_0123456789abcdef0123.so"]  # no digest
    for path in theirs:
        path.write_bytes(b"a user's library")
    (cache / "library_rabbit_0123.npz").write_bytes(b"plans")
    killed, running = cache / ".build-killed", cache / ".build-running"
    killed.mkdir()
    running.mkdir()
    old = time.time() - 2 * codegen.ABANDONED_BUILD_AGE
    os.utime(killed, (old, old))
    assert main(["cache", "info"]) == 0
    assert "1 compiled libraries, 1 recovery libraries" in capsys.readouterr().out
    assert codegen.abandoned_builds() == [killed]
    # prune: only what was not used for the days given (a load renews a library's use)
    os.utime(cache / "library_rabbit_0123.npz", (old - 86400 * 40,) * 2)
    assert main(["cache", "prune", "--days", "30"]) == 0
    assert "removed 1 " in capsys.readouterr().out
    assert not killed.exists() and running.exists() and _library(cache).exists()
    assert main(["cache", "clear"]) == 0
    assert "removed 1 " in capsys.readouterr().out
    assert all(path.read_bytes() == b"a user's library" for path in theirs)
    assert running.exists()  # a compile that may still be running is left alone
    with pytest.raises(codegen.SettingError, match="days"):
        codegen.prune_cache(-1.0)


def test_an_empty_cache_variable_is_the_default_not_the_current_folder(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("GAITSTOP_CACHE", "")
    assert codegen.cache_directory() == Path.home() / ".cache" / "gaitstop"
    monkeypatch.setenv("GAITSTOP_CACHE", "~/elsewhere")
    assert codegen.cache_directory() == Path.home() / "elsewhere"


def test_a_fast_build_is_unoptimised_and_gives_the_same_numbers(cache, monkeypatch):
    """``$GAITSTOP_FAST_BUILD`` turns -O2 into -O0; the compiled numbers do not change."""
    import gaitstop
    from gaitstop.model.symbolic_twin import SymbolicTwin

    optimised = ("-O2", "-shared", "-fPIC")
    monkeypatch.setenv(codegen.FAST_BUILD_VARIABLE, "0")
    assert codegen.build_flags(optimised) == optimised
    monkeypatch.setenv(codegen.FAST_BUILD_VARIABLE, "1")
    assert codegen.build_flags(optimised) == ("-O0", "-shared", "-fPIC")
    dynamics = SymbolicTwin(gaitstop.load_biped("rabbit").pin_model).functions["grf"]
    fast = codegen.compile_function(dynamics, optimised)
    monkeypatch.setenv(codegen.FAST_BUILD_VARIABLE, "0")
    full = codegen.compile_function(dynamics, optimised)
    assert len(codegen.cache_entries()) == 2
    rng = np.random.default_rng(0)
    for _ in range(5):
        arguments = [rng.standard_normal(dynamics.size1_in(i)) for i in range(dynamics.n_in())]
        for got, want in zip(fast.call(arguments), full.call(arguments)):
            assert np.array_equal(np.asarray(got), np.asarray(want))


def test_cache_warm_builds_a_robots_controllers_and_says_what_it_compiles(cache, capsys):
    assert main(["cache", "warm", "--robot", "acrobot"]) == 0
    said = capsys.readouterr()
    assert "acrobot: K_B and the MPCs built" in said.out  # the single-level and the default
    compiled = [line for line in said.err.splitlines() if line.startswith("gaitstop: compiling ")]
    assert any("ilqr_iteration" in line for line in compiled)
    assert len(compiled) == len(codegen.cache_entries()) >= 3  # one line per library built
    assert main(["cache", "warm", "--robot", "acrobot"]) == 0
    assert "compiling" not in capsys.readouterr().err  # built once: nothing said the second time
