"""Saved results travel: read, shown, compared, reported and exported without CasADi."""
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import loadmat

from tslip_opt import conventions as cv
from tslip_opt.cli import main
from tslip_opt.results import LABEL_KEYS, load

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def solution_dir(tmp_path_factory):
    """The shipped ostrich VPA problem, solved once by the CLI."""
    out = tmp_path_factory.mktemp("solution") / "ostrich_vpa"
    assert main(["solve", str(ROOT / "problems" / "ostrich_vpa.yaml"), "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    """A two-case sweep over speed of the ostrich VPA problem."""
    tmp = tmp_path_factory.mktemp("sweep")
    path = tmp / "sweep.yaml"
    path.write_text(f"base: {ROOT / 'problems' / 'ostrich_vpa.yaml'}\n"
                    "grid: {product: {gait.speed: [4.0, 5.0]}}\n")
    assert main(["sweep", str(path), "-o", str(tmp / "out"), "--jobs", "1", "--quiet"]) == 0
    return tmp / "out"


BLOCKED = """
import sys
sys.modules["casadi"] = None  # `import casadi` now raises ImportError
from tslip_opt.cli import main
code = main(sys.argv[1:])
loaded = sorted(m for m in sys.modules if m.startswith("tslip_opt."))
print("loaded modules:", " ".join(loaded))
sys.exit(code)
"""


def run_blocked(*argv):
    """The CLI in a fresh interpreter where importing CasADi fails."""
    return subprocess.run([sys.executable, "-c", BLOCKED, *map(str, argv)], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)


def test_results_commands_run_without_casadi(solution_dir, sweep_dir, tmp_path):
    shown = run_blocked("show", solution_dir)
    assert shown.returncode == 0, shown.stderr
    assert "certificate       passed" in shown.stdout
    assert json.loads(run_blocked("show", solution_dir, "--json").stdout.split("loaded")[0])[
        "status"] == "success"
    for directory in (solution_dir, sweep_dir):
        report = run_blocked("report", directory, "-o", tmp_path / directory.name / "r.html",
                             "--quiet")
        assert report.returncode == 0, report.stderr
        assert (tmp_path / directory.name / "r.html").stat().st_size > 10_000
    compared = run_blocked("compare", sweep_dir, solution_dir, "--objective", "positive_hip_work",
                           "--by", "gait.speed", "-o", tmp_path / "compare.csv")
    assert compared.returncode == 0, compared.stderr
    assert "winner (grid)" in compared.stdout and (tmp_path / "compare.csv").exists()
    exported = run_blocked("export", sweep_dir, "--format", "mat", "-o", tmp_path / "sweep.mat")
    assert exported.returncode == 0, exported.stderr
    for run in (shown, report, compared, exported):
        loaded = run.stdout.rsplit("loaded modules:", 1)[1].split()
        assert not {"tslip_opt.model", "tslip_opt.solver", "tslip_opt.transcription"} & set(loaded)


def test_casadi_block_is_effective(tmp_path):
    """The same environment cannot solve: the commands above really ran without CasADi."""
    solved = run_blocked("solve", ROOT / "problems" / "ostrich_vpa.yaml", "-o", tmp_path)
    assert solved.returncode != 0 and "casadi" in solved.stderr.lower()


def test_trajectory_file_is_labelled(solution_dir):
    with np.load(solution_dir / "trajectory.npz") as f:
        arrays = {k: f[k] for k in f.files}
    columns = json.loads(str(arrays["columns"]))
    data = {k: v for k, v in arrays.items() if k not in LABEL_KEYS}
    assert {"t", "phase", "state", "trunk_angle_deg", "grf"} <= set(data) == set(columns)
    for key, values in data.items():
        assert len(columns[key]) == (values.shape[1] if values.ndim == 2 else 1), key
    assert list(arrays["state_columns"]) == ["x", "y", "pitch", "vx", "vy", "pitch_rate"]
    assert arrays["state_units"][2] == "rad" and columns["state"][2] == ["pitch", "rad"]
    np.testing.assert_allclose(cv.pitch_to_trunk_deg(data["state"][:, 2]), data["trunk_angle_deg"])
    assert list(arrays["phase_names"]) == ["compression", "decompression", "flight"]
    assert set(np.unique(data["phase"])) == {0, 1, 2}
    assert set(load(solution_dir).trajectory) == set(data)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def check_csv(path, trajectory):
    """A trajectory CSV holds exactly the trajectory's numbers, units in the header."""
    rows = read_csv(path)
    assert len(rows) == len(trajectory["t"])
    for header, values in (("t_s", trajectory["t"]), ("x_m", trajectory["state"][:, 0]),
                           ("pitch_rad", trajectory["state"][:, 2]),
                           ("vx_m_s", trajectory["state"][:, 3]),
                           ("trunk_angle_deg", trajectory["trunk_angle_deg"]),
                           ("hip_torque_N_m", trajectory["hip_torque"]),
                           ("grf_y_N", trajectory["grf"][:, 1])):
        np.testing.assert_array_equal([float(r[header]) for r in rows], values, err_msg=header)
    names = ("compression", "decompression", "flight")
    assert [r["phase_name"] for r in rows] == [names[p] for p in trajectory["phase"]]


def test_export_of_a_solution_reads_back(solution_dir, tmp_path):
    trajectory = load(solution_dir).trajectory
    for fmt in ("csv", "mat", "npz"):
        assert main(["export", str(solution_dir), "--format", fmt,
                     "-o", str(tmp_path / f"out.{fmt}")]) == 0
    check_csv(tmp_path / "out.csv", trajectory)
    mat = loadmat(tmp_path / "out.mat")
    np.testing.assert_array_equal(mat["state"], trajectory["state"])
    np.testing.assert_array_equal(mat["t"].ravel(), trajectory["t"])
    assert [c.item() for c in mat["state_columns"].ravel()][2] == "pitch"
    assert mat["summary"]["gait_speed"].item().item() == 4.0
    with np.load(tmp_path / "out.npz") as f:
        np.testing.assert_array_equal(f["grf"], trajectory["grf"])
        assert list(f["phase_names"]) == ["compression", "decompression", "flight"]


def test_export_of_a_sweep_reads_back(sweep_dir, tmp_path):
    trajectories = {case.name: load(case).trajectory for case in (sweep_dir / "cases").iterdir()}
    assert len(trajectories) == 2
    assert main(["export", str(sweep_dir), "--format", "csv", "-o", str(tmp_path / "csv")]) == 0
    summary = read_csv(tmp_path / "csv" / "summary.csv")
    assert sorted(r["case_id"] for r in summary) == sorted(trajectories)
    for case_id, trajectory in trajectories.items():
        check_csv(tmp_path / "csv" / "cases" / f"{case_id}.csv", trajectory)
    assert main(["export", str(sweep_dir), "--format", "mat", "-o", str(tmp_path / "s.mat")]) == 0
    mat = loadmat(tmp_path / "s.mat")
    for struct in mat["cases"].ravel():
        trajectory = trajectories[struct["case_id"].item().item()]
        np.testing.assert_array_equal(struct["state"].item(), trajectory["state"])
    speeds = mat["summary"]["gait_speed"].item().ravel()
    assert sorted(speeds) == [4.0, 5.0]
    assert main(["export", str(sweep_dir), "--format", "npz", "-o", str(tmp_path / "s.npz")]) == 0
    with np.load(tmp_path / "s.npz") as f:
        assert sorted(f["case_ids"]) == sorted(trajectories)
        for case_id, trajectory in trajectories.items():
            np.testing.assert_array_equal(f[f"{case_id}/hip_power"], trajectory["hip_power"])
        assert len(json.loads(str(f["summary"]))) == 2


def test_export_without_a_trajectory_is_bad_input(solution_dir, tmp_path, capsys):
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "solution.json").write_text((solution_dir / "solution.json").read_text())
    assert main(["export", str(bare), "--format", "csv"]) == 2
    assert "no trajectory to export" in capsys.readouterr().err


def test_a_trajectory_file_without_labels_still_loads_and_exports(solution_dir, tmp_path):
    """Files written before the labels: the same arrays, and the export labels them."""
    old = tmp_path / "old"
    old.mkdir()
    (old / "solution.json").write_text((solution_dir / "solution.json").read_text())
    trajectory = load(solution_dir).trajectory
    np.savez(old / "trajectory.npz", **trajectory)
    assert set(load(old).trajectory) == set(trajectory)
    assert main(["export", str(old), "--format", "npz", "-o", str(tmp_path / "old.npz")]) == 0
    with np.load(tmp_path / "old.npz") as f:
        assert list(f["state_units"]) == ["m", "m", "rad", "m/s", "m/s", "rad/s"]
        np.testing.assert_array_equal(f["state"], trajectory["state"])


@pytest.mark.parametrize("text", ["{not json", '{"cases": 3}', '{"cases": [{"closed_loop.x": 1}]}'])
def test_a_corrupt_robustness_file_is_a_one_line_error(tmp_path, text):
    """``compare`` and the sweep report read a sweep's robustness.json through one reader: a
    corrupt one is a SpecError naming the file, not a traceback."""
    from tslip_opt.errors import SpecError
    from tslip_opt.ranking import compare

    (tmp_path / "summary.json").write_text(json.dumps({"cases": [{"case_id": "a"}]}))
    (tmp_path / "robustness.json").write_text(text)
    with pytest.raises(SpecError, match="robustness.json"):
        compare([tmp_path], "closed_loop.step_down_m", maximize=True)


PREVIOUS = Path(__file__).parent / "data" / "previous_writer"  # see tests/test_analysis.py


def _same_trajectory(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key]), key
        assert a[key].flags.f_contiguous == b[key].flags.f_contiguous, key


