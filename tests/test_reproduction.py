"""The paper's protocol and the reproduction table: the protocol's duty-factor curve lies in the
band it cites, a forced early take-off certifies with a short leg, branches are ranked by their
objective, and every value the table quotes is what ``show --json`` reports."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from tslip_opt.cli import main
from tslip_opt.reproduction import (
    AVIAN_DUTY_BAND,
    VERDICTS,
    branch_data,
    objective_value,
    reproduction_rows,
    side_by_side,
    stance_averaged_cot,
)
from tslip_opt.sweep_spec import load_sweep, lookup

ROOT = Path(__file__).resolve().parents[1]

# 4 m/s, VP +-40 cm, the paper's 6 kN s/m^2 damping held, the duty factor free: the gaits exist
# only on the early take-off branches (measured: apex, leg 5-6 % short); leg_length is infeasible
EARLY = """
base:
  model: {preset: ostrich, damping: 6000}
  gait:
    speed: 4.0
    duty_factor: {min: 0.3, max: 0.9}
    touchdown_angle_deg: 60.0
  vp: {radius: 0.4, frame: body, mode: exact}
  free:
    touchdown_angle_deg: {min: 35, max: 65}
  objective:
    - {name: positive_hip_work, weight: 1}
  analysis: {stability: false}
grid:
  product:
    vp.radius: [-0.4, 0.4]
    solver.takeoff: [leg_length, apex]
overrides:
  - when: {vp.radius: {max: 0.0}}
    set: {vp.frame: world}
"""


@pytest.fixture(scope="module")
def early_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("early")
    (tmp / "sweep.yaml").write_text(EARLY)
    main(["sweep", str(tmp / "sweep.yaml"), "-o", str(tmp / "out"), "--jobs", "1", "--quiet"])
    return tmp / "out"


def test_protocol_duty_curve_is_monotone_and_inside_the_band():
    sweep = load_sweep(ROOT / "problems" / "paper_protocol.yaml")
    curve = sorted({(c.problem.gait.speed, c.problem.gait.duty_factor.target) for c in sweep.cases})
    speeds, duty = zip(*curve)
    assert speeds == (4.0, 6.0, 8.0, 10.0)
    assert all(b < a for a, b in zip(duty, duty[1:]))  # strictly falling with speed
    for speed, value in curve:
        band = AVIAN_DUTY_BAND.at(speed)
        if speed <= 8.0:
            assert band[0] <= value <= band[1]
        else:
            assert band is None  # no data beyond 8 m/s: the file must not claim a band there
    frames = {(c.problem.vp.radius > 0, c.problem.vp.frame) for c in sweep.cases}
    assert frames == {(True, "body"), (False, "world")}
    assert all(c.problem.gait.trunk_angle_deg == 100.0 for c in sweep.cases)
    # a body-frame VP with a mean trunk-angle target needs the VP angle free
    assert all(
        c.problem.free.vp_angle_deg is not None for c in sweep.cases if c.problem.vp.frame == "body"
    )


def test_forced_early_takeoff_certifies_with_a_short_leg(early_sweep):
    rows = json.loads((early_sweep / "summary.json").read_text())["cases"]
    apex = [r for r in rows if r["grid.solver.takeoff"] == "apex"]
    assert len(apex) == 2
    for r in apex:
        data = json.loads((early_sweep / "cases" / r["case_id"] / "solution.json").read_text())
        assert data["status"] == "success" and data["verification"]["passed"]
        assert data["takeoff_condition"] == "apex"
        assert data["metrics"]["leg_length_takeoff"] < 0.97  # l0 = 1: at least 3 % short
        assert data["metrics"]["takeoff_condition"] == "apex"  # the re-simulation agrees


def test_preferred_branch_has_the_lowest_objective():
    def row(takeoff, value):
        return {
            "case_id": f"r=0.4_takeoff={takeoff}",
            "status": "success",
            "grid.vp.radius": 0.4,
            "grid.solver.takeoff": takeoff,
            "takeoff_condition": takeoff,
            "objective": "positive_hip_work",
            "objectives.positive_hip_work": value,
        }

    rows = [
        row("leg_length", 0.3),
        row("apex", 0.2),
        row("grf", 0.25),
        {**row("grf", 0.1), "status": "not_converged"},
    ]
    data = branch_data(rows)
    assert [r["takeoff_condition"] for r in data.best] == ["apex"]
    assert len(data.branches) == 3 and objective_value(data.best[0]) == 0.2
    skipped = {**row("grf", 0.1), "status": "skipped (inferred)"}
    assert len(branch_data(rows + [skipped]).rows) == len(rows)  # not tried: not counted


def _show_json(case_dir, capsys):
    capsys.readouterr()
    assert main(["show", str(case_dir), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_table_values_equal_show_json(early_sweep, capsys):
    assert main(["report", str(early_sweep), "--quiet"]) == 0
    table = json.loads((early_sweep / "report" / "reproduction.json").read_text())
    assert {t["verdict"] for t in table} <= set(VERDICTS)
    rows = json.loads((early_sweep / "summary.json").read_text())["cases"]
    assert [t["key"] for t in table] == [t["key"] for t in reproduction_rows(rows)]
    shown, checked = {}, 0
    for t in table:
        for v in t["values"]:
            if v["case"] not in shown:
                shown[v["case"]] = _show_json(early_sweep / "cases" / v["case"], capsys)
            assert lookup(shown[v["case"]], v["key"]) == pytest.approx(v["value"], rel=1e-12)
            checked += 1
    assert checked > 20
    # the text of a row is made of those values: the early take-off row quotes the shortening
    early = next(t for t in table if t["key"] == "early_branches")
    short = sorted(
        1 - s["metrics"]["leg_length_takeoff"]
        for s in shown.values()
        if s["takeoff_condition"] == "apex"
    )
    assert early["ours"].startswith(f"{short[0]:.1%}-{short[-1]:.1%} short")
    damping = next(t for t in table if t["key"] == "damping")
    assert damping["verdict"] == "not-testable"  # one speed: no trend to compare
    page = (early_sweep / "report" / "report.md").read_text()
    assert "| claim | paper | ours | verdict | reason | section |" in page
    assert "Take-off branches" in page and "Optimal VP designs" not in page
    assert np.isfinite([v["value"] for t in table for v in t["values"]]).all()


def test_cot_definitions_reduce_to_ours(early_sweep):
    """The trajectory's hip power averaged over the step is our CoT; over the stance it is our
    CoT over the duty factor (the hypothesis row's shortcut)."""
    rows = json.loads((early_sweep / "summary.json").read_text())["cases"]
    data = branch_data(rows, early_sweep)
    assert data.cot and set(data.cot) == {r["case_id"] for r in data.best}
    for r in data.best:
        cot = data.cot[r["case_id"]]
        assert cot["joint_step"] == pytest.approx(r["cost_of_transport.net"], rel=1e-4)
        assert cot["joint_stance"] == pytest.approx(stance_averaged_cot(r), rel=1e-4)
        assert cot["joint_stance"] > cot["joint_step"]  # duty factor < 1


def test_side_by_side_has_one_line_per_claim_and_sweep(early_sweep):
    rows = json.loads((early_sweep / "summary.json").read_text())["cases"]
    table = reproduction_rows(rows, early_sweep)
    lines = side_by_side({"first": early_sweep, "again": early_sweep}).splitlines()
    assert lines[0].endswith("| first | again |") and len(lines) == len(table) + 2
    for line, row in zip(lines[2:], table):
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]
        assert cells[0] == row["claim"].replace("|", "\\|")
        assert cells[3] == cells[4] == f"{row['ours']} ({row['verdict']})".replace("|", "\\|")


