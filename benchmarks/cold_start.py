"""Benchmark: the paper sweep from a cold start (an empty cache of compiled libraries), then warm.

    python benchmarks/cold_start.py             # cold, 2 warm runs, and without a C compiler
    python benchmarks/cold_start.py --warm 3 --no-compiler-run

Each run is a fresh ``tslip-opt sweep problems/paper_sweep.yaml`` process with
``TSLIP_OPT_COMPILE=always`` and a private, new cache: the cold run compiles every library the
sweep needs before solving with it, the warm runs find them; the run without a compiler
(``CC=/nonexistent``) solves on CasADi's graph. Wall time, CPU time (user + sys of the run and
everything it waited for: the compiles, the workers) and the machine's load before and after
(the machine may be shared: CPU time is the number that does not depend on it). Writes
benchmarks/results/cold_start.json and cold_start.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "problems" / "paper_sweep.yaml"


def _cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sweep_run(cache: Path, out: Path, **env) -> dict:
    """One fresh sweep process on ``cache``: wall and CPU seconds, load, certified cases and
    the libraries in the cache afterwards (with their compile times)."""
    environment = {**os.environ, "TSLIP_OPT_CACHE": str(cache), "TSLIP_OPT_COMPILE": "always"}
    environment.update(env)
    command = [sys.executable, "-m", "tslip_opt", "sweep", str(SWEEP), "-o", str(out), "--quiet"]
    load_before, cpu0, t0 = os.getloadavg()[0], _cpu_of_children(), time.perf_counter()
    run = subprocess.run(command, env=environment, capture_output=True, text=True, cwd=ROOT)
    wall, cpu = time.perf_counter() - t0, _cpu_of_children() - cpu0
    cases = json.loads((out / "summary.json").read_text())["cases"]
    records = [json.loads(p.read_text()) for p in cache.glob("tslip_*.key")]
    return {
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "load_before": round(load_before, 2),
        "load_after": round(os.getloadavg()[0], 2),
        "exit_code": run.returncode,
        "cases": len(cases),
        "certified": sum(c["status"] == "success" for c in cases),
        "libraries": len(list(cache.glob("tslip_*.so"))),
        "compile_s": sorted(r.get("compile_s") for r in records if "compile_s" in r),
        "compiled_solves": _compiled_solves(out),
    }


def _compiled_solves(out: Path) -> str:
    """How many cases' solves ran on a compiled library (solver.compiled of solution.json)."""
    files = list((out / "cases").glob("*/solution.json"))
    solvers = [json.loads(f.read_text()).get("solver", {}) for f in files]
    compiled = sum(solver.get("compiled") is True for solver in solvers)
    return f"{compiled} of {len(files)}"


def private_cache(parent: Path, name: str) -> Path:
    """A new, empty cache directory of this user only (mode 0700)."""
    path = parent / name
    path.mkdir(mode=0o700)
    return path


def markdown(report: dict) -> str:
    """The results as a table."""
    lines = [
        "# Cold start of the paper sweep",
        "",
        f"{report['date']}, {report['cpus']} cores; `{report['command']}`",
        "",
        "| run | wall s | CPU s | load before/after | libraries | compile s | certified "
        "| compiled solves |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in report["runs"].items():
        lines.append(
            f"| {name} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['load_before']:.1f}/"
            f"{r['load_after']:.1f} | {r['libraries']} | "
            f"{', '.join(f'{s:.0f}' for s in r['compile_s']) or '-'} | "
            f"{r['certified']}/{r['cases']} | {r['compiled_solves']} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=int, default=2, help="warm runs after the cold one")
    ap.add_argument("--no-compiler-run", action="store_true", help="skip the compiler-less run")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "cold_start.json"))
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="tslip-cold-"))
    try:
        cache = private_cache(work, "cache")
        runs = {"cold (empty cache)": sweep_run(cache, work / "cold")}
        for i in range(args.warm):
            runs[f"warm {i + 1}"] = sweep_run(cache, work / f"warm{i}")
        if not args.no_compiler_run:
            bare = private_cache(work, "no-compiler-cache")
            runs["no C compiler"] = sweep_run(bare, work / "bare", CC="/nonexistent")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    report = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "cpus": os.cpu_count(),
        "command": "TSLIP_OPT_COMPILE=always tslip-opt sweep problems/paper_sweep.yaml",
        "runs": runs,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    out.with_suffix(".md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
