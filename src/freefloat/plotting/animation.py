"""A GIF of the robot and its base moving along a planned trajectory.

The inertial origin is the system centre of mass (it stays fixed: zero linear momentum). Each
frame puts the base where it must be for the CoM to stay there (``robot.base_position``), rotated
by the base attitude (the collocated attitude state when the task carries it, else integrated
from the zero-momentum base angular velocity, see
:func:`~freefloat.plotting.trajectory.base_motion`), and draws the links as segments between
joint positions. Planar robots are drawn in their plane; spatial robots as two orthographic
projections (x-y and x-z). The limits are fixed over all frames and both axes share one scale.

A capture task (:class:`~freefloat.planning.capture.Capture`) also draws its target at its
numeric pose (:meth:`~freefloat.models.TargetBody.trajectory`) in each frame: the body as the
uniform box of its mass and principal inertia (see :func:`_target_box`), its CoM, the grapple
point, the grasp axis through it and the keep-out circle when the task has one. The scene is the
chaser's CoM frame (inertial: the CoM drifts at ``p / M`` in the world frame under a linear
momentum), so the target is drawn at its world pose less that drift, ``(t - t0) p / M``: the end
effector meets the grapple point at capture.

Frames are rendered with matplotlib's Agg canvas: the static part (axes, ticks, labels, the
end-effector path) once, without a layout engine, then per frame only the moving artists
blitted on it (all links one line, so a 7-joint arm costs what a 2-link one does), with the
time stamp written by Pillow (matplotlib's text layout was a third of a frame). Pillow writes
the GIF, with one palette for all frames computed from a few frames spread over the motion;
~60 frames make a GIF of a few hundred kilobytes.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.io.atomic import atomic_open
from freefloat.planning.capture import Capture
from freefloat.plotting._style import ResultLike, color, phase_of, plain_text
from freefloat.plotting.trajectory import base_motion

_OVERSAMPLE = 8  # attitude quadrature points per frame interval
_PIXELS = 480  # frame width (and height for planar robots)
_MAX_FRAMES = 400
_COLOURS = 64  # of the GIF's one palette: flat colours and antialiased edges need no more


def animate(
    result: ResultLike,
    task: Any,
    path: str | os.PathLike,
    frames: int = 60,
    *,
    duration: float | None = None,
) -> Path:
    """Write a GIF animation of the robot and its base.

    Parameters
    ----------
    result : Result, Solution or PhaseSolution
    task : PointToPoint or Capture
        The task the result solves (its robot; a capture's target is drawn too).
    path : path-like
        GIF file to write (atomically).
    frames : int
        Number of frames, uniform in time from ``t0`` to ``tf`` (2 to 400). The default, 60,
        plays a 5 s motion at 12 frames per second; up to 100 keep the file well under 2 MB.
        The time to write the GIF is about proportional to it.
    duration : float, optional
        Playback length in seconds. Default: real time, clipped to 3-12 s. The last frame is held
        one extra second.

    Returns
    -------
    Path
    """
    if isinstance(frames, bool) or not isinstance(frames, int | np.integer):
        raise ProblemDefinitionError(describe("frames", "an integer", frames, "e.g. frames=60."))
    if not 2 <= frames <= _MAX_FRAMES:
        raise ProblemDefinitionError(
            describe("frames", f"between 2 and {_MAX_FRAMES}", frames, "e.g. frames=60.")
        )
    phase = phase_of(result)
    robot = task.robot
    motion = base_motion(result, task, points=(int(frames) - 1) * _OVERSAMPLE + 1)
    pick = slice(None, None, _OVERSAMPLE)
    time = motion.time[pick]
    target = None
    if isinstance(task, Capture):
        drift = np.outer(time - phase.t0, task.com_velocity)  # the chaser's CoM, world frame
        target = _TargetScene.build(task, time, drift)
    scene = _Scene.build(robot, motion.q[pick], motion.attitude[pick], target=target)
    span = phase.tf - phase.t0
    seconds = float(np.clip(span, 3.0, 12.0)) if duration is None else float(duration)
    if not np.isfinite(seconds) or seconds <= 0:
        raise ProblemDefinitionError(
            describe("duration", "a positive number of seconds", duration, "e.g. 5.")
        )
    # GIF delays are in units of 10 ms; browsers treat delays under 20 ms as 100 ms.
    delay = max(20, round(1000 * seconds / frames / 10) * 10)
    frame = _render(scene, time, robot, phase.tf)
    from PIL import Image

    # One palette for all frames, from a strip of frames spread over the motion (so that every
    # colour that ever appears, e.g. the end-effector path in full, has an entry). Five frames
    # hold every colour drawn (the moving artists have few). Fast octree: a tenth of the time
    # of median cut here, and closer to the frames (mean error 1.1 against 2.6 of 255).
    picks = sorted({round(i * (len(time) - 1) / 4) for i in range(5)})
    sample = [frame(k) for k in picks]
    strip = Image.new("RGB", (sample[0].width, sample[0].height * len(sample)), "white")
    for i, im in enumerate(sample):
        strip.paste(im, (0, i * im.height))
    palette = strip.quantize(colors=_COLOURS, method=Image.Quantize.FASTOCTREE)
    # Each frame indexed as soon as it is drawn: 60 RGB frames held until the end were 40 MB
    # more to allocate and fault in (a third of the GIF's time in a fresh process).
    indexed = [
        frame(k).quantize(palette=palette, dither=Image.Dither.NONE) for k in range(len(time))
    ]
    delays = [delay] * len(indexed)
    delays[-1] += 1000
    target = Path(path)
    with atomic_open(target, "wb") as handle:
        indexed[0].save(
            handle,
            format="GIF",
            save_all=True,
            append_images=indexed[1:],
            duration=delays,
            loop=0,
            disposal=1,
            # Pillow's optimize gives every frame a palette of its own, which then makes it
            # compare frames in RGBA: three quarters of the time to write, for a file about
            # half the size (a few hundred kB either way).
            optimize=False,
        )
    return target


class _Scene:
    """World positions of everything drawn, per frame (arrays of shape (frames, points, dim))."""

    def __init__(self, bodies, base_box, edges, ee, com, planar, base, target=None):
        self.bodies = bodies  # (F, B, d): body frame origins (joint positions)
        self.base = base  # index of the base body in ``bodies``
        self.base_box = base_box  # (F, C, d): corners of the base square / cube
        self.edges = edges  # list of (start, end) point arrays (F, d)
        self.ee = ee  # (F, E, d): end-effector positions
        self.com = com  # (d,): system centre of mass (the origin)
        self.planar = planar
        self.target: _TargetScene | None = target  # a capture's target, or None

    @classmethod
    def build(
        cls,
        robot: Any,
        q: np.ndarray,
        attitude: np.ndarray,
        *,
        target: _TargetScene | None = None,
    ) -> _Scene:
        tree, f = robot.tree, robot.functions
        count, d = q.shape[0], robot.position_dim
        qT, attT = q.T, attitude.T
        base_pos = np.asarray(f.base_position.map(count)(qT, attT, np.zeros((d, count)))).T

        def where(frame: str) -> np.ndarray:
            fun = f.frame_position(frame).map(count)
            return np.asarray(fun(qT, base_pos.T, attT)).T

        bodies = np.stack([where(b.name) for b in tree.bodies], axis=1)
        frames = {fr.name: where(fr.name) for fr in tree.frames}
        edges = []
        for j in range(tree.n_joints):
            parent, child = tree.parent_body[j], tree.child_body[j]
            if parent != tree.base:  # the base's own offsets are inside the drawn base
                edges.append((bodies[:, parent], bodies[:, child]))
        for fr in tree.frames:
            b = tree.body_index(fr.body)
            if b != tree.base:
                edges.append((bodies[:, b], frames[fr.name]))
        ee_names = list(robot.end_effectors) or [fr.name for fr in tree.frames]
        ee = np.stack(
            [frames[n] if n in frames else bodies[:, tree.body_index(n)] for n in ee_names]
            or [bodies[:, -1]],
            axis=1,
        )
        box = _base_box(robot, attitude, base_pos)
        return cls(bodies, box, edges, ee, np.zeros(d), robot.planar, tree.base, target)

    def limits(self, axes: tuple[int, int]) -> tuple[tuple[float, float], tuple[float, float]]:
        """Square limits (same span on both axes) that hold every frame, with a margin."""
        points = [self.bodies, self.base_box, self.ee]
        if self.target is not None:
            target = self.target
            points += [target.box, target.grapple[:, None], target.axis]
            if target.keep_out is not None:
                reach = target.keep_out * np.eye(target.centre.shape[1])
                points += [target.centre[:, None] + reach, target.centre[:, None] - reach]
        cloud = np.concatenate([p.reshape(-1, p.shape[-1]) for p in points])[:, list(axes)]
        lo, hi = cloud.min(axis=0), cloud.max(axis=0)
        centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.12 + 1e-3
        return (
            (float(centre[0] - half), float(centre[0] + half)),
            (float(centre[1] - half), float(centre[1] + half)),
        )


def _base_box(robot: Any, attitude: np.ndarray, base_pos: np.ndarray) -> np.ndarray:
    """Corners of the base drawn as a rectangle (planar) or box (spatial).

    A robot with a ``base_size`` (a satellite bus) is drawn as that box about its base frame
    origin. Otherwise a square or cube about the base CoM whose half-size reaches the farthest
    joint mounted on the base (the seed robot's joint 1 sits on the base edge, ``b0`` from its
    CoM); a base without joints gets 0.25 m.
    """
    tree = robot.tree
    base = tree.bodies[tree.base]
    d = robot.position_dim
    size = robot.base_size
    if size is not None:
        half, centre = np.asarray(size, dtype=float)[:d] / 2, np.zeros(d)
    else:
        mounts = [
            j.placement.translation - base.com
            for j, p in zip(tree.joints, tree.parent_body, strict=True)
            if p == tree.base
        ]
        reach = max(float(np.max(np.abs(m[:d]))) for m in mounts) if mounts else 0.25
        half, centre = np.full(d, reach if reach > 1e-6 else 0.25), base.com[:d]
    if d == 2:
        corners = half * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
    else:
        corners = half * np.array(
            [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float
        )
    if d == 2:
        c, s = np.cos(attitude[:, 0]), np.sin(attitude[:, 0])
        rotations = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], axis=1)
    else:
        from scipy.spatial.transform import Rotation

        # Same convention as the models room: [e_x, e_y, e_z, n], base to world.
        rotations = Rotation.from_quat(attitude).as_matrix()
    centres = base_pos + np.einsum("kij,j->ki", rotations, centre)
    return centres[:, None, :] + np.einsum("kij,cj->kci", rotations, corners)


class _TargetScene:
    """World positions of a capture's target per frame, in the chaser's CoM frame."""

    def __init__(self, box, centre, grapple, axis, keep_out):
        self.box = box  # (F, C, d): corners of the box (planar: closed rectangle, 5 points)
        self.centre = centre  # (F, d): the target's CoM
        self.grapple = grapple  # (F, d): the grapple point
        self.axis = axis  # (F, 2, d): ends of the grasp axis segment drawn through the grapple
        self.keep_out = keep_out  # radius of the keep-out circle (m), or None

    @classmethod
    def build(cls, task: Any, time: np.ndarray, com: np.ndarray) -> _TargetScene:
        """The target of ``task`` at ``time``, less the chaser's CoM drift ``com`` (F, d)."""
        planar, d = task.robot.planar, task.robot.position_dim
        motion = task.target.trajectory(time)
        half, axes = _target_box(task.target)
        if planar:  # the rectangle in the plane; z is a principal axis of a planar target
            inplane = np.argsort(np.abs(axes[2]))[:2]
            u, v = axes[:, inplane[0]] * half[inplane[0]], axes[:, inplane[1]] * half[inplane[1]]
            signs = [(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)]
            corners = np.array([a * u + b * v for a, b in signs])
        else:
            corners = np.array(
                [
                    axes @ (half * np.array([x, y, z]))
                    for x in (-1, 1)
                    for y in (-1, 1)
                    for z in (-1, 1)
                ]
            )
        world = np.einsum("kij,cj->kci", motion.rotation, corners)[:, :, :d]
        centre = motion.position[:, :d] - com
        grapple = motion.grapple_position[:, :d] - com
        length = 0.6 * float(np.max(half))
        direction = motion.grasp_axis[:, :d]
        axis = np.stack([grapple - length * direction, grapple + 0.5 * length * direction], 1)
        keep_out = None if task.keep_out is None else float(task.keep_out)
        return cls(centre[:, None, :] + world, centre, grapple, axis, keep_out)


def _target_box(target: Any) -> tuple[np.ndarray, np.ndarray]:
    """Half-sizes (3,) and axes (3, 3; columns, body frame) of the box drawn for a target.

    The uniform box of the target's mass and principal inertia (side ``a`` along principal
    axis 1 from ``I_1 = m (b^2 + c^2) / 12``: ``a^2 = 6 (I_2 + I_3 - I_1) / m``), along its
    principal axes (the body axes when the inertia is diagonal), then shrunk about the CoM so
    that the grapple point lies on its surface when that point is inside it (a grapple fixture
    is on the surface). A grapple point outside the box (on a boom) is left where it is: the
    animation draws a line from the CoM to it.
    """
    inertia = np.asarray(target.inertia, dtype=float)
    if np.allclose(inertia, np.diag(np.diag(inertia)), rtol=0, atol=1e-12 * np.abs(inertia).max()):
        moments, axes = np.diag(inertia).copy(), np.eye(3)
    else:
        moments, axes = np.linalg.eigh(inertia)
    total = moments.sum()
    half = 0.5 * np.sqrt(np.maximum(6.0 * (total - 2.0 * moments) / float(target.mass), 0.0))
    half = np.maximum(half, 1e-3 * max(float(half.max()), 1e-3))
    reach = float(np.max(np.abs(axes.T @ np.asarray(target.grapple_point, dtype=float)) / half))
    if 1e-3 < reach < 1.0:
        half = half * reach
    return half, axes


# Edges of the cube whose corners _base_box lists (index bits: x, y, z).
_CUBE_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]