@pytest.mark.parametrize(
    "name", sorted(p.name for p in (ROOT / "problems").glob("paper_protocol*.yaml"))
)
def test_protocol_experiments_validate(name):
    """Each experiment is a valid sweep that writes to results/<its stem> and tries every take-off
    condition, or says it is about a single branch question (the body-frame VPB)."""
    sweep = load_sweep(ROOT / "problems" / name)
    assert sweep.output_directory() == Path("results") / Path(name).stem
    takeoffs = {c.problem.solver.takeoff for c in sweep.cases}
    assert takeoffs == {"leg_length", "apex", "grf"} or name == "paper_protocol_vpb_body.yaml"


def test_optimum_rules_judge_only_optimised_radii():
    """A grid radius with only the VP angle free (the protocol's VPA) is no optimal radius."""
    from tslip_opt.findings import optimum_rules

    optimum = {
        "status": "success",
        "design": "optimised",
        "gait.speed": 4.0,
        "vp.radius": -0.2,
        "metrics.vp_region": "VPB",
        "objective": "positive_hip_work",
    }
    assert [o["verdict"] for o in optimum_rules([optimum])] == ["agree"]
    assert optimum_rules([{**optimum, "grid.vp.radius": -0.2}]) == []


def test_a_case_with_only_the_vp_angle_free_is_a_grid_design():
    """Freeing the VP angle (to hold a mean trunk angle) leaves the radius given: not a VP
    optimum; a free radius is one, a free torque the reference."""
    from tslip_opt.sweep_summary import FREE_TORQUE, solution_row

    def design(problem):
        return solution_row({"status": "success", "problem": problem})["design"]

    bounds = {"min": -60.0, "max": 60.0}
    assert design({"vp": {"radius": -0.2}, "free": {"vp_angle_deg": bounds}}) == "grid"
    assert design({"free": {"vp_radius": {"min": -1, "max": 1}, "vp_angle_deg": bounds}}) == (
        "optimised"
    )
    assert design({"vp": {"mode": "free"}, "free": {"vp_radius": {"min": -1, "max": 1}}}) == (
        FREE_TORQUE
    )


def test_target_residuals_are_gait_minus_target(tmp_path):
    """The joint-target row reports, per target, the certified gait's value minus its target."""
    row = {
        "case_id": "c",
        "status": "success",
        "gait.speed": 4.0,
        "vp.radius": 0.4,
        "objective": "target_least_squares",
        "metrics.duty_factor": 0.7,
        "metrics.touchdown_leg_angle_deg": 57.0,
    }
    case = tmp_path / "cases" / "c"
    case.mkdir(parents=True)
    targets = {"duty_factor": 0.6, "touchdown_angle_deg": 60.0, "peak_vertical_grf_bw": None}
    (case / "solution.json").write_text(
        json.dumps(
            {"problem": {"objective": [{"name": "target_least_squares", "targets": targets}]}}
        )
    )
    joint = next(t for t in reproduction_rows([row], tmp_path) if t["key"] == "joint_targets")
    assert joint["ours"] == "duty_factor +0.1; touchdown_angle_deg -3"
    assert joint["verdict"] == "disagree"  # 0.1 is five times the 0.02 tolerance
    assert {v["key"] for v in joint["values"]} == {
        "metrics.duty_factor",
        "metrics.touchdown_leg_angle_deg",
    }


def test_no_certified_gait_tests_nothing():
    """A sweep where nothing certified: every row not testable except the paper's own
    contradiction on potential energy, which needs no data."""
    failed = [{"case_id": "a", "status": "not_converged", "grid.vp.radius": 0.4}]
    verdicts = {t["key"]: t["verdict"] for t in reproduction_rows(failed)}
    assert verdicts.pop("fluct_potential_sources") == "paper-inconsistent"
    assert set(verdicts.values()) == {"not-testable"}
