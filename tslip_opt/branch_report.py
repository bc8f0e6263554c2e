"""Bifurcation diagrams of a continued branch (``tslip-opt continue``'s ``branch.json``): the
parameter against a measure of each gait, solid where the gait is stable and dashed where it
is not, special points marked and labelled; and the branch's tables. Reads the saved records
only (the results layer: no CasADi)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import SpecError
from .figures import Figures, pyplot

#: measure -> (its label with unit, how it is read from a point record)
MEASURES = {
    "damping": ("damping (N s/m^2)", lambda p: p["design"].get("damping")),
    "touchdown_angle_deg": (
        "touch-down angle (deg)",
        lambda p: p["design"].get("touchdown_angle_deg"),
    ),
    "hip_cot_positive": ("positive hip CoT", lambda p: p.get("hip_cot_positive")),
    "spectral_radius": ("spectral radius of the return map", lambda p: p.get("spectral_radius")),
    "duty_factor": ("duty factor", lambda p: p.get("duty_factor")),
}
#: a segment is stable when the spectral radius at both its ends is at most 1 + this
STABLE_TOLERANCE = 1e-6
MARKERS = {
    "fold": "o",
    "stability": "s",
    "guard_switch": "^",
    "vp_region": "D",
    "bound": "v",
    "flight_vanishes": "X",
    "foot_clearance": "x",
    "singular": "P",
}


def is_branch(directory: str | Path) -> bool:
    """Is ``directory`` a continued branch or a curve of folds (``branch.json``,
    ``folds.json``)?"""
    return any((Path(directory) / name).is_file() for name in ("branch.json", "folds.json"))


def read_branch_json(directory: str | Path) -> dict:
    """The ``branch.json`` of ``directory``; a one-line ``SpecError`` when it is not readable."""
    path = Path(directory) / "branch.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        for p in data["points"]:
            float(p["parameter"]), p["status"], p["design"]
        data["special_points"], data["ends"], data["parameter"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SpecError(f"{path}: not a readable branch of tslip-opt continue ({exc})") from None
    return data


def _value(point: dict, measure: str) -> float:
    """The measure of a point record (NaN where it has none)."""
    value = MEASURES[measure][1](point)
    return float("nan") if value is None else float(value)


def _stable(point: dict) -> bool | None:
    """Is the gait of a certified point stable (None: no multipliers)?"""
    radius = point.get("spectral_radius")
    return None if radius is None else radius <= 1 + STABLE_TOLERANCE


def segments(points: list, measure: str) -> dict:
    """(x, y) runs of consecutive certified points by style ("stable", "unstable", "unknown"),
    NaN between segments (matplotlib breaks a line there)."""
    runs = {"stable": ([], []), "unstable": ([], []), "unknown": ([], [])}
    for a, b in zip(points, points[1:]):
        if a["status"] != "success" or b["status"] != "success":
            continue
        if a.get("branch", 0) != b.get("branch", 0):  # a branch switched onto starts
            continue
        kinds = {_stable(a), _stable(b)}
        style = "unknown" if None in kinds else "stable" if kinds == {True} else "unstable"
        xs, ys = runs[style]
        xs += [a["parameter"], b["parameter"], np.nan]
        ys += [_value(a, measure), _value(b, measure), np.nan]
    return runs


def diagram(data: dict, measure: str):
    """The bifurcation diagram of a branch in ``measure``: a figure."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    styles = {"stable": ("-", "#1a7f37"), "unstable": ("--", "#b2182b"), "unknown": (":", "0.4")}
    for name, (xs, ys) in segments(data["points"], measure).items():
        if xs:
            ax.plot(xs, ys, styles[name][0], color=styles[name][1], label=name)
    failed = [p for p in data["points"] if p["status"] != "success"]
    if failed:
        ax.plot(
            [p["parameter"] for p in failed],
            [_value(p, measure) for p in failed],
            "x",
            color="k",
            label="not certified",
        )
    for s in data["special_points"]:
        point = data["points"][s["index"]]
        x, y = s["parameter"], _value(point, measure)
        ax.plot([x], [y], MARKERS.get(s["type"], "*"), color="k", mfc="none", label="_special")
        ax.annotate(
            s["type"].replace("_", " "),
            (x, y),
            textcoords="offset points",
            xytext=(4, 4),
            fontsize=7,
        )
    ax.set_xlabel(data["parameter"])
    ax.set_ylabel(MEASURES[measure][0])
    ax.set_title(f"{MEASURES[measure][0]} along the branch in {data['parameter']}")
    ax.legend(fontsize=7)
    return fig


