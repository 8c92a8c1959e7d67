"""The tumbling target: torque-free rigid-body motion against closed forms and an independent RK4.

References: the torque-free motion of an axisymmetric body (``I_1 = I_2 = A``, ``I_3 = C``):
the body-frame angular velocity keeps ``w_3`` and turns ``(w_1, w_2)`` at the rate
``Omega = (C - A) / A * w_3`` about the symmetry axis, and the symmetry axis precesses about the
fixed angular momentum ``L`` at ``|L| / A`` (Goldstein, Poole & Safko, *Classical Mechanics*,
3rd ed., 2002, §5.6, the force-free symmetric top; Landau & Lifshitz,
*Mechanics*, 3rd ed., §33). So ``R(t) = exp(|L| t / A [L^]x) R0 exp(-Omega t [e_3]x)``:
its rate is ``R [w]x`` with ``w = R^T L / A - Omega e_3``, the body rate above.
"""

from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from freefloat._core.errors import ModelError
from freefloat.models import TargetBody

MEASURED: dict[str, float] = {}


def _record(name: str, error: float) -> None:
    MEASURED[name] = max(MEASURED.get(name, 0.0), error)


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    print("\nlargest errors:", {k: f"{v:.1e}" for k, v in MEASURED.items()})


def _tumbling(seed: int = 0) -> TargetBody:
    """A general (triaxial) body in random principal axes, tumbling near its middle axis."""
    rng = np.random.default_rng(seed)
    axes = Rotation.random(random_state=seed).as_matrix()
    inertia = axes @ np.diag([120.0, 150.0, 90.0]) @ axes.T  # kg m^2, I1 + I2 >= I3 holds
    return TargetBody(
        mass=800.0,
        inertia=inertia,
        position=rng.normal(size=3),
        attitude=Rotation.random(random_state=seed + 1).as_quat(),
        velocity=rng.normal(size=3) * 0.05,
        angular_velocity=rng.normal(size=3) * 0.2,
        grapple_point=[0.4, -0.3, 0.9],
        grasp_axis=np.array([1.0, 2.0, 2.0]) / 3.0,
    )


# -- validation ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"mass": 0.0}, r"target: mass: expected a finite mass > 0 \(kg\), got 0.0"),
        ({"mass": "1"}, r"target: mass: expected a mass in kg"),
        ({"inertia": [1.0, 2.0]}, r"target: inertia: expected a 3x3 inertia.*got shape \(2,\)"),
        (
            {"inertia": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
            r"target: inertia: expected a symmetric matrix.*"
            r"Fix: make I\[i\]\[j\] equal I\[j\]\[i\]",
        ),
        (
            {"inertia": [1.0, 1.0, -1.0]},
            r"target: inertia: expected a positive definite inertia.*principal moments \[-1.0",
        ),
        ({"inertia": [1.0, 1.0, 0.0]}, r"target: inertia: expected a positive definite"),
        (
            {"inertia": [1.0, 1.0, 3.0]},
            r"target: inertia: expected principal moments with I_1 \+ I_2 >= I_3",
        ),
        ({"inertia": [1.0, np.inf, 1.0]}, r"target: inertia: expected finite numbers"),
        ({"position": [1.0, 2.0]}, r"target: position: expected 3 numbers \(world frame, m\)"),
        (
            {"attitude": [0.0, 0.0, 0.0, 2.0]},
            r"target: attitude: expected a unit quaternion \[e_x, e_y, e_z, n\].*normalise it",
        ),
        ({"attitude": [0.0, 0.0, 1.0]}, r"target: attitude: expected 4 numbers"),
        (
            {"angular_velocity": [0.0, np.nan, 0.0]},
            r"target: angular_velocity: expected finite numbers",
        ),
        (
            {"grasp_axis": [0.0, 0.0, 2.0]},
            r"target: grasp_axis: expected a unit vector \(body frame\).*of norm 2.*divide it",
        ),
        ({"grapple_point": "a"}, r"target: grapple_point: expected 3 numbers"),
        ({"t0": np.inf}, r"target: t0: expected a finite time"),
    ],
)
def test_validation(kwargs, fragment):
    values = {"mass": 10.0, "inertia": [1.0, 2.0, 2.5], **kwargs}
    with pytest.raises(ModelError, match=fragment):
        TargetBody(**values)


