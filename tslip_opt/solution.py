"""Solutions: the optimised gait in physical terms, its JSON form and writing it atomically.
``Solution`` is what ``api.solve`` returns and what ``results.load`` reads back (NumPy only: no
CasADi, so saved results are shown, compared and reported without the solver).

``solution.json`` uses SI units and the paper's degrees (see README); hip torque is the torque
of the trunk on the leg, counter-clockwise positive. The ``nlp`` section keeps the node
trajectory so that a later solve can warm-start from the file.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from . import conventions as cv
from .files import atomic_write, npz_bytes, write_json
from .iterate import RawSolve
from .objectives import REGISTRY
from .parameters import PARAM_INDEX, parameter_vector, with_design
from .results import SCHEMA_VERSION, iterate_from_solution, trajectory_labels
from .statuses import Status

ANALYSIS_KEYS = ("work", "energy", "cost_of_transport", "metrics", "objectives")


@dataclass(frozen=True)
class Solution:
    """A solved (or failed) gait: the problem, the NLP result and, once verified, its
    certificate, analysis and trajectory; returned by ``api.solve`` and, read back from its
    files, by ``results.load``. Units: SI and the paper's degrees (solution.json, see README);
    ``data`` is the solution.json document, ``work`` (J per step), ``energy`` (J),
    ``cost_of_transport`` (-), ``metrics`` and ``stability`` its sections, ``trajectory`` the
    arrays of trajectory.npz (``results.TRAJECTORY_COLUMNS`` gives their columns and units)."""

    problem: Any  # spec.Problem
    raw: RawSolve  # read back: its iterate and what the solver said (``key`` None)
    status: Status = Status.UNVERIFIED
    message: str = ""
    verification: dict = field(default_factory=dict)
    attempts: tuple = ()  # an ``api.Attempt`` of every strategy tried
    starts: tuple = ()  # in a sweep: (start label, attempts) of every start tried, this one last
    trajectory: dict = field(default_factory=dict)  # dense re-simulated step (arrays), see verify
    analysis: dict = field(default_factory=dict)  # work, energy, cost_of_transport, metrics
    stability: dict = field(default_factory=dict)  # Floquet multipliers (see stability)
    optimisation: dict = field(default_factory=dict)  # design search (see design_search), if any
    directory: Path | None = None  # where it was read from (``results.load``)
    document: dict | None = field(default=None, repr=False, compare=False)  # the file read

    @property
    def params(self) -> np.ndarray:
        """Model parameter vector with the optimised design values."""
        return with_design(parameter_vector(self.problem), self.raw.iterate.D)

    @cached_property
    def data(self) -> dict:
        """The solution.json document: the file read back, else ``to_dict()``."""
        return self.to_dict()

    def section(self, name: str) -> dict:
        """A section of the document (``work``, ``energy``, ``metrics``, ...); {} when absent."""
        return self.data.get(name) or {}

    work = property(lambda self: self.section("work"), doc="Work per element (J per step).")
    energy = property(lambda self: self.section("energy"), doc="CoM energy statistics (J).")
    cost_of_transport = property(lambda self: self.section("cost_of_transport"), doc="Hip CoT (-).")
    metrics = property(lambda self: self.section("metrics"), doc="Scalar gait metrics.")

    @property
    def touchdown_state(self) -> np.ndarray:
        return self.raw.iterate.X[0]

    @property
    def phases(self) -> np.ndarray:
        """(compression, decompression, flight) durations in s."""
        return self.raw.iterate.T

    @property
    def node_times(self) -> np.ndarray:
        """Time since touch-down of every stance node (s)."""
        it = self.raw.iterate
        nd = len(it.X) - 1 - it.nc
        return np.r_[
            np.linspace(0, it.T[0], it.nc + 1), it.T[0] + np.linspace(0, it.T[1], nd + 1)[1:]
        ]

    @property
    def success(self) -> bool:
        return self.status == Status.SUCCESS

    def objective_value(self) -> float | None:
        """The weighted objective of the gait, each term re-evaluated on the certified step
        (analysis, no smoothing); None when the gait was not analysed."""
        values = self.analysis.get("objectives", {})
        terms = self.problem.objective
        if not all(term.name in values for term in terms):
            return None
        return float(sum(term.weight * values[term.name] for term in terms))

    def objective_record(self) -> dict:
        """``objective`` of solution.json: the physical value and its terms, apart from the NLP's
        value, which adds the smoothing of |power| and, without the exact VP torque, the
        penalty on torque jumps."""
        value = self.objective_value()
        values = self.analysis.get("objectives", {})
        return {"value": value, "nlp_value": self.raw.objective,
                "nlp_minus_value": None if value is None else self.raw.objective - value,
                "terms": [{"name": t.name, "weight": t.weight, "value": values.get(t.name),
                           "unit": REGISTRY[t.name].unit}
                          for t in self.problem.objective]}

    def with_status(self, status: Status, message: str, **changes) -> Solution:
        """A copy with a new status and message (and any other fields given); of a solution
        read back, its document says the same (``_DOCUMENT_SECTIONS``)."""
        new = replace(self, status=status, message=message, **changes)
        if self.document is None:
            return new
        fixed = set(changes) - set(_DOCUMENT_SECTIONS) - {"trajectory", "directory"}
        if fixed:
            raise ValueError(f"a solution read back keeps its {', '.join(sorted(fixed))}")
        document = {**self.document, "status": status, "message": message}
        for name in changes.keys() & _DOCUMENT_SECTIONS.keys():
            document.update(_DOCUMENT_SECTIONS[name](new))
        return replace(new, document=document)

    def to_dict(self) -> dict:
        """The JSON form (see module docstring); of a solution read back, the file's."""
        if self.document is not None:
            return self.document
        pr, raw, it = self.problem, self.raw, self.raw.iterate
        P = self.params
        X0 = it.X[0]
        step_time = float(np.sum(it.T))
        return {
            "schema_version": SCHEMA_VERSION,
            "status": self.status,
            "message": self.message,
            "model": {
                "mass": pr.model.mass,
                "inertia": pr.model.inertia,
                "leg_stiffness": float(P[PARAM_INDEX["leg_stiffness"]]),
                "leg_rest_length": pr.model.leg_rest_length,
                "hip_to_com": pr.model.hip_to_com,
                "trunk_angle_nominal_deg": pr.model.trunk_angle_deg,
                "damper": pr.model.damper,
                "damping": float(P[PARAM_INDEX["damping"]]),
                "gravity": pr.model.gravity,
            },
            "vp": {
                "radius": float(P[PARAM_INDEX["vp_radius"]]),
                "frame": pr.vp.frame,
                "angle_deg": float(cv.beta_to_vp_deg(P[PARAM_INDEX["vp_beta"]])),
                "mode": pr.vp.mode,
            },
            "touchdown": {
                "leg_angle_deg": float(cv.alpha_to_leg_deg(P[PARAM_INDEX["touchdown_alpha"]])),
                "x": float(X0[0]),
                "y": float(X0[1]),
                "trunk_angle_deg": float(cv.pitch_to_trunk_deg(X0[2])),
                "vx": float(X0[3]),
                "vy": float(X0[4]),
                "trunk_rate_deg_s": float(cv.pitch_rate_to_trunk_rate_deg(X0[5])),
            },
            "phases": {
                "compression_s": float(it.T[0]),
                "decompression_s": float(it.T[1]),
                "flight_s": float(it.T[2]),
            },
            "takeoff_condition": it.takeoff,
            "gait": {
                "speed": pr.gait.speed,
                "step_length": pr.gait.speed * step_time,
                "step_time": step_time,
                "duty_factor": float((it.T[0] + it.T[1]) / step_time),
            },
            "solver": _solver_record(raw, self.attempts, self.starts),
            "verification": self.verification,
            **{key: self.analysis.get(key, {}) for key in ANALYSIS_KEYS},
            "stability": self.stability,
            "optimisation": self.optimisation,
            "objective": self.objective_record(),
            "problem": pr.resolved(),
            "problem_digest": pr.digest(),
            "tslip_opt_version": __version__,  # a sweep keeps a failure only of this version
            "nlp": _nlp_record(it),
        }


