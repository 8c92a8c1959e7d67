"""The base motion a planned joint trajectory causes: base angular velocity, attitude, position.

Shared by the results files (``trajectory.csv``), the figures and the animation, so that all of
them show the same base attitude.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._solve import Result
from freefloat.planning.point_to_point import base_angular_velocities
from freefloat.solution import PhaseSolution, Solution
from freefloat.verify.simulate import Simulation

ResultLike = Result | Solution | PhaseSolution
"""A :class:`~freefloat.Result`, :class:`~freefloat.Solution` or :class:`PhaseSolution`."""


def phase_of(result: object, where: str = "result") -> PhaseSolution:
    """The first phase of a :class:`Result`, :class:`Solution` or :class:`PhaseSolution`."""
    if isinstance(result, PhaseSolution):
        return result
    if isinstance(result, Solution):
        return result.phase(0)
    if isinstance(result, Result):
        if result.solution is None:
            raise ProblemDefinitionError(
                describe(
                    where,
                    "a result with a solution",
                    f"no solution ({result.status.value}: {result.message})",
                    "plot only results whose solve produced a solution.",
                )
            )
        return result.solution.phase(0)
    raise ProblemDefinitionError(
        describe(
            where,
            "a Result, Solution or PhaseSolution",
            type(result).__name__,
            "pass what ff.solve returned.",
        )
    )


@dataclass(frozen=True)
class BaseMotion:
    """Joint motion and the base rotation it causes, on a time grid.

    Attributes
    ----------
    time : ndarray, shape (m,)
        s.
    q, qd : ndarray, shape (m, n)
        Joint positions and rates.
    omega : ndarray, shape (m, 1) planar, (m, 3) spatial
        Base angular velocity under the task's total momentum (zero unless the task gives one),
        base frame, rad/s.
    attitude : ndarray, shape (m, 1) planar, (m, 4) spatial
        Base angle about ``z`` (rad), or the unit quaternion ``[e_x, e_y, e_z, n]`` (base to world).
    source : str
        Where ``attitude`` comes from: ``"state"`` (the task carries it), or ``"quadrature"``
        (integrated from ``omega``).
    com : ndarray, shape (m, 3) spatial, (m, 2) planar, optional
        System centre of mass, world frame, m: the origin at ``t0``, moving at ``p / M`` under
        a linear momentum (the task's ``com_velocity``).
    base_position : ndarray, shape (m, 3) spatial, (m, 2) planar, optional
        World position of the base origin that puts the system CoM at ``com`` for the joint
        positions and attitude, m.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    omega: np.ndarray
    attitude: np.ndarray
    source: str
    com: np.ndarray | None = None
    base_position: np.ndarray | None = None

    @property
    def planar(self) -> bool:
        """True for a planar base (one angle)."""
        return self.attitude.shape[1] == 1

    def rotation_angle(self) -> np.ndarray:
        """Rotation angle from the initial attitude, rad, shape (m,)."""
        if self.planar:
            return np.abs(self.attitude[:, 0] - self.attitude[0, 0])
        # <q, q0> = cos(phi / 2) (up to the sign ambiguity of quaternions).
        dots = np.clip(np.abs(self.attitude @ self.attitude[0]), 0.0, 1.0)
        return 2.0 * np.arccos(dots)

    def roll_pitch_yaw(self) -> np.ndarray:
        """Spatial: roll, pitch, yaw (extrinsic x-y-z, i.e. ``R = Rz(yaw) Ry(pitch) Rx(roll)``).

        Radians, unwrapped in time, shape (m, 3). Planar: the base angle as yaw.
        """
        if self.planar:
            return np.column_stack(
                [np.zeros_like(self.time), np.zeros_like(self.time), self.attitude[:, 0]]
            )
        from scipy.spatial.transform import Rotation

        angles = Rotation.from_quat(self.attitude).as_euler("xyz")
        return np.unwrap(angles, axis=0)


def integrate_attitude(time: np.ndarray, omega: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """Integrate the base attitude from its angular velocity (base frame) on a time grid.

    Planar (``omega`` of shape (m, 1)): the trapezoid rule, ``theta(t) = theta0 + int w_z dt``.
    Spatial (shape (m, 3)): ``quat_{k+1} = quat_k (x) exp(h_k w_mid / 2)`` with ``w_mid`` the
    mean of the two ends' rates, the midpoint rule on SO(3) (second order, unit norm kept
    exactly). The quaternion kinematics are the paper's (``quat_dot = 1/2 quat (x) [w; 0]``, see
    :mod:`freefloat.models.quaternion`).

    Parameters
    ----------
    time : ndarray, shape (m,)
        Increasing times, s. Dense enough for the rule's error to be negligible (the plotting
        functions use several hundred points).
    omega : ndarray, shape (m, 1) or (m, 3)
        Base angular velocity at ``time``, base frame, rad/s.
    initial : ndarray, shape (1,) or (4,)
        Attitude at ``time[0]``.

    Returns
    -------
    ndarray, shape (m, 1) or (m, 4)
    """
    time = np.asarray(time, dtype=float)
    omega = np.asarray(omega, dtype=float)
    h = np.diff(time)
    if omega.shape[1] == 1:
        steps = 0.5 * h * (omega[1:, 0] + omega[:-1, 0])
        return (float(initial[0]) + np.concatenate([[0.0], np.cumsum(steps)]))[:, None]
    from scipy.spatial.transform import Rotation

    increments = Rotation.from_rotvec(0.5 * (omega[1:] + omega[:-1]) * h[:, None])
    out = np.empty((time.size, 4))
    current = Rotation.from_quat(np.asarray(initial, dtype=float))
    out[0] = current.as_quat()
    # Body-frame rates compose on the right; a loop over a few hundred small rotations.
    for k in range(h.size):
        current = current * increments[k]
        out[k + 1] = current.as_quat()
    # Keep the sign continuous (q and -q are the same rotation; scipy may flip it).
    for k in range(1, time.size):
        if out[k] @ out[k - 1] < 0:
            out[k] = -out[k]
    return out


def base_motion(
    result: ResultLike,
    task: Any,
    simulation: Simulation | None = None,
    *,
    points: int = 801,
) -> BaseMotion:
    """Joint motion, base angular velocity and base attitude of a planned trajectory.

    Parameters
    ----------
    result : Result, Solution or PhaseSolution
    task : PointToPoint
        The task the result solves (its robot, joint count and initial base attitude).
    simulation : Simulation, optional
        When given (and successful), its time grid and simulated states are used: the base
        attitude then follows the motion the control really produces. Default: the solution's
        state polynomials on ``points`` uniform times.
    points : int
        Size of the uniform grid without a simulation.

    Returns
    -------
    BaseMotion
        With ``source="state"`` when the task carries the base attitude in its state, else the
        attitude integrated from ``omega`` (:func:`integrate_attitude`).
    """
    phase = phase_of(result)
    robot, n = task.robot, task.n_joints
    if simulation is not None and simulation.success and np.all(np.isfinite(simulation.states)):
        time, x = np.asarray(simulation.time), np.asarray(simulation.states)
    else:
        time = np.linspace(phase.t0, phase.tf, int(points))
        x = phase.state(time)
    q, qd = x[:, :n], x[:, n : 2 * n]
    m = time.size
    carried = task.tracks_attitude and x.shape[1] >= 2 * n + robot.attitude_dim
    if getattr(task, "has_momentum", False) and carried:
        # The momentum is given in world axes: the base sees it through the attitude state.
        omega = base_angular_velocities(task, x).T
    else:
        omega = np.asarray(robot.functions.base_angular_velocity.map(m)(q.T, qd.T)).T
    if carried:
        attitude = x[:, 2 * n : 2 * n + robot.attitude_dim]
        source = "state"
    else:
        attitude = integrate_attitude(time, omega, _initial_attitude(task))
        source = "quadrature"
    drift = np.asarray(getattr(task, "com_velocity", np.zeros(robot.position_dim)), dtype=float)
    com = np.outer(time - time[0], drift)
    base_position = np.asarray(robot.functions.base_position.map(m)(q.T, attitude.T, com.T)).T
    return BaseMotion(time, q, qd, omega, attitude, source, com, base_position)


def _initial_attitude(task: Any) -> np.ndarray:
    robot = task.robot
    value = getattr(task, "base_attitude0", None)
    if value is None:
        return np.zeros(1) if robot.planar else np.array([0.0, 0.0, 0.0, 1.0])
    return np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)[: robot.attitude_dim]
