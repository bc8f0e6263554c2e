"""The objectives: one entry per objective, read by the spec (its names), the transcription (its
NLP expression) and the analysis (its value re-evaluated on a certified step).

Each objective is dimensionless. In the NLP, an entry's ``integrand`` (a stance power density of
the ``StancePower`` quantities, smoothed where it has a kink) is integrated over the stance as
the quadrature ``quadrature``, and ``nlp`` turns the ``terms`` of one step into the objective;
the analysis evaluates ``evaluate`` on the ``terms`` of the re-simulated step, exactly (no
smoothing), so that designs can be ranked by any objective. NumPy and CasADi both work on
these expressions; the module imports neither.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class StancePower:
    """What an integrand may read at one instant of stance: the hip power (W), the leg's
    (spring + damper, W), the damper's (W), the hip torque (N m) and a smoothed |.|."""

    hip: object
    leg: object
    damper: object
    torque: object
    abs: Callable  # smooth |x| of a power: sqrt(x^2 + delta^2), delta = 1e-3 m g sqrt(g l0)


@dataclass(frozen=True)
class Objective:
    """A registered objective (module docstring)."""

    name: str
    unit: str  # what it measures, in which units
    nlp: Callable  # (NLP terms of one step) -> the objective (CasADi)
    evaluate: Callable | None = None  # (analysis terms of a re-simulated step) -> float
    quadrature: str | None = None  # the name of its stance integral in the NLP terms
    integrand: Callable | None = None  # (StancePower) -> the quadrature's integrand


def _per_mgL(quadrature: str) -> Callable:
    """A stance integral per distance and body weight (NLP terms)."""
    return lambda t: t[quadrature] / t["mgL"]


def _work(element: str, kind: str) -> Callable:
    """Work of ``element`` ("hip", "leg", "damper") per distance and body weight from the
    analysis's work breakdown: "positive", "net", "absolute" (positive minus negative) or
    "dissipated" (minus the net)."""

    def value(t):
        w = t["work"][element]
        joules = {"positive": lambda: w["positive"], "net": lambda: w["net"],
                  "absolute": lambda: w["positive"] - w["negative"],
                  "dissipated": lambda: -w["net"]}[kind]()
        return joules / t["mgL"]

    return value


#: the targets of ``target_least_squares`` (``spec.Targets``) and the deviation of each that
#: costs 1
TARGET_NAMES = ("duty_factor", "touchdown_angle_deg", "mean_trunk_angle_deg",
                "peak_vertical_grf_bw")
TARGET_SCALES = (0.05, 5.0, 5.0, 0.5)


def target_deviations(measured: dict, targets: dict) -> float:
    """``target_least_squares`` of a step: the sum of squared scaled deviations of its
    ``measured`` target quantities from the ``targets`` given (by ``TARGET_NAMES``)."""
    return sum(((measured[n] - targets[n]) / s) ** 2
               for n, s in zip(TARGET_NAMES, TARGET_SCALES) if targets.get(n) is not None)


OBJECTIVES = (
    Objective("positive_hip_work", "positive hip work per distance / (m g)",
              _per_mgL("hip_positive"), _work("hip", "positive"), "hip_positive",
              lambda s: (s.hip + s.abs(s.hip)) / 2),
    Objective("absolute_hip_work", "absolute hip work per distance / (m g)",
              _per_mgL("hip_absolute"), _work("hip", "absolute"), "hip_absolute",
              lambda s: s.abs(s.hip)),
    Objective("hip_cot_net", "net hip work / (m g step length)", _per_mgL("hip_net"),
              _work("hip", "net"), "hip_net", lambda s: s.hip),
    Objective("hip_torque_squared",
              "time integral of the hip torque squared / ((m g l0)^2 step time)",
              lambda t: t["torque_squared"] / (t["mgl0"] ** 2 * t["step_time"]),
              lambda t: t["torque_squared"] / (t["mgl0"] ** 2 * t["step_time"]),
              "torque_squared", lambda s: s.torque**2),
    Objective("damper_work", "work dissipated by the damper per distance / (m g)",
              lambda t: -t["damper_net"] / t["mgL"], _work("damper", "dissipated"), "damper_net",
              lambda s: s.damper),
    Objective("absolute_leg_work",
              "absolute work of the leg (spring + damper) per distance / (m g)",
              _per_mgL("leg_absolute"), _work("leg", "absolute"), "leg_absolute",
              lambda s: s.abs(s.leg)),
    Objective("peak_hip_torque", "peak |hip torque| / (m g l0)",
              lambda t: t["peak"] / t["mgl0"], lambda t: t["peak"] / t["mgl0"]),
    Objective("target_least_squares",
              "sum of squared scaled deviations from the targets (duty factor, touch-down angle, "
              "mean trunk angle, peak vertical GRF)", lambda t: t["target_lsq"],
              lambda t: t.get("target_lsq")),
)
REGISTRY = {o.name: o for o in OBJECTIVES}
NAMES = tuple(REGISTRY)
QUADRATURES = {o.quadrature: o for o in OBJECTIVES if o.quadrature is not None}


def evaluate_all(terms: dict) -> dict:
    """Every objective with a numeric evaluation, on the analysis ``terms`` of one step: work
    (the work breakdown), mgL (body weight times step length), mgl0, step_time (s),
    torque_squared (the stance integral of the hip torque squared, N^2 m^2 s), peak (the
    peak |hip torque|, N m) and, with targets, target_lsq (``target_deviations``); an
    objective whose terms are absent (no targets) is left out."""
    values = {o.name: o.evaluate(terms) for o in OBJECTIVES if o.evaluate is not None}
    return {name: float(v) for name, v in values.items() if v is not None}
