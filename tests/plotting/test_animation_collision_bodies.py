"""The animation draws a capture's collision bodies (bus box, link capsules, the target's box).

The example capture of ``examples/planar_capture.toml`` with ``collision_bodies``: link capsules
(``frame_capsules``), a bus box on the base and the target as a box following its closed-form
motion (``target_collision_body``), the capture's collision path constraints on two pairs. The
outlines drawn are checked against the robot's frame poses and the target's numeric motion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.models import TargetBody
from freefloat.models.collision import Box, CollisionBody
from freefloat.planning import Capture, CaptureWeights
from freefloat.planning.capture import target_collision_body
from freefloat.plotting import animation
from freefloat.robots.collision_geometry import frame_capsules

ANGLE = 0.6886


def _target() -> TargetBody:
    return TargetBody(
        mass=20.0,
        inertia=[2.0, 2.0, 3.0],
        position=[2.307, 1.037, 0.0],
        velocity=[-0.0723, 0.0498, 0.0],
        attitude=[0.0, 0.0, math.sin(ANGLE / 2), math.cos(ANGLE / 2)],
        angular_velocity=[0.0, 0.0, 0.0536],
        grapple_point=[-0.3, 0.0, 0.0],
        grasp_axis=[1.0, 0.0, 0.0],
    )


@pytest.fixture(scope="module")
def solved():
    robot = ff.robots.get("seed_two_link")
    target = _target()
    bodies = [
        *frame_capsules(robot, radius=0.05),
        CollisionBody("bus", Box((0.6, 0.6, 0.2)), frame="base"),
        target_collision_body(target, shape="box", size=0.8),
    ]
    task = Capture(
        robot,
        target,
        q0=[math.pi / 14, math.pi / 19],
        tf=(1.0, 20.0),
        weights=CaptureWeights(time=0.7, effort=0.1, base=2.0),
        rate_bounds=(-1.0, 1.0),
        torque_bounds=([-10.0, -8.0], [10.0, 8.0]),
        momentum=[0.2, -0.1, 0.3],
        collision_bodies=bodies,
        collision_margin=0.02,
        collision_pairs=[("link1", "target"), ("link2", "bus")],
    )
    result = ff.solve(task.problem(), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    return task, result


def test_the_collision_rows_reach_the_capture_phase(solved):
    task, result = solved
    names = [c.name for c in task.phase().path_constraints]
    assert names == ["collision_link1_target", "collision_link2_bus"]
    assert result.between_nodes is None or result.between_nodes.max_violation <= 1e-6


def test_outlines_follow_the_robot_and_the_target(solved, tmp_path, monkeypatch):
    task, result = solved
    seen = {}
    build = animation._Scene.build

    def spy(*args, **kwargs):
        seen["scene"] = build(*args, **kwargs)
        return seen["scene"]

    monkeypatch.setattr(animation._Scene, "build", staticmethod(spy))
    animation.animate(result, task, tmp_path / "a.gif", frames=12)
    scene = seen["scene"]
    shapes = dict(scene.shapes)
    assert set(shapes) == {"link1", "link2", "bus", "target"}
    motion = ff.verify.base_motion(result, task, points=(12 - 1) * 8 + 1)
    time, q, att = motion.time[::8], motion.q[::8], motion.attitude[::8]
    robot = task.robot
    for k in (0, 5, 11):
        base = robot.base_position(q[k], att[k])
        # The bus box: its corners are the base frame's, rotated by the base angle.
        c, s = math.cos(att[k][0]), math.sin(att[k][0])
        rotation = np.array([[c, -s], [s, c]])
        corners = base + (rotation @ (0.3 * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])).T).T
        drawn = shapes["bus"][(0, 1)][k]
        for corner in corners:
            assert np.min(np.linalg.norm(drawn - corner, axis=1)) <= 1e-9
        # A link capsule: every outline point 0.05 m from the link's segment.
        start = robot.frame_position(q[k], "link2", base, att[k])
        end = robot.frame_position(q[k], "end_effector", base, att[k])
        outline = shapes["link2"][(0, 1)][k]
        outline = outline[np.all(np.isfinite(outline), axis=1)]
        along = np.clip((outline - start) @ (end - start) / np.sum((end - start) ** 2), 0, 1)
        gaps = np.linalg.norm(outline - (start + along[:, None] * (end - start)), axis=1)
        np.testing.assert_allclose(gaps, 0.05, atol=1e-9)
        # The target's box: centred on its numeric CoM, less the chaser's CoM drift.
        free = task.target.state_at(float(time[k]))
        centre = free.position[:2] - (time[k] - task.t0) * task.com_velocity
        box = shapes["target"][(0, 1)][k]
        np.testing.assert_allclose(np.mean(box[:4], axis=0), centre, atol=1e-9)


def test_spatial_captures_take_collision_bodies():
    robot = ff.robots.get("satellite_iiwa14")
    target = TargetBody(mass=250.0, inertia=[40.0, 55.0, 70.0], position=[1.5, 0.0, 0.5])
    task = Capture(
        robot,
        target,
        q0=np.zeros(robot.n_joints),
        collision_bodies=[
            CollisionBody("bus", Box((1, 1, 1)), frame=robot.body_names[0]),
            target_collision_body(target, spatial=True),
        ],
        collision_margin=0.05,
    )
    names = [c.name for c in task.phase().path_constraints]
    assert any(name.startswith("collision_") for name in names), names


def test_target_collision_body_checks_its_arguments():
    with pytest.raises(ProblemDefinitionError, match="shape"):
        target_collision_body(_target(), shape="cone")
    with pytest.raises(ProblemDefinitionError, match="size"):
        target_collision_body(_target(), size=-1.0)
    sphere = target_collision_body(_target())
    assert sphere.shape.radius == pytest.approx(0.3)  # to the grapple point
