"""Compiled NLP functions (codegen): same numbers as the CasADi graph, cached on disk, compiled
in the background in auto mode, and a clean fallback without a compiler."""
import time

import pytest

from tslip_opt import codegen
from tslip_opt import solver as sv
from tslip_opt.errors import SpecError

from .conftest import problem


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TSLIP_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv("TSLIP_OPT_CFLAGS", "-O0")  # the test checks the mechanism, not the speed
    codegen.digest.cache_clear()
    yield tmp_path
    codegen.digest.cache_clear()


def _warm_solve(solved):
    pr = problem(4.5, 0.4, "body")
    start = solved["vpa_4"].raw.iterate
    return sv.solve_nlp(pr, start.takeoff, start)


def _newton(solved):
    start = solved["vpa_4"].raw.iterate
    return sv.solve_newton(problem(4.5, 0.4, "body"), start.takeoff, start)


def _far_start_violation(solved):
    start = solved["vpa_4"].raw.iterate
    return sv.start_violation(problem(6.0, 0.4, "body"), start.takeoff, start)


def test_compiled_solve_matches_the_graph(solved, cache, monkeypatch):
    graph, graph_violation, graph_newton = _warm_solve(solved), _far_start_violation(solved), _newton(solved)
    assert not graph.compiled and not graph_newton.compiled
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    compiled = _warm_solve(solved)
    # the sweep's start check evaluates the library's constraints: the same values
    assert abs(_far_start_violation(solved) - graph_violation) < 1e-12 and graph_violation > 0.1
    # Newton's method on the library's constraint Jacobian: the graph's steps and root
    newton = _newton(solved)
    assert newton.compiled and newton.converged and newton.iterations == graph_newton.iterations
    assert abs(newton.iterate.X - graph_newton.iterate.X).max() < 1e-9
    libraries = list(cache.glob("tslip_*.so"))
    assert compiled.compiled and compiled.converged and len(libraries) == 1
    assert compiled.iterations == graph.iterations
    assert abs(compiled.objective - graph.objective) < 1e-10
    assert abs(compiled.iterate.X - graph.iterate.X).max() < 1e-9
    monkeypatch.setattr(codegen, "_spawn", lambda *a, **k: pytest.fail("compiled again"))
    assert _warm_solve(solved).compiled  # from the cache
    assert sorted(p.name for p in cache.iterdir()) == [libraries[0].name]  # nothing left behind


def test_a_new_compile_prunes_libraries_unused_for_a_month(cache, monkeypatch):
    import os
    old, recent = cache / "tslip_old.so", cache / "tslip_recent.so"
    for f in (old, recent):
        f.write_bytes(b"")
    os.utime(old, (time.time() - 31 * 86400,) * 2)
    codegen._prune(cache)
    assert not old.exists() and recent.exists()


def test_auto_mode_compiles_in_the_background(solved, cache, monkeypatch):
    """auto: the solve does not wait; a detached process compiles (here with a compiler that
    fails at once, so the failure is recorded and not retried) and releases the lock."""
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    monkeypatch.setenv("CC", "false")
    t0 = time.perf_counter()
    assert not _warm_solve(solved).compiled
    assert time.perf_counter() - t0 < 5
    deadline = time.time() + 60
    while not list(cache.glob("*.failed")) and time.time() < deadline:
        time.sleep(0.2)
    while (cache / "compile.lock").exists() and time.time() < deadline:
        time.sleep(0.2)
    assert len(list(cache.glob("*.failed"))) == 1 and not (cache / "compile.lock").exists()
    assert len(list(cache.glob("*.log"))) == 1  # kept, since the compile failed
    assert not _warm_solve(solved).compiled and not (cache / "compile.lock").exists()


def test_no_compiler_falls_back_to_the_graph(solved, cache, monkeypatch):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    monkeypatch.setenv("CC", "no-such-compiler-here")
    result = _warm_solve(solved)
    assert result.converged and not result.compiled and not list(cache.iterdir())


def test_bad_compile_mode_is_one_clear_error(monkeypatch):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "sometimes")
    with pytest.raises(SpecError, match="TSLIP_OPT_COMPILE = 'sometimes': allowed are auto, always, never"):
        codegen.mode()


def test_an_unwritable_cache_falls_back_to_the_graph(solved, tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("TSLIP_OPT_CACHE", str(blocker / "cache"))  # below a file: mkdir fails
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    codegen.digest.cache_clear()
    result = _warm_solve(solved)
    assert result.converged and not result.compiled
    assert "solving on CasADi's graph" in capsys.readouterr().err


def test_cli_rejects_a_bad_compile_mode_in_one_line(monkeypatch, capsys):
    from tslip_opt.cli import main

    from .conftest import ROOT
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "fast")
    assert main(["solve", str(ROOT / "problems" / "ostrich_vpa.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "TSLIP_OPT_COMPILE = 'fast'" in err
