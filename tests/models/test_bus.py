"""robots.Bus, robots.Arm and robots.mount: what they build and every mistake they name."""

from __future__ import annotations

import numpy as np
import pytest

import freefloat.robots as robots
from freefloat import ModelError

SEED = robots.urdf_path("seed_two_link")


def test_the_base_is_the_bus_with_each_root_link_merged_in():
    bus = robots.Bus(100.0, (1.0, 2.0, 3.0), com=(0.1, 0, 0))
    arms = [robots.Arm(SEED, position=(0.5, 0, 0), prefix=p) for p in ("a_", "b_")]
    robot = robots.mount(bus, arms)
    base = robot.tree.bodies[0]
    seed_base = robots.from_urdf(SEED).tree.bodies[0]
    assert base.name == "bus" and base.mass == pytest.approx(100.0 + 2 * seed_base.mass)
    assert robot.joint_names == ("a_joint1", "a_joint2", "b_joint1", "b_joint2")
    assert robot.end_effectors == ("a_end_effector", "b_end_effector")
    assert {"a_base", "b_base"} <= set(robot.frame_names)
    assert robot.name == "bus_2_arms" and robot.base_size == (1.0, 2.0, 3.0)
    np.testing.assert_allclose(bus.inertia, np.diag(np.array([13.0, 10.0, 5.0]) * 100 / 12))


def test_the_mount_pose_places_the_arm():
    arm = robots.Arm(SEED, position=(0.5, 0.2, 0.7), rpy=(0.0, 0.0, np.pi / 2))
    robot = robots.mount(robots.Bus(100.0, (1, 1, 1)), arm)
    alone = robots.from_urdf(SEED, planar=False)
    q = np.array([0.3, -0.4])
    tip = alone.frame_position(q, "end_effector")  # in the seed base frame
    rotated = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]) @ tip
    np.testing.assert_allclose(
        robot.frame_position(q, "end_effector"), rotated + np.array([0.5, 0.2, 0.7])
    )


def test_base_size_round_trips_through_urdf():
    robot = robots.mount(robots.Bus(100.0, (1.2, 1.0, 1.5)), robots.Arm(SEED, prefix="a_"))
    assert robots.from_urdf_string(robots.to_urdf(robot)).base_size == (1.2, 1.0, 1.5)


MISTAKES = [
    (lambda: robots.Bus(0.0, (1, 1, 1)), r"Bus mass: expected a positive mass"),
    (lambda: robots.Bus("heavy", (1, 1, 1)), r"Bus mass"),
    (lambda: robots.Bus(1.0, (1, 1)), r"Bus size: expected three positive extents"),
    (lambda: robots.Bus(1.0, (1, -1, 1)), r"Bus size"),
    (lambda: robots.Bus(1.0, (1, 1, 1), inertia=(1, 2)), r"Bus inertia: expected the principal"),
    (
        lambda: robots.Bus(1.0, (1, 1, 1), inertia=(1, 1, -1)),
        r"Bus: body 'bus' inertia: expected a positive semi-definite",
    ),
    (lambda: robots.Bus(1.0, (1, 1, 1), com=(0, 0)), r"Bus com"),
    (lambda: robots.Bus(1.0, (1, 1, 1), name=""), r"Bus name: expected a non-empty string"),
    (lambda: robots.Arm(3), r"Arm urdf: expected a path"),
    (lambda: robots.Arm(SEED, position=(0, 0)), r"Arm position"),
    (lambda: robots.Arm(SEED, rpy="up"), r"Arm rpy"),
    (lambda: robots.Arm(SEED, prefix=1), r"Arm prefix: expected a string"),
    (lambda: robots.Arm(SEED, mimic="yes"), r"Arm mimic: expected one of"),
    (lambda: robots.mount("bus", robots.Arm(SEED)), r"bus: expected a freefloat.robots.Bus"),
    (lambda: robots.mount(robots.Bus(1.0, (1, 1, 1)), []), r"arms: expected an Arm or a non-empty"),
    (
        lambda: robots.mount(robots.Bus(1.0, (1, 1, 1)), [robots.Arm(SEED), robots.Arm(SEED)]),
        r"arms\[1\] \(.*seed_two_link.urdf\), link 'base': expected names not used .*prefix=",
    ),
    (
        lambda: robots.mount(robots.Bus(1.0, (1, 1, 1), name="link1"), robots.Arm(SEED)),
        r"link 'link1': expected names not used by the bus",
    ),
    (
        lambda: robots.mount(robots.Bus(1.0, (1, 1, 1)), robots.Arm("/nonexistent.urdf")),
        r"URDF path: expected a readable file",
    ),
]


@pytest.mark.parametrize(("make", "match"), MISTAKES)
def test_mistakes_name_the_argument(make, match):
    with pytest.raises(ModelError, match=match):
        make()
