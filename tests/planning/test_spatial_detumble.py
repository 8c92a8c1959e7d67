"""A spatial capture with a fixed grasp rotation, then the detumble of the stack.

The robot is a four-joint spatial arm on a 100 kg bus, built here (no library robot is that
small). Four joints are the fewest for which a full-orientation capture is not over-determined:
the 12 conditions at ``tf`` (position, velocity, rotation, angular velocity: 3 each) meet
``q, qd`` (8), the base attitude (3) and ``tf`` (1), so captures are isolated points in time, as
for the planar two-link arm (6 conditions, 6 unknowns); with two or three joints they exist only
for targets placed by construction, and IPOPT's constraint Jacobian is rank deficient there.

The stack (chaser plus held target) is checked against Pinocchio, a model built independently:
the chaser's model with the target's inertia appended to the grasping joint at the pose the
capture gives it (Pinocchio combines the inertias itself). Its mass matrix, momentum and the
grasp wrench agree on random states. The two-phase problem is then solved and re-simulated.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.models import Body, Frame, FreeFloatingRobot, Placement
from freefloat.models.collision import CollisionBody, Sphere
from freefloat.models.target import TargetBody
from freefloat.models.tree import Joint
from freefloat.planning import (
    Capture,
    CaptureAndDetumble,
    CaptureWeights,
    DetumbleWeights,
    detumble_report,
)
from freefloat.planning.capture import (
    CAPTURE_CONSTRAINTS,
    ROLL_CONSTRAINTS,
    capture_errors,
    target_collision_body,
)
from freefloat.planning.collision import min_distance_along
from freefloat.planning.detumble import TARGET_FRAME
from freefloat.verify import simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "models"))
from pinocchio_oracle import Oracle

TOL = 1e-10
APPROACH, ROLL = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])  # end-effector frame
GRASP, GRASP_ROLL = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])  # target body frame
RHO = np.array([0.0, 0.0, -0.4])  # grapple point, body frame (on the -z face)
Q0 = np.array([0.0, 0.4, -0.8, 0.0])
PLACED_AT = 5.0  # the end effector's pose and twist at this time along a smooth motion


def _box(mass: float, x: float, y: float, z: float) -> np.ndarray:
    return np.diag(mass / 12 * np.array([y * y + z * z, x * x + z * z, x * x + y * y]))


def spatial_arm() -> FreeFloatingRobot:
    """Four revolute joints (yaw, pitch, pitch, roll) on a 1 m cube bus of 100 kg.

    Links: 0.2 m (3 kg) up from the bus's top face, then 0.6 m (4 kg), 0.5 m (3 kg) and 0.1 m
    (1 kg) along ``x``, each a uniform 8 cm square bar. The end effector sits 0.1 m along the
    last link, its ``z`` axis along it (the spatial default approach axis).
    """
    axes = [(0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0)]
    offsets = [(0, 0, 0.5), (0, 0, 0.2), (0.6, 0, 0), (0.5, 0, 0)]
    lengths, masses = [0.2, 0.6, 0.5, 0.1], [3.0, 4.0, 3.0, 1.0]
    bodies = [Body("base", 100.0, np.zeros(3), _box(100.0, 1.0, 1.0, 1.0))]
    joints, parent = [], "base"
    for i, (axis, offset, length, mass) in enumerate(
        zip(axes, offsets, lengths, masses, strict=True)
    ):
        name = f"link{i + 1}"
        first = i == 0
        com = np.array([0.0, 0.0, length / 2] if first else [length / 2, 0.0, 0.0])
        inertia = _box(mass, 0.08, 0.08, length) if first else _box(mass, length, 0.08, 0.08)
        bodies.append(Body(name, mass, com, inertia))
        joints.append(
            Joint(
                f"joint{i + 1}",
                "revolute",
                parent,
                name,
                Placement(np.eye(3), np.array(offset, dtype=float)),
                axis=np.array(axis, dtype=float),
            )
        )
        parent = name
    turn = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z_ee = x_link
    frame = Frame("end_effector", parent, Placement(turn, np.array([0.1, 0.0, 0.0])))
    return FreeFloatingRobot.from_parts(
        bodies, joints, [frame], name="spatial_arm4", end_effectors=["end_effector"]
    )


def relative_rotation() -> np.ndarray:
    """``R_rel`` from the axes, written out: ``[a, b_T, a x b_T] [u, b_ee, u x b_ee]^T``."""
    body = np.column_stack([GRASP, GRASP_ROLL, np.cross(GRASP, GRASP_ROLL)])
    ee = np.column_stack([APPROACH, ROLL, np.cross(APPROACH, ROLL)])
    return body @ ee.T


def placing_state(robot: FreeFloatingRobot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q, qd`` and the base attitude at ``PLACED_AT`` along the placing motion.

    The joints follow a quintic from ``Q0`` to ``Q0 + dq``, arriving with the rates below at
    rest acceleration; the base attitude is integrated under zero momentum (DOP853).
    """
    n, end = robot.n_joints, PLACED_AT
    dq, rates = np.array([0.4, 0.3, -0.3, 0.4]), np.array([0.03, 0.02, -0.03, 0.03])
    powers = np.array(
        [
            [end**3, end**4, end**5],
            [3 * end**2, 4 * end**3, 5 * end**4],
            [6 * end, 12 * end**2, 20 * end**3],
        ]
    )
    coef = np.linalg.solve(powers, np.vstack([dq, rates, np.zeros(n)]))

    def path(t: float) -> tuple[np.ndarray, np.ndarray]:
        q = Q0 + coef[0] * t**3 + coef[1] * t**4 + coef[2] * t**5
        return q, 3 * coef[0] * t**2 + 4 * coef[1] * t**3 + 5 * coef[2] * t**4

    f = robot.functions

    def rate(t: float, att: np.ndarray) -> np.ndarray:
        q, qd = path(t)
        return np.asarray(f.attitude_derivative(att, f.base_angular_velocity(q, qd))).ravel()

    fit = solve_ivp(rate, (0.0, end), [0, 0, 0, 1.0], method="DOP853", rtol=1e-12, atol=1e-14)
    q, qd = path(end)
    return q, qd, fit.y[:, -1] / np.linalg.norm(fit.y[:, -1])


