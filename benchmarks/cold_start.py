"""Benchmark: the paper sweep from a cold start (an empty cache of compiled libraries), on the
interval tier, then on the whole-NLP tier.

    python benchmarks/cold_start.py                  # compiles every whole-NLP library (~16 min)
    python benchmarks/cold_start.py --whole-from ~/.cache/tslip-opt --main-tree /tmp/main

Each run is a fresh ``tslip-opt sweep problems/paper_sweep.yaml`` process with
``TSLIP_OPT_COMPILE=always`` and a private, new cache: the cold run compiles the interval
libraries the sweep needs before solving with them (and starts the first whole-NLP compile in
the background), the next run solves on them while that compile runs; then ``tslip-opt cache
build`` compiles the missing whole-NLP libraries (``--whole-from``: copied first from a cache
that has them under the same names, i.e. the same graph, compiler command and CPU), and the warm
runs solve on them; ``--main-tree`` adds a warm run of another source tree (main's) on the same
cache; the run without a compiler (``CC=/nonexistent``) solves on CasADi's graph. Wall time, CPU
time (user + sys of the run and everything it waited for: the compiles, the workers; not the
detached background compiles) and the machine's load before and after (the machine may be
shared: CPU time is the number that does not depend on it). Writes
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


def _timed(command: list, cache: Path, **env) -> tuple[dict, subprocess.CompletedProcess]:
    """Run ``command`` on ``cache`` in mode always: wall and CPU seconds, load before and after,
    the libraries of each tier in the cache before the run, and the finished process."""
    environment = {**os.environ, "TSLIP_OPT_CACHE": str(cache), "TSLIP_OPT_COMPILE": "always"}
    environment.update(env)
    before = _tiers(cache)
    load_before, cpu0, t0 = os.getloadavg()[0], _cpu_of_children(), time.perf_counter()
    run = subprocess.run(command, env=environment, capture_output=True, text=True, cwd=ROOT)
    wall, cpu = time.perf_counter() - t0, _cpu_of_children() - cpu0
    facts = {
        "wall_s": round(wall, 2),
        "cpu_s": round(cpu, 2),
        "load_before": round(load_before, 2),
        "load_after": round(os.getloadavg()[0], 2),
        "exit_code": run.returncode,
        "libraries_before": before,
    }
    return facts, run


def _tiers(cache: Path) -> str:
    """The libraries in ``cache`` by tier (interval libraries are named tslip_iv_*)."""
    names = [p.name for p in cache.glob("tslip_*.so")]
    interval = sum(n.startswith("tslip_iv_") for n in names)
    return f"{interval} interval, {len(names) - interval} whole-NLP"


def sweep_run(cache: Path, out: Path, tree: Path = ROOT, **env) -> dict:
    """One fresh sweep process on ``cache`` (of the source ``tree``): ``_timed``'s facts,
    certified cases and the libraries in the cache afterwards (with their compile times)."""
    command = [sys.executable, "-m", "tslip_opt", "sweep", str(SWEEP), "-o", str(out), "--quiet"]
    facts, run = _timed(command, cache, PYTHONPATH=str(tree), **env)
    if not (out / "summary.json").exists():
        raise RuntimeError(
            f"the sweep wrote no summary (exit {run.returncode}): {run.stderr[-2000:]}"
        )
    cases = json.loads((out / "summary.json").read_text())["cases"]
    records = [json.loads(p.read_text()) for p in cache.glob("tslip_*.key")]
    return {
        **facts,
        "cases": len(cases),
        "certified": sum(c["status"] == "success" for c in cases),
        "libraries": _tiers(cache),
        "compile_s": sorted(r.get("compile_s") for r in records if "compile_s" in r),
        "compiled_solves": _compiled_solves(out),
    }


def whole_tier(cache: Path, source: Path | None) -> dict:
    """Complete the whole-NLP tier: copy the sweep's whole-NLP libraries that ``source`` has
    (same names: same graph, compiler command and CPU) but the one compiling in the background,
    wait for that compile (and those queued behind it that were not copied), then ``tslip-opt
    cache build`` the rest; its facts and what was copied."""
    lock = cache / "compile-nlp.lock"
    copied = []
    if source is not None:
        live = lock.read_text().strip() if lock.exists() else ""
        names = [p.stem for p in source.glob("tslip_*.so") if not p.name.startswith("tslip_iv_")]
        wanted = set(_whole_names(cache)) - {live}
        for name in sorted(wanted & set(names)):
            if not (cache / f"{name}.so").exists():
                shutil.copy2(source / f"{name}.so", cache / f"{name}.so")
                copied.append(name)
    deadline = time.time() + 1800
    while lock.exists() and time.time() < deadline:
        time.sleep(1.0)
    command = [sys.executable, "-m", "tslip_opt", "cache", "build", str(SWEEP)]
    facts, run = _timed(command, cache)
    built = [line for line in run.stdout.splitlines() if " done in " in line]
    records = {p.stem: json.loads(p.read_text()) for p in cache.glob("tslip_*.key")}
    compile_s = {n: r["compile_s"] for n, r in records.items() if "compile_s" in r}
    return {
        **facts,
        "copied": len(copied),
        "built": built,
        "compile_s": compile_s,
        "libraries": _tiers(cache),
    }


def _whole_names(cache: Path) -> list:
    """The names of the sweep's whole-NLP libraries (``codegen.file_keys``), in a child process
    on ``cache`` (the names depend on the compiler flags, taken from the environment)."""
    code = (
        "from tslip_opt import codegen; import sys; print('\\n'.join(n for _, n in "
        "codegen.file_keys(sys.argv[1]) if codegen.kind(n) == 'whole-NLP'))"
    )
    env = {**os.environ, "TSLIP_OPT_CACHE": str(cache)}
    run = subprocess.run(
        [sys.executable, "-c", code, str(SWEEP)],
        env=env,
        text=True,
        capture_output=True,
        check=True,
        cwd=ROOT,
    )
    return run.stdout.split()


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
        "| run | wall s | CPU s | load before/after | libraries before | after | certified "
        "| compiled solves |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in report["runs"].items():
        lines.append(
            f"| {name} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['load_before']:.1f}/"
            f"{r['load_after']:.1f} | {r['libraries_before']} | {r['libraries']} | "
            f"{r.get('certified', '-')}/{r.get('cases', '-')} | {r.get('compiled_solves', '-')} |"
        )
    whole = report.get("whole_tier")
    if whole:
        lines += [
            "",
            f"Whole-NLP tier: {whole['copied']} libraries copied from `{whole['source']}` (built "
            f"by the same generator: same names), the others compiled by `tslip-opt cache "
            f"build` in {whole['wall_s']:.0f} s wall, {whole['cpu_s']:.0f} s CPU: "
            + ("; ".join(whole["built"]) or "none compiled")
            + ". Compile times recorded in the cache (s, the interval ones as their job's time "
            "over its libraries): "
            + ", ".join(f"{n}: {t:.0f}" for n, t in sorted(whole["compile_s"].items())),
        ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=int, default=3, help="runs on the whole-NLP libraries")
    ap.add_argument("--no-compiler-run", action="store_true", help="skip the compiler-less run")
    ap.add_argument("--whole-from", type=Path, help="a cache to copy whole-NLP libraries from")
    ap.add_argument("--main-tree", type=Path, help="another source tree for one more warm run")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "cold_start.json"))
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="tslip-cold-"))
    try:
        cache = private_cache(work, "cache")
        runs = {"cold (empty cache): interval tier": sweep_run(cache, work / "cold")}
        runs["next run: interval libraries"] = sweep_run(cache, work / "next")
        whole = {**whole_tier(cache, args.whole_from), "source": str(args.whole_from)}
        for i in range(args.warm):  # alternating with main's source, if given: same load
            runs[f"warm {i + 1}: whole-NLP libraries"] = sweep_run(cache, work / f"warm{i}")
            if args.main_tree:
                runs[f"warm {i + 1}: main's source, same cache"] = sweep_run(
                    cache, work / f"main{i}", tree=args.main_tree
                )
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
        "whole_tier": whole,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    out.with_suffix(".md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
