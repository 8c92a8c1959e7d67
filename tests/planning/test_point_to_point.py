"""Point-to-point planning on the paper's planar robot: cost terms, base attitude, targets, bounds.

Checks are made against computations that do not go through the task's own code: scipy
quadrature of the solution's interpolants, the planar geometry of Table 1 written out by hand,
and the DOP853 re-simulation.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.integrate import quad

import freefloat as ff
from freefloat._core.errors import ModelError, ProblemDefinitionError
from freefloat.planning import CostTerms, EndEffectorTarget, PointToPoint, Weights
from freefloat.refinement import HPAdaptive, PHAdaptive
from freefloat.verify import simulate

PI = math.pi
PAPER = {
    "q0": [PI / 14, PI / 19],
    "rate_bounds": (-1.0, 1.0),
    "torque_bounds": ([-10.0, -8.0], [10.0, 8.0]),
    "weights": Weights(time=0.7, effort=0.1, base=2.0),
}
"""Table 2 of the paper and its weights (the joint target is added per test)."""

QF = [PI / 3, 4 * PI / 5]
SEED_OBJECTIVE = 4.7271916
"""J of the paper's experiment at tolerance 1e-6 (all methods agree to 1e-11; see
tests/planning/test_seed_acceptance.py); used only to show that a bound is active."""


@pytest.fixture(scope="module")
def robot():
    return ff.robots.get("seed_two_link")


def _solve(task: PointToPoint, tolerance: float, scheme=None, refiner=PHAdaptive):
    result = ff.solve(
        task.problem(),
        ff.Mesh.uniform(1, 10),
        scheme=scheme or ff.Radau(),
        refiner=refiner(tolerance=tolerance),
    )
    assert result.status is ff.Status.SOLVED, result.message
    return result


def _omega(robot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Base angular velocity at rows of q, qd (planar: shape (m,))."""
    f = robot.functions.base_angular_velocity
    return np.array([float(np.asarray(f(a, b)).ravel()[0]) for a, b in zip(q, qd, strict=True)])


def _integral(fun, phase) -> float:
    """Adaptive quadrature of ``fun(t)`` over the phase, interval by interval (smooth pieces)."""
    edges = phase.t0 + (phase.tf - phase.t0) * np.asarray(phase.mesh.breakpoints)
    return sum(
        quad(fun, lo, hi, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        for lo, hi in itertools.pairwise(edges)
    )


# -- weights and task validation ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"time": -0.1}, "weights: time: expected a finite number >= 0, got -0.1"),
        ({"effort": math.nan}, "weights: effort: expected a finite number >= 0, got nan"),
        ({"base": math.inf}, "weights: base: expected a finite number >= 0, got inf"),
        ({"time": True}, "weights: time: expected a number >= 0, got True"),
        ({"time": "0.7"}, "weights: time: expected a number >= 0, got '0.7'"),
        ({}, "at least one positive weight"),
        ({"time": 0, "effort": 0.0, "base": 0}, "got all zero"),
    ],
)
def test_weights_validation(kwargs, fragment):
    with pytest.raises(ProblemDefinitionError, match="Fix:") as caught:
        Weights(**kwargs)
    assert fragment in str(caught.value)


def test_task_validation(robot):
    with pytest.raises(ProblemDefinitionError, match="task: weights: expected a Weights"):
        PointToPoint(robot, q0=[0, 0], qf=[1, 1], weights={"time": 1.0})  # type: ignore[arg-type]
    with pytest.raises(ProblemDefinitionError, match="task: robot: expected a FreeFloatingRobot"):
        PointToPoint("seed_two_link", q0=[0, 0], qf=[1, 1])  # type: ignore[arg-type]
    with pytest.raises(ProblemDefinitionError, match="a joint target qf or an end_effector"):
        PointToPoint(robot, q0=[0, 0])
    with pytest.raises(ModelError, match="got 'hand'"):
        PointToPoint(robot, q0=[0, 0], end_effector=EndEffectorTarget("hand", [1, 1]))
    with pytest.raises(
        ProblemDefinitionError, match=r"max_base_rotation: expected an angle in \(0, pi\]"
    ):
        PointToPoint(robot, q0=[0, 0], qf=[1, 1], max_base_rotation=4.0).phase()
    with pytest.raises(ProblemDefinitionError, match="base_attitude_final: expected an angle"):
        PointToPoint(robot, q0=[0, 0], qf=[1, 1], base_attitude_final=[0.1, 0.2]).phase()


