"""Figures of a sweep (the paper's figure set): its certified cases' results against speed and
VP radius, GRF profiles and trunk pitch from the cases' trajectories, the stability map."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import SpecError
from .figures import Figures, min_span, pyplot, radius_color
from .results import SweepResult, case_directory, number, read_robustness


def _versus(view: SweepResult, ax, key: str, by_speed: bool) -> None:
    """``key`` of the certified cases against speed, one line per VP radius (``by_speed``), or
    against the VP radius, one line per speed; a value that is the same in every case is said
    in words, not drawn as a finding; the cases without a gait in a strip of their own."""
    x_of, group_of = ((view.speed_of, view.radius_of) if by_speed
                      else (view.radius_of, view.speed_of))
    values = [v for v in (number(r, key) for r in view.certified) if np.isfinite(v)]
    if len(values) > 1 and np.ptp(values) <= 1e-9 * max(1.0, abs(values[0])):
        ax.text(0.5, 0.5, f"{values[0]:.4g} in every certified case", ha="center", va="center",
                transform=ax.transAxes, color="0.3")
    else:
        groups, speeds = _groups(view, group_of), view.speeds
        for group in view.radii if by_speed else speeds:
            pts = sorted((x_of(r), number(r, key)) for r in groups.get(group, ()))
            if pts:
                x, y = zip(*pts)
                style = (dict(label=f"r = {group:+.2g} m", color=radius_color(group)) if by_speed
                         else dict(label=f"{group:g} m/s", color=_speed_color(speeds, group)))
                ax.plot(x, y, marker="o", **style)
        min_span(ax)
    no_gait_strip(ax, [x_of(r) for r in view.failed], view.failed)
    ax.set_xlabel("speed (m/s)" if by_speed else "VP radius (m)")


#: legend entries of a panel at most: a dense sweep (an atlas: 50 VP radii) lists every k-th
#: of its lines (the colours run in order), not one entry each (a legend taller than the figure
#: collapses the layout)
LEGEND_ENTRIES = 12
#: legend entries that explain the marks rather than name a series: never left out
EXPLAINING = ("no gait", "paper", "ring", "certified")


def _groups(view: SweepResult, group_of) -> dict:
    """The certified rows per value of ``group_of`` (one pass, not one per group)."""
    out: dict = {}
    for r in view.certified:
        out.setdefault(group_of(r), []).append(r)
    return out


def _speed_color(speeds: list, speed: float):
    """A line colour of a speed of ``speeds``: the default cycle for a few speeds, viridis over
    many (the cycle's ten colours would repeat)."""
    if len(speeds) <= 10:
        return None
    return pyplot().get_cmap("viridis")(speeds.index(speed) / (len(speeds) - 1))


def thin_legend(ax, fontsize: int = 7, handles=None, labels=None, **style) -> None:
    """A legend (of ``handles`` and ``labels``, else the axes') with at most
    ``LEGEND_ENTRIES`` data entries: every k-th, in order, the last included; the entries that
    explain rather than name a series (the no-gait strip, the paper's bands) all stay. Its
    title says when entries are left out."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    data = [i for i, label in enumerate(labels) if not label.startswith(EXPLAINING)]
    if len(data) <= LEGEND_ENTRIES:
        ax.legend(handles, labels, fontsize=fontsize, **style)
        return
    step = -(-len(data) // (LEGEND_ENTRIES - 1))
    keep = sorted(set(data[::step]) | {data[-1]} | (set(range(len(labels))) - set(data)))
    ax.legend([handles[i] for i in keep], [labels[i] for i in keep], fontsize=fontsize,
              title=f"every {step}th of {len(data)} entries", title_fontsize=fontsize, **style)


def no_gait_reason(row: dict) -> str:
    """A few words on why a case has no gait, for legends."""
    message = row.get("message") or ""
    if "ended at its bound" in message:
        return "a design value at its bound"
    return str(row.get("status") or "not run").replace("_", " ")


def no_gait_strip(ax, xs: list, rows: list) -> None:
    """The cases without a certified gait as hollow markers in a shaded strip below the data,
    with a legend entry that says why (never drawn as data points)."""
    if not rows:
        return
    lo, hi = ax.get_ylim()
    band = 0.14 * (hi - lo)
    ax.set_ylim(lo - band, hi)
    ax.axhspan(lo - band, lo, color="0.93", zorder=0, lw=0)
    reasons = ", ".join(sorted({no_gait_reason(r) for r in rows}))
    ax.plot(xs, [lo - band / 2] * len(xs), "o", mfc="none", mec="0.35", ls="none",
            label=f"no gait found ({reasons})")


def _panels(view: SweepResult, shape: tuple, figsize: tuple, panels, by_speed: bool,
            legend: int | None, legend_size: int = 7, sharex: bool = False):
    """A figure of ``_versus`` panels: (title, y label, summary column) per panel, in order;
    the legend in panel ``legend`` (None: no legend)."""
    fig, axes = pyplot().subplots(*shape, figsize=figsize, sharex=sharex, squeeze=False)
    for ax, (title, ylabel, key) in zip(axes.ravel(), panels):
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        _versus(view, ax, key, by_speed)
    if legend is not None:
        thin_legend(axes.ravel()[legend], legend_size)
    return fig


def duty_figure(view: SweepResult):
    """Duty factor and peak vertical GRF against speed."""
    return _panels(view, (1, 2), (9, 3.2), [
        ("", "duty factor", "metrics.duty_factor"),
        ("", "peak vertical GRF (BW)", "metrics.peak_vertical_grf_bw")], True, legend=1)


def peak_grf_figure(view: SweepResult):
    """Peak vertical GRF and the stance fraction where it occurs, against speed."""
    return _panels(view, (1, 2), (9, 3.2), [
        ("", "peak |GRF| vertical (BW)", "metrics.peak_vertical_grf_bw"),
        ("", "peak vertical GRF phase (stance fraction)", "metrics.peak_vertical_grf_phase")],
        True, legend=None)


def work_vs_radius_figure(view: SweepResult):
    """Positive, negative and net leg and hip work against the VP radius."""
    panels = [(f"{element} work, {part}", "work per step (J)", f"work.{element}.{part}")
              for element in ("leg", "hip") for part in ("positive", "negative", "net")]
    return _panels(view, (2, 3), (11, 5.5), panels, False, legend=0, sharex=True)


def energy_fluctuations_figure(view: SweepResult):
    """Fluctuations of the CoM energies over a step against speed."""
    panels = [(name.replace("_", " "), "fluctuation (J)", f"energy.{name}.fluctuation")
              for name in ("kinetic_linear", "kinetic_angular", "potential", "total_com")]
    return _panels(view, (1, 4), (12, 3.2), panels, True, legend=3, legend_size=6)


def cot_figure(view: SweepResult):
    """Net, positive and absolute hip cost of transport against the VP radius."""
    panels = [(f"hip CoT, {kind}", "cost of transport (-)", f"cost_of_transport.{kind}")
              for kind in ("net", "positive", "absolute")]
    return _panels(view, (1, 3), (11, 3.2), panels, False, legend=0)


#: speeds of the GRF profiles at most (one panel each): a dense sweep shows evenly spread ones
PROFILE_SPEEDS = 6


def profile_speeds(speeds: list) -> list:
    """``speeds`` (sorted), or ``PROFILE_SPEEDS`` of them evenly spread, the ends included."""
    if len(speeds) <= PROFILE_SPEEDS:
        return speeds
    return [speeds[i] for i in np.linspace(0, len(speeds) - 1, PROFILE_SPEEDS).round().astype(int)]


def grf_profiles_figure(view: SweepResult):
    """Vertical GRF over stance per speed (``profile_speeds``) for the VP radii closest to
    -0.4 and +0.4 m."""
    speeds = profile_speeds(view.speeds)
    fig, axes = pyplot().subplots(1, max(len(speeds), 1), figsize=(2.6 * max(len(speeds), 1), 3),
                                sharey=True, squeeze=False)
    for ax, speed in zip(axes[0], speeds):
        ax.set_title(f"{speed:g} m/s")
        for target in (-0.4, 0.4):
            cands = [r for r in view.certified if view.speed_of(r) == speed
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
    if axes[0][-1].get_legend_handles_labels()[0]:  # a panel without a drawn gait has none
        axes[0][-1].legend(fontsize=7)
    return fig


def trunk_pitch_figure(view: SweepResult):
    """Trunk angle over the step at the middle speed, trunk excursion and mean pitch rate in
    stance against the VP radius."""
    fig, axes = pyplot().subplots(1, 3, figsize=(11, 3.2))
    speeds = view.speeds
    speed_mid = speeds[len(speeds) // 2] if speeds else None
    for r in view.certified:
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
    thin_legend(axes[1])
    return fig


CLOSED_LOOP_RADIUS = "stability.closed_loop.spectral_radius"


def stability_map_figure(view: SweepResult):
    """Spectral radius of every certified gait over speed and VP radius (stable ones ringed);
    beside it the closed loop's when the cases have one (``control:``)."""
    keys = [("stability.spectral_radius", "open loop")]
    if any(np.isfinite(number(r, CLOSED_LOOP_RADIUS)) for r in view.certified):
        keys.append((CLOSED_LOOP_RADIUS, "closed loop (touch-down-angle feedback)"))
    fig, axes = pyplot().subplots(1, len(keys), figsize=(6 * len(keys), 3.6), squeeze=False)
    for ax, (key, label) in zip(axes[0], keys):
        _stability_panel(view, fig, ax, key)
        ax.set_title(f"orbital stability of the certified gaits: {label}" if len(keys) > 1
                     else "orbital stability of the certified gaits")
    return fig


def _stability_panel(view: SweepResult, fig, ax, key: str) -> None:
    """One stability map: the spectral radius ``key`` of the certified gaits, the failures."""
    pts = [(view.speed_of(r), view.radius_of(r), number(r, key))
           for r in view.certified if np.isfinite(number(r, key))]
    if pts:
        x, y, c = map(np.array, zip(*pts))
        sc = ax.scatter(x, y, c=np.log10(c), cmap="coolwarm", vmin=-1, vmax=1, s=120,
                        edgecolors="k", label="certified gait (colour: spectral radius)")
        if (c < 1).any():
            ax.scatter(x[c < 1], y[c < 1], marker="o", facecolors="none", edgecolors="lime", s=260,
                       lw=2, label="ring: stable (spectral radius < 1)")
        fig.colorbar(sc, ax=ax, label="log10 spectral radius")
    if view.failed:
        reasons = ", ".join(sorted({no_gait_reason(r) for r in view.failed}))
        xy = [(view.speed_of(r), view.radius_of(r)) for r in view.failed]
        ax.scatter(*zip(*xy), marker="o", facecolors="none", edgecolors="0.4", s=120,
                   linestyle="--", label=f"no gait found ({reasons})")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("VP radius (m)")
    if pts or view.failed:
        ax.legend(fontsize=7, loc="best")


#: the figures of a sweep's report: name -> (title, function of a SweepResult -> Figure)
SWEEP_FIGURES = {
    "duty_and_peak_grf": ("Duty factor and peak vertical GRF vs speed",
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


def robustness_figure(robustness: dict):
    """The largest ground step down and up survived (``robustness.json`` of ``tslip-opt perturb
    SWEEP --largest-step``) against the VP radius, one line per speed, closed loop (open loop
    dotted where it survives anything, else said in words)."""
    fig, axes = pyplot().subplots(1, 2, figsize=(9, 3.4), sharey=True)
    cases = robustness["cases"]
    panels = ((axes[0], "step_down_m", "step down"), (axes[1], "step_up_m", "step up"))
    for ax, key, title in panels:
        for speed in sorted({c["speed"] for c in cases}):
            pts = sorted((c["vp_radius"], c.get(f"closed_loop.{key}"), c.get(f"open_loop.{key}"))
                         for c in cases if c["speed"] == speed)
            r, closed, opened = (np.array(v, dtype=float) for v in zip(*pts))
            line, = ax.plot(r, 100 * closed, "o-", label=f"{speed:g} m/s, closed loop")
            if np.nanmax(opened) > 0:
                ax.plot(r, 100 * opened, "s:", color=line.get_color(), label=f"{speed:g} m/s, open")
        if not any((c.get(f"open_loop.{key}") or 0) > 0 for c in cases):
            ax.text(0.02, 0.04, "open loop: no step survived in any case", fontsize=8,
                    transform=ax.transAxes)
        ax.set_xlabel("VP radius (m)")
        ax.set_title(f"largest {title} survived ({robustness['steps']} steps)")
    axes[0].set_ylabel("ground step (cm)")
    axes[0].set_ylim(bottom=0)  # after both panels: their axis is shared
    axes[1].legend(fontsize=7)
    return fig


#: the plane of the existence figure: (x, y) problem keys of a curve of folds
EXISTENCE_PLANE = ("gait.speed", "vp.radius")


def fold_curve_points(data: dict, source) -> tuple[list, list]:
    """(speeds, VP radii) of the located folds of a curve of folds (``folds.json``, read from
    ``source``) in the (speed, VP radius) plane, either way round; a one-line ``SpecError``
    when its two parameters are not that plane's."""
    keys = (data["fold_in"], data["parameter"])
    if set(keys) != set(EXISTENCE_PLANE):
        raise SpecError(
            f"{source}: a curve of folds of {data['parameter']} along {data['fold_in']}; the "
            f"sweep report draws only curves in {' and '.join(EXISTENCE_PLANE)} "
            f"(continue --parameter vp.radius --fold-in gait.speed)"
        )
    pairs = [(f["fold_in_value"], f["parameter"]) for f in data["folds"] if f["failure"] is None]
    xy = [p if keys == EXISTENCE_PLANE else p[::-1] for p in pairs]
    return [x for x, _ in xy], [y for _, y in xy]


def existence_figure(view: SweepResult, curves: list):
    """The sweep's grid in (speed, VP radius), certified cases filled and the others hollow,
    with each curve of folds (``curves``: (name, folds.json data)) drawn over it: where the
    continued family ends, against where the sweep found gaits."""
    fig, ax = pyplot().subplots(figsize=(6.4, 4.2))
    for rows, style, label in (
            (view.certified, dict(color="#2166ac"), "certified gait"),
            (view.failed, dict(mfc="none", mec="0.4"), "no gait found")):
        if rows:
            ax.plot([view.speed_of(r) for r in rows], [view.radius_of(r) for r in rows], "o",
                    ls="none", label=label, **style)
    for name, data in curves:
        x, y = fold_curve_points(data, name)
        ax.plot(x, y, "-", lw=2, color="k" if len(curves) == 1 else None,
                label=f"fold curve ({name})")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("VP radius (m)")
    ax.set_title("existence boundary of the continued family over the sweep grid")
    ax.legend(fontsize=7, loc="best")
    return fig


def fold_curves_of(directory: Path, given=()) -> list:
    """The curves of folds of a sweep's report: those in ``given`` (directories with a
    ``folds.json``) and those in the sweep's own subdirectories (e.g. written there by
    ``continue --fold-in gait.speed -o SWEEP/folds``): [(name, folds.json data)]."""
    from .branch_report import read_folds_json

    found = sorted(p.parent for p in Path(directory).glob("*/folds.json"))
    paths = list(dict.fromkeys(Path(p).resolve() for p in (*given, *found)))
    return [(p.name, read_folds_json(p)) for p in paths]


def sweep_figures(directory: Path, rows: list[dict], figs: Figures, fold_curves=()) -> None:
    """Every figure of ``SWEEP_FIGURES`` of a sweep's rows, into ``figs``, the robustness
    figure when ``perturb --largest-step`` has written ``robustness.json``, and the existence
    figure when there are curves of folds (``fold_curves_of``; ``fold_curves``: directories)."""
    view = SweepResult(Path(directory), tuple(rows))
    curves = fold_curves_of(directory, fold_curves)
    for name, data in curves:  # a curve it cannot draw is an error before any figure is made
        fold_curve_points(data, name)
    for name, (title, figure) in SWEEP_FIGURES.items():
        figs.add(name, title, figure(view))
    robustness = read_robustness(directory)
    if robustness is not None:
        figs.add("robustness", "Robustness vs VP radius: the largest ground step survived",
                 robustness_figure(robustness))
    if curves:
        figs.add("existence_boundary", "Curve of folds over the sweep's certified/failed grid",
                 existence_figure(view, curves))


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
