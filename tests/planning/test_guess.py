"""The first-NLP guesses of :class:`PointToPoint`: ``"linear"`` (default) and ``"min-jerk"``.

The min-jerk guess is checked against what it claims without going through its own code: the
closed-form minimum-jerk polynomial written out here, finite differences of its own samples,
the forward dynamics ``robot.joint_accelerations`` (the guess inverts them), and an independent
``solve_ivp`` integration of the base rate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.planning import EndEffectorTarget, PointToPoint, Weights
from freefloat.planning.point_to_point import GUESS_SAMPLES

PI = math.pi
Q0 = np.array([PI / 14, PI / 19])
QF = np.array([PI / 3, 4 * PI / 5])
PAPER = {
    "q0": Q0,
    "rate_bounds": (-1.0, 1.0),
    "torque_bounds": ([-10.0, -8.0], [10.0, 8.0]),
    "weights": Weights(time=0.7, effort=0.1, base=2.0),
    "guess": "min-jerk",
}
"""Table 2 of the paper (free final time in [0.1, 100]: the guess takes tf = 10 s), with the
min-jerk guess these tests are about."""


@pytest.fixture(scope="module")
def robot():
    return ff.robots.get("seed_two_link")


def _guess(task: PointToPoint) -> ff.Guess:
    return task.phase().guess


def _minimum_jerk(s: np.ndarray, T: float, q0: np.ndarray, qf: np.ndarray):
    """Flash & Hogan's rest-to-rest profile and its first two time derivatives, by hand."""
    d = qf - q0
    q = q0 + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, d)
    qd = np.outer(30 * s**2 - 60 * s**3 + 30 * s**4, d) / T
    qdd = np.outer(60 * s - 180 * s**2 + 120 * s**3, d) / T**2
    return q, qd, qdd


def test_default_is_linear_and_min_jerk_is_sampled_densely(robot):
    default = {key: value for key, value in PAPER.items() if key != "guess"}
    assert PointToPoint(robot, qf=QF, **default).guess == "linear"
    task = PointToPoint(robot, qf=QF, **PAPER)
    guess = _guess(task)
    assert guess.time.shape == (GUESS_SAMPLES,)
    assert guess.time[0] == 0.0 and guess.time[-1] == 10.0
    assert guess.controls is not None and guess.controls.shape == (GUESS_SAMPLES, 2)


def test_boundary_conditions_hold_exactly(robot):
    guess = _guess(PointToPoint(robot, qf=QF, **PAPER))
    np.testing.assert_array_equal(guess.states[0], np.concatenate([Q0, [0.0, 0.0]]))
    np.testing.assert_array_equal(guess.states[-1], np.concatenate([QF, [0.0, 0.0]]))


def test_nonzero_end_rates_are_matched_with_zero_end_accelerations(robot):
    qd0, qdf = np.array([0.2, -0.1]), np.array([0.05, 0.3])
    task = PointToPoint(robot, qf=QF, qd0=qd0, qdf=qdf, tf=4.0, **PAPER)
    guess = _guess(task)
    n = 2
    np.testing.assert_array_equal(guess.states[0], np.concatenate([Q0, qd0]))
    np.testing.assert_array_equal(guess.states[-1], np.concatenate([QF, qdf]))
    # Zero acceleration at both ends: the end torques are those that hold qdd = 0.
    assert guess.controls is not None
    for row in (0, -1):
        q, qd = guess.states[row, :n], guess.states[row, n:]
        qdd = robot.joint_accelerations(q, qd, guess.controls[row])
        np.testing.assert_allclose(qdd, 0.0, atol=1e-10)


def test_end_effector_target_guess_ends_at_the_inverse_kinematics(robot):
    target = EndEffectorTarget("end_effector", position=[0.9, 1.3])
    task = PointToPoint(robot, end_effector=target, **PAPER)
    guess = _guess(task)
    np.testing.assert_array_equal(guess.states[0, :2], Q0)
    np.testing.assert_array_equal(guess.states[-1, :2], task._reaching_configuration(Q0))
    np.testing.assert_array_equal(guess.states[[0, -1], 2:4], 0.0)
    assert guess.states[0, 4] == 0.0  # the base angle starts where the task says


