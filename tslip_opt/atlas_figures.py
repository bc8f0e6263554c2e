"""Atlas maps of a sweep over a 2-D grid (e.g. ``problems/atlas.yaml``: speed x VP radius): one
cell per case, coloured by whether a gait was certified there, its cost of transport, peak
vertical GRF and orbital stability. Cells without a certified gait are never coloured as data."""

from __future__ import annotations

import numpy as np

from .figures import Figures, pyplot
from .statuses import Status
from .sweep_summary import number

#: the value maps: (title, summary column, colour bar label, log10 of the value?)
VALUE_MAPS = (
    ("hip cost of transport (positive work)", "cost_of_transport.positive", "CoT (-)", False),
    ("peak vertical GRF", "metrics.peak_vertical_grf_bw", "peak vertical GRF (BW)", False),
    ("orbital stability", "stability.spectral_radius", "log10 spectral radius", True),
)
AXIS_LABELS = {"grid.gait.speed": "speed (m/s)", "grid.vp.radius": "VP radius (m)"}


def atlas_axes(rows: list[dict]) -> tuple[str, str] | None:
    """The two numeric grid columns that vary over the rows (speed first when it is one), or
    None when the grid is not 2-D."""
    keys = [k for k in dict.fromkeys(k for r in rows for k in r) if k.startswith("grid.")]
    varied = [
        k
        for k in keys
        if len({number(r, k) for r in rows}) > 1 and all(np.isfinite(number(r, k)) for r in rows)
    ]
    if len(varied) != 2:
        return None
    return tuple(sorted(varied, key=lambda k: k != "grid.gait.speed"))


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges around sorted grid values (half way between neighbours)."""
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def grid_values(rows: list[dict], axes: tuple, value) -> tuple:
    """(x values, y values, matrix [y, x] of ``value(row)``, NaN where no case)."""
    xs = np.unique([number(r, axes[0]) for r in rows])
    ys = np.unique([number(r, axes[1]) for r in rows])
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        grid[np.searchsorted(ys, number(r, axes[1])), np.searchsorted(xs, number(r, axes[0]))] = (
            value(r)
        )
    return xs, ys, grid


def _existence(ax, rows, axes) -> None:
    """Certified (green), skipped by inference (tan), no gait (grey), not run (white)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    kind = {Status.SUCCESS: 1.0, Status.SKIPPED: 0.5}
    xs, ys, grid = grid_values(rows, axes, lambda r: kind.get(r.get("status"), 0.0))
    for r in rows:  # a case never run is left white
        if r.get("status") == "not_run":
            grid[
                np.searchsorted(ys, number(r, axes[1])), np.searchsorted(xs, number(r, axes[0]))
            ] = np.nan
    ax.pcolormesh(
        _edges(xs),
        _edges(ys),
        grid,
        cmap=ListedColormap(["0.75", "tan", "tab:green"]),
        vmin=0,
        vmax=1,
        label="cases run (1: certified gait, 0.5: skipped (inferred), 0: none)",
    )
    n_ok, n_skipped = int(np.sum(grid == 1.0)), int(np.sum(grid == 0.5))
    skipped = f", {n_skipped} skipped (inferred)" if n_skipped else ""
    ax.set_title(f"gait certified: {n_ok} of {len(rows)} cases{skipped}")
    ax.legend(
        handles=[
            Patch(color="tab:green", label="certified gait"),
            Patch(color="tan", label="skipped (inferred)"),
            Patch(color="0.75", label="no gait found"),
        ],
        fontsize=7,
        loc="upper right",
    )


def _value_map(fig, ax, rows, axes, title, key, label, log) -> None:
    """A summary column over the grid, on the certified cells only."""

    def value(r):
        v = number(r, key) if r.get("status") == Status.SUCCESS else np.nan
        if log:
            return np.log10(v) if v > 0 else np.nan
        return v

    xs, ys, grid = grid_values(rows, axes, value)
    ax.set_facecolor("0.92")  # no certified gait: the background, not a colour of the scale
    if np.isfinite(grid).any():
        style = dict(cmap="coolwarm", vmin=-1, vmax=1) if log else dict(cmap="viridis")
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), label=key, **style)
        fig.colorbar(mesh, ax=ax, label=label)
        if log and np.nanmin(grid) < 0 < np.nanmax(grid):
            ax.contour(xs, ys, np.ma.masked_invalid(grid), levels=[0], colors="k", linewidths=1)
    else:
        ax.text(
            0.5,
            0.5,
            f"no certified case has `{key}`" + ("\n(is analysis.stability off?)" if log else ""),
            ha="center",
            va="center",
            transform=ax.transAxes,
            color="0.3",
            fontsize=8,
        )
    ax.set_title(title + (" (black line: spectral radius 1)" if log else ""), fontsize=9)


def atlas_figure(rows: list[dict], axes: tuple):
    """Existence, cost of transport, peak GRF and stability over the 2-D grid ``axes``."""
    fig, panels = pyplot().subplots(2, 2, figsize=(11, 7.5), sharex=True, sharey=True)
    for ax in panels.ravel():
        ax.grid(False)
    _existence(panels[0, 0], rows, axes)
    for ax, spec in zip(panels.ravel()[1:], VALUE_MAPS):
        _value_map(fig, ax, rows, axes, *spec)
    for ax in panels[1]:
        ax.set_xlabel(AXIS_LABELS.get(axes[0], axes[0].removeprefix("grid.")))
    for ax in panels[:, 0]:
        ax.set_ylabel(AXIS_LABELS.get(axes[1], axes[1].removeprefix("grid.")))
    return fig


def atlas_figures(rows: list[dict], figs: Figures) -> None:
    """The atlas maps of a sweep into ``figs`` when its grid is 2-D (nothing otherwise)."""
    axes = atlas_axes(rows)
    if axes is not None:
        figs.add(
            "atlas",
            "Atlas: existence, cost of transport, peak GRF and stability over the grid",
            atlas_figure(rows, axes),
        )