def drawn_measures(data: dict) -> list[str]:
    """The measures worth a diagram: those with a value at two or more certified points that
    vary along the branch."""
    out = []
    for name in MEASURES:
        values = [_value(p, name) for p in data["points"] if p["status"] == "success"]
        finite = [v for v in values if np.isfinite(v)]
        if len(finite) >= 2 and max(finite) - min(finite) > 1e-9 * max(1.0, abs(max(finite))):
            out.append(name)
    return out


def branch_figures(data: dict, figs: Figures) -> None:
    """A bifurcation diagram per measure worth one, into ``figs``."""
    for name in drawn_measures(data):
        figs.add(f"branch_{name}", f"Bifurcation diagram: {MEASURES[name][0]}", diagram(data, name))


def branch_tables(data: dict) -> list[tuple]:
    """The report's tables of a branch: how each direction ended, its special points, its
    points."""
    ends = [(d, why) for d, why in data["ends"].items()]
    special = [
        (s["type"], s["parameter"], s.get("parameter_error"), s["index"], s.get("note"))
        for s in data["special_points"]
    ]
    points = [
        (
            i,
            p["parameter"],
            p["status"],
            p.get("special"),
            p.get("takeoff_condition"),
            p.get("duty_factor"),
            p.get("spectral_radius"),
            json.dumps(p["held"]) if p.get("held") else "",
        )
        for i, p in enumerate(data["points"])
    ]
    return [
        ("table", "How the branch ends", ["direction", "why"], ends),
        ("table", "Special points", ["type", "parameter", "error bound", "point", "what"], special),
        ("figures",),
        (
            "table",
            "Points",
            [
                "point",
                "parameter",
                "status",
                "special",
                "take-off",
                "duty factor",
                "spectral radius",
                "held",
            ],
            points,
        ),
    ]


def read_folds_json(directory: str | Path) -> dict:
    """The ``folds.json`` of ``directory``; a one-line ``SpecError`` when it is not readable."""
    path = Path(directory) / "folds.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        for f in data["folds"]:
            float(f["fold_in_value"]), f["failure"]
        data["parameter"], data["fold_in"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SpecError(
            f"{path}: not a readable curve of folds of tslip-opt continue ({exc})"
        ) from None
    return data


def fold_diagram(data: dict):
    """The curve of folds: the fold's parameter against the second parameter, the existence
    boundary of the family (values where the fold was lost marked on the axis)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    found = [f for f in data["folds"] if f["failure"] is None]
    ax.plot(
        [f["fold_in_value"] for f in found],
        [f["parameter"] for f in found],
        "o-",
        color="k",
        label="fold",
    )
    lost = [f["fold_in_value"] for f in data["folds"] if f["failure"] is not None]
    if lost:
        ax.plot(
            lost,
            [min((f["parameter"] for f in found), default=0.0)] * len(lost),
            "x",
            color="#b2182b",
            label="fold lost",
        )
    ax.set_xlabel(data["fold_in"])
    ax.set_ylabel(f"{data['parameter']} at the fold")
    ax.set_title(f"folds in {data['parameter']} along {data['fold_in']}")
    ax.legend(fontsize=7)
    return fig


def report_page(directory: str | Path, figs: Figures) -> tuple[str, list]:
    """(title, blocks) of the report of a branch or a curve of folds, its figures into
    ``figs``."""
    if (Path(directory) / "branch.json").is_file():
        data = read_branch_json(directory)
        branch_figures(data, figs)
        title = f"tslip-opt branch in {data['parameter']} ({len(data['points'])} points)"
        return title, branch_tables(data)
    data = read_folds_json(directory)
    figs.add("folds", "Curve of folds (the existence boundary of the family)", fold_diagram(data))
    rows = [
        (
            f["fold_in_value"],
            f.get("parameter"),
            f.get("parameter_error"),
            f.get("status"),
            f.get("takeoff_condition"),
            f["failure"],
        )
        for f in data["folds"]
    ]
    header = [data["fold_in"], data["parameter"], "error bound", "status", "take-off", "failure"]
    return (
        f"tslip-opt folds in {data['parameter']} along {data['fold_in']}",
        [("figures",), ("table", "Folds", header, rows)],
    )
