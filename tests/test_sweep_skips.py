"""Inferred skips of regions without gaits (``sweep_skips``): the least-violation fit's verdicts
on analytic systems (``least_violation``), a line of atlas cases where the cases beyond the edge
of the VPB region without gaits are skipped by that verdict and every would-be skip's audit
confirms it, an audit that catches a wrong inference, the default guess's fit and the re-solves
next to certified gaits, and the paper grid, where nothing is inferred."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tslip_opt import least_violation as lv
from tslip_opt.ranking import compare, format_comparison
from tslip_opt.results import case_directory, read_sweep_rows
from tslip_opt.statuses import Status
from tslip_opt.sweep_skips import Skips, skips_of
from tslip_opt.sweep_spec import load_sweep, neighbour_map

ROOT = Path(__file__).resolve().parents[1]


# -- the least-violation fit on systems whose answer is known --


def _system(g, dg):
    """(x, p) -> (g, dense dg/dx) of constraints g(x) of one variable (lists of functions)."""
    return lambda x, p: (np.array([f(x[0]) for f in g]), np.array([[f(x[0])] for f in dg]))


def _fit(g, dg, x0, lbx=-10.0, ubx=10.0, lbg=0.0, ubg=0.0):
    box = tuple(np.array([v]) for v in (lbx, ubx))
    rows = tuple(np.full(len(g), v) for v in (lbg, ubg))
    return lv.least_violation(_system(g, dg), np.array([x0]), None, box + rows, 1e-10)


def _one(x):
    return 1.0


def test_fit_finds_a_root_where_there_is_one():
    fit = _fit([lambda x: x**2 - 4], [lambda x: 2 * x], 3.0)
    assert fit.verdict == lv.FEASIBLE and abs(fit.x[0] - 2) < 1e-9 and fit.violation <= 1e-10


def test_fit_ends_at_the_violations_minimum_where_there_is_none():
    """x = 1 and x = 3 at once: no root; the violation's minimum is at x = 2, violation 1."""
    fit = _fit([lambda x: x - 1, lambda x: x - 3], [_one, _one], 7.0)
    assert fit.verdict == lv.INFEASIBLE
    assert abs(fit.x[0] - 2) < 1e-6 and abs(fit.violation - 1) < 1e-6
    assert fit.stationarity <= lv.STATIONARITY * fit.violation


def test_fit_stops_at_a_bound_and_reads_inequalities_by_their_bounds():
    """x = 0 with x in [1, 2]: the nearest point is the bound x = 1 (violation 1); an
    inequality x <= 3 is met inside its bounds (a root, with no equality to meet)."""
    at_bound = _fit([lambda x: x], [_one], 1.5, lbx=1.0, ubx=2.0)
    assert at_bound.verdict == lv.INFEASIBLE and at_bound.x[0] == 1.0
    assert abs(at_bound.violation - 1) < 1e-12
    inside = _fit([lambda x: x], [_one], 5.0, lbg=-np.inf, ubg=3.0)
    assert inside.verdict == lv.FEASIBLE and inside.x[0] <= 3.0 + 1e-10  # to the tolerance


def test_a_nearly_feasible_stationary_point_is_no_verdict():
    """x = 0 and x = 2e-8: stationary at x = 1e-8, violation 1e-8, below ``VIOLATION_FLOOR``."""
    fit = _fit([lambda x: x, lambda x: x - 2e-8], [_one, _one], 0.3)
    assert fit.verdict == lv.UNDECIDED and abs(fit.violation - 1e-8) < 1e-12


def test_a_sweep_chain_runs_blas_on_one_thread(monkeypatch):
    """``run_chain`` (the task of every engine: --jobs 1, local workers, Dask) limits BLAS to
    one thread while it solves, whatever numpy's OpenBLAS was started with."""
    from threadpoolctl import threadpool_info

    from tslip_opt import sweep_run

    def threads(*args):
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    monkeypatch.setattr(sweep_run, "_solve_chain", threads)
    assert set(sweep_run.run_chain([], [], "unused")) == {1}


# -- sweeps --


def line_sweep(tmp_path, skips: dict, speed: float, radii) -> object:
    """A line of atlas radii at ``speed`` (paper grid's problem: VPB in the world frame)."""
    data = yaml.safe_load((ROOT / "problems" / "paper_sweep.yaml").read_text())
    data["base"]["analysis"] = {"stability": False}
    data["grid"]["product"] = {"gait.speed": [speed], "vp.radius": list(radii)}
    data["output"] = {"table": "npz", "case_files": "all"}
    data["skips"] = skips
    path = tmp_path / f"line_{speed}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_sweep(path)


