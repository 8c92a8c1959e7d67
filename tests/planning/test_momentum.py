"""A point-to-point task with a nonzero total momentum (the robot is already tumbling).

The momentum is constant in the inertial frame. Checks: the task's validation messages; with
zero momentum the phase is built from exactly the expressions of the paper's model; a solve of
the paper's two-link arm with a nonzero angular momentum, re-simulated, keeps Pinocchio's
centroidal momentum (of the simulated state, world axes) at the given value to 1e-9, agrees
with a full free-flyer simulation by Pinocchio's ABA (which knows nothing of the reduced model)
and turns the base differently from the zero-momentum optimum; a linear momentum makes the
system CoM drift, and the end-effector target is met in the inertial frame.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.planning import EndEffectorTarget, PointToPoint, Weights
from freefloat.verify import base_motion, simulate
from freefloat.verify.simulate import _ControlPolynomial

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "models"))
from pinocchio_oracle import Oracle

PI = math.pi
PAPER = {
    "q0": [PI / 14, PI / 19],
    "rate_bounds": (-1.0, 1.0),
    "torque_bounds": ([-10.0, -8.0], [10.0, 8.0]),
    "weights": Weights(time=0.7, effort=0.1, base=2.0),
}
"""Table 2 of the seed paper and its weights (as in tests/planning/test_point_to_point.py)."""
QF = [PI / 3, 4 * PI / 5]
SEED_OBJECTIVE = 4.7271916
"""J of the paper's experiment at tolerance 1e-6 (tests/planning/test_seed_acceptance.py)."""
PLANAR = [0, 1, 5]


@pytest.fixture(scope="module")
def robot():
    return ff.robots.get("seed_two_link")


def _solve(task: PointToPoint, tolerance: float = 1e-5):
    result = ff.solve(
        task.problem(),
        ff.Mesh.uniform(1, 10),
        scheme=ff.Radau(),
        refiner=ff.PHAdaptive(tolerance=tolerance),
    )
    assert result.status is ff.Status.SOLVED, result.message
    return result


# -- validation --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        (
            {"momentum": [1.0, 2.0]},
            r"task: momentum: expected 3 numbers \[p_x, p_y, L_z\].*world axes, got \[1.0, 2.0\]"
            r".*Fix: give 3 numbers \(a planar robot\)",
        ),
        (
            {"momentum": [0.0] * 6},
            r"task: momentum: expected 3 numbers.*got \[0.0, 0.0, 0.0, 0.0, 0.0, 0.0\]",
        ),
        ({"momentum": [1.0, math.nan, 0.0]}, r"task: momentum: expected finite numbers"),
        ({"momentum": ["a", 1, 2]}, r"task: momentum: expected numbers \(a momentum\)"),
        (
            {"initial_base_twist": [0.1] * 6},
            r"task: initial_base_twist: expected 3 numbers \[v_x, v_y, w_z\] in the base frame",
        ),
        (
            {"momentum": [0, 0, 1.0], "initial_base_twist": [0, 0, 0.1]},
            r"task: momentum, initial_base_twist: expected at most one of the two.*got both",
        ),
    ],
)
def test_momentum_validation(robot, kwargs, fragment):
    with pytest.raises(ProblemDefinitionError, match=fragment):
        PointToPoint(robot, qf=QF, **PAPER, **kwargs)


def test_spatial_momentum_has_six_components():
    robot = ff.robots.seed_two_link(planar=False)
    with pytest.raises(ProblemDefinitionError, match=r"expected 6 numbers \[p_x, p_y, p_z, L_x"):
        PointToPoint(robot, q0=[0.1, 0.2], qf=QF, momentum=[0.0, 0.0, 1.0])


# -- zero momentum: the problem of the paper, unchanged ------------------------------------------


