"""The constants of a robot: rigid bodies, joints, frames and the kinematic tree they form.

Everything here is immutable (frozen dataclasses holding read-only numpy arrays) and validated on
construction, so an algorithm never meets a malformed model. Algorithms live in their own modules
and take a :class:`KinematicTree` as their first argument (the Pinocchio split of *model* and
*algorithm*).

Joint convention (the URDF and Pinocchio one): a joint frame sits at ``placement`` in its parent
body's frame; the joint moves the child body's frame relative to the joint frame, by a rotation of
``q`` rad about ``axis`` (revolute) or a translation of ``q`` m along ``axis`` (prismatic), with
``axis`` expressed in the joint frame. At ``q = 0`` the child frame coincides with the joint frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from freefloat._core.errors import ModelError, describe

JointKind = Literal["revolute", "prismatic"]

# URDF and friends spell joint types in several ways; these are the ones that map onto ours.
_KIND_ALIASES = {"revolute": "revolute", "continuous": "revolute", "prismatic": "prismatic"}
_ORTHONORMAL_TOL = 1e-9


def _frozen_array(value: object, shape: tuple[int, ...], where: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(describe(where, f"an array of shape {shape}", value)) from None
    if array.shape != shape:
        raise ModelError(describe(where, f"an array of shape {shape}", f"shape {array.shape}"))
    if not np.all(np.isfinite(array)):
        raise ModelError(describe(where, "finite numbers", array.tolist()))
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Placement:
    """A rigid transform: a frame's pose in another frame.

    Parameters
    ----------
    rotation : array_like, shape (3, 3)
        Rotation matrix whose columns are the child frame's axes in the parent frame. Must be
        orthonormal with determinant +1 (tolerance 1e-9).
    translation : array_like, shape (3,)
        Origin of the child frame in the parent frame, m.
    """

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        rotation = _frozen_array(self.rotation, (3, 3), "placement rotation")
        translation = _frozen_array(self.translation, (3,), "placement translation")
        error = np.abs(rotation.T @ rotation - np.eye(3)).max()
        if error > _ORTHONORMAL_TOL or np.linalg.det(rotation) < 0:
            raise ModelError(
                describe(
                    "placement rotation",
                    "a proper rotation matrix (R^T R = I, det R = +1)",
                    rotation.tolist(),
                    "build it with scipy.spatial.transform.Rotation or rpy_to_rotation().",
                )
            )
        object.__setattr__(self, "rotation", rotation)
        object.__setattr__(self, "translation", translation)

    @property
    def is_identity(self) -> bool:
        """Whether this is exactly the identity transform."""
        return bool(np.array_equal(self.rotation, np.eye(3)) and not self.translation.any())

    def compose(self, other: Placement) -> Placement:
        """Return ``self * other``: ``other`` is given in the frame that ``self`` places."""
        return Placement(
            self.rotation @ other.rotation, self.translation + self.rotation @ other.translation
        )


def as_placement(value: object, where: str) -> Placement:
    """Accept a :class:`Placement`, ``None`` (identity) or a ``(rotation, translation)`` pair."""
    if value is None:
        return Placement()
    if isinstance(value, Placement):
        return value
    if isinstance(value, tuple | list) and len(value) == 2:
        try:
            return Placement(np.asarray(value[0]), np.asarray(value[1]))
        except ModelError as error:
            raise ModelError(f"{where}: {error}") from None
    raise ModelError(
        describe(where, "a Placement, None or a (rotation (3, 3), translation (3,)) pair", value)
    )


@dataclass(frozen=True, eq=False)
class Body:
    """A rigid body.

    Parameters
    ----------
    name : str
        Unique name (bodies and frames share one namespace).
    mass : float
        Mass, kg; zero or positive. A massless body is allowed as long as the whole tree is not
        degenerate (see :class:`KinematicTree`): a link between two joints of a hip or a wrist.
    com : array_like, shape (3,)
        Centre of mass in the body frame, m.
    inertia : array_like, shape (3, 3)
        Rotational inertia about the centre of mass, in body-frame axes, kg m^2. Must be symmetric
        (tolerance 1e-9 relative) and positive semi-definite: a point mass (zero inertia) or a
        thin rod is a valid body. Eigenvalues down to ``-1e-9`` times the largest one (or times
        ``mass * 1e-6 m^2``, if larger) count as rounding and are kept as given. The triangle
        inequality of physical inertias is not enforced.
    """

    name: str
    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        where = f"body '{self.name}'"
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(describe("body name", "a non-empty string", self.name))
        try:
            mass = float(self.mass)
        except (TypeError, ValueError):
            mass = float("nan")
        if not np.isfinite(mass) or mass < 0.0:
            raise ModelError(
                describe(
                    f"{where} mass",
                    "a finite mass >= 0 in kg",
                    self.mass,
                    "check the sign and units (kg).",
                )
            )
        com = _frozen_array(self.com, (3,), f"{where} com")
        inertia = _frozen_array(self.inertia, (3, 3), f"{where} inertia")
        scale = max(np.abs(inertia).max(), 1e-300)
        if np.abs(inertia - inertia.T).max() > 1e-9 * scale:
            raise ModelError(
                describe(f"{where} inertia", "a symmetric 3x3 matrix", inertia.tolist())
            )
        eigenvalues = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
        if eigenvalues.min() < -inertia_tolerance(mass, eigenvalues):
            raise ModelError(
                describe(
                    f"{where} inertia",
                    "a positive semi-definite rotational inertia about the centre of mass (kg m^2)",
                    f"{inertia.tolist()} with eigenvalues {eigenvalues.tolist()}",
                    "check the units and signs (ixx, iyy, izz >= 0; the products of inertia "
                    "must not outweigh them).",
                )
            )
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "inertia", inertia)


INERTIA_RTOL = 1e-9
"""Relative rounding allowed below zero in an inertia's eigenvalues (see :class:`Body`)."""


