"""A free-tumbling rigid target (a defunct satellite, a rocket body) and its torque-free motion.

The target is one rigid body with no force or torque on it: its centre of mass moves on a
straight line at constant velocity and its attitude follows Euler's equations with zero torque,

    I w_dot + w x (I w) = 0,          quat_dot = 1/2 quat (x) [w; 0],

with ``w`` the angular velocity **in the body frame** and ``I`` the inertia about the CoM in body
axes (Goldstein, Poole & Safko, *Classical Mechanics*, 3rd ed., 2002, §5.5; the
quaternion kinematics are those of :mod:`freefloat.models.quaternion`: scalar last, body to
world). A grapple point and a grasp axis are fixed in the body frame; a capture task reaches
for them.

State layout (``x``, 13 entries; the attitude part alone is ``x[3:7], x[10:13]``, 7 entries)::

    x = [r (3), quat (4), v (3), w (3)]

``r`` the CoM position (world, m), ``quat`` ``[e_x, e_y, e_z, n]`` (body to world), ``v`` the CoM
velocity (world, m/s), ``w`` the angular velocity (body frame, rad/s).

The same equations are given three ways: :meth:`TargetBody.state_derivative` and
:meth:`TargetBody.attitude_derivative` on CasADi types (``DM``, ``SX``, ``MX``) to inline as extra
OCP states, ``target.functions`` as cached CasADi Functions, and :meth:`TargetBody.trajectory` /
:meth:`TargetBody.state_at` numerically (scipy ``solve_ivp``, DOP853, ``rtol = 1e-12``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from freefloat._core.errors import ModelError, describe
from freefloat.models.quaternion import quaternion_derivative, quaternion_to_rotation
from freefloat.models.spatial import AnyExpr

STATE_SIZE = 13
"""Entries of the full target state ``[r, quat, v, w]``."""

ATTITUDE_STATE_SIZE = 7
"""Entries of the rotational state ``[quat, w]``."""

RTOL = 1e-12
"""Relative tolerance of the numeric trajectory (``atol`` is ``1e-14``, rad/s and unit-free)."""

_SYMMETRY_RTOL = 1e-9  # the same rounding allowance as Body's inertia check
_UNIT_RTOL = 1e-9  # the same as a task's base_attitude0


def _vector(value: object, where: str, size: int, what: str, fix: str) -> np.ndarray:
    """``value`` as ``size`` finite floats, or a ModelError naming ``where``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(describe(where, f"{size} numbers ({what})", value, fix)) from None
    if array.shape != (size,):
        raise ModelError(describe(where, f"{size} numbers ({what})", f"shape {array.shape}", fix))
    if not np.all(np.isfinite(array)):
        raise ModelError(describe(where, "finite numbers", array.tolist(), fix))
    return array


def _inertia(value: object, where: str) -> np.ndarray:
    """A 3x3 symmetric positive definite inertia meeting the triangle inequality, or our error.

    Three numbers are principal moments (a diagonal matrix).
    """
    fix = "give [ixx, iyy, izz] (principal moments about the CoM) or a symmetric 3x3 matrix."
    try:
        matrix = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(
            describe(where, "a 3x3 inertia matrix or 3 principal moments (kg m^2)", value, fix)
        ) from None
    if matrix.shape == (3,):
        matrix = np.diag(matrix)
    if matrix.shape != (3, 3):
        raise ModelError(
            describe(
                where,
                "a 3x3 inertia matrix or 3 principal moments (kg m^2)",
                f"shape {matrix.shape}",
                fix,
            )
        )
    if not np.all(np.isfinite(matrix)):
        raise ModelError(describe(where, "finite numbers", matrix.tolist(), fix))
    scale = float(np.max(np.abs(matrix)))
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=_SYMMETRY_RTOL * max(scale, 1e-300)):
        raise ModelError(
            describe(where, "a symmetric matrix", matrix.tolist(), "make I[i][j] equal I[j][i].")
        )
    matrix = 0.5 * (matrix + matrix.T)
    moments = np.linalg.eigvalsh(matrix)
    if not moments[0] > 0:
        raise ModelError(
            describe(
                where,
                "a positive definite inertia (every principal moment > 0: a rigid body whose "
                "rotation Euler's equations can integrate)",
                f"principal moments {moments.tolist()}",
                "check the signs and units (kg m^2); a point mass or a thin rod cannot tumble.",
            )
        )
    # Any real mass distribution has I_x + I_y >= I_z in principal axes: I_x + I_y is the sum
    # of m (x^2 + y^2 + 2 z^2), I_z that of m (x^2 + y^2).
    if moments[0] + moments[1] < moments[2] * (1 - 1e-9):
        raise ModelError(
            describe(
                where,
                "principal moments with I_1 + I_2 >= I_3 (true of every real body)",
                f"principal moments {moments.tolist()}",
                "check the moments: no mass distribution gives these.",
            )
        )
    return matrix


