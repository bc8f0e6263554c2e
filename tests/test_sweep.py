"""Sweeps: expansion, continuation, summaries, resume after a kill, failures, parallel engines,
compare."""
import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tslip_opt.cli import main
from tslip_opt.ranking import compare
from tslip_opt.sweep_run import _next_ready, neighbour_starts, run_sweep
from tslip_opt.sweep_spec import continuation_order, load_sweep, neighbours

ROOT = Path(__file__).resolve().parents[1]
SMALL = """
base: {base}
grid:
  product:
    gait.speed: [4.0, 6.0]
    vp.radius: [-0.2, 0.2, 0.4]
overrides:
  - when: {{vp.radius: {{max: 0.0}}}}
    set: {{vp.frame: world}}
"""
DOCUMENTED_COLUMNS = {"case_id", "grid.gait.speed", "grid.vp.radius", "status", "takeoff_condition",
                      "solver.iterations", "solver.solve_time_s", "metrics.duty_factor",
                      "metrics.peak_vertical_grf_bw", "work.hip.positive", "work.damper.net",
                      "energy.total_com.fluctuation", "cost_of_transport.positive",
                      "objectives.positive_hip_work"}


def small_sweep(tmp_path, extra=""):
    path = tmp_path / "sweep.yaml"
    path.write_text(SMALL.format(base=ROOT / "problems" / "ostrich_vpa.yaml") + extra)
    return path


def sweep_command(path, out, jobs: int) -> list[str]:
    """``tslip-opt sweep`` of ``path`` into ``out`` with ``jobs`` workers, in a fresh process."""
    return [sys.executable, "-m", "tslip_opt", "sweep", str(path), "-o", str(out), "--jobs",
            str(jobs), "--quiet"]


def read_csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    path = small_sweep(tmp)
    assert main(["sweep", str(path), "-o", str(tmp / "out"), "--jobs", "1", "--quiet"]) == 0
    return path, tmp / "out"


def test_expansion_overrides_and_order(tmp_path):
    sweep = load_sweep(small_sweep(tmp_path))
    assert len(sweep.cases) == 6
    frames = {c.case_id: c.problem.vp.frame for c in sweep.cases}
    assert frames["speed=4_radius=-0.2"] == "world" and frames["speed=6_radius=0.4"] == "body"
    order = continuation_order(sweep.cases)
    assert len(order) == 6 and len({c.case_id for c in order}) == 6
    for k, case in enumerate(order[1:], 1):  # every case can warm-start from an earlier neighbour
        assert any(nb in order[:k] for nb in neighbours(case, sweep.cases))


def test_latest_solved_neighbour_is_tried_first(tmp_path):
    sweep = load_sweep(small_sweep(tmp_path))
    by_id = {c.case_id: c for c in sweep.cases}
    case = by_id["speed=6_radius=0.2"]  # neighbours: 4 m/s at 0.2, 6 m/s at -0.2 and 0.4
    solved = {
        "speed=6_radius=-0.2": "it A",
        "speed=4_radius=0.2": "it B",
        "speed=6_radius=0.4": "it C",
    }
    starts = neighbour_starts(case, list(sweep.cases), solved, tmp_path)
    assert [it for _, it in starts] == ["it C", "it B", "it A"]
    assert starts[0][0] == "neighbour speed=6_radius=0.4"
    # an unsolved neighbour with nothing on disk is no start
    del solved["speed=4_radius=0.2"]
    assert [it for _, it in neighbour_starts(case, list(sweep.cases), solved, tmp_path)] == [
        "it C",
        "it A",
    ]


def test_parallel_scheduling_waits_for_a_solved_neighbour(tmp_path):
    sweep = load_sweep(small_sweep(tmp_path))
    cases = list(sweep.cases)
    order = continuation_order(cases)
    around = {c.case_id: neighbours(c, cases) for c in cases}
    centre = order[0]
    # nothing runs: start somewhere
    assert _next_ready(order, around, set(), set(), busy=False) is centre
    assert _next_ready(order[1:], around, set(), set(), busy=True) is None  # wait for the centre
    ready = _next_ready(order[1:], around, {centre.case_id}, {centre.case_id}, busy=True)
    assert ready in neighbours(centre, cases)
    # a case whose neighbours all finished without a gait is run anyway (from the built-in guess)
    case = order[-1]
    done = {nb.case_id for nb in neighbours(case, cases)}
    assert _next_ready([case], around, set(), done, busy=True) is case