def inertia_tolerance(mass: float, eigenvalues: np.ndarray) -> float:
    """How far below zero an eigenvalue of a rotational inertia may lie as rounding, kg m^2.

    ``1e-9`` times the largest eigenvalue, or times ``mass * (1 mm)^2`` when that is larger: a
    point mass written as ``ixx = ... = 0`` with a product of inertia of ``1e-35`` is a point
    mass, while ``-0.02`` next to ``0.1`` is a wrong inertia.
    """
    return INERTIA_RTOL * max(float(np.max(eigenvalues)), mass * 1e-6, 0.0)


@dataclass(frozen=True)
class JointLimits:
    """Limits of one joint, as a URDF ``<limit>`` gives them; ``inf`` where there is none.

    Parameters
    ----------
    lower, upper : float, optional
        Position limits (rad, or m for a prismatic joint). Default unbounded.
    velocity : float, optional
        Largest joint rate magnitude (rad/s, m/s). Default unbounded.
    effort : float, optional
        Largest joint torque (N m) or force (N) magnitude. Default unbounded.
    continuous : bool, optional
        ``True`` for a URDF ``continuous`` joint: a revolute joint with no position limits by
        design (``lower`` and ``upper`` must then be infinite). Default ``False``.

    Raises
    ------
    ModelError
        If a value is NaN, ``lower > upper``, ``velocity`` or ``effort`` is negative, or a
        continuous joint has finite position limits.
    """

    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf
    continuous: bool = False

    def __post_init__(self) -> None:
        for key in ("lower", "upper", "velocity", "effort"):
            value = getattr(self, key)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ModelError(describe(f"joint limit {key}", "a number", value)) from None
            if math.isnan(number):
                raise ModelError(describe(f"joint limit {key}", "a number, not NaN", value))
            object.__setattr__(self, key, number)
        if self.lower > self.upper:
            raise ModelError(
                describe(
                    "joint limits",
                    "lower <= upper",
                    f"lower={self.lower!r}, upper={self.upper!r}",
                    "swap the two values.",
                )
            )
        for key in ("velocity", "effort"):
            if getattr(self, key) < 0:
                raise ModelError(describe(f"joint limit {key}", "a value >= 0", getattr(self, key)))
        object.__setattr__(self, "continuous", bool(self.continuous))
        if self.continuous and (math.isfinite(self.lower) or math.isfinite(self.upper)):
            raise ModelError(
                describe(
                    "joint limits of a continuous joint",
                    "no position limits (lower = -inf, upper = inf)",
                    f"lower={self.lower!r}, upper={self.upper!r}",
                    "make the joint revolute to bound its position.",
                )
            )


