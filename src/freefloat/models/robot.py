"""The free-floating robot: a kinematic tree on a free base, and its numeric API.

The quantities are written once, as free functions on CasADi types
(:mod:`freefloat.models.algorithms`); ``robot.functions`` turns each into a cached CasADi Function
(:class:`~freefloat.models.functions.RobotFunctions`) and ``robot.expressions`` binds them to the
robot for ``DM``/``SX``/``MX`` arguments. Every numeric method here is one call of
:meth:`FreeFloatingRobot._evaluate`: check each argument against its entry in
:data:`~freefloat.models.signatures.ARGUMENTS`, evaluate the Function, return numpy float arrays.

Frames and units, the same on every method:

* ``q`` (n,): joint positions, rad (m for prismatic joints); ``qd`` rad/s, ``tau`` N m (N).
  ``n`` counts the independent joints: a mimic joint follows its master (``robot.coupling``),
  and ``tau`` is then the generalized force of the master's coordinate, ``G^T tau_full``.
* Base twist ``[v0; w0]`` (6,), planar ``[v_x, v_y, w_z]`` (3,): ``v0`` the velocity of the base
  frame origin and ``w0`` the base angular velocity, both expressed in the base frame (the
  convention of Pinocchio's free-flyer joint). Rotate by the base attitude for world axes.
* Momentum ``[p; L]`` (6,), planar ``[p_x, p_y, L_z]`` (3,): linear momentum and angular momentum
  about the system centre of mass, base axes.
* Base attitude: unit quaternion ``[e_x, e_y, e_z, n]`` (scalar last) of the base-to-world
  rotation; planar: the angle about ``z``. Base position: world frame, m (planar: (2,)).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from freefloat._core.errors import ModelError, describe
from freefloat.models.functions import RobotExpressions, RobotFunctions
from freefloat.models.signatures import ARGUMENTS, MOMENTUM, QUANTITIES
from freefloat.models.tree import (
    Body,
    Frame,
    Joint,
    JointCoupling,
    JointLimitArrays,
    KinematicTree,
    Placement,
)

_TOL = 1e-12


@dataclass(frozen=True, eq=False)
class FreeFloatingRobot:
    """A kinematic tree whose root body is a free-floating base (no external forces).

    Parameters
    ----------
    tree : KinematicTree
        Bodies, joints (the order of ``q``) and frames.
    planar : bool, optional
        ``True`` for a planar model: the base translates in its ``x``-``y`` plane and rotates
        about ``z``; every revolute axis must be along ``z``, every prismatic axis in the plane,
        every placement a rotation about ``z``. Default ``False`` (6-DOF base).
    name : str, optional
        Used in Function names and messages.
    end_effectors : sequence of str, optional
        Names of the frames that are end effectors (for planning tasks).
    source : str, optional
        Where the parameters come from (citation), for documentation.
    base_size : (float, float, float), optional
        Size of the box the base is drawn as (x, y, z extents in the base frame, m), centred at
        the base frame origin: a satellite bus. For drawing only; default ``None`` draws a box
        that reaches the farthest joint mounted on the base.
    """

    tree: KinematicTree
    planar: bool = False
    name: str = "robot"
    end_effectors: tuple[str, ...] = ()
    source: str = ""
    base_size: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.tree, KinematicTree):
            raise ModelError(describe("tree", "a KinematicTree", self.tree))
        if not isinstance(self.name, str):  # it becomes part of every CasADi Function name
            raise ModelError(describe("robot name", "a string", self.name, 'e.g. name="my_arm".'))
        effectors = self.end_effectors
        if isinstance(effectors, str):  # one frame, not its letters
            effectors = (effectors,)
        try:
            effectors = tuple(effectors)
        except TypeError:
            raise ModelError(
                describe(
                    "end_effectors",
                    "a sequence of frame names",
                    effectors,
                    'e.g. end_effectors=("end_effector",).',
                )
            ) from None
        object.__setattr__(self, "end_effectors", effectors)
        object.__setattr__(self, "planar", bool(self.planar))
        for frame in self.end_effectors:
            try:
                self.tree.locate(frame)
            except ModelError as error:
                raise ModelError(f"end_effectors: {error}") from None
        if self.planar:
            _check_planar(self.tree)
        if self.base_size is not None:
            object.__setattr__(self, "base_size", _check_size(self.base_size))

    @classmethod
    def from_parts(
        cls,
        bodies: Sequence[Body],
        joints: Sequence[Joint],
        frames: Sequence[Frame] = (),
        *,
        planar: bool = False,
        name: str = "robot",
        end_effectors: Sequence[str] = (),
        source: str = "",
        base_size: tuple[float, float, float] | None = None,
    ) -> FreeFloatingRobot:
        """Build the tree and the robot in one call (same parameters as the two classes)."""
        tree = KinematicTree(tuple(bodies), tuple(joints), tuple(frames))
        return cls(tree, planar, name, tuple(end_effectors), source, base_size)

    # -- sizes and names -----------------------------------------------------------------------
    @property
    def coupling(self) -> JointCoupling:
        """How the tree's joints follow ``q``: ``q_full = G q + b`` (mimic joints).

        The identity for a robot without :class:`~freefloat.models.tree.Mimic` joints. Every
        quantity of the robot takes and returns the coordinates ``q`` of the independent joints;
        the algorithms expand them to the whole tree at their entry and project by ``G`` at their
        exit (:class:`~freefloat.models.tree.JointCoupling`).
        """
        return self.tree.coupling

    @property
    def n_joints(self) -> int:
        """Number of coordinates ``n`` (length of ``q``): the independent joints.

        A mimic joint is no coordinate; ``tree.n_joints`` counts every joint of the tree.
        """
        return self.tree.coupling.n_independent

    @property
    def joints(self) -> tuple[Joint, ...]:
        """The independent joints, in the order of ``q`` (their own, unintersected limits)."""
        return tuple(self.tree.joints[j] for j in self.tree.coupling.independent)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in the order of ``q`` (the independent joints)."""
        return tuple(j.name for j in self.joints)

    @property
    def mimic_names(self) -> tuple[str, ...]:
        """The joints of the tree that follow another joint (not in ``q``); empty if none."""
        coupling = self.tree.coupling
        chosen = set(coupling.independent)
        return tuple(j.name for k, j in enumerate(self.tree.joints) if k not in chosen)

    @property
    def joint_limits(self) -> JointLimitArrays:
        """Position, velocity and effort limits per coordinate, in the order of ``q``.

        From the URDF ``<limit>`` elements of an imported robot; ``inf`` where a joint has none
        (every joint of a robot built in code). ``position`` is ``(lower, upper)``. A mimic
        joint's position and velocity limits bound its master's coordinate through the
        multiplier and offset (``q_m = a q + b`` in ``[lo, up]``) and are intersected with the
        master's own limits; its effort limit is not carried over
        (:meth:`~freefloat.models.tree.JointCoupling.limits`).
        """
        if self.tree.coupling.is_identity:
            return JointLimitArrays.of(self.tree.joints)
        joints = self.joints
        limits = self.tree.coupling.limits(self.tree.joints)
        return JointLimitArrays.of(
            tuple(dataclasses.replace(j, limits=x) for j, x in zip(joints, limits, strict=True))
        )

    @property
    def body_names(self) -> tuple[str, ...]:
        """Body names; the base is ``body_names[tree.base]``."""
        return tuple(b.name for b in self.tree.bodies)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every name the frame methods accept (bodies, then extra frames)."""
        return self.tree.frame_names()

    @property
    def total_mass(self) -> float:
        """Total mass, kg."""
        return self.tree.total_mass

    @property
    def twist_dim(self) -> int:
        """Length of a base twist or momentum: 6, or 3 for a planar base."""
        return 3 if self.planar else 6

    @property
    def position_dim(self) -> int:
        """Length of a position: 3, or 2 for a planar base."""
        return 2 if self.planar else 3

    @property
    def attitude_dim(self) -> int:
        """Length of the base attitude: 4 (quaternion), or 1 (angle) for a planar base."""
        return 1 if self.planar else 4

    @property
    def function_name(self) -> str:
        """``name`` made into an identifier, the prefix of every CasADi Function name."""
        # CasADi accepts a letter, then letters, digits and single underscores ("../arm" failed).
        name = re.sub(r"[^A-Za-z0-9]+", "_", self.name).strip("_")
        return name if name[:1].isalpha() else f"robot_{name}".rstrip("_")

    def __getstate__(self) -> dict[str, object]:
        # The cached Functions hold SX symbols, which pickle refuses outside a CasADi pickle
        # context; they are rebuilt on first use, so a robot pickles as its constants alone.
        state = dict(self.__dict__)
        state.pop("functions", None)
        state.pop("expressions", None)
        return state

    # -- symbolic access -----------------------------------------------------------------------
    @cached_property
    def expressions(self) -> RobotExpressions:
        """Scalar-generic expression builders (call them on ``SX``, ``MX`` or ``DM``)."""
        return RobotExpressions(self)

    @cached_property
    def functions(self) -> RobotFunctions:
        """The robot's CasADi Functions, built once each on first use."""
        return RobotFunctions(self)

    # -- the numeric API: every method below evaluates one cached Function ---------------------
    def _evaluate(self, name: str, frame: str | None = None, **values: object) -> np.ndarray:
        """Check ``values`` (keyed by parameter name), evaluate quantity ``name``, return numpy.

        A ``momentum`` that is ``None`` selects the zero-momentum Function.
        """
        quantity = QUANTITIES[name]
        with_momentum = values.get(MOMENTUM) is not None
        function = self.functions.function(name, frame, with_momentum=with_momentum)
        args = [ARGUMENTS[p].check(self, values[p], p) for p in quantity.inputs(with_momentum)]
        return quantity.to_numpy(function(*args), self.planar)

    # -- dynamics ------------------------------------------------------------------------------
    def joint_accelerations(
        self, q: object, qd: object, tau: object, *, momentum: object | None = None
    ) -> np.ndarray:
        """Joint accelerations of the free-floating robot.

        Parameters
        ----------
        q, qd, tau : array_like, shape (n,)
            Joint positions (rad, m), rates (rad/s, m/s), torques/forces (N m, N).
        momentum : array_like, shape (6,) (planar (3,)), optional
            Total momentum ``[p; L_com]`` in base axes. Default zero: the reduced dynamics
            ``H*(q) qdd + c*(q, qd) = tau`` of the paper's eq. (7).

        Returns
        -------
        ndarray, shape (n,)
            ``qdd``, rad/s^2 (m/s^2).
        """
        return self._evaluate("joint_accelerations", q=q, qd=qd, tau=tau, momentum=momentum)

    def generalized_inertia(self, q: object) -> np.ndarray:
        """Generalized inertia ``H*(q)`` (n, n), kg m^2: the zero-momentum joint-space inertia."""
        return self._evaluate("generalized_inertia", q=q)

    def reduced_coriolis(self, q: object, qd: object) -> np.ndarray:
        """Reduced Coriolis/centrifugal term ``c*(q, qd) = C_q qd`` (n,), N m (N)."""
        return self._evaluate("reduced_coriolis", q=q, qd=qd)

    def mass_matrix(self, q: object) -> np.ndarray:
        """Floating-base mass matrix (k + n, k + n) for the velocity ``[base twist; qd]``."""
        return self._evaluate("mass_matrix", q=q)

    def bias_forces(self, q: object, qd: object, base_twist: object) -> np.ndarray:
        """Floating-base bias forces (k + n,) at a base twist (base frame), no gravity."""
        return self._evaluate("bias_forces", q=q, qd=qd, base_twist=base_twist)

    def inverse_dynamics(
        self, q: object, qd: object, qdd: object, base_twist: object, base_acceleration: object
    ) -> np.ndarray:
        """Floating-base RNEA (k + n,): ``[base wrench; joint forces]`` of a motion, no gravity.

        ``base_acceleration`` is the base's spatial acceleration in the instantaneous base frame;
        for a free-floating motion (the base twist from the momentum, ``qdd`` from
        :meth:`joint_accelerations`) the base wrench is zero and the joint forces are ``tau``.
        """
        return self._evaluate(
            "inverse_dynamics",
            q=q,
            qd=qd,
            qdd=qdd,
            base_twist=base_twist,
            base_acceleration=base_acceleration,
        )

    # -- momentum and base motion --------------------------------------------------------------
    def base_twist(self, q: object, qd: object, *, momentum: object | None = None) -> np.ndarray:
        """Base twist (6,) ``[v0; w0]`` (planar (3,) ``[v_x, v_y, w_z]``) in the base frame.

        ``v0`` is the velocity of the base frame origin. Follows from the momentum: zero by
        default, else ``momentum = [p; L_com]`` in base axes.
        """
        return self._evaluate("base_twist", q=q, qd=qd, momentum=momentum)

    def base_angular_velocity(
        self, q: object, qd: object, *, momentum: object | None = None
    ) -> np.ndarray:
        """Base angular velocity ``w0`` (3,) in the base frame, rad/s (planar: (1,), ``w_z``)."""
        return self._evaluate("base_angular_velocity", q=q, qd=qd, momentum=momentum)

    def base_linear_velocity(
        self, q: object, qd: object, *, momentum: object | None = None
    ) -> np.ndarray:
        """Velocity of the base frame origin (3,) in the base frame, m/s (planar: (2,))."""
        return self._evaluate("base_linear_velocity", q=q, qd=qd, momentum=momentum)

    def base_twist_matrix(self, q: object) -> np.ndarray:
        """``B(q)`` (k, n): zero-momentum base twist per unit joint rate, base frame."""
        return self._evaluate("base_twist_matrix", q=q)

    def momentum(self, q: object, qd: object, base_twist: object) -> np.ndarray:
        """Total momentum ``[p; L_com]`` (6,) (planar (3,)) of a motion, base axes.

        Parameters
        ----------
        base_twist : array_like, shape (6,) (planar (3,))
            Base twist in the base frame.

        Returns
        -------
        ndarray
            Linear momentum (kg m/s) and angular momentum about the system centre of mass
            (kg m^2/s), in base axes. Rotate by the base attitude for world axes.
        """
        return self._evaluate("momentum", q=q, qd=qd, base_twist=base_twist)

    def momentum_world(
        self, q: object, qd: object, base_twist: object, base_attitude: object | None = None
    ) -> np.ndarray:
        """Total momentum ``[p; L_com]`` (6,) (planar (3,)) of a motion, **world** axes.

        :meth:`momentum` rotated by the base attitude (default identity): the conserved
        quantity of a free-floating motion.
        """
        return self._evaluate(
            "momentum_world", q=q, qd=qd, base_twist=base_twist, base_attitude=base_attitude
        )

    def base_momentum(self, base_attitude: object, world_momentum: object) -> np.ndarray:
        """A world-axes momentum ``[p; L_com]`` expressed in base axes, for a base attitude.

        Pass the result as ``momentum=`` to :meth:`base_twist` or :meth:`joint_accelerations`
        when the conserved momentum is known in the inertial frame.
        """
        return self._evaluate(
            "base_momentum", base_attitude=base_attitude, world_momentum=world_momentum
        )

    def system_com(
        self, q: object, base_position: object | None = None, base_attitude: object | None = None
    ) -> np.ndarray:
        """System centre of mass, m: in the base frame, or in the world for a given base pose."""
        # The default pose (origin, identity) maps the base-frame CoM onto itself exactly.
        return self._evaluate(
            "system_com_world", q=q, base_position=base_position, base_attitude=base_attitude
        )

    def base_position(
        self, q: object, base_attitude: object | None = None, com: object | None = None
    ) -> np.ndarray:
        """World position of the base origin that keeps the system CoM at ``com`` (default 0)."""
        return self._evaluate("base_position", q=q, base_attitude=base_attitude, com=com)

    # -- frames --------------------------------------------------------------------------------
    def frame_position(
        self,
        q: object,
        frame: str,
        base_position: object | None = None,
        base_attitude: object | None = None,
    ) -> np.ndarray:
        """World position of a body or frame origin (3,) (planar (2,)), m.

        With the default base pose (origin, identity) this is the position in the base frame.
        """
        return self._evaluate(
            "frame_position", frame, q=q, base_position=base_position, base_attitude=base_attitude
        )

    def frame_orientation(
        self, q: object, frame: str, base_attitude: object | None = None
    ) -> np.ndarray:
        """World rotation (3, 3) of a frame's axes (planar: its angle about ``z``, (1,), rad)."""
        return self._evaluate("frame_orientation", frame, q=q, base_attitude=base_attitude)

    def frame_jacobian(self, q: object, frame: str) -> np.ndarray:
        """Frame Jacobian (k, k + n) with respect to ``[base twist; qd]``.

        Rows: velocity of the frame origin, then angular velocity (planar ``[v_x, v_y, w_z]``),
        expressed in base axes.
        """
        return self._evaluate("frame_jacobian", frame, q=q)

    def generalized_jacobian(self, q: object, frame: str) -> np.ndarray:
        """Generalized Jacobian ``J*(q)`` (k, n) of a frame under zero momentum.

        ``J* qd`` is the frame's twist (origin velocity, angular velocity; planar
        ``[v_x, v_y, w_z]``) in base axes; premultiply by ``diag(R0, R0)`` for world axes.
        """
        return self._evaluate("generalized_jacobian", frame, q=q)

    def attitude_derivative(self, base_attitude: object, omega0: object) -> np.ndarray:
        """Base attitude rate: quaternion derivative (4,), or ``theta_dot`` (1,) if planar.

        ``omega0`` is the base angular velocity in the base frame (3,) (planar (1,)), rad/s.
        """
        return self._evaluate("attitude_derivative", base_attitude=base_attitude, omega0=omega0)


