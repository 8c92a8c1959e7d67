"""Capture of a tumbling target (planning/capture.py): acceptance on the seed two-link arm.

The capture conditions are checked against quantities the task's own expressions do not give:
the target's numeric motion (``TargetBody.state_at``, DOP853), the end-effector velocity through
the robot's frame Jacobian and base twist (not the directional derivative the task uses), the
independent re-simulation of the solution (``verify.simulate``), and the world momentum rebuilt
from finite differences of the simulated base pose.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import freefloat as ff
from freefloat._core.errors import ConfigError, ProblemDefinitionError
from freefloat.models import TargetBody
from freefloat.planning import Capture, CaptureTolerances, CaptureWeights, capture_report
from freefloat.planning.capture import CAPTURE_CONSTRAINTS

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "planar_capture.toml"
Q0 = [math.pi / 14, math.pi / 19]
ANGLE = 0.6886
MOMENTUM = [0.2, -0.1, 0.3]


def _target(**changes) -> TargetBody:
    """The example's target: where the end effector is at 6 s along a smooth motion, rounded."""
    values = {
        "mass": 20.0,
        "inertia": [2.0, 2.0, 3.0],
        "position": [2.307, 1.037, 0.0],
        "velocity": [-0.0723, 0.0498, 0.0],
        "attitude": [0.0, 0.0, math.sin(ANGLE / 2), math.cos(ANGLE / 2)],
        "angular_velocity": [0.0, 0.0, 0.0536],
        "grapple_point": [-0.3, 0.0, 0.0],
        "grasp_axis": [1.0, 0.0, 0.0],
    }
    return TargetBody(**{**values, **changes})


def _task(robot, target=None, **changes) -> Capture:
    values = {
        "q0": Q0,
        "tf": (1.0, 20.0),
        "weights": CaptureWeights(time=0.7, effort=0.1, base=2.0),
        "rate_bounds": (-1.0, 1.0),
        "torque_bounds": ([-10.0, -8.0], [10.0, 8.0]),
        "momentum": MOMENTUM,
    }
    return Capture(robot, _target() if target is None else target, **{**values, **changes})


@pytest.fixture(scope="module")
def robot():
    return ff.robots.get("seed_two_link")