def _npz_arrays(path) -> dict:
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def test_rewritten_files_load_as_the_previous_writer_wrote_them(tmp_path):
    """solution.json and trajectory.npz written now (json's C encoder) from what the previous
    writer (json.dumps with indent) wrote load to the same document and the same arrays,
    labels included."""
    import zipfile

    from tslip_opt.solution import write_solution

    saved = load(PREVIOUS / "ostrich_vpa")
    write_solution(tmp_path, saved)  # a solution read back writes its document as read
    again = load(tmp_path)
    assert again.data == saved.data
    _same_trajectory(_npz_arrays(tmp_path / "trajectory.npz"),
                     _npz_arrays(PREVIOUS / "ostrich_vpa" / "trajectory.npz"))
    with zipfile.ZipFile(tmp_path / "trajectory.npz") as archive:
        assert archive.testzip() is None  # every member's CRC checks


def test_a_fresh_gait_is_written_as_the_previous_writer_wrote_it(solved, tmp_path):
    """A solved gait (NumPy scalars and arrays in its records) written now and by the previous
    writer, reproduced here, loads to the same document and trajectory."""
    from tslip_opt.files import jsonable
    from tslip_opt.results import trajectory_labels
    from tslip_opt.solution import write_solution

    sol = solved["vpb_6"]
    write_solution(tmp_path / "now", sol)
    before = tmp_path / "before"
    before.mkdir()
    text = json.dumps(jsonable(sol.to_dict()), indent=2, allow_nan=False)
    (before / "solution.json").write_text(text)
    np.savez(before / "trajectory.npz", **sol.trajectory, **trajectory_labels(sol.trajectory))
    now, then = load(tmp_path / "now"), load(before)
    assert now.data == then.data
    _same_trajectory(now.trajectory, then.trajectory)
    _same_trajectory(_npz_arrays(tmp_path / "now" / "trajectory.npz"),
                     _npz_arrays(before / "trajectory.npz"))


