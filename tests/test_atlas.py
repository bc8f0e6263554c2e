"""The design atlas (issue 22): the shipped atlas sweep, the columnar sweep table (written,
read back, resumed, ranked), the atlas maps, and a sweep on a Dask scheduler with two workers
started as separate processes (the multi-machine run of docs/guide/dask.md)."""

import re
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from tslip_opt.atlas_figures import atlas_axes, atlas_figures, grid_values
from tslip_opt.cli import main
from tslip_opt.errors import SpecError
from tslip_opt.figures import Figures
from tslip_opt.ranking import compare
from tslip_opt.results import case_directory, is_sweep, read_sweep_rows
from tslip_opt.statuses import Status
from tslip_opt.sweep_spec import load_sweep
from tslip_opt.sweep_summary import case_row
from tslip_opt.table_file import read_table, table_bytes

ROOT = Path(__file__).resolve().parents[1]


def test_shipped_atlas_is_the_issue_grid():
    """40 speeds 3-12 m/s x 50 radii -0.6..+0.6 m; VPB (r < 0) world frame, VPA body frame."""
    sweep = load_sweep(ROOT / "problems" / "atlas.yaml")
    speeds = sorted({c.values["gait.speed"] for c in sweep.cases})
    radii = sorted({c.values["vp.radius"] for c in sweep.cases})
    assert len(sweep.cases) == 2000 and len(speeds) == 40 and len(radii) == 50
    assert (speeds[0], speeds[-1], radii[0], radii[-1]) == (3, 12, -0.6, 0.6)
    assert np.allclose(np.diff(speeds), 9 / 39, atol=1e-4)
    assert np.allclose(np.diff(radii), 1.2 / 49, atol=1e-4)
    for case in sweep.cases:
        assert case.problem.vp.frame == ("world" if case.values["vp.radius"] < 0 else "body")
    assert sweep.spec.output.table == "npz" and sweep.spec.output.case_files == "certified"


def test_table_round_trip_keeps_every_kind(tmp_path):
    rows = [
        {"case_id": "a", "x": 1.5, "n": 3, "ok": True, "s": "left", "mixed": 1.0},
        {"case_id": "b", "x": None, "ok": False, "mixed": "text"},
        {"case_id": "c", "n": 7, "s": "right", "mixed": None},
    ]
    (tmp_path / "table.npz").write_bytes(table_bytes(rows))
    back = read_table(tmp_path / "table.npz")
    assert back == [{k: v for k, v in row.items() if v is not None} for row in rows]
    assert isinstance(back[0]["n"], int) and isinstance(back[0]["ok"], bool)
    with np.load(tmp_path / "table.npz") as f:  # numpy alone reads the columns
        assert f["x"][0] == 1.5 and np.isnan(f["x"][1])


@pytest.mark.parametrize(
    "section, value, message",
    [
        ("output", {"table": "parquet"}, '`output.table` = "parquet"'),
        ("output", {"case_files": "certified"}, "needs `output.table: npz`"),
        ("output", {"case_files": "some"}, "`output.case_files`"),
        ("skips", {"infer": "maybe"}, "`skips.infer`"),
        ("skips", {"audit_fraction": 1.5}, "`skips.audit_fraction` = 1.5"),
        ("skips", {"audit": 0.1}, "skips.audit"),
    ],
)
def test_bad_output_and_skip_keys_are_one_line_errors(tmp_path, section, value, message):
    path = tmp_path / "bad.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "base": str(ROOT / "problems" / "ostrich_vpa.yaml"),
                "grid": {"product": {"gait.speed": [4.0]}},
                section: value,
            }
        )
    )
    with pytest.raises(SpecError, match=re.escape(message)) as err:
        load_sweep(path)
    assert "\n" not in str(err.value)


def tiny_sweep(tmp_path, radii, speed=8.0) -> Path:
    """The paper grid's problem at one speed and ``radii`` (VPB -0.6 m has no gait at 8 m/s
    on the paper grid), written as a table with files for the certified cases only."""
    data = yaml.safe_load((ROOT / "problems" / "paper_sweep.yaml").read_text())
    data["base"]["analysis"] = {"stability": False}
    data["grid"]["product"] = {"gait.speed": [speed], "vp.radius": radii}
    data["output"] = {"directory": str(tmp_path / "out"), "table": "npz", "case_files": "certified"}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def table_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("table")
    path = tiny_sweep(tmp, [-0.6, -0.4])
    assert main(["sweep", str(path), "--jobs", "1", "--quiet"]) == 1  # one case has no gait
    return path, tmp / "out"