@pytest.fixture(scope="module")
def solved(robot):
    task = _task(robot)
    result = ff.solve(task.problem(), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    return task, result


def _jacobian_velocity(task: Capture, x: np.ndarray) -> tuple[np.ndarray, float]:
    """End-effector velocity (world) and rate by ``R0 J [twist; qd]``, the base twist of the
    momentum: another route than the task's derivative of the frame position."""
    robot, n = task.robot, task.n_joints
    q, qd, theta = x[:n], x[n : 2 * n], x[2 * n : 2 * n + 1]
    h = robot.base_momentum(theta, task.world_momentum)
    twist = robot.base_twist(q, qd, momentum=h)
    rates = robot.frame_jacobian(q, task.frame) @ np.concatenate([twist, qd])
    c, s = math.cos(theta[0]), math.sin(theta[0])
    return np.array([[c, -s], [s, c]]) @ rates[:2], float(rates[2])


# -- the acceptance checks ----------------------------------------------------------------------


def test_planar_capture_meets_the_target_in_solution_and_simulation(solved):
    task, result = solved
    report = capture_report(task, result, ff.verify.simulate(result.solution))
    print(f"\nJ = {result.objective:.8g}, tf = {report.capture_time:.6g} s, {report}")
    for errors in (report.solution, report.simulation):
        assert errors.position <= 1e-6
        assert errors.velocity <= 1e-6
        assert errors.axis <= 1e-6
        assert errors.angular_velocity <= 1e-6
    assert report.momentum_relative_drift <= 1e-9
    assert report.base_rotation > 0.05  # the base does turn (the disturbance is real)


def test_end_effector_velocity_matches_the_frame_jacobian_route(solved):
    task, result = solved
    phase = result.solution.phase(0)
    for k in (0, len(phase.time) // 2, len(phase.time) - 1):
        x, t = np.asarray(phase.states[k]), float(phase.time[k])
        velocity, rate = _jacobian_velocity(task, x)
        ee = task.end_effector_at(x, t)
        np.testing.assert_allclose(ee["velocity"], velocity, atol=1e-13)
        assert abs(ee["omega"][0] - rate) <= 1e-13
    # At capture, against the target's numeric motion: the grapple point's velocity.
    tf = float(phase.tf)
    velocity, rate = _jacobian_velocity(task, np.asarray(phase.states[-1]))
    grapple = task.target.state_at(tf)
    assert np.linalg.norm(velocity - grapple.grapple_velocity[:2]) <= 1e-6
    assert abs(rate - grapple.angular_velocity[2]) <= 1e-6


def test_simulated_base_motion_carries_the_chaser_momentum(solved):
    """World momentum from finite differences of the simulated base pose (not from the
    momentum-to-twist map the dynamics use), against the task's momentum."""
    task, result = solved
    robot, n = task.robot, task.n_joints
    sim = ff.verify.simulate(result.solution)
    time, x = sim.time, sim.states
    com = np.outer(time - time[0], task.com_velocity)
    base = np.asarray(
        robot.functions.base_position.map(time.size)(x[:, :n].T, x[:, 2 * n].T, com.T)
    ).T
    theta = x[:, 2 * n]
    worst, checked = 0.0, 0
    for k in range(5, time.size - 5, 20):
        steps = np.diff(time[k - 2 : k + 3])
        if not np.allclose(steps, steps[0], rtol=1e-9):
            continue  # a breakpoint or state point inside the stencil
        dt = steps[0]

        def rate(values, k=k, dt=dt):  # fourth-order central difference
            return (values[k - 2] - 8 * values[k - 1] + 8 * values[k + 1] - values[k + 2]) / (
                12 * dt
            )

        v_world, w = rate(base), rate(theta)
        c, s = math.cos(theta[k]), math.sin(theta[k])
        v_base = np.array([[c, s], [-s, c]]) @ v_world
        world = robot.momentum_world(
            x[k, :n], x[k, n : 2 * n], np.array([*v_base, w]), theta[k : k + 1]
        )
        worst = max(worst, float(np.linalg.norm(world - task.world_momentum)))
        checked += 1
    print(f"\nmomentum from differences of the simulated base pose: {worst:.3g} ({checked} times)")
    assert checked >= 10
    assert worst <= 1e-6 * np.linalg.norm(MOMENTUM)


def test_cost_terms_and_interface(solved):
    task, result = solved
    terms = task.cost_terms(result.solution)
    w = task.weights
    assert math.isclose(
        w.time * terms.J1 + w.effort * terms.J2 + w.base * terms.J3,
        result.objective,
        rel_tol=1e-9,
    )
    assert task.tracks_attitude and task.has_momentum
    assert task.joint_labels == ("joint1", "joint2")
    assert set(task.bound_sources) == {"joint_bounds", "rate_bounds", "torque_bounds"}


def test_unreachable_target_is_a_named_infeasibility(robot):
    far = _target(position=[8.0, 0.0, 0.0], velocity=[0.0, 0.0, 0.0])
    task = _task(robot, far, momentum=None)
    result = ff.solve(task.problem(), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.INFEASIBLE
    assert "capture_position" in result.message
    assert "boundary constraint" in result.message


def test_a_fixed_capture_time_is_kept(robot):
    phase = _task(robot, tf=6.0).phase()
    assert phase.tf == (6.0, 6.0) and phase.guess.time[-1] == 6.0


def test_capture_constraints_are_named(robot):
    names = [c.name for c in _task(robot).phase().boundary_constraints]
    assert tuple(names) == CAPTURE_CONSTRAINTS


def test_tolerances_and_keep_out_build(robot):
    task = _task(
        robot,
        tolerances=CaptureTolerances(position=1e-3, velocity=1e-3),
        keep_out=0.2,
        momentum=None,
    )
    phase = task.phase()
    lo, hi = phase.functions.event_bounds
    assert lo[0] == -1e-3 and hi[0] == 1e-3
    assert [c.name for c in phase.path_constraints] == ["keep_out"]
    assert phase.functions.path_names == ("keep_out[0]", "keep_out[1]", "keep_out[2]")


# -- the spatial formulation (evaluated, not solved: a two-joint arm cannot match a 6-D pose) ----


def test_spatial_functions_match_the_numeric_target_and_jacobian():
    robot = ff.robots.seed_two_link(planar=False)
    target = TargetBody(
        mass=50.0,
        inertia=[3.0, 4.0, 5.0],
        position=[2.0, 0.5, 0.3],
        velocity=[-0.01, 0.02, 0.0],
        angular_velocity=[0.05, -0.02, 0.1],
        grapple_point=[-0.3, 0.1, 0.05],
        grasp_axis=[1.0, 0.0, 0.0],
    )
    task = Capture(robot, target, q0=[0.2, 0.3], tf=(1.0, 10.0), momentum=[0.1, 0, 0, 0, 0, 0.2])
    phase = task.phase()
    assert phase.state_names[-7:] == (
        "target_e_x",
        "target_e_y",
        "target_e_z",
        "target_n",
        "target_w_x",
        "target_w_y",
        "target_w_z",
    )
    tf = 3.7
    s = target.state_at(tf)
    xt = np.concatenate([s.attitude, s.angular_velocity_body])
    position, velocity, axis, omega, across = (
        np.asarray(v) for v in task.functions.grapple(tf, xt)
    )
    np.testing.assert_allclose(position.ravel(), s.grapple_position, atol=1e-12)
    np.testing.assert_allclose(velocity.ravel(), s.grapple_velocity, atol=1e-12)
    np.testing.assert_allclose(axis.ravel(), s.grasp_axis, atol=1e-12)
    np.testing.assert_allclose(omega.ravel(), s.angular_velocity, atol=1e-12)
    np.testing.assert_allclose(across.T @ axis.ravel(), 0.0, atol=1e-12)
    # End-effector twist: directional derivative against R0 J [twist; qd].
    rng = np.random.default_rng(3)
    q, qd = rng.normal(size=2), rng.normal(size=2)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    ee = task.end_effector_at(np.concatenate([q, qd, quat]), 2.0)
    h = robot.base_momentum(quat, task.world_momentum)
    twist = robot.base_twist(q, qd, momentum=h)
    rates = robot.frame_jacobian(q, task.frame) @ np.concatenate([twist, qd])
    from scipy.spatial.transform import Rotation

    r0 = Rotation.from_quat(quat).as_matrix()
    np.testing.assert_allclose(ee["velocity"], r0 @ rates[:3], atol=1e-12)
    np.testing.assert_allclose(ee["omega"], r0 @ rates[3:], atol=1e-12)


# -- validation ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"target": "satellite"}, "task: target: expected a freefloat.models.TargetBody"),
        ({"frame": "gripper"}, "task: frame: expected a frame of the robot"),
        ({"weights": CaptureWeights(attitude=1.0), "approach_axis": [1.0, 1.0]}, "approach_axis"),
        ({"keep_out": -1.0}, "task: keep_out: expected a radius > 0 (m)"),
        ({"keep_out": 0.2, "keep_out_frames": ["elbow"]}, "task: keep_out_frames"),
        ({"q0": [0.1]}, "task: q0: expected 2 values"),
        ({"momentum": [1.0]}, "task: momentum"),
        ({"tf": "soon"}, "task: tf"),
    ],
)
def test_errors_name_the_parameter(robot, changes, fragment):
    target = changes.pop("target", _target())
    with pytest.raises(ProblemDefinitionError, match=r"Fix|fix|expected") as info:
        _task(robot, target, **changes).phase()
    assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"velocity": [0.0, 0.0, 0.1]}, "task: target: velocity: expected a target in the planar"),
        ({"angular_velocity": [0.1, 0.0, 0.0]}, "task: target: angular_velocity"),
        ({"inertia": [[2, 0, 0.1], [0, 2, 0], [0.1, 0, 3]]}, "task: target: inertia"),
    ],
)
def test_a_planar_robot_needs_a_planar_target(robot, changes, fragment):
    with pytest.raises(ProblemDefinitionError) as info:
        _task(robot, _target(**changes))
    assert fragment in str(info.value)


