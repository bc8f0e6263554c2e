"""Benchmark: tslip-opt's multiple-shooting NLP against the classic TSLIP approach (a fixed point
of the simulator's return map found by scipy least_squares), on the paper's grid, in ONE process.

    python benchmarks/run.py            # the paper grid: 4 speeds x 7 VP radii (takes minutes)
    python benchmarks/run.py --quick    # 2 speeds x 2 radii, a smoke test (no time assertions)
    python benchmarks/run.py --atlas [ATLAS OPTIONS]  # the design atlas: benchmarks/atlas.py

Writes benchmarks/results/latest.json and latest.md. Every gait of both methods is certified
by the same re-simulation (tslip_opt.verify tolerances).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tslip_opt import (
    __version__,
    api,
)
from tslip_opt import solution as solution_io
from tslip_opt import solver as sv
from tslip_opt.api import solve
from tslip_opt.iterate import Iterate
from tslip_opt.model import PARAM_INDEX, parameter_vector, touchdown_position
from tslip_opt.posed import structure_key
from tslip_opt.results import iterate_from_file, read_solution_json
from tslip_opt.simulate import VPTorque, simulate_step
from tslip_opt.solution import Solution
from tslip_opt.sweep_run import run_chain
from tslip_opt.sweep_spec import continuation_order, load_sweep
from tslip_opt.transcription import build_nlp, state_scale
from tslip_opt.verify import PERIODICITY_TOL, certify

QUICK_SPEEDS, QUICK_RADII = (4.0, 10.0), (-0.4, 0.4)


def machine() -> dict:
    import casadi
    import scipy

    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "casadi": casadi.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "tslip_opt": __version__,
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }


def reference_workload_ms(repeats: int = 5) -> float:
    """Milliseconds of a fixed CPU workload (scalar float arithmetic and small numpy arrays, the
    kind of work a sweep does), the fastest of ``repeats``: how fast this shared machine runs at
    the moment, so that runs made at different times can be compared."""

    def work():
        s = 0.0
        for i in range(200_000):
            s += math.sin(i * 1e-3) * 1.0001
        a = np.linspace(0.0, 1.0, 400)
        for _ in range(2000):
            a = np.cos(a) * 0.5 + a * 0.5
        return s + float(a.sum())

    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        work()
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times)


def grid_cases(quick: bool):
    sweep = load_sweep(ROOT / "problems" / "paper_sweep.yaml")
    cases = [
        c
        for c in sweep.cases
        if not quick
        or (c.problem.gait.speed in QUICK_SPEEDS and c.problem.vp.radius in QUICK_RADII)
    ]
    return sweep, cases


def sweep_file(cases, directory: Path, stability: bool) -> Path:
    """The paper sweep restricted to these cases (the same speed x radius grid, so that the CLI
    continues over the same grid neighbours as the in-process runs)."""
    data = yaml.safe_load((ROOT / "problems" / "paper_sweep.yaml").read_text())
    data["base"]["analysis"] = {"stability": stability}
    speeds = sorted({c.problem.gait.speed for c in cases})
    radii = sorted({c.problem.vp.radius for c in cases})
    if len(speeds) * len(radii) != len(cases):
        raise ValueError("the benchmark cases are not a full speed x radius grid")
    data["grid"] = {"product": {"gait.speed": speeds, "vp.radius": radii}}
    data.pop("output", None)
    path = directory / "bench_sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def build_times(problem) -> dict:
    """Cold and cached NLP + solver build of one structure (CasADi graph)."""
    key = structure_key(problem, "leg_length")
    opts = tuple(sorted(sv._ipopt_options(problem).items()))
    build_nlp.cache_clear()
    sv._solver.cache_clear()
    t0 = time.perf_counter()
    sv._solver(key, opts)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    sv._solver(key, opts)
    return {"cold_s": cold, "cached_s": time.perf_counter() - t0}


def compile_structures(cases) -> dict:
    """Compile (into the user's cache, ``codegen``) every structure the sweep uses; the time of
    those compiled now (a library already in the cache costs nothing)."""
    from tslip_opt import codegen

    guards = ("leg_length", "grf", "apex", "mpcc")
    keys = {structure_key(c.problem, t) for c in cases for t in guards}
    times = {}
    for key in sorted(keys, key=repr):
        cached = codegen.whole_file(key).exists() or codegen.library_file(key).exists()
        t0 = time.perf_counter()
        if codegen.library(key) is not None and not cached:  # "always" mode: compiles now
            times[codegen.digest(key)] = time.perf_counter() - t0
    ready = sum(codegen.library(k) is not None for k in keys)
    return {"structures": len(keys), "compiled_now_s": times, "ready": ready}


def with_stability(cases, on: bool) -> list:
    return [
        replace(
            c,
            problem=c.problem.model_copy(
                update={"analysis": c.problem.analysis.model_copy(update={"stability": on})}
            ),
        )
        for c in cases
    ]


# the stages of a sweep, timed where the sweep calls them: (module, function name)
STAGES = {
    "ipopt": (sv, "solve_nlp"),
    "newton": (sv, "solve_newton"),
    "certify": (api, "certify"),
    "analysis": (api, "analyze"),
    "trajectory": (api, "sample_trajectory"),
    "stability": (api, "gait_stability"),
    "files": (solution_io, "write_solution"),
}
POST_SOLVE = ("analysis", "trajectory", "stability", "files")  # after the gait is certified


@contextmanager
def stage_clock():
    """Seconds spent in each of ``STAGES`` while the block runs (the functions are wrapped with
    timers for its duration)."""
    totals, originals = (
        Counter(),
        {name: getattr(module, attr) for name, (module, attr) in STAGES.items()},
    )

    def timed(name, fn):
        def wrapper(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                totals[name] += time.perf_counter() - t0

        return wrapper

    for name, (module, attr) in STAGES.items():
        setattr(module, attr, timed(name, originals[name]))
    try:
        yield totals
    finally:
        for name, (module, attr) in STAGES.items():
            setattr(module, attr, originals[name])


def tslip_opt_sweep(cases, directory: Path) -> dict:
    """The cases solved in-process with continuation, as ``tslip-opt sweep`` does (files and
    analysis included; stability as the cases say), with the time of each stage."""
    if directory.exists():
        shutil.rmtree(directory)
    t0 = time.perf_counter()
    stamps = []

    class Clock:
        def put(self, result):
            stamps.append(time.perf_counter() - t0)

    order = continuation_order(cases)
    with stage_clock() as stages:
        results = run_chain(order, list(cases), str(directory), Clock())
    total = time.perf_counter() - t0
    solve_times, warm, iterations, certified, by_newton = [], [], [], 0, 0
    for case, result in zip(order, results):
        path = directory / "cases" / case.case_id / "solution.json"
        data = read_solution_json(path)
        solve_times.append(data["solver"]["solve_time_s"])
        iterations.append(data["solver"]["iterations"])
        certified += data["status"] == "success"
        by_newton += data["status"] == "success" and data["solver"].get("method") == "newton"
        if data["status"] == "success" and str(result["start"]).startswith("neighbour"):
            warm.append(data["solver"]["solve_time_s"])
    stages = {name: stages[name] for name in STAGES}
    # everything but the post-processing of certified gaits: (cached) build, solve, certify and
    # the sweep's own bookkeeping (neighbour starts, results)
    core = total - sum(stages[name] for name in POST_SOLVE)
    return {
        "total_s": total,
        "core_s": core,
        "stages_s": stages,
        "certified": certified,
        "cases": len(cases),
        "certified_by_newton": by_newton,
        "solve_s_median": statistics.median(solve_times),
        "solve_s_max": max(solve_times),
        "warm_solve_s_median": statistics.median(warm) if warm else float("nan"),
        "iterations_median": statistics.median(iterations),
        "iterations_max": max(iterations),
        "cumulative_s": stamps,
        "results": [r["status"] for r in results],
    }


def repeated_sweep(cases, directory: Path, repeats: int) -> dict:
    """``tslip_opt_sweep`` several times; the run with the median total (all runs' totals kept)."""
    runs = [tslip_opt_sweep(cases, directory) for _ in range(repeats)]
    runs.sort(key=lambda r: r["total_s"])
    return {
        **runs[len(runs) // 2],
        "totals_s": [r["total_s"] for r in runs],
        "cores_s": [r["core_s"] for r in runs],
    }


def stability_pairs(off, on, directory: Path, pairs: int) -> dict:
    """The sweep with the stability analysis off, then on, back to back ``pairs`` times (both of
    a pair see the shared machine of the same moment), after the first run with it on has built
    the CasADi maps of its structures: each run's total, its stability stage, and the median of
    the pairs' ratios on / off."""
    runs = [
        (tslip_opt_sweep(off, directory / "off"), tslip_opt_sweep(on, directory / "on"))
        for _ in range(pairs)
    ]
    ratios = [b["total_s"] / a["total_s"] for a, b in runs]
    return {
        "off_s": [a["total_s"] for a, _ in runs],
        "on_s": [b["total_s"] for _, b in runs],
        "stability_stage_s": [b["stages_s"]["stability"] for _, b in runs],
        "certified": [b["certified"] for _, b in runs],
        "ratios": ratios,
        "ratio_median": statistics.median(ratios),
    }


def certification_times(cases, directory: Path, repeats: int = 5) -> list[float]:
    """Time of the certificate alone for each certified gait (warm solve from its own file):
    the median of ``repeats`` certificates of each, so that one slow moment of a shared
    machine does not count as the certificate's cost."""
    times = []
    for case in cases:
        path = directory / "cases" / case.case_id / "solution.json"
        if read_solution_json(path)["status"] != "success":
            continue
        start = iterate_from_file(path)
        sol = Solution(case.problem, sv.solve_nlp(case.problem, start.takeoff, start))
        runs = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            certify(sol)
            runs.append(time.perf_counter() - t0)
        times.append(statistics.median(runs))
    return times


def cli_sweep(path: Path, out: Path, jobs: int, repeats: int) -> dict:
    """Wall time of fresh ``tslip-opt sweep`` processes into an empty directory: the median of
    ``repeats`` runs, and every run's time."""
    times = []
    for _ in range(repeats):
        if out.exists():
            shutil.rmtree(out)
        t0 = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "tslip_opt",
                "sweep",
                str(path),
                "-o",
                str(out),
                "--jobs",
                str(jobs),
                "--quiet",
            ],
            check=False,
            capture_output=True,
        )
        times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "runs_s": times}


