"""Saved results travel: read, shown, compared, reported and exported without CasADi."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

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
    for run in (shown, report, compared):
        loaded = run.stdout.rsplit("loaded modules:", 1)[1].split()
        assert not {"tslip_opt.model", "tslip_opt.solve", "tslip_opt.transcription"} & set(loaded)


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

