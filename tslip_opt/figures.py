"""Figures of one solution (matplotlib on the headless Agg backend, imported only when a figure
is made), and what every report figure shares: the VP colours and the ``Figures`` collector."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .files import atomic_write
from .solution import Solution

VPA_BLUE, VPB_RED, NEUTRAL = "#2166ac", "#b2182b", "#555555"


def pyplot():
    """pyplot on the headless Agg backend (imported only when a report is made)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3, "font.size": 9,
                         "axes.spines.top": False, "axes.spines.right": False,
                         "figure.constrained_layout.use": True, "axes.formatter.useoffset": False})
    return plt


def radius_color(radius: float) -> str:
    """VPA blue, VPB red (as in the paper), darker with |r_VP|; grey at the CoM."""
    import matplotlib.colors as mc
    if radius == 0 or radius is None or not np.isfinite(radius):
        return NEUTRAL
    base = np.array(mc.to_rgb(VPA_BLUE if radius > 0 else VPB_RED))
    light = 0.55 * (1 - min(abs(radius) / 0.6, 1.0))
    return mc.to_hex(base + (1 - base) * light)


class Figures:
    """Collects a report's figures: saves each PNG into the report's own folder (``X_files``
    beside ``X.html``, so reports sharing a folder keep their files apart) and records what
    was plotted (points per series) and the file's path relative to the page."""

    def __init__(self, out_html: Path):
        self.directory = out_html.with_name(f"{out_html.stem}_files")
        self.items, self.animation = [], None

    def add(self, name: str, title: str, fig) -> None:
        """Save a figure as ``<name>.png`` (then close it) and record it."""
        path = self.directory / f"{name}.png"
        import io
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", bbox_inches="tight")
        series = plotted(fig)
        pyplot().close(fig)
        atomic_write(path, buffer.getvalue())
        self.items.append({"name": name, "title": title,
                           "file": f"{self.directory.name}/{path.name}", "series": series})


def plotted(fig) -> dict:
    """Finite points of every labelled line, bar set and scatter of a figure, keyed by
    "<axes title or y label>: <label>": a figure that draws nothing shows as empty."""
    series = {}
    for ax in fig.axes:
        artists = [(line.get_label(), line.get_ydata()) for line in ax.get_lines()]
        artists += [(bars.get_label(), [b.get_height() for b in bars]) for bars in ax.containers]
        artists += [(c.get_label(), _collection_values(c)) for c in ax.collections]
        for label, values in artists:
            if label and not label.startswith("_"):
                finite = np.isfinite(np.asarray(values, dtype=float))
                series[f"{ax.get_title() or ax.get_ylabel()}: {label}"] = int(finite.sum())
    return series


def _collection_values(collection) -> np.ndarray:
    """The data of a scatter (its points' y) or of a map's cells (NaN where a cell is masked)."""
    from matplotlib.collections import QuadMesh

    if isinstance(collection, QuadMesh):
        return np.ma.filled(np.ma.asarray(collection.get_array(), dtype=float), np.nan).ravel()
    return np.asarray(collection.get_offsets())[:, -1:]


def min_span(ax, fraction: float = 0.05):
    """Widen a y axis whose data barely vary (a duty factor held at 0.5) so noise is not
    magnified."""
    lo, hi = ax.get_ylim()
    mid, span = (lo + hi) / 2, max(abs(lo), abs(hi), 1e-12) * fraction
    if hi - lo < span:
        ax.set_ylim(mid - span, mid + span)


def _shade_stance(ax, t, phase):
    stance_end = t[phase < 2].max()
    ax.axvspan(0, stance_end, color="0.9", zorder=0, label="_stance")


# --- one solution ---------------------------------------------------------------------------------

def _look(saved: Solution) -> tuple:
    """What every figure of a solution uses: trajectory, stance mask, body weight (N), colour."""
    data = saved.data
    bw = data["model"]["mass"] * data["model"]["gravity"]
    return saved.trajectory, saved.trajectory["phase"] < 2, bw, radius_color(data["vp"]["radius"])


