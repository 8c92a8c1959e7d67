"""Collision avoidance for free-floating manipulator tasks: smooth path constraints, exact checks.

:func:`collision_constraints` turns a set of :class:`~freefloat.models.collision.CollisionBody`
(links and the bus attached to robot frames, world obstacles, a moving target) into
:class:`~freefloat.ocp.PathConstraint` objects for the state layout of
:class:`~freefloat.planning.PointToPoint`: ``x = [q (n), qd (n), base attitude]``, the attitude
(planar: one angle, spatial: a quaternion) present when the task tracks it; states after the
attitude (a spatial :class:`~freefloat.planning.Capture` carries the target's ``[quat_T, w_T]``
there) are passed on to the moving bodies' ``motion(t, x)`` and not read otherwise. The base
position is
not a state: under the task's momentum the system CoM is the origin at ``t0`` (moving at
``com_velocity``), and ``robot.expressions.base_position(q, attitude, com)`` places the base.
Without the attitude in the state, only robot-robot pairs can be checked (in the base frame).

Each pair gives one vector constraint ``rows >= 0`` whose rows are
:func:`~freefloat.models.collision.clearance_rows`: smooth (C2), conservative (a row >= 0
implies the exact distance >= margin, up to the stated bounds in ``docs/collision.md``) and in
metres near the boundary.

:func:`min_distance_along` gives the exact (not smoothed) minimum distance along a trajectory,
which pair and when: the check on a simulated motion (``freefloat.verify.simulate``).
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.models import FreeFloatingRobot
from freefloat.models.collision import (
    DEFAULT_MU,
    DEFAULT_MU_BOX,
    DEFAULT_SPACING,
    CollisionBody,
    Posed,
    clearance_rows,
    exact_distance,
    posed,
)
from freefloat.ocp import PathConstraint

Pair = tuple[str, str]


class CollisionWarning(UserWarning):
    """A default pair was left out (it overlaps, or is closer than the margin, at ``q0``)."""


@dataclass(frozen=True)
class MinimumDistance:
    """The exact minimum distance along a trajectory.

    Attributes
    ----------
    distance : float
        Smallest exact surface distance over every pair and time, m (negative: overlap).
    pair : (str, str)
        The pair where it occurs.
    time : float
        When.
    index : int
        Its row in ``times``.
    per_pair : dict of (str, str) to float
        The smallest distance of each pair.
    """

    distance: float
    pair: Pair
    time: float
    index: int
    per_pair: dict[Pair, float]


class _Scene:
    """The bodies of one robot, posed from ``(t, x)`` on CasADi types or numbers."""

    def __init__(
        self,
        robot: FreeFloatingRobot,
        bodies: Sequence[CollisionBody],
        com_velocity: object | None,
        t0: float,
    ) -> None:
        if not isinstance(robot, FreeFloatingRobot):
            raise ProblemDefinitionError(
                describe("robot", "a FreeFloatingRobot", type(robot).__name__)
            )
        bodies = tuple(bodies)
        names = [b.name for b in bodies if isinstance(b, CollisionBody)]
        if len(names) != len(bodies):
            bad = next(b for b in bodies if not isinstance(b, CollisionBody))
            raise ProblemDefinitionError(
                describe(
                    "bodies",
                    "CollisionBody objects",
                    type(bad).__name__,
                    "wrap each shape: CollisionBody('link2', Capsule(...), frame='link2').",
                )
            )
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ProblemDefinitionError(
                describe("bodies", "distinct names", duplicates, "rename the repeated bodies.")
            )
        self.robot = robot
        self.bodies = {b.name: b for b in bodies}
        self.body_index: dict[str, int | None] = {}
        for body in bodies:
            if body.frame is None:
                self.body_index[body.name] = None
                continue
            if body.frame not in robot.frame_names:
                raise ProblemDefinitionError(
                    describe(
                        f"collision body '{body.name}': frame",
                        f"a frame of robot '{robot.name}'",
                        body.frame,
                        f"pick one of {list(robot.frame_names)}, or None for the world.",
                    )
                )
            self.body_index[body.name] = robot.tree.locate(body.frame)[0]
        drift = np.zeros(robot.position_dim) if com_velocity is None else com_velocity
        self.com_velocity = np.asarray(drift, dtype=float).reshape(-1)
        if self.com_velocity.shape != (robot.position_dim,):
            raise ProblemDefinitionError(
                describe(
                    "com_velocity",
                    f"{robot.position_dim} numbers (world, m/s)",
                    self.com_velocity.tolist(),
                    "pass task.com_velocity.",
                )
            )
        self.t0 = float(t0)
        # The phase calls every pair's constraint on the same (t, x) symbols: pose the bodies
        # once (one forward kinematics and one base position) and share the expressions.
        self._last: tuple[Any, Any, dict[str, Posed]] | None = None

    @property
    def world_bodies(self) -> list[str]:
        return [n for n, i in self.body_index.items() if i is None]

    def tracks_attitude(self, nx: int) -> bool:
        n, robot = self.robot.n_joints, self.robot
        # More entries than [q, qd, attitude]: states after the attitude (a spatial capture's
        # target states), which only a moving body's motion(t, x) reads.
        if nx >= 2 * n + robot.attitude_dim:
            return True
        if nx == 2 * n:
            return False
        raise ProblemDefinitionError(
            describe(
                "state",
                f"{2 * n} entries [q, qd], or at least {2 * n + robot.attitude_dim} "
                "[q, qd, base attitude, ...]",
                f"{nx} entries",
                "use the state of a PointToPoint or Capture task of this robot.",
            )
        )

    def poses(self, t: Any, x: Any) -> dict[str, Posed]:
        """World (or base-frame, without an attitude state) cores of every body at ``(t, x)``."""
        if self._last is not None and self._last[0] is t and self._last[1] is x:
            return self._last[2]
        found = self._poses(t, x)
        self._last = (t, x, found)
        return found

    def _poses(self, t: Any, x: Any) -> dict[str, Posed]:
        robot, n = self.robot, self.robot.n_joints
        expressions = robot.expressions
        q = x[0:n]
        if self.tracks_attitude(x.shape[0]):
            attitude = x[2 * n : 2 * n + robot.attitude_dim]
            if not robot.planar:
                attitude = attitude / ca.norm_2(attitude)
            com = ca.DM(self.com_velocity) * (t - self.t0)
            base = expressions.base_position(q, attitude, com)
        else:
            if self.world_bodies:
                raise ProblemDefinitionError(
                    describe(
                        "collision bodies",
                        "only robot bodies when the state has no base attitude",
                        f"world bodies {self.world_bodies}",
                        "give the task a base attitude in its state (an end_effector target, "
                        "base_attitude_final or max_base_rotation), or drop the world bodies.",
                    )
                )
            attitude = ca.DM([0.0] if robot.planar else [0.0, 0.0, 0.0, 1.0])
            base = ca.DM.zeros(robot.position_dim, 1)
        found: dict[str, Posed] = {}
        frames: dict[str, tuple[Any, Any]] = {}
        for name, body in self.bodies.items():
            if body.frame is not None:
                if body.frame not in frames:
                    frames[body.frame] = expressions.frame_pose(q, body.frame, base, attitude)
                rotation, position = frames[body.frame]
            elif body.motion is not None:
                rotation, position = _motion_pose(body, t, x)
            else:
                rotation, position = ca.DM.eye(3), ca.DM.zeros(3, 1)
            found[name] = posed(body.shape, rotation, position)
        return found

    def adjacent(self, first: str, second: str) -> bool:
        i, j = self.body_index[first], self.body_index[second]
        if i is None or j is None:
            return False
        if i == j:
            return True
        names = self.robot.body_names
        return any(
            {joint.parent, joint.child} == {names[i], names[j]} for joint in self.robot.tree.joints
        )

    def default_pairs(self) -> list[Pair]:
        base = self.robot.tree.base
        names = list(self.bodies)
        pairs: list[Pair] = []
        for k, first in enumerate(names):
            for second in names[k + 1 :]:
                i, j = self.body_index[first], self.body_index[second]
                if i is None and j is None:
                    continue  # two world bodies
                if i is None or j is None:
                    pairs.append((first, second))
                elif i == base or j == base:
                    if i != j:
                        pairs.append((first, second))  # link against the bus
                elif not self.adjacent(first, second):
                    pairs.append((first, second))
        return pairs

    def numeric(self, nx: int) -> ca.Function:
        """``(t, x) -> [R_1 (3x3), p_1 (3), ...]`` of the bodies' frames, as one Function."""
        t, x = ca.SX.sym("t"), ca.SX.sym("x", nx)
        found = self.poses(t, x)
        outputs = []
        for name in self.bodies:
            p = found[name]
            outputs += [ca.vertcat(*[ca.vec(v) for v in p.points])]
            outputs += [ca.vec(p.rotation) if p.rotation is not None else ca.SX(9, 1)]
        return ca.Function("collision_poses", [t, x], [ca.densify(ca.vertcat(*outputs))])