def test_table_sweep_keeps_files_of_certified_gaits_only(table_run):
    path, out = table_run
    assert is_sweep(out) and not (out / "summary.json").exists()
    rows = {r["case_id"]: r for r in read_sweep_rows(out)}
    ok, failed = rows["speed=8_radius=-0.4"], rows["speed=8_radius=-0.6"]
    assert ok["status"] == Status.SUCCESS and failed["status"] != Status.SUCCESS
    assert failed["message"] and failed["problem_digest"]
    assert (case_directory(out, ok["case_id"]) / "solution.json").exists()
    assert not case_directory(out, failed["case_id"]).exists()
    # the table's row is the case file's row: the gait's own numbers
    import json

    data = json.loads((case_directory(out, ok["case_id"]) / "solution.json").read_text())
    assert ok["cost_of_transport.positive"] == data["cost_of_transport"]["positive"]
    assert ok["metrics.duty_factor"] == pytest.approx(0.5, abs=1e-6)
    # made by the worker from the document in memory, it equals the row read from the file
    case = next(c for c in load_sweep(path).cases if c.case_id == ok["case_id"])
    from_file = case_row(case, out)
    assert {k: v for k, v in ok.items() if k in from_file} == from_file


def test_compare_reads_the_table(table_run):
    _, out = table_run
    table = compare([out], "positive_hip_work", by="gait.speed")
    assert [r["case_id"] for r in table["groups"][8.0]] == ["speed=8_radius=-0.4"]
    assert [r["case_id"] for r in table["failed"]] == ["speed=8_radius=-0.6"]


def test_resumed_table_sweep_keeps_its_failure_without_files(table_run, capsys, monkeypatch):
    import tslip_opt.api

    def no_solve(*args, **kwargs):
        raise AssertionError("a resumed sweep solved a case again")

    path, out = table_run
    before = read_sweep_rows(out)
    monkeypatch.setattr(tslip_opt.api, "solve", no_solve)  # nothing is solved again
    assert main(["sweep", str(path), "--jobs", "1", "--quiet"]) == 1
    assert "1 certified and 1 failed cases kept" in capsys.readouterr().out
    after = read_sweep_rows(out)
    assert [(r["case_id"], r["status"]) for r in after] == [
        (r["case_id"], r["status"]) for r in before
    ]


