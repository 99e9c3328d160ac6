"""Animated GIF of the planar two-link arm following its desired path.

A face: frames drawn with matplotlib's Agg canvas (blitting), written as a GIF by
pillow.  The thesis gives only the lumped parameters p1, p2, p3 (2.10), not the
link lengths, so the drawing uses lengths chosen for the picture (default 1 m each);
they change nothing in the simulation.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .simulate import Result


def forward_kinematics(q: np.ndarray, l1: float, l2: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Elbow and end-effector positions of the planar arm.

    .. math::
        p_1 = l_1 [\cos q_1, \sin q_1], \quad
        p_2 = p_1 + l_2 [\cos(q_1 + q_2), \sin(q_1 + q_2)]

    Parameters
    ----------
    q : ndarray, shape (N, 2)
        Joint angles [rad].
    l1, l2 : float
        Link lengths [m].

    Returns
    -------
    elbow, tip : ndarray, shape (N, 2)
    """
    q = np.asarray(q, dtype=float)
    elbow = l1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=1)
    a = q[:, 0] + q[:, 1]
    tip = elbow + l2 * np.stack([np.cos(a), np.sin(a)], axis=1)
    return elbow, tip


def animate_arm(result: "Result", path: str | Path, l1: float = 1.0, l2: float = 1.0,
                frames: int = 120, fps: int = 12, dpi: int = 90, title: str | None = None) -> Path:
    """Write a GIF of the arm (solid) over the desired arm (dashed) and desired tip path.

    Parameters
    ----------
    result : Result
        A two-link run.
    path : str or Path
        Output ``.gif`` file.
    l1, l2 : float
        Link lengths used for drawing only [m] (not in the thesis).
    frames : int
        Number of frames, evenly spread over the run.
    fps : int
        Frames per second of the GIF.
    dpi : int
        Resolution (the figure is 6 × 6 in: 540 × 540 px at the default 90 dpi).
    title : str, optional
        Title above the arm.

    Returns
    -------
    Path
        The GIF written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    if result.q.shape[1] != 2:
        raise ValueError(f"animate_arm needs a two-link run, got {result.q.shape[1]} joint(s)")
    if frames < 2:
        raise ValueError(f"frames = {frames} must be at least 2")
    idx = np.linspace(0, result.t.size - 1, frames).round().astype(int)
    elbow, tip = forward_kinematics(result.q[idx], l1, l2)
    elbow_d, tip_d = forward_kinematics(result.q_des[idx], l1, l2)
    path_d = forward_kinematics(result.q_des[::max(1, result.t.size // 1000)], l1, l2)[1]
    reach = l1 + l2
    from .plots import style

    colour = style(result.scenario.controller.kind, getattr(result.scenario.controller, "variant", None))["color"]
    fig = Figure(figsize=(6.0, 6.0), dpi=dpi)  # a fixed layout: no per-frame layout solving
    ax = fig.subplots()
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.1, top=0.93)
    ax.set_xlim(-1.1 * reach, 1.1 * reach)
    ax.set_ylim(-1.1 * reach, 1.1 * reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=11)
    ax.set_ylabel("y [m]", fontsize=11)
    ax.tick_params(labelsize=10)
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"Two-link arm, l1 = {l1:g} m, l2 = {l2:g} m (drawing only)", fontsize=11)
    ax.plot(path_d[:, 0], path_d[:, 1], "k:", lw=1.2, label="desired tip path")
    desired, = ax.plot([], [], "--", color="0.5", lw=2.0, label="desired arm q_d")
    arm, = ax.plot([], [], "o-", color=colour, lw=4, ms=7, label="arm q")
    trace, = ax.plot([], [], "-", color="0.2", lw=1.2, label="tip trace")
    clock = ax.text(0.02, 0.95, "", transform=ax.transAxes, fontsize=12)
    ax.legend(fontsize=10, loc="lower left")

    def draw(k: int):
        i = idx[k]
        arm.set_data([0.0, elbow[k, 0], tip[k, 0]], [0.0, elbow[k, 1], tip[k, 1]])
        desired.set_data([0.0, elbow_d[k, 0], tip_d[k, 0]], [0.0, elbow_d[k, 1], tip_d[k, 1]])
        trace.set_data(tip[:k + 1, 0], tip[:k + 1, 1])
        clock.set_text(f"t = {result.t[i]:5.2f} s")
        return arm, desired, trace, clock

    # Blitting: the axes, ticks, legend and desired path are drawn once; each frame
    # restores that background and draws only the moving artists (text layout of the
    # static parts would otherwise dominate the cost).
    canvas = FigureCanvasAgg(fig)
    for artist in (arm, desired, trace, clock):
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(frames):
        canvas.restore_region(background)
        for artist in draw(k):
            ax.draw_artist(artist)
        canvas.blit(fig.bbox)
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[:, :, :3].copy()).quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0, optimize=False)
    return path


__all__ = ["animate_arm", "forward_kinematics"]