def test_arrays_are_read_only_and_principal_moments_become_a_matrix():
    target = TargetBody(mass=5, inertia=[1.0, 2.0, 2.5])
    np.testing.assert_array_equal(target.inertia, np.diag([1.0, 2.0, 2.5]))
    assert target.mass == 5.0 and isinstance(target.mass, float)
    with pytest.raises(ValueError, match="read-only"):
        target.inertia[0, 0] = 3.0


# -- closed form: the axisymmetric body ----------------------------------------------------------


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    return Rotation.from_rotvec(angle * axis).as_matrix()


@pytest.mark.parametrize(("A", "C"), [(100.0, 60.0), (80.0, 150.0)], ids=["prolate", "oblate"])
def test_axisymmetric_body_matches_the_closed_form(A, C):
    w0 = np.array([0.12, -0.05, 0.4])
    R0 = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    target = TargetBody(
        mass=300.0,
        inertia=[A, A, C],
        attitude=Rotation.from_matrix(R0).as_quat(),
        angular_velocity=w0,
        t0=1.5,
    )
    times = 1.5 + np.linspace(0.0, 60.0, 61)
    tr = target.trajectory(times)
    rate = (C - A) / A * w0[2]  # Omega of Goldstein §5.6
    s = times - 1.5
    w1 = w0[0] * np.cos(rate * s) - w0[1] * np.sin(rate * s)
    w2 = w0[0] * np.sin(rate * s) + w0[1] * np.cos(rate * s)
    expected = np.column_stack([w1, w2, np.full_like(s, w0[2])])
    error = np.abs(tr.angular_velocity_body - expected).max() / np.linalg.norm(w0)
    _record("axisymmetric body rate (relative)", error)
    assert error <= 1e-10
    L = R0 @ (np.diag([A, A, C]) @ w0)
    Lnorm = float(np.linalg.norm(L))
    for k, t in enumerate(s):
        R = (
            _rotation_about(L / Lnorm, Lnorm / A * t)
            @ R0
            @ _rotation_about(np.eye(3)[2], -rate * t)
        )
        error = np.abs(tr.rotation[k] - R).max()
        _record("axisymmetric attitude (closed form)", error)
        assert error <= 1e-9


# -- conservation --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_world_angular_momentum_and_energy_are_conserved(seed):
    target = _tumbling(seed)
    times = np.linspace(0.0, 200.0, 201)  # many tumbles (|w| ~ 0.3 rad/s)
    tr = target.trajectory(times)
    inertia = np.asarray(target.inertia)
    L = np.einsum("kij,jl,kl->ki", tr.rotation, inertia, tr.angular_velocity_body)
    energy = 0.5 * np.einsum(
        "ki,ij,kj->k", tr.angular_velocity_body, inertia, tr.angular_velocity_body
    )
    L0, E0 = (
        target.angular_momentum,
        0.5 * target.angular_velocity @ inertia @ target.angular_velocity,
    )
    dL = np.abs(L - L0).max() / np.linalg.norm(L0)
    dE = np.abs(energy - E0).max() / E0
    _record("world angular momentum (relative)", dL)
    _record("rotational energy (relative)", dE)
    assert dL <= 1e-10 and dE <= 1e-10
    np.testing.assert_allclose(np.linalg.norm(tr.attitude, axis=1), 1.0, rtol=0, atol=1e-15)
    # The motion really tumbles: the body rate changes direction by far more than the tolerance.
    assert np.ptp(tr.angular_velocity_body, axis=0).max() > 0.05
    assert target.kinetic_energy == pytest.approx(
        E0 + 0.5 * 800.0 * target.velocity @ target.velocity
    )


# -- CasADi equations against the numeric ones ---------------------------------------------------


