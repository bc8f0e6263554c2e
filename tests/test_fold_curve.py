"""Two-parameter fold continuation (`tslip-opt continue --fold-in`): the pure SLIP's fold in the
touch-down angle traced along the speed, each fold against the independent computation of the
symmetric SLIP gaits (their apex return map) at that speed."""

import json

import pytest

from tslip_opt.cli import main
from tslip_opt.spec import load_problem

from .conftest import ROOT
from .test_continuation import ANGLE, independent_fold

SLIP = ROOT / "problems" / "slip.yaml"


def test_slip_folds_along_the_speed_agree_with_the_independent_symmetric_gaits(tmp_path):
    """From the SLIP at 53.5 deg (just above its fold at 5 m/s), speeds 5, 5.5 and 6 m/s
    (without multipliers: a fold does not need them)."""
    import yaml

    path = tmp_path / "slip.yaml"
    quick = load_problem(SLIP).replace({ANGLE: 53.5, "analysis.stability": False})
    path.write_text(yaml.safe_dump(quick.resolved()))
    out = tmp_path / "folds"
    command = ["continue", str(path), "--parameter", ANGLE, "--fold-in", "gait.speed"]
    assert (
        main(
            [
                *command,
                "--from",
                "5",
                "--to",
                "6",
                "--fold-step",
                "0.5",
                "--step",
                "0.4",
                "--max-points",
                "10",
                "--quiet",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads((out / "folds.json").read_text())
    assert data["parameter"] == ANGLE and data["fold_in"] == "gait.speed"
    folds = data["folds"]
    assert [f["fold_in_value"] for f in folds] == [5.0, 5.5, 6.0]
    slip = load_problem(SLIP)
    for f in folds:
        assert f["failure"] is None and f["status"] == "success" and f["special"] == "fold"
        assert f["parameter_error"] < 1e-6
        saved = json.loads((out / f["solution"]).read_text())
        assert saved["gait"]["speed"] == f["fold_in_value"]
        angle, vy = independent_fold(
            slip.replace({"gait.speed": f["fold_in_value"]}), f["touchdown_vy"], f["parameter"]
        )
        assert f["parameter"] == pytest.approx(angle, abs=1e-6)
        assert f["touchdown_vy"] == pytest.approx(vy, abs=1e-3)
    angles = [f["parameter"] for f in folds]
    assert angles[0] > angles[1] + 2 > angles[2] + 4  # faster: the family reaches flatter legs
    assert main(["report", str(out), "--quiet"]) == 0
    figures = json.loads((out / "report" / "report_files" / "figures.json").read_text())
    assert [f["name"] for f in figures["figures"]] == ["folds"]
    assert list(figures["figures"][0]["series"].values()) == [3]


def test_fold_in_needs_a_numeric_range(capsys):
    assert (
        main(
            [
                "continue",
                str(SLIP),
                "--parameter",
                ANGLE,
                "--fold-in",
                "gait.speed",
                "--from",
                "x/solution.json",
                "--to",
                "6",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fold-in gait.speed needs --from VALUE --to VALUE" in err[0]