@dataclass(frozen=True)
class Mimic:
    """A joint that follows another one: ``q_joint = multiplier * q_master + offset``.

    The URDF ``<mimic joint=... multiplier=... offset=...>`` element, honoured as an ideal,
    lossless holonomic constraint (a gripper's second finger, a linkage): the mimic joint is no
    coordinate of the robot, its rate is ``multiplier * qd_master`` and its acceleration
    ``multiplier * qdd_master``. See :class:`JointCoupling`.

    Parameters
    ----------
    joint : str
        Name of the master joint (a joint of the same tree; it may itself be a mimic joint: a
        chain is resolved to the independent joint at its end).
    multiplier : float, optional
        Default 1 (the URDF default).
    offset : float, optional
        rad (m for a prismatic joint); default 0 (the URDF default).
    """

    joint: str
    multiplier: float = 1.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.joint, str) or not self.joint:
            raise ModelError(
                describe(
                    "mimic joint",
                    "the name of the master joint (a non-empty string)",
                    self.joint,
                    'e.g. Mimic("finger_joint1", multiplier=-1.0).',
                )
            )
        for key in ("multiplier", "offset"):
            value = getattr(self, key)
            try:
                number = float(value)
            except (TypeError, ValueError):
                number = math.nan
            if not math.isfinite(number) or isinstance(value, bool):
                raise ModelError(describe(f"mimic {key}", "a finite number", value))
            object.__setattr__(self, key, number)


@dataclass(frozen=True, eq=False)
class Joint:
    """A one-degree-of-freedom joint between two bodies.

    Parameters
    ----------
    name : str
        Unique joint name.
    kind : {"revolute", "prismatic"}
        ``"continuous"`` is accepted and stored as ``"revolute"``. Fixed, floating and planar
        joints are not joints of the tree: the floating base is the root body itself, and a fixed
        attachment is a :class:`Frame` (URDF import merges fixed joints for you).
    parent, child : str
        Names of the parent and child bodies.
    placement : Placement or (rotation, translation), optional
        Pose of the joint frame in the parent body frame (identity by default).
    axis : array_like, shape (3,)
        Joint axis in the joint frame; normalised on construction. Default ``z``.
    limits : JointLimits, optional
        Position, velocity and effort limits (a URDF ``<limit>``); default ``None``: none
        (the joint is unbounded, and a planning task uses its own defaults).
    mimic : Mimic, optional
        Make this joint follow another joint of the tree (a URDF ``<mimic>``): it is then no
        coordinate of the robot (see :class:`JointCoupling`). Default ``None``: independent.
    """

    name: str
    kind: JointKind
    parent: str
    child: str
    placement: Placement = field(default_factory=Placement)
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    limits: JointLimits | None = None
    mimic: Mimic | None = None

    def __post_init__(self) -> None:
        where = f"joint '{self.name}'"
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(describe("joint name", "a non-empty string", self.name))
        kind = _KIND_ALIASES.get(str(self.kind).lower()) if isinstance(self.kind, str) else None
        if kind is None:
            raise ModelError(
                describe(
                    f"{where} kind",
                    "'revolute', 'continuous' or 'prismatic'",
                    self.kind,
                    "a fixed joint is a Frame; a floating or planar joint is allowed only as the "
                    "free base (the root body), never inside the tree.",
                )
            )
        axis = _frozen_array(self.axis, (3,), f"{where} axis")
        norm = float(np.linalg.norm(axis))
        if norm < 1e-12:
            raise ModelError(describe(f"{where} axis", "a non-zero 3-vector", axis.tolist()))
        axis = axis / norm
        axis.setflags(write=False)
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "placement", as_placement(self.placement, f"{where} placement"))
        if self.limits is not None and not isinstance(self.limits, JointLimits):
            raise ModelError(
                describe(
                    f"{where} limits",
                    "a JointLimits or None",
                    type(self.limits).__name__,
                    "e.g. limits=JointLimits(lower=-1.0, upper=1.0).",
                )
            )
        if self.mimic is not None and not isinstance(self.mimic, Mimic):
            raise ModelError(
                describe(
                    f"{where} mimic",
                    "a Mimic or None",
                    type(self.mimic).__name__,
                    'e.g. mimic=Mimic("finger_joint1", multiplier=-1.0).',
                )
            )


@dataclass(frozen=True, eq=False)
class JointLimitArrays:
    """The limits of every joint of a robot, in the order of ``q`` (``inf`` where none).

    Attributes
    ----------
    position : (ndarray, ndarray)
        Lower and upper position limits, each shape ``(n,)`` (rad, m).
    velocity, effort : ndarray, shape (n,)
        Largest rate (rad/s, m/s) and torque (N m, N) magnitudes.
    continuous : ndarray of bool, shape (n,)
        Which joints are URDF ``continuous`` joints (no position limits by design).
    given : ndarray of bool, shape (n,)
        Which joints carry limits at all (a :class:`JointLimits`).
    """

    position: tuple[np.ndarray, np.ndarray]
    velocity: np.ndarray
    effort: np.ndarray
    continuous: np.ndarray
    given: np.ndarray

    @classmethod
    def of(cls, joints: tuple[Joint, ...]) -> JointLimitArrays:
        """The arrays of ``joints`` (a joint without limits is unbounded)."""
        limits = [j.limits if j.limits is not None else JointLimits() for j in joints]

        def frozen(values: list, dtype: type = float) -> np.ndarray:
            array = np.array(values, dtype=dtype)
            array.setflags(write=False)
            return array

        return cls(
            (frozen([x.lower for x in limits]), frozen([x.upper for x in limits])),
            frozen([x.velocity for x in limits]),
            frozen([x.effort for x in limits]),
            frozen([x.continuous for x in limits], bool),
            frozen([j.limits is not None for j in joints], bool),
        )


