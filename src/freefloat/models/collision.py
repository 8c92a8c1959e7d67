"""Collision geometry: spheres, capsules and boxes, and smooth conservative distances between them.

A :class:`CollisionBody` is a shape (:class:`Sphere`, :class:`Capsule`, :class:`Box`) given in a
frame: a body or frame of the robot (``frame="link2"``), or the world (``frame=None``), optionally
moved by a function of time and state (a target). Its world geometry, once posed by a rotation
``R`` and an origin ``p`` (:func:`posed`), enters the distance functions below, which take CasADi
``SX``/``MX``/``DM`` column vectors (or numpy arrays) alike.

Every distance is returned **squared** and **conservative**: a smooth (C2) lower bound
``d_c^2 <= d^2`` of the exact squared distance ``d^2`` between the *cores* (centre, segment, box;
the radii are subtracted by :func:`clearance_rows`), with a stated bound on ``d^2 - d_c^2``:

* sphere-sphere: exact, ``|c1 - c2|^2``;
* point-segment (capsule-sphere): the closest-point parameter ``t = (p - a).(b - a) / L^2`` is
  clamped by the smooth clamp :func:`smooth_clamp` (``|t_s - clamp(t)| <= mu / 2``, ``t_s`` in
  ``(0, 1)``), then ``3 L^2 mu^2 / 4`` is subtracted: ``0 <= d^2 - d_c^2 <= 3 L^2 mu^2 / 4``
  (``L`` the segment length, ``mu`` dimensionless);
* segment-segment (capsule-capsule): ``k`` samples ``p_i`` along the first segment, spacing
  ``h = L1 / (k - 1)``, each against the second segment as above, less ``h^2 / 4``: one row per
  sample, ``0 <= d^2 - min_i d_c,i^2 <= 3 L2^2 mu^2 / 4 + h^2 / 4``;
* point-box (sphere-box): ``sum_i phi(x_i - e_i) + phi(-x_i - e_i)`` in box coordinates, ``phi``
  a C2 under-approximation of ``max(x, 0)^2`` (:func:`smooth_relu_squared`):
  ``0 <= d - d_c <= sqrt(3) mu_box`` (``mu_box`` in m);
* segment-box (capsule-box): ``k`` samples against the box, less ``h^2 / 4`` as for two segments.

The sampled bounds hold because the squared distance from a point moving along a line to a
convex set is convex with second derivative at most 2 per unit length squared: if the closest
point of the first segment is interior, the nearest sample ``p_j`` (at most ``h / 2`` away) has
``d_j^2 <= d^2 + h^2 / 4``; if it is an end, that end is a sample. Each row is a smooth function,
so no ``min`` is ever taken symbolically. See ``docs/collision.md``.

The exact distances (:func:`exact_distance`) are numpy only: closest points in closed form (point
to segment, point to box, segment to segment after Ericson, *Real-Time Collision Detection*, 2005,
§5.1.9) and a bounded scalar minimisation for a segment against a box (a convex function of the
segment parameter).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe

DEFAULT_MU = 1e-2
"""Width of the smooth clamp of a segment parameter (dimensionless, fraction of the length)."""

DEFAULT_MU_BOX = 1e-3
"""Width of the smooth ``max(x, 0)^2`` of the point-box distance, m."""

DEFAULT_SPACING = 0.05
"""Largest spacing of the samples along a capsule against another capsule or a box, m."""


# -- the shapes --------------------------------------------------------------------------------


def _vector(value: object, where: str, example: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        array = np.array([math.nan])
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise ProblemDefinitionError(
            describe(where, "three finite coordinates (x, y, z) in m", value, f"e.g. {example}.")
        )
    array.setflags(write=False)
    return array


def _radius(value: object, where: str, *, zero: bool = False) -> float:
    ok = isinstance(value, int | float | np.floating) and not isinstance(value, bool)
    if ok:
        value = float(value)  # type: ignore[arg-type]
        ok = math.isfinite(value) and (value >= 0 if zero else value > 0)
    if not ok:
        expected = "a finite radius >= 0 in m" if zero else "a finite positive radius in m"
        raise ProblemDefinitionError(describe(where, expected, value, "e.g. radius=0.05."))
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class Sphere:
    """A sphere of ``radius`` (m) centred at ``center`` (m) in its body's frame.

    Examples
    --------
    >>> Sphere(0.1, (0.5, 0.0, 0.0)).center.tolist()
    [0.5, 0.0, 0.0]
    """

    radius: float
    center: Any = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _radius(self.radius, "Sphere radius", zero=True))
        object.__setattr__(
            self, "center", _vector(self.center, "Sphere center", "center=(0.5, 0, 0)")
        )


@dataclass(frozen=True, eq=False)
class Capsule:
    """The points within ``radius`` (m) of the segment ``start``-``end`` (m, body frame).

    A URDF ``<cylinder>`` of length ``l`` along ``z`` is contained in the capsule of the same
    radius from ``(0, 0, -l/2)`` to ``(0, 0, l/2)``, so that capsule is a conservative stand-in.
    """

    radius: float
    start: Any = (0.0, 0.0, 0.0)
    end: Any = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _radius(self.radius, "Capsule radius", zero=True))
        object.__setattr__(self, "start", _vector(self.start, "Capsule start", "start=(0, 0, 0)"))
        object.__setattr__(self, "end", _vector(self.end, "Capsule end", "end=(0.5, 0, 0)"))

    @property
    def length(self) -> float:
        """Length of the segment, m."""
        return float(np.linalg.norm(self.end - self.start))


@dataclass(frozen=True, eq=False)
class Box:
    """A box of full extents ``size`` (m) centred at ``center``, axes ``rotation`` (body frame).

    ``rotation`` is the 3x3 rotation from the box axes to the body frame (default identity).
    """

    size: Any
    center: Any = (0.0, 0.0, 0.0)
    rotation: Any = None

    def __post_init__(self) -> None:
        size = _vector(self.size, "Box size", "size=(1.2, 1.2, 1.5)")
        if not np.all(size > 0):
            raise ProblemDefinitionError(
                describe(
                    "Box size",
                    "three positive extents (x, y, z) in m",
                    size.tolist(),
                    "e.g. size=(1.2, 1.2, 1.5).",
                )
            )
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "center", _vector(self.center, "Box center", "center=(0, 0, 0)"))
        rotation = np.eye(3) if self.rotation is None else self.rotation
        try:
            matrix = np.asarray(rotation, dtype=float)
        except (TypeError, ValueError):
            matrix = np.full((1,), math.nan)
        if (
            matrix.shape != (3, 3)
            or not np.all(np.isfinite(matrix))
            or np.abs(matrix.T @ matrix - np.eye(3)).max() > 1e-9
            or np.linalg.det(matrix) < 0
        ):
            raise ProblemDefinitionError(
                describe(
                    "Box rotation",
                    "a 3x3 rotation matrix (box axes to the body frame)",
                    rotation,
                    "e.g. rotation=freefloat.models.rpy_to_rotation((0, 0, 0.3)).",
                )
            )
        matrix.setflags(write=False)
        object.__setattr__(self, "rotation", matrix)

    @property
    def half_extents(self) -> np.ndarray:
        """Half the size, m."""
        return self.size / 2


Shape = Sphere | Capsule | Box
Motion = Callable[[Any, Any], Any]


@dataclass(frozen=True, eq=False)
class CollisionBody:
    """A shape attached to a frame of the robot, or to the world.

    Parameters
    ----------
    name : str
        Used in constraint names and reports.
    shape : Sphere, Capsule or Box
        Its geometry in the frame's coordinates.
    frame : str, optional
        A body or frame of the robot (``robot.frame_names``) the shape moves with. Default
        ``None``: the world (an obstacle, or a target with ``motion``).
    motion : callable, optional
        World bodies only: ``motion(t, x) -> (rotation (3, 3), position (3,))`` or
        ``-> position (3,)``, the pose of the shape's frame in the world (origin at the system
        CoM at ``t0``) as a function of the time and the OCP state, written on CasADi types. A
        target drifting at a constant velocity ``v``: ``lambda t, x: p0 + v * t``.
    """

    name: str
    shape: Shape
    frame: str | None = None
    motion: Motion | None = field(default=None)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ProblemDefinitionError(
                describe("CollisionBody name", "a non-empty string", self.name, 'e.g. "link2".')
            )
        where = f"collision body '{self.name}'"
        if not isinstance(self.shape, Sphere | Capsule | Box):
            raise ProblemDefinitionError(
                describe(
                    f"{where}: shape",
                    "a Sphere, Capsule or Box",
                    type(self.shape).__name__,
                    "e.g. shape=Sphere(0.1).",
                )
            )
        if self.frame is not None and not isinstance(self.frame, str):
            raise ProblemDefinitionError(
                describe(f"{where}: frame", "a frame name or None (world)", self.frame)
            )
        if self.motion is not None:
            if self.frame is not None:
                raise ProblemDefinitionError(
                    describe(
                        f"{where}: motion",
                        "no motion for a body attached to the robot",
                        f"frame={self.frame!r} and a motion",
                        "give either frame= (it moves with the robot) or motion= (a world body).",
                    )
                )
            if not callable(self.motion):
                raise ProblemDefinitionError(
                    describe(f"{where}: motion", "a callable (t, x) -> pose", repr(self.motion))
                )

    @property
    def radius(self) -> float:
        """The shape's radius (0 for a box)."""
        return 0.0 if isinstance(self.shape, Box) else self.shape.radius


