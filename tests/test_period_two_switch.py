"""A period-2 branch that goes on past a guard switch of one stride and past a design bound:
the body-frame VPA at r_VP = 0.3 m, duty factor 0.44 (damping and touch-down angle free),
loses stability in the speed by a period doubling at 9.8944 m/s; its period-2 gaits, walked
up in the speed from there, reach a corner of one stride's take-off near 9.921 m/s (the GRF
factor k - c l' and the leg-length guard l0 - l vanish together at its take-off: that stride
switches from the GRF guard to the leg-length guard, the other stride keeps the GRF guard),
and the branch goes on with the two strides taking off by different guards. With the damping's
lower bound tightened to 1305 N s/m^2 (the damping falls from 1321.7 N s/m^2 along the period-2
branch) the branch reaches the bound first and goes on with the damping held there."""

import csv
import io
import json

import numpy as np
import pytest

from tslip_opt.spec import load_problem

from .conftest import ROOT

SPEED = "gait.speed"
START = {"vp.radius": 0.3, SPEED: 9.95, "gait.duty_factor.target": 0.44, "continuation": None}
TO = 9.88  # m/s: the period-1 branch ends here, past the doubling; so do the period-2 ones
BOUND = 1305.0  # N s/m^2


def _branch(changes: dict, max_points: int):
    """The period-1 branch from 9.95 m/s down to ``TO``, switching onto period 2 at its
    doubling."""
    from tslip_opt.continuation import continue_branch

    problem = load_problem(ROOT / "problems" / "vp_stability.yaml").replace({**START, **changes})
    branch = continue_branch(
        problem, SPEED, to=TO, step=0.1, max_points=max_points, switch_branches=True, jobs=1
    )
    return problem, branch


@pytest.fixture(scope="module")
def switching(tmp_path_factory):
    """The branch and its branch.json."""
    from tslip_opt.branch_files import write_branch

    problem, branch = _branch({}, 8)
    out = tmp_path_factory.mktemp("switching")
    write_branch(out, branch, problem)
    return branch, json.loads((out / "branch.json").read_text()), out


def _takeoff(sol) -> tuple[float, float]:
    """(l0 - l, k - c l') at the take-off of a stride (m; N/m): the leg-length guard and the
    GRF guard's factor of the bilinear damper, from the gait's take-off state."""
    from tslip_opt.model import PARAM_NAMES
    from tslip_opt.simulate import leg_state

    p = dict(zip(PARAM_NAMES, sol.params))
    _, _, length, _, rate, _ = leg_state(sol.raw.iterate.X[-1], p)
    return p["leg_rest_length"] - length, p["leg_stiffness"] - p["damping"] * rate


def test_a_stride_switching_guard_on_a_period_two_branch_is_located_and_followed(switching):
    """Each half of the period-2 branch has one located guard switch: one stride's take-off is
    a corner there (leg at rest length and GRF factor zero), both strides certified on the GRF
    guard; after it both strides are certified, that stride taking off by the leg-length guard
    (its GRF factor still positive) and the other by the GRF guard."""
    branch, _, _ = switching
    assert [(o.period, o.side) for o in branch.offshoots] == [(2, 1), (2, -1)]
    for offshoot in branch.offshoots:
        points = offshoot.points
        at = [i for i, p in enumerate(points) if p.special == "guard_switch"]
        assert len(at) == 1, offshoot.end
        i = at[0]
        switch, stride = points[i], int(points[i].note[len("stride ")]) - 1
        assert switch.note.endswith("grf -> leg_length (corner: both vanish at take-off)")
        assert switch.parameter == pytest.approx(9.921, abs=1e-3)
        assert switch.parameter_error < 1e-6
        for p in points[: i + 1]:  # before the switch and at it: both strides on the GRF guard
            strides = (p.solution, p.second)
            assert all(s.success for s in strides), [s.message for s in strides]
            assert [s.raw.iterate.takeoff for s in strides] == ["grf", "grf"]
        corner = (switch.solution, switch.second)[stride]
        assert np.allclose(_takeoff(corner), 0.0, atol=1e-6)  # m, N/m (of k = 9000 N/m)
        other = (switch.solution, switch.second)[1 - stride]
        assert _takeoff(other)[0] > 1e-3  # the other stride's leg still shorter than l0
        after = points[i + 1 :]
        assert after and after[-1].parameter == TO and offshoot.end == f"reached {SPEED} = {TO:g}"
        for p in after:
            strides = (p.solution, p.second)
            assert all(s.success for s in strides), [s.message for s in strides]
            guards = [s.raw.iterate.takeoff for s in strides]
            assert guards[stride] == "leg_length" and guards[1 - stride] == "grf"
            simulated = [s.verification["takeoff_condition_simulated"] for s in strides]
            assert simulated == guards
            length, factor = _takeoff(strides[stride])
            assert abs(length) < 1e-6 and factor > 0  # at rest length, the GRF still positive
            assert p.parameter < switch.parameter  # the new guard's branch turns back


def test_the_two_halves_switch_the_same_gait_in_swapped_strides(switching):
    branch, _, _ = switching
    a, b = (next(p for p in o.points if p.special == "guard_switch") for o in branch.offshoots)
    assert a.parameter == pytest.approx(b.parameter, abs=1e-6)
    assert {a.note[:8], b.note[:8]} == {"stride 1", "stride 2"}
    assert np.allclose(a.solution.touchdown_state, b.second.touchdown_state, atol=1e-5)