# --- the classic approach: fixed point of the return map ----------------------------------------


def baseline_case(problem, start: Iterate, u_start=None) -> dict:
    """Fixed point of the simulator's return map over (TD pitch, vx, vy, pitch rate, damping,
    touch-down angle) with residuals periodicity, average speed and duty factor, by
    least_squares from the same initial guess as tslip-opt (or ``u_start``, the previous
    certified case: the same continuation tslip-opt's sweep uses); certified like tslip-opt's
    gaits."""
    P0 = parameter_vector(problem)
    world = problem.vp.frame == "world" or problem.vp.radius == 0
    law = VPTorque(problem.vp.frame, problem.model.damper)
    l0, g, v = P0[PARAM_INDEX["leg_rest_length"]], P0[PARAM_INDEX["gravity"]], problem.gait.speed
    scale = state_scale(l0, g, v)
    duty = problem.gait.duty_factor.target
    pitch0 = P0[PARAM_INDEX["pitch_nominal"]]
    X0 = start.X[0]

    def unpack(u):
        P = P0.copy()
        P[PARAM_INDEX["damping"]] = u[4] * 1000
        P[PARAM_INDEX["touchdown_alpha"]] = u[5]
        pitch = pitch0 if world else u[0]
        td = np.r_[np.asarray(touchdown_position(pitch, P)).ravel(), pitch, u[1:4]]
        return td, P

    def residual(u):
        td, P = unpack(u)
        step = simulate_step(td, P, law)
        if not step.ok:
            return np.full(6 if not world else 5, 10.0)
        err = ((step.next_td_state - td) / scale)[2:]
        rows = list(err[1:4]) if world else list(err)
        rows += [
            step.step_length / step.t_touchdown / v - 1,
            step.t_takeoff / step.t_touchdown - duty,
        ]
        return np.array(rows)

    u0 = np.r_[X0[2], X0[3:6], start.D[0] / 1000, start.D[1]] if u_start is None else u_start
    t0 = time.perf_counter()
    res = least_squares(
        residual, u0, method="trf", xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400
    )
    elapsed = time.perf_counter() - t0
    td, P = unpack(res.x)
    step = simulate_step(td, P, law)
    ok = (
        step.ok
        and np.max(np.abs((step.next_td_state - td) / scale)) <= PERIODICITY_TOL
        and abs(step.t_takeoff / step.t_touchdown - duty) <= 1e-6
        and abs(step.step_length / step.t_touchdown / v - 1) <= 1e-6
    )
    return {"time_s": elapsed, "certified": bool(ok), "nfev": int(res.nfev), "u": res.x.tolist()}


