"""The animation draws a robot's bus as the box of its ``base_size``."""

from __future__ import annotations

import numpy as np

import freefloat.robots as robots
from freefloat.plotting.animation import _base_box


def test_the_bus_is_drawn_with_its_size_about_the_bus_origin():
    bus = robots.Bus(500.0, (1.2, 0.8, 1.5), com=(0.1, 0.0, 0.0))
    arm = robots.Arm(robots.urdf_path("seed_two_link"), position=(0.6, 0, 0), prefix="a_")
    robot = robots.mount(bus, arm)
    attitude = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, np.sin(0.5), np.cos(0.5)]])
    position = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    corners = _base_box(robot, attitude, position)
    np.testing.assert_allclose(corners[0].min(axis=0), [-0.6, -0.4, -0.75])
    np.testing.assert_allclose(corners[0].max(axis=0), [0.6, 0.4, 0.75])
    np.testing.assert_allclose(corners[1].mean(axis=0), [1.0, 2.0, 3.0], atol=1e-12)


def test_a_robot_without_a_size_keeps_the_box_that_reaches_its_joints():
    robot = robots.satellite_iiwa14()
    corners = _base_box(robot, np.array([[0.0, 0.0, 0.0, 1.0]]), np.zeros((1, 3)))
    com = robot.tree.bodies[robot.tree.base].com
    np.testing.assert_allclose(corners[0].mean(axis=0), com, atol=1e-12)
    reach = np.abs(robot.tree.joints[0].placement.translation - com).max()  # joint 1 on the bus
    np.testing.assert_allclose(corners[0].max(axis=0) - com, reach)