# -- posed geometry ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Posed:
    """A shape's core in world coordinates (CasADi or numpy entries).

    ``kind`` is ``"point"`` (sphere: ``points = (c,)``), ``"segment"`` (capsule:
    ``points = (a, b)``) or ``"box"`` (``points = (center,)``, ``rotation`` box axes to world,
    ``half`` the half extents). ``radius`` and ``length`` are constants of the shape.
    """

    kind: str
    points: tuple[Any, ...]
    radius: float
    length: float = 0.0
    rotation: Any = None
    half: np.ndarray | None = None


def posed(shape: Shape, rotation: Any, position: Any) -> Posed:
    """The world core of ``shape`` whose frame has world ``rotation`` (3, 3) and ``position``."""
    if _is_numeric(rotation) and _is_numeric(position):
        rotation = np.asarray(rotation, dtype=float).reshape(3, 3)
        position = np.asarray(position, dtype=float).reshape(3)

        def at(point):
            return rotation @ point + position
    else:
        rotation = _column3x3(rotation)
        position = ca.reshape(position, 3, 1)

        def at(point):
            return ca.mtimes(rotation, ca.DM(point)) + position

    if isinstance(shape, Sphere):
        return Posed("point", (at(shape.center),), shape.radius)
    if isinstance(shape, Capsule):
        return Posed("segment", (at(shape.start), at(shape.end)), shape.radius, length=shape.length)
    if _is_numeric(rotation):
        box_rotation = rotation @ shape.rotation
    else:
        box_rotation = ca.mtimes(rotation, ca.DM(shape.rotation))
    return Posed("box", (at(shape.center),), 0.0, rotation=box_rotation, half=shape.half_extents)


