"""A total momentum given in world axes, against Pinocchio's centroidal momentum as the oracle.

``robot.base_momentum(attitude, h_world)`` turns the conserved (world-axes) momentum into the
base axes the dynamics take; the base twist it gives must make Pinocchio's
``computeCentroidalMomentum`` (world axes, about the system CoM) return ``h_world`` again. The
same for the dynamics a ``PointToPoint`` task builds with ``momentum=`` and for the momentum an
``initial_base_twist`` gives. Relative errors must be <= 1e-10 (the largest measured is printed
by ``pytest -s``).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from pinocchio_oracle import Oracle
from random_trees import random_robot, random_state
from scipy.spatial.transform import Rotation

import freefloat.robots as robots
from freefloat.models.quaternion import quaternion_product
from freefloat.planning import PointToPoint

TOL = 1e-10
PLANAR = [0, 1, 5]  # [v_x, v_y, w_z] / [p_x, p_y, L_z] inside six components


def rel(ours: np.ndarray, reference: np.ndarray) -> float:
    scale = max(float(np.linalg.norm(reference)), 1e-12)
    return float(np.linalg.norm(np.asarray(ours) - reference)) / scale


def _ur5_on_a_bus():
    """A vendor arm (UR5 of example-robot-data) mounted on a bus, or None when not installed."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    urdf = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))) / (
        "ur_description/urdf/ur5_robot.urdf"
    )
    if not urdf.is_file():
        return None
    bus = robots.Bus(450.0, (1.2, 1.0, 1.5), inertia=(95.0, 120.0, 80.0), com=(0.02, -0.01, 0.03))
    arm = robots.Arm(urdf, position=(0.4, 0.1, 0.75), rpy=(0.1, -0.2, 0.3))
    return robots.mount(bus, [arm])


def spatial_cases():
    for seed in (0, 3, 11):
        yield pytest.param((lambda seed=seed: random_robot(seed), seed), id=f"random{seed}")
    yield pytest.param((robots.satellite_iiwa14, 7), id="satellite_iiwa14")
    yield pytest.param((_ur5_on_a_bus, 5), id="ur5_on_bus")


@pytest.fixture(scope="module", params=list(spatial_cases()))
def case(request):
    make, seed = request.param
    robot = make()
    if robot is None:
        pytest.skip("example-robot-data is not installed (`make install` installs it)")
    q, qd, tau = random_state(robot, seed)
    rng = np.random.default_rng(seed)
    quat = Rotation.random(random_state=seed).as_quat()
    position = rng.normal(size=3)
    # Momenta of the size a tumbling robot has: p ~ M * 0.1 m/s, L ~ M * 0.05 m^2/s.
    h_world = np.concatenate([rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.05])
    h_world *= robot.total_mass
    oracle = Oracle(robot)
    return robot, oracle, q, qd, tau, position, quat, h_world


MEASURED: dict[str, float] = {}


def _record(name: str, error: float) -> None:
    MEASURED[name] = max(MEASURED.get(name, 0.0), error)


@pytest.fixture(scope="module", autouse=True)
def _report():
    yield
    print("\nlargest relative errors:", {k: f"{v:.1e}" for k, v in MEASURED.items()})


def test_base_twist_of_a_world_momentum_reproduces_it(case):
    robot, oracle, q, qd, _, position, quat, h_world = case
    twist = robot.base_twist(q, qd, momentum=robot.base_momentum(quat, h_world))
    reference = oracle.centroidal_momentum(oracle.config(position, quat, q), twist, qd)
    error = rel(reference, h_world)
    _record("spatial base twist -> centroidal momentum", error)
    assert error <= TOL
    # And back: momentum_world of that motion is the given momentum.
    assert rel(robot.momentum_world(q, qd, twist, quat), h_world) <= TOL


