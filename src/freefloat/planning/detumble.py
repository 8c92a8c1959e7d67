"""Capture, then detumble: the target held rigidly by the end effector, the joints brought to rest.

A second phase after a :class:`~freefloat.planning.Capture` (planar, or spatial with
``orientation="full"``). At capture the target becomes part of the end-effector link
(impact-free: the capture constraints match the velocities, so no impulse acts): the **stack** is
the chaser with its grasping body replaced by the union of that body and the target (masses
added, CoMs averaged, inertias rotated into the link frame and moved to the common CoM by the
parallel-axis theorem; Featherstone, *Rigid Body Dynamics Algorithms*, 2008, §2.13: the spatial
inertia of rigidly connected bodies is the sum of their spatial inertias in one frame). The
target's pose in the link frame is known before solving: its grapple point is the end
effector's origin and its rotation is ``R_ee R_rel^T`` (:attr:`Capture.grasp_rotation`, fixed by
the planar alignment or by a full-orientation spatial capture).

Its total momentum is carried across the capture exactly: the chaser's momentum plus the
target's, about the stack's CoM, world axes,

    p_s = p_c + m_T v_T,
    L_s = L_c + R_T I_T w_T + (m_c m_T / M) (c_c - r_T) x (v_c - v_T),

(``L_c`` about the chaser's CoM ``c_c``, ``R_T I_T w_T`` the target's spin about its CoM ``r_T``,
the last term the two CoMs' motion about the common CoM ``c_s = (m_c c_c + m_T r_T) / M``:
``m_c (c_c - c_s) x v_c + m_T (r_T - c_s) x v_T`` with ``c_c - c_s = m_T (c_c - r_T) / M`` and
``r_T - c_s = -m_c (c_c - r_T) / M``). Each part is constant (no external force or torque on
either body) and so is the transfer term (its derivative is ``(v_c - v_T) x (v_c - v_T) = 0``):
it is evaluated at ``t0``. Virgili-Llop & Romano, Front. Robot. AI 6:14, 2019, §2.4: the chaser
absorbs the target's momentum at capture. Planar: the ``[p_x, p_y, L_z]`` components.

The second phase drives the joint rates to zero under the stack's dynamics with that momentum,
within the torque limits and a limit on the grasp wrench: the force and torque the end effector
applies to the target, ``F = m_T a_T`` and, about the target's CoM in world axes,
``tau = I_w alpha + w x I_w w`` with ``I_w = R_T I_T R_T^T`` (Euler's equations in world axes;
planar ``I_T,zz alpha``), from the target's CoM acceleration and angular acceleration, exact
second time derivatives of its pose through CasADi's ``jtimes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.models import Body, Frame, FreeFloatingRobot, Placement
from freefloat.models.quaternion import quaternion_to_rotation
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
from freefloat.planning.point_to_point import _is_real, _unit_attitude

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
    """A capture (phase ``capture``) followed by the detumble of the stack (``detumble``).

    Parameters
    ----------
    capture : Capture
        The approach and capture: a planar robot, or a spatial one with
        ``orientation="full"`` (the stack's inertia needs the target's rotation relative to the
        end effector; the grasp axis alone leaves the roll about it free).
    duration : float or (float, float)
        Length of the detumble phase (s), fixed or within bounds. Default ``(0.1, 60.0)``.
    weights : DetumbleWeights
        Cost of the detumble phase (added to the capture's).
    torque_bounds : (lower, upper), optional
        Joint torques while detumbling; default those of the capture.
    max_grasp_force : float, optional
        Bound on ``|F|`` (N), the force on the target. Default none.
    max_grasp_torque : float, optional
        Bound on ``|tau|`` (N m), the torque on the target about its CoM (planar: on each
        side of ``tau_z``; spatial: on the norm). Default none.
    name : str
        Name of the second phase. Default ``"detumble"``.

    Notes
    -----
    The stack is built at the nominal grasp (grapple point on the end-effector origin, the
    relative rotation :attr:`Capture.grasp_rotation`): a capture with positive
    ``tolerances.position`` or ``tolerances.axis`` holds the target within those tolerances of
    where the stack puts it, and the momentum carried across is exact only up to them.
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
        if self.capture.grasp_rotation is None:
            raise ProblemDefinitionError(
                describe(
                    "detumble: capture: orientation",
                    "a capture that fixes the target's rotation relative to the end effector "
                    '(planar, or spatial with orientation = "full"): the stack\'s inertia '
                    "depends on it",
                    'a spatial capture with orientation = "axis" (the roll about the grasp '
                    "axis left free)",
                    'build the Capture with orientation="full" (and roll_axis, '
                    "grasp_roll_axis as wanted).",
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
        """Planar: ``delta``, the end effector's angle minus the target's at capture (rad),
        fixed by the alignment ``angle(approach) = angle(grasp axis)``; the target's axes are
        turned by ``delta`` in the end-effector frame."""
        task = self.capture
        a, g = task.approach, np.asarray(task.target.grasp_axis)
        return math.atan2(a[1], a[0]) - math.atan2(g[1], g[0])

    @property
    def spatial(self) -> bool:
        """True for a spatial capture (6-component momentum, quaternion attitude)."""
        return not self.capture.robot.planar

    @property
    def n_states(self) -> int:
        """States of the detumble phase: ``[q, qd, attitude]`` (``2n + 1`` or ``2n + 4``)."""
        task = self.capture
        return 2 * task.n_joints + task.robot.attitude_dim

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
        # R_ee = R_T R_rel at capture, so the target's axes in the end-effector frame are
        # R_rel^T, and in the link frame the end-effector placement's rotation times that.
        relative = task.grasp_rotation
        assert relative is not None  # refused on construction
        in_link = np.asarray(placement.rotation) @ np.asarray(relative).T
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
            planar=robot.planar,
            name=f"{robot.name}+{target.name}",
            end_effectors=robot.end_effectors,
            source=f"{robot.name} holding {target.name} (planning.detumble)",
        )

    @property
    def stack_momentum(self) -> np.ndarray:
        """The stack's world momentum about its CoM, chaser plus target: ``[p (3), L (3)]``
        (planar ``[p_x, p_y, L_z]``), ``p_s = p_c + m_T v_T`` and ``L_s = L_c + R_T I_T w_T +
        (m_c m_T / M) (c_c - r_T) x (v_c - v_T)`` at ``t0`` (constant; see the module)."""
        task = self.capture
        target = task.target
        k = task.robot.position_dim
        m_c, m_t = task.robot.total_mass, float(target.mass)
        h_c = task.world_momentum
        v_c = h_c[:k] / m_c
        v_t = np.asarray(target.velocity)[:k]
        r_t = np.asarray(target.position)[:k] + v_t * (task.t0 - target.t0)
        c_c = np.zeros(k)  # the chaser's CoM at t0: the world origin
        rel, dv = c_c - r_t, v_c - v_t
        mu = m_c * m_t / (m_c + m_t)
        if k == 2:
            transfer = np.array([mu * (rel[0] * dv[1] - rel[1] * dv[0])])
            spin = np.asarray(target.angular_momentum)[2:]
        else:
            transfer = mu * np.cross(rel, dv)
            spin = np.asarray(target.angular_momentum)
        return np.concatenate([h_c[:k] + m_t * v_t, h_c[k:] + spin + transfer])

    @property
    def stack_com0(self) -> np.ndarray:
        """The stack's CoM at ``t0`` (world, m; (2,) planar, (3,) spatial); it moves at
        ``p_s / M``."""
        task = self.capture
        target = task.target
        k = task.robot.position_dim
        m_c, m_t = task.robot.total_mass, float(target.mass)
        v_t = np.asarray(target.velocity)[:k]
        r_t = np.asarray(target.position)[:k] + v_t * (task.t0 - target.t0)
        return m_t * r_t / (m_c + m_t)

    # -- the problem ----------------------------------------------------------------------------

    def problem(self) -> Problem:
        """The two-phase problem: ``capture``, then ``detumble``, linked by time and state."""
        built = self.__dict__.get("_problem")
        if built is None:
            capture = self.capture.phase()
            built = Problem(
                [capture, self.phase()],
                [self._linkage(capture.name)],
                name=f"{self.capture.robot.name}: capture and detumble",
            )
            self.__dict__["_problem"] = built
        return built

    def _linkage(self, before: str) -> Linkage:
        """Time and chaser-state continuity from the capture to the detumble.

        Planar: every state (the capture has no target states). Spatial: the capture's state
        is ``[q, qd, quat, quat_T, w_T]`` (:attr:`Capture.target_states` after the chaser's);
        the held target's pose follows from the stack's, so only the first ``2n + 4`` carry on.
        """
        if not self.spatial:
            return Linkage.continuity(before, self.name)
        nx = self.n_states

        def link(tf_a, xf_a, t0_b, x0_b):
            return ca.vertcat(t0_b - tf_a, x0_b - xf_a[0:nx])

        return Linkage(f"continuity_{before}_{self.name}", before, self.name, link)

    def grasp_wrench(self) -> ca.Function:
        """``(t, x[2n+k], tau[n]) -> (force[k_p], torque[1|3])``: what the end effector applies
        to the target while detumbling (world axes, N and N m; the torque about the target's
        CoM)."""
        built = self.__dict__.get("_wrench")
        if built is None:
            built = self._wrench_function()
            self.__dict__["_wrench"] = built
        return built

    def _wrench_function(self) -> ca.Function:
        stack, n = self.stack, self.capture.n_joints
        planar, k_att = stack.planar, stack.attitude_dim
        f = stack.functions
        h_world = ca.DM(self.stack_momentum)
        com0, drift = ca.DM(self.stack_com0), ca.DM(self.stack_com_velocity)
        t0 = self.capture.t0
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", self.n_states)
        u = ca.SX.sym("tau", n)
        q, qd, att = x[0:n], x[n : 2 * n], x[2 * n : 2 * n + k_att]
        unit = _unit_attitude(att, planar)
        # The same expressions as the phase's dynamics: the base's rate and qdd under p_s, L_s.
        h = f.base_momentum(att, h_world)
        att_dot = f.attitude_derivative(att, f.base_angular_velocity_with_momentum(q, qd, h))
        qdd = f.joint_accelerations_with_momentum(q, qd, u, h)
        position = f.frame_position(TARGET_FRAME)(
            q, f.base_position(q, unit, com0 + drift * (t - t0)), unit
        )
        orientation = f.frame_orientation(TARGET_FRAME)(q, unit)
        z, z_dot = ca.vertcat(q, att, t), ca.vertcat(qd, att_dot, 1.0)
        velocity = ca.jtimes(position, z, z_dot)
        if planar:
            omega = ca.jtimes(orientation, z, z_dot)
        else:
            r_dot = ca.reshape(ca.jtimes(ca.vec(orientation), z, z_dot), 3, 3)
            w = ca.mtimes(r_dot, orientation.T)  # [w]x in world axes
            omega = 0.5 * ca.vertcat(w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1])
        zz, zz_dot = ca.vertcat(q, qd, att, t), ca.vertcat(qd, qdd, att_dot, 1.0)
        acceleration = ca.jtimes(velocity, zz, zz_dot)
        alpha = ca.jtimes(omega, zz, zz_dot)
        target = self.capture.target
        inertia = np.asarray(target.inertia, dtype=float)
        if planar:
            torque = float(inertia[2, 2]) * alpha
        else:
            # dL_T/dt about the target's CoM, world axes: I_w alpha + w x (I_w w).
            in_world = ca.mtimes([orientation, ca.DM(inertia), orientation.T])
            torque = ca.mtimes(in_world, alpha) + ca.cross(omega, ca.mtimes(in_world, omega))
        return ca.Function(
            f"{self.name}_grasp_wrench",
            [t, x, u],
            [ca.cse(float(target.mass) * acceleration), ca.cse(torque)],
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
        k_att, nx = stack.attitude_dim, self.n_states
        capture = task.phase()
        f = stack.functions
        h_world = ca.DM(self.stack_momentum)
        states = [
            State(
                s.name,
                bounds=s.bounds,
                final=0.0 if n <= i < 2 * n else None,
                scale=s.scale,
                shift=s.shift,
            )
            for i, s in enumerate(capture.states[:nx])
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
            q, qd, att = x[0:n], x[n : 2 * n], x[2 * n : 2 * n + k_att]
            h = f.base_momentum(att, h_world)
            return ca.vertcat(
                qd,
                f.joint_accelerations_with_momentum(q, qd, u, h),
                f.attitude_derivative(att, f.base_angular_velocity_with_momentum(q, qd, h)),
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
            if self.spatial:  # the norm, squared (smooth), as for the force
                path.append(
                    PathConstraint(
                        "grasp_torque",
                        lambda t, x, u, p: ca.sumsqr(wrench(t, x, u)[1]),
                        (0.0, limit**2),
                    )
                )
            else:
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
        start = np.asarray(g.states[-1][:nx], dtype=float)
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
        k = self.capture.robot.position_dim
        return self.stack_momentum[:k] / self.stack.total_mass

    def _split(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``q, qd`` (n, m), the attitude (k, m) and its unit value from ``(m, >= 2n+k)`` rows."""
        n, k_att = self.capture.n_joints, self.capture.robot.attitude_dim
        x = np.atleast_2d(np.asarray(states, dtype=float))
        q, qd = x[:, :n].T, x[:, n : 2 * n].T
        attitude = x[:, 2 * n : 2 * n + k_att].T
        unit = attitude if not self.spatial else attitude / np.linalg.norm(attitude, axis=0)
        return q, qd, attitude, unit

    def grasp_wrench_along(
        self, times: np.ndarray, states: np.ndarray, controls: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The grasp wrench at detumble states ``(m, 2n+k)`` and torques ``(m, n)``.

        Returns the force ``(m, 2|3)`` (N, world axes) and the torque about the target's CoM,
        ``(m,)`` planar (``tau_z``) or ``(m, 3)`` spatial (N m, world axes): :meth:`grasp_wrench`
        at each row.
        """
        time = np.atleast_1d(np.asarray(times, dtype=float))
        m, n = time.size, self.capture.n_joints
        x = np.asarray(states, dtype=float).reshape(m, -1)[:, : self.n_states]
        u = np.asarray(controls, dtype=float).reshape(m, -1)[:, :n]
        force, torque = self.grasp_wrench().map(m)(time[None, :], x.T, u.T)
        torque = np.asarray(torque).T
        return np.asarray(force).T, torque if self.spatial else torque.ravel()

    def stack_momentum_along(self, states: np.ndarray) -> np.ndarray:
        """The stack's world momentum ``(m, 6)`` (planar ``(m, 3)``) along detumble states.

        The base twist of the stack's reduced dynamics (under :attr:`stack_momentum`, seen in
        base axes through the attitude), then ``stack.momentum_world``: it checks that the
        simulated attitude carries the momentum's direction.
        """
        f = self.stack.functions
        q, qd, attitude, unit = self._split(states)
        m = q.shape[1]
        h = f.base_momentum.map(m)(attitude, np.tile(self.stack_momentum[:, None], (1, m)))
        twist = f.base_twist_with_momentum.map(m)(q, qd, h)
        return np.asarray(f.momentum_world.map(m)(q, qd, twist, unit)).T

    def momentum_at_capture(self, state: np.ndarray) -> np.ndarray:
        """The stack's world momentum just after capture, from the chaser's state just before.

        The chaser's base twist at ``state`` (its own reduced dynamics under its momentum)
        applied to the stack (``stack.momentum_world``): the momentum of the target held rigidly
        by an end effector that moves as the chaser's did. Equal to :attr:`stack_momentum` when
        the capture is impact-free (the end effector moves with the grapple point).
        """
        task = self.capture
        robot = task.robot
        q, qd, attitude, unit = (v[:, 0] for v in self._split(state))
        twist = robot.base_twist(q, qd, momentum=robot.base_momentum(attitude, task.world_momentum))
        return np.asarray(self.stack.momentum_world(q, qd, twist, unit), dtype=float).ravel()

    def system_momentum_along(self, times: np.ndarray, states: np.ndarray) -> np.ndarray:
        """Chaser plus target world momentum ``(m, 6)`` (planar ``[p_x, p_y, L_z]``, ``(m, 3)``)
        along capture states.

        The chaser's momentum rebuilt from its states (the capture's twist map), the target's
        from its **numeric** motion (:meth:`TargetBody.trajectory`), the angular part about
        their common CoM: what the stack carries after capture.
        """
        task = self.capture
        robot = task.robot
        k = robot.position_dim
        f = robot.functions
        time = np.atleast_1d(np.asarray(times, dtype=float))
        q, qd, attitude, unit = self._split(states)
        m = q.shape[1]
        h = f.base_momentum.map(m)(attitude, np.tile(task.world_momentum[:, None], (1, m)))
        twist = f.base_twist_with_momentum.map(m)(q, qd, h)
        chaser = np.asarray(f.momentum_world.map(m)(q, qd, twist, unit)).T
        target = task.target.trajectory(time)
        m_c, m_t = robot.total_mass, float(task.target.mass)
        v_c = chaser[:, :k] / m_c
        c_c = (time - task.t0)[:, None] * v_c  # the chaser's CoM (world; origin at t0)
        r_t, v_t = target.position[:, :k], target.velocity[:, :k]
        com = (m_c * c_c + m_t * r_t) / (m_c + m_t)
        spin = np.einsum(
            "kij,jl,kl->ki",
            target.rotation,
            np.asarray(task.target.inertia),
            target.angular_velocity_body,
        )

        def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            if k == 2:
                return (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])[:, None]
            return np.cross(a, b)

        orbital = m_c * cross(c_c - com, v_c) + m_t * cross(r_t - com, v_t)
        angular = chaser[:, k:] + (spin[:, 2:] if k == 2 else spin) + orbital
        return np.column_stack([chaser[:, :k] + m_t * v_t, angular])

    def target_pose_along(self, times: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, ...]:
        """The held target along detumble states: CoM ``(m, k)``, orientation, grapple point.

        World frame (the chaser's inertial frame of the capture): the stack's base placed so that
        its CoM is at :attr:`stack_com0` ``+ (t - t0) p_s / M``. The orientation is the body
        angle ``(m,)`` (planar) or the body-to-world rotation ``(m, 3, 3)`` (spatial); the
        grapple point (the end effector) is ``(m, k)``.
        """
        task = self.capture
        f = self.stack.functions
        time = np.atleast_1d(np.asarray(times, dtype=float))
        q, _, _, unit = self._split(states)
        m = q.shape[1]
        com = self.stack_com0[:, None] + np.outer(self.stack_com_velocity, time - task.t0)
        base = f.base_position.map(m)(q, unit, com)
        centre = np.asarray(f.frame_position(TARGET_FRAME).map(m)(q, base, unit)).T
        turned = np.asarray(f.frame_orientation(TARGET_FRAME).map(m)(q, unit))
        # map() puts the m rotations side by side: (3, 3 m) to (m, 3, 3).
        spatial = self.spatial
        orientation = turned.reshape(3, m, 3).transpose(1, 0, 2) if spatial else turned.ravel()
        grapple = np.asarray(f.frame_position(str(task.frame)).map(m)(q, base, unit)).T
        return centre, orientation, grapple

    def target_twist_along(self, times: np.ndarray, states: np.ndarray) -> tuple[np.ndarray, ...]:
        """The held target's CoM velocity ``(m, k)`` and angular velocity (world axes; planar
        ``(m,)``, spatial ``(m, 3)``) along detumble states: the stack's frame
        ``captured_target`` under the stack's base twist (its reduced dynamics under
        :attr:`stack_momentum`), through the stack's frame Jacobian."""
        stack = self.stack
        f = stack.functions
        k = stack.position_dim
        q, qd, attitude, unit = self._split(states)
        m = q.shape[1]
        h = f.base_momentum.map(m)(attitude, np.tile(self.stack_momentum[:, None], (1, m)))
        twist = np.asarray(f.base_twist_with_momentum.map(m)(q, qd, h))
        jac = f.frame_jacobian(TARGET_FRAME)
        velocity = np.zeros((m, k))
        omega = np.zeros((m, 1 if not self.spatial else 3))
        for i in range(m):
            local = np.asarray(jac(q[:, i])) @ np.concatenate([twist[:, i], qd[:, i]])
            if self.spatial:
                r0 = np.asarray(quaternion_to_rotation(unit[:, i]).full())
                velocity[i], omega[i] = r0 @ local[:3], r0 @ local[3:]
            else:
                c, s = np.cos(unit[0, i]), np.sin(unit[0, i])
                velocity[i] = np.array([[c, -s], [s, c]]) @ local[:2]
                omega[i] = local[2:]
        return velocity, omega if self.spatial else omega.ravel()

    def base_positions_along(self, times: np.ndarray, states: np.ndarray) -> np.ndarray:
        """World base position ``(m, k)`` of the stack along detumble states (see
        :meth:`target_pose_along`)."""
        task = self.capture
        f = self.stack.functions
        time = np.atleast_1d(np.asarray(times, dtype=float))
        q, _, _, unit = self._split(states)
        m = q.shape[1]
        com = self.stack_com0[:, None] + np.outer(self.stack_com_velocity, time - task.t0)
        return np.asarray(f.base_position.map(m)(q, unit, com)).T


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
        Largest ``|F|`` (N) and ``|tau|`` (N m, the norm spatially) at the collocation nodes
        (the constrained points), from the collocated states and torques.
    max_grasp_force_simulation, max_grasp_torque_simulation : float
        The same along the simulation of the detumble phase, under its interpolated torques.
    final_joint_rates_solution, final_joint_rates_simulation : tuple of float
        ``qd(tf2)`` (rad/s): the stack at rest, collocated and simulated.
    momentum_start : tuple of float
        Chaser plus target world momentum ``[p, L]`` (6; planar ``[p_x, p_y, L_z]``) at ``t0``
        in the capture's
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
        Base rotation during the detumble (simulated; spatial: the angle between the first and
        last attitude), rad.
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
    n, k_att = plan.capture.n_joints, plan.capture.robot.attitude_dim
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
    attitude = x_sim[:, 2 * n : 2 * n + k_att]
    h = f.base_momentum.map(m)(attitude.T, np.tile(plan.stack_momentum[:, None], (1, m)))
    omega = np.asarray(
        f.base_angular_velocity_with_momentum.map(m)(x_sim[:, :n].T, x_sim[:, n : 2 * n].T, h)
    )
    rate = np.linalg.norm(omega, axis=0)
    if plan.spatial:
        unit = attitude / np.linalg.norm(attitude, axis=1, keepdims=True)
        rotation = float(2.0 * np.arccos(np.clip(abs(unit[-1] @ unit[0]), 0.0, 1.0)))
    else:
        rotation = float(abs(attitude[-1, 0] - attitude[0, 0]))

    def torque_peak(tau: np.ndarray) -> float:
        return float(np.max(np.linalg.norm(tau, axis=1) if tau.ndim == 2 else np.abs(tau)))

    return DetumbleReport(
        capture_time=float(approach.tf),
        end_time=float(detumble.tf),
        duration=float(detumble.tf - detumble.t0),
        grasp_force_limit=None if plan.max_grasp_force is None else float(plan.max_grasp_force),
        grasp_torque_limit=(
            None if plan.max_grasp_torque is None else float(plan.max_grasp_torque)
        ),
        max_grasp_force_solution=float(np.max(np.linalg.norm(f_sol, axis=1))),
        max_grasp_torque_solution=torque_peak(tau_sol),
        max_grasp_force_simulation=float(np.max(np.linalg.norm(f_sim, axis=1))),
        max_grasp_torque_simulation=torque_peak(tau_sim),
        final_joint_rates_solution=tuple(float(v) for v in detumble.states[-1][n : 2 * n]),
        final_joint_rates_simulation=tuple(float(v) for v in x_sim[-1, n : 2 * n]),
        momentum_start=tuple(float(v) for v in start),
        momentum_before_capture=tuple(float(v) for v in before[-1]),
        momentum_after_capture=tuple(float(v) for v in after),
        momentum_end=tuple(float(v) for v in stack[-1]),
        momentum_drift=drift,
        momentum_relative_drift=drift / scale if scale > 0 else drift,
        base_rotation=rotation,
        max_base_rate=float(np.max(rate)),
        final_base_rate=float(rate[-1]),
        simulation_error=float(detumble_simulation.max_error),
    )


__all__ = [
    "TARGET_FRAME",
    "CaptureAndDetumble",
    "DetumbleReport",
    "DetumbleWeights",
    "detumble_report",
]