def _is_numeric(value: Any) -> bool:
    return isinstance(value, np.ndarray | list | tuple | float | int | ca.DM)


def _column3x3(value: Any) -> Any:
    return value if value.shape == (3, 3) else ca.reshape(value, 3, 3)


# -- smooth pieces -----------------------------------------------------------------------------


def smooth_clamp(t: Any, mu: float = DEFAULT_MU) -> Any:
    """C-infinity clamp of ``t`` to ``[0, 1]``.

    ``(sqrt(t^2 + mu^2) - sqrt((t - 1)^2 + mu^2) + 1) / 2``:
    increasing, with values in the open interval ``(0, 1)`` and ``|result - clamp(t)| <= mu/2``
    everywhere (each square root is within ``mu`` of the absolute value it smooths).
    """
    return (ca.sqrt(t**2 + mu**2) - ca.sqrt((t - 1) ** 2 + mu**2) + 1) / 2


def clamp_error_bound(mu: float = DEFAULT_MU) -> float:
    """``E(mu) = 3 mu^2 / 4``: the most ``(t_s - t)^2 - (clamp(t) - t)^2`` can be.

    For ``t`` in ``[0, 1]`` it is ``<= (mu / 2)^2``; for ``t = -T < 0`` it is ``2 T t_s + t_s^2``
    with ``t_s <= min(mu / 2, mu^2 / (4 T))``, so at most ``mu^2 / 2 + mu^2 / 4``; ``t > 1`` by
    symmetry. Multiplied by ``L^2`` it bounds the excess of the smoothed squared distance from a
    point to a segment of length ``L``.
    """
    return 0.75 * mu**2