@dataclass(frozen=True, eq=False)
class JointCoupling:
    """How the joints of a tree follow the robot's coordinates: ``q_full = G q + b``.

    The coordinates ``q`` of a robot are its independent joints (those without a
    :class:`Mimic`), in tree order; every joint of the tree is ``q_full[j] =
    multiplier[j] * q[master[j]] + offset[j]`` (an independent joint: its own coordinate,
    multiplier 1, offset 0). Rates and accelerations follow with ``G`` alone (the offsets are
    constant): ``qd_full = G qd``, ``qdd_full = G qdd``. The constraint is ideal (lossless, it
    does no work), so the robot's dynamics are those of the tree projected by ``G``: mass matrix
    ``G^T M G``, generalized forces ``G^T tau_full``, bias ``G^T c(q_full, G qd)`` and frame
    Jacobians ``J G`` (the base rows and columns pass unchanged). A chain of mimic joints (a mimic
    of a mimic) is resolved to the independent joint at its end, multipliers multiplied and
    offsets carried through.

    Built by :class:`KinematicTree` (``tree.coupling``, also ``robot.coupling``); without mimic
    joints it is the identity (:attr:`is_identity`) and the algorithms skip it.

    Attributes
    ----------
    independent : tuple of int
        Indices (in ``tree.joints``) of the independent joints: column ``i`` of ``G`` is joint
        ``independent[i]``.
    master : tuple of int
        For each joint of the tree, the coordinate (column of ``G``) it follows.
    multiplier, offset : tuple of float
        For each joint of the tree, ``G[j, master[j]]`` and ``b[j]``.
    """

    independent: tuple[int, ...]
    master: tuple[int, ...]
    multiplier: tuple[float, ...]
    offset: tuple[float, ...]

    @classmethod
    def of(cls, joints: tuple[Joint, ...]) -> JointCoupling:
        """Resolve the :class:`Mimic` joints of ``joints`` (chains followed, cycles refused).

        Raises
        ------
        ModelError
            Naming the joints: a mimic whose master is no joint of the tree, or mimic joints that
            follow each other round a cycle (then no joint of the cycle is independent).
        """
        index = {joint.name: j for j, joint in enumerate(joints)}
        independent = tuple(j for j, joint in enumerate(joints) if joint.mimic is None)
        column = {j: i for i, j in enumerate(independent)}
        master, multiplier, offset = [], [], []
        for j in range(len(joints)):
            chain, gain, shift, k = [j], 1.0, 0.0, j
            while (mimic := joints[k].mimic) is not None:
                if mimic.joint not in index:
                    raise ModelError(
                        describe(
                            f"joint '{joints[k].name}' mimic",
                            "the name of another moving joint of the tree (its master)",
                            f"joint '{mimic.joint}', which is no joint of the tree (a fixed "
                            "joint is none either)",
                            f"correct the name (a URDF's <mimic joint=...>; known joints: "
                            f"{_listed([x.name for x in joints])}), or load the joints as "
                            'independent (from_urdf(..., mimic="independent")).',
                        )
                    )
                gain, shift = gain * mimic.multiplier, gain * mimic.offset + shift
                k = index[mimic.joint]
                if k in chain:
                    cycle = [joints[x].name for x in chain[chain.index(k) :]] + [joints[k].name]
                    raise ModelError(
                        describe(
                            f"joint '{joints[k].name}' mimic",
                            "a chain of mimic joints that ends at an independent joint",
                            "a cycle: " + " -> ".join(f"'{name}'" for name in cycle),
                            "remove the <mimic> of one joint of the cycle (that joint becomes "
                            "the independent one).",
                        )
                    )
                chain.append(k)
            master.append(column[k])
            multiplier.append(gain)
            offset.append(shift)
        return cls(independent, tuple(master), tuple(multiplier), tuple(offset))

    @property
    def n_independent(self) -> int:
        """Number of coordinates (columns of ``G``)."""
        return len(self.independent)

    @property
    def n_full(self) -> int:
        """Number of joints of the tree (rows of ``G``)."""
        return len(self.master)

    @property
    def is_identity(self) -> bool:
        """Whether no joint is a mimic joint (``G = I``, ``b = 0``)."""
        return self.n_independent == self.n_full

    @property
    def matrix(self) -> np.ndarray:
        """``G`` (n_full, n_independent), read-only."""
        g = np.zeros((self.n_full, self.n_independent))
        g[np.arange(self.n_full), self.master] = self.multiplier
        g.setflags(write=False)
        return g

    @property
    def offsets(self) -> np.ndarray:
        """``b`` (n_full,), rad or m, read-only."""
        b = np.array(self.offset, dtype=float)
        b.setflags(write=False)
        return b

    def expand(self, q: np.ndarray) -> np.ndarray:
        """``q_full = G q + b`` for numbers (the algorithms do the same on CasADi types)."""
        return self.matrix @ np.asarray(q, dtype=float) + self.offsets

    def limits(self, joints: tuple[Joint, ...]) -> tuple[JointLimits | None, ...]:
        """The limits of each coordinate: its joint's, intersected with those of its mimics.

        A mimic joint ``q_m = a q + b`` with limits ``[lo, up]`` bounds its master's coordinate
        to ``[(lo - b) / a, (up - b) / a]`` (ends swapped for ``a < 0``) and its rate to
        ``velocity / |a|``; these are intersected with the master's own limits (a continuous
        master becomes bounded then). A mimic's effort limit is not carried over: the
        coordinate's generalized force ``G^T tau_full`` is shared by the transmission, and the
        master's own effort limit stays. A mimic with multiplier 0 (a constant joint) bounds
        nothing.

        Raises
        ------
        ModelError
            If the intersection is empty, naming the master and the mimic joint.
        """
        result = []
        for i, j in enumerate(self.independent):
            own = joints[j].limits
            lower, upper = (own.lower, own.upper) if own is not None else (-math.inf, math.inf)
            velocity = own.velocity if own is not None else math.inf
            given = own is not None
            for k, joint in enumerate(joints):
                a, b = self.multiplier[k], self.offset[k]
                if k == j or self.master[k] != i or joint.limits is None or a == 0.0:
                    continue
                given = True
                ends = sorted(((joint.limits.lower - b) / a, (joint.limits.upper - b) / a))
                lower, upper = max(lower, ends[0]), min(upper, ends[1])
                velocity = min(velocity, joint.limits.velocity / abs(a))
                if lower > upper:
                    raise ModelError(
                        describe(
                            f"joint '{joints[j].name}' limits with its mimic joint "
                            f"'{joint.name}' (q = {a!r} * q_{joints[j].name} + {b!r})",
                            "position limits that leave the master joint some range",
                            f"none: the intersection is [{lower!r}, {upper!r}]",
                            "check the <limit> of both joints and the mimic's multiplier and "
                            "offset.",
                        )
                    )
            if not given:
                result.append(None)
                continue
            continuous = own is not None and own.continuous
            continuous = continuous and math.isinf(lower) and math.isinf(upper)
            effort = own.effort if own is not None else math.inf
            result.append(JointLimits(lower, upper, velocity, effort, continuous))
        return tuple(result)