def _render(scene: _Scene, time: np.ndarray, robot: Any, tf: float) -> Callable[[int], Any]:
    """Set up the figure and its static part; return ``frame(k)``, frame ``k`` as RGB image."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image, ImageDraw

    views = [(0, 1)] if scene.planar else [(0, 1), (0, 2)]
    width, height = _PIXELS / 100 * (1 if scene.planar else 1.6), _PIXELS / 100
    fig = Figure(figsize=(width, height), dpi=100)
    canvas = FigureCanvasAgg(fig)
    # Fixed margins (inches) for the fonts below: 7 pt ticks, 8 pt labels and titles; the
    # equal-aspect axes then shrink to squares inside them.
    top = 0.32 + (0.0 if scene.planar else 0.2)
    fig.subplots_adjust(
        left=0.62 / width,
        right=1 - 0.12 / width,
        bottom=0.45 / height,
        top=1 - top / height,
        wspace=0.25,
    )
    axes = fig.subplots(1, len(views), squeeze=False)[0]
    drawers = []
    for ax, view in zip(axes, views, strict=True):
        (x0, x1), (y0, y1) = scene.limits(view)
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal", adjustable="box")
        names = "xyz"
        ax.set_xlabel(f"{names[view[0]]} (m)", fontsize=8)
        ax.set_ylabel(f"{names[view[1]]} (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.25)
        if not scene.planar:
            ax.set_title(f"{names[view[0]]}-{names[view[1]]} projection", fontsize=8)
        drawers.append(_ViewArtists(ax, scene, view))
    fig.suptitle(plain_text(robot.name), fontsize=9, x=0.98, y=0.985, ha="right", va="top")
    # Blitting: draw the static part (axes, ticks, the end-effector path) once, then per frame
    # restore it and draw only the moving artists. Text layout is most of a full redraw.
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    font = _stamp_font()
    size = canvas.get_width_height()

    def frame(k: int) -> Any:
        canvas.restore_region(background)
        for drawer in drawers:
            drawer.update(k)
            for artist in drawer.moving:
                drawer.ax.draw_artist(artist)
        pixels = np.asarray(canvas.buffer_rgba())
        rgba = Image.frombuffer("RGBA", size, pixels, "raw", "RGBA", 0, 1)
        image = rgba.convert("RGB")  # a copy: the canvas's buffer is drawn over next frame
        stamp = f"t = {time[k]:.2f} s / {tf:.2f} s"
        ImageDraw.Draw(image).text((0.02 * size[0], 0.015 * size[1]), stamp, fill=0, font=font)
        return image

    return frame


def _stamp_font() -> Any:
    """matplotlib's monospace font (DejaVu Sans Mono) at 9 pt and 100 dpi, for Pillow."""
    from matplotlib import font_manager
    from PIL import ImageFont

    try:
        path = font_manager.findfont(font_manager.FontProperties(family="monospace"))
        return ImageFont.truetype(path, size=round(9 * 100 / 72))
    except (OSError, ValueError):  # no TrueType support in this Pillow: its own bitmap font
        return ImageFont.load_default()


