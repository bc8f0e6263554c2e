"""Reports: figures (matplotlib, headless), a self-contained HTML page and a Markdown twin,
for one solution or for a whole sweep (with the findings table of ``findings``)."""
from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .findings import findings, optimum_rules
from .files import atomic_write
from .results import SavedSolution, case_directory, load, read_sweep_rows
from .tables import solution_tables, solver_outcome

VPA_BLUE, VPB_RED, NEUTRAL = "#2166ac", "#b2182b", "#555555"


def _plt():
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
        _plt().close(fig)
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
        artists += [(c.get_label(), np.asarray(c.get_offsets())[:, -1:]) for c in ax.collections]
        for label, values in artists:
            if label and not label.startswith("_"):
                finite = np.isfinite(np.asarray(values, dtype=float))
                series[f"{ax.get_title() or ax.get_ylabel()}: {label}"] = int(finite.sum())
    return series


def _min_span(ax, fraction: float = 0.05):
    """Widen a y axis whose data barely vary (a duty factor held at 0.5) so noise is not magnified."""
    lo, hi = ax.get_ylim()
    mid, span = (lo + hi) / 2, max(abs(lo), abs(hi), 1e-12) * fraction
    if hi - lo < span:
        ax.set_ylim(mid - span, mid + span)


def _shade_stance(ax, t, phase):
    stance_end = t[phase < 2].max()
    ax.axvspan(0, stance_end, color="0.9", zorder=0, label="_stance")


# --- one solution ---------------------------------------------------------------------------------

def _look(saved: SavedSolution) -> tuple:
    """What every figure of a solution uses: trajectory, stance mask, body weight (N), colour."""
    data = saved.data
    bw = data["model"]["mass"] * data["model"]["gravity"]
    return saved.trajectory, saved.trajectory["phase"] < 2, bw, radius_color(data["vp"]["radius"])


def step_figure(saved: SavedSolution):
    """Stick figures of the step: trunk, leg, VP and GRF arrows at six stance and three flight
    instants (a matplotlib Figure)."""
    plt = _plt()
    tr, st, bw, color = _look(saved)
    X, phase = tr["state"], tr["phase"]
    fig, ax = plt.subplots(figsize=(9, 3.2))
    picks = np.unique(np.r_[np.linspace(0, st.sum() - 1, 6).astype(int),
                            np.linspace(st.sum(), len(X) - 1, 3).astype(int)])
    for k in picks:
        com, hip = X[k, :2], tr["hip"][k]
        stance = phase[k] < 2
        foot = np.zeros(2) if stance else hip - tr["leg"][k]
        axis = (com - hip) / max(np.linalg.norm(com - hip), 1e-9)
        front = com + 0.35 * axis
        ax.plot([hip[0], front[0]], [hip[1], front[1]], color="k", lw=3, solid_capstyle="round")
        ax.plot([foot[0], hip[0]], [foot[1], hip[1]], color="0.35" if stance else "0.7", lw=1.5)
        if stance:
            f = tr["grf"][k] / bw * 0.08
            ax.annotate("", xy=foot + f, xytext=foot, arrowprops=dict(arrowstyle="->", color=color))
    ax.plot(X[picks, 0], X[picks, 1], "o", color="k", ms=4, label="CoM")
    ax.plot(tr["vp"][picks, 0], tr["vp"][picks, 1], "*", color=color, ms=8, label="VP")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.plot([0, saved.data["gait"]["step_length"]], [0, 0], "^", color="0.3")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Step: trunk (black), leg, VP (star), GRF (arrows, 0.08 m per BW)")
    return fig


def grf_figure(saved: SavedSolution):
    """Vertical and horizontal GRF over stance with its spring, damper and hip parts (in BW)."""
    plt = _plt()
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


def trunk_figure(saved: SavedSolution):
    """Trunk angle and its rate over the whole step, stance shaded."""
    plt = _plt()
    tr, _, _, color = _look(saved)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    for ax, key, label in ((axes[0], "trunk_angle_deg", "trunk angle (deg)"),
                           (axes[1], "trunk_rate_deg_s", "trunk angle rate (deg/s)")):
        _shade_stance(ax, tr["t"], tr["phase"])
        ax.set_ylabel(label)
        ax.plot(tr["t"], tr[key], label=key, color=color)
        ax.set_xlabel("time since touch-down (s), stance shaded")
    return fig


def _stance_panels(saved: SavedSolution, panels):
    """A two-panel stance figure; panels: (title, y label, [(key or array, label, style)])."""
    plt = _plt()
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