@contextmanager
def scipy_stance():
    """The classic approach's simulator integrates its stance with scipy's ``solve_ivp`` (as the
    field's codes do), not with tslip-opt's traced DOP853 step (``stepper``), so that the ratio
    compares the two approaches and stays comparable with runs before the traced step."""
    from tslip_opt import simulate

    traced = simulate.stance_phase
    simulate.stance_phase = lambda t0, X0, t_max, P, law, events: simulate._solve_ivp_phase(
        t0, X0, t_max, simulate._params(P), law, events
    )
    try:
        yield
    finally:
        simulate.stance_phase = traced


def baseline_sweep(cases) -> list[dict]:
    """The baseline over the cases in tslip-opt's continuation order: each case starts from the
    last certified one (a grid neighbour or close to one), else from the built-in guess; its
    simulator on scipy's ``solve_ivp`` (``scipy_stance``)."""
    out, previous = [], None
    for case in continuation_order(cases):
        r = baseline_case(
            case.problem,
            sv.default_iterate(case.problem),
            None if previous is None else np.asarray(previous),
        )
        if (
            not r["certified"] and previous is not None
        ):  # retry from the built-in guess, as tslip-opt does
            retry = baseline_case(case.problem, sv.default_iterate(case.problem))
            retry["time_s"] += r["time_s"]
            r = retry
        previous = r["u"] if r["certified"] else previous
        out.append({"case_id": case.case_id, **r})
    return out