def _motion_pose(body: CollisionBody, t: Any, x: Any) -> tuple[Any, Any]:
    assert body.motion is not None
    value = body.motion(t, x)
    if isinstance(value, tuple) and len(value) == 2:
        rotation, position = value
        rotation = ca.DM(np.asarray(rotation, dtype=float)) if _plain(rotation) else rotation
    else:
        rotation, position = ca.DM.eye(3), value
    if _plain(position):
        position = ca.DM(np.asarray(position, dtype=float).reshape(3, 1))
    return rotation, ca.reshape(position, 3, 1)


def _plain(value: Any) -> bool:
    return isinstance(value, np.ndarray | list | tuple | float | int)


def _numeric_posed(scene: _Scene, values: np.ndarray) -> dict[str, Posed]:
    found: dict[str, Posed] = {}
    offset = 0
    for name, body in scene.bodies.items():
        count = {"Sphere": 1, "Capsule": 2, "Box": 1}[type(body.shape).__name__]
        points = tuple(values[offset + 3 * k : offset + 3 * k + 3] for k in range(count))
        offset += 3 * count
        rotation = values[offset : offset + 9].reshape(3, 3, order="F")
        offset += 9
        kind = {"Sphere": "point", "Capsule": "segment", "Box": "box"}[type(body.shape).__name__]
        shape = body.shape
        found[name] = Posed(
            kind,
            points,
            body.radius,
            length=getattr(shape, "length", 0.0),
            rotation=rotation if kind == "box" else None,
            half=shape.half_extents if kind == "box" else None,  # type: ignore[union-attr]
        )
    return found