def placed_target(robot: FreeFloatingRobot) -> TargetBody:
    """A 20 kg target whose grapple frame is the end effector's at ``PLACED_AT`` s.

    At the end of :func:`placing_state` the target gets ``R_T = R_ee R_rel^T``, the grapple
    point on the end effector and the end effector's twist as its own; its state is given at
    ``t0 = PLACED_AT`` (the task propagates it back to 0).
    """
    q, qd, att = placing_state(robot)
    twist = robot.base_twist(q, qd)
    r0 = Rotation.from_quat(att).as_matrix()
    local = robot.frame_jacobian(q, "end_effector") @ np.concatenate([twist, qd])
    v_ee, w_ee = r0 @ local[:3], r0 @ local[3:]
    p_ee = robot.frame_position(q, "end_effector", robot.base_position(q, att), att)
    r_t = robot.frame_orientation(q, "end_effector", att) @ relative_rotation().T
    arm = r_t @ RHO
    return TargetBody(
        mass=20.0,
        inertia=[2.0, 2.5, 3.0],
        position=p_ee - arm,
        velocity=v_ee - np.cross(w_ee, arm),
        attitude=Rotation.from_matrix(r_t).as_quat(),
        angular_velocity=r_t.T @ w_ee,
        grapple_point=RHO,
        grasp_axis=GRASP,
        t0=PLACED_AT,
    )


def make_capture(robot: FreeFloatingRobot, target: TargetBody, **kwargs) -> Capture:
    n = robot.n_joints
    options = {
        "tf": (3.0, 7.0),
        "weights": CaptureWeights(time=0.1, effort=0.1, base=1.0),
        "rate_bounds": ([-1.0] * n, [1.0] * n),
        "torque_bounds": ([-20.0] * n, [20.0] * n),
        "orientation": "full",
        "roll_axis": ROLL,
        "grasp_roll_axis": GRASP_ROLL,
    }
    options.update(kwargs)
    return Capture(robot, target, q0=Q0, **options)