def _listed(names: list[str], shown: int = 12) -> str:
    """``names`` as a list, cut after ``shown`` entries."""
    more = f" and {len(names) - shown} more" if len(names) > shown else ""
    return str(names[:shown]) + more


@dataclass(frozen=True, eq=False)
class Frame:
    """A named frame rigidly attached to a body (end effector, tool point, sensor...).

    Parameters
    ----------
    name : str
        Unique name (bodies and frames share one namespace).
    body : str
        The body it is attached to.
    placement : Placement or (rotation, translation), optional
        Pose of the frame in the body frame (identity by default).
    """

    name: str
    body: str
    placement: Placement = field(default_factory=Placement)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(describe("frame name", "a non-empty string", self.name))
        placement = as_placement(self.placement, f"frame '{self.name}' placement")
        object.__setattr__(self, "placement", placement)


@dataclass(frozen=True, eq=False)
class KinematicTree:
    """Bodies connected by joints into a tree rooted at the free-floating base.

    The tree must not be degenerate: every motion of the base and of the joints must move some
    mass or inertia, so that the floating-base mass matrix is positive definite (checked at one
    generic configuration; isolated singular configurations are the robot's own). A massless
    body is fine inside a chain (the links between the three joints of a hip) but not as a leaf,
    and a base without mass is fine when what is attached to it makes up for it. Otherwise
    :class:`ModelError` names the joint and its body, or the base.

    Parameters
    ----------
    bodies : sequence of Body
        All rigid bodies. Exactly one of them (the base) is no joint's child.
    joints : sequence of Joint
        One joint per non-base body, in topological order: a joint's parent is the base or the
        child of an earlier joint. This order is the order of ``q``.
    frames : sequence of Frame, optional
        Extra named frames.

    Attributes
    ----------
    base : int
        Index of the base body in ``bodies``.
    parent_body, child_body : tuple of int
        For each joint, indices of its parent and child body.
    parent_joint : tuple of int
        For each body, the index of the joint that carries it (``-1`` for the base).
    coupling : JointCoupling
        How the joints follow the robot's coordinates (the identity without :class:`Mimic`
        joints): a mimic joint's master must be a joint of the tree and mimic chains must not
        close a cycle, else :class:`ModelError` names the joints.
    """

    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    frames: tuple[Frame, ...] = ()
    base: int = field(init=False)
    parent_body: tuple[int, ...] = field(init=False)
    child_body: tuple[int, ...] = field(init=False)
    parent_joint: tuple[int, ...] = field(init=False)
    coupling: JointCoupling = field(init=False)

    def __post_init__(self) -> None:
        bodies, joints, frames = tuple(self.bodies), tuple(self.joints), tuple(self.frames)
        for kind, items, cls in (
            ("bodies", bodies, Body),
            ("joints", joints, Joint),
            ("frames", frames, Frame),
        ):
            for item in items:
                if not isinstance(item, cls):
                    raise ModelError(describe(kind, f"{cls.__name__} objects", item))
        if not bodies:
            raise ModelError(describe("bodies", "at least the base body", "none"))
        index = _unique_index([b.name for b in bodies] + [f.name for f in frames], "body/frame")
        _unique_index([j.name for j in joints], "joint")

        parent_joint = [-1] * len(bodies)
        parent_body, child_body = [], []
        for j, joint in enumerate(joints):
            for role in ("parent", "child"):
                name = getattr(joint, role)
                if name not in index or index[name] >= len(bodies):
                    raise ModelError(
                        describe(
                            f"joint '{joint.name}' {role}",
                            "the name of a body",
                            repr(name),
                            f"known bodies: {[b.name for b in bodies]}.",
                        )
                    )
            c, p = index[joint.child], index[joint.parent]
            if parent_joint[c] >= 0:
                first = joints[parent_joint[c]].name
                raise ModelError(
                    describe(
                        f"body '{joint.child}'",
                        "exactly one joint carrying it (a tree)",
                        f"joints '{first}' and '{joint.name}' both have it as child",
                        "closed kinematic loops are not supported; cut the loop and keep one "
                        "joint.",
                    )
                )
            parent_joint[c] = j
            parent_body.append(p)
            child_body.append(c)

        roots = [i for i, pj in enumerate(parent_joint) if pj < 0]
        if len(roots) != 1:
            raise ModelError(
                describe(
                    "kinematic tree",
                    "exactly one root body (the free-floating base)",
                    f"roots {[bodies[i].name for i in roots]}",
                    "connect every body to the base by a joint."
                    if roots
                    else "the joints form a closed loop; remove one joint of the loop.",
                )
            )
        base = roots[0]
        _check_acyclic(bodies, joints, parent_joint, parent_body, base)
        for j, joint in enumerate(joints):
            pj = parent_joint[parent_body[j]]
            if pj >= j:
                raise ModelError(
                    describe(
                        f"joint '{joint.name}'",
                        "joints in topological order (each joint after the joint carrying its "
                        "parent body)",
                        f"it comes before joint '{joints[pj].name}' that carries '{joint.parent}'",
                        f"move joint '{joint.name}' after joint '{joints[pj].name}'.",
                    )
                )
        for frame in frames:
            if frame.body not in index or index[frame.body] >= len(bodies):
                raise ModelError(
                    describe(
                        f"frame '{frame.name}' body",
                        "the name of a body",
                        repr(frame.body),
                        f"known bodies: {[b.name for b in bodies]}.",
                    )
                )
        coupling = JointCoupling.of(joints)
        coupling.limits(joints)  # refuses limits that leave a master joint no range
        _check_not_degenerate(bodies, joints, parent_body, child_body, base)
        object.__setattr__(self, "bodies", bodies)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "frames", frames)
        object.__setattr__(self, "base", base)
        object.__setattr__(self, "parent_body", tuple(parent_body))
        object.__setattr__(self, "child_body", tuple(child_body))
        object.__setattr__(self, "parent_joint", tuple(parent_joint))
        object.__setattr__(self, "coupling", coupling)

    @property
    def n_joints(self) -> int:
        """Number of joints of the tree (length of ``q`` without mimic joints; see
        :attr:`coupling`)."""
        return len(self.joints)

    @property
    def total_mass(self) -> float:
        """Sum of all body masses, kg."""
        return float(sum(b.mass for b in self.bodies))

    def body_index(self, name: str) -> int:
        """Index of the body called ``name``; :class:`ModelError` if there is none."""
        for i, body in enumerate(self.bodies):
            if body.name == name:
                return i
        raise ModelError(describe("body", f"one of {[b.name for b in self.bodies]}", repr(name)))

    def frame_names(self) -> tuple[str, ...]:
        """Every name :meth:`locate` accepts: bodies first, then frames."""
        return tuple(b.name for b in self.bodies) + tuple(f.name for f in self.frames)

    def locate(self, name: str) -> tuple[int, Placement]:
        """Body index and placement in that body of the body or frame called ``name``.

        Raises
        ------
        ModelError
            If no body or frame has that name; the message lists the known names.
        """
        for i, body in enumerate(self.bodies):
            if body.name == name:
                return i, Placement()
        for frame in self.frames:
            if frame.name == name:
                return self.body_index(frame.body), frame.placement
        from freefloat._core.checks import did_you_mean

        known = list(self.frame_names())
        hint = did_you_mean(name, known) if isinstance(name, str) else ""  # " Did you mean 'x'?"
        fix = "add a Frame for points that are not body origins."
        raise ModelError(
            describe(
                "frame",
                f"the name of a body or frame, one of {known}",
                repr(name),
                f"{hint.strip()} Otherwise, {fix}" if hint else fix,
            )
        )

    def support(self, body: int) -> tuple[int, ...]:
        """Indices of the joints between the base and ``body``, from the base outwards."""
        chain = []
        j = self.parent_joint[body]
        while j >= 0:
            chain.append(j)
            j = self.parent_joint[self.parent_body[j]]
        return tuple(reversed(chain))