def _check_pairs(scene: _Scene, pairs: Sequence[Sequence[str]]) -> list[Pair]:
    checked: list[Pair] = []
    for pair in pairs:
        if isinstance(pair, str) or len(pair) != 2:
            raise ProblemDefinitionError(
                describe("pairs", "pairs of body names", pair, 'e.g. pairs=[("link2", "bus")].')
            )
        for name in pair:
            if name not in scene.bodies:
                raise ProblemDefinitionError(
                    describe(
                        "pairs",
                        f"names of the collision bodies {list(scene.bodies)}",
                        name,
                        "name a body of `bodies`.",
                    )
                )
        if pair[0] == pair[1]:
            raise ProblemDefinitionError(describe("pairs", "two different bodies", tuple(pair)))
        checked.append((pair[0], pair[1]))
    return checked


def _initial_state(
    scene: _Scene, q0: object, attitude0: object | None, extra: object | None = None
) -> np.ndarray:
    robot = scene.robot
    n = robot.n_joints
    q = np.asarray(q0, dtype=float).reshape(-1)
    if q.shape != (n,):
        raise ProblemDefinitionError(
            describe("q0", f"{n} joint positions", q.tolist(), "pass the task's q0.")
        )
    if attitude0 is None and not scene.world_bodies:
        return np.concatenate([q, np.zeros(n)])
    if attitude0 is None:
        attitude0 = [0.0] if robot.planar else [0.0, 0.0, 0.0, 1.0]
    att = np.asarray(attitude0, dtype=float).reshape(-1)
    after = np.zeros(0) if extra is None else np.asarray(extra, dtype=float).reshape(-1)
    return np.concatenate([q, np.zeros(n), att, after])