def test_any_weight_may_be_zero(robot):
    """Only the weighted terms enter the cost: effort alone gives no Mayer term, no base term."""
    phase = PointToPoint(robot, q0=[0, 0], qf=[1, 1], tf=5.0, weights=Weights(effort=1.0)).phase()
    assert phase.mayer is None
    assert set(phase.lagrange) == {"effort"}


# -- cost terms and the base attitude -------------------------------------------------------------


@pytest.fixture(scope="module")
def seed(robot):
    """The paper's task with the base angle in the state (an inactive rotation bound of pi)."""
    task = PointToPoint(robot, qf=QF, max_base_rotation=PI, **PAPER)
    assert task.tracks_attitude
    return task, _solve(task, 1e-6)


def test_cost_terms_against_scipy_quadrature(seed, robot):
    task, result = seed
    phase = result.phase()
    terms = task.cost_terms(result.solution)
    assert isinstance(terms, CostTerms)
    assert phase.tf - phase.t0 == terms.J1
    # u is a polynomial per interval (degree N-1), so Gauss-Radau quadrature of u^T u is exact.
    j2 = _integral(lambda t: float(np.sum(phase.control(np.array([t])) ** 2)), phase)
    assert pytest.approx(j2, rel=1e-11) == terms.J2

    # w0(q, qd) is not a polynomial: quadrature of the interpolants agrees to the mesh accuracy.
    def w0_squared(t: float) -> float:
        x = phase.state(np.array([t]))
        return float(_omega(robot, x[:, :2], x[:, 2:4])[0] ** 2)

    j3 = _integral(w0_squared, phase)
    assert pytest.approx(j3, rel=1e-6) == terms.J3
    w = PAPER["weights"]
    total = w.time * terms.J1 + w.effort * terms.J2 + w.base * terms.J3
    assert total == pytest.approx(result.objective, rel=1e-12)
    assert result.objective == pytest.approx(SEED_OBJECTIVE, rel=1e-7)


def test_base_angle_state_is_the_integral_of_the_base_rate(seed, robot):
    _, result = seed
    phase = result.phase()
    assert phase.state_names[4] == "theta0"

    def w0(t: float) -> float:
        x = phase.state(np.array([t]))
        return float(_omega(robot, x[:, :2], x[:, 2:4])[0])

    edges = [phase.t0, *phase.time[1:]]
    pieces = [quad(w0, a, b, epsabs=1e-13, epsrel=1e-12)[0] for a, b in itertools.pairwise(edges)]
    integral = np.concatenate([[0.0], np.cumsum(pieces)])
    np.testing.assert_allclose(phase.states[:, 4], integral, rtol=0, atol=1e-6)
    assert abs(phase.states[-1, 4]) > 0.5  # the base turns a lot (0.77 rad): a real check
    sim = simulate(result.solution)
    assert abs(sim.final_error[4]) < 1e-6


def test_tracking_the_attitude_does_not_change_the_optimum(seed, robot):
    _, result = seed
    plain = _solve(PointToPoint(robot, qf=QF, **PAPER), 1e-6)
    assert not PointToPoint(robot, qf=QF, **PAPER).tracks_attitude
    assert plain.objective == pytest.approx(result.objective, rel=1e-7)


# -- end-effector target, base attitude bound and final attitude ---------------------------------