class _ViewArtists:
    """The artists of one projection, updated in place frame after frame."""

    def __init__(self, ax: Any, scene: _Scene, view: tuple[int, int]) -> None:
        self.ax, self.scene, self.view = ax, scene, list(view)
        v = self.view
        (self.com,) = ax.plot(*scene.com[v], marker="+", color="k", ms=10, mew=1.2, animated=True)
        for e in range(scene.ee.shape[1]):
            path = scene.ee[:, e][:, v]
            ax.plot(path[:, 0], path[:, 1], color=color(1), lw=0.8, alpha=0.35)
        moving = {"animated": True}
        self.base_fill = None
        if scene.planar:
            from matplotlib.patches import Polygon

            self.base_fill = Polygon(np.zeros((4, 2)), closed=True, fc="0.85", ec="none", **moving)
            ax.add_patch(self.base_fill)
        (self.base,) = ax.plot([], [], color="0.25", lw=1.4, **moving)
        (self.trace,) = ax.plot([], [], color=color(1), lw=1.2, **moving)
        # Every link in one line, the segments apart by NaNs: one artist to draw per frame.
        (self.links,) = ax.plot([], [], color=color(0), lw=3.0, solid_capstyle="round", **moving)
        (self.joints,) = ax.plot([], [], "o", color="k", ms=4.5, mfc="white", mew=1.2, **moving)
        (self.ee,) = ax.plot([], [], "o", color=color(3), ms=6, **moving)
        self.target = _TargetArtists(ax, scene) if scene.target is not None else None
        # Legend proxies: the animated artists are not drawn with the static background.
        ax.plot([], [], marker="+", color="k", ms=10, mew=1.2, ls="none", label="system CoM")
        ax.plot([], [], "o", color=color(3), ms=6, label="end effector")
        ax.plot([], [], color=color(1), lw=1.2, label="end-effector path")
        if self.target is not None:
            self.target.legend(ax)
        ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
        # Drawn in this order: the target behind the robot.
        self.moving = [] if self.target is None else list(self.target.moving)
        if self.base_fill is not None:
            self.moving.append(self.base_fill)
        self.moving += [self.base, self.trace, self.links, self.joints, self.ee, self.com]

    def update(self, k: int) -> None:
        s, v = self.scene, self.view
        if self.target is not None:
            self.target.update(k, v)
        box = s.base_box[k][:, v]
        if s.planar:
            self.base.set_data(box[:, 0], box[:, 1])
            if self.base_fill is not None:
                self.base_fill.set_xy(box[:4])
        else:
            xs, ys = [], []
            for a, b in _CUBE_EDGES:
                xs += [box[a, 0], box[b, 0], np.nan]
                ys += [box[a, 1], box[b, 1], np.nan]
            self.base.set_data(xs, ys)
        xs, ys = [], []
        for start, end in s.edges:
            xs += [start[k, v[0]], end[k, v[0]], np.nan]
            ys += [start[k, v[1]], end[k, v[1]], np.nan]
        self.links.set_data(xs, ys)
        non_base = [i for i in range(s.bodies.shape[1]) if i != s.base]
        joints = s.bodies[k][non_base][:, v] if non_base else np.zeros((0, 2))
        self.joints.set_data(joints[:, 0], joints[:, 1])
        ee = s.ee[k][:, v]
        self.ee.set_data(ee[:, 0], ee[:, 1])
        trace = s.ee[: k + 1, 0][:, v]
        self.trace.set_data(trace[:, 0], trace[:, 1])


