"""Benchmark: the paper sweep from a cold start (an empty cache of compiled libraries), on the
interval tier, then on the whole-NLP tier.

    python benchmarks/cold_start.py                  # this tree's source
    python benchmarks/cold_start.py --tree before=/tmp/base --tree after=. --rounds 2
    python benchmarks/cold_start.py --whole-from ~/.cache/tslip-opt --main-tree /tmp/main

Each run is a fresh ``tslip-opt sweep problems/paper_sweep.yaml`` process with
``TSLIP_OPT_COMPILE=always`` and a private, new cache: the cold run compiles the interval
libraries the sweep needs before solving with them (and starts the first whole-NLP compile in
the background), the next run solves on them while that compile runs; then ``tslip-opt cache
build`` compiles the missing whole-NLP libraries (``--whole-from``: copied first from a cache
that has them under the same names, i.e. the same graph, compiler command and CPU), and the warm
runs solve on them; ``--main-tree`` adds a warm run of another source tree (main's) on the same
cache; the run without a compiler (``CC=/nonexistent``) solves on CasADi's graph. ``--tree
LABEL=PATH`` (repeated) benchmarks several source trees, alternately for ``--rounds`` rounds
(the machine may be shared: the same load for each), each run in its tree (working directory and
``PYTHONPATH``: ``python -m`` imports from the working directory first). Wall time, CPU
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
import statistics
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


def _timed(
    command: list, cache: Path, tree: Path = ROOT, **env
) -> tuple[dict, subprocess.CompletedProcess]:
    """Run ``command`` on ``cache`` in mode always, with the source ``tree``: wall and CPU
    seconds, load before and after, the libraries of each tier in the cache before the run,
    and the finished process."""
    environment = {**os.environ, "TSLIP_OPT_CACHE": str(cache), "TSLIP_OPT_COMPILE": "always"}
    environment.update(env, PYTHONPATH=str(tree))
    before = _tiers(cache)
    load_before, cpu0, t0 = os.getloadavg()[0], _cpu_of_children(), time.perf_counter()
    run = subprocess.run(command, env=environment, capture_output=True, text=True, cwd=tree)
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
    facts, run = _timed(command, cache, tree, **env)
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


def whole_tier(cache: Path, source: Path | None, tree: Path = ROOT) -> dict:
    """Complete the whole-NLP tier: copy the sweep's whole-NLP libraries that ``source`` has
    (same names: same graph, compiler command and CPU) but the one compiling in the background,
    wait for that compile (and those queued behind it that were not copied), then ``tslip-opt
    cache build`` the rest; its facts, what was copied and how long the background compiles
    took to end after the call."""
    lock = cache / "compile-nlp.lock"
    copied = []
    if source is not None:
        live = lock.read_text().strip() if lock.exists() else ""
        names = [p.stem for p in source.glob("tslip_*.so") if not p.name.startswith("tslip_iv_")]
        wanted = set(_whole_names(cache, tree)) - {live}
        for name in sorted(wanted & set(names)):
            if not (cache / f"{name}.so").exists():
                shutil.copy2(source / f"{name}.so", cache / f"{name}.so")
                copied.append(name)
    t0, deadline, free_since = time.perf_counter(), time.time() + 1800, None
    while time.time() < deadline:  # until the lock has been free for a second (a batch of
        time.sleep(0.2)  # compiles releases it and the next one takes it again at once)
        free_since = None if lock.exists() else (free_since or time.perf_counter())
        if free_since and time.perf_counter() - free_since > 1.0:
            break
    background = (free_since or time.perf_counter()) - t0
    built_in_background = _tiers(cache)
    command = [sys.executable, "-m", "tslip_opt", "cache", "build", str(SWEEP)]
    facts, run = _timed(command, cache, tree)
    built = [line for line in run.stdout.splitlines() if " done in " in line]
    records = {p.stem: json.loads(p.read_text()) for p in cache.glob("tslip_*.key")}
    compile_s = {n: r["compile_s"] for n, r in records.items() if "compile_s" in r}
    return {
        **facts,
        "copied": len(copied),
        "background_wait_s": round(background, 1),
        "after_background": built_in_background,
        "built": built,
        "compile_s": compile_s,
        "libraries": _tiers(cache),
    }


def _whole_names(cache: Path, tree: Path = ROOT) -> list:
    """The names of the sweep's whole-NLP libraries (``codegen.file_keys``), in a child process
    of the source ``tree`` on ``cache`` (the names depend on the compiler flags, taken from the
    environment)."""
    code = (
        "from tslip_opt import codegen; import sys; print('\\n'.join(n for _, n in "
        "codegen.file_keys(sys.argv[1]) if codegen.kind(n) == 'whole-NLP'))"
    )
    env = {**os.environ, "TSLIP_OPT_CACHE": str(cache), "PYTHONPATH": str(tree)}
    run = subprocess.run(
        [sys.executable, "-c", code, str(SWEEP)],
        env=env,
        text=True,
        capture_output=True,
        check=True,
        cwd=tree,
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
    """The results as a table (one block of rows per round and source tree) and each block's
    whole-NLP tier, then the ratio that the cold start is about: the next run's CPU time over
    the warm runs' (median over the rounds)."""
    lines = [
        "# Cold start of the paper sweep",
        "",
        f"{report['date']}, {report['cpus']} cores; `{report['command']}`; source trees: "
        + ", ".join(f"{label} `{path}`" for label, path in report["trees"].items()),
        "",
        "| round, tree: run | wall s | CPU s | load before/after | libraries before | after "
        "| certified | compiled solves |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    notes = []
    for i, trees in enumerate(report["rounds"], 1):
        for label, block in trees.items():
            for name, r in block["runs"].items():
                lines.append(
                    f"| {i}, {label}: {name} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
                    f"{r['load_before']:.1f}/{r['load_after']:.1f} | {r['libraries_before']} | "
                    f"{r['libraries']} | {r.get('certified', '-')}/{r.get('cases', '-')} | "
                    f"{r.get('compiled_solves', '-')} |"
                )
            notes.append(f"Round {i}, {label}: " + _whole_note(block["whole_tier"]))
    lines += ["", *notes, "", *_ratios(report)]
    return "\n".join(lines) + "\n"


def _whole_note(whole: dict) -> str:
    """What completing the whole-NLP tier took."""
    return (
        f"whole-NLP tier: {whole['copied']} libraries copied from `{whole['source']}` (built by "
        f"the same generator: same names); the background compiles ended "
        f"{whole['background_wait_s']:.0f} s after the next run (then {whole['after_background']}"
        f"), the others compiled by `tslip-opt cache build` in {whole['wall_s']:.0f} s wall, "
        f"{whole['cpu_s']:.0f} s CPU: "
        + ("; ".join(whole["built"]) or "none compiled")
        + ". Compile times recorded in the cache (s, the interval ones as their job's time over "
        "its libraries): "
        + ", ".join(f"{n}: {t:.0f}" for n, t in sorted(whole["compile_s"].items()))
        + "."
    )


def _ratios(report: dict) -> list[str]:
    """Per source tree: the median over the rounds of the cold run's wall time and of the next
    run's wall and CPU time over the warm runs' (each round's warm runs' median)."""
    out = []
    for label in report["trees"]:
        cold, wall, cpu = [], [], []
        for trees in report["rounds"]:
            runs = trees[label]["runs"]
            warm = [r for name, r in runs.items() if name.startswith("warm")]
            nxt = runs["next run: right after the cold one"]
            cold.append(runs["cold (empty cache)"]["wall_s"])
            wall.append(nxt["wall_s"] / statistics.median(r["wall_s"] for r in warm))
            cpu.append(nxt["cpu_s"] / statistics.median(r["cpu_s"] for r in warm))
        out.append(
            f"- {label}: cold run {statistics.median(cold):.1f} s wall; next run / warm runs: "
            f"{statistics.median(wall):.2f} wall, {statistics.median(cpu):.2f} CPU "
            f"(median of {len(cold)} rounds)"
        )
    return out


def benchmark(tree: Path, work: Path, args) -> dict:
    """The runs of one source ``tree`` on new caches below ``work``: cold, next, the whole-NLP
    tier completed, warm runs (alternating with ``--main-tree``'s), no compiler."""
    cache = private_cache(work, "cache")
    runs = {"cold (empty cache)": sweep_run(cache, work / "cold", tree)}
    runs["next run: right after the cold one"] = sweep_run(cache, work / "next", tree)
    whole = {**whole_tier(cache, args.whole_from, tree), "source": str(args.whole_from)}
    for i in range(args.warm):  # alternating with main's source, if given: same load
        runs[f"warm {i + 1}: whole-NLP libraries"] = sweep_run(cache, work / f"warm{i}", tree)
        if args.main_tree:
            runs[f"warm {i + 1}: main's source, same cache"] = sweep_run(
                cache, work / f"main{i}", tree=args.main_tree
            )
    if not args.no_compiler_run:
        bare = private_cache(work, "no-compiler-cache")
        runs["no C compiler"] = sweep_run(bare, work / "bare", tree, CC="/nonexistent")
    return {"runs": runs, "whole_tier": whole}


def _tree(text: str) -> tuple[str, Path]:
    label, _, path = text.rpartition("=")
    return label or Path(path).name, Path(path).resolve()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=int, default=3, help="runs on the whole-NLP libraries")
    ap.add_argument("--no-compiler-run", action="store_true", help="skip the compiler-less run")
    ap.add_argument("--whole-from", type=Path, help="a cache to copy whole-NLP libraries from")
    ap.add_argument("--main-tree", type=Path, help="another source tree for one more warm run")
    ap.add_argument("--tree", type=_tree, action="append", help="LABEL=PATH: a source tree")
    ap.add_argument("--rounds", type=int, default=1, help="rounds over the source trees")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "cold_start.json"))
    args = ap.parse_args(argv)
    trees = dict(args.tree or [("this tree", ROOT)])
    rounds = []
    for _ in range(args.rounds):
        rounds.append({})
        for label, tree in trees.items():
            work = Path(tempfile.mkdtemp(prefix="tslip-cold-"))
            try:
                rounds[-1][label] = benchmark(tree, work, args)
            finally:
                shutil.rmtree(work, ignore_errors=True)
    report = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        "cpus": os.cpu_count(),
        "command": "TSLIP_OPT_COMPILE=always tslip-opt sweep problems/paper_sweep.yaml",
        "trees": {label: str(path) for label, path in trees.items()},
        "rounds": rounds,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1))
    out.with_suffix(".md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