def test_tolerances_are_checked():
    with pytest.raises(ProblemDefinitionError, match="task: tolerances: position: expected"):
        CaptureTolerances(position=-1.0)


def test_weights_need_one_positive():
    with pytest.raises(ProblemDefinitionError, match="at least one positive weight"):
        CaptureWeights()


# -- the config route ----------------------------------------------------------------------------


def _example_config():
    """The example as a Config: through the reader once it knows capture tasks, else by hand."""
    from freefloat.io.config import Config, _Reader, load_config

    try:
        return load_config(EXAMPLE)
    except ConfigError:  # the reader does not accept kind = "capture" yet
        pass
    data = tomllib.loads(EXAMPLE.read_text())
    reader = _Reader(str(EXAMPLE))
    t = data["task"]
    task = {
        "kind": "capture",
        "frame": t["frame"],
        "q0": reader.vector(t["q0"], "task.q0"),
        "qd0": reader.vector(t["qd0"], "task.qd0"),
        "rate_bounds": reader.bounds(t["rate_bounds"], "task.rate_bounds"),
        "torque_bounds": reader.bounds(t["torque_bounds"], "task.torque_bounds"),
        "tf": reader.bounds(t["tf"], "task.tf"),
        "momentum": reader.vector(t["momentum"], "task.momentum"),
        "weights": {k: float(v) for k, v in t["weights"].items()},
    }
    return Config(
        path=EXAMPLE,
        robot={"library": data["robot"]["library"]},
        task=task,
        method=reader.method(data["method"]),
        ipopt={},
        output=reader.output(data.get("output", {})),
        text=EXAMPLE.read_text(),
        target=reader.target(data["target"]),
    )