def step_figure(saved: Solution):
    """Stick figures of the step: trunk, leg, VP and GRF arrows at six stance and three flight
    instants (a matplotlib Figure)."""
    plt = pyplot()
    tr, st, bw, color = _look(saved)
    X, phase = tr["state"], tr["phase"]
    fig, ax = plt.subplots(figsize=(9, 3.2))
    picks = np.unique(np.r_[np.linspace(0, st.sum() - 1, 6).astype(int),
                            np.linspace(st.sum(), len(X) - 1, 3).astype(int)])
    scale = grf_arrow_scale(tr["grf"][st] / bw, saved.data["model"]["leg_rest_length"])
    for k in picks:
        com, hip = X[k, :2], tr["hip"][k]
        stance = phase[k] < 2
        foot = np.zeros(2) if stance else hip - tr["leg"][k]
        axis = (com - hip) / max(np.linalg.norm(com - hip), 1e-9)
        front = com + 0.35 * axis
        ax.plot([hip[0], front[0]], [hip[1], front[1]], color="k", lw=3, solid_capstyle="round")
        ax.plot([foot[0], hip[0]], [foot[1], hip[1]], color="0.35" if stance else "0.7", lw=1.5)
        if stance:
            f = tr["grf"][k] / bw * scale
            ax.annotate("", xy=foot + f, xytext=foot, arrowprops=dict(arrowstyle="->", color=color))
            reach = np.linalg.norm(tr["vp"][k] - foot)  # the GRF's line of action up to the VP
            ax.plot(*np.c_[foot, foot + f / max(np.linalg.norm(f), 1e-12) * reach], ":",
                    color=color, lw=0.8)
    ax.plot(X[picks, 0], X[picks, 1], "o", color="k", ms=4, label="CoM")
    ax.plot(tr["vp"][picks, 0], tr["vp"][picks, 1], "*", color=color, ms=8, label="VP")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.plot([0, saved.data["gait"]["step_length"]], [0, 0], "^", color="0.3")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Step: trunk (black), leg, VP (star), GRF (arrows, {scale:.2g} m per BW; "
                 "dotted: its line of action, through the VP when focused)")
    return fig


def grf_arrow_scale(grf_bw, leg_length: float) -> float:
    """Metres per body weight that draw the largest GRF half a leg long, rounded to 1, 2 or 5
    times a power of ten so that the scale can be stated."""
    peak = float(np.max(np.linalg.norm(grf_bw, axis=1))) if len(grf_bw) else 1.0
    raw = 0.5 * leg_length / max(peak, 1e-9)
    power = 10.0 ** np.floor(np.log10(raw))
    return float(max(m for m in (1, 2, 5, 10) if m * power <= raw * 1.0001) * power)


def grf_figure(saved: Solution):
    """Vertical and horizontal GRF over stance with its spring, damper and hip parts (in BW)."""
    plt = pyplot()
    tr, st, bw, color = _look(saved)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    ts = tr["t"][st] / tr["t"][st].max()
    for i, (ax, comp) in enumerate(zip(axes, ("vertical", "horizontal"))):
        ax.set_title(f"{comp} GRF")
        ax.plot(ts, tr["grf"][st, 1 - i] / bw, label="total", color=color, lw=2)
        ax.plot(ts, tr["grf_spring"][st, 1 - i] / bw, label="spring", color="0.3", ls="--")
        ax.plot(ts, tr["grf_damper"][st, 1 - i] / bw, label="damper", color="tab:orange", ls=":")
        ax.plot(ts, tr["grf_hip"][st, 1 - i] / bw, label="hip", color="tab:green", ls="-.")
        ax.set_xlabel("stance (fraction)")
        ax.set_ylabel("GRF (BW)")
    axes[0].legend()
    return fig


def trunk_figure(saved: Solution):
    """Trunk angle and its rate over the whole step, stance shaded."""
    plt = pyplot()
    tr, _, _, color = _look(saved)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ax, key, label in ((axes[0], "trunk_angle_deg", "trunk angle (deg)"),
                           (axes[1], "trunk_rate_deg_s", "trunk angle rate (deg/s)")):
        _shade_stance(ax, tr["t"], tr["phase"])
        ax.set_ylabel(label)
        ax.plot(tr["t"], tr[key], label=key, color=color)
        ax.set_xlabel("time since touch-down (s), stance shaded")
    return fig


def _stance_panels(saved: Solution, panels):
    """A two-panel stance figure; panels: (title, y label, [(key or array, label, style)])."""
    plt = pyplot()
    tr, st, _, _ = _look(saved)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ax, (panel_title, ylabel, lines) in zip(axes, panels):
        ax.set_title(panel_title)
        for values, label, style in lines:
            y = tr[values] if isinstance(values, str) else values
            ax.plot(tr["t"][st], y[st], label=label, **style)
        ax.set_ylabel(ylabel)
        ax.set_xlabel("time since touch-down (s)")
        if len(lines) > 1:
            ax.legend()
    return fig


