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
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ProblemDefinitionError(
                describe(
                    "detumble: duration",
                    "a duration > 0 (s) or bounds 0 < lo <= hi",
                    self.duration,
                    "e.g. (0.1, 60.0).",
                )
            )

        if not isinstance(self.weights, DetumbleWeights):
            raise ProblemDefinitionError(
                describe(
                    "detumble: weights",
                    "a DetumbleWeights",
                    repr(self.weights),
                    "use DetumbleWeights(time=..., effort=...).",
                )
            )
        # The capture knows the detumble planned after it (``Capture.detumble``): the outputs
        # that receive the capture task (animation, capture figures) draw both phases.
        self.capture.__dict__["_detumble"] = self

    def __getstate__(self) -> dict[str, object]:
        skip = ("_problem", "_phase", "_wrench", "_along")
        return {k: v for k, v in self.__dict__.items() if k not in skip}

    @property
    def duration_bounds(self) -> tuple[float, float]:
        """The detumble phase's length bounds ``(lo, hi)`` (s; equal when fixed)."""
        return self._duration()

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

    # -- numeric evidence ----------------------------------------------------------------------

    @property
    def stack_com_velocity(self) -> np.ndarray:
        """Velocity of the stack's CoM (world, m/s): ``p_s / M``."""
        return self.stack_momentum[:2] / self.stack.total_mass

    def grasp_wrench_along(
        self, times: np.ndarray, states: np.ndarray, controls: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The grasp wrench at detumble states ``(m, 2n+1)`` and torques ``(m, n)``.

        Returns the force ``(m, 2)`` (N, world axes) and the torque about the target's CoM
        ``(m,)`` (N m): :meth:`grasp_wrench` at each row.
        """
        time = np.atleast_1d(np.asarray(times, dtype=float))
        m, n = time.size, self.capture.n_joints
        x = np.asarray(states, dtype=float).reshape(m, -1)[:, : 2 * n + 1]
        u = np.asarray(controls, dtype=float).reshape(m, -1)[:, :n]
        force, torque = self.grasp_wrench().map(m)(time[None, :], x.T, u.T)
        return np.asarray(force).T, np.asarray(torque).ravel()

    def stack_momentum_along(self, states: np.ndarray) -> np.ndarray:
        """The stack's world momentum ``[p_x, p_y, L_z]`` (m, 3) along detumble states.

        The base twist of the stack's reduced dynamics (under :attr:`stack_momentum`, seen in
        base axes through the attitude), then ``stack.momentum_world``: it checks that the
        simulated attitude carries the momentum's direction.
        """
        n = self.capture.n_joints
        f = self.stack.functions
        x = np.atleast_2d(np.asarray(states, dtype=float))
        m = x.shape[0]
        q, qd, theta = x[:, :n].T, x[:, n : 2 * n].T, x[:, 2 * n : 2 * n + 1].T
        h = f.base_momentum.map(m)(theta, np.tile(self.stack_momentum[:, None], (1, m)))
        twist = f.base_twist_with_momentum.map(m)(q, qd, h)
        return np.asarray(f.momentum_world.map(m)(q, qd, twist, theta)).T

    def momentum_at_capture(self, state: np.ndarray) -> np.ndarray:
        """The stack's world momentum just after capture, from the chaser's state just before.

        The chaser's base twist at ``state`` (its own reduced dynamics under its momentum)
        applied to the stack (``stack.momentum_world``): the momentum of the target held rigidly
        by an end effector that moves as the chaser's did. Equal to :attr:`stack_momentum` when
        the capture is impact-free (the end effector moves with the grapple point).
        """
        task, n = self.capture, self.capture.n_joints
        robot = task.robot
        x = np.asarray(state, dtype=float).ravel()
        q, qd, theta = x[:n], x[n : 2 * n], x[2 * n : 2 * n + 1]
        twist = robot.base_twist(q, qd, momentum=robot.base_momentum(theta, task.world_momentum))
        return np.asarray(self.stack.momentum_world(q, qd, twist, theta), dtype=float).ravel()

    def system_momentum_along(self, times: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Chaser plus target world momentum ``[p_x, p_y, L_z]`` (m, 3) along capture states.

        The chaser's momentum rebuilt from its states (the capture's twist map), the target's
        from its **numeric** motion (:meth:`TargetBody.trajectory`), the angular part about
        their common CoM: what the stack carries after capture.
        """
        task = self.capture
        robot, n = task.robot, task.n_joints
        f = robot.functions
        time = np.atleast_1d(np.asarray(times, dtype=float))
        x = np.atleast_2d(np.asarray(states, dtype=float))
        m = x.shape[0]
        q, qd, theta = x[:, :n].T, x[:, n : 2 * n].T, x[:, 2 * n : 2 * n + 1].T
        h = f.base_momentum.map(m)(theta, np.tile(task.world_momentum[:, None], (1, m)))
        twist = f.base_twist_with_momentum.map(m)(q, qd, h)
        chaser = np.asarray(f.momentum_world.map(m)(q, qd, twist, theta)).T
        target = task.target.trajectory(time)
        m_c, m_t = robot.total_mass, float(task.target.mass)
        c_c = np.outer(time - task.t0, chaser[0, :2] / m_c)  # the chaser's CoM (world)
        v_c = chaser[:, :2] / m_c
        r_t, v_t = target.position[:, :2], target.velocity[:, :2]
        com = (m_c * c_c + m_t * r_t) / (m_c + m_t)

        def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]

        spin = np.einsum(
            "kij,jl,kl->ki",
            target.rotation,
            np.asarray(task.target.inertia),
            target.angular_velocity_body,
        )[:, 2]
        angular = chaser[:, 2] + spin + m_c * cross(c_c - com, v_c) + m_t * cross(r_t - com, v_t)
        return np.column_stack([chaser[:, :2] + m_t * v_t, angular])

    def target_pose_along(self, times: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, ...]:
        """The held target along detumble states: CoM ``(m, 2)`` and body angle ``(m,)``.

        World frame (the chaser's inertial frame of the capture): the stack's base placed so that
        its CoM is at :attr:`stack_com0` ``+ (t - t0) p_s / M``. Also returns the grapple point
        (the end effector) ``(m, 2)``.
        """
        task, n = self.capture, self.capture.n_joints
        f = self.stack.functions
        time = np.atleast_1d(np.asarray(times, dtype=float))
        x = np.atleast_2d(np.asarray(states, dtype=float))
        m = x.shape[0]
        q, theta = x[:, :n].T, x[:, 2 * n : 2 * n + 1].T
        com = self.stack_com0[:, None] + np.outer(self.stack_com_velocity, time - task.t0)
        base = f.base_position.map(m)(q, theta, com)
        centre = np.asarray(f.frame_position(TARGET_FRAME).map(m)(q, base, theta)).T
        angle = np.asarray(f.frame_orientation(TARGET_FRAME).map(m)(q, theta)).ravel()
        grapple = np.asarray(f.frame_position(str(task.frame)).map(m)(q, base, theta)).T
        return centre, angle, grapple

    def base_positions_along(self, times: np.ndarray, states: np.ndarray) -> np.ndarray:
        """World base position ``(m, 2)`` of the stack along detumble states (see
        :meth:`target_pose_along`)."""
        task, n = self.capture, self.capture.n_joints
        f = self.stack.functions
        time = np.atleast_1d(np.asarray(times, dtype=float))
        x = np.atleast_2d(np.asarray(states, dtype=float))
        m = x.shape[0]
        q, theta = x[:, :n].T, x[:, 2 * n : 2 * n + 1].T
        com = self.stack_com0[:, None] + np.outer(self.stack_com_velocity, time - task.t0)
        return np.asarray(f.base_position.map(m)(q, theta, com)).T