def _unique_index(names: list[str], what: str) -> dict[str, int]:
    index: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in index:
            raise ModelError(
                describe(
                    f"{what} name '{name}'", "unique names", "a duplicate", "rename one of them."
                )
            )
        index[name] = i
    return index


def _check_acyclic(
    bodies: tuple[Body, ...],
    joints: tuple[Joint, ...],
    parent_joint: list[int],
    parent_body: list[int],
    base: int,
) -> None:
    """Every body must reach the base by following parent joints (no cycle off the base)."""
    for start in range(len(bodies)):
        seen, b = 0, start
        while b != base:
            b = parent_body[parent_joint[b]]
            seen += 1
            if seen > len(bodies):
                names = [joints[parent_joint[start]].name]
                raise ModelError(
                    describe(
                        f"body '{bodies[start].name}'",
                        "a chain of joints leading back to the base",
                        f"a closed kinematic loop through joint '{names[0]}'",
                        "closed kinematic loops are not supported; remove one joint of the loop.",
                    )
                )


# A pivot of the articulated-body algorithm below this fraction of the rigid subtree's inertia
# about the same joint motion (the largest the pivot can be), or a base whose scaled articulated
# inertia has an eigenvalue below it, is zero up to rounding: the robot's mass matrix is singular.
_DEGENERATE_RTOL = 1e-9


