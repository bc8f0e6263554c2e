"""Atlas benchmark (issue 22): certified gaits per second of ``problems/atlas.yaml`` (speed x VP
radius) as a fresh ``tslip-opt sweep`` process runs it (solve, certify, analysis, files, the
table), with ``--jobs 1``, ``--jobs 2`` and ``--dask local:2``, and the peak RSS of the sweep's
process and of each of its worker processes (sampled with psutil).

    python benchmarks/atlas.py                # every 2nd speed and radius: 20 x 25 = 500 cases
    python benchmarks/atlas.py --stride 1 --engines jobs2   # the whole atlas, 2000 cases, once
    python benchmarks/atlas.py --quick        # 2 x 3 cases on CasADi's graph, a smoke test
    python benchmarks/atlas.py --baseline /tmp/main_src   # and a baseline, same session
    python benchmarks/atlas.py --stride 1 --skips on --audit 1   # every would-be skip solved

``--baseline SRC``: before the runs, the every-4th-speed-and-radius subset (130 cases, where
``skips: auto`` infers nothing) with ``--jobs 2`` on this tree and on the tslip-opt source tree
SRC (e.g. ``git archive main | tar -x -C SRC``), so that the machine's load, shared with other
work, cancels in their ratio.

Stability off by default (``--stability`` turns it on): the issue's rate target is set for it.
Results: ``benchmarks/results/atlas.json`` and ``atlas.md``, with the CPU seconds of the sweep's
processes (which other work on the machine changes less than the wall time) and the load average
before and after: the machine is shared."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tslip_opt.results import read_sweep_rows  # noqa: E402

ENGINES = {"jobs1": ["--jobs", "1"], "jobs2": ["--jobs", "2"], "dask2": ["--dask", "local:2"]}


def subset_sweep(
    stride: int,
    directory: Path,
    stability: bool,
    quick: bool,
    skips: str = "default",
    audit: float | None = None,
) -> Path:
    """The atlas with every ``stride``-th speed and radius (``quick``: 2 speeds x 3 radii);
    ``skips``: ``on`` or ``off`` sets ``skips.infer`` (``default``: the file's); ``audit``:
    ``skips.audit_fraction`` (None: the file's)."""
    data = yaml.safe_load((ROOT / "problems" / "atlas.yaml").read_text())
    axes = data["grid"]["product"]
    for key in axes:
        axes[key] = axes[key][::stride]
    if quick:
        axes["gait.speed"], axes["vp.radius"] = [6.0, 8.0], [-0.6, -0.4, 0.4]
    data["base"]["analysis"] = {"stability": stability}
    data["output"]["directory"] = str(directory / "out")
    if skips != "default":
        data["skips"] = {**data.get("skips", {}), "infer": skips == "on"}
    if audit is not None:
        data["skips"] = {**data.get("skips", {}), "audit_fraction": audit}
    path = directory / "atlas_subset.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _rss_mb(proc) -> float:
    import psutil

    try:
        return proc.memory_info().rss / 2**20
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return 0.0


def _cpu_s(proc) -> float:
    """CPU seconds (user + system) a process has used so far (0 once it is gone)."""
    import psutil

    try:
        times = proc.cpu_times()
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return 0.0
    return times.user + times.system


def timed_sweep(path: Path, out: Path, flags: list[str], env: dict, source: str | None = None):
    """Wall time, certified count and peak RSS (parent, each descendant) of one sweep run, of
    the tslip-opt at ``source`` (a source tree) if given, else this one."""
    import psutil

    shutil.rmtree(out, ignore_errors=True)
    cmd = [sys.executable, "-m", "tslip_opt", "sweep", str(path), "-o", str(out), "--quiet", *flags]
    if source is not None:  # first on the path; run elsewhere, or `-m` finds this tree first
        env = {**env, "PYTHONPATH": str(Path(source).resolve())}
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, env=env, cwd=path.parent, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    parent, peaks, names, cpu = psutil.Process(proc.pid), {}, {}, {}
    while proc.poll() is None:
        try:
            family = [parent, *parent.children(recursive=True)]
        except psutil.NoSuchProcess:
            break
        for p in family:
            peaks[p.pid] = max(peaks.get(p.pid, 0.0), _rss_mb(p))
            cpu[p.pid] = max(cpu.get(p.pid, 0.0), _cpu_s(p))
            if p.pid not in names:
                try:
                    names[p.pid] = " ".join(p.cmdline()[1:4])[:60]
                except psutil.Error:
                    names[p.pid] = "?"
        time.sleep(0.1)
    wall = time.perf_counter() - t0
    rows = read_sweep_rows(out)
    ok = sum(r.get("status") == "success" for r in rows)
    skipped = sum(r.get("status") == "skipped (inferred)" for r in rows)
    audits = [r["skip_audit"] for r in rows if r.get("skip_audit")]
    children = {
        f"{pid} {names.get(pid, '')}": round(mb, 1) for pid, mb in peaks.items() if pid != proc.pid
    }
    return {
        "flags": flags,
        "exit_code": proc.returncode,
        "wall_s": wall,
        "cases": len(rows),
        "certified": ok,
        "certified_per_s": ok / wall,
        "skipped_inferred": skipped,
        "audited": len(audits),
        "wrong_inferences": audits.count("wrong inference"),
        "cpu_s": round(sum(cpu.values()), 1),  # of the sweep's processes, sampled every 0.1 s
        "peak_rss_parent_mb": round(peaks.get(proc.pid, 0.0), 1),
        "peak_rss_largest_child_mb": max(children.values(), default=0.0),
        "peak_rss_children_mb": children,
        "case_dirs": len(list((out / "cases").glob("*"))) if (out / "cases").exists() else 0,
        "table_bytes": (out / "table.npz").stat().st_size,
    }


def baseline_runs(tmp: Path, source: str, env: dict) -> dict:
    """The 130-case subset with ``--jobs 2`` on tree ``source`` and on this one, in turn."""
    (tmp / "base").mkdir()
    path = subset_sweep(4, tmp / "base", stability=False, quick=False)
    runs = {}
    for name, src in (("baseline 130 cases, SRC", source), ("130 cases, this tree", None)):
        runs[name] = timed_sweep(path, tmp / "base" / "out", ENGINES["jobs2"], env, src)
        print(name, runs[name]["wall_s"], runs[name]["certified"], flush=True)
    return runs


def markdown(report: dict) -> str:
    lines = [
        f"# Atlas benchmark, {report['when']}",
        "",
        f"{report['cases']} cases ({report['grid']}), stability "
        f"{'on' if report['stability'] else 'off'}, skips.infer {report.get('skips')}, "
        f"skips.audit_fraction {report.get('audit_fraction') or 'default'}, "
        f"TSLIP_OPT_COMPILE="
        f"{report['compile']}; load average before {report['load_before']}, after "
        f"{report['load_after']} (2 cores, shared).",
        "",
        "| engine | wall (s) | CPU (s) | certified | certified gaits/s | skipped (inferred) | "
        "audited (wrong) | peak RSS parent (MB) | largest worker (MB) | case dirs | table (kB) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in {**report.get("baseline", {}), **report["runs"]}.items():
        lines.append(
            f"| {name} ({' '.join(r['flags'])}) | {r['wall_s']:.1f} | {r.get('cpu_s', '')} | "
            f"{r['certified']} / "
            f"{r['cases']} | {r['certified_per_s']:.1f} | {r.get('skipped_inferred', 0)} | "
            f"{r.get('audited', 0)} ({r.get('wrong_inferences', 0)}) | "
            f"{r['peak_rss_parent_mb']} | {r['peak_rss_largest_child_mb']} | {r['case_dirs']} | "
            f"{r['table_bytes'] / 1024:.0f} |"
        )
    runs, base = report["runs"], report.get("baseline", {})
    if base:
        old, new = base["baseline 130 cases, SRC"], base["130 cases, this tree"]
        lines += [
            "",
            f"130-case subset, --jobs 2, this tree against SRC = {report['baseline_source']}: "
            f"{old['wall_s']:.1f} -> {new['wall_s']:.1f} s ({old['wall_s'] / new['wall_s']:.2f}x)",
        ]
    if "jobs1" in runs and "jobs2" in runs:
        lines += [
            "",
            f"speed-up jobs 1 -> 2: {runs['jobs1']['wall_s'] / runs['jobs2']['wall_s']:.2f}x",
        ]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stride", type=int, default=2, help="every N-th speed and radius (1: all)")
    ap.add_argument(
        "--engines", default="jobs1,jobs2,dask2", help=f"comma-separated, of {', '.join(ENGINES)}"
    )
    ap.add_argument("--stability", action="store_true", help="with the Floquet analysis")
    ap.add_argument("--quick", action="store_true", help="2 x 3 cases on the graph (smoke test)")
    ap.add_argument(
        "--skips",
        choices=("default", "on", "off"),
        default="default",
        help="skips.infer of the runs (inferred skips of regions without gaits)",
    )
    ap.add_argument(
        "--audit", type=float, help="skips.audit_fraction of the runs (1: every would-be skip)"
    )
    ap.add_argument("--baseline", metavar="SRC", help="a tslip-opt source tree to compare with")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "atlas.json"))
    ap.add_argument(
        "--keep",
        help="write the sweep into this directory and keep it (the last "
        "engine's run), e.g. for `tslip-opt report`",
    )
    args = ap.parse_args(argv)
    env = {
        **os.environ,
        "TSLIP_OPT_COMPILE": "never" if args.quick else os.environ.get("TSLIP_OPT_COMPILE", "auto"),
    }
    with tempfile.TemporaryDirectory(prefix="tslip_atlas_") as tmp:
        path = subset_sweep(
            args.stride, Path(tmp), args.stability, args.quick, args.skips, args.audit
        )
        grid = yaml.safe_load(path.read_text())["grid"]["product"]
        report = {
            "when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "grid": " x ".join(f"{len(v)} {k}" for k, v in grid.items()),
            "cases": len(grid["gait.speed"]) * len(grid["vp.radius"]),
            "stability": args.stability,
            "skips": args.skips,
            "audit_fraction": args.audit,
            "compile": env["TSLIP_OPT_COMPILE"],
            "load_before": [round(x, 2) for x in os.getloadavg()],
            "runs": {},
        }
        if args.baseline:
            report["baseline_source"] = args.baseline
            report["baseline"] = baseline_runs(Path(tmp), args.baseline, env)
        for name in args.engines.split(","):
            out = Path(args.keep) if args.keep else Path(tmp) / "out"
            report["runs"][name] = timed_sweep(path, out, ENGINES[name], env)
            print(
                name,
                json.dumps(
                    {k: v for k, v in report["runs"][name].items() if k != "peak_rss_children_mb"}
                ),
                flush=True,
            )
        report["load_after"] = [round(x, 2) for x in os.getloadavg()]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2))
    out.with_suffix(".md").write_text(markdown(report))
    print(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