@dataclass(frozen=True)
class DetumbleReport:
    """A solved :class:`CaptureAndDetumble`, checked along the independent simulations.

    Each phase is simulated on its own (``freefloat.verify.simulate(solution, phase=k)``,
    DOP853), from its collocated initial state.

    Attributes
    ----------
    capture_time, end_time, duration : float
        ``tf`` of the capture, ``tf2`` of the detumble and ``tf2 - tf``, s.
    grasp_force_limit, grasp_torque_limit : float or None
        The bounds of the task (N, N m).
    max_grasp_force_solution, max_grasp_torque_solution : float
        Largest ``|F|`` (N) and ``|tau|`` (N m) at the collocation nodes (the constrained
        points), from the collocated states and torques.
    max_grasp_force_simulation, max_grasp_torque_simulation : float
        The same along the simulation of the detumble phase, under its interpolated torques.
    final_joint_rates_solution, final_joint_rates_simulation : tuple of float
        ``qd(tf2)`` (rad/s): the stack at rest, collocated and simulated.
    momentum_start : tuple of float
        Chaser plus target world momentum ``[p_x, p_y, L_z]`` at ``t0`` in the capture's
        simulation (target from its numeric motion), about their common CoM.
    momentum_before_capture : tuple of float
        The same at ``tf`` of the capture's simulation.
    momentum_after_capture : tuple of float
        The stack's momentum just after capture, from the capture's simulated final state
        (:meth:`CaptureAndDetumble.momentum_at_capture`): equal to the others when the capture
        is impact-free.
    momentum_end : tuple of float
        The stack's momentum at ``tf2`` of the detumble's simulation.
    momentum_drift : float
        Largest ``|h - momentum_start|`` over the capture's simulation, the capture instant and
        the detumble's simulation (mixed units).
    momentum_relative_drift : float
        ``momentum_drift / |momentum_start|``.
    base_rotation : float
        Base rotation during the detumble (simulated), rad.
    max_base_rate, final_base_rate : float
        Largest base rate during the detumble, and at its end (the stack keeps its momentum:
        the base has no actuator), rad/s.
    simulation_error : float
        Largest state difference between the detumble's simulation and its collocation.
    """

    capture_time: float
    end_time: float
    duration: float
    grasp_force_limit: float | None
    grasp_torque_limit: float | None
    max_grasp_force_solution: float
    max_grasp_torque_solution: float
    max_grasp_force_simulation: float
    max_grasp_torque_simulation: float
    final_joint_rates_solution: tuple[float, ...]
    final_joint_rates_simulation: tuple[float, ...]
    momentum_start: tuple[float, ...]
    momentum_before_capture: tuple[float, ...]
    momentum_after_capture: tuple[float, ...]
    momentum_end: tuple[float, ...]
    momentum_drift: float
    momentum_relative_drift: float
    base_rotation: float
    max_base_rate: float
    final_base_rate: float
    simulation_error: float