@dataclass(frozen=True)
class TargetState:
    """The target at one time, everything in world axes unless named body.

    Attributes
    ----------
    time : float
        s.
    position, velocity : ndarray (3,)
        CoM position (m) and velocity (m/s), world.
    attitude : ndarray (4,)
        Unit quaternion ``[e_x, e_y, e_z, n]``, body to world.
    rotation : ndarray (3, 3)
        The same attitude as a matrix (body to world).
    angular_velocity_body, angular_velocity : ndarray (3,)
        Angular velocity in the body frame and in world axes, rad/s.
    grapple_position, grapple_velocity : ndarray (3,)
        World position (m) and velocity (m/s) of the grapple point.
    grasp_axis : ndarray (3,)
        The unit grasp axis in world axes.
    """

    time: float
    position: np.ndarray
    attitude: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity_body: np.ndarray
    angular_velocity: np.ndarray
    grapple_position: np.ndarray
    grapple_velocity: np.ndarray
    grasp_axis: np.ndarray

    @property
    def state(self) -> np.ndarray:
        """The 13-entry state ``[r, quat, v, w_body]``."""
        return np.concatenate(
            [self.position, self.attitude, self.velocity, self.angular_velocity_body]
        )


@dataclass(frozen=True)
class TargetTrajectory:
    """The target on a time grid: every field of :class:`TargetState` with a leading time axis.

    Attributes
    ----------
    time : ndarray (m,)
    position, velocity, angular_velocity_body, angular_velocity, grapple_position,
    grapple_velocity, grasp_axis : ndarray (m, 3)
    attitude : ndarray (m, 4)
    rotation : ndarray (m, 3, 3)
    """

    time: np.ndarray
    position: np.ndarray
    attitude: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity_body: np.ndarray
    angular_velocity: np.ndarray
    grapple_position: np.ndarray
    grapple_velocity: np.ndarray
    grasp_axis: np.ndarray

    @property
    def states(self) -> np.ndarray:
        """``(m, 13)`` states ``[r, quat, v, w_body]``."""
        return np.hstack([self.position, self.attitude, self.velocity, self.angular_velocity_body])

    def at(self, k: int) -> TargetState:
        """The state at grid index ``k``."""
        return TargetState(**{f: getattr(self, f)[k] for f in _STATE_FIELDS})


_STATE_FIELDS = (
    "time",
    "position",
    "attitude",
    "rotation",
    "velocity",
    "angular_velocity_body",
    "angular_velocity",
    "grapple_position",
    "grapple_velocity",
    "grasp_axis",
)


@dataclass(frozen=True)
class TargetFunctions:
    """CasADi Functions of a target (``SX``, built once), for a capture task's extra states.

    Attributes
    ----------
    dynamics : Function
        ``x[13] -> x_dot[13]``: the torque-free motion.
    attitude_dynamics : Function
        ``xa[7] -> xa_dot[7]`` with ``xa = [quat, w_body]``.
    grapple : Function
        ``x[13] -> (position[3], velocity[3], axis[3], omega[3])``: the grapple frame in world
        axes (its origin's position and velocity, the grasp axis, the body's angular velocity).
    """

    dynamics: ca.Function
    attitude_dynamics: ca.Function
    grapple: ca.Function


