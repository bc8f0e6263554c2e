"""The sweep report's figures at atlas scale (2000 cases): a legend that fits, no collapsed
layout, one artist per series rather than one per gait (a 2000-case report took minutes)."""
import io
import warnings
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from tslip_opt.reproduction_data import Data
from tslip_opt.reproduction_figures import energy_figure
from tslip_opt.results import SweepResult
from tslip_opt.sweep_figures import LEGEND_ENTRIES, duty_figure, grf_profiles_figure

SPEEDS, RADII = np.linspace(3, 12, 40), np.linspace(-0.6, 0.6, 50)


def atlas_rows() -> list[dict]:
    """Certified-looking summary rows of a 40 x 50 grid (no case files)."""
    rows = []
    for v in SPEEDS:
        for r in RADII:
            row = {"case_id": f"speed={v:g}_radius={r:g}", "status": "success",
                   "grid.gait.speed": v, "grid.vp.radius": r, "gait.speed": v, "vp.radius": r,
                   "metrics.duty_factor": 0.5, "metrics.peak_vertical_grf_bw": 3 + v / 10 + r}
            for key in ("kinetic_linear", "potential", "spring"):
                row |= {f"energy.{key}.min": v, f"energy.{key}.max": 2 * v,
                        f"energy.{key}.mean": 1.5 * v}
            rows.append(row)
    return rows


def drawn_without_warnings(fig) -> None:
    """Draw the figure as the report saves it; a layout warning fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig.savefig(io.BytesIO(), format="png", bbox_inches="tight")
    plt.close(fig)


def test_dense_sweep_legends_list_every_kth_line_and_fit(tmp_path):
    view = SweepResult(Path(tmp_path), tuple(atlas_rows()))
    fig = duty_figure(view)
    legend = fig.axes[1].get_legend()
    assert len(legend.get_texts()) <= LEGEND_ENTRIES
    assert "of 50 entries" in legend.get_title().get_text()
    assert len(fig.axes[1].lines) == 50  # every radius still drawn
    drawn_without_warnings(fig)


def test_dense_sweep_shows_a_few_grf_profile_panels(tmp_path):
    fig = grf_profiles_figure(SweepResult(Path(tmp_path), tuple(atlas_rows())))
    titles = [ax.get_title() for ax in fig.axes]
    assert len(titles) == 6 and titles[0] == "3 m/s" and titles[-1] == "12 m/s"
    plt.close(fig)


def test_paper_energy_figure_draws_one_artist_set_per_radius():
    rows = atlas_rows()
    fig = energy_figure(Data(rows, rows, rows))
    ax = fig.axes[0]
    assert len(ax.collections) == 2 * len(RADII)  # range lines and mean dots per radius
    assert sum(len(c.get_offsets()) for c in ax.collections[1::2]) == len(rows)
    drawn_without_warnings(fig)
