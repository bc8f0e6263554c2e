"""The design-parameter table: every entry round-trips problem file <-> internal units <->
solution.json, and every stage reads the same table."""
import numpy as np
import pytest

from tslip_opt import design_parameters as dp
from tslip_opt.iterate import Iterate, RawSolve
from tslip_opt.model import PARAM_INDEX, PARAM_NAMES, parameter_vector
from tslip_opt.posed import pose, structure_key
from tslip_opt.results import iterate_from_solution
from tslip_opt.solution import Solution
from tslip_opt.spec import FreeSpec, check_dotted_key, parse_problem
from tslip_opt.transcription import Layout, build_nlp, nominal_scale

#: a value of each design parameter away from every default (file units)
VALUES = {"damping": 1234.5, "touchdown_angle_deg": 63.25, "vp_radius": -0.35,
          "vp_angle_deg": 12.5, "leg_stiffness": 15500.0}


def problem(**changes):
    base = parse_problem({"gait": {"speed": 5.0}, "vp": {"radius": 0.2}})
    return base.replace({p.path: VALUES[p.name] for p in dp.DESIGN} | changes)


def test_the_table_covers_every_stage_and_each_entry_names_real_keys():
    assert set(VALUES) == set(dp.NAMES)
    assert tuple(FreeSpec.model_fields) == dp.NAMES  # `free:` has one field per entry
    assert dp.INTERNAL_NAMES == dp.INTERNAL_NAMES
    for p in dp.DESIGN:
        assert p.internal in PARAM_NAMES
        check_dotted_key(p.path, "test")  # raises for a key the problem file does not have
        check_dotted_key(f"free.{p.name}", "test")
    pr = problem()
    D = dp.vector(pr)
    layout = Layout(n_stance=3, n_u=0, n_lam=0, n_peak=0, free_design=dp.INTERNAL_NAMES)
    assert np.allclose(nominal_scale(layout)[layout.slices["D"]], [p.scale for p in dp.DESIGN])
    P = parameter_vector(pr)
    assert np.array_equal(D, [P[PARAM_INDEX[p.internal]] for p in dp.DESIGN])


@pytest.mark.parametrize("p", dp.DESIGN, ids=lambda p: p.name)
def test_an_entry_round_trips_file_internal_file(p):
    pr = problem()
    assert pr.design_value(p.name) == VALUES[p.name]
    internal = p.internal_value(pr)
    assert p.from_internal(internal) == pytest.approx(VALUES[p.name], rel=1e-14, abs=1e-14)
    assert dp.internal(p.name, VALUES[p.name]) == internal
    if p.unit == "deg":  # angles: internal radians, not degrees
        assert abs(internal - VALUES[p.name]) > 0.1
    # freed bounds: ordered in internal units whichever way the conversion turns
    b = {"min": VALUES[p.name] - 1.0, "max": VALUES[p.name] + 2.0}
    lo, hi = dp.bounds(problem(**{f"free.{p.name}": b}))
    i = dp.NAMES.index(p.name)
    ends = sorted(p.to_internal(v) for v in b.values())
    assert (lo[i], hi[i]) == pytest.approx(ends) and lo[i] < internal < hi[i]


def _solution_file(pr, D) -> dict:
    """solution.json of an (unsolved) iterate with the design values ``D``."""
    X = np.tile([0.3, 0.9, 1.5, 5.0, -0.5, 0.0], (13, 1))
    it = Iterate(X=X, T=np.array([0.1, 0.1, 0.2]), D=D, nc=6, takeoff="leg_length")
    raw = RawSolve(key=structure_key(pr, "leg_length"), iterate=it, objective=0.0, converged=True,
                   ipopt_status="Solve_Succeeded", iterations=1, solve_time_s=0.0,
                   build_time_s=0.0, violations=())
    return Solution(pr, raw).to_dict()


def test_every_entry_round_trips_through_solution_json():
    pr = problem()
    # a solved design that differs from the problem's (as an optimised one does)
    solved = {name: v * 1.1 if name != "vp_radius" else v + 0.05 for name, v in VALUES.items()}
    D = np.array([dp.internal(name, solved[name]) for name in dp.NAMES])
    data = _solution_file(pr, D)
    for p in dp.DESIGN:
        assert dp.file_value(data, p) == pytest.approx(solved[p.name], rel=1e-14)
    assert dp.file_values(D) == pytest.approx(solved, rel=1e-14)
    assert np.array_equal(iterate_from_solution(data, "solution.json").D, D)


def test_units_follow_the_damper_law():
    damping = dp.BY_NAME["damping"]
    assert damping.units("bilinear") == ("N s/m^2", "N s/m^2")
    assert damping.units("linear") == ("N s/m", "N s/m")
    assert dp.BY_NAME["touchdown_angle_deg"].units("linear") == ("deg", "rad")
    assert "N s/m with the linear damper" in FreeSpec.model_fields["damping"].description


@pytest.mark.parametrize("p", [p for p in dp.DESIGN if p.runtime], ids=lambda p: p.name)
def test_a_runtime_entry_changes_the_nlp_parameters_not_its_structure(p):
    a = problem()
    b = a.replace({p.path: VALUES[p.name] + (0.05 if p.unit == "m" else 1.0)})
    key = structure_key(a, "leg_length")
    assert structure_key(b, "leg_length") == key  # one compiled NLP serves both values
    nlp = build_nlp(key)
    pa, pb = pose(a).nlp_parameters(nlp), pose(b).nlp_parameters(nlp)
    design = nlp.param_slices["design"]
    changed = np.flatnonzero(pa[design] != pb[design])
    assert changed.tolist() == [dp.NAMES.index(p.name)]


def test_the_design_search_scans_in_the_tables_priority():
    from tslip_opt import design_search as ds

    assert sorted(ds.SCAN_PREFERENCE) == sorted(dp.NAMES)
    assert ds.SCAN_PREFERENCE[:3] == ("vp_radius", "vp_angle_deg", "leg_stiffness")
    fixed = ds.fixed_design(problem(), {"vp_radius": 0.1, "leg_stiffness": 20000.0})
    assert (fixed.vp.radius, fixed.model.leg_stiffness) == (0.1, 20000.0)
    assert fixed.free.vp_radius is None and fixed.free.leg_stiffness is None


@pytest.mark.parametrize("p", dp.DESIGN, ids=dp.NAMES)
def test_a_continuation_weighs_an_entry_by_its_nlp_scale_in_file_units(p):
    """The arclength norm's size of a design parameter is its NLP scale in file units (1 rad
    as 57.3 deg for the angles): a continuation weighs it as the NLP does."""
    from tslip_opt.gait_system import PARAMETERS

    size = abs(p.from_internal(p.scale) - p.from_internal(0.0))
    assert PARAMETERS[p.path] == (p.name, p.file_scale)
    assert p.file_scale == pytest.approx(size, rel=1e-3)
