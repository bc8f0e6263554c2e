"""``solve`` and ``load`` return the same solution type; a sweep's results are one type."""
import json

import numpy as np

import tslip_opt
from tslip_opt.files import jsonable
from tslip_opt.results import SweepResult, load
from tslip_opt.solution import Solution, write_solution

from .conftest import problem


def as_written(value):
    """``value`` as solution.json holds it (NaN as null, tuples as lists)."""
    return json.loads(json.dumps(jsonable(value)))


def test_a_solved_gait_and_the_same_gait_read_back_are_one_type(tmp_path):
    sol = tslip_opt.solve(problem(4.0, 0.4, "body"))
    assert sol.success, sol.message
    write_solution(tmp_path, sol)
    back = load(tmp_path)
    assert type(back) is type(sol) is Solution is tslip_opt.SavedSolution
    assert back.directory == tmp_path and sol.directory is None
    # the same fields, in the same units
    assert back.problem == sol.problem and back.status == sol.status and back.success
    assert back.message == sol.message and back.stability == as_written(sol.stability)
    it, it_back = sol.raw.iterate, back.raw.iterate
    assert np.array_equal(it.X, it_back.X) and np.array_equal(it.D, it_back.D)
    assert it.takeoff == it_back.takeoff and back.raw.objective == sol.raw.objective
    assert np.array_equal(back.params, sol.params) and np.array_equal(back.phases, sol.phases)
    assert back.attempts == tuple(tuple(a) for a in sol.attempts)
    for name in ("work", "energy", "cost_of_transport", "metrics"):
        assert getattr(back, name) == as_written(getattr(sol, name)) != {}
    assert back.data == as_written(sol.data)  # the document, as written
    assert set(back.trajectory) == set(sol.trajectory)
    assert np.array_equal(back.trajectory["hip_torque"], sol.trajectory["hip_torque"])
    # a new status of the read-back gait is its document's too (written as it says)
    changed = back.with_status("not_certified", "stability redone", stability={"stable": False})
    assert changed.data["status"] == "not_certified"
    assert changed.data["message"] == "stability redone"
    assert changed.data["stability"] == {"stable": False} and back.data["status"] == "success"
    assert changed.data["work"] == back.data["work"]  # the other sections kept
    write_solution(tmp_path / "again", changed)
    again = load(tmp_path / "again")
    assert again.status == "not_certified" and again.stability == {"stable": False}
    assert back.objective_value() == sol.objective_value()
    from matplotlib.figure import Figure

    from tslip_opt.figures import grf_figure, work_figure

    # a figure of a fresh solve, as of one read back (nothing written)
    assert isinstance(work_figure(sol), Figure) and isinstance(grf_figure(back), Figure)


def test_a_sweep_result_is_what_sweep_returns():
    from tslip_opt import public

    assert public.SweepResult is SweepResult
    assert tslip_opt.SweepResult is SweepResult
    rows = ({"status": "success", "gait.speed": 4.0, "vp.radius": 0.4},
            {"status": "not_converged", "grid.gait.speed": 6.0, "grid.vp.radius": -0.2})
    sweep = SweepResult(".", rows)
    assert sweep.certified == rows[:1] and sweep.failed == rows[1:]
    assert sweep.speeds == [4.0, 6.0] and sweep.radii == [-0.2, 0.4]
