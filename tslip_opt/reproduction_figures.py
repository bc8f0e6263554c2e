"""Figures that mirror the paper's (Figs. 5, 7, 8, 15, 17): the preferred certified gait of each
case drawn over the paper's printed ranges as shaded bands (CasADi-free)."""

from __future__ import annotations

from functools import partial

import numpy as np

from .figures import Figures, pyplot, radius_color
from .reproduction_data import AVIAN_DUTY_BAND, Data, stance_averaged_cot
from .sweep_figures import thin_legend
from .sweep_summary import number

BAND = {"color": "0.85", "zorder": 0}


def _scatter(ax, rows, key, scale=1.0, label_prefix="", **style):
    """One point per gait at (speed + a small offset by VP radius, value), coloured by radius."""
    for radius, (here, xs) in _by_radius(rows).items():
        ys = [number(r, key) * scale if isinstance(key, str) else key(r) for r in here]
        ax.scatter(
            xs, ys, color=radius_color(radius), label=f"{label_prefix}r = {radius:+.1f} m", **style
        )


def _legend(ax, **style) -> None:
    """A legend with each label once (one artist per radius carries its series' label), at
    most ``thin_legend``'s entries."""
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    thin_legend(ax, 7, list(unique.values()), list(unique), **style)


def duty_grf_figure(data: Data):
    """Duty factor over the avian band (to 8 m/s only) and peak vertical GRF over 2-5 BW."""
    fig, (a, b) = pyplot().subplots(1, 2, figsize=(10, 4))
    band = AVIAN_DUTY_BAND
    a.add_patch(
        pyplot().Rectangle(
            (3.5, band.low),
            band.max_speed - 3.5,
            band.high - band.low,
            **BAND,
            label="paper: 40-60 % (band to 8 m/s)",
        )
    )
    _scatter(a, data.best, "metrics.duty_factor")
    a.axvline(AVIAN_DUTY_BAND.max_speed, color="0.5", ls=":", lw=1)
    a.set(xlabel="speed (m/s)", ylabel="duty factor (stance / step)", title="duty factor")
    b.axhspan(2, 5, **BAND, label="paper: 2-5 BW")
    _scatter(b, data.best, "metrics.peak_vertical_grf_bw")
    b.set(xlabel="speed (m/s)", ylabel="peak vertical GRF (BW)", title="peak vertical GRF")
    _legend(a)
    return fig


def damping_angles_figure(data: Data):
    """Damping over the printed 6 -> 1.5 kN s/m^2, touch-down and take-off angles over 60 -> 40."""
    fig, (a, b) = pyplot().subplots(1, 2, figsize=(10, 4))
    a.axhspan(1.5, 6.0, **BAND, label="paper: 6 -> 1.5 kN s/m^2")
    a.plot([4, 10], [6, 1.5], color="0.4", ls="--", label="paper's ends, joined")
    _scatter(a, data.best, "damping", scale=1e-3)
    a.set(xlabel="speed (m/s)", ylabel="damping (kN s/m^2)", title="damping")
    b.axhspan(40, 60, **BAND, label="paper: TD 60 -> 40 deg")
    b.plot([4, 10], [60, 40], color="0.4", ls="--")
    _scatter(b, data.best, "metrics.touchdown_leg_angle_deg", marker="o")
    _scatter(b, data.best, "metrics.takeoff_leg_angle_deg", marker="^", label_prefix="TO ")
    b.set(
        xlabel="speed (m/s)", ylabel="leg angle (deg): o touch-down, ^ take-off", title="leg angles"
    )
    _legend(a)
    return fig


