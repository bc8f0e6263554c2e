"""Compiled NLP functions (codegen): same numbers as the CasADi graph, cached on disk, compiled
in the background in auto mode, and a clean fallback without a compiler."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from tslip_opt import codegen
from tslip_opt import solver as sv
from tslip_opt.errors import SpecError, UsageError
from tslip_opt.posed import structure_key

from .conftest import ROOT, problem

START_WHOLE = codegen._start_whole


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache of the test's own; whole-NLP compiles (minutes of a core for a paper
    structure) are not started unless the test asks for them (``tiered``)."""
    monkeypatch.setenv("TSLIP_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv("TSLIP_OPT_CFLAGS", "-O0")  # the test checks the mechanism, not the speed
    monkeypatch.setattr(codegen, "_start_whole", lambda key: None)
    codegen.digest.cache_clear()
    codegen.library_name.cache_clear()
    yield tmp_path
    codegen.digest.cache_clear()
    codegen.library_name.cache_clear()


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
    graph, graph_violation, graph_newton = (
        _warm_solve(solved),
        _far_start_violation(solved),
        _newton(solved),
    )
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
    with pytest.raises(
        SpecError, match="TSLIP_OPT_COMPILE = 'sometimes': allowed are auto, always, never"
    ):
        codegen.mode()


def test_an_unwritable_cache_falls_back_to_the_graph(solved, tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("TSLIP_OPT_CACHE", str(blocker / "cache"))  # below a file: mkdir fails
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    codegen.library_name.cache_clear()
    result = _warm_solve(solved)
    assert result.converged and not result.compiled
    assert "solving on CasADi's graph" in capsys.readouterr().err


def test_cli_rejects_a_bad_compile_mode_in_one_line(monkeypatch, capsys):
    from tslip_opt.cli import main

    monkeypatch.setenv("TSLIP_OPT_COMPILE", "fast")
    assert main(["solve", str(ROOT / "problems" / "ostrich_vpa.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "TSLIP_OPT_COMPILE = 'fast'" in err


def _key(**problem_sections):
    return structure_key(problem(4.5, 0.4, "body", **problem_sections), "leg_length")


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
    with pytest.raises(
        UsageError,
        match=f"cache directory {cache} is writable by group or others \\(mode 770\\).*chmod go-w",
    ):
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
        f"30 s); this run uses CasADi's virtual machine\n"
    )
    assert fake_spawn == [codegen.library_name(key)]  # the second call found its compile under way
    assert codegen.describe(key).startswith(
        "body-frame exact VP, bilinear damper, take-off leg_length, "
    )


def test_a_pending_compile_is_announced_and_a_cached_library_is_not(fake_spawn, cache, capsys):
    key, other = _key(), _key(model={"damper": "linear"})
    codegen.library(key)
    capsys.readouterr()
    assert codegen.library(other) is None  # the lock is held by the first compile
    assert capsys.readouterr().err == (
        f"tslip-opt: the NLP for {codegen.describe(other)} waits for another compile in the "
        f"background; this run uses CasADi's virtual machine\n"
    )
    library = cache / f"{codegen.library_name(other)}.so"
    library.write_bytes(b"")
    codegen._announced.clear()
    assert codegen.library(other) == str(library) and capsys.readouterr().err == ""


def test_the_announced_duration_is_that_of_earlier_compiles_of_its_tier(fake_spawn, cache, capsys):
    times = (("tslip_iv_a", 20.0), ("tslip_iv_b", 30.0), ("tslip_c", 100.0), ("tslip_d", 140.0))
    for name, seconds in times:
        (cache / f"{name}.key").write_text(json.dumps({"key": {}, "compile_s": seconds}))
    assert codegen.expected_compile_s(cache, "whole-NLP") == 120.0
    codegen.library(_key())
    assert "in the background (about 25 s)" in capsys.readouterr().err


def test_nothing_is_announced_in_mode_never(fake_spawn, monkeypatch, capsys):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "never")
    assert codegen.library(_key()) is None
    assert capsys.readouterr().err == "" and not fake_spawn


def test_a_compile_in_mode_always_says_it_waits(fake_spawn, monkeypatch, capsys):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    key = _key()
    codegen.library(key)
    assert capsys.readouterr().err == (
        f"tslip-opt: compiling the NLP for {codegen.describe(key)} (about 30 s) before solving\n"
    )


def test_mode_always_uses_a_whole_nlp_library_ready_once_its_interval_library_is_built(
    cache, monkeypatch
):
    """The whole-NLP library cached, its interval library not: mode always compiles the
    interval library, then serves the whole-NLP one without asking for it again."""
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    monkeypatch.setenv("CC", "true")
    key = _key()
    asked = []
    monkeypatch.setattr(codegen, "_start_whole", asked.append)
    monkeypatch.setattr(
        codegen, "_spawn", lambda key, name, wait: codegen.library_file(key).write_bytes(b"")
    )
    codegen.whole_file(key).write_bytes(b"")
    assert codegen.library(key) == str(codegen.whole_file(key)) and asked == []


def _cache_cli(*args) -> int:
    from tslip_opt.cli import main

    return main(["cache", *args])


def _record(cache, name, key, **facts):
    (cache / f"{name}.key").write_text(json.dumps({"key": codegen.key_data(key), **facts}))


def test_cache_list_shows_libraries_the_compile_under_way_and_failed_ones(cache, capsys):
    now = time.time()
    (cache / "tslip_a.so").write_bytes(b"\0" * 2_000_000)
    os.utime(cache / "tslip_a.so", (now - 2 * 3600,) * 2)
    _record(cache, "tslip_a", _key(), compile_s=90.0, compiled_at=now - 3 * 86400)
    (cache / "tslip_iv_e.so").write_bytes(b"\0" * 500)
    (cache / "compile-nlp.lock").write_text("tslip_b")
    _record(cache, "tslip_b", _key(model={"damper": "linear"}))
    (cache / "tslip_c.failed").write_text("\ntslip_c.c:1: error: boom\nmore\n")
    queued = _key(free={"vp_radius": {"min": -0.5, "max": 0.5}})
    _record(cache, codegen.digest(queued), queued)  # asked for, not yet compiled
    assert _cache_cli() == 0
    assert capsys.readouterr().out.splitlines() == [
        f"cache {cache}",
        f"  tslip_a.so  whole-NLP  2.0 MB  built 3 d ago  used 2 h ago  {codegen.describe(_key())}",
        "  tslip_iv_e.so  interval  500 B  built ?  used 0 s ago  structure unknown",
        f"whole-NLP compile under way: tslip_b, started 0 s ago: "
        f"{codegen.describe(_key(model={'damper': 'linear'}))}",
        f"queued: {codegen.digest(queued)} (whole-NLP, waits for its interval library): "
        f"{codegen.describe(queued)}",
        "failed: tslip_c: tslip_c.c:1: error: boom (structure unknown)",
    ]


def test_cache_clear_removes_both_tiers_but_the_compiles_under_way(cache, capsys):
    ours = ("tslip_a.so", "tslip_a.key", "tslip_iv_a.so", "tslip_c.failed", "tslip_c.log")
    locks = {"compile-nlp.lock": "tslip_b", "compile.lock": "tslip_iv_b"}
    under_way = (*locks, "tslip_b.key", "tslip_b.c", "tslip_iv_b_0.c")
    for name in ours + under_way + ("notes.txt",):
        (cache / name).write_text(locks.get(name, "x"))
    assert _cache_cli("clear") == 0
    out = capsys.readouterr().out
    assert sorted(p.name for p in cache.iterdir()) == sorted(under_way + ("notes.txt",))
    assert f"removed {cache / 'tslip_iv_a.so'} (1 B)" in out
    assert out.endswith(
        f"5 files removed from {cache}; kept those of the compile under way (tslip_iv_b, tslip_b)\n"
    )
    for lock in locks:
        os.utime(cache / lock, (time.time() - codegen.STALE_LOCK_S - 1,) * 2)
    assert _cache_cli("clear") == 0  # a dead compile's files go too
    assert [p.name for p in cache.iterdir()] == ["notes.txt"]


def test_cache_list_refuses_a_group_writable_cache_in_one_line(cache, capsys):
    cache.chmod(0o775)
    assert _cache_cli("list") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is writable by group or others (mode 775)" in err


@pytest.fixture
def fake_compile(cache, monkeypatch):
    """A compile that writes ``outcome`` (".so" or ".failed") and releases the lock; ``keys``:
    the structures compiled."""
    monkeypatch.setenv("CC", "true")
    fake = SimpleNamespace(keys=[], outcome=".so")

    def spawn(key, name, wait):
        assert wait and codegen._lock(name).read_text() == name
        (cache / f"{name}{fake.outcome}").write_text("error: boom")
        codegen._lock(name).unlink()
        fake.keys.append((key, codegen.kind(name)))

    monkeypatch.setattr(codegen, "_spawn", spawn)
    return fake


def test_cache_build_compiles_one_interval_library_and_a_whole_nlp_one_a_strategy(
    fake_compile, capsys
):
    """The four take-off strategies of a problem build four NLP structures with one shooting
    interval: one interval library serves them all, built first; then each structure's
    whole-NLP library."""
    from tslip_opt.spec import load_problem

    from .conftest import ROOT

    vpa = str(ROOT / "problems" / "ostrich_vpa.yaml")
    strategies = codegen.problem_keys(load_problem(vpa))
    assert [k.takeoff for k in strategies] == ["leg_length", "grf", "apex", "mpcc"]
    assert len({codegen.library_name(k) for k in strategies}) == 1
    assert len({codegen.digest(k) for k in strategies}) == 4  # four NLP graphs
    assert _cache_cli("build", vpa) == 0
    assert [(k.takeoff, tier) for k, tier in fake_compile.keys] == [("leg_length", "interval")] + [
        (k.takeoff, "whole-NLP") for k in strategies
    ]
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("[1/5] compiling interval library: body-frame exact VP")
    assert out[0].endswith("(about 30 s) ...") and out[1].startswith("[1/5] done")
    assert out[2].startswith("[2/5] compiling whole-NLP library: body-frame exact VP")
    assert out[2].endswith("(about 10 s) ...")
    assert out[-1].startswith(f"5 of 5 libraries of {vpa} ready in ")
    assert _cache_cli("build", vpa) == 0 and len(fake_compile.keys) == 5  # cached now
    assert capsys.readouterr().out.startswith("[1/5] cached interval library: body-frame")


def test_cache_build_says_which_compile_failed(fake_compile, capsys):
    from .conftest import ROOT

    fake_compile.outcome = ".failed"
    assert _cache_cli("build", str(ROOT / "problems" / "ostrich_vpa.yaml")) == 1
    out = capsys.readouterr().out
    assert "[5/5] FAILED: error: boom (log: " in out and "0 of 5 libraries" in out


def test_cache_build_without_a_compiler_is_bad_input(cache, monkeypatch, capsys):
    from .conftest import ROOT

    monkeypatch.setenv("CC", "no-such-compiler-here")
    assert _cache_cli("build", str(ROOT / "problems" / "ostrich_vpa.yaml")) == 2
    assert "no C compiler: `no-such-compiler-here` is not on PATH" in capsys.readouterr().err


def test_a_sweep_needs_every_case_structure(tmp_path):
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(
        "base: {gait: {speed: 4.0, duty_factor: {target: 0.5}}, "
        "solver: {takeoff: grf}}\n"
        "grid: {product: {model.damper: [bilinear, linear], "
        "gait.speed: [4.0, 5.0]}}\n"
    )
    libraries = codegen.file_keys(sweep)
    assert [(k.structure.damper, k.takeoff, codegen.kind(name)) for k, name in libraries] == [
        ("bilinear", "grf", "interval"),
        ("linear", "grf", "interval"),
        ("bilinear", "grf", "whole-NLP"),
        ("linear", "grf", "whole-NLP"),
    ]


def test_design_searches_and_free_torques_need_their_helper_structures():
    from tslip_opt.sweep_spec import load_sweep

    from .conftest import ROOT

    first = {
        name: load_sweep(ROOT / "problems" / f"{name}.yaml").cases[0].problem
        for name in ("free_torque", "optimal_vp")
    }
    free = codegen.problem_keys(first["free_torque"])
    assert {k.vp_mode for k in free} == {"free", "exact"}  # the exact-VP twin it starts from
    design = codegen.problem_keys(first["optimal_vp"])
    assert {"vp_radius" in k.free_design for k in design} == {True, False}  # and its scan


def test_the_mpcc_needs_the_guards_its_polish_holds():
    keys = codegen.problem_keys(problem(4.5, 0.4, "body", solver={"takeoff": "mpcc"}))
    assert [k.takeoff for k in keys] == ["mpcc", "leg_length", "grf", "apex"]


def test_mode_always_does_not_wait_for_another_process_compiling_it(
    fake_spawn, cache, monkeypatch, capsys
):
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    key = _key()
    (cache / "compile.lock").write_text(codegen.library_name(key))
    assert codegen.library(key) is None and not fake_spawn
    assert capsys.readouterr().err.endswith(
        "in the background (about 30 s); this run uses CasADi's virtual machine\n"
    )


def test_sweep_refuses_a_group_writable_cache_before_any_case(cache, capsys, monkeypatch, tmp_path):
    from tslip_opt.cli import main

    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    cache.chmod(0o777)
    out = tmp_path / "never_written"
    assert (
        main(["sweep", str(ROOT / "problems" / "paper_sweep.yaml"), "-o", str(out), "--quiet"]) == 2
    )
    assert "is writable by group or others" in capsys.readouterr().err
    assert not out.exists()


def test_digest_is_the_graph_not_the_source(cache):
    """The library's name hashes the NLP's CasADi graph: the same in another process, another
    for another graph (another integrator), and not touched by anything else in the Key."""
    import subprocess
    import sys
    from dataclasses import replace

    key = structure_key(problem(4.0, 0.4, "body"), "leg_length")
    here = codegen.digest(key)
    code = (
        "from tslip_opt import codegen; from tslip_opt.posed import structure_key; "
        "from tests.conftest import problem; "
        "print(codegen.digest(structure_key(problem(4.0, 0.4, 'body'), 'leg_length')))"
    )
    there = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.strip()
    assert here == there
    assert codegen.digest(replace(key, integrator="rk4")) != here


def _nlp_derivatives(key, compiled, x, p, lam_g) -> list:
    """g, f, the constraint Jacobian, the objective gradient and the Lagrangian's Hessian of a
    structure's NLP at (x, p), from IPOPT's own functions (dense arrays)."""
    import casadi as ca
    import numpy as np

    nlp = ca.nlpsol("check", "ipopt", sv._problem(key, compiled), {"print_time": False})
    calls = (("nlp_jac_g", (x, p)), ("nlp_grad_f", (x, p)), ("nlp_hess_l", (x, p, 1.0, lam_g)))
    out = []
    for name, args in calls:
        values = nlp.get_function(name)(*args)
        values = values if isinstance(values, tuple) else [values]
        out += [np.array(ca.densify(v)) for v in values]
    return out


@pytest.mark.parametrize(
    "sections, takeoffs",
    [
        ({}, ("leg_length", "mpcc")),  # the paper's structures: one library for both
        (
            {"transcription": {"integrator": "rk4", "substeps": 2}, "vp": {"mode": "free"}},
            ("apex",),
        ),  # torque controls and interior substep states through the library
    ],
)
def test_the_compiled_intervals_give_the_graphs_values_and_derivatives(
    cache, monkeypatch, sections, takeoffs
):
    """The NLP with its shooting intervals evaluated by the compiled library: the CasADi
    graph's constraints, objective, constraint Jacobian, gradient and Lagrangian Hessian."""
    import numpy as np

    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    pr = problem(4.5, 0.4, "body", **sections)
    libraries = set()
    for takeoff in takeoffs:
        key, nlp, _, x0, p = sv._posed(pr, takeoff, sv.default_iterate(pr))
        library = codegen.library(key)
        libraries.add(library)
        rng = np.random.default_rng(1)
        x = x0 * (1 + 0.01 * rng.standard_normal(x0.shape))  # off the guess's symmetries
        lam = rng.standard_normal(nlp.problem["g"].numel())
        graph = _nlp_derivatives(key, None, x, p, lam)
        compiled = _nlp_derivatives(key, library, x, p, lam)
        for a, b in zip(graph, compiled):
            assert a.shape == b.shape and np.abs(a).max() > 0
            assert np.allclose(b, a, rtol=1e-9, atol=1e-9 * np.abs(a).max())
    assert None not in libraries and len(libraries) == 1


def test_a_sweep_compiles_its_missing_libraries_together_once(cache, monkeypatch):
    """``prepare_sweep``: one job compiles every library the paper sweep needs (one per VP
    frame: all take-off strategies share it), and a sweep whose libraries are all cached starts
    nothing (checked without CasADi: the cache lists the sweep's libraries)."""
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    monkeypatch.setenv("CC", "true")
    sweep = ROOT / "problems" / "paper_sweep.yaml"
    started = []
    child = SimpleNamespace(wait=lambda: started.append("waited"))
    monkeypatch.setattr(codegen.subprocess, "Popen", lambda a, **kw: started.append(a) or child)
    codegen.prepare_sweep(sweep)
    assert started[1] == "waited"  # mode always
    *_, flag, path, index = started[0]
    assert (flag, path) == ("--prepare", str(sweep)) and index.endswith(".libs")
    compiled = []

    def compile_structures(keys):
        compiled.append(keys)
        assert (cache / "compile.lock").exists()  # the job holds the lock
        for key in keys:
            (cache / f"{codegen.library_name(key)}.so").write_bytes(b"")
        (cache / "compile.lock").unlink()

    monkeypatch.setattr(codegen, "compile_structures", compile_structures)
    codegen._prepare(path, Path(index))
    assert len(compiled) == 1 and {k.structure.frame for k in compiled[0]} == {"body", "world"}
    assert sorted(Path(index).read_text().split()) == sorted(
        codegen.library_name(k) for k in compiled[0]
    )
    codegen.prepare_sweep(sweep)
    assert len(started) == 2  # all there: nothing started
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "never")
    Path(index).unlink()
    codegen.prepare_sweep(sweep)
    assert len(started) == 2


def test_the_whole_nlp_library_is_asked_for_once_per_structure_and_process(cache, monkeypatch):
    """While only the interval library exists, each solve looks whether the whole-NLP library
    has appeared, but asks for its compile once (a compile under way or queued is not asked for
    again at every solve); a whole-NLP library whose interval library is gone (it calls it) does
    not serve."""
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "auto")
    asked = []
    monkeypatch.setattr(codegen, "_start_whole", asked.append)
    monkeypatch.setattr(codegen, "_whole_asked", set())
    key = _key()
    interval, whole = codegen.library_file(key), codegen.whole_file(key)
    interval.write_bytes(b"")
    assert [codegen.library(key) for _ in range(3)] == [str(interval)] * 3 and asked == [key]
    whole.write_bytes(b"")
    assert codegen.library(key) == str(whole)
    interval.unlink()
    monkeypatch.setenv("CC", "no-such-compiler-here")  # and no compile of the missing one
    assert codegen.library(key) is None


def test_the_whole_nlp_library_is_started_after_the_interval_one_and_preferred(
    fake_spawn, cache, monkeypatch, capsys
):
    """auto: the interval library is compiled first; while only it exists it serves and the
    structure's whole-NLP library is started (once: its lock is held); once that exists it
    serves and nothing more is started."""
    monkeypatch.setattr(codegen, "_start_whole", START_WHOLE)
    key = _key()
    interval, whole = codegen.library_file(key), codegen.whole_file(key)
    assert codegen.library(key) is None and fake_spawn == [interval.stem]
    interval.write_bytes(b"")  # the interval compile ends
    codegen._lock(interval.stem).unlink()
    capsys.readouterr()
    assert codegen.library(key) == str(interval) == codegen.library(key)
    assert fake_spawn == [interval.stem, whole.stem]
    assert capsys.readouterr().err == (
        f"tslip-opt: compiling the whole NLP for {codegen.describe(key)} in the background "
        f"(about 10 s); this run uses its interval library\n"
    )
    whole.write_bytes(b"")
    assert codegen.library(key) == str(whole) and len(fake_spawn) == 2
    assert (
        codegen.kind(codegen.library(key)) == "whole-NLP" and codegen.kind(interval) == "interval"
    )


def test_mode_always_waits_for_the_interval_library_only(cache, monkeypatch):
    """always: the interval compile is waited for, the whole-NLP one is started detached."""
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    monkeypatch.setenv("CC", "true")
    monkeypatch.setattr(codegen, "_start_whole", START_WHOLE)
    spawned = []

    def spawn(key, name, wait):
        spawned.append((codegen.kind(name), wait))
        if wait:
            (cache / f"{name}.so").write_bytes(b"")

    monkeypatch.setattr(codegen, "_spawn", spawn)
    key = _key()
    assert codegen.library(key) == str(codegen.library_file(key))
    assert spawned == [("interval", True), ("whole-NLP", False)]


#: a structure whose whole NLP compiles in seconds (a paper structure's takes minutes)
SMALL = {"integrator": "euler", "substeps": 1, "nodes": {"compression": 2, "decompression": 2}}


def _loaded(library: str) -> bool:
    """Has this process loaded the shared library ``library``?"""
    return library in Path("/proc/self/maps").read_text()


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux's /proc")
def test_the_solver_moves_from_the_interval_library_to_the_whole_nlp_one(cache, monkeypatch):
    """always (real compiles of a small structure): the first solve runs on the interval
    library while the whole-NLP library compiles in the background; a later solve in the same
    process loads the whole-NLP library; both give the graph's iterations and solution."""
    monkeypatch.setattr(codegen, "_start_whole", START_WHOLE)
    pr = problem(4.5, 0.4, "body", transcription=SMALL)
    key = structure_key(pr, "leg_length")

    def solve():
        return sv.solve_nlp(pr, "leg_length", sv.default_iterate(pr))

    graph = solve()
    monkeypatch.setenv("TSLIP_OPT_COMPILE", "always")
    interval, whole = str(codegen.library_file(key)), codegen.whole_file(key)
    on_interval = solve()
    assert _loaded(interval) and not whole.exists()  # not waited for
    lock = codegen._lock(whole.stem)
    deadline = time.time() + 240
    while lock.exists() and time.time() < deadline:
        time.sleep(0.2)
    assert whole.exists() and not _loaded(str(whole))
    on_whole = solve()
    assert _loaded(str(whole))
    for result in (on_interval, on_whole):
        assert result.compiled and result.iterations == graph.iterations > 5
        assert abs(result.objective - graph.objective) < 1e-10
        assert abs(result.iterate.X - graph.iterate.X).max() < 1e-9
    assert on_whole.iterate.X.tolist() == on_interval.iterate.X.tolist()  # the same functions
    _loads_elsewhere(whole, Path(interval), cache.parent / f"{cache.name}-moved")


def _loads_elsewhere(whole: Path, interval: Path, moved: Path) -> None:
    """A whole-NLP library copied with its interval library to another directory loads there
    (it finds the interval library beside itself), in a new process."""
    moved.mkdir()
    for library in (whole, interval):
        (moved / library.name).write_bytes(library.read_bytes())
    interval.rename(interval.with_suffix(".away"))
    code = f"import casadi; print(casadi.external('nlp_f', '{moved / whole.name}').n_in())"
    try:
        run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    finally:
        interval.with_suffix(".away").rename(interval)
    assert run.returncode == 0 and run.stdout.strip() == "2", run.stderr[-500:]


def test_a_whole_nlp_request_without_its_interval_library_waits_for_it(cache):
    """A queued request whose interval library is gone (e.g. pruned) is neither compiled nor
    marked failed: it waits, out of the queue, until the interval library is back."""
    key = _key()
    name = codegen.digest(key)
    codegen._write_record(cache / f"{name}.key", key)
    codegen.compile_structure(key)
    assert not (cache / f"{name}.failed").exists() and not codegen.whole_file(key).exists()
    assert not list(cache.glob("*.c")) and codegen._pending(cache) == []
    codegen.library_file(key).write_bytes(b"")  # its interval library back (a stand-in)
    assert [n for n, _ in codegen._pending(cache)] == [name]


def test_a_failed_generation_fails_only_its_own_structure(cache, monkeypatch):
    """In a batch, the structure whose C generation raises is marked failed (with why); the
    others are compiled and linked."""
    monkeypatch.setenv("TSLIP_OPT_CFLAGS", "-O0")
    bad, good = _key(), _key(model={"damper": "linear"})
    for key in (bad, good):
        codegen.library_file(key).write_bytes(b"")

    def generate(key, source):
        if key == bad:
            raise RuntimeError("no code for this one")
        source.write_text("int tslip_stand_in(void) { return 1; }\n")

    monkeypatch.setattr(codegen, "_generate_whole", generate)
    monkeypatch.setattr(codegen, "_link_interval", lambda key: [])
    codegen.compile_wholes([bad, good])
    failed = cache / f"{codegen.digest(bad)}.failed"
    assert failed.read_text() == "RuntimeError: no code for this one"
    assert codegen.whole_file(good).exists()
    assert not (cache / f"{codegen.digest(good)}.failed").exists()


def test_whole_nlp_libraries_asked_for_meanwhile_are_compiled_after_the_one_under_way(
    fake_spawn, cache, monkeypatch
):
    """A structure that finds the whole-NLP compile under way queues its own (a record without
    a library); that compile's process then compiles the queue in request order, as many at a
    time as there are cores."""
    monkeypatch.setattr(codegen, "_start_whole", START_WHOLE)
    first, second, third = (
        _key(),
        _key(model={"damper": "linear"}),
        _key(transcription={"integrator": "rk4"}),
    )
    for key in (first, second, third):
        codegen.library_file(key).write_bytes(b"")  # their interval libraries exist
        codegen.library(key)
        time.sleep(0.01)  # distinct request times
    names = [codegen.digest(k) for k in (first, second, third)]
    assert fake_spawn == names[:1] and codegen._lock(names[0]).read_text() == names[0]
    assert [name for name, _ in codegen._pending(cache)] == names  # under way, then queued
    codegen._write_record(cache / f"{names[0]}.key", first)  # the job file (``_spawn``)
    batches = []

    def compile_wholes(keys):
        batches.append([codegen.digest(key) for key in keys])
        for key in keys:
            codegen.whole_file(key).write_bytes(b"")
        codegen._lock(names[0]).unlink()

    monkeypatch.setattr(codegen, "compile_wholes", compile_wholes)
    monkeypatch.setattr(codegen.os, "cpu_count", lambda: 1)
    codegen._compile_job(cache / f"{names[0]}.key")
    assert batches == [[name] for name in names] and not codegen._pending(cache)
    assert not codegen._lock(names[0]).exists()
    for name in names[1:]:  # asked for again: on two cores, two at a time
        (cache / f"{name}.so").unlink()
    monkeypatch.setattr(codegen.os, "cpu_count", lambda: 2)
    codegen._compile_whole_tier([])
    assert batches[3:] == [names[1:]]


def test_a_background_interval_compile_goes_on_to_the_whole_nlp_library(cache, monkeypatch):
    """auto: the detached interval compile (``--then-whole``) compiles the structure's whole-NLP
    library after its interval one; a compile that is waited for (always, cache build) does
    not."""
    started = []
    monkeypatch.setattr(codegen.subprocess, "Popen", lambda args, **kw: started.append(args))
    key = _key()
    interval, whole = codegen.library_name(key), codegen.digest(key)
    codegen._spawn(key, interval, wait=False)
    codegen._spawn(key, whole, wait=False)
    assert "--then-whole" in started[0] and "--then-whole" not in started[1]
    (cache / f"{whole}.key").unlink()  # only the interval job was asked for
    compiled = []

    def compile_library(name):
        compiled.append(codegen.kind(name))
        (cache / f"{name}.so").write_bytes(b"")
        codegen._lock(name).unlink(missing_ok=True)

    monkeypatch.setattr(codegen, "compile_structures", lambda keys: compile_library(interval))
    monkeypatch.setattr(
        codegen, "compile_wholes", lambda keys: [compile_library(codegen.digest(k)) for k in keys]
    )
    codegen._compile_job(cache / f"{interval}.key")
    assert compiled == ["interval"]  # waited for: the interval tier only
    (cache / f"{interval}.so").unlink()
    codegen._compile_job(cache / f"{interval}.key", then_whole=True)
    assert compiled == ["interval", "interval", "whole-NLP"] and codegen.whole_file(key).exists()


@pytest.mark.parametrize("detached", [True, False])
def test_a_detached_whole_nlp_compile_yields_the_cores_and_a_waited_one_does_not(detached):
    """The background whole-NLP tier runs at BACKGROUND_NICENESS (a run started meanwhile keeps
    the cores); ``cache build`` and mode ``always`` wait for their compile: normal priority."""
    script = (
        "import os; from tslip_opt import codegen; before = os.getpriority(os.PRIO_PROCESS, 0);"
        " codegen._yield_cores(); print(before, os.getpriority(os.PRIO_PROCESS, 0))"
    )
    run = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        check=True,
        start_new_session=detached,
    )
    before, after = map(int, run.stdout.split())
    assert after == (max(before, codegen.BACKGROUND_NICENESS) if detached else before)
