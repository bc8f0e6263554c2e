"""The points' gaits computed by forked workers beside the corrector (``continuation._gaits``,
``workers``): the same branch as computed one after the other, a Ctrl-C or a dead worker
keeping what was computed (and resumed to the uninterrupted run's branch), workers that
ignore SIGINT, leave with their parent and are never left behind."""

import json
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time

import pytest

from tslip_opt.spec import load_problem, parse_problem
from tslip_opt.workers import WorkerLost, Workers

from .conftest import ROOT, progress_acting_at, slip_continue

ANGLE = "gait.touchdown_angle_deg"
TIMINGS = ("solve_time_s", "build_time_s")  # the solver's clock: what may differ


def _written(directory) -> dict:
    """Every file of a written branch by path (solution.json without the solver's timings,
    branch.json without the time it was written)."""
    out = {}
    for path in sorted(directory.rglob("*")):
        if not path.is_file():
            continue
        name = str(path.relative_to(directory))
        if path.name == "branch.json":
            out[name] = {**json.loads(path.read_text()), "written": None}
        elif path.name == "solution.json":
            data = json.loads(path.read_text())
            data["solver"] = {k: v for k, v in data["solver"].items() if k not in TIMINGS}
            if "attempts" in data["solver"]:  # the start's solve: each attempt's last entry, s
                data["solver"]["attempts"] = [a[:-1] for a in data["solver"]["attempts"]]
            out[name] = data
        else:
            out[name] = path.read_bytes()
    return out


def _no_workers_left():
    """No worker process of this one is alive (``active_children`` reaps the ended ones)."""
    return mp.active_children() == []


VPB_10 = {
    "gait": {"speed": 10.0, "duty_factor": {"target": 0.5}},
    "vp": {"radius": -0.4, "frame": "world"},
    "free": {
        "damping": {"min": 0, "max": 20000},
        "touchdown_angle_deg": {"min": 20, "max": 85},
    },
}


@pytest.mark.parametrize(
    ("case", "types"),
    [
        # the SLIP down through its stability change and fold, to a point Newton cannot solve
        (("slip", ANGLE, {"step": 0.5, "max_points": 8, "directions": ("down",)}), None),
        # a guard switch at a corner (the walk goes on with the other guard), then a fold
        (("vpb", "vp.radius", {"step": 0.02, "max_points": 9, "directions": ("down",)}), None),
        # a bound reached (the walk goes on with the damping held), ending at `to`
        (("vpa_bound", "vp.radius", {"to": 1.0, "step": 0.05, "max_points": 10}), ["bound"]),
    ],
)
def test_the_walk_on_workers_writes_the_branch_computed_one_point_after_the_other(
    case, types, tmp_path, monkeypatch
):
    import tslip_opt.continuation as cont
    from tslip_opt.branch_files import write_branch
    from tslip_opt.continuation import continue_branch

    name, key, options = case
    problem = {
        "slip": lambda: load_problem(ROOT / "problems" / "slip.yaml"),
        "vpb": lambda: parse_problem(VPB_10),
        "vpa_bound": lambda: load_problem(ROOT / "problems" / "ostrich_vpa.yaml").replace(
            {"free.damping": {"min": 0.0, "max": 2450.0}}
        ),
    }[name]()
    written, pids = {}, tmp_path / "pids"
    for jobs in (1, 2):
        with monkeypatch.context() as patch:
            patch.setattr(cont, "_gait_at", _recording_gait_at(pids))
            branch = continue_branch(problem, key, jobs=jobs, **options)
        assert _no_workers_left()
        written[jobs] = _written(write_branch(tmp_path / str(jobs), branch, problem))
    assert written[1] == written[2]
    assert set(pids.read_text().split()) - {str(os.getpid())}  # a worker computed some
    if name == "slip":  # a worker kept off its core: the walk computes its points itself
        monkeypatch.setattr(cont, "_gait_at", _slow_gait_at(0.5))
        branch = continue_branch(problem, key, jobs=2, **options)
        assert _written(write_branch(tmp_path / "slow", branch, problem)) == written[1]
    document = written[1]["branch.json"]
    special = [s["type"] for s in document["special_points"]]
    expected = {"slip": {"stability", "fold"}, "vpb": {"guard_switch", "fold"}}
    assert special == types if types else set(special) == expected[name]
    failed = [i for i, p in enumerate(document["points"]) if p["status"] != "success"]
    assert failed == ([0] if name == "slip" else [])  # the SLIP's ends at a failed Newton