def _check_not_degenerate(
    bodies: tuple[Body, ...],
    joints: tuple[Joint, ...],
    parent_body: list[int],
    child_body: list[int],
    base: int,
) -> None:
    """Refuse a tree whose floating-base mass matrix is singular, naming the joint or the base.

    The articulated-body algorithm factorises the mass matrix: it is positive definite exactly
    when every pivot ``s^T I^A s`` (the articulated inertia of a joint's subtree about its
    motion) is positive and so is the base's articulated inertia. The free-floating dynamics
    divide by both (``models/dynamics.py``), and Pinocchio's ABA returns NaN where they vanish.
    They are evaluated in numpy at one fixed, generic configuration: a tree singular there is
    singular everywhere but on a set of measure zero.
    """
    n = len(joints)
    rng = np.random.default_rng(20240917)
    q = rng.uniform(-1.0, 1.0, n)
    rotation = [np.eye(3)] * len(bodies)
    position = [np.zeros(3)] * len(bodies)
    subspace = []
    for j, joint in enumerate(joints):
        p, c = parent_body[j], child_body[j]
        r_joint = rotation[p] @ joint.placement.rotation
        p_joint = position[p] + rotation[p] @ joint.placement.translation
        axis = r_joint @ joint.axis
        if joint.kind == "revolute":
            rotation[c], position[c] = r_joint @ _rodrigues(joint.axis, q[j]), p_joint
            subspace.append(np.concatenate([np.cross(p_joint, axis), axis]))
        else:
            rotation[c], position[c] = r_joint, p_joint + axis * q[j]
            subspace.append(np.concatenate([axis, np.zeros(3)]))
    with np.errstate(all="ignore"):
        inertia = [
            _spatial_inertia(b.mass, position[i] + rotation[i] @ b.com, rotation[i], b.inertia)
            for i, b in enumerate(bodies)
        ]
        articulated = list(inertia)
        rigid = list(inertia)
        for j in reversed(range(n)):
            p, c, s = parent_body[j], child_body[j], subspace[j]
            u = articulated[c] @ s
            # The articulated pivot is at most the rigid subtree's inertia about the same motion,
            # s^T I_rigid s. Both are invariant under the change of frame, so neither grows with
            # the joint's distance from the base origin (a |s|^2 max|I_ij| bound does: it
            # refused a 1000-link chain of 3 kg links at the 969th joint).
            pivot, bound = float(s @ u), float(s @ rigid[c] @ s)
            if not (np.isfinite(pivot) and np.isfinite(bound)):
                return  # overflowing inputs: nothing to judge (the solve reports them)
            # A subtree that the motion does not move at all (a point mass on its own axis)
            # leaves only rounding in `bound`: compare it with the subtree's own size.
            floor = _DEGENERATE_RTOL * _inertia_size(rigid[c])
            if pivot <= _DEGENERATE_RTOL * bound or bound <= floor:
                _refuse_joint(joints[j], bodies[c], float(rigid[c][0, 0]))
            articulated[p] = articulated[p] + articulated[c] - np.outer(u, u) / pivot
            rigid[p] = rigid[p] + rigid[c]
        matrix = articulated[base]
        diagonal = np.diag(matrix)
        if not np.all(np.isfinite(matrix)):
            return
    if np.any(diagonal <= 0.0):
        weakest = np.eye(6)[int(np.argmin(diagonal))]
    else:
        scale = 1.0 / np.sqrt(diagonal)
        values, vectors = np.linalg.eigh(scale[:, None] * matrix * scale[None, :])
        if values[0] > _DEGENERATE_RTOL:
            return
        weakest = scale * vectors[:, 0]
        weakest = weakest / np.abs(weakest).max()
    _refuse_base(bodies[base], weakest)