#: at 6 m/s: -0.4041 (the centre) has a gait, -0.4531 has none from its neighbour's gait nor
#: the built-in guess (the edge of the VPB region without gaits), and beyond it -0.502, -0.551
#: and -0.6 have no solved neighbour and no gait (IPOPT's verdicts from the guess: locally
#: infeasible with every guard)
SIX = (6.0, (-0.1102, -0.2082, -0.3061, -0.4041, -0.4531, -0.502, -0.551, -0.6))

#: at 8.5385 m/s: -0.502 is the edge; -0.551 has a gait IPOPT finds from the built-in guess
#: (Newton's method from the guess, the verdict before the fit, found none: a wrong skip)
EIGHT = (8.5385, (-0.2082, -0.3061, -0.4041, -0.502, -0.551, -0.6))


def _run(sweep, out):
    from tslip_opt.sweep_run import run_sweep

    lines = []
    results = run_sweep(sweep, out, progress=False, log=lines.append)
    rows = {r["case_id"]: r for r in read_sweep_rows(out)}
    return {r["case_id"]: r for r in results}, rows, lines


def test_cases_beyond_the_edge_are_skipped_by_their_local_verdict(tmp_path):
    """Seed 0 draws -0.502 for the audit (of 0.5), not -0.551 and -0.6: those are skipped on
    the fits' verdicts (every guard at a point of local infeasibility, from their neighbour's
    points and from the default guess); -0.502 is solved and confirmed
    without a gait; the edge -0.4531 and every case with a solved neighbour are solved."""
    results, rows, lines = _run(
        line_sweep(tmp_path, {"infer": True, "audit_fraction": 0.5, "seed": 0}, *SIX),
        tmp_path / "o",
    )
    ids = {r: f"speed=6_radius={r}" for r in ("-0.4531", "-0.502", "-0.551", "-0.6")}
    edge, audited = rows[ids["-0.4531"]], rows[ids["-0.502"]]
    assert edge["status"] == Status.NOT_CONVERGED and not edge.get("skip_audit")
    assert audited["status"] == Status.NOT_CONVERGED and audited["skip_audit"] == "confirmed"
    assert sum(r["status"] == Status.SUCCESS for r in rows.values()) == 4
    for r, before in (("-0.551", "-0.502"), ("-0.6", "-0.551")):
        assert rows[ids[r]]["status"] == Status.SKIPPED == "skipped (inferred)"
        assert "point of local infeasibility" in rows[ids[r]]["message"]
        record = json.loads((case_directory(tmp_path / "o", ids[r]) / "skipped.json").read_text())
        fits = record["inference"]["fits"]
        assert record["inference"]["failed_neighbours"] == [ids[before]]
        assert set(fits) == {"leg_length", "grf", "apex"}
        for guard, guard_fits in fits.items():
            starts = [fit["start"] for fit in guard_fits]
            assert starts == [f"neighbour {ids[before]} ({guard})", "default guess"]
            fit = guard_fits[0]  # (from the guess: locally infeasible or undecided, no root)
            assert fit["verdict"] == lv.INFEASIBLE
            assert fit["largest_violation"] >= lv.VIOLATION_FLOOR
            assert fit["stationarity"] <= lv.STATIONARITY * fit["largest_violation"]
            assert guard_fits[1]["verdict"] in (lv.INFEASIBLE, lv.UNDECIDED)
    assert lines == [
        "inferred skips: 2 cases skipped (inferred), 1 more audited by a full solve: "
        "1 confirmed without a gait, 0 wrong inferences"
    ]
    text = format_comparison(
        compare([tmp_path / "o"], "positive_hip_work"), "positive_hip_work", None
    )
    assert f"2 skipped (inferred, not solved): {ids['-0.551']}, {ids['-0.6']}" in text


def test_every_would_be_skip_is_confirmed_by_its_audit(tmp_path):
    """``audit_fraction: 1``: each would-be skip of the 6 m/s line is solved in full; none
    certifies, and the gaits certified are the four of the line's cases with a solved
    neighbour or a gait from the guess (as with skips off: the audits are those solves)."""
    results, _, lines = _run(
        line_sweep(tmp_path, {"infer": True, "audit_fraction": 1.0}, *SIX), tmp_path / "on"
    )
    audits = {c: r.get("skip_audit") for c, r in results.items() if r.get("skip_audit")}
    assert audits == {f"speed=6_radius={r}": "confirmed" for r in ("-0.502", "-0.551", "-0.6")}
    assert lines[0].endswith("3 confirmed without a gait, 0 wrong inferences")
    certified = {c for c, r in results.items() if r["status"] == Status.SUCCESS}
    assert certified == {f"speed=6_radius={r}" for r in SIX[1][:4]}


