"""The objective registry: the docs (docs/concepts/nlp.md) list exactly its objectives, the
spec accepts each, and each objective's NLP expression agrees with its re-evaluation on a
certified gait."""
import re
from pathlib import Path

import numpy as np
import pytest

from tslip_opt import objectives
from tslip_opt.spec import OBJECTIVES, parse_problem
from tslip_opt.transcription import OBJECTIVE_REGISTRY, QUADRATURE_NAMES

from .conftest import problem

#: the page that lists the objectives (the README points to it)
PAGE = Path(__file__).resolve().parents[1] / "docs" / "concepts" / "nlp.md"


def listed_objectives() -> list[str]:
    """The names in the page's paragraph "Objectives (`objective:` ...): `a`, `b`, ..."."""
    text = PAGE.read_text(encoding="utf-8")
    paragraph = re.search(r"^Objectives \(`objective:`.*?(?:\n\n|\Z)", text, re.S | re.M)
    assert paragraph, "the objective list of docs/concepts/nlp.md is missing"
    names = re.findall(r"`([a-z_]+)`", paragraph.group(0))
    return [n for n in names if n not in ("objective", "name", "weight", "targets")]


def test_the_docs_list_exactly_the_registered_objectives():
    listed = listed_objectives()
    assert sorted(listed) == sorted(objectives.NAMES), listed
    assert "absolute_leg_work" in listed
    assert OBJECTIVES == objectives.NAMES and OBJECTIVE_REGISTRY is objectives.REGISTRY


def test_each_quadrature_belongs_to_one_objective_and_the_nlp_integrates_all():
    assert sorted(QUADRATURE_NAMES) == sorted(objectives.QUADRATURES)
    for name in objectives.NAMES:  # every name is a valid problem objective
        term = {"name": name, "weight": 1.0}
        if name == "target_least_squares":
            term["targets"] = {"duty_factor": 0.5}
        parsed = parse_problem({"gait": {"speed": 4.0}, "objective": [term]})
        assert parsed.objective[0].name == name


@pytest.fixture(scope="module")
def certified():
    from tslip_opt.api import solve

    sol = solve(problem(4.0, 0.4, "body", analysis={"stability": False}))
    assert sol.success, sol.message
    return sol


@pytest.mark.parametrize(
    "name",
    [o.name for o in objectives.OBJECTIVES if o.evaluate and o.name != "target_least_squares"],
)
def test_the_nlp_expression_agrees_with_the_re_evaluation(certified, name):
    """The NLP's value of each objective at the certified gait against the analysis's exact
    value on its re-simulated step: apart by the smoothing of |power| (delta = 1e-3 m g
    sqrt(g l0): about 1e-3 per distance and body weight) and, for the peak torque, by the
    sampling at the nodes (the NLP sees the node maximum only)."""
    from tslip_opt import solver as sv

    pr = certified.problem.replace({"objective": [{"name": name, "weight": 1.0}]})
    it = certified.raw.iterate
    key, nlp, _, x0, p = sv._posed(pr, it.takeoff, it)
    nlp_value = float(sv._nlp_function(key, None, "nlp_f")(x0, p))
    value = certified.analysis["objectives"][name]
    if name == "peak_hip_torque":
        # the NLP's value is its epigraph variable: its smallest feasible value is the largest
        # |torque| at the nodes, (peak - max |tau|) / (m g l0) below it (the epigraph rows)
        g = np.asarray(sv._nlp_function(key, None, "nlp_g")(x0, p)).ravel()
        block = next(b for b in nlp.blocks if b.name == "peak_hip_torque_epigraph")
        node_max = nlp_value - g[block.start:block.stop].min()
        assert value * 0.95 <= node_max <= value * (1 + 1e-9)
    else:
        assert nlp_value == pytest.approx(value, abs=2e-3, rel=1e-3)
    assert abs(value) < 1e3  # a dimensionless number of a sensible size


def test_target_least_squares_is_evaluated_from_the_targets_on_the_certified_gait(certified):
    """Targets each one scale off the certified gait's value: the re-evaluation is 4 (one per
    target), the NLP's close to it (it takes the smoothed peak GRF at the nodes and the
    trapezoidal mean pitch); a gait without targets has no such value."""
    from tslip_opt import solver as sv
    from tslip_opt.analysis import analyze, mean_trunk_angle_deg, targets_of
    from tslip_opt.verify import certify, torque_law

    _, step = certify(certified)
    m = certified.analysis["metrics"]
    off = dict(zip(objectives.TARGET_NAMES, objectives.TARGET_SCALES))
    targets = {
        "duty_factor": m["duty_factor"] + off["duty_factor"],
        "touchdown_angle_deg": m["touchdown_leg_angle_deg"] - off["touchdown_angle_deg"],
        "mean_trunk_angle_deg": mean_trunk_angle_deg(step) + off["mean_trunk_angle_deg"],
        "peak_vertical_grf_bw": m["peak_vertical_grf_bw"] - off["peak_vertical_grf_bw"],
    }
    term = {"name": "target_least_squares", "weight": 1.0, "targets": targets}
    pr = certified.problem.replace({"objective": [term]})
    assert targets_of(pr) == targets
    value = analyze(step, torque_law(certified), "body", targets_of(pr))["objectives"]
    assert value["target_least_squares"] == pytest.approx(4.0, rel=1e-9)
    it = certified.raw.iterate
    key, _, _, x0, p = sv._posed(pr, it.takeoff, it)
    nlp_value = float(sv._nlp_function(key, None, "nlp_f")(x0, p))
    assert nlp_value == pytest.approx(4.0, rel=0.05)
    assert "target_least_squares" not in certified.analysis["objectives"]