def _tried_record(attempts: tuple, starts: tuple) -> dict:
    """What was tried, in the "solver" section of solution.json."""
    return {
        "attempts": [list(a) for a in attempts],
        "starts": [{"start": label, "attempts": [list(a) for a in tried]}
                   for label, tried in starts],
    }


def _solver_record(raw: RawSolve, attempts: tuple, starts: tuple) -> dict:
    """The "solver" section of solution.json: how the NLP was solved, and what was tried."""
    return {
        "iterations": raw.iterations,
        "solve_time_s": raw.solve_time_s,
        "build_time_s": raw.build_time_s,
        "ipopt_status": raw.ipopt_status,
        "converged": raw.converged,
        "objective": raw.objective,
        "takeoff_strategy": raw.key.takeoff,
        "history": [list(h) for h in raw.history],
        "compiled": raw.compiled,
        "hessian": raw.hessian,
        "method": raw.method,
        "largest_violations": [{"constraint": lbl, "amount": amt} for lbl, amt in raw.violations],
        **_tried_record(attempts, starts),
    }


def _tried(s: Solution) -> dict:
    """The "solver" section of a read-back document with what ``s`` says was tried."""
    return {"solver": {**s.document["solver"], **_tried_record(s.attempts, s.starts)}}


#: the document sections of a solution read back that a field changed by ``with_status``
#: rewrites (field -> solution -> sections)
_DOCUMENT_SECTIONS = {
    "verification": lambda s: {"verification": s.verification},
    "analysis": lambda s: {**{k: s.analysis.get(k, {}) for k in ANALYSIS_KEYS},
                           "objective": s.objective_record()},
    "stability": lambda s: {"stability": s.stability},
    "optimisation": lambda s: {"optimisation": s.optimisation},
    "attempts": _tried,
    "starts": _tried,
}