def smooth_relu_squared(x: Any, mu: float = DEFAULT_MU_BOX) -> Any:
    """C2 under-approximation of ``max(x, 0)^2``: 0, then ``x^3 / (3 mu)`` on ``[0, mu]``, then
    ``x^2 - mu x + mu^2 / 3``.

    ``0 <= max(x, 0)^2 - result <= mu max(x, 0)``; the second derivative ramps from 0 to 2 over
    ``[0, mu]``, so the Hessian IPOPT sees stays bounded by 2.
    """
    cubic = x**3 / (3 * mu)
    quadratic = x**2 - mu * x + mu**2 / 3
    return ca.if_else(x <= 0, 0, ca.if_else(x <= mu, cubic, quadratic))


def _sq(v: Any) -> Any:
    return ca.sumsqr(v)


def point_point_sq(c1: Any, c2: Any) -> Any:
    """``|c1 - c2|^2``, exact (sphere-sphere)."""
    return _sq(_col(c1) - _col(c2))


def point_segment_sq(p: Any, a: Any, b: Any, length: float, mu: float = DEFAULT_MU) -> Any:
    """Conservative squared distance from ``p`` to the segment ``a``-``b`` of constant ``length``.

    ``d^2 - 3 L^2 mu^2 / 4 <= result <= d^2``. A zero-length segment is a point (exact).
    """
    p, a, b = _col(p), _col(a), _col(b)
    if length <= 0:
        return _sq(p - a)
    t = ca.dot(p - a, b - a) / length**2
    closest = a + smooth_clamp(t, mu) * (b - a)
    return _sq(p - closest) - length**2 * clamp_error_bound(mu)


def _samples(a: Any, b: Any, count: int) -> list[Any]:
    return [a + (i / (count - 1)) * (b - a) for i in range(count)] if count > 1 else [a]


def sample_count(length: float, spacing: float = DEFAULT_SPACING) -> int:
    """Samples along a segment of ``length`` so that their spacing is at most ``spacing``."""
    if length <= 0:
        return 1
    return max(2, math.ceil(length / spacing) + 1)


def segment_segment_sq(
    a1: Any,
    b1: Any,
    length1: float,
    a2: Any,
    b2: Any,
    length2: float,
    *,
    samples: int | None = None,
    mu: float = DEFAULT_MU,
) -> list[Any]:
    """Rows whose minimum is a conservative squared distance between two segments.

    ``samples`` points along the first segment (default :func:`sample_count`), each against the
    second by :func:`point_segment_sq`, less ``h^2 / 4`` (``h`` the spacing): the minimum of the
    rows lies within ``[d^2 - 3 L2^2 mu^2 / 4 - h^2 / 4, d^2]``.
    """
    a1, b1 = _col(a1), _col(b1)
    count = sample_count(length1) if samples is None else int(samples)
    spacing = length1 / (count - 1) if count > 1 else 0.0
    return [
        point_segment_sq(p, a2, b2, length2, mu) - spacing**2 / 4 for p in _samples(a1, b1, count)
    ]


def point_box_sq(
    p: Any, center: Any, rotation: Any, half: np.ndarray, mu: float = DEFAULT_MU_BOX
) -> Any:
    """Conservative squared distance from ``p`` to a box (0 inside): ``0 <= d - sqrt(result) <=
    sqrt(3) mu``.

    ``x = R^T (p - center)`` in box axes; ``d^2 = sum_i max(|x_i| - e_i, 0)^2`` is written as
    ``sum_i phi(x_i - e_i) + phi(-x_i - e_i)`` (at most one of each pair is positive since
    ``e_i > 0``), which avoids ``|x_i|``.
    """
    local = ca.mtimes(ca.transpose(rotation), _col(p) - _col(center))
    total = 0
    for i in range(3):
        total = total + smooth_relu_squared(local[i] - half[i], mu)
        total = total + smooth_relu_squared(-local[i] - half[i], mu)
    return total