@pytest.fixture(scope="module")
def setup():
    robot = spatial_arm()
    target = placed_target(robot)
    task = make_capture(robot, target)
    plan = CaptureAndDetumble(task, duration=(0.5, 20.0), weights=DetumbleWeights(1.0, 0.1))
    return robot, target, task, plan


def rel(ours: np.ndarray, reference: np.ndarray) -> float:
    scale = max(float(np.linalg.norm(reference)), 1e-12)
    return float(np.linalg.norm(np.asarray(ours) - reference)) / scale


# -- the full-orientation capture ---------------------------------------------------------------


def test_grasp_rotation_maps_the_end_effector_axes_onto_the_targets(setup):
    _, _, task, _ = setup
    relative = task.grasp_rotation
    np.testing.assert_allclose(relative, relative_rotation(), atol=1e-15)
    np.testing.assert_allclose(relative @ APPROACH, GRASP, atol=1e-15)
    np.testing.assert_allclose(relative @ ROLL, GRASP_ROLL, atol=1e-15)
    np.testing.assert_allclose(relative.T @ relative, np.eye(3), atol=1e-15)
    assert np.linalg.det(relative) == pytest.approx(1.0, abs=1e-15)
    names = [c.name for c in task.phase().boundary_constraints]
    assert names == [*CAPTURE_CONSTRAINTS, *ROLL_CONSTRAINTS]
    # The axis-only capture leaves the roll free: no roll rows, no relative rotation.
    axis_only = make_capture(
        task.robot, task.target, orientation="axis", roll_axis=None, grasp_roll_axis=None
    )
    assert axis_only.grasp_rotation is None
    assert "capture_roll" not in [c.name for c in axis_only.phase().boundary_constraints]


def test_the_roll_rows_vanish_only_at_the_grasp_rotation(setup):
    """At the placing state the end effector is the grapple frame: every row is zero; turning
    the end effector about its approach axis moves the roll row by sin(angle)."""
    robot, target, task, _ = setup
    x = np.concatenate(
        [*placing_state(robot), target.initial_state[3:7], target.initial_state[10:13]]
    )
    ee, g = task.end_effector_at(x, PLACED_AT), task.grapple_at(PLACED_AT)
    assert float(ee["roll"] @ np.cross(g["axis"], g["roll"])) == pytest.approx(0.0, abs=1e-12)
    assert float(ee["roll"] @ g["roll"]) == pytest.approx(1.0, abs=1e-12)
    errors = capture_errors(task, x, PLACED_AT)
    assert errors.rotation is not None and errors.rotation <= 1e-12
    assert errors.position <= 1e-12 and errors.velocity <= 1e-12
    assert errors.angular_velocity <= 1e-12


@pytest.mark.parametrize(
    ("kwargs", "where", "fragment"),
    [
        ({"orientation": "roll"}, "task: orientation", "one of ['axis', 'full']"),
        ({"roll_axis": [0.0, 0.6, 0.8]}, "task: roll_axis", "normal to [0.0, 0.0, 1.0]"),
        ({"grasp_roll_axis": [0.0, 2.0, 0.0]}, "task: grasp_roll_axis", "a unit vector"),
        ({"orientation": "axis"}, "task: roll_axis", 'orientation = "full"'),
    ],
)
def test_orientation_mistakes_name_the_key(setup, kwargs, where, fragment):
    _, target, task, _ = setup
    with pytest.raises(ProblemDefinitionError) as caught:
        make_capture(task.robot, target, **kwargs)
    message = str(caught.value)
    assert message.startswith(where), message
    assert fragment in message and "Fix:" in message, message