TARGET_GID = "capture_target"
"""``gid`` of the artist that draws a capture's target body in the animation (the filled
rectangle of a planar robot, the box's edges in each projection of a spatial one); the grapple
point, the grasp axis and the keep-out circle are ``capture_grapple``, ``capture_grasp_axis``
and ``capture_keep_out``."""

_TARGET_FILL, _TARGET_EDGE = "#f2dcb8", "#a0522d"


class _TargetArtists:
    """A capture's target in one projection: body, CoM, grapple point, grasp axis, keep-out."""

    def __init__(self, ax: Any, scene: _Scene) -> None:
        assert scene.target is not None
        self.target, self.planar = scene.target, scene.planar
        moving = {"animated": True}
        self.fill = None
        if scene.planar:
            from matplotlib.patches import Polygon

            self.fill = Polygon(
                np.zeros((4, 2)), closed=True, fc=_TARGET_FILL, ec="none", gid=TARGET_GID, **moving
            )
            ax.add_patch(self.fill)
        outline_gid = "capture_target_outline" if scene.planar else TARGET_GID
        (self.outline,) = ax.plot([], [], color=_TARGET_EDGE, lw=1.2, gid=outline_gid, **moving)
        (self.keep_out,) = ax.plot(
            [], [], color=_TARGET_EDGE, lw=0.8, ls="--", gid="capture_keep_out", **moving
        )
        (self.arm,) = ax.plot([], [], color=_TARGET_EDGE, lw=0.8, ls=":", **moving)
        (self.com,) = ax.plot([], [], "+", color=_TARGET_EDGE, ms=7, mew=1.0, **moving)
        (self.axis,) = ax.plot([], [], color=color(2), lw=1.4, gid="capture_grasp_axis", **moving)
        (self.grapple,) = ax.plot(
            [], [], "o", color=color(2), ms=5, mfc="white", mew=1.4, gid="capture_grapple", **moving
        )
        self.moving = [a for a in (self.fill, self.outline) if a is not None]
        if self.target.keep_out is not None:
            self.moving.append(self.keep_out)
        self.moving += [self.arm, self.com, self.axis, self.grapple]
        angle = np.linspace(0.0, 2.0 * np.pi, 65)
        self.circle = np.column_stack([np.cos(angle), np.sin(angle)])

    def legend(self, ax: Any) -> None:
        """Legend proxies of the target's artists."""
        if self.planar:
            from matplotlib.patches import Rectangle

            proxy = Rectangle((0, 0), 0, 0, fc=_TARGET_FILL, ec=_TARGET_EDGE)
            ax.add_patch(proxy)  # zero size: only its legend entry shows (the limits are set)
            proxy.set_label("target (inertia box)")
        else:
            ax.plot([], [], color=_TARGET_EDGE, lw=1.2, label="target (inertia box)")
        ax.plot(
            [], [], "o-", color=color(2), ms=5, mfc="white", mew=1.4, label="grapple, grasp axis"
        )

    def update(self, k: int, v: list[int]) -> None:
        t = self.target
        box = t.box[k][:, v]
        if self.planar:
            self.outline.set_data(box[:, 0], box[:, 1])
            if self.fill is not None:
                self.fill.set_xy(box[:4])
        else:
            xs, ys = [], []
            for a, b in _CUBE_EDGES:
                xs += [box[a, 0], box[b, 0], np.nan]
                ys += [box[a, 1], box[b, 1], np.nan]
            self.outline.set_data(xs, ys)
        centre, grapple = t.centre[k][v], t.grapple[k][v]
        if t.keep_out is not None:
            ring = centre + t.keep_out * self.circle
            self.keep_out.set_data(ring[:, 0], ring[:, 1])
        self.arm.set_data([centre[0], grapple[0]], [centre[1], grapple[1]])
        self.com.set_data([centre[0]], [centre[1]])
        ends = t.axis[k][:, v]
        self.axis.set_data(ends[:, 0], ends[:, 1])
        self.grapple.set_data([grapple[0]], [grapple[1]])