SPRING_STYLE, DAMPER_STYLE = dict(color="0.3", ls="--"), dict(color="tab:orange", ls=":")


def leg_figure(saved: Solution):
    """Leg length and the spring and damper forces along the leg over stance."""
    tr, _, _, color = _look(saved)
    return _stance_panels(saved, [
        ("leg length", "leg length (m)", [("leg_length", "leg length", dict(color=color))]),
        ("leg force", "force along the leg (N)", [
            ("spring_force", "spring", SPRING_STYLE), ("damper_force", "damper", DAMPER_STYLE),
            (tr["spring_force"] + tr["damper_force"], "axial total", dict(color=color))])])


def hip_figure(saved: Solution):
    """Hip torque and the hip, spring and damper powers into the body over stance."""
    _, _, _, color = _look(saved)
    return _stance_panels(saved, [
        ("hip torque (trunk on leg, CCW +)", "hip torque (N m)",
         [("hip_torque", "torque", dict(color=color))]),
        ("power into the body", "power (W)", [
            ("hip_power", "hip", dict(color="tab:green")), ("spring_power", "spring", SPRING_STYLE),
            ("damper_power", "damper", DAMPER_STYLE)])])


def energy_figure(saved: Solution):
    """CoM energies over the step: kinetic x, potential and total about their means (large,
    slowly varying) above; kinetic y, angular and spring energy as they are below."""
    plt = pyplot()
    tr, st, _, _ = _look(saved)
    X, model = tr["state"], saved.data["model"]
    m, J, g = model["mass"], model["inertia"], model["gravity"]
    k, l0 = model["leg_stiffness"], model["leg_rest_length"]
    energies = {"kinetic x": m * X[:, 3] ** 2 / 2, "kinetic y": m * X[:, 4] ** 2 / 2,
                "kinetic angular": J * np.deg2rad(tr["trunk_rate_deg_s"]) ** 2 / 2,
                "potential": m * g * X[:, 1],
                "spring": np.where(st, k * (l0 - tr["leg_length"]) ** 2 / 2, 0.0)}
    energies["total CoM"] = (energies["kinetic x"] + energies["kinetic y"]
                             + energies["kinetic angular"] + energies["potential"])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for ax, names, about_mean in ((top, ("kinetic x", "potential", "total CoM"), True),
                                  (bottom, ("kinetic y", "kinetic angular", "spring"), False)):
        _shade_stance(ax, tr["t"], tr["phase"])
        for name in names:
            values = energies[name]
            mean = f" (mean {values.mean():.0f} J)" if about_mean else ""
            ax.plot(tr["t"], values - (values.mean() if about_mean else 0), label=name + mean)
        ax.legend(ncol=3, fontsize=7)
    top.set_ylabel("about its mean (J)")
    bottom.set_ylabel("energy (J)")
    bottom.set_xlabel("time since touch-down (s), stance shaded")
    return fig


def work_figure(saved: Solution):
    """Positive, negative and net work per step of the spring, damper, leg and hip."""
    plt = pyplot()
    work = saved.work
    fig, ax = plt.subplots(figsize=(6, 3.2))
    elements = ["spring", "damper", "leg", "hip"]
    x = np.arange(len(elements))
    for i, (part, c) in enumerate((("positive", "tab:green"), ("negative", "tab:red"),
                                   ("net", "0.3"))):
        values = [work.get(e, {}).get(part, np.nan) for e in elements]
        ax.bar(x + (i - 1) * 0.25, values, 0.25, label=part, color=c)
    ax.set_xticks(x, elements)
    ax.set_ylabel("work per step (J)")
    ax.axhline(0, color="k", lw=0.6)
    ax.legend()
    return fig


#: the figures of a solution's report: name -> (title, function of a Solution -> Figure)
SOLUTION_FIGURES = {
    "stick_figures": ("Stick figures of the step", step_figure),
    "grf": ("Ground reaction force over stance", grf_figure),
    "trunk": ("Trunk pitch over the step", trunk_figure),
    "leg": ("Leg length and leg force", leg_figure),
    "hip": ("Hip torque and power", hip_figure),
    "energies": ("CoM energies over the step", energy_figure),
    "work": ("Work breakdown per step", work_figure)}