def test_a_spatial_detumble_needs_the_full_orientation(setup):
    _, target, task, _ = setup
    axis_only = make_capture(
        task.robot, target, orientation="axis", roll_axis=None, grasp_roll_axis=None
    )
    with pytest.raises(ProblemDefinitionError) as caught:
        CaptureAndDetumble(axis_only)
    message = str(caught.value)
    assert message.startswith("detumble: capture: orientation"), message
    assert 'orientation="full"' in message, message


def test_collision_bodies_on_a_spatial_capture_read_the_chaser_and_target_states(setup):
    """The collision rows take the capture's state ``[q, qd, quat, quat_T, w_T]``: the exact
    distance of a sphere on ``link3`` to a sphere on the target, along the guess, equals the
    distance of the two centres (robot frame, target CoM line) less the radii; the target's box
    turns with the target's attitude states."""
    robot, target, _, _ = setup
    link = CollisionBody("link3", Sphere(0.05), frame="link3")
    ball = target_collision_body(target, spatial=True, size=0.5, name="ball")
    task = make_capture(robot, target, collision_bodies=[link, ball], collision_margin=0.01)
    phase = task.phase()
    assert "collision_link3_ball" in [c.name for c in phase.path_constraints]
    guess = phase.guess
    times, states = np.asarray(guess.time), np.asarray(guess.states)
    assert states.shape[1] == 2 * robot.n_joints + 4 + 7
    found = min_distance_along(robot, [link, ball], times, states, t0=task.t0)
    n = robot.n_joints
    expected = []
    free = target.trajectory(times)
    for k, t in enumerate(times):
        q, quat = states[k, :n], states[k, 2 * n : 2 * n + 4]
        quat = quat / np.linalg.norm(quat)
        base = robot.base_position(q, quat, task.com_velocity * (t - task.t0))
        centre = robot.frame_position(q, "link3", base, quat)
        expected.append(np.linalg.norm(centre - free.position[k]) - 0.05 - 0.5)
    assert found.distance == pytest.approx(min(expected), abs=1e-9)
    box = target_collision_body(target, spatial=True, shape="box", name="box")
    assert box.motion is not None
    rotation, centre = box.motion(float(times[-1]), ca.DM(states[-1]))
    turned = Rotation.from_quat(states[-1, -7:-3]).as_matrix()
    np.testing.assert_allclose(np.asarray(ca.DM(rotation)), turned, atol=1e-12)
    np.testing.assert_allclose(np.asarray(centre).ravel(), free.position[-1], atol=1e-12)


# -- the stack against Pinocchio ----------------------------------------------------------------


def _stack_oracle(robot: FreeFloatingRobot, target: TargetBody, relative: np.ndarray):
    """The chaser's Pinocchio model with the target's inertia appended to the grasping joint
    at the pose a capture gives it (found from the world poses at one configuration)."""
    oracle = Oracle(robot)
    model, data = oracle.model, oracle.data
    q = np.array([0.3, -0.2, 0.5, 0.1])
    quat = Rotation.from_euler("xyz", [0.1, -0.2, 0.3]).as_quat()
    config = oracle.config(np.array([0.2, -0.1, 0.3]), quat, q)
    pin.framesForwardKinematics(model, data, config)
    joint = model.getJointId("joint4")
    ee = data.oMf[model.getFrameId("end_effector")]
    r_t = ee.rotation @ relative.T  # R_ee = R_T R_rel
    held = pin.SE3(r_t, ee.translation - r_t @ RHO)
    placement = data.oMi[joint].inverse() * held
    model.appendBodyToJoint(
        joint, pin.Inertia(target.mass, np.zeros(3), np.asarray(target.inertia)), placement
    )
    model.addFrame(pin.Frame(TARGET_FRAME, joint, placement, pin.FrameType.OP_FRAME))
    oracle.data = model.createData()
    return oracle


def _random_states(robot, count=5, seed=7):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (
            rng.uniform(-math.pi, math.pi, robot.n_joints),
            rng.normal(size=robot.n_joints),
            rng.normal(size=6),
            Rotation.from_rotvec(rng.normal(size=3)).as_quat(),
            rng.normal(size=3),
        )