def _check_size(size: object) -> tuple[float, float, float]:
    try:
        values = np.asarray(size, dtype=float)
    except (TypeError, ValueError):
        values = np.array(np.nan)
    if values.shape != (3,) or not np.all(np.isfinite(values)) or not np.all(values > 0):
        raise ModelError(
            describe(
                "base_size",
                "three positive extents (x, y, z) in m",
                size,
                "e.g. base_size=(1.2, 1.2, 1.5).",
            )
        )
    return (float(values[0]), float(values[1]), float(values[2]))


def _check_planar(tree: KinematicTree) -> None:
    """A planar model must keep every motion in the base x-y plane."""
    ez = np.array([0.0, 0.0, 1.0])
    placements: list[tuple[str, Placement]] = [
        (f"joint '{j.name}' placement", j.placement) for j in tree.joints
    ]
    placements += [(f"frame '{f.name}' placement", f.placement) for f in tree.frames]
    for where, placement in placements:
        if np.abs(placement.rotation @ ez - ez).max() > 1e-9:
            raise ModelError(
                describe(
                    where,
                    "a rotation about z (planar model)",
                    placement.rotation.tolist(),
                    "use planar=False for a spatial robot.",
                )
            )
    for joint in tree.joints:
        bad = (
            abs(abs(joint.axis[2]) - 1.0) > _TOL
            if joint.kind == "revolute"
            else abs(joint.axis[2]) > _TOL
        )
        if bad:
            expected = "along z" if joint.kind == "revolute" else "in the x-y plane"
            raise ModelError(
                describe(
                    f"joint '{joint.name}' axis",
                    f"a {joint.kind} axis {expected} (planar model)",
                    joint.axis.tolist(),
                    "use planar=False for a spatial robot.",
                )
            )
