"""Animated GIF of the arm following its desired path.

A face: frames drawn with matplotlib's Agg canvas (blitting), written as a GIF by
pillow.  The thesis gives only the lumped parameters p1, p2, p3 (2.10), not the
link lengths, so the drawing of the closed-form two-link arm uses lengths chosen for
the picture (default 1 m each); they change nothing in the simulation.  A chain
(``plant.kind = "chain"``) is drawn from its own forward kinematics
(:meth:`neuroadapt.definitions.models.Chain.forward_kinematics`: base, joint origins, tip): in its
plane for a planar chain, as a 3-D stick figure otherwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from ..simulation.results import Result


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

    if frames < 2:
        raise ValueError(f"frames = {frames} must be at least 2")
    idx = np.linspace(0, result.t.size - 1, frames).round().astype(int)
    every = slice(None, None, max(1, result.t.size // 1000))
    if result.scenario.plant.kind == "chain":
        chain = result.scenario.plant.model()
        plane = planar_basis(chain)
        if plane is None:
            return _animate_3d(result, chain, Path(path), idx, fps, dpi, title)
        pts = chain_points(chain, result.q[idx]) @ plane.T
        pts_d = chain_points(chain, result.q_des[idx]) @ plane.T
        path_d = chain_points(chain, result.q_des[every])[:, -1] @ plane.T
        reach = float(np.abs(chain_points(chain, result.q[every])).max()) / 1.05 or 1.0
        what = f"Planar {chain.n}-joint chain {chain.name!r}"
    elif result.q.shape[1] == 2:
        elbow, tip = forward_kinematics(result.q[idx], l1, l2)
        elbow_d, tip_d = forward_kinematics(result.q_des[idx], l1, l2)
        pts = np.stack([np.zeros_like(elbow), elbow, tip], axis=1)
        pts_d = np.stack([np.zeros_like(elbow_d), elbow_d, tip_d], axis=1)
        path_d = forward_kinematics(result.q_des[every], l1, l2)[1]
        reach = l1 + l2
        what = f"Two-link arm, l1 = {l1:g} m, l2 = {l2:g} m (drawing only)"
    else:
        raise ValueError(f"animate_arm needs a two-link run or a chain, got {result.q.shape[1]} joint(s)")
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
    ax.set_title(title or what, fontsize=11)
    ax.plot(path_d[:, 0], path_d[:, 1], "k:", lw=1.2, label="desired tip path")
    desired, = ax.plot([], [], "--", color="0.5", lw=2.0, label="desired arm q_d")
    arm, = ax.plot([], [], "o-", color=colour, lw=4, ms=7, label="arm q")
    trace, = ax.plot([], [], "-", color="0.2", lw=1.2, label="tip trace")
    clock = ax.text(0.02, 0.95, "", transform=ax.transAxes, fontsize=12)
    ax.legend(fontsize=10, loc="lower left")

    def draw(k: int):
        i = idx[k]
        arm.set_data(pts[k, :, 0], pts[k, :, 1])
        desired.set_data(pts_d[k, :, 0], pts_d[k, :, 1])
        trace.set_data(pts[:k + 1, -1, 0], pts[:k + 1, -1, 1])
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
    return _save(images, Path(path), fps)


def _save(images, path: Path, fps: int) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0, optimize=False)
    return path


def chain_points(chain, q: np.ndarray) -> np.ndarray:
    """The stick figure of a chain at each row of ``q``: base origin, joint origins and
    tip in base coordinates, shape (N, n + 2, 3) (:meth:`~neuroadapt.definitions.models.Chain.forward_kinematics`)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.zeros((q.shape[0], chain.n + 2, 3))
    for i, qi in enumerate(q):
        out[i, 1:] = chain.forward_kinematics(qi)
    return out


def planar_basis(chain, samples: int = 8, tol: float = 1e-9) -> np.ndarray | None:
    """(2, 3) orthonormal rows spanning the plane the chain moves in, or None if its
    stick figure leaves every plane (a spatial arm).

    The figure at a few random configurations is planar if the points' second moment
    about their mean has a null direction (smallest singular value ≤ ``tol`` times the
    largest); the two leading right singular vectors span the plane.
    """
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (samples, chain.n))
    pts = chain_points(chain, q).reshape(-1, 3)
    _, s, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
    if s[2] > tol * max(s[0], 1e-300):
        return None
    return vt[:2]


def _animate_3d(result: "Result", chain, path: Path, idx: np.ndarray, fps: int, dpi: int,
                title: str | None) -> Path:
    """A spatial chain as a 3-D stick figure (each frame drawn in full: 3-D axes do not blit)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    pts = chain_points(chain, result.q[idx])
    pts_d = chain_points(chain, result.q_des[idx])
    path_d = chain_points(chain, result.q_des[::max(1, result.t.size // 500)])[:, -1]
    lo = np.minimum(pts.min(axis=(0, 1)), path_d.min(axis=0))
    hi = np.maximum(pts.max(axis=(0, 1)), path_d.max(axis=0))
    centre = 0.5 * (lo + hi)
    half = 0.55 * float(np.max(hi - lo)) or 0.5
    fig = Figure(figsize=(4.5, 4.5), dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    canvas = FigureCanvasAgg(fig)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.set_zlabel("z [m]", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.set_title(title or f"{chain.n}-joint chain {chain.name!r}", fontsize=8)
    ax.plot(path_d[:, 0], path_d[:, 1], path_d[:, 2], "k:", lw=1.0, label="desired tip path")
    desired, = ax.plot([], [], [], "--", color="0.5", lw=1.5, label="desired arm q_d")
    arm, = ax.plot([], [], [], "o-", color="C0", lw=3, ms=4, label="arm q")
    trace, = ax.plot([], [], [], "-", color="C3", lw=1.0, label="tip trace")
    clock = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=8)
    ax.legend(fontsize=6, loc="lower left")
    images = []
    for k, i in enumerate(idx):
        arm.set_data_3d(pts[k, :, 0], pts[k, :, 1], pts[k, :, 2])
        desired.set_data_3d(pts_d[k, :, 0], pts_d[k, :, 1], pts_d[k, :, 2])
        trace.set_data_3d(pts[:k + 1, -1, 0], pts[:k + 1, -1, 1], pts[:k + 1, -1, 2])
        clock.set_text(f"t = {result.t[i]:5.2f} s")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[:, :, :3].copy()).quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    return _save(images, path, fps)


__all__ = ["animate_arm", "forward_kinematics", "chain_points", "planar_basis"]