def _recording_gait_at(pids):
    """``continuation._gait_at`` that appends the computing process's id to the file ``pids``."""
    import tslip_opt.continuation as cont

    made = cont._gait_at

    def gait_at(*args, **kwargs):
        with open(pids, "a") as out:
            out.write(f"{os.getpid()}\n")
        return made(*args, **kwargs)

    return gait_at


def _slow_gait_at(seconds: float):
    """``continuation._gait_at`` that takes ``seconds`` longer in a worker."""
    import tslip_opt.continuation as cont

    made, parent = cont._gait_at, os.getpid()

    def gait_at(*args, **kwargs):
        if os.getpid() != parent:
            time.sleep(seconds)
        return made(*args, **kwargs)

    return gait_at


def _kill_workers():
    """SIGKILL this process's workers, and wait until they are gone (a niced one exits late):
    a worker dying mid-branch."""
    for child in mp.active_children():
        os.kill(child.pid, signal.SIGKILL)
        child.join()


def test_a_dead_worker_ends_the_run_keeping_its_points_and_the_run_again_resumes_it(
    tmp_path, monkeypatch, capsys
):
    """A worker killed mid-branch: the CLI says so and exits 1 with the points computed before
    it written, no worker left; the same command again goes on from there, as after a Ctrl-C,
    to the end and the special point of the run without the death."""
    from tslip_opt import cli
    from tslip_opt.continuation import WORKER_LOST

    command = slip_continue("58", "0.05", "--quiet", "--jobs", "2")
    assert cli.main([*command, "-o", str(tmp_path / "whole")]) == 0
    whole = json.loads((tmp_path / "whole" / "branch.json").read_text())
    made = cli._branch_progress
    monkeypatch.setattr(cli, "_branch_progress", progress_acting_at(made, 2, _kill_workers))
    assert cli.main([*command, "-o", str(tmp_path / "cut")]) == cli.EXIT_FAILED
    assert "worker process" in capsys.readouterr().err and _no_workers_left()
    cut = json.loads((tmp_path / "cut" / "branch.json").read_text())
    assert cut["ends"] == {"up": WORKER_LOST} and 3 <= len(cut["points"]) < len(whole["points"])
    assert all(p["status"] == "success" for p in cut["points"])
    monkeypatch.setattr(cli, "_branch_progress", made)
    assert cli.main([*command, "-o", str(tmp_path / "cut")]) == 0
    resumed = json.loads((tmp_path / "cut" / "branch.json").read_text())
    assert resumed["points"][: len(cut["points"])] == cut["points"]
    assert resumed["ends"] == whole["ends"] and whole["ends"]["up"].startswith("reached")
    assert all(p["status"] == "success" for p in resumed["points"])
    specials = [resumed["special_points"], whole["special_points"]]
    assert [[s["type"] for s in each] for each in specials] == [["stability"]] * 2
    assert specials[0][0]["parameter"] == pytest.approx(specials[1][0]["parameter"], abs=1e-6)


def test_ctrl_c_keeps_the_points_computed_and_leaves_no_worker():
    """A Ctrl-C at the third point: the branch keeps the points committed before it (those
    computed ahead by the workers are dropped), the same with and without workers."""
    from tslip_opt.continuation import INTERRUPTED, continue_branch

    slip = load_problem(ROOT / "problems" / "slip.yaml")
    kept = {}
    for jobs in (1, 2):
        seen = []

        def interrupt_at_the_third(point, seen=seen):
            seen.append(point.parameter)
            if len(seen) == 3:
                raise KeyboardInterrupt

        branch = continue_branch(
            slip,
            ANGLE,
            step=0.5,
            max_points=10,
            directions=("up",),
            progress=interrupt_at_the_third,
            jobs=jobs,
        )
        assert branch.ends == {"up": INTERRUPTED} and _no_workers_left()
        kept[jobs] = [p.parameter for p in branch.points]
        assert kept[jobs][1:4] == seen
    assert kept[1] == kept[2]