def leg_figure(saved: SavedSolution):
    """Leg length and the spring and damper forces along the leg over stance."""
    tr, _, _, color = _look(saved)
    return _stance_panels(saved, [
        ("leg length", "leg length (m)", [("leg_length", "leg length", dict(color=color))]),
        ("leg force", "force along the leg (N)", [
            ("spring_force", "spring", SPRING_STYLE), ("damper_force", "damper", DAMPER_STYLE),
            (tr["spring_force"] + tr["damper_force"], "axial total", dict(color=color))])])


def hip_figure(saved: SavedSolution):
    """Hip torque and the hip, spring and damper powers into the body over stance."""
    _, _, _, color = _look(saved)
    return _stance_panels(saved, [
        ("hip torque (trunk on leg, CCW +)", "hip torque (N m)",
         [("hip_torque", "torque", dict(color=color))]),
        ("power into the body", "power (W)", [
            ("hip_power", "hip", dict(color="tab:green")), ("spring_power", "spring", SPRING_STYLE),
            ("damper_power", "damper", DAMPER_STYLE)])])


def energy_figure(saved: SavedSolution):
    """CoM energies over the step (kinetic x, potential and total about their means)."""
    plt = _plt()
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
    fig, ax = plt.subplots(figsize=(9, 3.4))
    _shade_stance(ax, tr["t"], tr["phase"])
    for name, values in energies.items():
        about_mean = name in ("potential", "total CoM", "kinetic x")
        ax.plot(tr["t"], values - (values.mean() if about_mean else 0), label=name)
    ax.set_xlabel("time since touch-down (s), stance shaded")
    ax.set_ylabel("energy (J; kinetic x, potential, total about their mean)")
    ax.legend(ncol=3, fontsize=7)
    return fig


def work_figure(saved: SavedSolution):
    """Positive, negative and net work per step of the spring, damper, leg and hip."""
    plt = _plt()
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


#: the figures of a solution's report: name -> (title, function of a SavedSolution -> Figure)
SOLUTION_FIGURES = {
    "stick_figures": ("Stick figures of the step", step_figure),
    "grf": ("Ground reaction force over stance", grf_figure),
    "trunk": ("Trunk pitch over the step", trunk_figure),
    "leg": ("Leg length and leg force", leg_figure),
    "hip": ("Hip torque and power", hip_figure),
    "energies": ("CoM energies over the step", energy_figure),
    "work": ("Work breakdown per step", work_figure)}


def solution_figures(saved: SavedSolution, figs: Figures) -> None:
    """Every figure of ``SOLUTION_FIGURES`` and the animation of the step, into ``figs``."""
    for name, (title, figure) in SOLUTION_FIGURES.items():
        figs.add(name, title, figure(saved))
    figs.animation = figs.directory / "step.gif"
    _animation(saved, figs.animation, _look(saved)[3])


