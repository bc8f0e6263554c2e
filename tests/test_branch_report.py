"""The bifurcation diagram of a continued branch in `tslip-opt report`: solid where the gaits are
stable, dashed where not, special points marked and labelled; drawn from branch.json alone."""

import json

import numpy as np
import pytest

from tslip_opt.branch_report import diagram, drawn_measures, segments
from tslip_opt.cli import main

from .test_results import run_blocked

# spectral radii along the branch: stable, then unstable past the located change (point 2)
RADII = [0.6, 0.8, 1.0, 1.4, 1.9]


def _branch() -> dict:
    points = [
        {
            "parameter": 50.0 + i,
            "status": "success",
            "special": None,
            "design": {"damping": 1000.0 + 10 * i**2, "touchdown_angle_deg": 50.0 + i},
            "spectral_radius": r,
            "duty_factor": 0.5,
            "hip_cot_positive": 0.1 * i,
            "takeoff_condition": "leg_length",
            "held": None,
        }
        for i, r in enumerate(RADII)
    ]
    points[2]["special"], points[4]["special"] = "stability", "fold"
    points.append(
        {
            **points[4],
            "parameter": 53.0,
            "status": "not_converged",
            "spectral_radius": None,
            "special": None,
        }
    )
    special = [
        {"type": "stability", "parameter": 52.0, "index": 2, "note": "through +1"},
        {"type": "fold", "parameter": 54.0, "index": 4, "note": None},
    ]
    return {
        "parameter": "gait.touchdown_angle_deg",
        "points": points,
        "special_points": special,
        "ends": {"up": "a reason"},
    }


def test_stable_segments_are_solid_unstable_dashed_and_failures_left_out():
    runs = segments(_branch()["points"], "damping")
    stable_x = [x for x in runs["stable"][0] if np.isfinite(x)]
    unstable_x = [x for x in runs["unstable"][0] if np.isfinite(x)]
    assert stable_x == [50.0, 51.0, 51.0, 52.0] and unstable_x == [52.0, 53.0, 53.0, 54.0]
    assert runs["unknown"] == ([], [])  # the failed point joins no segment
    fig = diagram(_branch(), "damping")
    ax = fig.axes[0]
    styles = {line.get_label(): line.get_linestyle() for line in ax.get_lines()}
    assert styles["stable"] == "-" and styles["unstable"] == "--"
    assert styles["not certified"] == "None"  # markers only
    labels = sorted(t.get_text() for t in ax.texts)
    assert labels == ["fold", "stability"]
    assert ax.get_ylabel() == "damping (N s/m^2)" and ax.get_xlabel() == "gait.touchdown_angle_deg"


def test_constant_measures_get_no_diagram():
    assert drawn_measures(_branch()) == [
        "damping",
        "touchdown_angle_deg",
        "hip_cot_positive",
        "spectral_radius",
    ]  # the duty factor is held at 0.5


def test_report_of_a_branch_directory_draws_its_diagrams_without_casadi(tmp_path):
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "branch.json").write_text(json.dumps(_branch()))
    out = tmp_path / "r.html"
    run = run_blocked("report", tmp_path / "b", "-o", out)
    assert run.returncode == 0, run.stderr
    manifest = json.loads((tmp_path / "r_files" / "figures.json").read_text())
    names = [f["name"] for f in manifest["figures"]]
    assert names == [
        "branch_damping",
        "branch_touchdown_angle_deg",
        "branch_hip_cot_positive",
        "branch_spectral_radius",
    ]
    series = {k.rsplit(": ", 1)[1]: n for k, n in manifest["figures"][0]["series"].items()}
    assert series["stable"] == 4 and series["unstable"] == 4 and series["not certified"] == 1
    page = out.with_suffix(".md").read_text()
    assert "## Special points" in page and "| fold | 54 |" in page


def test_corrupt_branch_json_is_a_one_line_error(tmp_path, capsys):
    (tmp_path / "branch.json").write_text('{"points": [{"parameter": 1}]}')
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "branch.json: not a readable branch" in err[0]


@pytest.mark.parametrize("measure", ["damping", "spectral_radius"])
def test_special_points_sit_on_their_point(measure):
    ax = diagram(_branch(), measure).axes[0]
    fold = next(t for t in ax.texts if t.get_text() == "fold")
    assert fold.xy[0] == 54.0