def _table1_end_effector(q: np.ndarray, theta0: float) -> np.ndarray:
    """End-effector position of the paper's robot written out by hand (Table 1: m, a, b).

    Bodies along their x axes; the system CoM is the origin (zero linear momentum keeps it
    fixed), which fixes the base position.
    """
    masses, a, b = (40.0, 4.0, 3.0), (0.5, 0.5, 0.5), (0.5, 0.5, 0.5)
    angles = np.cumsum([theta0, q[0], q[1]])
    axis = np.array([[math.cos(t), math.sin(t)] for t in angles])
    # CoM of body i relative to the base CoM, then the end effector.
    c1 = b[0] * axis[0] + a[1] * axis[1]
    c2 = c1 + b[1] * axis[1] + a[2] * axis[2]
    end = c2 + b[2] * axis[2]
    base = -(masses[1] * c1 + masses[2] * c2) / sum(masses)
    return base + end


def test_end_effector_target_is_reached(robot):
    target = np.array([0.5, 1.5])
    task = PointToPoint(
        robot, end_effector=EndEffectorTarget("end_effector", target, orientation=1.2), **PAPER
    )
    result = _solve(task, 1e-3)
    xf = result.phase().states[-1]
    q, theta0 = xf[:2], float(xf[4])
    np.testing.assert_allclose(_table1_end_effector(q, theta0), target, rtol=0, atol=1e-6)
    f = robot.functions
    base = f.base_position(q, [theta0], np.zeros(2))
    position = np.asarray(f.frame_position("end_effector")(q, base, [theta0])).ravel()
    np.testing.assert_allclose(position, target, rtol=0, atol=1e-6)
    # Planar orientation: the angle of the last link, theta0 + q1 + q2, modulo 2 pi.
    angle = theta0 + q[0] + q[1]
    assert math.remainder(angle - 1.2, 2 * PI) == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.abs(xf[2:4]) < 1e-9)  # at rest (qdf defaults to zero)


@pytest.mark.parametrize("scheme", [ff.Radau(), ff.Gauss()], ids=["radau", "gauss"])
def test_max_base_rotation_is_respected_along_the_solution(robot, scheme):
    limit, tolerance = 0.7, 1e-4  # the free optimum turns the base by 0.77 rad
    task = PointToPoint(robot, qf=QF, max_base_rotation=limit, **PAPER)
    result = _solve(task, tolerance, scheme=scheme, refiner=HPAdaptive)
    phase = result.phase()
    theta = phase.states[:, 4]
    # At every state point, the final one included (it is not a collocation node): to IPOPT's
    # tolerance. Before the final bound was added, tf was 7e-7 (Radau), 5e-6 (Gauss) outside.
    assert np.max(np.abs(theta)) <= limit + 1e-7
    assert np.max(np.abs(theta)) >= limit - 1e-6  # the bound is active ...
    assert result.objective > SEED_OBJECTIVE + 1.0  # ... and costs something
    dense = phase.state(np.linspace(phase.t0, phase.tf, 2001))[:, 4]
    assert np.max(np.abs(dense)) <= limit + 1e-5
    sim = simulate(result.solution)
    assert np.max(np.abs(sim.states[:, 4])) <= limit + 10 * tolerance


def test_final_base_attitude_target(robot):
    task = PointToPoint(robot, qf=QF, base_attitude_final=-0.7, **PAPER)
    result = _solve(task, 1e-3)
    assert result.phase().states[-1, 4] == pytest.approx(-0.7, abs=1e-8)
    assert result.phase().states[0, 4] == 0.0


# -- spatial: one tiny check (no solve) ---------------------------------------------------------


