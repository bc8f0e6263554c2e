"""What a branch reports of its special points: ``located`` only where the parameter's error
bound is within 1e-6 (and non-negative), and no stability sign where the spectral radius is 1
to its numerical noise."""

from types import SimpleNamespace

import pytest

import tslip_opt.continuation as cont


def _point(special, error, note="through -1 (period doubling)"):
    """A branch point of a certified (stand-in) gait with a special point."""
    sol = SimpleNamespace(status="success", success=True)
    return cont.BranchPoint(1.0, sol, special, error, note)


@pytest.mark.parametrize(
    "error, located", [(4e-10, True), (1e-6, True), (9.85e-6, False), (-4.3e-6, False)]
)
def test_a_special_point_is_located_only_to_1e_6(error, located):
    (record,) = cont.special_points((_point("stability", error),))
    assert record["located"] is located and record["parameter_error"] == error
    assert record["note"].startswith("through -1 (period doubling)")
    assert ("not located to 1e-06" in record["note"]) is not located


def test_a_spectral_radius_within_the_noise_of_1_has_no_sign():
    """1 + 1.07e-7 and 1 - 2e-8 (the vertex of the held period-2 branch in
    benchmarks/results/period_two.json) have no sign for the stability monitor: no crossing
    between them or from either to a radius of either side; 1 +- 2e-6 have."""
    stability = next(m for m in cont.MONITORS if m.kind == "stability")
    vertex = [1.0000001066745816 - 1, 0.999999980063031 - 1]
    assert not stability.crosses(vertex)
    assert not stability.crosses([vertex[1], 0.01]) and not stability.crosses([-0.01, vertex[0]])
    assert stability.crosses([2e-6, -2e-6]) and stability.crosses([-0.01, 0.01])
    assert not stability.crosses([0.01, 0.02]) and not stability.crosses([None, -0.01])


def test_the_stability_of_a_period_two_branch_is_not_watched_next_to_a_branch_point():
    """On a two-stride system the stability monitor is dropped between a branch point and
    its neighbours (the vertex: the radius touches 1 there), kept elsewhere and on a
    one-stride branch."""
    two = object.__new__(cont.TwoStrideSystem)
    kinds = lambda system, pair: [m.kind for m in cont._monitors(system, pair)]  # noqa: E731
    assert "stability" not in kinds(two, ("fold", "singular"))
    assert "stability" not in kinds(two, ("singular", "point"))
    assert "stability" in kinds(two, ("point", "fold"))
    assert "stability" in kinds(object(), ("point", "singular"))


def test_an_older_record_without_the_second_guard_is_written_again(tmp_path):
    """A point record written before `second_takeoff_condition` existed (a resumed branch
    rewrites them) gives an empty CSV cell, not an error."""
    import csv

    from tslip_opt.branch_files import write_document

    old = {"parameter": 1.0, "status": "success", "takeoff_condition": "grf", "held": None}
    write_document(tmp_path, {"parameter": "gait.speed"}, [old], [], {})
    (row,) = csv.DictReader((tmp_path / "branch.csv").open())
    assert row["takeoff_condition"] == "grf" and row["second_takeoff_condition"] == ""