def _by_radius(rows) -> dict:
    """The rows per VP radius (sorted), each group with its x positions: speed + 0.15 r."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(number(r, "vp.radius"), []).append(r)
    return {
        rv: (here, np.array([number(r, "gait.speed") + 0.15 * rv for r in here]))
        for rv, here in sorted(groups.items())
    }


def _range_bars(ax, rows, ends, alpha: float, size: float, mark_label: str) -> None:
    """A min-max bar per gait and a black dot inside it (``ends(row)``: low, high, dot) at
    speed + 0.15 r, coloured by radius: one line set and one scatter per radius (a bar patch
    per gait costs seconds per thousand gaits; 5 pt is about the 0.1 m/s the bars were)."""
    for rv, (here, xs) in _by_radius(rows).items():
        low, high, mark = np.array([ends(r) for r in here]).T
        ax.vlines(
            xs,
            low,
            high,
            colors=radius_color(rv),
            linewidth=5,
            alpha=alpha,
            capstyle="butt",
            label=f"r = {rv:+.1f} m",
        )
        ax.scatter(xs, mark, color="k", s=size, label=mark_label, zorder=3)


def _leg_ends(row) -> tuple:
    """Shortest and rest leg length (l0) and the length at take-off."""
    low = 1 - number(row, "metrics.max_leg_compression")
    return low, 1.0, number(row, "metrics.leg_length_takeoff")


def _energy_ends(key: str, row) -> tuple:
    """Minimum, maximum and time mean of the energy ``key`` over the step."""
    return tuple(number(row, f"energy.{key}.{part}") for part in ("min", "max", "mean"))


def leg_length_figure(data: Data):
    """Leg length min-max bars per gait with the take-off length dotted; 4-8 % short shaded."""
    fig, ax = pyplot().subplots(figsize=(8, 4))
    ax.axhspan(0.92, 0.96, **BAND, label="paper: take-off 4-8 % short")
    _range_bars(ax, data.best, _leg_ends, 0.5, 10, "take-off length")
    ax.set(
        xlabel="speed (m/s)",
        ylabel="leg length (l0)",
        title="leg length: bars min-max, dots at take-off (paper: deflection 15 -> 30 %)",
    )
    _legend(ax)
    return fig


def cot_radius_figure(data: Data):
    """Net hip CoT (and the stance-averaged hypothesis) against VP radius, per speed."""
    fig, ax = pyplot().subplots(figsize=(8, 4))
    ax.axvspan(-0.1, 0.3, **BAND, label="paper: smallest CoT for -10..30 cm")
    cmap = pyplot().get_cmap("viridis")
    speeds = sorted({number(r, "gait.speed") for r in data.best})
    for i, s in enumerate(speeds):
        here = sorted(
            (r for r in data.best if number(r, "gait.speed") == s),
            key=lambda r: number(r, "vp.radius"),
        )
        xs = [number(r, "vp.radius") for r in here]
        color = cmap(i / max(len(speeds) - 1, 1))
        ax.plot(
            xs,
            [number(r, "cost_of_transport.net") for r in here],
            "o-",
            color=color,
            label=f"{s:g} m/s",
        )
        ax.plot(
            xs,
            [stance_averaged_cot(r) for r in here],
            "s--",
            color=color,
            label=f"{s:g} m/s, stance-averaged",
        )
    for y, s in ((0.25, "paper 4 m/s"), (0.65, "paper 10 m/s")):
        ax.axhline(y, color="0.5", ls=":", lw=1)
        ax.text(ax.get_xlim()[0], y, s, fontsize=7, va="bottom")
    ax.set(xlabel="r_VP (m)", ylabel="hip CoT (net)", title="hip cost of transport")
    _legend(ax, ncol=2)
    return fig


ENERGIES = (("kinetic_linear", "linear kinetic"), ("potential", "potential"), ("spring", "spring"))


def energy_figure(data: Data):
    """Energy min-max bars with the time mean dotted, against speed (paper's Fig. 15)."""
    fig, axes = pyplot().subplots(1, len(ENERGIES), figsize=(12, 4))
    for ax, (key, title) in zip(axes, ENERGIES):
        _range_bars(ax, data.best, partial(_energy_ends, key), 0.6, 8, "mean")
        ax.set(xlabel="speed (m/s)", ylabel="energy (J)", title=f"{title}: min-max, mean")
    return fig


REPRODUCTION_FIGURES = {
    "paper_duty_grf": (
        "Duty factor and peak vertical GRF over the paper's ranges (Fig. 5)",
        duty_grf_figure,
    ),
    "paper_damping_angles": (
        "Damping and leg angles over the paper's ranges (Fig. 7)",
        damping_angles_figure,
    ),
    "paper_leg_length": ("Leg length at take-off (Fig. 8)", leg_length_figure),
    "paper_cot_radius": ("Hip CoT against VP radius (Fig. 17)", cot_radius_figure),
    "paper_energy": ("CoM and spring energies against speed (Fig. 15)", energy_figure),
}


def reproduction_figures(data: Data, figs: Figures) -> None:
    """Every figure of ``REPRODUCTION_FIGURES`` of the preferred gaits (none without gaits)."""
    if not data.best:
        return
    for name, (title, figure) in REPRODUCTION_FIGURES.items():
        figs.add(name, title, figure(data))