def test_task_dynamics_use_the_rotated_momentum(case):
    """The OCP's right-hand side: qdd from Pinocchio's ABA at the twist of the world momentum,
    and the quaternion rate of that twist's angular velocity."""
    robot, oracle, q, qd, tau, position, quat, h_world = case
    task = PointToPoint(robot, q0=np.zeros(robot.n_joints), qf=q, momentum=h_world)
    assert task.tracks_attitude and task.has_momentum
    rhs = task.phase().functions.continuous
    # A non-unit attitude state, as the collocated quaternion is: the rotation normalises it.
    state = np.concatenate([q, qd, 1.01 * quat])
    xdot = np.asarray(rhs(0.0, state, tau, np.zeros(0))[0]).ravel()
    n = robot.n_joints
    config = oracle.config(position, quat, q)
    # The twist that gives the world momentum, found from Pinocchio alone: its centroidal map.
    import pinocchio as pin

    pin.ccrba(oracle.model, oracle.data, config, oracle.velocity(np.zeros(6), qd))
    ag = np.asarray(oracle.data.Ag)[:, oracle.v_index]
    twist = np.linalg.solve(ag[:, :6], h_world - ag[:, 6:] @ qd)
    error = rel(xdot[n : 2 * n], oracle.aba(config, twist, qd, tau)[6:])
    _record("task qdd vs aba", error)
    assert error <= TOL
    omega = twist[3:6]
    quat_rate = 0.5 * np.asarray(quaternion_product(1.01 * quat, np.append(omega, 0.0))).ravel()
    error = rel(xdot[2 * n :], quat_rate)
    _record("task quaternion rate", error)
    assert error <= TOL


def test_initial_base_twist_gives_the_centroidal_momentum(case):
    robot, oracle, q, qd, _, position, quat, _ = case
    twist0 = np.random.default_rng(2).normal(size=6) * 0.05
    task = PointToPoint(robot, q0=q, qd0=qd, qf=q, base_attitude0=quat, initial_base_twist=twist0)
    reference = oracle.centroidal_momentum(oracle.config(position, quat, q), twist0, qd)
    error = rel(task.world_momentum, reference)
    _record("initial_base_twist -> world momentum", error)
    assert error <= TOL


@pytest.mark.parametrize("make", [robots.seed_two_link, robots.seed_two_link_rods])
@pytest.mark.parametrize("seed", range(3))
def test_planar_world_momentum_against_a_spatial_oracle(make, seed):
    planar, spatial = make(), make(planar=False)
    oracle = Oracle(spatial)
    q, qd, tau = random_state(planar, seed)
    theta = 0.7 + 0.9 * seed
    quat = np.array([0.0, 0.0, np.sin(theta / 2), np.cos(theta / 2)])
    position = np.array([0.1, -0.2, 0.0])
    config = oracle.config(position, quat, q)
    h_world = np.array([3.0, -2.0, 5.0]) * (seed + 1)
    twist = planar.base_twist(q, qd, momentum=planar.base_momentum([theta], h_world))
    twist6 = np.zeros(6)
    twist6[PLANAR] = twist
    reference = oracle.centroidal_momentum(config, twist6, qd)
    assert np.abs(reference[[2, 3, 4]]).max() <= 1e-12  # the motion stays in the plane
    error = rel(reference[PLANAR], h_world)
    _record("planar base twist -> centroidal momentum", error)
    assert error <= TOL
    # The task: qdd of its dynamics is Pinocchio's ABA at that twist, theta_dot its w_z.
    task = PointToPoint(planar, q0=[0.0, 0.0], qf=q, momentum=h_world)
    rhs = task.phase().functions.continuous
    xdot = np.asarray(rhs(0.0, np.concatenate([q, qd, [theta]]), tau, np.zeros(0))[0]).ravel()
    assert rel(xdot[2:4], oracle.aba(config, twist6, qd, tau)[6:]) <= TOL
    assert rel(xdot[4:], twist[2:]) <= TOL
    # initial_base_twist: the world momentum is Pinocchio's of that twist at the base angle.
    task = PointToPoint(planar, q0=q, qd0=qd, qf=q, base_attitude0=theta, initial_base_twist=twist)
    error = rel(task.world_momentum, reference[PLANAR])
    _record("planar initial_base_twist -> world momentum", error)
    assert error <= TOL


def test_base_momentum_is_a_rotation_on_symbols():
    """On SX the base-axes momentum keeps its norm for any attitude (a rotation, both parts)."""
    robot = random_robot(2)
    attitude = ca.SX.sym("a", 4)
    h = np.array([1.0, -2.0, 0.5, 0.3, 0.2, -0.7])
    value = robot.expressions.base_momentum(attitude, h)
    f = ca.Function("f", [attitude], [ca.sumsqr(value[0:3]), ca.sumsqr(value[3:6])])
    for seed in range(3):
        quat = Rotation.random(random_state=seed).as_quat() * (1 + seed)  # any norm
        linear, angular = (float(v) for v in f(quat))
        assert abs(linear - h[:3] @ h[:3]) <= 1e-12 * (h @ h)
        assert abs(angular - h[3:] @ h[3:]) <= 1e-12 * (h @ h)