def test_positions_follow_the_minimum_jerk_polynomial(robot):
    guess = _guess(PointToPoint(robot, qf=QF, tf=6.0, **PAPER))
    s = guess.time / 6.0
    q, qd, _ = _minimum_jerk(s, 6.0, Q0, QF)
    np.testing.assert_allclose(guess.states[:, :2], q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(guess.states[:, 2:4], qd, rtol=0, atol=1e-14)


def test_rates_are_the_derivative_of_the_positions(robot):
    guess = _guess(PointToPoint(robot, qf=QF, tf=6.0, **PAPER))
    h = guess.time[1] - guess.time[0]
    q, qd = guess.states[:, :2], guess.states[:, 2:4]
    central = (q[2:] - q[:-2]) / (2 * h)
    # Central differences err by h^2/6 |q'''|; q''' <= 60 |qf - q0| / T^3 for this profile.
    bound = h**2 / 6 * 60 * np.abs(QF - Q0) / 6.0**3
    assert np.all(np.abs(central - qd[1:-1]) <= 1.01 * bound)
    assert np.abs(central - qd[1:-1]).max() > 0.1 * bound.max()  # the bound is not vacuous


def test_torques_are_the_inverse_dynamics_along_the_path(robot):
    task = PointToPoint(robot, qf=QF, tf=6.0, **PAPER)
    guess = _guess(task)
    assert guess.controls is not None
    _, _, qdd = _minimum_jerk(guess.time / 6.0, 6.0, Q0, QF)
    lo, hi = np.array([-10.0, -8.0]), np.array([10.0, 8.0])
    assert np.all((guess.controls > lo) & (guess.controls < hi))  # none clipped here
    for k in range(len(guess.time)):
        q, qd = guess.states[k, :2], guess.states[k, 2:4]
        np.testing.assert_allclose(
            robot.joint_accelerations(q, qd, guess.controls[k]), qdd[k], rtol=1e-9, atol=1e-12
        )


def test_torques_and_rates_are_clipped_into_their_bounds(robot):
    """A fast motion: the path is kept whole and only its samples are clipped."""
    bounds = {**PAPER, "rate_bounds": (-0.5, 0.5), "torque_bounds": (-0.05, 0.05)}
    task = PointToPoint(robot, qf=QF, tf=2.0, **bounds)
    guess = _guess(task)
    assert guess.controls is not None
    _, qd, _ = _minimum_jerk(guess.time / 2.0, 2.0, Q0, QF)
    assert np.abs(qd).max() > 0.5  # the path's peak rate exceeds the bound...
    np.testing.assert_allclose(guess.states[:, 2:4], np.clip(qd, -0.5, 0.5), atol=1e-13)
    assert np.abs(guess.states[:, 2:4]).max() == 0.5  # ...and its samples clipped
    assert np.abs(guess.controls).max() == 0.05
    q, _, _ = _minimum_jerk(guess.time / 2.0, 2.0, Q0, QF)
    np.testing.assert_allclose(guess.states[:, :2], q, atol=1e-13)  # positions are not


def test_planar_base_angle_agrees_with_an_independent_integration(robot):
    task = PointToPoint(robot, qf=QF, tf=6.0, max_base_rotation=PI, base_attitude0=0.3, **PAPER)
    guess = _guess(task)
    assert guess.states.shape == (GUESS_SAMPLES, 5)

    def w0(t: float, theta: np.ndarray) -> list[float]:
        q, qd, _ = _minimum_jerk(np.array([t / 6.0]), 6.0, Q0, QF)
        return [float(robot.base_angular_velocity(q[0], qd[0])[0])]

    fit = solve_ivp(
        w0, (0.0, 6.0), [0.3], method="DOP853", t_eval=guess.time, rtol=1e-12, atol=1e-12
    )
    assert fit.success
    np.testing.assert_allclose(guess.states[:, 4], fit.y[0], rtol=0, atol=1e-7)
    assert abs(guess.states[-1, 4] - 0.3) > 0.1  # the base turns: the check is not vacuous


def test_spatial_attitude_guess_is_a_unit_quaternion_that_turns():
    robot = ff.robots.get("satellite_iiwa14")
    n = robot.n_joints
    task = PointToPoint(
        robot,
        q0=np.zeros(n),
        qf=np.full(n, 0.4),
        tf=8.0,
        max_base_rotation=0.5,
        guess="min-jerk",
    )
    guess = _guess(task)
    quaternions = guess.states[:, 2 * n :]
    np.testing.assert_array_equal(quaternions[0], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, rtol=0, atol=1e-15)
    assert 1.0 - quaternions[-1, 3] > 1e-6
    # Its rate is the attitude derivative of the zero-momentum base rate (central differences).
    h = guess.time[1] - guess.time[0]
    k = GUESS_SAMPLES // 2
    q, qd = guess.states[k, :n], guess.states[k, n : 2 * n]
    rate = robot.attitude_derivative(quaternions[k], robot.base_angular_velocity(q, qd))
    central = (quaternions[k + 1] - quaternions[k - 1]) / (2 * h)
    np.testing.assert_allclose(central, rate, rtol=0, atol=1e-2 * np.abs(rate).max())


def test_linear_guess_is_the_three_row_one(robot):
    task = PointToPoint(robot, qf=QF, **{**PAPER, "guess": "linear"})
    guess = _guess(task)
    np.testing.assert_array_equal(guess.time, [0.0, 5.0, 10.0])
    np.testing.assert_allclose(guess.states[1], [*(0.5 * (Q0 + QF)), *(0.15 * (QF - Q0))])
    np.testing.assert_array_equal(guess.states[[0, 2], 2:], 0.0)


@pytest.mark.parametrize(
    ("value", "fragments"),
    [
        ("min_jerk", ["got 'min_jerk'", "Did you mean 'min-jerk'?"]),
        ("cubic", ["got 'cubic'", 'one of "linear" or "min-jerk"']),
        (3, ["got 3"]),
        (None, ["got None"]),
    ],
)
def test_guess_kind_is_validated(robot, value, fragments):
    with pytest.raises(ProblemDefinitionError, match="task: guess: expected") as caught:
        PointToPoint(robot, qf=QF, **{**PAPER, "guess": value})
    message = str(caught.value)
    assert "Fix:" in message
    for fragment in fragments:
        assert fragment in message, message


@pytest.mark.parametrize("kind", ["min-jerk", "linear"])
def test_both_guesses_reach_the_same_optimum(robot, kind):
    task = PointToPoint(robot, qf=QF, **{**PAPER, "guess": kind})
    result = ff.solve(task.problem(), ff.Mesh.uniform(1, 10), refiner=ff.HPAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    assert result.objective == pytest.approx(4.7271916033, rel=1e-9)