def _pid(_=None) -> int:
    return os.getpid()


def _fail(message: str):
    raise ValueError(message)


def test_a_worker_ignores_ctrl_c_and_hands_back_its_exceptions():
    with Workers(_pid, 1) as workers:
        pid = workers.result(workers.submit())
        assert pid != os.getpid()
        os.kill(pid, signal.SIGINT)
        time.sleep(0.1)
        assert workers.result(workers.submit()) == pid
    assert _no_workers_left()
    with Workers(_fail, 1) as workers, pytest.raises(ValueError, match="bad gait"):
        workers.result(workers.submit("bad gait"))


def _niceness(_=None) -> int:
    return os.getpriority(os.PRIO_PROCESS, 0)


def test_a_worker_runs_at_the_lowest_priority_and_an_abandoned_call_is_dropped():
    with Workers(_niceness, 1) as workers:
        assert workers.result(workers.submit()) == min(19, _niceness() + 19)
    with Workers(time.sleep, 1) as workers:
        first = workers.submit(0.2)
        workers.abandon(first)
        second = workers.submit(0.0)  # after the first, on the same worker
        assert workers.result(second) is None and not workers.ready(first)


def test_a_result_is_seen_arrived_without_waiting_for_it():
    with Workers(time.sleep, 1) as workers:
        ticket = workers.submit(0.3)
        assert not workers.ready(ticket)  # at once: still sleeping
        deadline = time.monotonic() + 30
        while not workers.ready(ticket) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert workers.ready(ticket) and workers.result(ticket) is None


def test_a_killed_worker_is_reported_not_waited_for():
    with Workers(_pid, 2) as workers:
        pids = {workers.result(t) for t in [workers.submit() for _ in range(4)]}
        assert len(pids) == 2 and os.getpid() not in pids
        os.kill(min(pids), signal.SIGKILL)
        with pytest.raises(WorkerLost, match="exit code -9"):
            for ticket in [workers.submit() for _ in range(4)]:
                workers.result(ticket)
    assert _no_workers_left()


def test_a_worker_leaves_when_its_parent_is_gone():
    """A parent that ends without closing its workers (killed): they see it and exit."""
    code = (
        "import os, sys; sys.path.insert(0, sys.argv[1]);"
        "from tslip_opt.workers import Workers;"
        "w = Workers(os.getpid, 2); print(w.result(w.submit()), flush=True); os._exit(0)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(ROOT)],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    pid = int(out.stdout)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and _alive(pid):
        time.sleep(0.1)
    assert not _alive(pid)


def _alive(pid: int) -> bool:
    """Is the process ``pid`` running (not gone, not a zombie)?"""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_jobs_default_to_the_usable_cores_and_a_bad_value_is_a_one_line_error(monkeypatch, capsys):
    import tslip_opt.continuation as cont
    from tslip_opt.cli import main
    from tslip_opt.errors import SpecError

    monkeypatch.setattr(cont, "usable_cores", lambda: 1)  # one core: one after the other
    assert cont.point_jobs(None) == 1 and cont.point_jobs(3) == 3
    with pytest.raises(SpecError, match="`jobs` = 0: must be a whole number of at least 1"):
        cont.point_jobs(0)
    problem = str(ROOT / "problems" / "slip.yaml")
    assert main(["continue", problem, "--parameter", ANGLE, "--jobs", "0", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`--jobs` = 0: must be at least 1" in err[0]
    sweep = str(ROOT / "problems" / "paper_sweep.yaml")  # the sweep names its option alike
    assert main(["sweep", sweep, "--jobs", "-1", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`--jobs` = -1: must be at least 1" in err[0]