def _animation(saved: SavedSolution, path: Path, color: str, frames: int = 40) -> None:
    """Animated GIF of the step (trunk, leg, VP, GRF)."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter
    tr = saved.trajectory
    X, phase = tr["state"], tr["phase"]
    bw = saved.data["model"]["mass"] * saved.data["model"]["gravity"]
    fig, ax = plt.subplots(figsize=(6, 2.6))
    ax.set_xlim(X[:, 0].min() - 0.8, X[:, 0].max() + 0.8)
    ax.set_ylim(-0.05, X[:, 1].max() + 0.5)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.3", lw=0.8)
    trunk, = ax.plot([], [], color="k", lw=3)
    leg, = ax.plot([], [], color="0.4", lw=1.5)
    vp, = ax.plot([], [], "*", color=color, ms=8)
    force, = ax.plot([], [], color=color, lw=1.5)
    idx = np.linspace(0, len(X) - 1, frames).astype(int)

    def draw(i):
        k = idx[i]
        com, hip = X[k, :2], tr["hip"][k]
        foot = np.zeros(2) if phase[k] < 2 else hip - tr["leg"][k]
        axis = (com - hip) / max(np.linalg.norm(com - hip), 1e-9)
        trunk.set_data([hip[0], com[0] + 0.35 * axis[0]], [hip[1], com[1] + 0.35 * axis[1]])
        leg.set_data([foot[0], hip[0]], [foot[1], hip[1]])
        vp.set_data([tr["vp"][k][0]], [tr["vp"][k][1]])
        f = foot + tr["grf"][k] / bw * 0.08
        force.set_data([foot[0], f[0]], [foot[1], f[1]])
        return trunk, leg, vp, force

    anim = FuncAnimation(fig, draw, frames=frames, blit=True)
    tmp = path.with_suffix(".tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=15))
    plt.close(fig)
    tmp.replace(path)


def _summary_table(data: dict) -> list[tuple]:
    v = data.get("verification") or {}
    g, s = data["gait"], data["solver"]
    rows = [("status", data["status"]), ("message", data["message"]),
            ("certificate", "passed" if v.get("passed") else "failed"),
            ("periodicity residual", v.get("periodicity_residual")),
            ("take-off condition", data.get("takeoff_condition")),
            ("speed (m/s)", g["speed"]), ("duty factor", g["duty_factor"]),
            ("step length (m)", g["step_length"]), ("step time (s)", g["step_time"]),
            ("touch-down leg angle (deg)", data["touchdown"]["leg_angle_deg"]),
            ("damping", data["model"]["damping"]),
            ("VP", f"r = {data['vp']['radius']:.3f} m, {data['vp']['frame']} frame, {data['vp']['mode']}"),
            ("solver", f"{solver_outcome(s)}, {s['iterations']} iterations, {s['solve_time_s']:.3f} s"),
            ("objective", s["objective"])]
    st = data.get("stability") or {}
    if "spectral_radius" in st:
        rows.append(("orbital stability", f"{'stable' if st['stable'] else 'unstable'}, spectral radius "
                                          f"{st['spectral_radius']:.4g} ({st['method']})"))
    return rows


# --- a sweep ------------------------------------------------------------------------------------------

def _f(row, key):
    try:
        return float(row.get(key))
    except (TypeError, ValueError):
        return np.nan


@dataclass(frozen=True)
class SweepView:
    """A sweep's summary rows as its figures read them (``directory`` holds the cases' files)."""

    directory: Path
    rows: tuple

    @property
    def ok(self) -> list:
        return [r for r in self.rows if r.get("status") == "success"]

    @property
    def failed(self) -> list:
        return [r for r in self.rows if r.get("status") != "success"]

    @property
    def speeds(self) -> list:
        return sorted({_f(r, "grid.gait.speed") if "grid.gait.speed" in r else _f(r, "gait.speed")
                       for r in self.rows})

    @property
    def radii(self) -> list:
        return sorted({v for r in self.rows for v in (_f(r, "vp.radius"), _f(r, "grid.vp.radius"))
                       if np.isfinite(v)})

    @staticmethod
    def speed_of(r) -> float:
        return _f(r, "gait.speed") if np.isfinite(_f(r, "gait.speed")) else _f(r, "grid.gait.speed")

    @staticmethod
    def radius_of(r) -> float:
        return _f(r, "vp.radius") if np.isfinite(_f(r, "vp.radius")) else _f(r, "grid.vp.radius")


def _versus(view: SweepView, ax, key: str, by_speed: bool) -> None:
    """``key`` of the certified cases against speed, one line per VP radius (``by_speed``), or
    against the VP radius, one line per speed; failed cases as crosses along the bottom."""
    x_of, group_of = ((view.speed_of, view.radius_of) if by_speed
                      else (view.radius_of, view.speed_of))
    for group in view.radii if by_speed else view.speeds:
        pts = sorted((x_of(r), _f(r, key)) for r in view.ok if group_of(r) == group)
        if pts:
            x, y = zip(*pts)
            style = (dict(label=f"r = {group:+.1f} m", color=radius_color(group)) if by_speed
                     else dict(label=f"{group:g} m/s"))
            ax.plot(x, y, marker="o", **style)
    _min_span(ax)
    for r in view.failed:
        ax.plot(x_of(r), ax.get_ylim()[0], "x", color="0.5")
    ax.set_xlabel("speed (m/s)" if by_speed else "VP radius (m)")


def _panels(view: SweepView, shape: tuple, figsize: tuple, panels, by_speed: bool,
            legend: int | None, legend_size: int = 7, sharex: bool = False):
    """A figure of ``_versus`` panels: (title, y label, summary column) per panel, in order;
    the legend in panel ``legend`` (None: no legend)."""
    fig, axes = _plt().subplots(*shape, figsize=figsize, sharex=sharex, squeeze=False)
    for ax, (title, ylabel, key) in zip(axes.ravel(), panels):
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        _versus(view, ax, key, by_speed)
    if legend is not None:
        axes.ravel()[legend].legend(fontsize=legend_size)
    return fig


def duty_figure(view: SweepView):
    """Duty factor and peak vertical GRF against speed."""
    return _panels(view, (1, 2), (9, 3.2), [
        ("", "duty factor", "metrics.duty_factor"),
        ("", "peak vertical GRF (BW)", "metrics.peak_vertical_grf_bw")], True, legend=1)


def peak_grf_figure(view: SweepView):
    """Peak vertical GRF and the stance fraction where it occurs, against speed."""
    return _panels(view, (1, 2), (9, 3.2), [
        ("", "peak |GRF| vertical (BW)", "metrics.peak_vertical_grf_bw"),
        ("", "peak vertical GRF phase (stance fraction)", "metrics.peak_vertical_grf_phase")],
        True, legend=None)


def work_vs_radius_figure(view: SweepView):
    """Positive, negative and net leg and hip work against the VP radius."""
    panels = [(f"{element} work, {part}", "work per step (J)", f"work.{element}.{part}")
              for element in ("leg", "hip") for part in ("positive", "negative", "net")]
    return _panels(view, (2, 3), (11, 5.5), panels, False, legend=0, sharex=True)


def energy_fluctuations_figure(view: SweepView):
    """Fluctuations of the CoM energies over a step against speed."""
    panels = [(name.replace("_", " "), "fluctuation (J)", f"energy.{name}.fluctuation")
              for name in ("kinetic_linear", "kinetic_angular", "potential", "total_com")]
    return _panels(view, (1, 4), (12, 3.2), panels, True, legend=3, legend_size=6)


def cot_figure(view: SweepView):
    """Net, positive and absolute hip cost of transport against the VP radius."""
    panels = [(f"hip CoT, {kind}", "cost of transport (-)", f"cost_of_transport.{kind}")
              for kind in ("net", "positive", "absolute")]
    return _panels(view, (1, 3), (11, 3.2), panels, False, legend=0)


def grf_profiles_figure(view: SweepView):
    """Vertical GRF over stance per speed for the VP radii closest to -0.4 and +0.4 m."""
    speeds = view.speeds
    fig, axes = _plt().subplots(1, max(len(speeds), 1), figsize=(2.6 * max(len(speeds), 1), 3),
                                sharey=True, squeeze=False)
    for ax, speed in zip(axes[0], speeds):
        ax.set_title(f"{speed:g} m/s")
        for target in (-0.4, 0.4):
            cands = [r for r in view.ok if view.speed_of(r) == speed
                     and np.sign(view.radius_of(r)) == np.sign(target)]
            if not cands:
                continue
            r = min(cands, key=lambda r: abs(view.radius_of(r) - target))
            tr = _trajectory(view.directory, r)
            if tr is None:
                continue
            st = tr["phase"] < 2
            ax.plot(tr["t"][st] / tr["t"][st].max(),
                    tr["grf"][st, 1] / _body_weight(view.directory, r),
                    label=f"r = {view.radius_of(r):+.2f} m", color=radius_color(view.radius_of(r)))
        ax.set_xlabel("stance (fraction)")
    axes[0][0].set_ylabel("vertical GRF (BW)")
    axes[0][-1].legend(fontsize=7)
    return fig


def trunk_pitch_figure(view: SweepView):
    """Trunk angle over the step at the middle speed, trunk excursion and mean pitch rate in
    stance against the VP radius."""
    fig, axes = _plt().subplots(1, 3, figsize=(11, 3.2))
    speeds = view.speeds
    speed_mid = speeds[len(speeds) // 2] if speeds else None
    for r in view.ok:
        tr = _trajectory(view.directory, r) if view.speed_of(r) == speed_mid else None
        if tr is not None:
            axes[0].plot(tr["t"] / tr["t"].max(), tr["trunk_angle_deg"],
                         label=f"r = {view.radius_of(r):+.1f}",
                         color=radius_color(view.radius_of(r)))
    axes[0].set_title(f"trunk angle over the step, {speed_mid:g} m/s" if speed_mid
                      else "trunk angle")
    axes[0].set_xlabel("step (fraction)")
    axes[0].set_ylabel("trunk angle (deg)")
    for ax, ylabel, key in (
            (axes[1], "trunk excursion in stance (deg)", "metrics.trunk_excursion_deg"),
            (axes[2], "mean pitch rate in stance (deg/s)", "metrics.mean_pitch_rate_stance_deg_s")):
        ax.set_ylabel(ylabel)
        _versus(view, ax, key, by_speed=False)
    axes[1].legend(fontsize=7)
    return fig


def stability_map_figure(view: SweepView):
    """Spectral radius of every certified gait over speed and VP radius (stable ones ringed)."""
    fig, ax = _plt().subplots(figsize=(6, 3.6))
    pts = [(view.speed_of(r), view.radius_of(r), _f(r, "stability.spectral_radius"))
           for r in view.ok if np.isfinite(_f(r, "stability.spectral_radius"))]
    if pts:
        x, y, c = map(np.array, zip(*pts))
        sc = ax.scatter(x, y, c=np.log10(c), cmap="coolwarm", vmin=-1, vmax=1, s=120,
                        edgecolors="k", label="spectral radius")
        if (c < 1).any():
            ax.scatter(x[c < 1], y[c < 1], marker="o", facecolors="none", edgecolors="lime", s=260,
                       lw=2, label="stable")
        fig.colorbar(sc, ax=ax, label="log10 spectral radius")
    for r in view.failed:
        ax.plot(view.speed_of(r), view.radius_of(r), "x", color="0.4", ms=9)
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("VP radius (m)")
    ax.set_title("orbital stability (x: not certified)")
    return fig


#: the figures of a sweep's report: name -> (title, function of a SweepView -> Figure)
SWEEP_FIGURES = {
    "duty_and_peak_grf": ("Duty factor and peak vertical GRF vs speed (x: not certified)",
                          duty_figure),
    "grf_profiles": ("Vertical GRF profiles per speed, VP +-40 cm", grf_profiles_figure),
    "peak_grf_phase": ("Peak GRF magnitude and phase vs speed", peak_grf_figure),
    "trunk_pitch": ("Trunk pitch: over the step, excursion and mean rate vs VP radius",
                    trunk_pitch_figure),
    "work_vs_radius": ("Leg and hip work vs VP radius per speed", work_vs_radius_figure),
    "energy_fluctuations": ("CoM energy fluctuations vs speed per design",
                            energy_fluctuations_figure),
    "stability_map": ("Stability map over speed and VP radius", stability_map_figure),
    "cost_of_transport": ("Cost of transport vs VP radius and speed", cot_figure)}


def sweep_figures(directory: Path, rows: list[dict], figs: Figures) -> None:
    """Every figure of ``SWEEP_FIGURES`` of a sweep's rows, into ``figs``."""
    view = SweepView(Path(directory), tuple(rows))
    for name, (title, figure) in SWEEP_FIGURES.items():
        figs.add(name, title, figure(view))


