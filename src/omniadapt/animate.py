"""A GIF of the robot (body, wheels, centre-of-mass marker) moving along its reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.figure import Figure


def animate(result, path: str | Path, *, frames: int = 120, fps: int = 20) -> Path:
    """Write an animated GIF of ``result`` to ``path``; a run without a single recorded state raises ValueError."""
    path = Path(path)
    if len(result.t) == 0:
        raise ValueError(f"nothing to animate: the run recorded no state ({result.message})")
    g, p = result.robot.geometry, result.robot.physics
    idx = np.unique(np.linspace(0, len(result.t) - 1, min(frames, len(result.t))).astype(int))
    fig = Figure(figsize=(5, 5), layout="constrained")
    ax = fig.subplots()
    ax.plot(result.xi_d[:, 0], result.xi_d[:, 1], "k--", lw=0.8)
    pad = g.l * 1.5
    ax.set_xlim(min(result.xi[:, 0].min(), result.xi_d[:, 0].min()) - pad,
                max(result.xi[:, 0].max(), result.xi_d[:, 0].max()) + pad)
    ax.set_ylim(min(result.xi[:, 1].min(), result.xi_d[:, 1].min()) - pad,
                max(result.xi[:, 1].max(), result.xi_d[:, 1].max()) + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    (trail,) = ax.plot([], [], lw=1, color="C0")
    (body,) = ax.plot([], [], lw=1.5, color="C0")
    wheels = [ax.plot([], [], lw=4, color="0.2")[0] for _ in g.alpha]
    (com,) = ax.plot([], [], "o", color="C3", ms=5)
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8)
    circle = np.linspace(0, 2 * np.pi, 60)

    def draw(k):
        x, y, th = result.xi[k]
        body.set_data(x + g.l * np.cos(circle), y + g.l * np.sin(circle))
        if g.layout is None:
            for wline, al in zip(wheels, g.alpha, strict=True):
                cx, cy = x + g.l * np.cos(th + al), y + g.l * np.sin(th + al)
                # The wheel rolls along its tangent: the direction [-sin, cos] of its position angle.
                tx, ty = -np.sin(th + al) * g.r, np.cos(th + al) * g.r
                wline.set_data([cx - tx, cx + tx], [cy - ty, cy + ty])
        else:  # a general layout: each wheel at its contact, along its drive direction
            c, s = np.cos(th), np.sin(th)
            for wline, w in zip(wheels, g.layout, strict=True):
                cx, cy = x + c * w.x - s * w.y, y + s * w.x + c * w.y
                tx, ty = np.cos(th + w.drive_angle) * w.radius, np.sin(th + w.drive_angle) * w.radius
                wline.set_data([cx - tx, cx + tx], [cy - ty, cy + ty])
        com.set_data([x + p.d * np.cos(th + p.phi)], [y + p.d * np.sin(th + p.phi)])
        trail.set_data(result.xi[: k + 1, 0], result.xi[: k + 1, 1])
        label.set_text(f"t = {result.t[k]:.1f} s")
        return [body, com, trail, label, *wheels]

    anim = FuncAnimation(fig, draw, frames=idx, blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    return path