def test_each_strides_guard_is_written_per_point(switching):
    """Each period-2 point's record (and CSV row) names both strides' guards, each the one
    its stride's own re-simulation took off by (read from the stride's solution.json; but at
    the corner, where both guards vanish together and either may fire first)."""
    branch, data, out = switching
    two = [p for p in data["points"] if p["period"] == 2]
    pairs = {(p["takeoff_condition"], p["second_takeoff_condition"]) for p in two}
    assert pairs == {("grf", "grf"), ("leg_length", "grf"), ("grf", "leg_length")}
    assert all(p["second_takeoff_condition"] is None for p in data["points"] if p["period"] == 1)
    rows = list(csv.DictReader(io.StringIO((out / "branch.csv").read_text())))
    for p, row in zip(data["points"], rows, strict=True):
        if p["period"] == 2 and p["special"] != "guard_switch":
            files = [out / p["solution"], out / p["second_stride"]]
            simulated = [
                json.loads(f.read_text())["verification"]["takeoff_condition_simulated"]
                for f in files
            ]
            assert [row["takeoff_condition"], row["second_takeoff_condition"]] == simulated
    switches = [s for s in data["special_points"] if s["type"] == "guard_switch"]
    assert {data["points"][s["index"]]["period"] for s in switches} == {2}


def test_a_period_two_branch_goes_on_with_a_design_variable_held_at_its_bound():
    """With free.damping >= 1305 N s/m^2 each half reaches the bound (located, both strides
    certified, the damping 1305 there) and goes on with the damping held there and the
    duty-factor target of the two-stride period released (it then varies), every later point
    certified in both strides and saying so. The held branch then passes its vertex (the held
    family's own period doubling near 9.9586 m/s: a fold and a branch point, the amplitude
    ~0 there), where the two-step spectral radius touches 1 from above without crossing it
    (unstable on both sides): no stability point is reported there."""
    from tslip_opt.branch_files import point_record

    _, branch = _branch({"free.damping.min": BOUND}, 7)
    held = {"free.damping": None, "model.damping": BOUND, "gait.duty_factor": None}
    assert [(o.period, o.side) for o in branch.offshoots] == [(2, 1), (2, -1)], branch.ends
    for offshoot in branch.offshoots:
        points = offshoot.points
        i = next(k for k, p in enumerate(points) if p.special == "bound")
        bound = points[i]
        assert bound.note.startswith("free.damping reaches its bound (1305)")
        assert "continued with it held there" in bound.note and bound.parameter_error < 1e-6
        after = points[i + 1 :]
        assert after and all(p.held == held for p in after)
        damping, duty = [], []
        for p in points:
            strides = (p.solution, p.second)
            assert all(s.success for s in strides), [s.message for s in strides]
            damping.append(p.solution.to_dict()["model"]["damping"])
            times = [s.phases for s in strides]  # the duty factor of the two-stride period
            duty.append(sum(t[0] + t[1] for t in times) / sum(t.sum() for t in times))
        assert min(damping[:i]) > BOUND and damping[i] == pytest.approx(BOUND, abs=1e-6)
        assert damping[i + 1 :] == [BOUND] * len(after)
        assert duty[: i + 1] == pytest.approx([0.44] * (i + 1), abs=1e-8)
        assert all(abs(d - 0.44) > 1e-5 for d in duty[i + 1 :])
        assert point_record(after[-1], 0)["held"] == held
        vertex = [p for p in after if p.special in ("fold", "singular")]
        assert sorted(p.special for p in vertex) == ["fold", "singular"], offshoot.end
        assert all(p.parameter == pytest.approx(9.95855, abs=1e-5) for p in vertex)
        assert all(p.special != "stability" for p in points)
        radii = [p.solution.stability["spectral_radius"] for p in after if p.special is None]
        assert all(r > 1 + 1e-4 for r in radii)  # unstable on both sides of the vertex
        assert after[-1].parameter < vertex[0].parameter - 1e-3  # back down past the vertex


def test_a_stride_switching_guard_only_the_certificate_shows_is_followed(monkeypatch):
    """The leg-length NLP row at take-off made blind (its lower bound lowered by 0.05, as for
    a guard that the NLP does not see; ``test_guard_switch``): the two-stride rows hold past
    the corner, only the re-simulation of the stride that switches takes off by the leg-length
    guard first. The switch is located by bisection on the certificate (both strides certified
    there, on the GRF guard), near the corner the NLP locates (within the 1.5e-3 m/s that the
    NLP's discretisation of the take-off moves it), and the branch goes on with that stride
    taking off by leg length, both strides certified."""
    from tslip_opt import posed

    bounds = posed.PosedProblem.bounds

    def blind_bounds(self, nlp):
        lbx, ubx, lbg, ubg = bounds(self, nlp)
        for i in range(len(lbg)):
            if nlp.row_label(i).startswith("takeoff_other_guards[leg_length]"):
                lbg[i] = -0.05
        return lbx, ubx, lbg, ubg

    monkeypatch.setattr(posed.PosedProblem, "bounds", blind_bounds)
    _, branch = _branch({}, 8)
    for offshoot in branch.offshoots:
        points = offshoot.points
        i = next(k for k, p in enumerate(points) if p.special == "guard_switch")
        switch = points[i]
        stride = int(switch.note[len("stride ")]) - 1
        assert "grf -> leg_length (shown by the certificate only" in switch.note
        assert switch.parameter == pytest.approx(9.921, abs=1.5e-3)
        assert switch.parameter_error < 1e-6
        after = points[i + 1 :]
        assert after, offshoot.end
        for p in (switch, *after):
            strides = (p.solution, p.second)
            assert all(s.success for s in strides), [s.message for s in strides]
        guards = [s.raw.iterate.takeoff for s in (after[0].solution, after[0].second)]
        assert guards[stride] == "leg_length" and guards[1 - stride] == "grf"