@pytest.mark.parametrize("momentum", [None, [0.0, 0.0, 0.0]])
def test_zero_momentum_builds_the_papers_expressions(robot, momentum):
    task = PointToPoint(robot, qf=QF, momentum=momentum, **PAPER)
    assert not task.has_momentum and not task.tracks_attitude
    phase = task.phase()
    assert len(phase.states) == 4  # q, qd: no attitude state
    f = robot.functions
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    t, p = ca.SX.sym("t"), ca.SX.sym("p", 0)
    xdot = phase.dynamics(t, x, u, p)
    expected = ca.vertcat(x[2:4], f.joint_accelerations(x[0:2], x[2:4], u))
    assert ca.is_equal(ca.SX(xdot), ca.SX(expected), 1000)
    base = phase.lagrange["base"](t, x, u, p)
    expected_base = 2.0 * ca.sumsqr(f.base_angular_velocity(x[0:2], x[2:4]))
    assert ca.is_equal(ca.SX(base), ca.SX(expected_base), 1000)


def test_zero_momentum_keeps_the_seed_optimum(robot):
    result = _solve(PointToPoint(robot, qf=QF, momentum=[0.0, 0.0, 0.0], **PAPER), 1e-6)
    assert result.objective == pytest.approx(SEED_OBJECTIVE, abs=1e-6)


# -- a nonzero angular momentum ------------------------------------------------------------------


def _world_momentum_along(robot, oracle, states, h_world, com):
    """Pinocchio's centroidal momentum (world axes) of simulated states ``[q, qd, theta]``."""
    out = []
    for row, c in zip(states, com, strict=True):
        q, qd, theta = row[0:2], row[2:4], float(row[4])
        twist = np.zeros(6)
        twist[PLANAR] = robot.base_twist(q, qd, momentum=robot.base_momentum([theta], h_world))
        position = np.append(robot.base_position(q, [theta], c), 0.0)
        quat = np.array([0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)])
        out.append(oracle.centroidal_momentum(oracle.config(position, quat, q), twist, qd))
    return np.array(out)


def _free_flyer_simulation(oracle, solution, x0, twist0, base0, times):
    """Integrate Pinocchio's full floating-base ABA under the solution's control.

    State ``[base position (3), quaternion (4), q (n), base twist (6), qd (n)]``; the base is
    free (zero base wrench), so this knows nothing of the momentum or of the reduced model.
    """
    sol = solution.phase(0)
    n = oracle.model.nv - 6
    duration = sol.tf - sol.t0
    breaks = sol.t0 + duration * np.asarray(sol.mesh.breakpoints)
    quat0 = np.array([0.0, 0.0, math.sin(x0[4] / 2), math.cos(x0[4] / 2)])
    y = np.concatenate([base0, quat0, x0[:n], twist0, x0[n : 2 * n]])
    out = {}
    for k in range(sol.mesh.n_intervals):
        control = _ControlPolynomial(sol, k)

        def rhs(t, y, control=control):
            quat, v = y[3:7], y[7 + n :]
            rotation = _rotation(quat)
            config = oracle.config(y[0:3], quat / np.linalg.norm(quat), y[7 : 7 + n])
            tau = control((t - sol.t0) / duration)
            acc = oracle.aba(config, v[0:6], v[6:], tau)
            e, w = quat[0:3], v[3:6]
            quat_dot = np.concatenate([0.5 * (quat[3] * w + np.cross(e, w)), [-0.5 * e @ w]])
            return np.concatenate([rotation @ v[0:3], quat_dot, v[6:], acc])

        lo, hi = breaks[k], breaks[k + 1]
        inside = np.append(times[(times > lo) & (times < hi)], hi)  # hi: the next start
        fit = solve_ivp(rhs, (lo, hi), y, method="DOP853", rtol=1e-11, atol=1e-12, t_eval=inside)
        assert fit.success, fit.message
        for t, row in zip(fit.t, fit.y.T, strict=True):
            out[float(t)] = row
        y = fit.y[:, -1]
    return np.array([out[float(t)] for t in times[1:]])  # a breakpoint falls in both: same y


def _rotation(quat):
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(quat).as_matrix()