def segment_box_sq(
    a: Any,
    b: Any,
    length: float,
    center: Any,
    rotation: Any,
    half: np.ndarray,
    *,
    samples: int | None = None,
    mu: float = DEFAULT_MU_BOX,
) -> list[Any]:
    """Rows whose minimum is a conservative squared distance from a segment to a box.

    As :func:`segment_segment_sq`: samples along the segment, each by :func:`point_box_sq`,
    less ``h^2 / 4``.
    """
    a, b = _col(a), _col(b)
    count = sample_count(length) if samples is None else int(samples)
    spacing = length / (count - 1) if count > 1 else 0.0
    # The samples in box axes, interpolated from the two ends (one rotation, not one each).
    inverse = ca.transpose(rotation)
    local_a = ca.mtimes(inverse, a - _col(center))
    local_b = ca.mtimes(inverse, b - _col(center))
    identity, origin = ca.DM.eye(3), ca.DM.zeros(3, 1)
    return [
        point_box_sq(p, origin, identity, half, mu) - spacing**2 / 4
        for p in _samples(local_a, local_b, count)
    ]


def _col(v: Any) -> Any:
    if isinstance(v, np.ndarray | list | tuple):
        return ca.DM(np.asarray(v, dtype=float).reshape(-1, 1))
    return v


def squared_rows(
    first: Posed,
    second: Posed,
    *,
    mu: float = DEFAULT_MU,
    mu_box: float = DEFAULT_MU_BOX,
    spacing: float = DEFAULT_SPACING,
) -> list[Any]:
    """The conservative squared core distances of two posed shapes (one or more rows).

    Two boxes are refused (no smooth box-box distance here; give one of them as spheres).
    """
    order = {"point": 0, "segment": 1, "box": 2}
    if order[first.kind] > order[second.kind]:
        first, second = second, first
    kinds = (first.kind, second.kind)
    if kinds == ("point", "point"):
        return [point_point_sq(first.points[0], second.points[0])]
    if kinds == ("point", "segment"):
        a, b = second.points
        return [point_segment_sq(first.points[0], a, b, second.length, mu)]
    if kinds == ("segment", "segment"):
        # Sample the longer segment: the rows then use the shorter one's clamp.
        if first.length < second.length:
            first, second = second, first
        a1, b1 = first.points
        a2, b2 = second.points
        count = sample_count(first.length, spacing)
        return segment_segment_sq(a1, b1, first.length, a2, b2, second.length, samples=count, mu=mu)
    if kinds == ("point", "box"):
        assert second.half is not None
        return [
            point_box_sq(first.points[0], second.points[0], second.rotation, second.half, mu_box)
        ]
    if kinds == ("segment", "box"):
        assert second.half is not None
        a, b = first.points
        count = sample_count(first.length, spacing)
        return segment_box_sq(
            a,
            b,
            first.length,
            second.points[0],
            second.rotation,
            second.half,
            samples=count,
            mu=mu_box,
        )
    raise ProblemDefinitionError(
        describe(
            "collision pair",
            "at most one box in a pair",
            "two boxes",
            "approximate one of the boxes by spheres or capsules.",
        )
    )


def clearance_rows(first: Posed, second: Posed, margin: float, **options: Any) -> Any:
    """``(d_c^2 - D^2) / (2 D)`` per row, ``D = r1 + r2 + margin``: each row >= 0 keeps the margin.

    Near the boundary a row equals ``d_c - D`` to first order (metres), so tolerances on it read
    as distances; it is smooth wherever the squared rows are. ``D`` must be positive.
    """
    reach = first.radius + second.radius + margin
    if reach <= 0:
        raise ProblemDefinitionError(
            describe(
                "collision margin",
                "radii plus margin > 0",
                reach,
                "give a positive margin for two points or a point and a box.",
            )
        )
    rows = squared_rows(first, second, **options)
    return ca.vertcat(*[(row - reach**2) / (2 * reach) for row in rows])


# -- exact distances (numpy) -------------------------------------------------------------------