def _trajectory(directory: Path, row: dict):
    """A case's dense trajectory, or None when it has none (or one from an older version)."""
    path = case_directory(directory, row["case_id"]) / "trajectory.npz"
    if not path.exists():
        return None
    with np.load(path) as f:
        data = {k: f[k] for k in f.files}
    return data if {"trunk_angle_deg", "grf", "phase", "t"} <= set(data) else None


def _body_weight(directory: Path, row: dict) -> float:
    data = json.loads((case_directory(directory, row["case_id"]) / "solution.json").read_text())
    return data["model"]["mass"] * data["model"]["gravity"]


# --- pages ---------------------------------------------------------------------------------------------

def _html_table(header, rows) -> str:
    head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in row) + "</tr>" for row in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _md_table(header, rows) -> str:
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c).replace("|", "/") for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return "" if value is None else str(value)


STYLE = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
         "table{border-collapse:collapse;margin:1em 0;font-size:12px}td,th{border:1px solid #ccc;padding:3px 6px}"
         "th{background:#eee}img{max-width:100%}pre{background:#f6f6f6;padding:1em;font-size:11px;overflow:auto}"
         ".agree{color:#1a7f37}.disagree{color:#b2182b}")


def _write_pages(out_html: Path, title: str, blocks: list, figs: Figures) -> dict:
    """blocks: ("table", heading, header, rows) | ("pre", heading, text) | ("figures",)."""
    h, md = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
             f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1>"], [f"# {title}", ""]
    for block in blocks:
        if block[0] == "table":
            _, heading, header, rows = block
            h.append(f"<h2>{html.escape(heading)}</h2>{_html_table(header, rows)}")
            md += [f"## {heading}", "", _md_table(header, rows), ""]
        elif block[0] == "pre":
            _, heading, text = block
            h.append(f"<h2>{html.escape(heading)}</h2><pre>{html.escape(text)}</pre>")
            md += [f"## {heading}", "", "```", text, "```", ""]
        elif block[0] == "figures":
            for item in figs.items:
                data = base64.b64encode((out_html.parent / item["file"]).read_bytes()).decode()
                h.append(f"<h2>{html.escape(item['title'])}</h2><img alt='{item['name']}' "
                         f"src='data:image/png;base64,{data}'>")
                md += [f"## {item['title']}", "", f"![{item['name']}]({item['file']})", ""]
            if figs.animation is not None:
                data = base64.b64encode(figs.animation.read_bytes()).decode()
                h.append(f"<h2>Animation of the step</h2><img alt='step' "
                         f"src='data:image/gif;base64,{data}'>")
                md += ["## Animation of the step", "",
                       f"![step]({figs.directory.name}/{figs.animation.name})", ""]
    h.append("</body></html>")
    atomic_write(out_html, "\n".join(h).encode())
    atomic_write(out_html.with_suffix(".md"), "\n".join(md).encode())
    manifest = {"html": str(out_html), "markdown": str(out_html.with_suffix(".md")), "figures": figs.items}
    atomic_write(figs.directory / "figures.json", json.dumps(manifest, indent=2).encode())
    return manifest