@pytest.mark.parametrize("engine", [{"jobs": 2}, {"dask": "local:2"}])
def test_parallel_sweep_cases_start_from_neighbours(tmp_path, engine):
    results = run_sweep(
        load_sweep(small_sweep(tmp_path)), tmp_path / "out", progress=False, **engine
    )
    assert len(results) == 6 and all(r["status"] == "success" for r in results)
    assert sum(str(r["start"]).startswith("neighbour") for r in results) == 5  # all but the centre


def test_parallel_sweep_from_a_fresh_process(serial_run, tmp_path):
    """The CLI's parent never loads CasADi, so its workers are forked (``_start_method``)."""
    path, serial_out = serial_run
    out = tmp_path / "out"
    run = subprocess.run(
        sweep_command(path, out, 2),
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert len(_designs(out)) == 6
    _assert_same_gaits(out, _designs(serial_out))


def test_small_sweep_completes_with_documented_summary(serial_run):
    _, out = serial_run
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 6 and all(r["status"] == "success" for r in rows)
    assert DOCUMENTED_COLUMNS <= set(rows[0])
    assert (
        json.loads((out / "summary.json").read_text())["cases"][0]["case_id"] == rows[0]["case_id"]
    )
    for r in rows:
        assert (out / "cases" / r["case_id"] / "solution.json").exists()
        assert float(r["metrics.duty_factor"]) == pytest.approx(0.5, abs=1e-6)


def test_rerun_skips_certified_cases(serial_run, capsys):
    path, out = serial_run
    before = {p: p.stat().st_mtime_ns for p in out.glob("cases/*/solution.json")}
    t0 = time.perf_counter()
    assert main(["sweep", str(path), "-o", str(out), "--jobs", "1", "--quiet"]) == 0
    assert time.perf_counter() - t0 < 5
    assert before == {p: p.stat().st_mtime_ns for p in out.glob("cases/*/solution.json")}


def test_resume_after_kill(tmp_path):
    path = small_sweep(tmp_path)
    out = tmp_path / "out"
    cmd = sweep_command(path, out, 1)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and len(list(out.glob("cases/*/solution.json"))) < 2:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {
        p: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.glob("cases/*/solution.json")
    }
    assert 2 <= len(finished) < 6, "the kill should land in the middle of the sweep"
    for p in finished:  # atomic writes: every finished file is complete JSON
        json.loads(p.read_text())
    rerun = subprocess.run(cmd, capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr
    for p, digest in finished.items():
        data = json.loads(p.read_text())
        if data["status"] == "success":
            assert hashlib.sha256(p.read_bytes()).hexdigest() == digest  # not solved again
    assert all(r["status"] == "success" for r in read_csv(out / "summary.csv"))
    assert not (out / ".sweep.lock").exists()


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_end_with_a_killed_parallel_sweep(tmp_path):
    path = small_sweep(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        sweep_command(path, out, 2),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("cases/*/solution.json")):
        time.sleep(0.05)
    workers = _children(proc.pid)
    assert workers, "the sweep should be running its workers"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(Path(f"/proc/{w}").exists() for w in workers):
        time.sleep(0.05)
    assert not any(Path(f"/proc/{w}").exists() for w in workers), "orphaned workers left running"
    # and the next run takes over the directory and finishes
    rerun = subprocess.run(
        sweep_command(path, out, 2),
        capture_output=True,
        text=True,
    )
    assert rerun.returncode == 0, rerun.stderr


def impossible_case_sweep(tmp_path):
    """A two-case sweep file at 10 m/s: duty 0.5 has a gait, duty 0.95 none."""
    path = tmp_path / "sweep.yaml"
    path.write_text("""
base:
  gait: {speed: 10.0}
  vp: {radius: 0.4}
  solver: {max_iterations: 60}
grid:
  product:
    gait.duty_factor.target: [0.5, 0.95]
""")
    return path


def test_impossible_case_is_recorded_and_the_rest_finish(tmp_path):
    path = impossible_case_sweep(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "-o", str(out), "--jobs", "1", "--quiet"]) == 1
    rows = {r["case_id"]: r for r in read_csv(out / "summary.csv")}
    assert rows["target=0.5"]["status"] == "success"
    assert rows["target=0.95"]["status"] not in ("success", "not_run")
    assert rows["target=0.95"]["message"]
    # every start tried is on record: the solved neighbour, then the built-in guess
    starts = json.loads((out / "cases" / "target=0.95" / "solution.json").read_text())["solver"][
        "starts"
    ]
    assert [s["start"] for s in starts] == ["neighbour target=0.5", "default guess"]
    assert all(s["attempts"] for s in starts)


def test_a_neighbour_far_from_this_case_is_skipped(tmp_path):
    # the paper's VPB at 6 m/s: the -0.4 m gait is no start at -0.6 m (the world-frame VP near its
    # singular placement: violation ~2e4 there against ~1.7 at the built-in guess), -0.2 m is
    path = tmp_path / "sweep.yaml"
    path.write_text("""
base:
  gait: {speed: 6.0, duty_factor: {target: 0.5}}
  vp: {radius: -0.4, frame: world}
  free: {damping: {min: 0, max: 20000}, touchdown_angle_deg: {min: 20, max: 85}}
grid:
  product:
    vp.radius: [-0.2, -0.4, -0.6]
""")
    out = tmp_path / "out"
    main(["sweep", str(path), "-o", str(out), "--jobs", "1", "--quiet"])
    def starts(case):
        return json.loads((out / "cases" / case / "solution.json").read_text())["solver"]["starts"]
    far = starts("radius=-0.6")
    assert far[0]["start"].startswith("neighbour radius=-0.4 (skipped: constraint violation")
    assert far[0]["attempts"] == [] and far[-1]["start"] == "default guess" and far[-1]["attempts"]
    near = starts("radius=-0.2")
    assert [s["start"] for s in near] == ["neighbour radius=-0.4"] and near[0]["attempts"]
    # a square NLP from its neighbour: Newton's method found the certified gait, IPOPT never ran
    solved = json.loads((out / "cases" / "radius=-0.2" / "solution.json").read_text())
    assert solved["status"] == "success" and solved["solver"]["method"] == "newton"
    assert all(a[0].endswith("(newton)") for a in near[0]["attempts"])


def _designs(out):
    return {r["case_id"]: (float(r["damping"]), float(r["touchdown_angle_deg"]))
            for r in read_csv(out / "summary.csv") if r["status"] == "success"}


def _assert_same_gaits(out, reference):
    got = _designs(out)
    assert got.keys() == reference.keys()
    for case, (damping, angle) in got.items():
        assert damping == pytest.approx(reference[case][0], rel=1e-6)
        assert angle == pytest.approx(reference[case][1], rel=1e-6)


def test_jobs_and_dask_give_the_same_gaits(serial_run, tmp_path):
    path, serial_out = serial_run
    reference = _designs(serial_out)
    for flag in (["--jobs", "2"], ["--dask", "local:2"]):
        out = tmp_path / flag[0].strip("-")
        assert main(["sweep", str(path), "-o", str(out), "--quiet", *flag]) == 0
        _assert_same_gaits(out, reference)


def test_cases_on_threads_of_one_process_run_one_at_a_time(tmp_path):
    """A Dask worker may run several tasks on threads of one process, where the cached CasADi
    solvers of one structure must not run twice at once (without the turn-taking this aborts
    the process: hence a child process): the cases take turns and all certify."""
    import subprocess

    (tmp_path / "s.yaml").write_text("""
base:
  gait: {speed: 4.0, duty_factor: {target: 0.5}}
  vp: {radius: 0.4, frame: body}
  free: {damping: {min: 0, max: 20000}, touchdown_angle_deg: {min: 20, max: 85}}
  analysis: {stability: false}
grid:
  product:
    gait.speed: [4.0, 4.5, 5.0, 5.5, 6.0]
""")
    code = f"""
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from tslip_opt.sweep_run import _schedule
from tslip_opt.sweep_spec import load_sweep
with ThreadPoolExecutor(max_workers=2) as pool:
    results = _schedule(pool, load_sweep({str(tmp_path / "s.yaml")!r}),
                        Path({str(tmp_path / "out")!r}), 2, False)
print(" ".join(r["status"] for r in results))
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "TSLIP_OPT_COMPILE": "never"})
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.split() == ["success"] * 5


def test_compare_picks_the_best_design(serial_run, tmp_path, capsys):
    _, out = serial_run
    table = compare([out], "positive_hip_work", by="gait.speed")
    rows = read_csv(out / "summary.csv")
    for speed, ranked in table["groups"].items():
        group = [r for r in rows if float(r["gait.speed"]) == speed]
        best = min(group, key=lambda r: float(r["objectives.positive_hip_work"]))
        assert ranked[0]["case_id"] == best["case_id"]
    # the paper's rule R1 at 4 m/s: a small VPB needs less hip work than a VPA
    four = [r["case_id"] for r in table["groups"][4.0]]
    assert four.index("speed=4_radius=-0.2") < four.index("speed=4_radius=0.4")
    assert main(["compare", str(out), "--objective", "peak_vertical_grf_bw", "--by", "gait.speed",
                 "-o", str(tmp_path / "c.csv")]) == 0
    assert "winner" in capsys.readouterr().out and (tmp_path / "c.csv").exists()
    assert main(["compare", str(out), "--objective", "nonsense"]) == 2


def test_concurrent_sweeps_are_refused(serial_run, capsys):
    path, out = serial_run
    (out / ".sweep.lock").write_text(str(os.getppid()))  # a live process holds the lock
    try:
        assert main(["sweep", str(path), "-o", str(out), "--jobs", "1", "--quiet"]) == 2
        assert "another sweep" in capsys.readouterr().err
    finally:
        (out / ".sweep.lock").unlink()


@pytest.mark.parametrize("text,key", [
    ("grid: {product: {gait.speed: []}}\nbase: {gait: {speed: 4}}\n", "gait.speed"),
    ("grid: {product: {gait.sped: [4]}}\nbase: {gait: {speed: 4}}\n", "sped"),
    ("grid: {product: {vp.radius: [0.1, bad]}}\nbase: {gait: {speed: 4}}\n", "vp.radius"),
    ("grid: {zip: {gait.speed: [4, 5], vp.radius: [0.1]}}\nbase: {gait: {speed: 4}}\n", "zip"),
    ("base: {gait: {speed: 4}}\n", "grid"),
])
def test_bad_sweep_files(tmp_path, capsys, text, key):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["sweep", str(path), "-o", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_shipped_paper_sweep_is_valid():
    sweep = load_sweep(ROOT / "problems" / "paper_sweep.yaml")
    assert len(sweep.cases) == 28
    for case in sweep.cases:
        assert case.problem.vp.frame == ("body" if case.problem.vp.radius > 0 else "world")
        assert case.problem.gait.duty_factor.target == 0.5


def test_a_resumed_sweep_keeps_failures_of_this_version_unless_asked(tmp_path, capsys):
    """A failure of the identical problem under this version is kept (it would only repeat),
    listed in the summary with its status, and the run still exits 1; --retry-failed, or a
    failure recorded by another version, solves it again."""
    path = impossible_case_sweep(tmp_path)
    out = tmp_path / "out"
    failed = out / "cases" / "target=0.95" / "solution.json"
    args = ["sweep", str(path), "-o", str(out), "--jobs", "1", "--quiet"]

    def run(*extra):
        stamp = failed.stat().st_mtime_ns if failed.exists() else None
        assert main(args + list(extra)) == 1
        rows = {r["case_id"]: r for r in read_csv(out / "summary.csv")}
        assert rows["target=0.5"]["status"] == "success"
        assert rows["target=0.95"]["status"] == "not_converged" and rows["target=0.95"]["message"]
        return capsys.readouterr().out, stamp != failed.stat().st_mtime_ns

    out_text, solved = run()
    assert solved and "resuming" not in out_text
    data = json.loads(failed.read_text())
    assert data["tslip_opt_version"] == "0.1.0"
    out_text, solved = run()
    assert not solved
    assert ("resuming: 1 certified and 1 failed cases kept from earlier runs (--retry-failed "
            "solves the failed again), 0 earlier results solved again, 0 new cases") in out_text
    out_text, solved = run("--retry-failed")
    assert solved
    assert "1 certified and 0 failed cases kept from earlier runs, 1 earlier results solved again" \
        in out_text
    for change in ({"tslip_opt_version": "0.0.9"}, {"status": "timeout"}):  # not kept either
        failed.write_text(json.dumps({**json.loads(failed.read_text()), **change}))
        out_text, solved = run()
        assert solved and "1 earlier results solved again" in out_text


def test_an_early_case_is_solved_again_when_a_neighbour_it_started_without_certifies():
    """A case started before its neighbours finished (``Early``): solved again when one of
    them certifies, whether it was still running then or had failed; finished for its own
    neighbours only once none of them can certify; kept when it certified itself."""
    from tslip_opt.sweep_run import Early

    early = Early()
    early.start("c", ["a", "b", "n"], finished={"a"})
    assert early.settle("c", False) == ([], [])  # no gait, but b and n may still have one
    assert early.settle("b", False) == ([], ["b"])
    assert early.settle("n", True) == (["c"], ["n"])  # solved again, from n's gait
    early.start("g", ["y"], finished=set())
    assert early.settle("y", True) == ([], ["y"])  # g was running: solved again when it fails
    assert early.settle("g", False) == (["g"], [])
    early.start("d", ["x"], finished=set())
    assert early.settle("d", False) == ([], [])
    assert early.settle("x", False) == ([], ["x", "d"])  # x had no gait either: d is finished
    early.start("h", ["z"], finished=set())
    assert early.settle("h", True) == ([], ["h"])  # certified: kept
    assert early.settle("z", True) == ([], ["z"]) and not early.pending


def test_a_case_is_taken_early_only_beyond_a_finished_neighbour(tmp_path):
    from tslip_opt.sweep_run import early_case

    sweep = load_sweep(small_sweep(tmp_path))
    cases = list(sweep.cases)
    order = continuation_order(cases)
    around = {c.case_id: neighbours(c, cases) for c in cases}
    assert early_case(order[1:], around, set()) is None  # the start: wait for the centre
    taken = early_case(order[1:], around, {order[0].case_id})
    assert taken in neighbours(order[0], cases)


def _fake_grid_run(seed: int, directory, interrupt_after=None, n=6, jobs=3, skip=False):
    """``_schedule`` on a random n x n grid with a thread pool and a fake task: a case
    certifies from the guess (15 %), or (60 %) from a certified neighbour; ``interrupt_after``
    results, a Ctrl-C; ``skip``: a case without a gait and without a certified neighbour is
    "skipped (inferred)" (``LONE``, as ``solve_or_skip`` says). Returns (results, solves per
    case, certified, the rules)."""
    import random
    import threading
    from concurrent.futures import ThreadPoolExecutor
    from types import SimpleNamespace

    from tslip_opt.statuses import Status
    from tslip_opt.sweep_run import LONE, _schedule
    from tslip_opt.sweep_spec import neighbour_map

    rng = random.Random(seed)
    cases = [SimpleNamespace(case_id=f"{i}_{j}", index=(i, j)) for i in range(n) for j in range(n)]
    around = neighbour_map(cases)
    rules = {c.case_id: (rng.random() < 0.15, rng.random() < 0.6) for c in cases}
    certified, solves, lock = set(), {}, threading.Lock()

    def task(chain, near, directory, events, finished, edges):
        out = []
        for c in chain:
            time.sleep(rng.random() * 0.001)
            with lock:
                solves[c.case_id] = solves.get(c.case_id, 0) + 1
                if interrupt_after is not None and sum(solves.values()) > interrupt_after:
                    raise KeyboardInterrupt
                guess, from_neighbour = rules[c.case_id]
                started = any(nb.case_id in certified for nb in around[c.case_id])
                ok = guess or (from_neighbour and started)
                certified.update([c.case_id] if ok else [])
            lone = not ok and not started
            failed = Status.SKIPPED if skip and lone else "infeasible"
            out.append({"case_id": c.case_id, "status": Status.SUCCESS if ok else failed,
                        LONE: lone})
        return out

    results = []
    with ThreadPoolExecutor(jobs) as pool:
        try:
            _schedule(pool, SimpleNamespace(cases=cases), directory, jobs, False, task, results)
        except KeyboardInterrupt:
            pass
    return results, solves, certified, rules, around


def test_the_scheduler_gives_every_case_one_final_result(tmp_path):
    """Early starts and their second solves (``Early`` wired into ``_schedule``): each case
    has exactly one result, its status the final one, no case is solved more than twice, some
    are solved twice, and no provisional failure is left recorded at the end."""
    from tslip_opt.statuses import Status
    from tslip_opt.sweep_run import PROVISIONAL_NAME

    twice = 0
    for seed in range(30):
        results, solves, certified, rules, _ = _fake_grid_run(seed, tmp_path)
        final = {r["case_id"]: r["status"] for r in results}
        assert sorted(final) == sorted(rules) and len(results) == len(rules), seed
        assert {k for k, v in final.items() if v == Status.SUCCESS} == certified, seed
        assert max(solves.values()) <= 2, seed
        twice += sum(v == 2 for v in solves.values())
        assert not (tmp_path / PROVISIONAL_NAME).exists(), seed
    assert twice  # early cases were solved again


def test_the_scheduler_leaves_no_skip_next_to_a_certified_gait(tmp_path):
    """A case skipped (or failed) without a certified neighbour to start from is solved again
    once one certifies (``LONE``), also when it was no early case: in the final results no
    skipped case has a certified grid neighbour, each case has one result, none more than two
    solves."""
    from tslip_opt.statuses import Status

    again = 0
    for seed in range(100):  # a neighbour certifying while a case runs: a race, seen 1 in 60
        results, solves, certified, rules, around = _fake_grid_run(seed, tmp_path, skip=True)
        final = {r["case_id"]: r["status"] for r in results}
        assert sorted(final) == sorted(rules) and len(results) == len(rules), seed
        assert {k for k, v in final.items() if v == Status.SUCCESS} == certified, seed
        skipped = [c for c, v in final.items() if v == Status.SKIPPED]
        assert not [c for c in skipped if any(nb.case_id in certified for nb in around[c])]
        assert max(solves.values()) <= 2, seed
        again += sum(v == 2 for v in solves.values())
    assert again


def test_an_interrupted_sweep_records_its_early_failures_as_provisional(tmp_path):
    """A Ctrl-C while an early case's failure may still be undone by a neighbour: the case is
    listed in provisional.json, which makes a resumed run solve it again (``resume_plan``)."""
    from tslip_opt.sweep_run import PROVISIONAL_NAME, provisional_cases

    seen = 0
    for seed in range(40):
        for stop in (10, 20, 30):
            directory = tmp_path / f"{seed}_{stop}"
            directory.mkdir()
            results, *_ = _fake_grid_run(seed, directory, interrupt_after=stop)
            listed = provisional_cases(directory)
            kept = {r["case_id"]: r["status"] for r in results}
            # a listed case failed early, or waits to be solved again (its result dropped)
            assert all(kept.get(c, "dropped") != "success" for c in listed)
            seen += bool(listed)
            assert (directory / PROVISIONAL_NAME).exists() == bool(listed)
    assert seen  # some interruption fell while an early failure was provisional


def test_a_resumed_sweep_solves_provisional_failures_again(tmp_path):
    from tslip_opt.sweep_run import PROVISIONAL_NAME, resume_plan

    sweep = load_sweep(small_sweep(tmp_path))
    case = sweep.cases[0]
    folder = tmp_path / "out" / "cases" / case.case_id
    plan = resume_plan(sweep, tmp_path / "out")
    assert plan[case.case_id] == "new"
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / PROVISIONAL_NAME).write_text(json.dumps({"cases": [case.case_id]}))
    folder.mkdir(parents=True)
    assert resume_plan(sweep, tmp_path / "out")[case.case_id] == "retry"
