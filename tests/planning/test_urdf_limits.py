"""URDF ``<limit>`` elements as the default bounds of a planning task, and their overrides."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import freefloat as ff
from freefloat._core.errors import ModelError
from freefloat.io.build import bounds_from, build_robot, build_task
from freefloat.io.config import parse_config
from freefloat.models.tree import Joint, JointLimits
from freefloat.planning import PointToPoint, Weights
from freefloat.robots import from_urdf_string, to_urdf

PI = math.pi

ARM = """<?xml version="1.0"?>
<robot name="limited">
  <link name="base">
    <inertial><mass value="40"/><inertia ixx="6" ixy="0" ixz="0" iyy="6" iyz="0" izz="6"/>
    </inertial>
  </link>
  <link name="upper">
    <inertial><origin xyz="0.5 0 0"/><mass value="4"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.3"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.5 0 0"/><mass value="3"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="2.0" velocity="0.8" effort="12"/>
  </joint>
  <joint name="wrist" type="continuous">
    <parent link="upper"/><child link="fore"/><origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit velocity="1.2" effort="7"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def arm():
    return from_urdf_string(ARM, planar=True)


def test_the_robot_carries_the_urdf_limits(arm):
    limits = arm.joint_limits
    np.testing.assert_array_equal(limits.position[0], [-1.5, -math.inf])
    np.testing.assert_array_equal(limits.position[1], [2.0, math.inf])
    np.testing.assert_array_equal(limits.velocity, [0.8, 1.2])
    np.testing.assert_array_equal(limits.effort, [12.0, 7.0])
    np.testing.assert_array_equal(limits.continuous, [False, True])


def test_task_bounds_default_to_the_urdf_limits(arm):
    task = PointToPoint(arm, q0=[0.0, 0.0], qf=[1.0, 3.0])
    assert task.bound_sources == {
        "joint_bounds": "urdf",
        "rate_bounds": "urdf",
        "torque_bounds": "urdf",
    }
    phase = task.phase()
    bounds = {v.name: v.bounds for v in phase.states + phase.controls}
    assert bounds["q_shoulder"] == (-1.5, 2.0)
    assert bounds["q_wrist"] == (-math.inf, math.inf)  # continuous: unbounded
    assert bounds["qd_shoulder"] == (-0.8, 0.8)
    assert bounds["qd_wrist"] == (-1.2, 1.2)
    assert bounds["tau_shoulder"] == (-12.0, 12.0)
    assert bounds["tau_wrist"] == (-7.0, 7.0)


def test_a_given_bound_wins_over_the_urdf(arm):
    task = PointToPoint(arm, q0=[0.0, 0.0], qf=[1.0, 1.0], rate_bounds=(-0.3, 0.3))
    assert task.bound_sources["rate_bounds"] == "task"
    assert task.bound_sources["torque_bounds"] == "urdf"
    bounds = {v.name: v.bounds for v in task.phase().states}
    assert bounds["qd_shoulder"] == (-0.3, 0.3)
    assert bounds["q_shoulder"] == (-1.5, 2.0)


def test_robots_built_in_code_keep_the_old_defaults():
    robot = ff.robots.seed_two_link()
    task = PointToPoint(robot, q0=[0.0, 0.0], qf=[1.0, 1.0])
    assert set(task.bound_sources.values()) == {"default"}
    phase = task.phase()
    bounds = {v.name: v.bounds for v in phase.states + phase.controls}
    for label in task.joint_labels:
        assert bounds[f"q_{label}"] == (-PI, PI)
        assert bounds[f"qd_{label}"] == (-math.inf, math.inf)
        assert bounds[f"tau_{label}"] == (-math.inf, math.inf)


def test_a_revolute_joint_without_position_limits_keeps_minus_pi_to_pi():
    text = ARM.replace('lower="-1.5" upper="2.0" ', "")
    task = PointToPoint(from_urdf_string(text, planar=True), q0=[0.0, 0.0], qf=[1.0, 1.0])
    bounds = {v.name: v.bounds for v in task.phase().states}
    assert bounds["q_shoulder"] == (-PI, PI)
    assert bounds["qd_shoulder"] == (-0.8, 0.8)