def report_solution(directory: str | Path, out_html: str | Path | None = None) -> dict:
    """Report of one solution directory: figures, HTML page, Markdown twin; returns the manifest."""
    saved = load(directory)
    out_html = Path(out_html) if out_html else Path(saved.directory) / "report" / "report.html"
    figs = Figures(out_html)
    if saved.trajectory:
        solution_figures(saved, figs)
    data = saved.data
    v = data.get("verification") or {}
    blocks = [("table", "Summary", ["quantity", "value"], _summary_table(data)),
              ("figures",),
              ("pre", "Work, energy and gait metrics", solution_tables(data) or "(not re-simulated)"),
              ("table", "Certificate", ["check", "value"],
               [(k, json.dumps(val) if isinstance(val, (dict, list)) else val) for k, val in v.items()]),
              ("table", "Solver", ["item", "value"],
               [(k, json.dumps(val) if isinstance(val, (dict, list)) else val) for k, val in data["solver"].items()])]
    title = f"tslip-opt gait: {data['gait']['speed']:g} m/s, r_VP = {data['vp']['radius']:+.3f} m ({data['status']})"
    return _write_pages(out_html, title, blocks, figs)


def report_sweep(directory: str | Path, out_html: str | Path | None = None,
                 objective: str = "positive_hip_work", progress: bool = False) -> dict:
    """Report of a sweep directory: the paper's figure set, ranking, findings table, failures."""
    from tqdm import tqdm

    from .ranking import compare
    directory = Path(directory)
    rows = read_sweep_rows(directory)
    out_html = Path(out_html) if out_html else directory / "report" / "report.html"
    figs = Figures(out_html)
    with tqdm(total=3, disable=not progress, desc="sweep report") as bar:
        sweep_figures(directory, rows, figs)
        bar.update(1)
        ranking = compare([directory], objective, by="gait.speed")
        rank_rows = [(g, i, r["case_id"], r.get("vp.radius"), r.get("vp.frame"), r["objective"])
                     for g, rs in ranking["groups"].items() for i, r in enumerate(rs, 1)]
        bar.update(1)
        found = findings(rows)
        bar.update(1)
    status_rows = [(r["case_id"], r.get("status"), r.get("takeoff_condition"), r.get("message")) for r in rows]
    optima = optimum_rules(rows)
    blocks = [("table", "Findings: the paper's claims against this sweep's certified gaits",
               ["claim", "verdict", "what the data show"], [(f["text"], f["verdict"], f["evidence"]) for f in found]),
              ("table", "Optimal VP designs against the paper's rules R1-R3",
               ["rule", "speed (m/s)", "objective", "optimal r_VP (m)", "region", "rule expects", "verdict"],
               [tuple(o.values()) for o in optima]),
              ("table", "Cases", ["case", "status", "take-off", "message"], status_rows),
              ("figures",),
              ("table", f"Ranking by {objective} per speed", ["speed", "rank", "case", "vp.radius", "frame", objective],
               rank_rows)]
    ok = sum(r.get("status") == "success" for r in rows)
    manifest = _write_pages(out_html, f"tslip-opt sweep: {ok} of {len(rows)} cases certified", blocks, figs)
    manifest["findings"] = found
    return manifest
