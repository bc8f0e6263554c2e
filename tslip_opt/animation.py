"""The animated GIF of a solution's step (trunk, leg, VP, GRF) for its report."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import pyplot
from .solution import Solution


def step_animation(saved: Solution, path: Path, color: str, frames: int = 40) -> None:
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


def recovery_animation(npz: Path, path: Path, frames: int = 80) -> None:
    """Animated GIF of a perturbation's recovery (``perturb.npz``): open loop above, closed
    loop below, trunk and stance leg over the stepped ground, the view following the CoM; a
    loop that fell stops there and says so."""
    plt = pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    with np.load(npz) as f:
        data = {k: f[k] for k in f.files}
    loops = [loop for loop in ("open_loop", "closed_loop") if f"{loop}_com" in data]
    n = max(len(data[f"{loop}_com"]) for loop in loops)
    fig, axes = plt.subplots(len(loops), 1, figsize=(6, 1.2 + 1.8 * len(loops)), squeeze=False)
    r, dy, x_step = float(data["hip_to_com"]), float(data["ground_dy"]), float(data["ground_x"])
    artists = []
    for ax, loop in zip(axes[:, 0], loops):
        com = data[f"{loop}_com"]
        ax.plot([com[:, 0].min() - 3, x_step, x_step, com[:, 0].max() + 3], [0, 0, dy, dy],
                color="0.3", lw=0.8)
        ax.set_ylim(min(0.0, dy) - 0.1, com[:, 1].max() + 0.4)
        ax.set_aspect("equal")
        artists.append((loop, ax, ax.plot([], [], color="k", lw=3)[0],
                        ax.plot([], [], color="0.4", lw=1.5)[0]))

    def draw(i):
        for loop, ax, trunk, leg in artists:
            com, pitch, foot = (data[f"{loop}_{k}"] for k in ("com", "pitch", "foot"))
            k = min(int(i * n / frames), len(com) - 1)
            axis = np.array([np.cos(pitch[k]), np.sin(pitch[k])])
            hip, head = com[k] - r * axis, com[k] + 0.35 * axis
            trunk.set_data([hip[0], head[0]], [hip[1], head[1]])
            leg.set_data([foot[k, 0], hip[0]], [foot[k, 1], hip[1]])  # NaN in flight: no leg
            ax.set_xlim(com[k, 0] - 2.0, com[k, 0] + 2.0)
            fell = len(com) < n and k == len(com) - 1
            ax.set_title(loop.replace("_", " ") + (": fell" if fell else ""), fontsize=9)

    anim = FuncAnimation(fig, draw, frames=frames)
    tmp = path.with_suffix(".tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=20))
    plt.close(fig)
    tmp.replace(path)