def test_config_overrides_and_summary_field(tmp_path, arm):
    (tmp_path / "arm.urdf").write_text(ARM, encoding="utf-8")
    text = """
[robot]
urdf = "arm.urdf"
[task]
q0 = [0, 0]
qf = [1, 1]
rate_bounds = [-0.5, 0.5]
[task.weights]
time = 1.0
"""
    config = parse_config(text, tmp_path / "c.toml")
    task = build_task(config, build_robot(config))
    bounds = {v.name: v.bounds for v in task.phase().states + task.phase().controls}
    assert bounds["qd_shoulder"] == (-0.5, 0.5)  # the config wins
    assert bounds["q_shoulder"] == (-1.5, 2.0)  # the URDF elsewhere
    assert bounds["tau_wrist"] == (-7.0, 7.0)
    assert bounds_from(task) == {
        "joint_bounds": "urdf",
        "rate_bounds": "config",
        "torque_bounds": "urdf",
    }
    json.dumps(bounds_from(task))  # summary.json material


def test_planned_motion_respects_tight_urdf_velocity_limits():
    seed = to_urdf(ff.robots.seed_two_link())
    limit = 0.4  # the unbounded optimum moves faster (the paper's task runs up to 1 rad/s)
    tight = seed.replace('velocity="1e6"', f'velocity="{limit}"')
    robot = from_urdf_string(tight)
    task = PointToPoint(
        robot,
        q0=[PI / 14, PI / 19],
        qf=[PI / 3, 4 * PI / 5],
        weights=Weights(time=0.7, effort=0.1, base=2.0),
    )
    assert task.bound_sources["rate_bounds"] == "urdf"
    result = ff.solve(
        task.problem(),
        ff.Mesh.uniform(2, 5),
        scheme=ff.Radau(),
        refiner=ff.HPAdaptive(tolerance=1e-2),
        limits=ff.Limits(max_mesh_iterations=2),
    )
    assert result.solution is not None, result.message
    rates = result.phase().states[:, 2:4]
    assert np.max(np.abs(rates)) <= limit + 1e-7
    assert np.max(np.abs(rates)) >= limit - 1e-4  # the limit is active


def test_to_urdf_round_trips_limits(arm):
    back = from_urdf_string(to_urdf(arm))
    for key in ("velocity", "effort", "continuous"):
        np.testing.assert_array_equal(
            getattr(back.joint_limits, key), getattr(arm.joint_limits, key)
        )
    np.testing.assert_array_equal(back.joint_limits.position[0], arm.joint_limits.position[0])
    np.testing.assert_array_equal(back.joint_limits.position[1], arm.joint_limits.position[1])
    assert 'type="continuous"' in to_urdf(arm)


def test_robots_built_in_code_export_wide_open_limits_as_before():
    text = to_urdf(ff.robots.seed_two_link())
    assert f'<limit lower="{-PI!r}" upper="{PI!r}" effort="1e6" velocity="1e6"/>' in text


def test_lower_above_upper_is_refused_naming_the_joint():
    text = ARM.replace('lower="-1.5" upper="2.0"', 'lower="2.0" upper="-1.5"')
    with pytest.raises(ModelError, match=r"joint 'shoulder' <limit lower upper>.*lower <= upper"):
        from_urdf_string(text, planar=True)


@pytest.mark.parametrize(
    ("attribute", "match"),
    [('velocity="-0.8"', r"joint 'shoulder' <limit velocity>"), ('effort="x"', r"<limit effort>")],
)
def test_bad_limit_values_name_the_joint(attribute, match):
    key = attribute.split("=")[0]
    old = {"velocity": 'velocity="0.8"', "effort": 'effort="12"'}[key]
    with pytest.raises(ModelError, match=match):
        from_urdf_string(ARM.replace(old, attribute), planar=True)


def test_joint_limits_are_checked():
    with pytest.raises(ModelError, match="lower <= upper"):
        JointLimits(1.0, -1.0)
    with pytest.raises(ModelError, match="limits"):
        Joint("j", "revolute", "a", "b", limits=(-1.0, 1.0))  # type: ignore[arg-type]


def test_wide_open_placeholders_read_back_as_no_limit():
    """What to_urdf writes for a joint without limits (1e6, urdfdom needs the attributes) is
    read as unbounded, not as a finite bound that would scale the variables by 2e6."""
    robot = ff.robots.seed_two_link()
    again = from_urdf_string(to_urdf(robot), planar=True)
    limits = again.joint_limits
    assert np.all(np.isinf(limits.velocity)) and np.all(np.isinf(limits.effort))


def test_mounted_arms_keep_their_urdf_limits(tmp_path):
    from freefloat.robots import Arm, Bus, mount

    path = tmp_path / "arm.urdf"
    path.write_text(ARM)
    robot = mount(Bus(mass=100.0, size=(1.0, 1.0, 1.0)), [Arm(path)])
    np.testing.assert_array_equal(robot.joint_limits.velocity, [0.8, 1.2])
    np.testing.assert_array_equal(robot.joint_limits.continuous, [False, True])