def _nlp_record(it) -> dict:
    """The "nlp" section of solution.json: the solved iterate, to warm-start from."""
    return {"nc": it.nc, "X": it.X.tolist(), "T": it.T.tolist(), "D": it.D.tolist(),
            "U": None if it.U is None else np.asarray(it.U).tolist(), "takeoff": it.takeoff}


def write_solution(directory: str | Path, solution: Solution) -> Path:
    """Write ``solution.json`` and, when there is one, ``trajectory.npz`` (its arrays labelled
    with columns and units, see ``results.trajectory_labels``) atomically into ``directory``."""
    directory = Path(directory)
    write_json(directory / "solution.json", solution.data)
    if solution.trajectory:
        # float64 samples: compressing saves little space and takes much longer
        labels = trajectory_labels(solution.trajectory)
        atomic_write(directory / "trajectory.npz", npz_bytes({**solution.trajectory, **labels}))
    return directory


def read_back(data: dict, path: Path, trajectory: dict) -> Solution:
    """The ``Solution`` of a solution.json document read from ``path`` (``results.load``): the
    document as it is, its problem validated again and the NLP result as far as the file keeps
    it; a problem or status that does not validate is a one-line ``SpecError``."""
    from .errors import SpecError
    from .spec import parse_problem

    problem = parse_problem(data["problem"], f"{path}: `problem`")
    solver = data["solver"]
    try:
        status = Status(data["status"])
    except ValueError:
        raise SpecError(f"{path}: `status` = {data['status']!r}: not a solve's status") from None
    raw = RawSolve(
        key=None, iterate=iterate_from_solution(data, path), objective=solver.get("objective"),
        converged=bool(solver.get("converged")), ipopt_status=solver.get("ipopt_status", ""),
        iterations=solver.get("iterations", 0), solve_time_s=solver.get("solve_time_s", 0.0),
        build_time_s=solver.get("build_time_s", 0.0),
        violations=tuple((v["constraint"], v["amount"])
                         for v in solver.get("largest_violations", ())),
        history=tuple(tuple(h) for h in solver.get("history", ())),
        compiled=bool(solver.get("compiled")), hessian=solver.get("hessian", "exact"),
        method=solver.get("method", "ipopt"))
    return Solution(
        problem=problem, raw=raw, status=status, message=data["message"],
        verification=data["verification"],
        attempts=tuple(tuple(a) for a in solver.get("attempts", ())),
        starts=tuple((s["start"], tuple(tuple(a) for a in s["attempts"]))
                     for s in solver.get("starts", ())),
        trajectory=trajectory, analysis={k: data.get(k) or {} for k in ANALYSIS_KEYS},
        stability=data.get("stability") or {}, optimisation=data.get("optimisation") or {},
        directory=path.parent, document=data)
