"""One robot layer: each algorithm has a Function built from its signature, and a numpy view."""

from __future__ import annotations

import inspect
import pickle

import numpy as np
import pytest
from random_trees import random_robot, random_state

import freefloat.robots as robots
from freefloat.models import algorithms
from freefloat.models.signatures import ARGUMENTS, QUANTITIES


def test_every_algorithm_is_a_quantity_with_known_arguments():
    # frame_pose returns two results (rotation, origin): an expression, not a Function.
    assert set(algorithms.__all__) - {"frame_pose"} == set(QUANTITIES)
    for name, quantity in QUANTITIES.items():
        parameters = list(inspect.signature(getattr(algorithms, name)).parameters)
        assert parameters[0] == "robot"
        assert set(quantity.inputs(with_momentum=True)) <= set(ARGUMENTS)


@pytest.mark.parametrize("make", [robots.seed_two_link, lambda: random_robot(4)])
def test_function_inputs_follow_the_algorithm_signature(make):
    robot = make()
    for name, quantity in QUANTITIES.items():
        if robot.planar and name == "quaternion_derivative":
            continue
        frame = robot.end_effectors[0] if quantity.per_frame else None
        for with_momentum in (False, True)[: 1 + quantity.takes_momentum]:
            function = robot.functions.function(name, frame, with_momentum=with_momentum)
            expected = [ARGUMENTS[p].symbol for p in quantity.inputs(with_momentum)]
            assert function.name_in() == expected
            assert function.name_out() == [quantity.output]
            sizes = [ARGUMENTS[p].size(robot) for p in quantity.inputs(with_momentum)]
            assert [function.size1_in(i) for i in range(function.n_in())] == sizes


def test_momentum_variants_agree_with_the_twist():
    robot = random_robot(5)
    q, qd, _ = random_state(robot, 0)
    h = np.linspace(-0.3, 0.6, robot.twist_dim)
    twist = robot.base_twist(q, qd, momentum=h)
    np.testing.assert_array_equal(robot.base_angular_velocity(q, qd, momentum=h), twist[3:6])
    np.testing.assert_array_equal(robot.base_linear_velocity(q, qd, momentum=h), twist[0:3])
    f = robot.functions.base_angular_velocity_with_momentum
    np.testing.assert_array_equal(np.asarray(f(q, qd, h)).ravel(), twist[3:6])


def test_unknown_names_are_attribute_errors():
    robot = robots.seed_two_link()
    assert not hasattr(robot.functions, "composite_rigid_body")
    assert not hasattr(robot.functions, "generalized_inertia_with_momentum")
    assert not hasattr(robot.expressions, "composite_rigid_body")


def test_a_used_robot_pickles_without_its_functions():
    robot = robots.seed_two_link()
    before = robot.joint_accelerations([0.1, 0.2], [0.3, 0.4], [1.0, -1.0])
    copy = pickle.loads(pickle.dumps(robot))
    np.testing.assert_array_equal(
        copy.joint_accelerations([0.1, 0.2], [0.3, 0.4], [1.0, -1.0]), before
    )