def test_atlas_maps_put_each_case_in_its_cell(tmp_path):
    rows = [
        {
            "case_id": f"{s}_{r}",
            "grid.gait.speed": s,
            "grid.vp.radius": r,
            "status": Status.SUCCESS if r > 0 else "not_converged",
            "cost_of_transport.positive": 0.1 * s + r,
            "metrics.peak_vertical_grf_bw": 3.0,
        }
        for s in (4.0, 6.0, 8.0)
        for r in (-0.2, 0.2)
    ]
    axes = atlas_axes(rows)
    assert axes == ("grid.gait.speed", "grid.vp.radius")
    assert atlas_axes([r for r in rows if r["grid.gait.speed"] == 4.0]) is None  # 1-D
    xs, ys, grid = grid_values(rows, axes, lambda r: r["cost_of_transport.positive"])
    assert list(xs) == [4.0, 6.0, 8.0] and list(ys) == [-0.2, 0.2]
    assert grid[1, 2] == pytest.approx(0.1 * 8.0 + 0.2)
    figs = Figures(tmp_path / "report.html")
    atlas_figures(rows, figs)
    assert [item["name"] for item in figs.items] == ["atlas"]
    # cells drawn: every case in the existence map, the 3 certified in the value maps
    assert sorted(figs.items[0]["series"].values()) == [3, 3, 6]
    assert (tmp_path / figs.items[0]["file"]).stat().st_size > 10_000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_sweep_on_a_dask_scheduler_with_two_worker_processes(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes (as on two machines), then
    ``tslip-opt sweep --dask tcp://HOST:PORT``: every case solved on the workers."""
    distributed = pytest.importorskip("distributed")
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        pytest.skip("no `dask` command")
    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = [
        subprocess.Popen(
            [
                dask,
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                address.rsplit(":", 1)[1],
                "--no-dashboard",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        procs += [
            subprocess.Popen(
                [dask, "worker", address, "--nthreads", "1", "--no-dashboard", "--name", f"w{i}"],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            for i in range(2)
        ]
        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=30)
        path = tiny_sweep(tmp_path, [-0.4, -0.2, 0.2])
        assert main(["sweep", str(path), "--dask", address, "--quiet"]) == 0
        rows = read_sweep_rows(tmp_path / "out")
        assert [r["status"] for r in rows] == [Status.SUCCESS] * 3
        assert all(r["problem_digest"] for r in rows)
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=20)


def test_benchmark_subset_spans_the_whole_atlas(tmp_path):
    """``benchmarks/atlas.py``'s 500-case subset: every 2nd speed and radius, ends kept."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from atlas import subset_sweep

    sweep = load_sweep(subset_sweep(2, tmp_path, stability=False, quick=False))
    speeds = sorted({c.values["gait.speed"] for c in sweep.cases})
    radii = sorted({c.values["vp.radius"] for c in sweep.cases})
    assert (len(speeds), len(radii), len(sweep.cases)) == (20, 25, 500)
    assert speeds[0] == 3 and radii[0] == -0.6 and max(speeds) > 11.5 and max(radii) > 0.55
    assert not any(c.problem.analysis.stability for c in sweep.cases)


def test_an_interrupted_table_sweep_keeps_the_rows_computed(tmp_path, monkeypatch):
    """A Ctrl-C after the first case: the table holds its row, the other case is not run."""
    import tslip_opt.sweep_run as sweep_run
    from tslip_opt.sweep_run import run_sweep

    solve, calls = sweep_run.solve_case, []

    def solve_then_interrupt(case, directory, starts):
        calls.append(case.case_id)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return solve(case, directory, starts)

    monkeypatch.setattr(sweep_run, "solve_case", solve_then_interrupt)
    sweep = load_sweep(tiny_sweep(tmp_path, [-0.4, -0.2]))
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, tmp_path / "out", jobs=1, progress=False)
    rows = {r["case_id"]: r["status"] for r in read_sweep_rows(tmp_path / "out")}
    assert rows == {calls[0]: Status.SUCCESS, calls[1]: "not_run"}


def test_case_files_of_a_sweep_are_written_without_fsync(tmp_path, monkeypatch):
    """``files.unsynced`` (a sweep's chains): atomic renames without the fsyncs, else synced."""
    import os

    from tslip_opt.files import atomic_write, unsynced

    synced = []
    monkeypatch.setattr(os, "fsync", lambda fd: synced.append(fd))
    with unsynced():
        atomic_write(tmp_path / "case.json", b"{}")
    assert synced == [] and (tmp_path / "case.json").read_bytes() == b"{}"
    atomic_write(tmp_path / "table.npz", b"x")
    assert len(synced) == 1


def test_a_wandering_restoration_phase_ends_early_and_says_so():
    """An atlas case without a gait (3.92 m/s, VP -55 cm) where IPOPT's restoration phase from
    the built-in guess, leg-length guard, wanders (constraint violation growing to 1e2) instead
    of converging to a point of local infeasibility: it ends after MAX_RESTORATION_ITERATIONS
    successive iterations, not after solver.max_iterations (1000, 2.3 s compiled), with a status
    that says so; it did not converge."""
    from tslip_opt import solver as sv

    sweep = load_sweep(ROOT / "problems" / "atlas.yaml")
    case = next(c for c in sweep.cases if c.case_id == "speed=3.9231_radius=-0.551")
    raw = sv.solve_nlp(case.problem, "leg_length", sv.default_iterate(case.problem))
    assert not raw.converged
    assert raw.ipopt_status == (
        f"Maximum_Iterations_Exceeded (restoration phase: {sv.MAX_RESTORATION_ITERATIONS} "
        f"successive iterations)"
    )
    assert sv.MAX_RESTORATION_ITERATIONS < raw.iterations < 2 * sv.MAX_RESTORATION_ITERATIONS


def test_the_parents_rows_share_one_string_per_column():
    """Rows reaching the sweep's process (unpickled from workers: each with its own column
    names) keep one string per column (``RowSink``), with the rows' contents unchanged."""
    import pickle

    from tslip_opt.sweep_table import RowSink

    row = {"case_id": "a", "metrics.duty_factor": 0.5, "status": "success"}
    sink = RowSink()
    for _ in range(2):
        sink.append(pickle.loads(pickle.dumps({"case_id": "a", "row": row})))
    first, second = (list(r["row"]) for r in sink)
    assert all(a is b for a, b in zip(first, second))
    assert sink[0]["row"] == sink[1]["row"] == row
    sink.append({"case_id": "b", "status": "error"})  # a result without a row is kept as it is
    assert sink[-1] == {"case_id": "b", "status": "error"}
