"""Compiled NLP functions (codegen): same numbers as the CasADi graph, cached on disk, compiled
in the background in auto mode, and a clean fallback without a compiler."""
import json
import os
import time

import pytest

from tslip_opt import codegen
from tslip_opt import solve as sv
from tslip_opt.errors import SpecError, UsageError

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
    key_file = libraries[0].with_suffix(".key")  # nothing left behind but the library's record
    assert sorted(p.name for p in cache.iterdir()) == [key_file.name, libraries[0].name]
    assert json.loads(key_file.read_text())["compile_s"] > 0


def test_a_new_compile_prunes_libraries_unused_for_a_month(cache, monkeypatch):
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


def _key(**problem_sections):
    return sv.key_for(problem(4.5, 0.4, "body", **problem_sections), "leg_length")


def test_a_key_round_trips_through_json():
    key = _key(free={"vp_radius": {"min": -0.5, "max": 0.5}}, model={"damper": "linear"})
    assert codegen.key_from_data(json.loads(json.dumps(codegen.key_data(key)))) == key
    assert key.free_design == ("vp_radius",) and key.structure.damper == "linear"


def test_the_compile_job_is_handed_over_as_json(cache, monkeypatch):
    started = []
    monkeypatch.setattr(codegen.subprocess, "Popen", lambda args, **kw: started.append(args))
    key = _key()
    codegen._spawn(key, codegen.digest(key), wait=False)
    job = started[0][-1]
    assert started[0][1:3] == ["-m", "tslip_opt.codegen"] and job.endswith(".key")
    assert codegen.key_from_data(json.loads(open(job).read())["key"]) == key


def test_a_cache_writable_by_others_is_refused(cache, monkeypatch):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    cache.chmod(0o770)
    with pytest.raises(UsageError, match=f"cache directory {cache} is writable by group or others "
                                         f"\\(mode 770\\).*chmod go-w"):
        codegen.library(_key())
    assert not list(cache.iterdir())  # nothing written there


def test_a_cache_of_another_user_is_refused(cache, monkeypatch):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    monkeypatch.setattr(codegen.os, "getuid", lambda: os.stat(cache).st_uid + 1)
    with pytest.raises(UsageError, match="belongs to another user"):
        codegen.library(_key())


def test_a_missing_cache_is_created_private(tmp_path, monkeypatch):
    monkeypatch.setenv("TSLIP_OPT_CACHE", str(tmp_path / "new" / "cache"))
    assert codegen.private_cache_dir().stat().st_mode & 0o777 == 0o700


@pytest.fixture
def fake_spawn(cache, monkeypatch):
    """auto mode, a compiler that exists, and a compile that only takes the lock."""
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    monkeypatch.setenv("CC", "true")
    monkeypatch.setattr(codegen, "_announced", set())
    spawned = []
    monkeypatch.setattr(codegen, "_spawn", lambda key, name, wait: spawned.append(name))
    return spawned


def test_a_background_compile_is_announced_once_per_structure(fake_spawn, capsys):
    key = _key()
    assert codegen.library(key) is None and codegen.library(key) is None
    assert capsys.readouterr().err == (
        f"tslip-opt: compiling the NLP for {codegen.describe(key)} in the background (about "
        f"120 s); this run uses CasADi's virtual machine\n")
    assert fake_spawn == [codegen.digest(key)]  # the second call found its compile under way
    assert codegen.describe(key).startswith("body-frame exact VP, bilinear damper, take-off "
                                            "leg_length, ")


def test_a_pending_compile_is_announced_and_a_cached_library_is_not(fake_spawn, cache, capsys):
    key, other = _key(), _key(model={"damper": "linear"})
    codegen.library(key)
    capsys.readouterr()
    assert codegen.library(other) is None  # the lock is held by the first compile
    assert capsys.readouterr().err == (
        f"tslip-opt: the NLP for {codegen.describe(other)} waits for another compile in the "
        f"background; this run uses CasADi's virtual machine\n")
    library = cache / f"{codegen.digest(other)}.so"
    library.write_bytes(b"")
    codegen._announced.clear()
    assert codegen.library(other) == str(library) and capsys.readouterr().err == ""


def test_the_announced_duration_is_that_of_earlier_compiles(fake_spawn, cache, capsys):
    for name, seconds in (("tslip_a", 60.0), ("tslip_b", 80.0)):
        (cache / f"{name}.key").write_text(json.dumps({"key": {}, "compile_s": seconds}))
    codegen.library(_key())
    assert "in the background (about 70 s)" in capsys.readouterr().err


def test_nothing_is_announced_in_mode_never(fake_spawn, monkeypatch, capsys):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "never")
    assert codegen.library(_key()) is None
    assert capsys.readouterr().err == "" and not fake_spawn


def test_a_compile_in_mode_always_says_it_waits(fake_spawn, monkeypatch, capsys):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    key = _key()
    codegen.library(key)
    assert capsys.readouterr().err == (f"tslip-opt: compiling the NLP for {codegen.describe(key)} "
                                       f"(about 120 s) before solving\n")
