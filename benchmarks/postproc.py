"""Benchmark: the CPU a certified gait costs after its solve and certificate, in the analysis
(``analysis.analyze``) and in writing its files (``solution.write_solution``: solution.json and
trajectory.npz), this checkout's code against another checkout's, interleaved in ONE process.

    python benchmarks/postproc.py --baseline /path/to/other/checkout   # e.g. the main branch
    python benchmarks/postproc.py --gaits 10                           # a smoke test

The gaits are certified cases of problems/atlas.yaml (stability off), spread over its grid. The
baseline's ``analysis.py``, ``files.py`` and ``solution.py`` are loaded beside this checkout's
(the rest of the package, e.g. the simulator, is this checkout's for both), and each stage is
timed for all gaits by the one, then the other, ``--repeats`` times: the fastest of each is
reported, in ms of CPU a gait. Files are written into fresh directories, unsynced as a sweep
writes its case files, and once more with fsync. Both writers' files are loaded back and
compared (document and arrays), and both analyses (``==`` on every number). Without
``--baseline`` this checkout is compared with itself. Writes benchmarks/results/postproc.json.
"""

from __future__ import annotations

import argparse
import importlib.util
import itertools
import json
import os
import platform
import sys
import tempfile
import time
from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.run import reference_workload_ms
from tslip_opt import analysis, files, solution
from tslip_opt.api import solve
from tslip_opt.results import load
from tslip_opt.sweep_spec import load_sweep
from tslip_opt.verify import certify, torque_law


def baseline_modules(checkout: Path) -> tuple:
    """(analysis, files, solution) of another checkout, loaded as modules of this package (their
    relative imports resolve to this checkout's other modules); its solution writes with its
    files."""
    loaded = {}
    for name in ("analysis", "files", "solution"):
        spec = importlib.util.spec_from_file_location(
            f"tslip_opt._baseline_{name}", checkout / "tslip_opt" / f"{name}.py"
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
        loaded[name] = module
    loaded["solution"].write_json = loaded["files"].write_json
    loaded["solution"].atomic_write = loaded["files"].atomic_write
    return loaded["analysis"], loaded["files"], loaded["solution"]


def atlas_gaits(count: int) -> list:
    """``count`` certified gaits of the atlas (stability off), spread over its grid: (solution,
    step, torque law, frame, targets) each."""
    doc = yaml.safe_load((ROOT / "problems" / "atlas.yaml").read_text())
    doc["base"]["analysis"] = {"stability": False}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "atlas.yaml"
        path.write_text(yaml.safe_dump(doc))
        cases = load_sweep(path).cases
    gaits = []
    for case in cases[:: max(1, len(cases) // (3 * count))]:
        sol = solve(case.problem)
        if sol.success:
            _, step = certify(sol)
            gaits.append((sol, step, torque_law(sol), sol.problem.vp.frame,
                          analysis.targets_of(sol.problem)))
        if len(gaits) == count:
            break
    return gaits


def fastest_pair(fa, fb, repeats: int, gaits: int) -> tuple:
    """ms of CPU a gait of ``fa`` and of ``fb`` (each timed over all gaits), interleaved
    ``repeats`` times, the fastest of each."""
    times = ([], [])
    for _ in range(repeats):
        for fn, acc in zip((fa, fb), times):
            c0 = time.process_time()
            fn()
            acc.append(time.process_time() - c0)
    return tuple(1e3 * min(t) / gaits for t in times)


def writer(module, files_module, gaits: list, root: Path, synced: bool):
    """Writing every gait's files into a fresh directory (a fresh Solution each: its document
    is made as a sweep makes it)."""
    runs = itertools.count()

    def write():
        out = root / str(next(runs))
        with nullcontext() if synced else files_module.unsynced():
            for i, (sol, *_) in enumerate(gaits):
                module.write_solution(out / f"{i:04d}", replace(sol))
        return out

    return write


def same_files(a: Path, b: Path, count: int) -> bool:
    """Do the gaits' files in ``a`` and ``b`` load to the same documents and arrays?"""
    for i in range(count):
        x, y = load(a / f"{i:04d}"), load(b / f"{i:04d}")
        if x.data != y.data or x.trajectory.keys() != y.trajectory.keys():
            return False
        for key, values in x.trajectory.items():
            other = y.trajectory[key]
            if values.dtype != other.dtype or not np.array_equal(values, other):
                return False
    return True


def measure(base, gaits: list, repeats: int) -> dict:
    """Both analyses and writers on ``gaits``: ms of CPU a gait and whether they agree."""
    old_analysis, old_files, old_solution = base
    n = len(gaits)
    out = {"analyze_ms": fastest_pair(
        lambda: [old_analysis.analyze(*g[1:]) for g in gaits],
        lambda: [analysis.analyze(*g[1:]) for g in gaits], repeats, n)}
    out["analyses_equal"] = all(
        old_analysis.analyze(*g[1:]) == analysis.analyze(*g[1:]) for g in gaits)
    with tempfile.TemporaryDirectory(dir=ROOT) as tmp:
        for label, synced, reps in (("write_unsynced_ms", False, repeats),
                                    ("write_fsync_ms", True, max(1, repeats // 3))):
            old = writer(old_solution, old_files, gaits, Path(tmp) / label / "baseline", synced)
            new = writer(solution, files, gaits, Path(tmp) / label / "this", synced)
            out[label] = fastest_pair(old, new, reps, n)
        out["files_equal"] = same_files(Path(tmp) / "write_unsynced_ms" / "baseline" / "0",
                                        Path(tmp) / "write_unsynced_ms" / "this" / "0", n)
    out["analysis_plus_writing_ms"] = tuple(
        a + w for a, w in zip(out["analyze_ms"], out["write_unsynced_ms"]))
    return out


def main(argv=None) -> int:
    """Measure, print a line a stage, write the report; 1 when the two disagree."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, default=ROOT, help="another checkout")
    parser.add_argument("--gaits", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "postproc.json")
    args = parser.parse_args(argv)
    gaits = atlas_gaits(args.gaits)
    result = measure(baseline_modules(args.baseline.resolve()), gaits, args.repeats)
    for key, value in result.items():
        shown = " -> ".join(f"{v:.3f}" for v in value) if isinstance(value, tuple) else value
        print(f"{key:26s} {shown}  (baseline -> this)" if isinstance(value, tuple)
              else f"{key:26s} {shown}")
    report = {"baseline": str(args.baseline), "gaits": len(gaits), "repeats": args.repeats,
              "machine": platform.platform(), "load_average": os.getloadavg(),
              "reference_workload_ms": reference_workload_ms(), **result}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    return 0 if result["analyses_equal"] and result["files_equal"] else 1


if __name__ == "__main__":
    sys.exit(main())