SCALING = [("rk4", n, k) for n in (10, 20, 40) for k in (1, 2, 3)] + [
    ("rk8", n, 1) for n in (3, 4, 6, 8, 12)
]


def scaling(problem) -> list[dict]:
    """Solve time, iterations and certificate residual vs integrator steps per stance phase."""
    rows = []
    for integrator, nodes, substeps in SCALING:
        tr = problem.transcription
        pr = problem.model_copy(
            update={
                "transcription": tr.model_copy(
                    update={
                        "nodes": tr.nodes.model_copy(
                            update={"compression": nodes, "decompression": nodes}
                        ),
                        "substeps": substeps,
                        "integrator": integrator,
                    }
                )
            }
        )
        t0 = time.perf_counter()
        sol = solve(pr)
        rows.append(
            {
                "integrator": integrator,
                "nodes": nodes,
                "substeps": substeps,
                "steps_per_phase": nodes * substeps,
                "wall_s": time.perf_counter() - t0,
                "solve_s": sol.raw.solve_time_s,
                "iterations": sol.raw.iterations,
                "status": sol.status,
                "certificate_residual": sol.verification.get("periodicity_residual"),
            }
        )
    return rows


def _ms(seconds) -> str:
    return f"{1e3 * seconds:.1f} ms" if seconds == seconds else "-"