def collision_constraints(
    robot: FreeFloatingRobot,
    bodies: Sequence[CollisionBody],
    margin: float,
    *,
    q0: object,
    qf: object | None = None,
    attitude0: object | None = None,
    tracks_attitude: bool | None = None,
    pairs: Sequence[Sequence[str]] | None = None,
    com_velocity: object | None = None,
    t0: float = 0.0,
    mu: float = DEFAULT_MU,
    mu_box: float = DEFAULT_MU_BOX,
    spacing: float = DEFAULT_SPACING,
    name: str = "collision",
    extra_states0: object | None = None,
) -> list[PathConstraint]:
    """Path constraints keeping every checked pair at least ``margin`` apart.

    Parameters
    ----------
    robot : FreeFloatingRobot
    bodies : sequence of CollisionBody
        Robot links and bus (``frame=`` a robot frame), world obstacles and targets.
    margin : float
        Smallest surface distance allowed, m (>= 0; > 0 needed for two points or a point and a
        box without radius).
    q0 : array_like, shape (n,)
        Initial joint positions: default pairs that are closer than ``margin`` there (a link
        touching the bus it is mounted on) are left out with a :class:`CollisionWarning`; given
        pairs that are, raise.
    qf : array_like, shape (n,), optional
        Final joint positions (a joint target): a robot-robot pair closer than ``margin`` there
        makes the task infeasible and raises, naming the pair (world pairs are not checked at
        ``qf``: the final base pose is not known before the solve).
    attitude0 : array_like, optional
        Initial base attitude (default identity / 0), for the check at ``q0``.
    tracks_attitude : bool, optional
        Whether the state holds the base attitude (``task.tracks_attitude``); only used for the
        check at ``q0`` (default: when there are world bodies).
    pairs : sequence of (str, str), optional
        The pairs to check. Default: every body on a link against every body on the base (the
        bus), links against non-adjacent links (not on the same body, nor on the two bodies of
        one joint), every robot body against every world body.
    com_velocity : array_like, optional
        World velocity of the system CoM (``task.com_velocity``; default zero).
    t0 : float
        Initial time, where the system CoM is at the origin.
    mu, mu_box, spacing : float
        Smoothing widths (segment clamp, dimensionless; box, m) and the sample spacing along
        capsules against capsules and boxes (m): see :mod:`freefloat.models.collision` for the
        conservative error each gives.
    name : str
        Prefix of the constraint names: ``{name}_{first}_{second}``.
    extra_states0 : array_like, optional
        The task's states after the attitude at ``t0`` (a spatial capture: the target's
        ``[quat_T, w_T]``), for the check at ``q0`` of bodies whose motion reads them.

    Returns
    -------
    list of PathConstraint
        One per pair, rows ``>= 0`` (bounds ``(0, inf)``).
    """
    scene = _Scene(robot, bodies, com_velocity, t0)
    if not (isinstance(margin, int | float) and math.isfinite(margin) and margin >= 0):
        raise ProblemDefinitionError(
            describe("margin", "a finite distance >= 0 in m", margin, "e.g. margin=0.05.")
        )
    given = pairs is not None
    chosen = _check_pairs(scene, pairs) if pairs is not None else scene.default_pairs()
    x0 = _initial_state(
        scene, q0, attitude0 if tracks_attitude is not False else None, extra_states0
    )
    if tracks_attitude and x0.size == 2 * robot.n_joints:
        att = [0.0] if robot.planar else [0.0, 0.0, 0.0, 1.0]
        after = [] if extra_states0 is None else np.asarray(extra_states0, dtype=float).ravel()
        x0 = np.concatenate([x0, att, after])
    start = _numeric_posed(scene, np.asarray(scene.numeric(x0.size)(t0, x0)).ravel())
    kept: list[Pair] = []
    close: list[str] = []
    for first, second in chosen:
        distance = exact_distance(start[first], start[second])
        if distance < margin:
            if given:
                raise ProblemDefinitionError(
                    describe(
                        f"pairs: ({first!r}, {second!r})",
                        f"a distance >= margin {margin:g} m at q0",
                        f"{distance:.6g} m",
                        "leave the pair out, shrink the shapes, or start elsewhere.",
                    )
                )
            close.append(f"{first}-{second} ({distance:.3g} m)")
        else:
            kept.append((first, second))
    if close:
        warnings.warn(
            f"collision pairs left out, closer than the margin {margin:g} m at q0: "
            + ", ".join(close),
            CollisionWarning,
            stacklevel=2,
        )
    if qf is not None:
        _check_final(scene, kept, qf, margin)
    options = {"mu": mu, "mu_box": mu_box, "spacing": spacing}
    constraints = []
    for first, second in kept:

        def rows(t, x, u, p, first=first, second=second):
            found = scene.poses(t, x)
            return clearance_rows(found[first], found[second], margin, **options)

        constraints.append(
            PathConstraint(
                f"{name}_{_identifier(first)}_{_identifier(second)}", rows, (0, math.inf)
            )
        )
    return constraints