def test_json_text_is_the_json_of_thejsonable_document():
    """NaN and inf as null, NumPy scalars and arrays as numbers and lists, any keys; the top two
    levels one entry a line, deeper levels on one line."""
    from tslip_opt.files import json_text, jsonable
    from tslip_opt.statuses import Status

    doc = {
        "status": Status.SUCCESS,
        "section": {"x": np.float64(1.5), "nan": np.nan, "inf": -np.inf, "n": np.int64(3),
                    "flag": np.bool_(True), "deep": {"a": [1, 2], "b": None}},
        "array": np.array([[1.0, np.nan], [2.0, 3.0]]),
        "records": [{"a": np.float32(0.25)}, {"b": (1, 2)}],
        "keys": {1: "one", 2.5: "two and a half"},
        "text": "é \u2028 \"quoted\"",
        "empty": {},
    }
    text = json_text(doc)
    assert json.loads(text) == json.loads(json.dumps(jsonable(doc), allow_nan=False))
    lines = text.splitlines()
    assert '  "status": "success",' in lines and '    "x": 1.5,' in lines
    assert '    "deep": {"a": [1, 2], "b": null}' in lines
    assert '    {"a": 0.25},' in lines and '  "array": [[1.0, null], [2.0, 3.0]],' in lines
    assert json.loads(json_text([])) == [] and json_text(np.float64(2.0)) == "2.0"
    with pytest.raises(TypeError):
        json_text({"path": Path("x")})