def markdown(report: dict) -> str:
    t, b, m, ref = (
        report["tslip_opt"],
        report["baseline"],
        report["machine"],
        report["reference_workload_ms"],
    )
    graph, compiled = t["graph"], t.get("compiled")
    modes = [("CasADi graph", graph)] + ([("compiled", compiled)] if compiled else [])
    head = " | ".join(name for name, _ in modes)
    lines = [
        f"# Benchmark ({'quick' if report['quick'] else 'paper grid'}, {graph['cases']} cases)",
        "",
        f"Machine: {m['processor']}, {m['cpus']} cores, {m['platform']}, Python {m['python']}, "
        f"CasADi {m['casadi']}; {m['date']}. Sweeps are in-process, continuation order, "
        f"median of {report['repeats']} runs; 'whole sweep' = build (cached) + solve + certify + "
        "analysis + trajectory + files, stability off. Machine speed: a fixed reference workload "
        f"took {ref['start']:.1f} ms at the start of the run and {ref['end']:.1f} ms at its end "
        "(compare runs by it: this shared machine's speed varies by tens of per cent).",
        "",
        f"| quantity | tslip-opt: {head} | classic (least_squares on the return map) |",
        "|---|" + "---|" * len(modes) + "---|",
    ]

    def row(label, fn, base="-"):
        lines.append(f"| {label} | " + " | ".join(fn(r) for _, r in modes) + f" | {base} |")

    row(
        "certified gaits",
        lambda r: f"{r['certified']} / {r['cases']}",
        f"{b['certified']} / {b['cases']}",
    )
    row("warm (neighbour) solve, median", lambda r: _ms(r["warm_solve_s_median"]))
    row(
        "solve per case (last strategy), median / max",
        lambda r: f"{_ms(r['solve_s_median'])} / {r['solve_s_max']:.2f} s",
        f"{b['time_s_median']:.3f} s / {b['time_s_max']:.2f} s",
    )
    row(
        "iterations of the final solve (Newton steps or IPOPT iterations), median / max",
        lambda r: f"{r['iterations_median']} / {r['iterations_max']}",
        f"{b['nfev_median']} simulations (median)",
    )
    row(
        "whole sweep (runs)",
        lambda r: f"{r['total_s']:.2f} s ({', '.join(f'{x:.2f}' for x in r['totals_s'])})",
        f"{b['total_s']:.2f} s",
    )
    row(
        "of which (cached) build + solve + certify (runs)",
        lambda r: f"{r['core_s']:.2f} s ({', '.join(f'{x:.2f}' for x in r['cores_s'])})",
        f"{b['total_s']:.2f} s",
    )
    per_b = report["per_certified_s"]["baseline"]
    row(
        "time per certified gait: whole sweep / build + solve + certify",
        lambda r: (
            f"{r['total_s'] / max(r['certified'], 1):.3f} s / "
            f"{r['core_s'] / max(r['certified'], 1):.3f} s"
        ),
        f"{per_b:.3f} s",
    )
    row(
        "ratio per certified gait (classic on scipy's solve_ivp / tslip-opt build + solve + "
        "certify)",
        lambda r: f"{per_b * max(r['certified'], 1) / r['core_s']:.1f}x",
    )
    row(
        "ratio per certified gait, tslip-opt's whole sweep (its analysis and files included)",
        lambda r: f"{per_b * max(r['certified'], 1) / r['total_s']:.1f}x",
    )
    best = compiled or graph
    stages = ", ".join(
        f"{name} {seconds:.2f} s" for name, seconds in best["stages_s"].items() if seconds
    )
    lines += [
        "",
        f"- where the {'compiled' if compiled else 'graph'} sweep's {best['total_s']:.2f} s go: "
        f"{stages}, "
        f"the rest (neighbour starts, results, bookkeeping) "
        f"{best['total_s'] - sum(best['stages_s'].values()):.2f} s",
        f"- certified gaits solved by Newton's method (square NLP from a neighbour): "
        f"{best['certified_by_newton']} of {best['certified']}, the others by IPOPT",
        f"- NLP + IPOPT solver build (CasADi graph), cold / cached: {t['build']['cold_s']:.3f} s / "
        f"{t['build']['cached_s'] * 1e3:.3f} ms; first sweep with cold builds: "
        f"{t['cold']['total_s']:.2f} s",
        f"- certificate per gait (median of 5 of each gait), median / max over the gaits: "
        f"{_ms(t['certify_s_median'])} / {_ms(t['certify_s_max'])}",
        f"- sweep with the stability analysis on (Floquet multipliers of every certified gait), "
        f"first run (a single run after the stability-off ones; it builds the CasADi apex map of "
        f"each structure): {t['with_stability']['total_s']:.2f} s, of which stability "
        f"{t['with_stability']['stages_s']['stability']:.2f} s",
    ]
    if t.get("stability_pairs"):
        p = t["stability_pairs"]
        lines.append(
            f"- then stability off / on back to back, {len(p['ratios'])} pairs: on / off "
            f"{p['ratio_median']:.2f}x (median of the pairs; pairs "
            + ", ".join(f"{a:.2f} / {b:.2f} s" for a, b in zip(p["on_s"], p["off_s"]))
            + "; stability stage "
            + ", ".join(f"{x:.2f}" for x in p["stability_stage_s"])
            + " s)"
        )
    if t.get("cli_jobs1"):
        runs = "; ".join(
            ", ".join(f"{x:.2f}" for x in t[k]["runs_s"]) for k in ("cli_jobs1", "cli_jobs2")
        )
        lines.append(
            "- fresh `tslip-opt sweep` process (import, build, solve, certify, analysis, files, "
            "summary), "
            f"--jobs 1 / 2, median of {len(t['cli_jobs1']['runs_s'])}: "
            f"{t['cli_jobs1']['median_s']:.2f} s / "
            f"{t['cli_jobs2']['median_s']:.2f} s (runs: {runs} s)"
        )
    if t.get("compile"):
        c = t["compile"]
        now = c["compiled_now_s"]
        lines.append(
            f"- compiled libraries: {c['ready']} of {c['structures']} structures ready"
            + (
                f"; compiled during this run: {len(now)}, "
                f"{min(now.values()):.0f}-{max(now.values()):.0f} s each"
                if now
                else " (all from the cache)"
            )
        )
    lines += [
        "",
        "Scaling with integrator steps per stance phase (4 m/s, VPA +0.4 m, cold start from the "
        "built-in guess, CasADi graph):",
        "",
        "| integrator | nodes | substeps | steps/phase | wall (s) | IPOPT (s) | iterations "
        "| residual | status |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in report["scaling"]:
        res = r["certificate_residual"]
        lines.append(
            f"| {r['integrator']} | {r['nodes']} | {r['substeps']} | {r['steps_per_phase']} | "
            f"{r['wall_s']:.2f} | {r['solve_s']:.3f} | {r['iterations']} | "
            f"{res if res is None else f'{res:.1e}'} | {r['status']} |"
        )
    cum = best["cumulative_s"]
    lines += [
        "",
        "Sweep time vs number of cases (in-process, continuation order, "
        f"{'compiled' if compiled else 'graph'}): "
        + ", ".join(
            f"{k} cases {cum[k - 1]:.2f} s" for k in sorted({1, len(cum) // 2 or 1, len(cum)})
        ),
    ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["--atlas"]:  # a mode of its own (fresh sweep processes, minutes)
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import atlas

        return atlas.main(argv[1:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 speeds x 2 radii, for a smoke test")
    ap.add_argument("--no-cli", action="store_true", help="skip the fresh-process CLI runs")
    ap.add_argument("--no-scaling", action="store_true", help="skip the node-count scaling study")
    ap.add_argument(
        "--no-compile", action="store_true", help="CasADi graph only (no C compiler runs)"
    )
    ap.add_argument(
        "--repeats", type=int, default=3, help="runs of each in-process sweep (median kept)"
    )
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "latest.json"))
    args = ap.parse_args(argv)
    _, cases = grid_cases(args.quick)
    core, full = with_stability(cases, False), with_stability(cases, True)
    work = Path(tempfile.mkdtemp(prefix="tslip-bench-"))
    report = {
        "quick": args.quick,
        "machine": machine(),
        "repeats": args.repeats,
        "reference_workload_ms": {"start": reference_workload_ms()},
    }
    saved = os.environ.get("TSLIP_OPT_COMPILE")
    try:
        os.environ["TSLIP_OPT_COMPILE"] = "never"
        t = {"build": build_times(cases[0].problem)}
        t["cold"] = tslip_opt_sweep(core, work / "cold")  # builds every structure on the way
        t["graph"] = repeated_sweep(core, work / "graph", args.repeats)
        best = "graph"
        if not args.no_compile:
            os.environ["TSLIP_OPT_COMPILE"] = "always"
            t["compile"] = compile_structures(cases)
            if t["compile"]["ready"]:
                t["compiled"] = repeated_sweep(core, work / "compiled", args.repeats)
                best = "compiled"
        t["with_stability"] = tslip_opt_sweep(full, work / "full")
        t["stability_pairs"] = stability_pairs(core, full, work / "pairs", args.repeats)
        cert = certification_times(cases, work / best)
        t["certify_s_median"] = statistics.median(cert) if cert else float("nan")
        t["certify_s_max"] = max(cert) if cert else float("nan")
        os.environ["TSLIP_OPT_COMPILE"] = "auto" if best == "compiled" else "never"
        if not args.no_cli:
            path = sweep_file(cases, work, stability=False)
            t["cli_jobs1"] = cli_sweep(path, work / "cli1", 1, args.repeats)
            t["cli_jobs2"] = cli_sweep(path, work / "cli2", 2, args.repeats)
        os.environ["TSLIP_OPT_COMPILE"] = "never"
        with scipy_stance():
            base = baseline_sweep(cases)
        b = {
            "cases": len(base),
            "certified": sum(r["certified"] for r in base),
            "total_s": sum(r["time_s"] for r in base),
            "time_s_median": statistics.median(r["time_s"] for r in base),
            "time_s_max": max(r["time_s"] for r in base),
            "nfev_median": statistics.median(r["nfev"] for r in base),
            "per_case": base,
        }
        report.update(tslip_opt=t, baseline=b)
        per_t = t[best]["core_s"] / max(t[best]["certified"], 1)
        per_b = b["total_s"] / b["certified"] if b["certified"] else float("inf")
        report["per_certified_s"] = {
            "tslip_opt": per_t,
            "baseline": per_b,
            "tslip_opt_mode": best,
            "tslip_opt_whole_sweep": t[best]["total_s"] / max(t[best]["certified"], 1),
        }
        report["ratio"] = per_b / per_t  # like for like: both solve and certify, nothing else
        report["ratio_whole_sweep"] = per_b / report["per_certified_s"]["tslip_opt_whole_sweep"]
        reference = next(
            c for c in cases if c.problem.gait.speed == 4.0 and c.problem.vp.radius == 0.4
        )
        report["scaling"] = [] if args.no_scaling else scaling(reference.problem)
        report["reference_workload_ms"]["end"] = reference_workload_ms()
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if saved is None:
            os.environ.pop("TSLIP_OPT_COMPILE", None)
        else:
            os.environ["TSLIP_OPT_COMPILE"] = saved
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2, default=float))
    out.with_suffix(".md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