def _check_final(scene: _Scene, pairs: list[Pair], qf: object, margin: float) -> None:
    robot_pairs = [p for p in pairs if None not in (scene.body_index[p[0]], scene.body_index[p[1]])]
    if not robot_pairs:
        return
    names = {name for pair in robot_pairs for name in pair}
    local = _Scene(scene.robot, [scene.bodies[n] for n in names], None, scene.t0)
    xf = _initial_state(local, qf, None)
    final = _numeric_posed(local, np.asarray(local.numeric(xf.size)(scene.t0, xf)).ravel())
    for first, second in robot_pairs:
        distance = exact_distance(final[first], final[second])
        if distance < margin:
            raise ProblemDefinitionError(
                describe(
                    f"pairs: ({first!r}, {second!r}) at qf",
                    f"a distance >= margin {margin:g} m at the target configuration",
                    f"{distance:.6g} m",
                    "the task is infeasible: move qf, shrink the shapes or the margin, or leave "
                    "the pair out (pairs=...).",
                )
            )


def min_distance_along(
    robot: FreeFloatingRobot,
    bodies: Sequence[CollisionBody],
    times: object,
    states: object,
    *,
    pairs: Sequence[Sequence[str]] | None = None,
    com_velocity: object | None = None,
    t0: float | None = None,
) -> MinimumDistance:
    """Exact minimum surface distance of ``pairs`` along a trajectory (no smoothing).

    Parameters
    ----------
    robot, bodies : as for :func:`collision_constraints`
    times : array_like, shape (m,)
    states : array_like, shape (m, nx)
        ``[q, qd, (attitude)]`` rows, e.g. ``simulate(solution).time, .states``.
    pairs : sequence of (str, str), optional
        Default: the default pairs of :func:`collision_constraints` (none left out).
    com_velocity : array_like, optional
        As there.
    t0 : float, optional
        Time at which the system CoM is at the origin; default ``times[0]``.
    """
    time = np.asarray(times, dtype=float).reshape(-1)
    x = np.asarray(states, dtype=float)
    if x.ndim != 2 or x.shape[0] != time.size:
        raise ProblemDefinitionError(
            describe("states", f"an array ({time.size}, nx), one row per time", f"shape {x.shape}")
        )
    scene = _Scene(robot, bodies, com_velocity, time[0] if t0 is None else t0)
    chosen = _check_pairs(scene, pairs) if pairs is not None else scene.default_pairs()
    poses = scene.numeric(x.shape[1])
    values = np.asarray(poses.map(time.size)(time[None, :], x.T))
    per_pair = dict.fromkeys(chosen, math.inf)
    best = (math.inf, chosen[0] if chosen else ("", ""), math.nan, -1)
    for k in range(time.size):
        found = _numeric_posed(scene, values[:, k])
        for pair in chosen:
            d = exact_distance(found[pair[0]], found[pair[1]])
            per_pair[pair] = min(per_pair[pair], d)
            if d < best[0]:
                best = (d, pair, float(time[k]), k)
    return MinimumDistance(best[0], best[1], best[2], best[3], per_pair)


def _identifier(name: str) -> str:
    text = re.sub(r"\W", "_", name)
    return text if text and not text[0].isdigit() else f"b_{text}"


__all__ = [
    "CollisionWarning",
    "MinimumDistance",
    "collision_constraints",
    "min_distance_along",
]