def detumble_report(
    plan: CaptureAndDetumble, result, capture_simulation, detumble_simulation
) -> DetumbleReport:
    """Check a solved capture-then-detumble by simulation: wrench, rest, momentum, base.

    Parameters
    ----------
    plan : CaptureAndDetumble
    result : Result or Solution
        What ``ff.solve(plan.problem(), ...)`` returned (or its ``solution``).
    capture_simulation, detumble_simulation : Simulation
        ``freefloat.verify.simulate(solution, phase=0)`` and ``(..., phase=1)``: passed in
        because ``planning`` may not import ``verify``.

    Returns
    -------
    DetumbleReport
    """
    solution = getattr(result, "solution", result)
    if solution is None or len(getattr(solution, "phases", ())) < 2:
        raise ProblemDefinitionError(
            describe(
                "detumble_report: result",
                "a solved two-phase result of CaptureAndDetumble.problem()",
                "no solution" if solution is None else "a one-phase solution",
                "solve plan.problem() and pass its result.",
            )
        )
    for name, sim in (("capture", capture_simulation), ("detumble", detumble_simulation)):
        if sim is None or not getattr(sim, "success", False):
            raise ProblemDefinitionError(
                describe(
                    f"detumble_report: {name}_simulation",
                    "a successful Simulation of that phase",
                    "none" if sim is None else getattr(sim, "message", "a failed one"),
                    "pass freefloat.verify.simulate(result.solution, phase=k).",
                )
            )
    n = plan.capture.n_joints
    approach, detumble = solution.phase(0), solution.phase(1)
    nodes = detumble.discretisation.node_state_points
    f_sol, tau_sol = plan.grasp_wrench_along(
        detumble.time[nodes], detumble.states[nodes], detumble.controls
    )
    t_sim, x_sim = np.asarray(detumble_simulation.time), np.asarray(detumble_simulation.states)
    f_sim, tau_sim = plan.grasp_wrench_along(t_sim, x_sim, detumble.control(t_sim, admissible=True))
    before = plan.system_momentum_along(capture_simulation.time, capture_simulation.states)
    after = plan.momentum_at_capture(np.asarray(capture_simulation.states)[-1])
    stack = plan.stack_momentum_along(x_sim)
    start = before[0]
    every = np.vstack([before, after[None, :], stack])
    drift = float(np.max(np.linalg.norm(every - start, axis=1)))
    scale = float(np.linalg.norm(start))
    f = plan.stack.functions
    m = t_sim.size
    h = f.base_momentum.map(m)(
        x_sim[:, 2 * n : 2 * n + 1].T, np.tile(plan.stack_momentum[:, None], (1, m))
    )
    omega = np.asarray(
        f.base_angular_velocity_with_momentum.map(m)(x_sim[:, :n].T, x_sim[:, n : 2 * n].T, h)
    ).ravel()
    return DetumbleReport(
        capture_time=float(approach.tf),
        end_time=float(detumble.tf),
        duration=float(detumble.tf - detumble.t0),
        grasp_force_limit=None if plan.max_grasp_force is None else float(plan.max_grasp_force),
        grasp_torque_limit=(
            None if plan.max_grasp_torque is None else float(plan.max_grasp_torque)
        ),
        max_grasp_force_solution=float(np.max(np.linalg.norm(f_sol, axis=1))),
        max_grasp_torque_solution=float(np.max(np.abs(tau_sol))),
        max_grasp_force_simulation=float(np.max(np.linalg.norm(f_sim, axis=1))),
        max_grasp_torque_simulation=float(np.max(np.abs(tau_sim))),
        final_joint_rates_solution=tuple(float(v) for v in detumble.states[-1][n : 2 * n]),
        final_joint_rates_simulation=tuple(float(v) for v in x_sim[-1, n : 2 * n]),
        momentum_start=tuple(float(v) for v in start),
        momentum_before_capture=tuple(float(v) for v in before[-1]),
        momentum_after_capture=tuple(float(v) for v in after),
        momentum_end=tuple(float(v) for v in stack[-1]),
        momentum_drift=drift,
        momentum_relative_drift=drift / scale if scale > 0 else drift,
        base_rotation=float(abs(x_sim[-1, 2 * n] - x_sim[0, 2 * n])),
        max_base_rate=float(np.max(np.abs(omega))),
        final_base_rate=float(abs(omega[-1])),
        simulation_error=float(detumble_simulation.max_error),
    )


__all__ = [
    "TARGET_FRAME",
    "CaptureAndDetumble",
    "DetumbleReport",
    "DetumbleWeights",
    "detumble_report",
]