def _refuse_joint(joint: Joint, child: Body, moved_mass: float) -> None:
    what = "have no mass" if moved_mass <= 0.0 else "do not resist its motion"
    raise ModelError(
        describe(
            f"joint '{joint.name}'",
            f"a {joint.kind} joint that moves some mass or inertia",
            f"none: body '{child.name}' and the bodies beyond it {what}, so the mass matrix is "
            "singular",
            f"give body '{child.name}' mass and inertia (for a URDF link, an <inertial> "
            f"element), or make joint '{joint.name}' fixed.",
        )
    )


def _refuse_base(base: Body, motion: np.ndarray) -> None:
    shown = np.array2string(np.round(motion, 3) + 0.0, separator=", ")
    raise ModelError(
        describe(
            f"body '{base.name}' (the free-floating base)",
            "a base that, with the bodies attached to it, resists every motion (mass, and "
            "inertia about every axis)",
            f"no inertia against the base motion [v; w] = {shown} (base frame, up to scale): "
            "the mass matrix is singular",
            f"give body '{base.name}' its mass and inertia, or mount the robot on a heavier "
            "base such as a satellite bus (freefloat.robots.mount, or [robot.bus] in a config).",
        )
    )


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    k = _skew(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _inertia_size(inertia: np.ndarray) -> float:
    """A frame-free size of a 6x6 inertia about the base origin: the trace of its rotational
    inertia about its own centre of mass plus ``mass x (1 mm)^2``, kg m^2."""
    mass = float(inertia[0, 0])
    if not mass > 0:
        return float(np.trace(inertia[3:, 3:]))
    com = np.array([inertia[5, 1], inertia[3, 2], inertia[4, 0]]) / mass  # from mass * [c]x
    central = inertia[3:, 3:] - mass * (com @ com * np.eye(3) - np.outer(com, com))
    return float(np.trace(central)) + mass * 1e-6


def _spatial_inertia(
    mass: float, com: np.ndarray, rotation: np.ndarray, central: np.ndarray
) -> np.ndarray:
    """6x6 inertia about the base origin, base axes, for twists ``[v; w]`` (as in momentum.py)."""
    cx = _skew(com)
    rotational = rotation @ central @ rotation.T + mass * (
        com @ com * np.eye(3) - np.outer(com, com)
    )
    return np.block([[mass * np.eye(3), -mass * cx], [mass * cx, rotational]])
