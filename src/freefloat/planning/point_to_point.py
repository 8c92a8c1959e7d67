"""Point-to-point motion of a free-floating manipulator (the seed paper's task, and more).

The state is ``X = [q; qd]`` (the paper's eq. 8), extended by the base attitude (planar: the
angle about ``z``; spatial: the unit quaternion ``[e; n]``) when the task needs the base pose.
The control is the joint torque vector ``mu``. The cost is the paper's eq. (11), with the running
cost of all three terms (seed-spec §3 resolves the paper's omission of ``gamma J3`` from ``g``)::

    J = alpha (tf - t0) + beta int u^T u dt + gamma int w0^T w0 dt

where ``w0`` is the base angular velocity (under zero total momentum unless the task gives one).

A nonzero total momentum (``momentum`` in world axes, or an ``initial_base_twist``) is constant in
the inertial frame: the dynamics see it in base axes, ``diag(R0^T, R0^T) h_world`` with ``R0``
from the base attitude, which the state then carries; the system CoM drifts at ``p / M``.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from numpy.polynomial import polynomial

from freefloat._core.checks import did_you_mean
from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.models import FreeFloatingRobot
from freefloat.ocp import (
    BoundaryConstraint,
    Control,
    Guess,
    PathConstraint,
    Phase,
    Problem,
    State,
)
from freefloat.ocp.variables import midpoint_guess
from freefloat.planning.size import MAX_JOINTS, check_size

ArrayLike = Sequence[float] | np.ndarray | float

GUESSES = ("linear", "min-jerk")
"""The kinds of first-NLP guess :class:`PointToPoint` builds (its ``guess`` field)."""

FORMULATIONS = ("reduced", "inverse-dynamics")
"""How :class:`PointToPoint` writes the dynamics (its ``formulation`` field)."""

GUESS_SAMPLES = 41
"""Times at which the ``"min-jerk"`` guess is sampled (the guess is interpolated linearly
between them: 40 steps keep a quintic within ``4.5e-4 |qf - q0|`` of its chord)."""


@dataclass(frozen=True)
class Weights:
    """Weights of the cost ``alpha J1 + beta J2 + gamma J3`` (the paper's eq. 11).

    Parameters
    ----------
    time : float
        ``alpha``, weight of the duration ``J1 = tf - t0`` (s).
    effort : float
        ``beta``, weight of ``J2 = int u^T u dt`` (N^2 m^2 s).
    base : float
        ``gamma``, weight of the base disturbance ``J3 = int w0^T w0 dt`` (rad^2/s).
    """

    time: float = 0.0
    effort: float = 0.0
    base: float = 0.0

    def __post_init__(self) -> None:
        for name in ("time", "effort", "base"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ProblemDefinitionError(  # repr: show a string as a string ('0.7')
                    describe(f"weights: {name}", "a number >= 0", repr(value), "e.g. 0.7.")
                )
            if not math.isfinite(value) or value < 0:
                raise ProblemDefinitionError(
                    describe(f"weights: {name}", "a finite number >= 0", value, "e.g. 0.7.")
                )
        if self.time == self.effort == self.base == 0:
            raise ProblemDefinitionError(
                describe(
                    "weights",
                    "at least one positive weight (time, effort or base)",
                    "all zero",
                    "set e.g. Weights(time=0.7, effort=0.1, base=2.0) (the paper's values).",
                )
            )


@dataclass(frozen=True)
class EndEffectorTarget:
    """A final pose of an end-effector frame, in the inertial frame (origin at the system CoM).

    Parameters
    ----------
    frame : str
        A frame of the robot (see ``robot.frame_names``).
    position : sequence of float
        World position (3,) (planar: (2,)), m.
    orientation : sequence of float, optional
        Spatial: a rotation matrix (3, 3) the frame's axes must reach (world axes); planar: the
        frame's angle about ``z`` (rad). Default: free orientation.
    """

    frame: str
    position: Sequence[float] | np.ndarray
    orientation: Sequence | np.ndarray | float | None = None


_BOUND_KINDS = ("joint_bounds", "rate_bounds", "torque_bounds")


def _is_real(value: object) -> bool:
    """A real number (numpy scalars included), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _floats(value: object, where: str, what: str, *, flat: bool = True) -> np.ndarray:
    """``value`` as a float array (flattened unless ``flat`` is false), or our error."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # "ab", None inside a list, ragged rows
        raise ProblemDefinitionError(
            describe(where, f"numbers ({what})", value, "give numbers.")
        ) from None
    if not np.all(np.isfinite(array)):
        raise ProblemDefinitionError(describe(where, "finite numbers", array.tolist()))
    return np.atleast_1d(array).reshape(-1) if flat else array


def _check_times(tf: object, t0: object) -> None:
    """``tf`` a number or ``(lower, upper)``, ``t0`` a finite number; else our error.

    Checked up front: a string or a 1-tuple reached an IndexError in the guess.
    """
    if not (_is_real(t0) and math.isfinite(t0)):  # type: ignore[arg-type]
        raise ProblemDefinitionError(
            describe("task: t0", "a finite initial time (s)", t0, "e.g. t0=0.0.")
        )
    expected = "a final time (s) or bounds (lower, upper) on it"
    if _is_real(tf):
        pair = [tf]
    elif isinstance(tf, str | bytes) or not isinstance(tf, Sequence | np.ndarray):
        raise ProblemDefinitionError(describe("task: tf", expected, tf, "e.g. tf=5.0."))
    else:
        pair = list(tf)
        if len(pair) != 2:
            raise ProblemDefinitionError(
                describe("task: tf", expected, tf, "e.g. tf=(1.0, 20.0) for a free final time.")
            )
    if not all(_is_real(v) and not math.isnan(v) for v in pair):  # type: ignore[arg-type]
        raise ProblemDefinitionError(describe("task: tf", expected, tf, "give numbers."))


@dataclass(frozen=True)
class CostTerms:
    """The three unweighted cost terms of a solution (the paper's J1, J2, J3)."""

    J1: float
    J2: float
    J3: float


@dataclass(frozen=True)
class PointToPoint:
    """Move a free-floating manipulator from ``q0`` to a joint or end-effector target.

    Parameters
    ----------
    robot : FreeFloatingRobot
    q0 : sequence of float
        Initial joint positions (rad, m).
    qf : sequence of float, optional
        Final joint positions; required unless ``end_effector`` is given.
    weights : Weights
        ``alpha, beta, gamma``.
    qd0, qdf : sequence of float, optional
        Initial and final joint rates; default zero (rest to rest).
    joint_bounds, rate_bounds, torque_bounds : (lower, upper), optional
        Each side a number (all joints) or one number per joint; given, a pair is used as it is.
        Default ``None``: from the robot's URDF limits (``robot.joint_limits``) where they are
        finite: ``q`` within ``[lower, upper]``, rates within ``+-velocity``, torques within
        ``+-effort``. Where the URDF gives none (and for a robot built in code): ``q`` in
        ``[-pi, pi]`` (a URDF ``continuous`` joint: unbounded), rates and torques unbounded.
        :attr:`bound_sources` says which it was.
    tf : float or (float, float)
        Final time, fixed or free within bounds (s). Default ``(0.1, 100.0)``.
    t0 : float
        Initial time (s).
    end_effector : EndEffectorTarget or sequence of EndEffectorTarget, optional
        Final end-effector pose instead of (or besides) ``qf``; several targets on distinct
        frames (both hands of a dual-arm robot) are all met at ``tf``.
    base_attitude_final : sequence of float or float, optional
        Required final base attitude: quaternion ``[e; n]`` (spatial) or angle (planar, rad).
    max_base_rotation : float, optional
        Bound on the base rotation angle from its initial attitude along the whole path (rad).
    base_attitude0 : sequence of float or float, optional
        Initial base attitude (default identity / 0).
    name : str
        Phase name.
    max_joints : int
        Largest robot accepted (default :data:`freefloat.planning.size.MAX_JOINTS`): the cost
        grows as joints squared, a robot above it is refused with the estimate, and one expected
        to be slow is warned about (:func:`freefloat.planning.size.check_size`).
    guess : {"linear", "min-jerk"}
        The first NLP's starting point (later meshes start from the previous solution).
        ``"linear"`` (default): rest at ``q0``, the mean rate at mid-time, rest at the target,
        the base attitude held constant and no torque guess (a neutral value inside the
        bounds). ``"min-jerk"``: the joints follow the minimum-jerk quintic from ``(q0, qd0)``
        to ``(qf, qdf)`` (the inverse-kinematics solution for an end-effector target) with zero
        end accelerations, the torques are the inverse dynamics along it and the base attitude
        is integrated from the zero-momentum condition, so the guess nearly satisfies the
        dynamics, and the first NLP converges in fewer iterations; but on the spatial examples
        it ends in a worse local minimum (7-DOF reach: J = 0.0796 against 0.0753; UR5 reach:
        0.281 against 0.264; ``benchmarks/results/spatial.md``), so it is not the default.
        Either is clipped into the bounds.
    momentum : sequence of float, optional
        Total momentum of the robot, constant in the inertial frame: ``[p (3); L (3)]`` (planar
        ``[p_x, p_y, L_z]``), **world axes**, the angular part about the system CoM (kg m/s,
        kg m^2/s). A robot that has not yet stopped tumbling, or one that keeps the momentum a
        target's capture gave it. Default ``None``: zero, the paper's case (the NLP is then the
        same as without this option). With a nonzero momentum the state carries the base
        attitude (the momentum in base axes depends on it), ``J3`` integrates the base angular
        velocity the momentum causes, and the system CoM moves at ``p / M``: end-effector
        targets are world positions at ``tf`` in the frame whose origin is the system CoM at
        ``t0``.
    initial_base_twist : sequence of float, optional
        Instead of ``momentum``: the base twist at ``t0`` (``[v0; w0]``, base frame, the model's
        convention; planar ``[v_x, v_y, w_z]``), from which the momentum follows with ``q0``,
        ``qd0`` and ``base_attitude0`` (:attr:`world_momentum`). Give one of the two at most.
    formulation : {"reduced", "inverse-dynamics"}
        How the dynamics enter the NLP; both are the same physics and give the same optimum.
        ``"reduced"`` (default): ``qdd = joint_accelerations(q, qd, tau)``, the forward
        dynamics at the momentum-consistent base twist (the articulated-body algorithm), in the
        collocation defects. ``"inverse-dynamics"``: the joint accelerations ``qdd``, the base
        twist ``V0`` and the base spatial acceleration ``A0`` (each ``k`` = 6, planar 3, base
        frame) become extra controls after ``tau``; the state derivative is
        ``[qd; qdd; attitude rate of V0's angular part]`` and two equality path constraints
        hold at every collocation node: ``rnea`` (``inverse_dynamics(q, qd, qdd, V0, A0) -
        [0; tau] = 0``, its ``k`` base rows, a zero base wrench, fix ``A0``) and ``momentum``
        (``momentum(q, qd, V0) = h``, the task's momentum in base axes, zero by default). The
        mesh error estimate then sees the dynamics only through those constraints between the
        nodes; simulate a solution with :meth:`simulation_problem` (the forward dynamics under
        the interpolated ``tau``). Measured (``benchmarks/results/spatial_formulation.md``): on
        the 7-DOF reach the same optimum with three times fewer SX instructions per node
        Hessian but more points, 47-58 s of CPU against 62 s; on the UR5 reach a worse local
        minimum (J = 0.281 against 0.264), hence not the default.
    path_constraints : sequence of PathConstraint, optional
        Extra path constraints on the task's states ``x = [q, qd, attitude...]`` and torques,
        e.g. the collision-avoidance rows of
        :func:`freefloat.planning.collision.collision_constraints` (which then need the base
        attitude in the state: give ``max_base_rotation`` or an attitude target). Checked at
        the nodes and, by the error estimates, between them.
    """

    robot: FreeFloatingRobot
    q0: ArrayLike
    qf: ArrayLike | None = None
    weights: Weights = field(default_factory=lambda: Weights(time=1.0))
    qd0: ArrayLike | None = None
    qdf: ArrayLike | None = None
    joint_bounds: tuple[ArrayLike, ArrayLike] | None = None
    rate_bounds: tuple[ArrayLike, ArrayLike] | None = None
    torque_bounds: tuple[ArrayLike, ArrayLike] | None = None
    tf: float | tuple[float, float] = (0.1, 100.0)
    t0: float = 0.0
    end_effector: EndEffectorTarget | Sequence[EndEffectorTarget] | None = None
    base_attitude_final: ArrayLike | None = None
    max_base_rotation: float | None = None
    base_attitude0: ArrayLike | None = None
    name: str = "motion"
    max_joints: int = MAX_JOINTS
    guess: str = "linear"
    momentum: ArrayLike | None = None
    initial_base_twist: ArrayLike | None = None
    formulation: str = "reduced"
    path_constraints: Sequence[PathConstraint] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.robot, FreeFloatingRobot):
            raise ProblemDefinitionError(
                describe(
                    "task: robot",
                    "a FreeFloatingRobot",
                    type(self.robot).__name__,
                    "use ff.robots.seed_two_link() or ff.robots.from_urdf(path).",
                )
            )
        # Before anything symbolic is built: a robot too large is refused at no cost.
        check_size(self.robot, self.max_joints)
        if not isinstance(self.weights, Weights):
            raise ProblemDefinitionError(
                describe("task: weights", "a Weights", self.weights, "use Weights(time=...).")
            )
        if not isinstance(self.guess, str) or self.guess not in GUESSES:
            hint = did_you_mean(self.guess, GUESSES) if isinstance(self.guess, str) else ""
            raise ProblemDefinitionError(
                describe(
                    "task: guess",
                    'one of "linear" or "min-jerk"',
                    repr(self.guess),  # repr: show a string as a string
                    f'guess="linear" (the default) or guess="min-jerk".{hint}',
                )
            )
        if not isinstance(self.formulation, str) or self.formulation not in FORMULATIONS:
            hint = (
                did_you_mean(self.formulation, FORMULATIONS)
                if isinstance(self.formulation, str)
                else ""
            )
            raise ProblemDefinitionError(
                describe(
                    "task: formulation",
                    'one of "reduced" or "inverse-dynamics"',
                    repr(self.formulation),  # repr: show a string as a string
                    'formulation="reduced" (the default) or formulation="inverse-dynamics".' + hint,
                )
            )
        if self.q0 is None:
            raise ProblemDefinitionError(
                describe("task: q0", "the initial joint positions", None, "give q0=[...].")
            )
        _check_times(self.tf, self.t0)
        if isinstance(self.end_effector, list | tuple):
            object.__setattr__(self, "end_effector", tuple(self.end_effector))
        if self.end_effector is not None and not all(
            isinstance(target, EndEffectorTarget) for target in self.targets
        ):
            raise ProblemDefinitionError(
                describe(
                    "task: end_effector",
                    "an EndEffectorTarget",
                    self.end_effector,
                    'use EndEffectorTarget("end_effector", position=[x, y]).',
                )
            )
        if self.max_base_rotation is not None and not _is_real(self.max_base_rotation):
            raise ProblemDefinitionError(
                describe(
                    "task: max_base_rotation",
                    "an angle in (0, pi] rad",
                    self.max_base_rotation,
                    "e.g. 0.1.",
                )
            )
        if self.qf is None and self.end_effector is None:
            raise ProblemDefinitionError(
                describe(
                    "task",
                    "a joint target qf or an end_effector target",
                    "neither",
                    "give qf=[...] or end_effector=EndEffectorTarget(frame, position).",
                )
            )
        frames = [target.frame for target in self.targets]
        if self.end_effector is not None and not frames:
            raise ProblemDefinitionError(
                describe(
                    "task: end_effector",
                    "one target or several",
                    "an empty sequence",
                    "give EndEffectorTarget(frame, position) or leave end_effector out.",
                )
            )
        repeated = sorted({f for f in frames if frames.count(f) > 1})
        if repeated:
            raise ProblemDefinitionError(
                describe(
                    "task: end_effector",
                    "one target per frame",
                    f"frame '{repeated[0]}' {frames.count(repeated[0])} times",
                    "merge the targets of that frame into one.",
                )
            )
        for frame in frames:
            self.robot.tree.locate(frame)
        if self.momentum is not None and self.initial_base_twist is not None:
            raise ProblemDefinitionError(
                describe(
                    "task: momentum, initial_base_twist",
                    "at most one of the two (the twist determines the momentum)",
                    "both",
                    "give momentum=[...] (world axes) or initial_base_twist=[...], not both.",
                )
            )
        self.world_momentum  # noqa: B018 - validated now, with the task's own message

    # -- sizes and names -------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """Number of joints of the robot."""
        return self.robot.n_joints

    @property
    def joint_labels(self) -> tuple[str, ...]:
        """Joint names made into identifiers (used in state and control names)."""
        return tuple(_identifier(n) for n in self.robot.joint_names)

    @property
    def targets(self) -> tuple[EndEffectorTarget, ...]:
        """The end-effector targets, as a tuple (empty without one)."""
        if self.end_effector is None:
            return ()
        if isinstance(self.end_effector, tuple):  # a list was made a tuple on construction
            return self.end_effector
        return (self.end_effector,)  # type: ignore[return-value]

    @property
    def tracks_attitude(self) -> bool:
        """True when the state carries the base attitude (the task needs the base pose).

        A nonzero :attr:`world_momentum` needs it too: its base-axes value depends on it.
        """
        return (
            self.end_effector is not None
            or self.base_attitude_final is not None
            or self.max_base_rotation is not None
            or self.has_momentum
        )

    @property
    def world_momentum(self) -> np.ndarray:
        """The conserved total momentum ``[p; L_com]`` (k,), world axes (zero by default).

        ``momentum`` as given, or the momentum of ``initial_base_twist`` at ``t0``:
        ``diag(R0, R0) h(q0, qd0, twist0)`` with ``R0`` from ``base_attitude0``.
        """
        memo = self.__dict__.get("_world_momentum")
        if memo is None:
            memo = self._world_momentum_of_fields()
            memo.setflags(write=False)
            # A frozen dataclass: the memo goes into __dict__ directly, as for the phase.
            self.__dict__["_world_momentum"] = memo
        return memo

    def _world_momentum_of_fields(self) -> np.ndarray:
        robot = self.robot
        k = robot.twist_dim
        layout = "[p_x, p_y, L_z]" if robot.planar else "[p_x, p_y, p_z, L_x, L_y, L_z]"
        if self.initial_base_twist is not None:
            twist = _floats(self.initial_base_twist, "task: initial_base_twist", "a base twist")
            if twist.shape != (k,):
                raise ProblemDefinitionError(
                    describe(
                        "task: initial_base_twist",
                        f"{k} numbers "
                        + ("[v_x, v_y, w_z]" if robot.planar else "[v0 (3), w0 (3)]")
                        + " in the base frame (m/s, rad/s)",
                        twist.tolist(),
                        f"give {k} numbers"
                        + (" (a planar robot)." if robot.planar else " (a spatial robot)."),
                    )
                )
            q0, qd0 = self._vector(self.q0, "q0"), self._vector(self.qd0, "qd0")
            return robot.momentum_world(q0, qd0, twist, self._attitude0())
        if self.momentum is None:
            return np.zeros(k)
        value = _floats(self.momentum, "task: momentum", "a momentum")
        if value.shape != (k,):
            raise ProblemDefinitionError(
                describe(
                    "task: momentum",
                    f"{k} numbers {layout}: linear momentum (kg m/s) and angular momentum about "
                    "the system CoM (kg m^2/s), world axes",
                    value.tolist(),
                    f"give {k} numbers" + (" (a planar robot)." if robot.planar else "."),
                )
            )
        return value

    @property
    def has_momentum(self) -> bool:
        """True when the total momentum is not zero (the dynamics then take it)."""
        return bool(np.any(self.world_momentum != 0))

    @property
    def com_velocity(self) -> np.ndarray:
        """Velocity of the system CoM (world, m/s), ``p / M``: constant (zero by default)."""
        return self.world_momentum[: self.robot.position_dim] / self.robot.total_mass

    def _vector(self, value: ArrayLike | None, name: str, default: float = 0.0) -> np.ndarray:
        n = self.n_joints
        if value is None:
            return np.full(n, default)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ProblemDefinitionError(
                describe(f"task: {name}", f"{n} numbers", value, "give one number per joint.")
            ) from None
        if array.ndim == 0:
            array = np.full(n, float(array))
        if array.shape != (n,):
            raise ProblemDefinitionError(
                describe(
                    f"task: {name}",
                    f"{n} values (joints {list(self.robot.joint_names)})",
                    f"shape {array.shape}",
                    "give one number per joint, in joint order.",
                )
            )
        if np.any(np.isnan(array)):
            raise ProblemDefinitionError(describe(f"task: {name}", "numbers", value))
        return array

    @property
    def bound_sources(self) -> dict[str, str]:
        """Where each kind of bound comes from: ``"task"`` (given), ``"urdf"`` or ``"default"``.

        Keys ``joint_bounds``, ``rate_bounds``, ``torque_bounds``. ``"urdf"`` when the bound was
        not given and the robot's URDF limits bound at least one joint (the other joints keep
        the default); ``"default"`` when neither gave one.
        """
        return {
            name: "task" if getattr(self, name) is not None else self._bound_default(name)[1]
            for name in _BOUND_KINDS
        }

    def _bound_default(self, name: str) -> tuple[tuple[np.ndarray, np.ndarray], str]:
        """The bounds of kind ``name`` when not given, and ``"urdf"`` or ``"default"``."""
        limits = self.robot.joint_limits
        if name == "joint_bounds":
            urdf_lo, urdf_hi = limits.position
            open_lo = np.where(limits.continuous, -math.inf, -math.pi)
            open_hi = np.where(limits.continuous, math.inf, math.pi)
        else:
            magnitude = limits.velocity if name == "rate_bounds" else limits.effort
            urdf_lo, urdf_hi = -magnitude, magnitude
            open_lo, open_hi = np.full(self.n_joints, -math.inf), np.full(self.n_joints, math.inf)
        finite_lo, finite_hi = np.isfinite(urdf_lo), np.isfinite(urdf_hi)
        lower = np.where(finite_lo, urdf_lo, open_lo)
        upper = np.where(finite_hi, urdf_hi, open_hi)
        return (lower, upper), "urdf" if np.any(finite_lo | finite_hi) else "default"

    def _bounds(self, bounds: tuple | None, name: str) -> tuple[np.ndarray, np.ndarray]:
        if bounds is None:
            return self._bound_default(name)[0]
        try:
            lo, hi = bounds
        except (TypeError, ValueError):
            raise ProblemDefinitionError(
                describe(f"task: {name}", "a pair (lower, upper)", bounds, "e.g. (-1.0, 1.0).")
            ) from None
        for side, value in (("lower", lo), ("upper", hi)):
            if value is None:  # _vector would read None as zeros: torques fixed at 0
                raise ProblemDefinitionError(
                    describe(
                        f"task: {name} ({side})",
                        "a number or one number per joint",
                        None,
                        "use -math.inf or math.inf for an open side.",
                    )
                )
        lower, upper = self._vector(lo, f"{name} (lower)"), self._vector(hi, f"{name} (upper)")
        bad = np.nonzero(lower > upper)[0]
        if bad.size:
            j = int(bad[0])
            raise ProblemDefinitionError(
                describe(
                    f"task: {name} of joint '{self.robot.joint_names[j]}'",
                    "lower <= upper",
                    f"({lower[j]}, {upper[j]})",
                    "swap the two values.",
                )
            )
        return lower, upper

    # -- the optimal control problem ---------------------------------------------------------------

    def problem(self) -> Problem:
        """The optimal control problem of this task (one phase)."""
        return Problem(self.phase(), name=f"{self.robot.name}: {self.name}")

    def phase(self) -> Phase:
        """The phase: states ``q, qd`` (and base attitude), controls ``tau``, cost, targets.

        Built once per task and then returned again: a Phase is immutable, and building it
        runs the inverse kinematics of the guess (about 0.8 s on a 6-joint arm) and keys the
        caches of node derivatives and compiled code, which the same object then finds.
        """
        built = self.__dict__.get("_built_phase")
        if built is None:
            built = self._build_phase()
            # A frozen dataclass: the memo goes into __dict__ directly, as functools does.
            self.__dict__["_built_phase"] = built
        return built

    def __getstate__(self) -> dict[str, Any]:
        # The memo holds CasADi Functions and closures: rebuilt where the task is unpickled.
        return {
            k: v for k, v in self.__dict__.items() if k not in ("_built_phase", "_phase_arguments")
        }

    def _build_phase(self) -> Phase:
        robot, n = self.robot, self.n_joints
        q0 = self._vector(self.q0, "q0")
        qf = None if self.qf is None else self._vector(self.qf, "qf")
        qd0 = self._vector(self.qd0, "qd0")
        qdf = self._vector(self.qdf, "qdf")
        q_lo, q_hi = self._bounds(self.joint_bounds, "joint_bounds")
        r_lo, r_hi = self._bounds(self.rate_bounds, "rate_bounds")
        u_lo, u_hi = self._bounds(self.torque_bounds, "torque_bounds")
        labels = self.joint_labels
        for j in range(n):
            for what, value, lo, hi in (
                ("q0", q0[j], q_lo[j], q_hi[j]),
                ("qd0", qd0[j], r_lo[j], r_hi[j]),
                ("qdf", qdf[j], r_lo[j], r_hi[j]),
            ) + ((("qf", qf[j], q_lo[j], q_hi[j]),) if qf is not None else ()):
                if not lo <= value <= hi:
                    raise ProblemDefinitionError(
                        describe(
                            f"task: {what} of joint '{robot.joint_names[j]}'",
                            f"a value within its bounds [{lo:g}, {hi:g}]",
                            float(value),
                            "change the target or widen the bounds.",
                        )
                    )
        states = [
            State(
                f"q_{labels[j]}",
                bounds=(q_lo[j], q_hi[j]),
                initial=q0[j],
                final=None if qf is None else qf[j],
            )
            for j in range(n)
        ] + [
            State(f"qd_{labels[j]}", bounds=(r_lo[j], r_hi[j]), initial=qd0[j], final=qdf[j])
            for j in range(n)
        ]
        att0 = self._attitude0()
        if self.tracks_attitude:
            if robot.planar:
                states.append(State("theta0", initial=float(att0[0])))
            else:
                names = ("e0_x", "e0_y", "e0_z", "n0")
                # No bounds: |e_i| <= 1 holds by unit norm, and the scalar part starts at its
                # bound n0 = 1 for the identity attitude, where a bound would stall IPOPT's
                # interior point (measured: 200 iterations with the bound, 20 without).
                states += [
                    State(name, initial=float(att0[i]), scale=1.0, shift=0.0)
                    for i, name in enumerate(names)
                ]
        controls = [Control(f"tau_{labels[j]}", bounds=(u_lo[j], u_hi[j])) for j in range(n)]
        dynamics, omega_of = self._reduced_dynamics()
        w = self.weights
        lagrange = {}
        if w.effort:
            lagrange["effort"] = lambda t, x, u, p: w.effort * ca.sumsqr(u)
        if w.base:
            lagrange["base"] = lambda t, x, u, p: w.base * ca.sumsqr(omega_of(x))
        boundary, path = self._targets(att0)
        guess = self._guess(q0, qf, qd0, qdf, att0)
        if self.formulation == "inverse-dynamics":
            controls += self._inverse_dynamics_controls()
            dynamics, omega_of_u, residuals = self._inverse_dynamics_formulation()
            path = [*path, *residuals]
            if w.effort:
                lagrange["effort"] = lambda t, x, u, p: w.effort * ca.sumsqr(u[0:n])
            if w.base:
                lagrange["base"] = lambda t, x, u, p: w.base * ca.sumsqr(omega_of_u(u))
            guess = self._inverse_dynamics_guess(guess, controls)
        mayer = (lambda t0, x0, tf, xf, p: w.time * (tf - t0)) if w.time else None
        arguments: dict[str, Any] = {
            "states": states,
            "controls": controls,
            "t0": self.t0,
            "tf": self.tf,
            "lagrange": lagrange or None,
            "mayer": mayer,
            "boundary_constraints": boundary,
            "path_constraints": [*path, *self.path_constraints],
            "guess": guess,
        }
        # What simulation_problem needs to build the same phase with the forward dynamics.
        self.__dict__["_phase_arguments"] = arguments
        return Phase(self.name, dynamics=dynamics, **arguments)

    def _reduced_dynamics(self):
        """``(dynamics(t, x, u, p), omega_of(x))``: ``qdd`` from the forward dynamics."""
        if self.has_momentum:
            return self._momentum_dynamics()
        robot, n = self.robot, self.n_joints
        attitude_rate = robot.functions.attitude_derivative
        tracks = self.tracks_attitude
        accelerations = robot.functions.joint_accelerations
        zero_omega = robot.functions.base_angular_velocity

        def omega_of(x):
            return zero_omega(x[0:n], x[n : 2 * n])

        def dynamics(t, x, u, p):
            q, qd = x[0:n], x[n : 2 * n]
            rates = [qd, accelerations(q, qd, u)]
            if tracks:
                rates.append(attitude_rate(x[2 * n :], zero_omega(q, qd)))
            return ca.vertcat(*rates)

        return dynamics, omega_of

    # -- the inverse-dynamics formulation --------------------------------------------------------

    def _twist_labels(self) -> tuple[str, ...]:
        return ("x", "y", "wz") if self.robot.planar else ("x", "y", "z", "wx", "wy", "wz")

    def _inverse_dynamics_controls(self) -> list[Control]:
        """The extra controls of ``"inverse-dynamics"``: ``qdd``, ``V0``, ``A0`` (unbounded)."""
        labels, twist = self.joint_labels, self._twist_labels()
        return (
            [Control(f"qdd_{label}") for label in labels]
            + [Control(f"V0_{axis}") for axis in twist]
            + [Control(f"A0_{axis}") for axis in twist]
        )

    def _inverse_dynamics_formulation(self):
        """``(dynamics, omega_of(u), [rnea, momentum])`` of the ``"inverse-dynamics"`` form.

        The controls are ``u = [tau (n); qdd (n); V0 (k); A0 (k)]``. The state derivative
        integrates ``qdd`` and the attitude rate of ``V0``; the path constraints make ``qdd``,
        ``V0`` and ``A0`` the free-floating motion under ``tau``: the floating-base RNEA gives
        a zero base wrench and the joint forces ``tau``, and ``V0`` carries the task's momentum.
        """
        robot, n, k = self.robot, self.n_joints, self.robot.twist_dim
        functions = robot.functions
        rnea, momentum = functions.inverse_dynamics, functions.momentum
        attitude_rate = functions.attitude_derivative
        tracks, planar = self.tracks_attitude, robot.planar
        in_base = functions.base_momentum
        h_world = ca.DM(self.world_momentum) if self.has_momentum else None

        def omega_of_u(u):
            twist = u[2 * n : 2 * n + k]
            return twist[2:3] if planar else twist[3:6]

        def dynamics(t, x, u, p):
            rates = [x[n : 2 * n], u[n : 2 * n]]
            if tracks:
                rates.append(attitude_rate(x[2 * n :], omega_of_u(u)))
            return ca.vertcat(*rates)

        def rnea_residual(t, x, u, p):
            q, qd = x[0:n], x[n : 2 * n]
            tau, qdd = u[0:n], u[n : 2 * n]
            twist, acceleration = u[2 * n : 2 * n + k], u[2 * n + k : 2 * n + 2 * k]
            forces = rnea(q, qd, qdd, twist, acceleration)
            return forces - ca.vertcat(ca.DM.zeros(k, 1), tau)

        def momentum_residual(t, x, u, p):
            h = momentum(x[0:n], x[n : 2 * n], u[2 * n : 2 * n + k])
            return h if h_world is None else h - in_base(x[2 * n :], h_world)

        residuals = [
            PathConstraint("rnea", rnea_residual),
            PathConstraint("momentum", momentum_residual),
        ]
        return dynamics, omega_of_u, residuals

    def _inverse_dynamics_guess(self, guess: Guess, controls: Sequence[Control]) -> Guess:
        """The guess of ``"reduced"`` with ``qdd``, ``V0`` and ``A0`` consistent with it.

        ``qdd``: for ``guess="min-jerk"`` the quintic's own accelerations (at its
        :data:`GUESS_SAMPLES` times), for ``"linear"`` finite differences of the guessed rates
        (``numpy.gradient``); ``V0``: the
        base twist of the task's momentum (:meth:`FreeFloatingRobot.base_twist`); ``A0``: the
        solution of the RNEA's zero-base-wrench rows, ``M_bb A0 = -f_b(q, qd, qdd, V0, 0)``.
        ``tau`` keeps the reduced guess's values (the neutral value when it has none).
        """
        robot, n, k = self.robot, self.n_joints, self.robot.twist_dim
        functions = robot.functions
        times, x = np.asarray(guess.time, dtype=float), np.asarray(guess.states, dtype=float)
        m = times.size
        q, qd = x[:, 0:n], x[:, n : 2 * n]
        if guess.controls is None:
            tau = np.tile([midpoint_guess(c.bounds) for c in controls[:n]], (m, 1))
        else:
            tau = np.asarray(guess.controls, dtype=float)
        h = None
        if self.has_momentum:
            h = functions.base_momentum.map(m)(
                x[:, 2 * n : 2 * n + robot.attitude_dim].T,
                np.tile(self.world_momentum[:, None], (1, m)),
            )
            twist = np.asarray(functions.base_twist_with_momentum.map(m)(q.T, qd.T, h)).T
        else:
            twist = np.asarray(functions.base_twist.map(m)(q.T, qd.T)).T
        # The guess path's own accelerations (measured on the 7-DOF reach: 12 NLPs, 89 s; the
        # forward dynamics under the guessed torques instead: 15 NLPs, 111 s, the same J).
        if self.guess == "min-jerk":
            q0, qd0 = self._vector(self.q0, "q0"), self._vector(self.qd0, "qd0")
            ends = np.stack([q0, q[-1], qd0, self._vector(self.qdf, "qdf")])
            qdd = _Quintic(self.t0, times[-1] - self.t0, ends).evaluate(times)[2]
        else:
            qdd = np.gradient(qd, times, axis=0, edge_order=1)
        free = np.asarray(
            functions.inverse_dynamics.map(m)(q.T, qd.T, qdd.T, twist.T, np.zeros((k, m)))
        ).T[:, :k]
        mass = np.asarray(functions.mass_matrix.map(m)(q.T)).reshape(k + n, m, k + n)
        acceleration = np.stack([np.linalg.solve(mass[:k, i, :k], -free[i]) for i in range(m)])
        return Guess(
            time=times,
            states=x,
            controls=np.hstack([tau, qdd, twist, acceleration]),
            parameters=guess.parameters,
        )

    def simulation_problem(self) -> Problem:
        """The task's problem with the forward dynamics, for simulating any formulation's result.

        Same phase (states, controls, costs, constraints), its dynamics always those of
        ``"reduced"`` (``qdd = joint_accelerations(q, qd, tau)``, ``tau`` the first ``n``
        controls; the attitude from the momentum-consistent base twist), so that
        :func:`freefloat.verify.simulate` integrates the physics under the interpolated
        torques: ``simulate(result.solution, task.simulation_problem())``. For
        ``"reduced"`` it is :meth:`problem`.
        """
        if self.formulation == "reduced":
            return self.problem()
        self.phase()
        n = self.n_joints
        reduced, _ = self._reduced_dynamics()

        def dynamics(t, x, u, p):
            return reduced(t, x, u[0:n], p)

        phase = Phase(self.name, dynamics=dynamics, **self.__dict__["_phase_arguments"])
        return Problem(phase, name=f"{self.robot.name}: {self.name} (forward dynamics)")

    def _momentum_dynamics(self):
        """``(dynamics(t, x, u, p), omega_of(x))`` under the task's nonzero world momentum.

        The momentum enters in base axes, rotated by the attitude state (a quaternion need not
        have unit norm here: the rotation normalises it), so the base kinematics follow it.
        """
        robot, n = self.robot, self.n_joints
        functions = robot.functions
        accelerations = functions.joint_accelerations_with_momentum
        omega_with = functions.base_angular_velocity_with_momentum
        in_base = functions.base_momentum
        attitude_rate = functions.attitude_derivative
        h_world = ca.DM(self.world_momentum)

        def omega_of(x):
            return omega_with(x[0:n], x[n : 2 * n], in_base(x[2 * n :], h_world))

        def dynamics(t, x, u, p):
            q, qd, attitude = x[0:n], x[n : 2 * n], x[2 * n :]
            h = in_base(attitude, h_world)
            return ca.vertcat(
                qd, accelerations(q, qd, u, h), attitude_rate(attitude, omega_with(q, qd, h))
            )

        return dynamics, omega_of

    def _attitude0(self) -> np.ndarray:
        if self.robot.planar:
            value = 0.0 if self.base_attitude0 is None else self.base_attitude0
            angle = _floats(value, "task: base_attitude0", "the base angle about z (rad)")
            if angle.size != 1:  # [1, 2, 3] was cut to its first entry
                raise ProblemDefinitionError(
                    describe(
                        "task: base_attitude0",
                        "one angle about z (planar robot), rad",
                        angle.tolist(),
                        "give a single number.",
                    )
                )
            return angle
        if self.base_attitude0 is None:
            return np.array([0.0, 0.0, 0.0, 1.0])
        quat = _floats(self.base_attitude0, "task: base_attitude0", "a unit quaternion")
        if quat.shape != (4,) or not math.isclose(float(np.linalg.norm(quat)), 1.0, rel_tol=1e-9):
            raise ProblemDefinitionError(
                describe(
                    "task: base_attitude0",
                    "a unit quaternion [e_x, e_y, e_z, n]",
                    quat.tolist(),
                    "normalise it.",
                )
            )
        return quat

    def _targets(self, att0: np.ndarray) -> tuple[list[BoundaryConstraint], list[PathConstraint]]:
        robot, n = self.robot, self.n_joints
        boundary: list[BoundaryConstraint] = []
        path: list[PathConstraint] = []

        def unit(attitude):
            return _unit_attitude(attitude, robot.planar)

        for i, target in enumerate(self.targets):
            where = "task: end_effector" + (f"[{i}]" if len(self.targets) > 1 else "")
            # One target keeps the plain names; several are told apart by their frame.
            suffix = f"_{_identifier(target.frame)}" if len(self.targets) > 1 else ""
            position = _floats(target.position, f"{where}.position", "coordinates")
            if position.shape != (robot.position_dim,):
                raise ProblemDefinitionError(
                    describe(
                        f"{where}.position",
                        f"{robot.position_dim} coordinates (world frame, m)",
                        f"shape {position.shape}",
                        "give x, y" + ("" if robot.planar else ", z") + ".",
                    )
                )
            boundary.append(
                BoundaryConstraint(
                    f"end_effector_position{suffix}", self._position_residual(target, position)
                )
            )
            if target.orientation is not None:
                boundary.append(self._orientation_constraint(target, where, suffix))
        if self.base_attitude_final is not None:
            final = _floats(
                self.base_attitude_final, "task: base_attitude_final", "a base attitude"
            )
            if final.shape != (robot.attitude_dim,):
                raise ProblemDefinitionError(
                    describe(
                        "task: base_attitude_final",
                        "an angle (planar)" if robot.planar else "a quaternion [e_x, e_y, e_z, n]",
                        final.tolist(),
                        "give the base attitude to reach at tf.",
                    )
                )
            if robot.planar:
                boundary.append(
                    BoundaryConstraint(
                        "base_attitude_final", lambda t0, x0, tf, xf, p: xf[2 * n] - final[0], 0.0
                    )
                )
            else:
                # q and -q are the same attitude: require |<q, q_target>| = 1.
                boundary.append(
                    BoundaryConstraint(
                        "base_attitude_final",
                        lambda t0, x0, tf, xf, p: ca.dot(unit(xf[2 * n :]), final) ** 2,
                        1.0,
                    )
                )
        if self.max_base_rotation is not None:
            limit = float(self.max_base_rotation)
            if not 0 < limit <= math.pi:
                raise ProblemDefinitionError(
                    describe(
                        "task: max_base_rotation", "an angle in (0, pi] rad", limit, "e.g. 0.1."
                    )
                )
            if robot.planar:
                path.append(
                    PathConstraint(
                        "base_rotation",
                        lambda t, x, u, p: x[2 * n] - float(att0[0]),
                        (-limit, limit),
                    )
                )
                # Path constraints hold at the collocation nodes only, and the final state
                # point is not a node (Radau: tau = +1 is not collocated; Gauss: neither end
                # is): bound the final attitude too, or it may leave the bound (measured on
                # the seed robot with max_base_rotation = 0.3: -0.346 at tf).
                boundary.append(
                    BoundaryConstraint(
                        "base_rotation_final",
                        lambda t0, x0, tf, xf, p: xf[2 * n] - float(att0[0]),
                        (-limit, limit),
                    )
                )
            else:
                # Rotation angle phi from the initial attitude: <q, q0>^2 = cos^2(phi / 2).
                floor = math.cos(limit / 2) ** 2
                path.append(
                    PathConstraint(
                        "base_rotation",
                        lambda t, x, u, p: ca.dot(unit(x[2 * n :]), att0) ** 2,
                        (floor, 1.0),
                    )
                )
                boundary.append(  # at tf too (not a collocation node), as in the planar case
                    BoundaryConstraint(
                        "base_rotation_final",
                        lambda t0, x0, tf, xf, p: ca.dot(unit(xf[2 * n :]), att0) ** 2,
                        (floor, 1.0),
                    )
                )
        return boundary, path

    def _position_residual(self, target: EndEffectorTarget, position: np.ndarray):
        """``(t0, x0, tf, xf, p) -> frame position at tf - target`` (world frame, m).

        The system CoM is the origin at ``t0`` and moves at :attr:`com_velocity` (zero unless
        the task has a linear momentum).
        """
        robot, n = self.robot, self.n_joints
        base_position = robot.functions.base_position
        frame_position = robot.functions.frame_position(target.frame)
        com = np.zeros(robot.position_dim)
        drift = self.com_velocity

        def end_position(t0, x0, tf, xf, p):
            q, att = xf[0:n], _unit_attitude(xf[2 * n :], robot.planar)
            com_tf = com + drift * (tf - t0) if np.any(drift) else com
            return frame_position(q, base_position(q, att, com_tf), att) - position

        return end_position

    def _orientation_constraint(
        self, target: EndEffectorTarget, where: str = "task: end_effector", suffix: str = ""
    ) -> BoundaryConstraint:
        robot, n = self.robot, self.n_joints
        orientation = robot.functions.frame_orientation(target.frame)
        if robot.planar:
            angles = _floats(target.orientation, f"{where}.orientation", "an angle")
            if angles.size != 1:  # a matrix was cut to its first entry
                raise ProblemDefinitionError(
                    describe(
                        f"{where}.orientation",
                        "the frame's angle about z (planar robot), rad",
                        angles.tolist(),
                        "give a single number.",
                    )
                )
            angle = float(angles[0])
            return BoundaryConstraint(
                f"end_effector_orientation{suffix}",
                lambda t0, x0, tf, xf, p: ca.sin(orientation(xf[0:n], xf[2 * n :]) - angle),
                0.0,
            )
        wanted = _floats(target.orientation, f"{where}.orientation", "a matrix", flat=False)
        if wanted.shape != (3, 3) or not np.allclose(wanted.T @ wanted, np.eye(3), atol=1e-9):
            raise ProblemDefinitionError(
                describe(
                    f"{where}.orientation",
                    "a 3x3 rotation matrix (world axes)",
                    np.asarray(wanted).tolist(),
                    "give an orthonormal matrix with determinant +1.",
                )
            )

        def misalignment(t0, x0, tf, xf, p):
            # trace(R_target^T R) = 3 exactly when the two rotations agree.
            attitude = _unit_attitude(xf[2 * n :], robot.planar)
            return ca.trace(ca.mtimes(wanted.T, orientation(xf[0:n], attitude)))

        return BoundaryConstraint(f"end_effector_orientation{suffix}", misalignment, 3.0)

    def _guess(
        self,
        q0: np.ndarray,
        qf: np.ndarray | None,
        qd0: np.ndarray,
        qdf: np.ndarray,
        att0: np.ndarray,
    ) -> Guess:
        """The first NLP's starting point, of the kind ``self.guess`` names."""
        tf = self._guess_final_time()
        target = self._reaching_configuration(q0) if qf is None else qf
        if self.guess == "linear":
            return self._linear_guess(q0, target, att0, tf)
        return self._min_jerk_guess(q0, target, qd0, qdf, att0, tf)

    def _guess_final_time(self) -> float:
        """``tf`` if fixed; if free, 10 s moved into its bounds."""
        # A number or a pair of numbers: checked by _check_times (numpy scalars included).
        given: Any = self.tf
        lo, hi = (float(given), float(given)) if _is_real(given) else (float(v) for v in given)
        tf = lo if lo == hi else min(max(10.0, lo), hi)
        if not tf > self.t0:  # else the guess's times decrease, a message about no user input
            raise ProblemDefinitionError(
                describe(
                    "task: tf", f"a final time after t0 = {self.t0}", self.tf, "e.g. tf = 5.0."
                )
            )
        return tf

    def _linear_guess(
        self, q0: np.ndarray, target: np.ndarray, att0: np.ndarray, tf: float
    ) -> Guess:
        """Rest to rest along a straight joint-space line, with 1.5 x the mean rate at mid-time.

        The base attitude stays at its initial value and the torques are left to the phase's
        neutral default: cheap, but inconsistent with the dynamics. Under a nonzero momentum,
        which turns the base even with the joints at rest, the attitude is integrated along the
        piecewise-linear joint guess instead (:func:`_attitude_along`).
        """
        rest = np.zeros(self.n_joints)
        mean_rate = (target - q0) / max(tf - self.t0, 1e-9)
        r_lo, r_hi = self._bounds(self.rate_bounds, "rate_bounds")
        mid_rate = np.clip(1.5 * mean_rate, r_lo, r_hi)
        times = [self.t0, self.t0 + 0.5 * (tf - self.t0), tf]
        rows = [
            np.concatenate([q0, rest]),
            np.concatenate([0.5 * (q0 + target), mid_rate]),
            np.concatenate([target, rest]),
        ]
        if self.has_momentum:
            path = _PiecewiseLinear(np.array(times), np.array(rows))
            attitude = _attitude_along(self.robot, path, np.array(times), att0, self.world_momentum)
            rows = [np.concatenate([r, a]) for r, a in zip(rows, attitude, strict=True)]
        elif self.tracks_attitude:
            rows = [np.concatenate([r, att0]) for r in rows]
        return Guess(time=times, states=np.array(rows))

    def _min_jerk_guess(
        self,
        q0: np.ndarray,
        target: np.ndarray,
        qd0: np.ndarray,
        qdf: np.ndarray,
        att0: np.ndarray,
        tf: float,
    ) -> Guess:
        """Joints on the minimum-jerk quintic, torques and base attitude that go with it.

        States, torques and attitude all come from one path, so the guess satisfies the
        dynamics up to the clipping into bounds: IPOPT starts near a feasible point instead of
        repairing defects first. The path may exceed a rate bound; it is kept whole (a consistent
        guess) and only the sampled values are clipped, as the transcription clips every guess.
        """
        path = _Quintic(self.t0, tf - self.t0, np.stack([q0, target, qd0, qdf]))
        times = np.linspace(self.t0, tf, GUESS_SAMPLES)
        q, qd, qdd = path.evaluate(times)
        momentum = self.world_momentum if self.has_momentum else None
        attitude = None
        if self.tracks_attitude:
            attitude = _attitude_along(self.robot, path, times, att0, momentum)
        if momentum is None:
            tau = _inverse_dynamics(self.robot, q, qd, qdd)
        else:  # the base-axes momentum along the path needs the attitude along it
            assert attitude is not None
            tau = _inverse_dynamics(self.robot, q, qd, qdd, momentum, attitude)
        columns = [
            np.clip(q, *self._bounds(self.joint_bounds, "joint_bounds")),
            np.clip(qd, *self._bounds(self.rate_bounds, "rate_bounds")),
        ]
        if attitude is not None:
            columns.append(attitude)
        controls = np.clip(tau, *self._bounds(self.torque_bounds, "torque_bounds"))
        return Guess(time=times, states=np.hstack(columns), controls=controls)

    def _reaching_configuration(self, q0: np.ndarray) -> np.ndarray:
        """Joint positions that put the end effector on its target: the guess of ``q(tf)``.

        A damped least-squares inverse kinematics from ``q0``, with the base attitude held at its
        initial value and the base placed by the fixed system CoM (the base rotates during the
        motion, so this is a guess, not a solution). Joint bounds are respected.
        """
        from scipy.optimize import least_squares

        assert self.targets
        robot = self.robot
        wanted = [
            (robot.functions.frame_position(t.frame), np.asarray(t.position, float).reshape(-1))
            for t in self.targets
        ]
        base = robot.functions.base_position
        att = self._attitude0()
        # Where the CoM is at the guessed final time (it drifts under a linear momentum).
        com = np.zeros(robot.position_dim) + self.com_velocity * (
            self._guess_final_time() - self.t0
        )
        lo, hi = self._bounds(self.joint_bounds, "joint_bounds")

        def residual(q: np.ndarray) -> np.ndarray:
            base_at = base(q, att, com)
            misses = [np.asarray(f(q, base_at, att)).ravel() - p for f, p in wanted]
            # A small pull towards q0 keeps the redundant joints near where they start.
            return np.concatenate([*misses, 1e-3 * (q - q0)])

        start = np.clip(q0, lo + 1e-9, hi - 1e-9)
        fit = least_squares(residual, start, bounds=(lo, hi), xtol=1e-10, max_nfev=200)
        return np.asarray(fit.x, dtype=float)

    # -- results -----------------------------------------------------------------------------------

    def cost_terms(self, solution) -> CostTerms:
        """``J1 = tf - t0``, ``J2 = int u^T u``, ``J3 = int w0^T w0`` of a solution's phase.

        The integrals use the solution's own quadrature (the one its objective was built with).
        """
        phase = solution.phase(0)
        disc = phase.discretisation
        x = phase.states[disc.node_state_points]
        weights = np.asarray(disc.quadrature.sum(axis=0)).ravel() * (phase.tf - phase.t0)
        omega = base_angular_velocities(self, x)
        return CostTerms(
            J1=float(phase.tf - phase.t0),
            J2=float(weights @ np.sum(phase.controls[:, : self.n_joints] ** 2, axis=1)),
            J3=float(weights @ np.sum(omega**2, axis=0)),
        )


_HERMITE = np.array(
    [
        [1.0, 0.0, 0.0, -10.0, 15.0, -6.0],  # value 1 at s = 0
        [0.0, 0.0, 0.0, 10.0, -15.0, 6.0],  # value 1 at s = 1: the minimum-jerk profile
        [0.0, 1.0, 0.0, -6.0, 8.0, -3.0],  # slope 1 at s = 0
        [0.0, 0.0, 0.0, -4.0, 7.0, -3.0],  # slope 1 at s = 1
    ]
)
"""Quintic Hermite bases on ``s`` in ``[0, 1]`` with zero second derivative at both ends (each
basis is 1 in its own end value or slope, 0 in the other three), in increasing powers of ``s``.
"""


@dataclass(frozen=True)
class _Quintic:
    """The quintic joint path with given end positions and rates and zero end accelerations.

    Rest to rest it is the minimum-jerk path ``q0 + (qf - q0)(10 s^3 - 15 s^4 + 6 s^5)`` of
    Flash & Hogan (J. Neurosci. 5(7), 1985), ``s = (t - t0) / duration``. Evaluated as a sum of
    the :data:`_HERMITE` bases weighted by the end values, whose integer coefficients make the
    positions and rates at both ends exactly the given ones (no rounding of ``q0 + (qf - q0)``).

    Attributes
    ----------
    t0, duration : float
        Start and length of the path (s).
    ends : ndarray, shape (4, n)
        ``q0, qf, qd0, qdf``.
    """

    t0: float
    duration: float
    ends: np.ndarray

    def evaluate(self, times: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, rates and accelerations at ``times``.

        Each is ``(len(times), n)``, or ``(n,)`` for a single time.
        """
        s = (np.asarray(times, dtype=float) - self.t0) / self.duration
        T = self.duration
        derivatives = []
        for order in range(3):  # d^k/dt^k = T^-k d^k/ds^k; the slopes carry a factor T
            bases = polynomial.polyval(s, polynomial.polyder(_HERMITE.T, order))
            scale = np.array([T**-order, T**-order, T ** (1 - order), T ** (1 - order)])
            derivatives.append(bases.T @ (scale[:, None] * self.ends))
        q, qd, qdd = derivatives
        return q, qd, qdd


@dataclass(frozen=True)
class _PiecewiseLinear:
    """The ``"linear"`` guess as a joint path: ``q`` and ``qd`` interpolated linearly.

    Attributes
    ----------
    times : ndarray (m,)
    rows : ndarray (m, >= 2 n)
        ``[q, qd]`` at ``times`` (more columns are ignored).
    """

    times: np.ndarray
    rows: np.ndarray

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, None]:
        """``q``, ``qd`` at one time (and no acceleration: the path is only piecewise smooth)."""
        n = self.rows.shape[1] // 2
        values = np.array([np.interp(t, self.times, column) for column in self.rows.T])
        return values[:n], values[n : 2 * n], None


def base_angular_velocities(task: PointToPoint, x: np.ndarray) -> np.ndarray:
    """Base angular velocity (k_w, m) at ``m`` rows of states ``x`` of ``task``, base frame.

    Under the task's momentum: zero, or its world momentum seen in base axes through the
    attitude the states carry (columns ``2 n:``). Shared by :meth:`PointToPoint.cost_terms`
    and :func:`freefloat.verify.base_motion`, so both see the base motion of the dynamics.
    """
    robot, n = task.robot, task.n_joints
    functions = robot.functions
    m = x.shape[0]
    q, qd = x[:, :n].T, x[:, n : 2 * n].T
    if not task.has_momentum:
        return np.asarray(functions.base_angular_velocity.map(m)(q, qd))
    attitude = x[:, 2 * n : 2 * n + robot.attitude_dim].T
    h = functions.base_momentum.map(m)(attitude, np.tile(task.world_momentum[:, None], (1, m)))
    return np.asarray(functions.base_angular_velocity_with_momentum.map(m)(q, qd, h))


def _inverse_dynamics(
    robot: FreeFloatingRobot,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    momentum: np.ndarray | None = None,
    attitude: np.ndarray | None = None,
) -> np.ndarray:
    """``tau = H*(q) qdd + c*(q, qd)`` at each row of ``(m, n)`` samples.

    The torques that drive the joints along the samples under zero total momentum: the reduced
    dynamics of ``robot.joint_accelerations``, inverted. With a world ``momentum`` (k,) and the
    base ``attitude`` (m, attitude_dim) at the samples, the bias term is that of the momentum
    in base axes: ``qdd`` is affine in ``tau`` with slope ``H*^-1`` whatever the momentum, so
    ``tau = H* (qdd - qdd(q, qd, 0, h))``.
    """
    m, n = q.shape
    functions = robot.functions
    # map(m) puts the m matrices side by side: column k n + j is column j of sample k.
    inertia = functions.generalized_inertia.map(m)(q.T).full().reshape(n, m, n)
    if momentum is None:
        coriolis = functions.reduced_coriolis.map(m)(q.T, qd.T).full()
        return np.einsum("ikj,kj->ki", inertia, qdd) + coriolis.T
    assert attitude is not None
    h = functions.base_momentum.map(m)(attitude.T, np.tile(momentum[:, None], (1, m)))
    drift = functions.joint_accelerations_with_momentum.map(m)(q.T, qd.T, np.zeros((n, m)), h)
    return np.einsum("ikj,kj->ki", inertia, qdd - np.asarray(drift).T)


def _attitude_along(
    robot: FreeFloatingRobot,
    path: _Quintic | _PiecewiseLinear,
    times: np.ndarray,
    att0: np.ndarray,
    momentum: np.ndarray | None = None,
) -> np.ndarray:
    """The base attitude at ``times`` ``(m, attitude_dim)`` while the joints follow ``path``.

    With zero total momentum the base angular velocity is a function of ``(q, qd)``, so the
    attitude is the integral of ``attitude_derivative(att, omega0(q, qd))`` from ``att0``
    (scipy ``solve_ivp``, RK45, ``rtol = 1e-8``). With a world ``momentum`` (k,) it is
    ``omega0(q, qd, h(att))``, ``h(att)`` that momentum in base axes, as in the task's dynamics.
    Quaternions are renormalised (the integrator keeps the unit norm only to its tolerance);
    the planar angle is kept unwrapped, as the state is.
    """
    from scipy.integrate import solve_ivp

    attitude_rate = robot.functions.attitude_derivative
    if momentum is None:
        zero_omega = robot.functions.base_angular_velocity

        def omega_of(q: np.ndarray, qd: np.ndarray, attitude: np.ndarray):
            return zero_omega(q, qd)
    else:
        omega_with = robot.functions.base_angular_velocity_with_momentum
        in_base = robot.functions.base_momentum

        def omega_of(q: np.ndarray, qd: np.ndarray, attitude: np.ndarray):
            return omega_with(q, qd, in_base(attitude, momentum))

    def rate(t: float, attitude: np.ndarray) -> np.ndarray:
        q, qd, _ = path.evaluate(t)
        return attitude_rate(attitude, omega_of(q, qd, attitude)).full().ravel()

    span = (float(times[0]), float(times[-1]))
    fit = solve_ivp(rate, span, att0, t_eval=times, rtol=1e-8, atol=1e-10)
    if not fit.success:  # a guess only: fall back to the constant attitude of "linear"
        return np.tile(att0, (len(times), 1))
    attitude = fit.y.T
    if not robot.planar:
        attitude = attitude / np.linalg.norm(attitude, axis=1, keepdims=True)
    return attitude


def _unit_attitude(attitude, planar: bool):
    """The base attitude a target sees: the state's quaternion scaled to unit norm.

    The attitude ODE keeps the quaternion's norm only up to the discretisation error, so every
    target reads the normalised value rather than constraining the norm. A constraint
    ``|quat(tf)| = 1`` would instead ask the discretisation error to vanish in one direction, an
    artificial and very nonlinear condition on the joint motion: on the 7-DOF reach it made the
    first NLP take 509 iterations and end only "acceptable"; with the normalised attitude it
    takes 42 and ends optimal. A planar attitude (an angle) is returned as it is.
    """
    return attitude if planar else attitude / ca.norm_2(attitude)


def _identifier(name: str) -> str:
    text = re.sub(r"\W", "_", name)
    return text if text and not text[0].isdigit() else f"j_{text}"
