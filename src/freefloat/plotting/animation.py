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
    later = _detumble_phase(result, task)
    first = int(frames)
    if later is not None:  # the frames shared in proportion to the phases' lengths
        total = later.tf - phase.t0
        first = min(max(2, round(frames * (phase.tf - phase.t0) / total)), frames - 1)
    motion = base_motion(result, task, points=(first - 1) * _OVERSAMPLE + 1)
    pick = slice(None, None, _OVERSAMPLE)
    time = motion.time[pick]
    q, attitude = motion.q[pick], motion.attitude[pick]
    base_at = com_at = held = None
    target = None
    if isinstance(task, Capture):
        drift = np.outer(time - phase.t0, task.com_velocity)  # the chaser's CoM, world frame
        target = _TargetScene.build(task, time, drift)
    end = phase.tf
    if later is not None and target is not None:
        plan = task.detumble
        # The detumble phase: the stack (chaser and target as one body) under its momentum,
        # drawn in the same inertial frame (the chaser's CoM before capture).
        extra = np.linspace(later.t0, later.tf, frames - first + 1)[1:]
        x = later.state(extra)
        n, k = task.n_joints, robot.attitude_dim
        before, after = (
            np.outer(time - phase.t0, task.com_velocity),
            np.outer(extra - phase.t0, task.com_velocity),
        )
        zero_base = np.asarray(
            robot.functions.base_position.map(time.size)(q.T, attitude.T, np.zeros((2, time.size)))
        ).T
        base_at = np.vstack([zero_base, plan.base_positions_along(extra, x) - after])
        stack_com = plan.stack_com0 + np.outer(extra - phase.t0, plan.stack_com_velocity)
        com_at = np.vstack([np.zeros_like(before), stack_com - after])
        held = np.concatenate([np.zeros(time.size, bool), np.ones(extra.size, bool)])
        target = target.then(_TargetScene.held(plan, extra, x, after))
        time = np.concatenate([time, extra])
        q = np.vstack([q, x[:, :n]])
        attitude = np.vstack([attitude, x[:, 2 * n : 2 * n + k]])
        end = later.tf
    shapes = None
    bodies = tuple(getattr(task, "collision_bodies", ()) or ())
    if bodies:
        views = [(0, 1)] if robot.planar else [(0, 1), (0, 2)]
        states = np.column_stack([motion.q[pick], motion.qd[pick], motion.attitude[pick]])
        shapes = _collision_outlines(
            robot,
            bodies,
            time,
            q,
            attitude,
            base_at,
            states,
            np.asarray(getattr(task, "com_velocity", np.zeros(robot.position_dim)), dtype=float),
            float(phase.t0),
            views,
        )
    scene = _Scene.build(
        robot,
        q,
        attitude,
        target=target,
        base_position=base_at,
        com=com_at,
        held=held,
        shapes=shapes,
    )
    span = end - phase.t0
    seconds = float(np.clip(span, 3.0, 12.0)) if duration is None else float(duration)
    if not np.isfinite(seconds) or seconds <= 0:
        raise ProblemDefinitionError(
            describe("duration", "a positive number of seconds", duration, "e.g. 5.")
        )
    # GIF delays are in units of 10 ms; browsers treat delays under 20 ms as 100 ms.
    delay = max(20, round(1000 * seconds / frames / 10) * 10)
    frame = _render(scene, time, robot, end)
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

    def __init__(
        self, bodies, base_box, edges, ee, com, planar, base, target=None, held=None, shapes=None
    ):
        self.bodies = bodies  # (F, B, d): body frame origins (joint positions)
        self.base = base  # index of the base body in ``bodies``
        self.base_box = base_box  # (F, C, d): corners of the base square / cube
        self.edges = edges  # list of (start, end) point arrays (F, d)
        self.ee = ee  # (F, E, d): end-effector positions
        self.com = com  # (F, d): system centre of mass (the origin; the stack's once held)
        self.planar = planar
        self.target: _TargetScene | None = target  # a capture's target, or None
        # (F,) bool: the frames of a detumble phase, the target held by the end effector
        self.held = np.zeros(bodies.shape[0], bool) if held is None else held
        # collision bodies drawn as outlines: (name, {view: (F, P, 2) outline per frame})
        self.shapes: list[tuple[str, dict[tuple[int, int], np.ndarray]]] = (
            [] if shapes is None else shapes
        )

    @classmethod
    def build(
        cls,
        robot: Any,
        q: np.ndarray,
        attitude: np.ndarray,
        *,
        target: _TargetScene | None = None,
        base_position: np.ndarray | None = None,
        com: np.ndarray | None = None,
        held: np.ndarray | None = None,
        shapes: list[tuple[str, dict[tuple[int, int], np.ndarray]]] | None = None,
    ) -> _Scene:
        tree, f = robot.tree, robot.functions
        count, d = q.shape[0], robot.position_dim
        qT, attT = q.T, attitude.T
        if base_position is None:
            base_pos = np.asarray(f.base_position.map(count)(qT, attT, np.zeros((d, count)))).T
        else:
            base_pos = np.asarray(base_position, dtype=float)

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
        centre = np.zeros((count, d)) if com is None else np.asarray(com, dtype=float)
        return cls(bodies, box, edges, ee, centre, robot.planar, tree.base, target, held, shapes)

    def limits(self, axes: tuple[int, int]) -> tuple[tuple[float, float], tuple[float, float]]:
        """Square limits (same span on both axes) that hold every frame, with a margin."""
        points = [self.bodies, self.base_box, self.ee, self.com[:, None]]
        if self.target is not None:
            target = self.target
            points += [target.box, target.grapple[:, None], target.axis]
            if target.keep_out is not None:
                reach = target.keep_out * np.eye(target.centre.shape[1])
                points += [target.centre[:, None] + reach, target.centre[:, None] - reach]
        cloud = np.concatenate([p.reshape(-1, p.shape[-1]) for p in points])[:, list(axes)]
        outlines = [views[axes].reshape(-1, 2) for _, views in self.shapes if axes in views]
        if outlines:
            drawn = np.concatenate(outlines)
            cloud = np.concatenate([cloud, drawn[np.all(np.isfinite(drawn), axis=1)]])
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

    @staticmethod
    def _corners(task: Any) -> np.ndarray:
        """The target box's corners in its body frame (planar: 5 points of the rectangle)."""
        half, axes = _target_box(task.target)
        inplane = np.argsort(np.abs(axes[2]))[:2]
        u, v = axes[:, inplane[0]] * half[inplane[0]], axes[:, inplane[1]] * half[inplane[1]]
        signs = [(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)]
        return np.array([a * u + b * v for a, b in signs])

    @classmethod
    def held(cls, plan: Any, time: np.ndarray, states: np.ndarray, com: np.ndarray) -> _TargetScene:
        """The target held by the end effector along detumble ``states`` (planar), less the
        drift ``com`` (F, 2) of the drawing frame."""
        task = plan.capture
        centre, angle, grapple = plan.target_pose_along(time, states)
        c, s = np.cos(angle), np.sin(angle)
        rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], axis=1)
        corners = cls._corners(task)[:, :2]
        centre, grapple = centre - com, grapple - com
        world = np.einsum("kij,cj->kci", rotation, corners)
        half, _ = _target_box(task.target)
        length = 0.6 * float(np.max(half))
        direction = np.einsum("kij,j->ki", rotation, np.asarray(task.target.grasp_axis)[:2])
        axis = np.stack([grapple - length * direction, grapple + 0.5 * length * direction], 1)
        keep_out = None if task.keep_out is None else float(task.keep_out)
        return cls(centre[:, None, :] + world, centre, grapple, axis, keep_out)

    def then(self, other: _TargetScene) -> _TargetScene:
        """These frames followed by ``other``'s."""
        return _TargetScene(
            np.concatenate([self.box, other.box]),
            np.concatenate([self.centre, other.centre]),
            np.concatenate([self.grapple, other.grapple]),
            np.concatenate([self.axis, other.axis]),
            self.keep_out,
        )