def test_casadi_derivative_equals_the_numeric_one():
    target = _tumbling(4)
    tr = target.trajectory(np.linspace(0.0, 30.0, 7))
    f = target.functions
    x = ca.MX.sym("x", 13)
    inlined = ca.Function("inlined", [x], [target.state_derivative(x)])
    for row in tr.states:
        rotational = row[[3, 4, 5, 6, 10, 11, 12]]
        numeric = target._attitude_rate(0.0, rotational)
        casadi = np.asarray(f.attitude_dynamics(rotational)).ravel()
        assert np.abs(casadi - numeric).max() <= 1e-15 * max(1.0, np.abs(numeric).max()) * 10
        full = np.asarray(f.dynamics(row)).ravel()
        np.testing.assert_allclose(full[[3, 4, 5, 6, 10, 11, 12]], casadi, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(full[0:3], row[7:10])  # r_dot = v
        np.testing.assert_array_equal(full[7:10], 0.0)  # v_dot = 0
        np.testing.assert_allclose(np.asarray(inlined(row)).ravel(), full, rtol=0, atol=1e-15)
        # The derivative is that of the trajectory (central differences of the exact states).
    h = 1e-4
    for t in (3.0, 17.0):
        around = target.trajectory([t - h, t, t + h]).states
        slope = (around[2] - around[0]) / (2 * h)
        derivative = np.asarray(f.dynamics(around[1])).ravel()
        error = np.abs(slope - derivative).max()
        _record("CasADi x_dot vs central difference of the trajectory", error)
        assert error <= 1e-8  # O(h^2) of the difference


def test_grapple_frame_functions_agree_with_the_trajectory():
    target = _tumbling(5)
    times = np.linspace(0.0, 20.0, 11)
    tr = target.trajectory(times)
    for k, row in enumerate(tr.states):
        position, velocity, axis, omega = (
            np.asarray(v).ravel() for v in target.functions.grapple(row)
        )
        np.testing.assert_allclose(position, tr.grapple_position[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(velocity, tr.grapple_velocity[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(axis, tr.grasp_axis[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(omega, tr.angular_velocity[k], rtol=0, atol=1e-14)
        assert abs(np.linalg.norm(axis) - 1.0) <= 1e-14
    # The grapple velocity is the rate of the grapple position (central differences).
    h = 1e-4
    around = target.trajectory([7.0 - h, 7.0, 7.0 + h])
    slope = (around.grapple_position[2] - around.grapple_position[0]) / (2 * h)
    assert np.abs(slope - around.grapple_velocity[1]).max() <= 1e-8
    # At t0 the grapple point is r0 + R0 rho.
    R0 = Rotation.from_quat(target.attitude).as_matrix()
    np.testing.assert_allclose(
        tr.grapple_position[0], target.position + R0 @ target.grapple_point, atol=1e-15
    )


# -- against an independent fixed-step RK4 -------------------------------------------------------


def _rk4(target: TargetBody, t_end: float, steps: int) -> np.ndarray:
    """Classical RK4 of [quat, w] written here from Euler's equations (no freefloat code)."""
    inertia = np.asarray(target.inertia)
    inverse = np.linalg.inv(inertia)

    def f(y):
        e, n, w = y[0:3], y[3], y[4:7]
        return np.concatenate(
            [0.5 * (n * w + np.cross(e, w)), [-0.5 * e @ w], -inverse @ np.cross(w, inertia @ w)]
        )

    y = np.concatenate([target.attitude, target.angular_velocity])
    h = (t_end - target.t0) / steps
    for _ in range(steps):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def test_states_agree_with_an_independent_rk4():
    target = _tumbling(6)
    t_end = 10.0
    reference = _rk4(target, t_end, 4000)  # h = 2.5e-3: RK4 error ~ h^4 |w|^5 ~ 1e-12
    state = target.state_at(t_end)
    error = max(
        np.abs(state.attitude - reference[0:4] / np.linalg.norm(reference[0:4])).max(),
        np.abs(state.angular_velocity_body - reference[4:7]).max(),
    )
    _record("state_at vs RK4", error)
    assert error <= 1e-10
    np.testing.assert_allclose(
        state.position, target.position + t_end * target.velocity, atol=1e-15
    )
    # The same time inside a grid, in any order, and backwards from t0.
    grid = target.trajectory([5.0, t_end, 0.0, -3.0])
    np.testing.assert_allclose(grid.states[1], state.state, rtol=0, atol=1e-11)
    np.testing.assert_allclose(grid.states[2], target.initial_state, rtol=0, atol=1e-15)
    back = TargetBody(
        mass=target.mass,
        inertia=target.inertia,
        attitude=grid.attitude[3],
        angular_velocity=grid.angular_velocity_body[3],
        t0=-3.0,
    ).state_at(0.0)
    np.testing.assert_allclose(back.attitude, target.attitude, rtol=0, atol=1e-10)
    np.testing.assert_allclose(back.angular_velocity_body, target.angular_velocity, atol=1e-10)


def test_pickles_without_its_functions():
    target = _tumbling(1)
    before = np.asarray(target.functions.dynamics(target.initial_state)).ravel()
    copy = pickle.loads(pickle.dumps(target))
    np.testing.assert_array_equal(
        np.asarray(copy.functions.dynamics(copy.initial_state)).ravel(), before
    )
