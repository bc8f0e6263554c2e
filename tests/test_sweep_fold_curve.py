"""The sweep report draws curves of folds (``continue --fold-in``) over the sweep's
certified/failed grid in (speed, VP radius): given with ``--fold-curve`` or found in the sweep
directory; a curve in other parameters is a one-line error."""

import json

import pytest

from tslip_opt.cli import main
from tslip_opt.errors import SpecError

from .conftest import ROOT

SWEEP = """
base: {base}
grid:
  product:
    gait.speed: [4.0, 6.0]
    vp.radius: [0.3, 0.4]
"""


def write_folds(directory, parameter, fold_in, folds):
    """A ``folds.json`` as ``continue --fold-in`` writes it (only what the report reads)."""
    directory.mkdir(parents=True)
    records = [
        {"fold_in_value": v, "parameter": p, "failure": None if p is not None else "lost"}
        for v, p in folds
    ]
    data = {"schema_version": 1, "parameter": parameter, "fold_in": fold_in, "folds": records}
    (directory / "folds.json").write_text(json.dumps(data))


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    path = tmp / "sweep.yaml"
    path.write_text(SWEEP.format(base=ROOT / "problems" / "ostrich_vpa.yaml"))
    assert main(["sweep", str(path), "-o", str(tmp / "out"), "--jobs", "1", "--quiet"]) == 0
    return tmp / "out"


def test_the_fold_curves_are_drawn_over_the_grid(sweep, tmp_path):
    """One curve inside the sweep directory (vp.radius along gait.speed), one given on the
    command line the other way round (gait.speed along vp.radius): both drawn, with their
    located folds only, in the (speed, radius) plane, over the four grid points."""
    write_folds(sweep / "folds", "vp.radius", "gait.speed", [(4, 0.5), (5, 0.45), (6, None)])
    write_folds(tmp_path / "other", "gait.speed", "vp.radius", [(0.3, 7.0), (0.4, 6.5)])
    out = tmp_path / "report.html"
    args = [
        "report",
        str(sweep),
        "-o",
        str(out),
        "--quiet",
        "--fold-curve",
        str(tmp_path / "other"),
    ]
    assert main(args) == 0
    figures = json.loads((tmp_path / "report_files" / "figures.json").read_text())["figures"]
    item = next(f for f in figures if f["name"] == "existence_boundary")
    assert (tmp_path / item["file"]).stat().st_size > 10_000
    title = "existence boundary of the continued family over the sweep grid"
    assert item["series"] == {
        f"{title}: certified gait": 4,
        f"{title}: fold curve (folds)": 2,
        f"{title}: fold curve (other)": 2,
    }


def test_the_curve_lies_in_the_speed_radius_plane_either_way_round():
    from tslip_opt.sweep_figures import fold_curve_points

    data = {
        "parameter": "gait.speed",
        "fold_in": "vp.radius",
        "folds": [
            {"fold_in_value": 0.3, "parameter": 7.0, "failure": None},
            {"fold_in_value": 0.4, "parameter": None, "failure": "lost"},
        ],
    }
    assert fold_curve_points(data, "x") == ([7.0], [0.3])
    data["parameter"] = "model.damping"
    with pytest.raises(SpecError, match="x: a curve of folds of model.damping along vp.radius"):
        fold_curve_points(data, "x")


def test_a_curve_in_other_parameters_or_of_no_sweep_is_a_clear_error(sweep, tmp_path, capsys):
    write_folds(tmp_path / "angle", "gait.touchdown_angle_deg", "gait.speed", [(5, 52.9)])
    args = ["report", str(sweep), "-o", str(tmp_path / "r.html"), "--quiet"]
    assert main([*args, "--fold-curve", str(tmp_path / "angle")]) != 0
    assert "draws only curves in gait.speed and vp.radius" in capsys.readouterr().err
    assert main(["report", str(tmp_path / "angle"), "--fold-curve", str(tmp_path)]) != 0
    assert "not a sweep directory" in capsys.readouterr().err