COLLISION_GID = "collision_body"
"""``gid`` prefix of the outlines of a task's collision bodies in the animation:
``collision_body_<name>`` (the shapes its collision path constraints keep apart)."""

_CIRCLE = np.linspace(0.0, 2.0 * np.pi, 49)
_HALF = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 17)


def _collision_outlines(
    robot: Any,
    bodies: tuple,
    time: np.ndarray,
    q: np.ndarray,
    attitude: np.ndarray,
    base_position: np.ndarray | None,
    states: np.ndarray,
    com_velocity: np.ndarray,
    t0: float,
    views: list[tuple[int, int]],
) -> list[tuple[str, dict[tuple[int, int], np.ndarray]]]:
    """Each collision body's outline per frame and view, in the drawing frame (the chaser's CoM).

    Bodies on robot frames follow the drawn robot (its base at ``base_position``, default the
    chaser's CoM at the origin); world bodies are placed by their ``motion(t, x)`` at the first
    ``len(states)`` frames (the capture phase, whose path constraints they belong to) and left
    out after (the detumble: the target is then held), less the CoM drift ``(t - t0) p / M``.
    """
    import casadi as ca

    from freefloat.models.collision import posed

    count, d = q.shape[0], robot.position_dim
    f = robot.functions
    if base_position is None:
        base_position = np.asarray(
            f.base_position.map(count)(q.T, attitude.T, np.zeros((d, count)))
        ).T
    n = robot.n_joints
    qs, bs = ca.SX.sym("q", n), ca.SX.sym("base", d)
    atts = ca.SX.sym("attitude", robot.attitude_dim)
    before = states.shape[0]
    ts, xs = ca.SX.sym("t"), ca.SX.sym("x", states.shape[1])
    out = []
    for body in bodies:
        rotations = np.full((count, 3, 3), np.nan)
        positions = np.full((count, 3), np.nan)
        if body.frame is not None:
            unit = atts if robot.planar else atts / ca.norm_2(atts)
            rot, pos = robot.expressions.frame_pose(qs, body.frame, bs, unit)
            pose = ca.Function("pose", [qs, bs, atts], [ca.vec(rot), ca.vec(pos)]).map(count)
            r, pp = pose(q.T, base_position.T, attitude.T)
            rotations[:] = np.asarray(r).T.reshape(count, 3, 3).transpose(0, 2, 1)
            positions[:] = np.asarray(pp).T
        else:
            if body.motion is not None:
                value = body.motion(ts, xs)
                rot, pos = value if isinstance(value, tuple) else (ca.DM.eye(3), value)
            else:
                rot, pos = ca.DM.eye(3), ca.DM.zeros(3, 1)
            pose = ca.Function(
                "pose", [ts, xs], [ca.vec(ca.SX(rot)), ca.reshape(ca.SX(pos), 3, 1)]
            ).map(before)
            r, pp = pose(time[:before][None, :], states.T)
            rotations[:before] = np.asarray(r).T.reshape(before, 3, 3).transpose(0, 2, 1)
            drift = np.zeros((before, 3))
            drift[:, :d] = np.outer(time[:before] - t0, com_velocity[:d])
            positions[:before] = np.asarray(pp).T - drift
        views_out: dict[tuple[int, int], list[np.ndarray]] = {view: [] for view in views}
        for k in range(count):
            core = None
            if np.all(np.isfinite(positions[k])):
                core = posed(body.shape, rotations[k], positions[k])
            for view in views:
                views_out[view].append(_outline(core, view))
        out.append((body.name, {view: np.stack(rows) for view, rows in views_out.items()}))
    return out