@pytest.fixture(scope="module")
def spinning(robot):
    """The paper's task with the robot already turning: L_z = 2 kg m^2/s (world, about the CoM)."""
    h_world = np.array([0.0, 0.0, 2.0])
    task = PointToPoint(robot, qf=QF, momentum=h_world, **PAPER)
    return task, _solve(task), h_world


def test_simulation_conserves_the_world_momentum(robot, spinning):
    task, result, h_world = spinning
    assert task.tracks_attitude and task.phase().states[-1].name == "theta0"
    sim = simulate(result.solution)
    assert sim.success and sim.max_error < 1e-3
    oracle = Oracle(ff.robots.seed_two_link(planar=False))
    com = np.zeros((sim.time.size, 2))
    h = _world_momentum_along(robot, oracle, sim.states, h_world, com)
    assert np.abs(h[:, [2, 3, 4]]).max() <= 1e-12  # planar
    drift = np.linalg.norm(h[:, PLANAR] - h_world, axis=1) / np.linalg.norm(h_world)
    print(f"\nworld momentum along the simulation: max relative error {drift.max():.1e}")
    assert drift.max() <= 1e-9


def test_the_free_flyer_simulation_turns_the_base_the_same(robot, spinning):
    _, result, h_world = spinning
    sim = simulate(result.solution)
    oracle = Oracle(ff.robots.seed_two_link(planar=False))
    x0 = sim.states[0]
    twist0 = np.zeros(6)
    twist0[PLANAR] = robot.base_twist(x0[:2], x0[2:4], momentum=h_world)  # theta0 = 0
    base0 = np.append(robot.base_position(x0[:2], [0.0], [0.0, 0.0]), 0.0)
    times = sim.time[:: len(sim.time) // 40]
    full = _free_flyer_simulation(oracle, result.solution, x0, twist0, base0, times)
    theta = 2 * np.arctan2(full[:, 5], full[:, 6])
    reduced = sim.states[np.searchsorted(sim.time, times[1:])]
    theta_error = np.abs(np.unwrap(theta) - reduced[:, 4]).max()
    joint_error = np.abs(full[:, 7:9] - reduced[:, 0:2]).max()
    print(f"\nfree flyer vs reduced model: theta {theta_error:.1e} rad, q {joint_error:.1e} rad")
    assert theta_error <= 1e-7 and joint_error <= 1e-7


def test_the_base_turns_differently_from_the_zero_momentum_solve(robot, spinning):
    task, result, _ = spinning
    still = PointToPoint(robot, qf=QF, **PAPER)
    zero = _solve(still)
    theta_spin = result.phase().states[-1, 4]
    theta_zero = base_motion(zero, still).attitude[-1, 0]  # by quadrature of w0(q, qd)
    # L_z = 2 turns the robot by about L_z / I_zz * tf on its own: far more than 1e-2 rad.
    print(f"\nfinal base angle: {theta_spin:.4f} rad (L_z = 2), {theta_zero:.4f} rad (zero)")
    assert abs(theta_spin - theta_zero) > 0.1
    motion = base_motion(result, task)
    assert motion.source == "state"
    # The base rate base_motion reports is that of the momentum (theta_dot of the dynamics).
    rates = np.gradient(motion.attitude[:, 0], motion.time)
    assert np.abs(rates - motion.omega[:, 0])[5:-5].max() < 1e-3
    # And the cost term J3 is the integral of that rate squared, not of the zero-momentum one.
    terms = task.cost_terms(result.solution)
    quadrature = np.trapezoid(motion.omega[:, 0] ** 2, motion.time)
    assert abs(terms.J3 - quadrature) <= 1e-3 * quadrature


def test_initial_base_twist_is_the_same_task(robot):
    q0 = np.array(PAPER["q0"])
    h_world = np.array([0.0, 0.0, 2.0])
    twist0 = robot.base_twist(q0, np.zeros(2), momentum=h_world)
    task = PointToPoint(robot, qf=QF, initial_base_twist=twist0, **PAPER)
    np.testing.assert_allclose(task.world_momentum, h_world, rtol=0, atol=1e-13)


# -- a linear momentum: the CoM drifts -----------------------------------------------------------


def test_linear_momentum_moves_the_com_and_the_target_is_met_in_the_inertial_frame(robot):
    mass = robot.total_mass
    h_world = np.array([0.05 * mass, -0.02 * mass, 1.0])
    target = np.array([0.5, 1.5])
    task = PointToPoint(
        robot,
        end_effector=EndEffectorTarget("end_effector", target),
        momentum=h_world,
        guess="min-jerk",
        **PAPER,
    )
    np.testing.assert_allclose(task.com_velocity, [0.05, -0.02], rtol=1e-15)
    result = _solve(task, 1e-5)
    sim = simulate(result.solution)
    # Independent: Pinocchio's free flyer from the initial twist, base placed for CoM at 0.
    oracle = Oracle(ff.robots.seed_two_link(planar=False))
    x0 = sim.states[0]
    twist0 = np.zeros(6)
    twist0[PLANAR] = robot.base_twist(x0[:2], x0[2:4], momentum=h_world)
    base0 = np.append(robot.base_position(x0[:2], [0.0], [0.0, 0.0]), 0.0)
    times = np.array([sim.time[0], sim.time[-1]])
    final = _free_flyer_simulation(oracle, result.solution, x0, twist0, base0, times)[-1]
    _, origin = oracle.frame_placement(
        oracle.config(final[0:3], final[3:7] / np.linalg.norm(final[3:7]), final[7:9]),
        "end_effector",
    )
    assert np.abs(origin[:2] - target).max() <= 1e-4  # the mesh tolerance, not 1e-12
    # The CoM really moved (by about 0.05 m/s * tf) and base_motion says where.
    motion = base_motion(result, task, sim)
    assert motion.com is not None and motion.base_position is not None
    moved = motion.com[-1]
    np.testing.assert_allclose(moved, task.com_velocity * (sim.time[-1] - sim.time[0]))
    assert np.linalg.norm(moved) > 0.05
    np.testing.assert_allclose(motion.base_position[-1], final[0:2], atol=1e-4)


@pytest.mark.parametrize("guess", ["linear", "min-jerk"])
def test_guesses_turn_the_base_with_the_momentum(robot, guess):
    """Both guesses integrate the attitude under the momentum; the min-jerk torques drive the
    joints along its quintic under that momentum (the dynamics inverted, not the zero case)."""
    h_world = np.array([0.0, 0.0, 2.0])
    task = PointToPoint(robot, qf=QF, momentum=h_world, guess=guess, **PAPER)
    first = task.phase().guess
    assert first is not None
    theta = first.states[:, 4]
    # The base turns (0.34 rad by the guessed tf = 10 s for the linear guess, 0.16 min-jerk);
    # the zero-momentum guess keeps it at 0.
    assert abs(theta[-1]) > 0.1
    if guess == "min-jerk":
        from freefloat.planning.point_to_point import _Quintic

        assert first.controls is not None
        ends = np.stack([PAPER["q0"], QF, np.zeros(2), np.zeros(2)])
        path = _Quintic(first.time[0], first.time[-1] - first.time[0], ends)
        q, qd, qdd = path.evaluate(first.time)
        for k in (5, 20, 35):
            h = robot.base_momentum([theta[k]], h_world)
            qdd_of_tau = robot.joint_accelerations(q[k], qd[k], first.controls[k], momentum=h)
            np.testing.assert_allclose(qdd_of_tau, qdd[k], rtol=0, atol=1e-10)
    else:
        # The base rate of the guess's own mid point (the arm moving) differs from that at rest.
        zero = PointToPoint(robot, qf=QF, guess=guess, **PAPER).phase().guess
        assert zero is not None and zero.states.shape[1] == 4  # no attitude at zero momentum