def test_spatial_task_builds_and_its_dynamics_evaluate():
    robot = ff.robots.get("satellite_iiwa14")
    n = robot.n_joints
    task = PointToPoint(
        robot,
        q0=np.zeros(n),
        end_effector=EndEffectorTarget(robot.frame_names[-1], [0.5, 0.2, 1.0]),
        max_base_rotation=0.2,
        weights=Weights(time=1.0, effort=0.1, base=1.0),
    )
    phase = task.phase()
    assert phase.state_names[2 * n :] == ("e0_x", "e0_y", "e0_z", "n0")
    names = {c.name for c in phase.boundary_constraints}
    assert {"end_effector_position", "base_rotation_final"} <= names
    assert "unit_quaternion_final" not in names  # the targets read the normalised quaternion
    rng = np.random.default_rng(0)
    quaternion = np.array([0.0, 0.0, 0.0, 1.0])
    x = np.concatenate([0.3 * rng.standard_normal(n), 0.2 * rng.standard_normal(n), quaternion])
    u = rng.standard_normal(n)
    xdot, path, integrands = phase.functions.continuous(0.0, x, u, [])
    xdot = np.asarray(xdot).ravel()
    assert xdot.shape == (2 * n + 4,) and np.all(np.isfinite(xdot))
    np.testing.assert_array_equal(xdot[:n], x[n : 2 * n])  # q' = qd
    # The quaternion rate is orthogonal to the quaternion (the norm is preserved).
    assert abs(float(xdot[2 * n :] @ quaternion)) < 1e-12
    assert float(np.asarray(path).ravel()[0]) == pytest.approx(1.0)  # no rotation yet
    assert np.all(np.asarray(integrands) >= 0)


def test_spatial_targets_read_the_quaternion_normalised():
    """Scaling the state's quaternion leaves every attitude-dependent target unchanged.

    The transcription does not keep the quaternion's norm exactly; the targets must not depend
    on it (a norm constraint instead made the 7-DOF reach's first NLP take 509 iterations).
    """
    robot = ff.robots.get("satellite_iiwa14")
    n = robot.n_joints
    final = np.array([0.0, 0.0, np.sin(0.05), np.cos(0.05)])
    task = PointToPoint(
        robot,
        q0=np.zeros(n),
        end_effector=EndEffectorTarget(robot.frame_names[-1], [0.5, 0.2, 1.0], np.eye(3)),
        max_base_rotation=0.2,
        base_attitude_final=final,
        weights=Weights(time=1.0),
    )
    phase = task.phase()
    rng = np.random.default_rng(1)
    quaternion = np.array([0.1, -0.2, 0.05, 0.97])
    quaternion /= np.linalg.norm(quaternion)
    joints = np.concatenate([0.3 * rng.standard_normal(n), np.zeros(n)])
    x_unit, x_scaled = (np.concatenate([joints, s * quaternion]) for s in (1.0, 1.03))
    for constraint in phase.boundary_constraints:
        if constraint.name in (
            "end_effector_position",
            "end_effector_orientation",
            "base_attitude_final",
            "base_rotation_final",
        ):
            a = np.asarray(constraint.function(0.0, x_unit, 8.0, x_unit, [])).ravel()
            b = np.asarray(constraint.function(0.0, x_scaled, 8.0, x_scaled, [])).ravel()
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12, err_msg=constraint.name)
    (rotation,) = [c for c in phase.path_constraints if c.name == "base_rotation"]
    u = np.zeros(n)
    np.testing.assert_allclose(
        float(rotation.function(0.0, x_scaled, u, [])),
        float(rotation.function(0.0, x_unit, u, [])),
        rtol=1e-12,
    )


def test_the_phase_is_built_once_and_not_pickled():
    """The same immutable Phase comes back (its derivative caches key on it); a pickled task
    leaves it behind (it holds CasADi Functions) and builds its own."""
    import pickle

    task = PointToPoint(ff.robots.seed_two_link(), q0=[0.0, 0.0], qf=[0.5, 0.5])
    phase = task.phase()
    assert task.phase() is phase and task.problem().phases[0] is phase
    copy = pickle.loads(pickle.dumps(task))
    assert "_built_phase" not in copy.__dict__
    assert copy.phase() is not phase and copy.phase().state_names == phase.state_names