def closest_point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of segment ``a``-``b`` closest to ``p``."""
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0 else float(np.clip((p - a) @ ab / denom, 0.0, 1.0))
    return a + t * ab


def segment_segment_distance(
    a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray
) -> float:
    """Exact distance between two segments (Ericson 2005, §5.1.9, ``ClosestPtSegmentSegment``)."""
    d1, d2, r = b1 - a1, b2 - a2, a1 - a2
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    eps = 1e-300
    if a <= eps and e <= eps:
        return float(np.linalg.norm(a1 - a2))
    if a <= eps:
        s, t = 0.0, float(np.clip(f / e, 0.0, 1.0))
    else:
        c = float(d1 @ r)
        if e <= eps:
            t, s = 0.0, float(np.clip(-c / a, 0.0, 1.0))
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = float(np.clip((b * f - c * e) / denom, 0.0, 1.0)) if denom > 0 else 0.0
            t = (b * s + f) / e
            if t < 0:
                t, s = 0.0, float(np.clip(-c / a, 0.0, 1.0))
            elif t > 1:
                t, s = 1.0, float(np.clip((b - c) / a, 0.0, 1.0))
    return float(np.linalg.norm((a1 + s * d1) - (a2 + t * d2)))


def point_box_distance(
    p: np.ndarray, center: np.ndarray, rotation: np.ndarray, half: np.ndarray
) -> float:
    """Exact signed distance from ``p`` to a box: negative inside (minus the depth)."""
    x = rotation.T @ (p - center)
    q = np.abs(x) - half
    outside = float(np.linalg.norm(np.maximum(q, 0.0)))
    return outside + min(float(q.max()), 0.0)


def segment_box_distance(
    a: np.ndarray, b: np.ndarray, center: np.ndarray, rotation: np.ndarray, half: np.ndarray
) -> float:
    """Distance from a segment to a box (negative when the segment enters it).

    The distance from a point moving along the segment to the box is convex in the segment
    parameter outside the box, so a bounded scalar minimisation (Brent, ``xatol = 1e-12``) plus
    the two ends gives it.
    """
    from scipy.optimize import minimize_scalar

    def along(s: float) -> float:
        return point_box_distance(a + s * (b - a), center, rotation, half)

    found = minimize_scalar(along, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-12})
    return float(min(found.fun, along(0.0), along(1.0)))


def exact_distance(first: Posed, second: Posed) -> float:
    """Exact distance between two posed shapes (numpy entries), negative when they overlap.

    Surfaces, radii included: sphere and capsule radii are subtracted from the core distance.
    Overlap depth is exact for round shapes and for a point in a box.
    """
    order = {"point": 0, "segment": 1, "box": 2}
    if order[first.kind] > order[second.kind]:
        first, second = second, first
    pts1 = [np.asarray(p, dtype=float).reshape(3) for p in first.points]
    pts2 = [np.asarray(p, dtype=float).reshape(3) for p in second.points]
    radii = first.radius + second.radius
    kinds = (first.kind, second.kind)
    if kinds == ("point", "point"):
        core = float(np.linalg.norm(pts1[0] - pts2[0]))
    elif kinds == ("point", "segment"):
        core = float(np.linalg.norm(pts1[0] - closest_point_segment(pts1[0], *pts2)))
    elif kinds == ("segment", "segment"):
        core = segment_segment_distance(pts1[0], pts1[1], pts2[0], pts2[1])
    elif kinds == ("point", "box"):
        rotation = np.asarray(second.rotation, dtype=float)
        assert second.half is not None
        core = point_box_distance(pts1[0], pts2[0], rotation, second.half)
    elif kinds == ("segment", "box"):
        rotation = np.asarray(second.rotation, dtype=float)
        assert second.half is not None
        core = segment_box_distance(pts1[0], pts1[1], pts2[0], rotation, second.half)
    else:
        raise ProblemDefinitionError(
            describe("collision pair", "at most one box in a pair", "two boxes")
        )
    return core - radii


__all__ = [
    "DEFAULT_MU",
    "DEFAULT_MU_BOX",
    "DEFAULT_SPACING",
    "Box",
    "Capsule",
    "CollisionBody",
    "Posed",
    "Sphere",
    "clamp_error_bound",
    "clearance_rows",
    "closest_point_segment",
    "exact_distance",
    "point_box_distance",
    "point_box_sq",
    "point_point_sq",
    "point_segment_sq",
    "posed",
    "sample_count",
    "segment_box_distance",
    "segment_box_sq",
    "segment_segment_distance",
    "segment_segment_sq",
    "smooth_clamp",
    "smooth_relu_squared",
]