def test_a_fit_that_reaches_a_root_is_solved_from_it(tmp_path):
    """At 8.5385 m/s the fit from the edge's point reaches the gait of -0.551 (the case the
    Newton verdict skipped wrongly): it is certified from that root, -0.6 from its gait."""
    results, rows, lines = _run(
        line_sweep(tmp_path, {"infer": True, "audit_fraction": 0.0}, *EIGHT), tmp_path / "o"
    )
    assert results["speed=8.5385_radius=-0.551"]["start"] == "root of the least-violation fit"
    assert rows["speed=8.5385_radius=-0.551"]["status"] == Status.SUCCESS
    assert rows["speed=8.5385_radius=-0.6"]["status"] == Status.SUCCESS
    assert lines == []  # nothing skipped


def test_the_verdict_fits_from_the_default_guess_too(tmp_path):
    """An atlas line (problems/atlas.yaml's problem) whose -0.3796 borders only the edge
    -0.4531 (no gait): the fits from the edge's points end at points of local infeasibility,
    yet the case has a gait IPOPT finds from the built-in guess; the fit from the guess
    reaches it, so the case is certified, not skipped (the review's wrong skip)."""
    data = yaml.safe_load((ROOT / "problems" / "atlas.yaml").read_text())
    data["base"]["analysis"] = {"stability": False}
    radii = [-0.3796, -0.4531, -0.3061, -0.2082, -0.1102]  # -0.3796: next to -0.4531 only
    data["grid"] = {**data["grid"], "product": {"gait.speed": [6.4615], "vp.radius": radii}}
    data["output"] = {"table": "npz", "case_files": "all"}
    data["skips"] = {"infer": True, "audit_fraction": 0.0}
    (tmp_path / "line.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    results, rows, lines = _run(load_sweep(tmp_path / "line.yaml"), tmp_path / "o")
    assert rows["speed=6.4615_radius=-0.4531"]["status"] == Status.NOT_CONVERGED
    assert rows["speed=6.4615_radius=-0.3796"]["status"] == Status.SUCCESS
    assert results["speed=6.4615_radius=-0.3796"]["start"] == "root of the least-violation fit"
    assert lines == []


def test_no_case_without_a_gait_is_left_unstarted_from_a_certified_neighbour(tmp_path):
    """An atlas corner (5 x 5 cases, skips inferred, --jobs 1) where the continuation reaches
    the cases below the VPB region's edge at 8.5 m/s before their neighbours certify: each
    case ending without a gait (or skipped) next to a certified case was solved again from that
    gait (its record lists the neighbour as a start); the re-solves certify cases the first
    pass left without a gait (8.5385 m/s at -0.6 m, among others)."""
    data = yaml.safe_load((ROOT / "problems" / "atlas.yaml").read_text())
    data["base"]["analysis"] = {"stability": False}
    product = {"gait.speed": [6.4615, 7.1538, 7.8462, 8.5385, 9.2308],
               "vp.radius": [-0.6, -0.5265, -0.4531, -0.3796, -0.3061]}
    data["grid"] = {**data["grid"], "product": product}
    data["output"] = {"table": "npz", "case_files": "all"}
    data["skips"] = {"infer": True, "audit_fraction": 0.0}
    (tmp_path / "corner.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    sweep = load_sweep(tmp_path / "corner.yaml")
    _, rows, _ = _run(sweep, tmp_path / "o")
    certified = {c for c, r in rows.items() if r["status"] == Status.SUCCESS}
    assert "speed=8.5385_radius=-0.6" in certified
    around = neighbour_map(list(sweep.cases))
    for case_id in set(rows) - certified:
        near = [nb.case_id for nb in around[case_id] if nb.case_id in certified]
        if not near:
            continue
        assert rows[case_id]["status"] != Status.SKIPPED, case_id
        record = json.loads((case_directory(tmp_path / "o", case_id) / "solution.json").read_text())
        starts = [s["start"] for s in record["solver"]["starts"]]
        assert any(s.startswith(f"neighbour {nb}") for s in starts for nb in near), case_id


def test_a_resumed_sweep_keeps_its_skips_unless_told(tmp_path):
    """A finished sweep run again keeps its skips (identical problem, this version), as it keeps
    its failures; ``retry_failed`` plans them again (``retry``), and a
    sweep that no longer infers skips (``infer: false``) solves them."""
    from tslip_opt.sweep_run import resume_plan

    sweep = line_sweep(tmp_path, {"infer": True, "audit_fraction": 0.0}, *SIX)
    _, rows, _ = _run(sweep, tmp_path / "o")
    skipped = {c for c, r in rows.items() if r["status"] == Status.SKIPPED}
    assert skipped
    plan = resume_plan(sweep, tmp_path / "o")
    assert {c for c, kind in plan.items() if kind == "failed"} >= skipped
    assert all(resume_plan(sweep, tmp_path / "o", retry_failed=True)[c] == "retry" for c in skipped)
    results, rows, _ = _run(sweep, tmp_path / "o")
    assert not skipped & set(results) and all(rows[c]["status"] == Status.SKIPPED for c in skipped)
    off = line_sweep(tmp_path, {"infer": False}, *SIX)
    assert all(resume_plan(off, tmp_path / "o")[c] == "retry" for c in skipped)


def test_an_audit_catches_a_wrong_inference_and_the_sweep_goes_on(tmp_path, monkeypatch):
    """A verdict made wrong on purpose (every guard "infeasible" at the gait of -0.551): the
    audit (fraction 1) certifies the gait, counts and prints a wrong inference, and -0.6 is
    solved from it (certified: a solved neighbour)."""
    from tslip_opt import strategy

    def wrong(problem, guards, points, guess):
        fit = {"verdict": lv.INFEASIBLE, "largest_violation": 1.0, "stationarity": 0.0}
        return strategy.Verdict({g: [("made up", fit)] for g in guards}, {})

    monkeypatch.setattr(strategy, "local_verdict", wrong)
    results, rows, lines = _run(
        line_sweep(tmp_path, {"infer": True, "audit_fraction": 1.0}, *EIGHT), tmp_path / "o"
    )
    caught = rows["speed=8.5385_radius=-0.551"]
    assert caught["status"] == Status.SUCCESS and caught["skip_audit"] == "wrong inference"
    assert rows["speed=8.5385_radius=-0.6"]["status"] == Status.SUCCESS
    assert "neighbour speed=8.5385_radius=-0.551" in results["speed=8.5385_radius=-0.6"]["start"]
    assert lines[0].endswith("0 confirmed without a gait, 1 wrong inferences")
    assert lines[1] == (
        "  wrong inference: speed=8.5385_radius=-0.551 would have been skipped, and its audit "
        "certified a gait"
    )


def test_the_paper_grid_infers_no_skip(tmp_path):
    """The paper grid with skips inferred (no audit) skips no case (its cases without a gait
    all border a gait: solved, never inferred) and certifies the same cases as without."""
    data = yaml.safe_load((ROOT / "problems" / "paper_sweep.yaml").read_text())
    data["base"]["analysis"] = {"stability": False}
    certified = {}
    for infer in (False, True):
        data["skips"] = {"infer": infer, "audit_fraction": 0.0}
        (tmp_path / f"{infer}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
        sweep = load_sweep(tmp_path / f"{infer}.yaml")
        _, rows, lines = _run(sweep, tmp_path / str(infer))
        assert not [c for c, r in rows.items() if r["status"] == Status.SKIPPED] and not lines
        certified[infer] = {c for c, r in rows.items() if r["status"] == Status.SUCCESS}
    assert len(certified[False]) >= 24 and certified[True] == certified[False]


@pytest.mark.parametrize("name", ["atlas.yaml", "paper_sweep.yaml"])
def test_skips_are_inferred_in_large_sweeps_and_the_audit_draw_is_seeded(name):
    """``infer: auto`` (the default) infers in sweeps of 200 cases or more (the atlas, not the
    paper grid), with a tenth of the would-be skips audited; the audit draws its fraction of
    the cases, others with another seed."""
    sweep = load_sweep(ROOT / "problems" / name)
    assert sweep.infer_skips == (name == "atlas.yaml")
    note = "(skips.infer: auto, >= 200 cases; `skips: {infer: false}` solves every case)"
    assert sweep.auto_skips_note() == (f" {note}" if name == "atlas.yaml" else "")
    assert skips_of(sweep).audit_fraction == 0.1
    draws = [Skips(True, 0.1, seed=0).audited(c.case_id) for c in sweep.cases]
    if name == "atlas.yaml":
        assert abs(sum(draws) / len(draws) - 0.1) < 0.02
    assert draws == [skips_of(sweep).audited(c.case_id) for c in sweep.cases]  # defaults
    assert draws != [Skips(True, 0.1, seed=1).audited(c.case_id) for c in sweep.cases]