@dataclass(frozen=True, eq=False)
class TargetBody:
    """A rigid body tumbling free of forces and torques.

    Parameters
    ----------
    mass : float
        kg, > 0. Does not enter the torque-free motion; kept for a capture task (the momentum
        the robot takes on at contact).
    inertia : array_like, (3, 3) or (3,)
        Inertia about the CoM in body axes, kg m^2: a symmetric positive definite matrix, or
        the three principal moments. Refused with a :class:`~freefloat.ModelError` unless every
        principal moment is positive and ``I_1 + I_2 >= I_3`` (a real body).
    position : array_like (3,)
        CoM position at ``t0``, world frame (the robot task's inertial frame), m. Default origin.
    attitude : array_like (4,)
        Unit quaternion ``[e_x, e_y, e_z, n]`` (scalar last, body to world) at ``t0``. Default
        identity.
    velocity : array_like (3,)
        CoM velocity, world axes, m/s. Default zero.
    angular_velocity : array_like (3,)
        Angular velocity at ``t0`` **in the body frame** (the frame of Euler's equations), rad/s.
        Default zero.
    grapple_point : array_like (3,)
        The point to grasp, body frame, from the CoM, m. Default the CoM.
    grasp_axis : array_like (3,)
        Unit vector in the body frame along which the gripper approaches. Default ``z``.
    t0 : float
        Time of the initial state, s. Default 0.
    name : str
        For messages and Function names.

    Examples
    --------
    >>> import numpy as np
    >>> from freefloat.models import TargetBody
    >>> target = TargetBody(mass=100.0, inertia=[10.0, 12.0, 8.0],
    ...                     angular_velocity=[0.0, 0.0, 0.1], grapple_point=[0.5, 0.0, 0.0])
    >>> s = target.state_at(np.pi / 0.1)           # half a turn about the principal axis z
    >>> bool(np.allclose(s.grapple_position, [-0.5, 0.0, 0.0], atol=1e-9))
    True
    >>> target.functions.dynamics.size1_out(0)     # x_dot of [r, quat, v, w_body]
    13
    """

    mass: float
    inertia: Any
    position: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    attitude: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0, 1.0)
    velocity: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    angular_velocity: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    grapple_point: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
    grasp_axis: Sequence[float] | np.ndarray = (0.0, 0.0, 1.0)
    t0: float = 0.0
    name: str = "target"
    _inverse_inertia: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        where = "target"
        mass = self.mass
        if isinstance(mass, bool) or not isinstance(mass, int | float | np.floating | np.integer):
            raise ModelError(describe(f"{where}: mass", "a mass in kg (> 0)", mass, "e.g. 100."))
        if not (math.isfinite(mass) and mass > 0):
            raise ModelError(
                describe(f"{where}: mass", "a finite mass > 0 (kg)", mass, "e.g. 100.")
            )
        t0 = self.t0
        if isinstance(t0, bool) or not isinstance(t0, int | float | np.floating | np.integer):
            raise ModelError(describe(f"{where}: t0", "a time (s)", t0, "e.g. 0.0."))
        if not math.isfinite(t0):
            raise ModelError(describe(f"{where}: t0", "a finite time (s)", t0, "e.g. 0.0."))
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(describe(f"{where}: name", "a non-empty string", self.name))
        inertia = _inertia(self.inertia, f"{where}: inertia")
        vec3 = "x, y, z"
        values = {
            "position": _vector(
                self.position, f"{where}: position", 3, "world frame, m", f"give {vec3}."
            ),
            "velocity": _vector(
                self.velocity, f"{where}: velocity", 3, "world axes, m/s", f"give {vec3}."
            ),
            "angular_velocity": _vector(
                self.angular_velocity,
                f"{where}: angular_velocity",
                3,
                "body frame, rad/s",
                f"give {vec3} in the body frame.",
            ),
            "grapple_point": _vector(
                self.grapple_point,
                f"{where}: grapple_point",
                3,
                "body frame, from the CoM, m",
                f"give {vec3}.",
            ),
        }
        attitude = _vector(
            self.attitude,
            f"{where}: attitude",
            4,
            "a unit quaternion [e_x, e_y, e_z, n], scalar last, body to world",
            "e.g. [0, 0, 0, 1] (identity).",
        )
        if not math.isclose(float(np.linalg.norm(attitude)), 1.0, rel_tol=_UNIT_RTOL):
            raise ModelError(
                describe(
                    f"{where}: attitude",
                    "a unit quaternion [e_x, e_y, e_z, n]",
                    attitude.tolist(),
                    "normalise it.",
                )
            )
        axis = _vector(
            self.grasp_axis,
            f"{where}: grasp_axis",
            3,
            "a unit vector, body frame",
            "e.g. [0, 0, 1].",
        )
        if not math.isclose(float(np.linalg.norm(axis)), 1.0, rel_tol=_UNIT_RTOL):
            raise ModelError(
                describe(
                    f"{where}: grasp_axis",
                    "a unit vector (body frame)",
                    f"{axis.tolist()} of norm {float(np.linalg.norm(axis)):.6g}",
                    "divide it by its norm.",
                )
            )
        set_ = object.__setattr__  # a frozen dataclass: store the validated arrays
        for name, value in {
            **values,
            "inertia": inertia,
            "attitude": attitude,
            "grasp_axis": axis,
        }.items():
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            set_(self, name, value)
        set_(self, "mass", float(mass))
        set_(self, "t0", float(t0))
        inverse = np.linalg.inv(inertia)
        inverse = 0.5 * (inverse + inverse.T)
        inverse.setflags(write=False)
        set_(self, "_inverse_inertia", inverse)

    def __getstate__(self) -> dict[str, object]:
        # CasADi Functions do not pickle outside a CasADi context; they are rebuilt on use.
        state = dict(self.__dict__)
        state.pop("functions", None)
        return state

    # -- initial state ---------------------------------------------------------------------------
    @property
    def initial_state(self) -> np.ndarray:
        """The 13-entry state ``[r, quat, v, w_body]`` at ``t0``."""
        return np.concatenate(
            [self.position, self.attitude, self.velocity, self.angular_velocity]  # type: ignore[list-item]
        )

    @property
    def angular_momentum(self) -> np.ndarray:
        """Angular momentum about the CoM in world axes (constant), kg m^2/s."""
        rotation = np.asarray(quaternion_to_rotation(self.attitude).full())
        return rotation @ (np.asarray(self.inertia) @ np.asarray(self.angular_velocity))

    @property
    def kinetic_energy(self) -> float:
        """Rotational plus translational kinetic energy (constant), J."""
        w = np.asarray(self.angular_velocity)
        v = np.asarray(self.velocity)
        return float(0.5 * w @ np.asarray(self.inertia) @ w + 0.5 * self.mass * v @ v)

    # -- equations on CasADi types ----------------------------------------------------------------
    def angular_acceleration(self, omega: AnyExpr) -> AnyExpr:
        """Euler's equations with zero torque: ``w_dot = -I^-1 (w x I w)`` (3, 1), body frame."""
        w = _column(omega)
        return -ca.mtimes(
            ca.DM(self._inverse_inertia), ca.cross(w, ca.mtimes(ca.DM(self.inertia), w))
        )

    def attitude_derivative(self, xa: AnyExpr) -> AnyExpr:
        """Derivative (7, 1) of the rotational state ``[quat (4), w_body (3)]``."""
        x = _column(xa)
        quat, w = x[0:4], x[4:7]
        return ca.vertcat(quaternion_derivative(quat, w), self.angular_acceleration(w))

    def state_derivative(self, x: AnyExpr) -> AnyExpr:
        """Derivative (13, 1) of ``[r, quat, v, w_body]``: ``[v, quat_dot, 0, w_dot]``."""
        x = _column(x)
        v, quat, w = x[7:10], x[3:7], x[10:13]
        return ca.vertcat(
            v, quaternion_derivative(quat, w), ca.DM.zeros(3, 1), self.angular_acceleration(w)
        )

    def grapple_frame(self, x: AnyExpr) -> tuple[AnyExpr, AnyExpr, AnyExpr, AnyExpr]:
        """The grapple frame in world axes, from a state ``[r, quat, v, w_body]``.

        Returns
        -------
        position, velocity, axis, omega : (3, 1) each
            ``r + R rho``, ``v + R (w x rho)``, ``R a``, ``R w`` (``rho`` the grapple point and
            ``a`` the grasp axis in the body frame; ``R`` from the quaternion, normalised inside
            the formula, so an integrated state need not have unit norm).
        """
        x = _column(x)
        r, quat, v, w = x[0:3], x[3:7], x[7:10], x[10:13]
        rotation = quaternion_to_rotation(quat)
        rho = ca.DM(np.asarray(self.grapple_point))
        return (
            r + ca.mtimes(rotation, rho),
            v + ca.mtimes(rotation, ca.cross(w, rho)),
            ca.mtimes(rotation, ca.DM(np.asarray(self.grasp_axis))),
            ca.mtimes(rotation, w),
        )

    @cached_property
    def functions(self) -> TargetFunctions:
        """The equations as cached CasADi Functions (see :class:`TargetFunctions`)."""
        x = ca.SX.sym("x", STATE_SIZE)
        xa = ca.SX.sym("xa", ATTITUDE_STATE_SIZE)
        label = "".join(c if c.isalnum() else "_" for c in self.name)
        position, velocity, axis, omega = self.grapple_frame(x)
        return TargetFunctions(
            dynamics=ca.Function(
                f"{label}_dynamics", [x], [ca.cse(self.state_derivative(x))], ["x"], ["x_dot"]
            ),
            attitude_dynamics=ca.Function(
                f"{label}_attitude_dynamics",
                [xa],
                [ca.cse(self.attitude_derivative(xa))],
                ["xa"],
                ["xa_dot"],
            ),
            grapple=ca.Function(
                f"{label}_grapple",
                [x],
                [ca.cse(e) for e in (position, velocity, axis, omega)],
                ["x"],
                ["position", "velocity", "axis", "omega"],
            ),
        )

    # -- numeric motion ---------------------------------------------------------------------------
    def _attitude_rate(self, t: float, xa: np.ndarray) -> np.ndarray:
        """Numpy right-hand side of the rotational state (the hot path of ``solve_ivp``)."""
        e, n, w = xa[0:3], xa[3], xa[4:7]
        inertia = np.asarray(self.inertia)
        quat_dot = np.concatenate([0.5 * (n * w + np.cross(e, w)), [-0.5 * e @ w]])
        w_dot = -np.asarray(self._inverse_inertia) @ np.cross(w, inertia @ w)
        return np.concatenate([quat_dot, w_dot])

    def trajectory(self, times: Sequence[float] | np.ndarray) -> TargetTrajectory:
        """The target at ``times`` (any order; before ``t0`` integrates backwards).

        The CoM moves in closed form (``r0 + v (t - t0)``); the rotational state is integrated
        with scipy ``solve_ivp`` (DOP853, ``rtol`` :data:`RTOL`, ``atol = 1e-14``) from ``t0``,
        the quaternion renormalised after integration.

        Parameters
        ----------
        times : array_like (m,)
            s.

        Returns
        -------
        TargetTrajectory
        """
        from scipy.integrate import solve_ivp

        time = np.atleast_1d(np.asarray(times, dtype=float)).reshape(-1)
        if not np.all(np.isfinite(time)):
            raise ModelError(describe("target: times", "finite times (s)", time.tolist()))
        start = np.concatenate([np.asarray(self.attitude), np.asarray(self.angular_velocity)])
        rotational = np.empty((time.size, ATTITUDE_STATE_SIZE))
        for side in (time >= self.t0, time < self.t0):
            if not side.any():
                continue
            chosen = time[side]
            order = np.argsort(chosen) if chosen[0] >= self.t0 else np.argsort(-chosen)
            span_end = float(chosen[order[-1]])
            if span_end == self.t0:  # only t0 itself asked for
                rotational[side] = start
                continue
            fit = solve_ivp(
                self._attitude_rate,
                (self.t0, span_end),
                start,
                method="DOP853",
                t_eval=chosen[order],
                rtol=RTOL,
                atol=1e-14,
            )
            if fit.status != 0:  # pragma: no cover - a smooth, bounded ODE
                raise ModelError(f"target: the attitude integration failed ({fit.message}).")
            values = np.empty((chosen.size, ATTITUDE_STATE_SIZE))
            values[order] = fit.y.T
            rotational[side] = values
        quat = rotational[:, 0:4] / np.linalg.norm(rotational[:, 0:4], axis=1, keepdims=True)
        omega = rotational[:, 4:7]
        return self._trajectory_from(time, quat, omega)

    def state_at(self, t: float) -> TargetState:
        """The target at one time ``t`` (s): :meth:`trajectory` at ``[t]``."""
        return self.trajectory([t]).at(0)

    def _trajectory_from(
        self, time: np.ndarray, quat: np.ndarray, omega: np.ndarray
    ) -> TargetTrajectory:
        """Everything a trajectory holds, from the rotational states at ``time``."""
        e, n = quat[:, 0:3], quat[:, 3]
        # R = (n^2 - e.e) E + 2 e e^T + 2 n [e]x for a unit quaternion (scalar last).
        outer = np.einsum("ki,kj->kij", e, e)
        skew = np.zeros((time.size, 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -e[:, 2], e[:, 1], -e[:, 0]
        skew -= skew.transpose(0, 2, 1)
        rotation = (
            (n**2 - np.sum(e * e, axis=1))[:, None, None] * np.eye(3)
            + 2 * outer
            + 2 * n[:, None, None] * skew
        )
        rho, axis = np.asarray(self.grapple_point), np.asarray(self.grasp_axis)
        position = np.asarray(self.position) + np.outer(time - self.t0, self.velocity)
        velocity = np.tile(np.asarray(self.velocity), (time.size, 1))
        return TargetTrajectory(
            time=time,
            position=position,
            attitude=quat,
            rotation=rotation,
            velocity=velocity,
            angular_velocity_body=omega,
            angular_velocity=np.einsum("kij,kj->ki", rotation, omega),
            grapple_position=position + rotation @ rho,
            grapple_velocity=velocity + np.einsum("kij,kj->ki", rotation, np.cross(omega, rho)),
            grasp_axis=rotation @ axis,
        )


def _column(value: AnyExpr) -> AnyExpr:
    if isinstance(value, ca.SX | ca.MX | ca.DM):
        return value if value.shape[1] == 1 else ca.reshape(value, -1, 1)
    return ca.DM(np.asarray(value, dtype=float).reshape(-1, 1))