def test_stack_mass_matrix_and_momentum_match_pinocchio(setup):
    robot, target, task, plan = setup
    stack = plan.stack
    oracle = _stack_oracle(robot, target, task.grasp_rotation)
    assert stack.total_mass == pytest.approx(robot.total_mass + target.mass, rel=1e-15)
    for q, qd, twist, quat, position in _random_states(robot):
        config = oracle.config(position, quat, q)
        assert rel(stack.mass_matrix(q), oracle.mass_matrix(config)) <= TOL
        h = oracle.centroidal_momentum(config, twist, qd)
        assert rel(stack.momentum_world(q, qd, twist, quat), h) <= TOL
        # The held target where Pinocchio's frame puts it, with its axes.
        rotation, place = oracle.frame_placement(config, TARGET_FRAME)
        ours = stack.frame_position(q, TARGET_FRAME, position, quat)
        assert np.linalg.norm(ours - place) <= TOL
        assert np.linalg.norm(stack.frame_orientation(q, TARGET_FRAME, quat) - rotation) <= TOL


def test_stack_momentum_is_chaser_plus_target_about_the_common_com(setup):
    """The transfer formula on random motions: the chaser alone (Pinocchio) plus the held
    target's ``m v`` and ``R I w`` (from Pinocchio's frame velocity), the angular part moved to
    the stack's CoM by hand, equals the stack's momentum."""
    robot, target, task, plan = setup
    chaser = Oracle(robot)
    oracle = _stack_oracle(robot, target, task.grasp_rotation)
    m_c, m_t = robot.total_mass, target.mass
    for q, qd, twist, quat, position in _random_states(robot, seed=11):
        config = oracle.config(position, quat, q)
        h_c = chaser.centroidal_momentum(config, twist, qd)
        pin.forwardKinematics(oracle.model, oracle.data, config, oracle.velocity(twist, qd))
        pin.updateFramePlacements(oracle.model, oracle.data)
        fid = oracle.model.getFrameId(TARGET_FRAME)
        moving = pin.getFrameVelocity(
            oracle.model, oracle.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        rotation = oracle.data.oMf[fid].rotation
        r_t = oracle.data.oMf[fid].translation
        c_c = pin.centerOfMass(chaser.model, chaser.data, config)
        v_c, v_t = h_c[:3] / m_c, moving.linear
        spin = rotation @ np.asarray(target.inertia) @ rotation.T @ moving.angular
        linear = h_c[:3] + m_t * v_t
        angular = h_c[3:] + spin + m_c * m_t / (m_c + m_t) * np.cross(c_c - r_t, v_c - v_t)
        h_s = plan.stack.momentum_world(q, qd, twist, quat)
        assert rel(h_s, np.concatenate([linear, angular])) <= TOL


def test_closed_form_stack_momentum_is_constant_along_the_free_motion(setup):
    """``stack_momentum`` (evaluated at ``t0``) against the sum rebuilt at other times from the
    target's numeric motion and the chaser's straight CoM line: the transfer term is constant."""
    robot, target, _, plan = setup
    task_m = make_capture(robot, target, momentum=[0.4, -0.2, 0.3, 0.5, 0.1, -0.3])
    plan_m = CaptureAndDetumble(task_m)
    m_c, m_t = robot.total_mass, target.mass
    h_c = task_m.world_momentum
    times = np.array([0.0, 1.7, 4.2, 9.0])
    free = target.trajectory(times)
    for k, t in enumerate(times):
        c_c, v_c = t * h_c[:3] / m_c, h_c[:3] / m_c
        r_t, v_t = free.position[k], free.velocity[k]
        com = (m_c * c_c + m_t * r_t) / (m_c + m_t)
        spin = free.rotation[k] @ np.asarray(target.inertia) @ free.angular_velocity_body[k]
        angular = h_c[3:] + spin + m_c * np.cross(c_c - com, v_c) + m_t * np.cross(r_t - com, v_t)
        total = np.concatenate([h_c[:3] + m_t * v_t, angular])
        assert rel(plan_m.stack_momentum, total) <= 1e-12, t
    assert plan.stack_momentum.shape == (6,)


def test_grasp_wrench_matches_pinocchio_accelerations(setup):
    """``F = m_T a_T`` and ``tau = I_w alpha + w x I_w w`` against Pinocchio's forward dynamics
    (ABA) of the stack and its frame's classical acceleration, on random states and torques."""
    robot, target, task, plan = setup
    stack = plan.stack
    oracle = _stack_oracle(robot, target, task.grasp_rotation)
    wrench = plan.grasp_wrench()
    rng = np.random.default_rng(3)
    for q, qd, _, quat, _ in _random_states(robot, seed=5):
        tau = rng.normal(size=robot.n_joints)
        t = float(rng.uniform(0.0, 5.0))
        twist = stack.base_twist(q, qd, momentum=stack.base_momentum(quat, plan.stack_momentum))
        com = plan.stack_com0 + plan.stack_com_velocity * (t - task.t0)
        config = oracle.config(stack.base_position(q, quat, com), quat, q)
        # The base twist carries the stack's momentum (Pinocchio's centroidal momentum).
        assert rel(oracle.centroidal_momentum(config, twist, qd), plan.stack_momentum) <= TOL
        accelerations = oracle.aba(config, twist, qd, tau)
        velocity = oracle.velocity(twist, qd)
        acceleration = oracle.velocity(accelerations[:6], accelerations[6:])
        model, data = oracle.model, oracle.data
        pin.forwardKinematics(model, data, config, velocity, acceleration)
        pin.updateFramePlacements(model, data)
        fid = model.getFrameId(TARGET_FRAME)
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        a_t = pin.getFrameClassicalAcceleration(model, data, fid, frame)
        w = pin.getFrameVelocity(model, data, fid, frame).angular
        rotation = data.oMf[fid].rotation
        inertia = rotation @ np.asarray(target.inertia) @ rotation.T
        torque = inertia @ a_t.angular + np.cross(w, inertia @ w)
        x = np.concatenate([q, qd, quat])
        force_ours, torque_ours = (np.asarray(v).ravel() for v in wrench(t, x, tau))
        assert rel(force_ours, target.mass * a_t.linear) <= 1e-9
        assert rel(torque_ours, torque) <= 1e-9


# -- solved: capture, then detumble ----------------------------------------------------------


@pytest.fixture(scope="module")
def solved(setup):
    _, _, task, plan = setup
    start = time.perf_counter()
    result = ff.solve(plan.problem(), refiner=ff.PHAdaptive(tolerance=1e-6))
    wall = time.perf_counter() - start
    assert result.status is ff.Status.SOLVED, result.message
    solution = result.solution
    assert solution is not None
    first = simulate(solution, phase=0)
    second = simulate(solution, phase=1)
    assert first.success and second.success
    print(
        f"\nspatial capture-detumble ({task.robot.name}): solved in {wall:.1f} s, "
        f"{len(result.history)} NLPs, J = {result.objective:.10g}, capture at "
        f"{solution.phase(0).tf:.6g} s, at rest at {solution.phase(1).tf:.6g} s"
    )
    return result, first, second


@pytest.mark.slow
def test_the_capture_meets_the_grapple_frame(setup, solved):
    _, _, task, _ = setup
    result, first, _ = solved
    phase = result.solution.phase(0)
    errors = capture_errors(task, phase.states[-1], float(phase.tf))
    assert errors.position <= 1e-9 and errors.velocity <= 1e-9
    assert errors.rotation is not None and errors.rotation <= 1e-9
    assert errors.angular_velocity <= 1e-9
    # The capture is an isolated point in time, placed at PLACED_AT.
    assert phase.tf == pytest.approx(PLACED_AT, abs=1e-6)
    assert first.max_error <= 1e-5


@pytest.mark.slow
def test_momentum_is_conserved_through_both_phases(setup, solved):
    _, _, _, plan = setup
    result, first, second = solved
    report = detumble_report(plan, result, first, second)
    start = np.asarray(report.momentum_start)
    assert rel(start, plan.stack_momentum) <= 1e-12
    along_capture = plan.system_momentum_along(first.time, first.states)
    along_detumble = plan.stack_momentum_along(second.states)
    for name, h in (("capture", along_capture), ("detumble", along_detumble)):
        drift = np.max(np.linalg.norm(h - start, axis=1)) / np.linalg.norm(start)
        assert drift <= 1e-9, name
    # Across the capture: the stack moving as the collocated chaser did at tf carries the
    # chaser's plus the target's momentum (impact-free: the velocities matched).
    collocated = plan.momentum_at_capture(result.solution.phase(0).states[-1])
    assert rel(collocated, start) <= 1e-9
    # From the simulated capture state, and over everything the report gathers: the simulated
    # capture's velocity mismatch times the target's mass is the only difference.
    assert rel(np.asarray(report.momentum_after_capture), start) <= 1e-9
    assert report.momentum_relative_drift <= 1e-9
    # The detumble starts from the chaser's collocated state at tf (the target states dropped):
    # a linkage row of the NLP, so equal to IPOPT's constraint residual (rounding).
    n_x = plan.n_states
    np.testing.assert_allclose(
        result.solution.phase(1).states[0], result.solution.phase(0).states[-1][:n_x], atol=1e-12
    )
    assert max(abs(v) for v in report.final_joint_rates_solution) <= 1e-9
    assert max(abs(v) for v in report.final_joint_rates_simulation) <= 1e-8
    print(
        f"\nmomentum drift: capture {np.max(np.linalg.norm(along_capture - start, axis=1)):.2g}, "
        f"detumble {np.max(np.linalg.norm(along_detumble - start, axis=1)):.2g}, at capture "
        f"(collocated) {np.linalg.norm(collocated - start):.2g}, (simulated) "
        f"{np.linalg.norm(np.asarray(report.momentum_after_capture) - start):.2g}, "
        f"|h| {np.linalg.norm(start):.4g}; peak grasp force "
        f"{report.max_grasp_force_solution:.3g} N, "
        f"torque {report.max_grasp_torque_solution:.3g} N m"
    )


@pytest.mark.slow
def test_the_held_target_starts_as_the_free_target_is_at_capture(setup, solved):
    _, target, _, plan = setup
    result, _, _ = solved
    detumble = result.solution.phase(1)
    t, x = float(detumble.t0), detumble.states[:1]
    free = target.state_at(t)
    centre, rotation, grapple = plan.target_pose_along([t], x)
    velocity, omega = plan.target_twist_along([t], x)
    assert np.linalg.norm(centre[0] - free.position) <= 1e-9
    assert np.linalg.norm(rotation[0] - free.rotation) <= 1e-9
    assert np.linalg.norm(grapple[0] - free.grapple_position) <= 1e-9
    assert np.linalg.norm(velocity[0] - free.velocity) <= 1e-9
    assert np.linalg.norm(omega[0] - free.angular_velocity) <= 1e-9


@pytest.mark.slow
def test_the_spatial_grasp_wrench_figure_draws_norms(setup, solved, tmp_path):
    from freefloat.plotting.capture import plot_detumble_grasp_wrench, wrench_evidence

    _, _, _, plan = setup
    result, _, second = solved
    phase = result.solution.phase(1)
    evidence = wrench_evidence(plan, phase, second)
    # A spatial torque is bounded and drawn as its norm: one value per time, never negative.
    assert evidence.torque.shape == evidence.time.shape
    assert evidence.node_torque.shape == evidence.node_time.shape
    assert np.all(evidence.torque >= 0) and np.all(evidence.node_torque >= 0)
    path = plot_detumble_grasp_wrench(plan, phase, second, tmp_path / "w.png", evidence=evidence)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
