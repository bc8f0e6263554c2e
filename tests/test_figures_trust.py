"""Figures a researcher would trust (issue 18): cases without a gait drawn apart and explained,
constant panels said in words, every marker in a legend, arrows with a stated scale."""
from pathlib import Path

import numpy as np
import pytest

from tslip_opt.results import SweepResult
from tslip_opt.sweep_figures import duty_figure, no_gait_reason, stability_map_figure


def rows():
    ok = [{"case_id": f"speed={v}_radius={r}", "status": "success", "gait.speed": v, "vp.radius": r,
           "metrics.duty_factor": 0.5, "metrics.peak_vertical_grf_bw": 3 + v / 10 + r,
           "stability.spectral_radius": 0.8 if r > 0 else 1.5}
          for v in (4.0, 6.0) for r in (-0.2, 0.2)]
    failed = {"case_id": "speed=6_radius=-0.6", "status": "not_converged", "grid.gait.speed": 6.0,
              "grid.vp.radius": -0.6,
              "message": "hint: damping ended at its bound free.damping.max"}
    return SweepResult(Path("."), tuple(ok + [failed]))


def labels(ax):
    return [h.get_label() for h in ax.get_legend_handles_labels()[0]]


def test_failed_cases_are_drawn_apart_with_a_reason():
    fig = duty_figure(rows())
    grf_axes = fig.axes[1]
    strip = [line for line in grf_axes.lines if line.get_label().startswith("no gait found")]
    assert len(strip) == 1 and strip[0].get_markerfacecolor() == "none"
    assert "a design value at its bound" in strip[0].get_label()
    data_lows = min(min(line.get_ydata()) for line in grf_axes.lines if line not in strip)
    assert strip[0].get_ydata()[0] < data_lows  # below every data point, in its own band
    assert no_gait_reason({"status": "timeout", "message": ""}) == "timeout"


def test_a_constant_panel_says_so_instead_of_drawing_a_line():
    duty_axes = duty_figure(rows()).axes[0]
    assert [t.get_text() for t in duty_axes.texts] == ["0.5 in every certified case"]
    assert all(line.get_label().startswith("no gait found") for line in duty_axes.lines)


def test_stability_map_explains_every_marker():
    ax = stability_map_figure(rows()).axes[0]
    found = labels(ax)
    assert any(s.startswith("ring: stable") for s in found)
    assert any(s.startswith("certified gait") for s in found)
    assert any(s.startswith("no gait found") for s in found)


def test_grf_arrow_scale_is_a_round_number_half_a_leg_long():
    from tslip_opt.figures import grf_arrow_scale
    grf = np.array([[0.3, 3.6], [0.0, 1.0]])
    scale = grf_arrow_scale(grf, 1.0)
    assert scale == pytest.approx(0.1)
    assert scale * np.linalg.norm(grf[0]) <= 0.5 + 1e-12
    assert grf_arrow_scale(np.array([[0.0, 0.4]]), 1.0) == pytest.approx(1.0)


def test_markdown_tables_keep_absolute_value_bars():
    from tslip_opt.report import _md_table
    text = _md_table(["rule expects"], [["VPB with |r_VP| < 30 cm"]])
    assert r"\|r_VP\|" in text and "/r_VP/" not in text
