"""The animated GIF of a solution's step (trunk, leg, VP, GRF) for its report."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import pyplot
from .results import SavedSolution


def step_animation(saved: SavedSolution, path: Path, color: str, frames: int = 40) -> None:
    """Animated GIF of the step (trunk, leg, VP, GRF)."""
    plt = pyplot()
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
