"""Capture, then detumble: the target held rigidly by the end effector, the joints brought to rest.

A second phase after a planar :class:`~freefloat.planning.Capture`. At capture the target
becomes part of the end-effector link (impact-free: the capture constraints match the velocities,
so no impulse acts): the **stack** is the chaser with its last body replaced by the union of that
body and the target (masses added, CoMs averaged, inertias moved to the common CoM by the
parallel-axis theorem). Its total momentum is carried across the capture exactly: the chaser's
momentum plus the target's, about the stack's CoM,

    p_s = p_c + m_T v_T,
    L_s = L_c + I_T w_T + (m_c m_T / M) (c_c - r_T) x (v_c - v_T),

constant in time (the last term's derivative is ``(v_c - v_T) x (v_c - v_T) = 0``), so it is
evaluated at ``t0`` (Virgili-Llop & Romano, Front. Robot. AI 6:14, 2019: the chaser absorbs the
target's momentum at capture). The second phase drives the joint rates to zero under the stack's
dynamics with that momentum, within the torque limits and a limit on the grasp wrench: the force
and torque the end effector applies to the target, ``F = m_T a_T`` and ``tau = I_T,zz alpha``
(the target's CoM acceleration and angular acceleration, exact second time derivatives of its
pose through CasADi's ``jtimes``).

Planar only: with a planar robot the capture alignment fixes the target's orientation relative to
the end effector, so the stack's inertia is known before solving. A spatial capture leaves the
roll about the grasp axis free (it would need one more capture condition).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.models import Body, Frame, FreeFloatingRobot, Placement
from freefloat.ocp import (
    BoundaryConstraint,
    Control,
    Guess,
    Linkage,
    PathConstraint,
    Phase,
    Problem,
    State,
)
from freefloat.planning.capture import Capture
from freefloat.planning.point_to_point import _is_real

TARGET_FRAME = "captured_target"
"""The frame of the stack at the target's CoM (axes: the target's body axes)."""


@dataclass(frozen=True)
class DetumbleWeights:
    """Weights of the detumble phase: ``time (tf2 - tf) + effort int tau^T tau dt``.

    Parameters
    ----------
    time, effort : float
        >= 0, at least one positive. Default ``time=1``.
    """

    time: float = 1.0
    effort: float = 0.0

    def __post_init__(self) -> None:
        for name in ("time", "effort"):
            value = getattr(self, name)
            if not _is_real(value) or not math.isfinite(value) or value < 0:
                raise ProblemDefinitionError(
                    describe(
                        f"detumble: weights: {name}",
                        "a finite number >= 0",
                        repr(value),
                        "e.g. 1.0.",
                    )
                )
        if self.time == self.effort == 0:
            raise ProblemDefinitionError(
                describe(
                    "detumble: weights",
                    "a positive time or effort weight",
                    "both zero",
                    "e.g. time=1.0.",
                )
            )


@dataclass(frozen=True)
class CaptureAndDetumble:
    """A planar capture (phase ``capture``) followed by the detumble of the stack (``detumble``).

    Parameters
    ----------
    capture : Capture
        The approach and capture; planar robot.
    duration : float or (float, float)
        Length of the detumble phase (s), fixed or within bounds. Default ``(0.1, 60.0)``.
    weights : DetumbleWeights
        Cost of the detumble phase (added to the capture's).
    torque_bounds : (lower, upper), optional
        Joint torques while detumbling; default those of the capture.
    max_grasp_force : float, optional
        Bound on ``|F|`` (N), the force on the target. Default none.
    max_grasp_torque : float, optional
        Bound on ``|tau|`` (N m), the torque on the target about its CoM. Default none.
    name : str
        Name of the second phase. Default ``"detumble"``.
    """

    capture: Capture
    duration: float | tuple[float, float] = (0.1, 60.0)
    weights: DetumbleWeights = field(default_factory=DetumbleWeights)
    torque_bounds: tuple | None = None
    max_grasp_force: float | None = None
    max_grasp_torque: float | None = None
    name: str = "detumble"

    def __post_init__(self) -> None:
        if not isinstance(self.capture, Capture):
            raise ProblemDefinitionError(
                describe(
                    "detumble: capture",
                    "a Capture",
                    type(self.capture).__name__,
                    "build Capture(...) first.",
                )
            )
        if not self.capture.robot.planar:
            raise ProblemDefinitionError(
                describe(
                    "detumble: capture",
                    "a capture by a planar robot (the stack's inertia is then known in advance)",
                    "a spatial robot",
                    "plan the spatial capture alone (Capture), or fix the grasp roll first.",
                )
            )
        for key in ("max_grasp_force", "max_grasp_torque"):
            value = getattr(self, key)
            if value is not None and (not _is_real(value) or not value > 0):
                raise ProblemDefinitionError(
                    describe(f"detumble: {key}", "a bound > 0", repr(value), "e.g. 5.0.")
                )
        lo, hi = self._duration()
        if not 0 < lo <= hi:
            raise ProblemDefinitionError(
                describe(
                    "detumble: duration",
                    "a duration > 0 (s) or bounds 0 < lo <= hi",
                    self.duration,
                    "e.g. (0.1, 60.0).",
                )
            )

    def _duration(self) -> tuple[float, float]:
        d = self.duration
        if _is_real(d):
            return float(d), float(d)  # type: ignore[arg-type]
        try:
            lo, hi = d  # type: ignore[misc]
            return float(lo), float(hi)
        except (TypeError, ValueError):
            raise ProblemDefinitionError(
                describe(
                    "detumble: duration",
                    "a duration (s) or (lower, upper)",
                    repr(d),
                    "e.g. (0.1, 60.0).",
                )
            ) from None

    # -- the stack --------------------------------------------------------------------------------

    @property
    def relative_angle(self) -> float:
        """``delta``: the target's angle minus the end effector's at capture (rad), fixed by the
        alignment ``angle(approach) = angle(grasp axis)``."""
        task = self.capture
        a, g = task.approach, np.asarray(task.target.grasp_axis)
        return math.atan2(a[1], a[0]) - math.atan2(g[1], g[0])

    @property
    def stack(self) -> FreeFloatingRobot:
        """The chaser with the target fused into the grasping link (built once)."""
        built = self.__dict__.get("_stack")
        if built is None:
            built = self._build_stack()
            self.__dict__["_stack"] = built
        return built

    def _build_stack(self) -> FreeFloatingRobot:
        task = self.capture
        robot, target = task.robot, task.target
        tree = robot.tree
        frame = (
            next(f for f in tree.frames if f.name == task.frame)
            if task.frame not in [b.name for b in tree.bodies]
            else None
        )
        if frame is None:
            link_name, placement = str(task.frame), Placement()
        else:
            link_name, placement = frame.body, frame.placement
        d = self.relative_angle
        rot = np.array(
            [[math.cos(d), -math.sin(d), 0.0], [math.sin(d), math.cos(d), 0.0], [0.0, 0.0, 1.0]]
        )
        in_link = np.asarray(placement.rotation) @ rot  # target axes in the link frame
        rho = np.asarray(target.grapple_point, dtype=float)
        com_t = np.asarray(placement.translation) + in_link @ (-rho)
        inertia_t = in_link @ np.asarray(target.inertia) @ in_link.T
        bodies = []
        for body in tree.bodies:
            if body.name != link_name:
                bodies.append(body)
                continue
            m_l, m_t = float(body.mass), float(target.mass)
            mass = m_l + m_t
            com = (m_l * np.asarray(body.com) + m_t * com_t) / mass
            inertia = np.asarray(body.inertia) + inertia_t
            for m, c in ((m_l, np.asarray(body.com)), (m_t, com_t)):
                r = c - com
                inertia = inertia + m * (float(r @ r) * np.eye(3) - np.outer(r, r))
            bodies.append(Body(body.name, mass, com, 0.5 * (inertia + inertia.T)))
        frames = [*tree.frames, Frame(TARGET_FRAME, link_name, Placement(in_link, com_t))]
        return FreeFloatingRobot.from_parts(
            bodies,
            tree.joints,
            frames,
            planar=True,
            name=f"{robot.name}+{target.name}",
            end_effectors=robot.end_effectors,
            source=f"{robot.name} holding {target.name} (planning.detumble)",
        )

    @property
    def stack_momentum(self) -> np.ndarray:
        """The stack's world momentum ``[p_x, p_y, L_z]`` about its CoM: chaser plus target."""
        task = self.capture
        target = task.target
        m_c, m_t = task.robot.total_mass, float(target.mass)
        h_c = task.world_momentum
        v_c = h_c[:2] / m_c
        v_t = np.asarray(target.velocity)[:2]
        r_t = np.asarray(target.position)[:2] + v_t * (task.t0 - target.t0)
        c_c = np.zeros(2)  # the chaser's CoM at t0: the world origin
        rel, dv = c_c - r_t, v_c - v_t
        transfer = m_c * m_t / (m_c + m_t) * (rel[0] * dv[1] - rel[1] * dv[0])
        spin = float(target.angular_momentum[2])
        return np.array([*(h_c[:2] + m_t * v_t), h_c[2] + spin + transfer])

    @property
    def stack_com0(self) -> np.ndarray:
        """The stack's CoM at ``t0`` (world, m); it moves at ``p_s / M``."""
        task = self.capture
        target = task.target
        m_c, m_t = task.robot.total_mass, float(target.mass)
        v_t = np.asarray(target.velocity)[:2]
        r_t = np.asarray(target.position)[:2] + v_t * (task.t0 - target.t0)
        return m_t * r_t / (m_c + m_t)

    # -- the problem ----------------------------------------------------------------------------

    def problem(self) -> Problem:
        """The two-phase problem: ``capture``, then ``detumble``, linked by time and state."""
        built = self.__dict__.get("_problem")
        if built is None:
            capture = self.capture.phase()
            built = Problem(
                [capture, self.phase()],
                [Linkage.continuity(capture.name, self.name)],
                name=f"{self.capture.robot.name}: capture and detumble",
            )
            self.__dict__["_problem"] = built
        return built

    def grasp_wrench(self) -> ca.Function:
        """``(t, x[2n+1], tau[n]) -> (force[2], torque[1])``: what the end effector applies to the
        target while detumbling (world axes, N and N m)."""
        built = self.__dict__.get("_wrench")
        if built is None:
            built = self._wrench_function()
            self.__dict__["_wrench"] = built
        return built

    def _wrench_function(self) -> ca.Function:
        stack, n = self.stack, self.capture.n_joints
        f = stack.functions
        h_world = ca.DM(self.stack_momentum)
        com0, drift = ca.DM(self.stack_com0), ca.DM(self.stack_momentum[:2] / stack.total_mass)
        t0 = self.capture.t0
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", 2 * n + 1)
        u = ca.SX.sym("tau", n)
        q, qd, theta = x[0:n], x[n : 2 * n], x[2 * n]
        h = f.base_momentum(theta, h_world)
        theta_dot = f.base_angular_velocity_with_momentum(q, qd, h)
        qdd = f.joint_accelerations_with_momentum(q, qd, u, h)
        position = f.frame_position(TARGET_FRAME)(
            q, f.base_position(q, theta, com0 + drift * (t - t0)), theta
        )
        angle = f.frame_orientation(TARGET_FRAME)(q, theta)
        z, z_dot = ca.vertcat(q, theta, t), ca.vertcat(qd, theta_dot, 1.0)
        velocity = ca.jtimes(position, z, z_dot)
        omega = ca.jtimes(angle, z, z_dot)
        zz, zz_dot = ca.vertcat(q, qd, theta, t), ca.vertcat(qd, qdd, theta_dot, 1.0)
        acceleration = ca.jtimes(velocity, zz, zz_dot)
        alpha = ca.jtimes(omega, zz, zz_dot)
        target = self.capture.target
        inertia_zz = float(np.asarray(target.inertia)[2, 2])
        return ca.Function(
            f"{self.name}_grasp_wrench",
            [t, x, u],
            [ca.cse(float(target.mass) * acceleration), ca.cse(inertia_zz * alpha)],
            ["t", "x", "tau"],
            ["force", "torque"],
        )

    def phase(self) -> Phase:
        """The detumble phase (built once)."""
        built = self.__dict__.get("_phase")
        if built is None:
            built = self._build_phase()
            self.__dict__["_phase"] = built
        return built

    def _build_phase(self) -> Phase:
        task = self.capture
        stack, n = self.stack, task.n_joints
        capture = task.phase()
        f = stack.functions
        h_world = ca.DM(self.stack_momentum)
        states = [
            State(s.name, bounds=s.bounds, final=0.0 if n <= i < 2 * n else None)
            for i, s in enumerate(capture.states[: 2 * n + 1])
        ]
        base = task._base
        u_lo, u_hi = base._bounds(
            self.torque_bounds if self.torque_bounds is not None else task.torque_bounds,
            "torque_bounds",
        )
        controls = [
            Control(c.name, bounds=(u_lo[j], u_hi[j])) for j, c in enumerate(capture.controls)
        ]

        def dynamics(t, x, u, p):
            q, qd, theta = x[0:n], x[n : 2 * n], x[2 * n]
            h = f.base_momentum(theta, h_world)
            return ca.vertcat(
                qd,
                f.joint_accelerations_with_momentum(q, qd, u, h),
                f.attitude_derivative(theta, f.base_angular_velocity_with_momentum(q, qd, h)),
            )

        wrench = self.grasp_wrench()
        path = []
        if self.max_grasp_force is not None:
            path.append(
                PathConstraint(
                    "grasp_force",
                    lambda t, x, u, p: ca.sumsqr(wrench(t, x, u)[0]),
                    (0.0, float(self.max_grasp_force) ** 2),
                )
            )
        if self.max_grasp_torque is not None:
            limit = float(self.max_grasp_torque)
            path.append(
                PathConstraint(
                    "grasp_torque", lambda t, x, u, p: wrench(t, x, u)[1], (-limit, limit)
                )
            )
        d_lo, d_hi = self._duration()
        t_lo, t_hi = capture.tf
        w = self.weights
        lagrange = (
            {"detumble_effort": lambda t, x, u, p: w.effort * ca.sumsqr(u)} if w.effort else None
        )
        mayer = (lambda t0, x0, tf, xf, p: w.time * (tf - t0)) if w.time else None
        # The guess: from the capture guess's last state to rest, over the middle duration.
        g = capture.guess
        start_time = float(g.time[-1])
        start = np.asarray(g.states[-1][: 2 * n + 1], dtype=float)
        rest = start.copy()
        rest[n : 2 * n] = 0.0
        length = d_lo if d_lo == d_hi else min(max(5.0, d_lo), d_hi)
        guess = Guess(time=[start_time, start_time + length], states=[start, rest])
        return Phase(
            self.name,
            states=states,
            controls=controls,
            dynamics=dynamics,
            t0=(t_lo, t_hi) if t_lo < t_hi else t_lo,
            tf=(t_lo + d_lo, t_hi + d_hi),
            lagrange=lagrange,
            mayer=mayer,
            boundary_constraints=[
                BoundaryConstraint(
                    "detumble_duration", lambda t0, x0, tf, xf, p: tf - t0, (d_lo, d_hi)
                )
            ],
            path_constraints=path,
            guess=guess,
        )


__all__ = ["TARGET_FRAME", "CaptureAndDetumble", "DetumbleWeights"]