def test_example_config_builds_and_runs(tmp_path):
    from freefloat.io.build import build_robot, build_task
    from freefloat.io.run import run_config

    config = _example_config()
    task = build_task(config, build_robot(config))
    assert isinstance(task, Capture)
    run = run_config(config)
    assert run.result.status is ff.Status.SOLVED, run.result.message
    assert run.simulation is not None and run.costs is not None
    report = capture_report(task, run.result, run.simulation)
    assert report.simulation.position <= 1e-6 and report.simulation.velocity <= 1e-6
    from freefloat.outputs import write_results

    files = write_results(tmp_path / "out", run, figures=False, animation=False)
    assert "summary" in files


def test_capture_config_without_target_is_refused():
    from freefloat.io.build import build_robot, build_task

    config = _example_config()
    import dataclasses

    bare = dataclasses.replace(config, target=None)
    with pytest.raises(ConfigError, match=r"target: missing section \[target\]"):
        build_task(bare, build_robot(bare))


# -- capture, then detumble (two phases, the stack's momentum carried across) --------------------


def test_capture_then_detumble_carries_the_momentum_and_bounds_the_grasp_force(robot):
    from freefloat.planning import CaptureAndDetumble, DetumbleWeights

    task = _task(robot)
    job = CaptureAndDetumble(
        task,
        duration=(0.5, 30.0),
        weights=DetumbleWeights(time=1.0, effort=0.1),
        max_grasp_force=0.2,
    )
    result = ff.solve(job.problem(), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    approach, detumble = result.solution.phase(0), result.solution.phase(1)
    n, stack = task.n_joints, job.stack
    # The capture still holds, against the target's numeric motion.
    errors = capture_errors_at(task, approach)
    assert errors.position <= 1e-6 and errors.velocity <= 1e-6
    # Momentum carried exactly: the chaser's motion at capture has the stack's momentum, and the
    # base twist is the same before and after (no impulse).
    x = np.asarray(approach.states[-1])
    q, qd, theta = x[:n], x[n : 2 * n], x[2 * n : 2 * n + 1]
    twist = robot.base_twist(q, qd, momentum=robot.base_momentum(theta, task.world_momentum))
    np.testing.assert_allclose(
        stack.momentum_world(q, qd, twist, theta), job.stack_momentum, atol=1e-12
    )
    after = stack.base_twist(q, qd, momentum=stack.base_momentum(theta, job.stack_momentum))
    np.testing.assert_allclose(after, twist, atol=1e-13)
    # Joints at rest at the end, the force bound active, the simulation agrees.
    np.testing.assert_allclose(detumble.states[-1][n : 2 * n], 0.0, atol=1e-9)
    wrench = job.grasp_wrench()
    nodes = detumble.discretisation.node_state_points
    forces = [
        float(np.linalg.norm(np.asarray(wrench(t, xk, uk)[0])))
        for t, xk, uk in zip(
            detumble.time[nodes], detumble.states[nodes], detumble.controls, strict=True
        )
    ]
    assert 0.19 <= max(forces) <= 0.2 + 1e-6
    sim = ff.verify.simulate(result.solution, phase=1)
    assert sim.success and np.max(np.abs(sim.final_error)) <= 1e-6
    # The grasp force against m_T times second differences of the simulated target CoM.
    time = sim.time
    com = job.stack_com0 + np.outer(time - task.t0, job.stack_momentum[:2] / stack.total_mass)
    states = sim.states
    base = np.asarray(
        stack.functions.base_position.map(time.size)(states[:, :n].T, states[:, 2 * n].T, com.T)
    ).T
    centre = np.array(
        [
            stack.frame_position(s[:n], "captured_target", b, s[2 * n : 2 * n + 1])
            for s, b in zip(states, base, strict=True)
        ]
    )
    worst = 0.0
    breaks = detumble.t0 + (detumble.tf - detumble.t0) * np.asarray(detumble.mesh.breakpoints)
    checked = 0
    for k in range(3, time.size - 3, 25):
        steps = np.diff(time[k - 1 : k + 2])
        inside = np.any((breaks >= time[k - 1]) & (breaks <= time[k + 1]))
        if inside or not np.allclose(steps, steps[0], rtol=1e-9):
            continue  # the control may jump at a breakpoint
        accel = (centre[k + 1] - 2 * centre[k] + centre[k - 1]) / steps[0] ** 2
        u = detumble.control(np.array([time[k]]))[0]
        force = np.asarray(wrench(time[k], states[k], u)[0]).ravel()
        worst = max(worst, float(np.linalg.norm(force - job.capture.target.mass * accel)))
        checked += 1
    assert checked >= 5 and worst <= 1e-6
    print(
        f"\ncapture and detumble: J = {result.objective:.8g}, tf = {approach.tf:.6g} s, "
        f"end {detumble.tf:.6g} s, max grasp force {max(forces):.6g} N; against m_T times "
        f"differences of the simulated target CoM: {worst:.3g} N ({checked} times)"
    )


def capture_errors_at(task, phase):
    from freefloat.planning.capture import capture_errors

    return capture_errors(task, np.asarray(phase.states[-1]), float(phase.tf))


@pytest.mark.slow
def test_spatial_capture_by_a_seven_joint_arm():
    """satellite_iiwa14 reaches a tumbling target placed where its flange is at 8 s along a
    smooth motion (so a capture exists); about 13 s on a shared 2-core machine."""
    from scipy.spatial.transform import Rotation

    from freefloat.planning.point_to_point import _attitude_along, _Quintic

    robot = ff.robots.get("satellite_iiwa14")
    n = robot.n_joints
    q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0])
    q1 = q0 + np.array([0.4, 0.3, -0.2, 0.4, 0.2, -0.3, 0.1])
    qd1 = np.array([0.02, 0.01, -0.01, 0.02, 0.01, 0.0, 0.02])
    T = 8.0
    path = _Quintic(0.0, T, np.stack([q0, q1, np.zeros(n), qd1]))
    attitude = _attitude_along(robot, path, np.linspace(0, T, 101), np.array([0, 0, 0, 1.0]))[-1]
    probe = Capture(robot, TargetBody(mass=200.0, inertia=[30.0, 40.0, 50.0]), q0=q0)
    qT, qdT, _ = path.evaluate(T)
    ee = probe.end_effector_at(np.concatenate([qT, qdT, attitude]), T)
    r_ee = np.asarray(robot.functions.frame_orientation("flange")(qT, attitude))
    rho = np.array([0.0, 0.0, -0.4])
    arm = r_ee @ rho
    target = TargetBody(
        mass=200.0,
        inertia=[30.0, 40.0, 50.0],
        position=ee["position"] - arm,
        attitude=Rotation.from_matrix(r_ee).as_quat(),
        velocity=ee["velocity"] - np.cross(ee["omega"], arm),
        angular_velocity=r_ee.T @ ee["omega"],
        grapple_point=rho,
        grasp_axis=[0.0, 0.0, 1.0],
        t0=T,
    )
    task = Capture(
        robot, target, q0=q0, tf=(2.0, 20.0), weights=CaptureWeights(time=0.1, effort=0.1, base=1.0)
    )
    result = ff.solve(task.problem(), refiner=ff.PHAdaptive(tolerance=1e-5))
    assert result.status is ff.Status.SOLVED, result.message
    report = capture_report(task, result, ff.verify.simulate(result.solution))
    print(f"\nspatial: J = {result.objective:.8g}, {report}")
    assert report.solution.position <= 1e-9 and report.solution.velocity <= 1e-9
    assert report.simulation.position <= 1e-6 and report.simulation.velocity <= 1e-6
    assert report.simulation.axis <= 1e-5 and report.simulation.angular_velocity <= 1e-5


def test_extra_path_constraints_reach_the_phase(robot):
    # The hook for collision rows (freefloat.planning.collision) on the capture's states.
    extra = ff.PathConstraint("joint1_window", lambda t, x, u, p: x[0], (-3.0, 3.0))
    task = _task(robot, keep_out=0.2, path_constraints=[extra])
    names = [c.name for c in task.phase().path_constraints]
    assert "joint1_window" in names
    assert len(names) >= 2  # the keep-out rows are kept beside it
