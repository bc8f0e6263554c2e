"""The sketch of the TSLIP model for the concepts page: frames, angles, the VP regions, drawn at
build time with the package's own angle conversions (``tslip_opt.conventions``)."""

from __future__ import annotations

import io

import numpy as np

LEG_ANGLE_DEG = 60.0  # theta_L at touch-down
TRUNK_ANGLE_DEG = 100.0  # theta_C of the ostrich
HIP_TO_COM = 0.35  # m, drawn larger than the ostrich's 0.2 m to be legible
VP_RADIUS = 0.35  # m, the VPA drawn


def geometry() -> dict:
    """Foot, hip, CoM, the VPA and the hip-foot line's height below the CoM (m)."""
    from tslip_opt import conventions as cv

    alpha = cv.leg_deg_to_alpha(LEG_ANGLE_DEG)  # internal angle of foot -> hip
    phi = cv.trunk_deg_to_pitch(TRUNK_ANGLE_DEG)  # internal angle of hip -> CoM
    foot = np.zeros(2)
    hip = foot + np.array([np.cos(alpha), np.sin(alpha)])
    com = hip + HIP_TO_COM * np.array([np.cos(phi), np.sin(phi)])
    line_y = hip[1] * com[0] / hip[0]  # the hip-foot line below the CoM
    return {
        "foot": foot,
        "hip": hip,
        "com": com,
        "vpa": com + [0, VP_RADIUS],
        "line_y": line_y,
        "alpha": alpha,
        "phi": phi,
    }


def _arc(ax, centre, radius, start_deg, end_deg, label, offset):
    """An angle arc (mathematical degrees) with its label."""
    t = np.radians(np.linspace(start_deg, end_deg, 40))
    ax.plot(centre[0] + radius * np.cos(t), centre[1] + radius * np.sin(t), color="tab:red", lw=1)
    ax.annotate(label, centre + offset, color="tab:red", fontsize=11)


def _regions(ax, g):
    """The vertical through the CoM, split into the VPA, VPB and VPBL regions, labelled on the
    right."""
    cx, cy, ly = g["com"][0], g["com"][1], g["line_y"]
    for (y0, y1), name, color in (
        ((cy, cy + 0.45), "VPA (r_VP > 0)", "tab:blue"),
        ((ly, cy), "VPB (r_VP < 0), above\nthe hip-foot line", "tab:orange"),
        ((-0.02, ly), "VPBL: VPB below\nthe hip-foot line", "tab:purple"),
    ):
        ax.plot([cx, cx], [y0, y1], color=color, lw=5, alpha=0.35, solid_capstyle="butt")
        ax.annotate(
            name,
            (cx, (y0 + y1) / 2),
            xytext=(0.22, (y0 + y1) / 2),
            color=color,
            fontsize=9,
            va="center",
            arrowprops={"arrowstyle": "-", "color": color, "lw": 0.6},
        )


def _hip_torque(ax, hip):
    """A counter-clockwise arrow round the hip: the positive hip torque."""
    t = np.radians(np.linspace(200, 320, 30))
    x, y = hip[0] + 0.13 * np.cos(t), hip[1] + 0.13 * np.sin(t)
    ax.plot(x[:-1], y[:-1], color="tab:green", lw=1.2)
    ax.annotate(
        "", (x[-1], y[-1]), (x[-3], y[-3]), arrowprops={"arrowstyle": "->", "color": "tab:green"}
    )
    ax.annotate("τ_H > 0", (hip[0] - 0.3, hip[1] - 0.2), color="tab:green", fontsize=10)


def draw():
    """The sketch as a matplotlib Figure."""
    import matplotlib.pyplot as plt

    g = geometry()
    foot, hip, com, vpa = g["foot"], g["hip"], g["com"], g["vpa"]
    fig, ax = plt.subplots(figsize=(7, 5.4))
    ax.plot([-1.0, 0.5], [0, 0], color="0.3", lw=1)
    ax.plot(*np.c_[foot, hip], color="black", lw=2)
    ax.plot(*np.c_[hip, com + 0.5 * (com - hip)], color="tab:brown", lw=7, alpha=0.6)
    ax.plot(*hip, "ko", ms=6)
    ax.plot(*com, "o", color="white", mec="black", ms=10)
    ax.plot(*vpa, "*", color="tab:blue", ms=14)
    ax.plot(
        [foot[0], (vpa + 0.25 * (vpa - foot))[0]],
        [foot[1], (vpa + 0.25 * (vpa - foot))[1]],
        "--",
        color="tab:blue",
        lw=1,
    )
    ax.plot([foot[0], 1.3 * hip[0]], [foot[1], 1.3 * hip[1]], ":", color="0.5", lw=1)
    ax.annotate("GRF points at the VP", (vpa[0] + 0.04, vpa[1] + 0.08), color="tab:blue")
    ax.plot([hip[0], hip[0]], [hip[1], hip[1] + 0.35], ":", color="0.4")
    _arc(ax, foot, 0.22, 180 - LEG_ANGLE_DEG, 180, "θ_L", np.array([-0.33, 0.06]))
    _arc(ax, hip, 0.2, np.degrees(g["phi"]), 90, "θ_C", np.array([0.06, 0.2]))
    _regions(ax, g)
    _hip_torque(ax, hip)
    for text, xy in (
        ("foot", foot + [0.03, -0.07]),
        ("hip", hip + [-0.12, 0.03]),
        ("CoM", com + [-0.15, -0.1]),
        ("VP", vpa + [-0.12, 0.0]),
    ):
        ax.annotate(text, xy, fontsize=10)
    origin = np.array([-0.95, 0.1])
    ax.annotate("", origin + [0.25, 0], origin, arrowprops={"arrowstyle": "->"})
    ax.annotate("", origin + [0, 0.25], origin, arrowprops={"arrowstyle": "->"})
    ax.annotate("x (running)", origin + [0.27, -0.02], fontsize=9)
    ax.annotate("y", origin + [-0.02, 0.28], fontsize=9)
    ax.annotate(
        "τ_H > 0: counter-clockwise,\ntorque of the trunk on the leg", (-0.95, 1.35), fontsize=9
    )
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 0.95)
    ax.set_ylim(-0.1, 1.5)
    ax.axis("off")
    return fig


def svg() -> bytes:
    """The sketch as SVG."""
    import matplotlib.pyplot as plt

    fig = draw()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="svg", bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()