def _outline(core: Any, view: tuple[int, int]) -> np.ndarray:
    """The outline (P, 2) of a posed collision shape projected on ``view``; NaN when absent.

    A sphere: its circle; a capsule: the stadium about its projected segment; a box: the
    convex hull of its projected corners (at most 8 of the points, padded by repetition).
    """
    size = max(_CIRCLE.size, 2 * _HALF.size + 1)
    shape = np.full((size, 2), np.nan)
    if core is None:
        return shape
    v = list(view)
    if core.kind == "point":
        ring = core.points[0][v] + core.radius * np.column_stack([np.cos(_CIRCLE), np.sin(_CIRCLE)])
        shape[: ring.shape[0]] = ring
    elif core.kind == "segment":
        a, b = core.points[0][v], core.points[1][v]
        span = b - a
        length = float(np.linalg.norm(span))
        if length < 1e-12:
            ring = a + core.radius * np.column_stack([np.cos(_CIRCLE), np.sin(_CIRCLE)])
            shape[: ring.shape[0]] = ring
        else:
            heading = np.arctan2(span[1], span[0])
            ends = [
                b
                + core.radius * np.column_stack([np.cos(heading + _HALF), np.sin(heading + _HALF)])
            ]
            ends.append(
                a
                + core.radius
                * np.column_stack(
                    [np.cos(heading + np.pi + _HALF), np.sin(heading + np.pi + _HALF)]
                )
            )
            ring = np.vstack([ends[0], ends[1], ends[0][:1]])
            shape[: ring.shape[0]] = ring
    else:
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        corners = (core.points[0] + (core.rotation @ (signs * core.half).T).T)[:, v]
        hull = _hull(corners)
        ring = np.vstack([hull, hull[:1]])
        shape[: ring.shape[0]] = ring
        shape[ring.shape[0] :] = ring[-1]
    return shape


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    unique = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})
    if len(unique) < 3:
        return np.array(unique, dtype=float)

    def turn(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in unique:
        while len(lower) >= 2 and turn(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(unique):
        while len(upper) >= 2 and turn(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=float)


def _detumble_phase(result: Any, task: Any) -> Any:
    """The detumble phase of a capture-then-detumble result (``task.detumble``), or None."""
    if getattr(task, "detumble", None) is None or not task.robot.planar:
        return None
    solution = getattr(result, "solution", result)
    phases = getattr(solution, "phases", None)
    if phases is None or len(phases) < 2:
        return None
    return solution.phase(1)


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
        if scene.held.any():
            stamp += "  detumble" if scene.held[k] else "  capture"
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
        (self.com,) = ax.plot(
            *scene.com[0][v], marker="+", color="k", ms=10, mew=1.2, animated=True
        )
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
        self.shapes = []
        for name, outlines in scene.shapes:
            if view in outlines:
                (line,) = ax.plot(
                    [],
                    [],
                    color="#6a3d9a",
                    lw=0.9,
                    alpha=0.8,
                    gid=f"{COLLISION_GID}_{name}",
                    **{"animated": True},
                )
                self.shapes.append((line, outlines[view]))
        # Legend proxies: the animated artists are not drawn with the static background.
        ax.plot([], [], marker="+", color="k", ms=10, mew=1.2, ls="none", label="system CoM")
        ax.plot([], [], "o", color=color(3), ms=6, label="end effector")
        ax.plot([], [], color=color(1), lw=1.2, label="end-effector path")
        if self.target is not None:
            self.target.legend(ax)
        if self.shapes:
            ax.plot([], [], color="#6a3d9a", lw=0.9, label="collision bodies")
        ax.legend(loc="lower right", fontsize=7, framealpha=0.8)
        # Drawn in this order: the target behind the robot.
        self.moving = [] if self.target is None else list(self.target.moving)
        if self.base_fill is not None:
            self.moving.append(self.base_fill)
        self.moving += [self.base, self.trace, self.links, self.joints, self.ee]
        # The collision bodies as thin outlines over the robot (a bus box inside the drawn base)
        self.moving += [line for line, _ in self.shapes]
        self.moving.append(self.com)

    def update(self, k: int) -> None:
        s, v = self.scene, self.view
        self.com.set_data([s.com[k][v[0]]], [s.com[k][v[1]]])
        for line, outline in self.shapes:
            line.set_data(outline[k][:, 0], outline[k][:, 1])
        if self.target is not None:
            self.target.update(k, v, held=bool(s.held[k]))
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

    def update(self, k: int, v: list[int], *, held: bool = False) -> None:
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
        if t.keep_out is not None and not held:  # no keep-out once the target is held
            ring = centre + t.keep_out * self.circle
            self.keep_out.set_data(ring[:, 0], ring[:, 1])
        elif t.keep_out is not None:
            self.keep_out.set_data([], [])
        self.arm.set_data([centre[0], grapple[0]], [centre[1], grapple[1]])
        self.com.set_data([centre[0]], [centre[1]])
        ends = t.axis[k][:, v]
        self.axis.set_data(ends[:, 0], ends[:, 1])
        self.grapple.set_data([grapple[0]], [grapple[1]])
