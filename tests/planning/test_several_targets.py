"""Several end-effector targets in one task: both hands of a dual-arm robot."""

from __future__ import annotations

import numpy as np
import pytest

import freefloat as ff
from freefloat.io.build import build_robot, build_task
from freefloat.io.config import parse_config
from freefloat.planning import EndEffectorTarget, PointToPoint, Weights

# The 14-joint robot's size warning is about solving it; these tests only build the task.
pytestmark = pytest.mark.filterwarnings("ignore:robot 'dual_arm_satellite' has 14 joints")


@pytest.fixture(scope="module")
def dual():
    return ff.robots.get("dual_arm_satellite")


def _hands(robot, q):
    """World positions of both flanges at joint positions ``q``, base at identity."""
    att, com = np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3)
    base = robot.functions.base_position(q, att, com)
    return [
        np.asarray(robot.functions.frame_position(f)(q, base, att)).ravel()
        for f in ("left_flange", "right_flange")
    ]


def test_each_target_gets_its_own_constraints_and_the_guess_meets_both(dual):
    rng = np.random.default_rng(2)
    q_star = 0.3 * rng.standard_normal(dual.n_joints)
    left, right = _hands(dual, q_star)
    task = PointToPoint(
        dual,
        q0=np.zeros(dual.n_joints),
        end_effector=[
            EndEffectorTarget("left_flange", left),
            EndEffectorTarget("right_flange", right, np.eye(3)),
        ],
        weights=Weights(effort=1.0),
        tf=8.0,
    )
    names = {c.name for c in task.phase().boundary_constraints}
    assert {
        "end_effector_position_left_flange",
        "end_effector_position_right_flange",
        "end_effector_orientation_right_flange",
    } <= names
    assert not any(n.startswith("end_effector_orientation_left") for n in names)
    # The inverse kinematics of the guess stacks both hands (14 joints, 6 equations); its small
    # pull towards q0 (weight 1e-3) leaves micrometres, against 5-60 cm from q0 itself.
    q_final = task._reaching_configuration(np.zeros(dual.n_joints))
    start = _hands(dual, np.zeros(dual.n_joints))
    for reached, wanted, before in zip(_hands(dual, q_final), (left, right), start, strict=True):
        assert np.linalg.norm(before - wanted) > 0.05
        np.testing.assert_allclose(reached, wanted, atol=1e-4)
    # The boundary residuals vanish at the state that reaches both.
    n = dual.n_joints
    xf = np.concatenate([q_star, np.zeros(n), [0.0, 0.0, 0.0, 1.0]])
    for c in task.phase().boundary_constraints:
        if c.name.startswith("end_effector_position"):
            value = np.asarray(c.function(0.0, xf, 8.0, xf, [])).ravel()
            np.testing.assert_allclose(value, 0.0, atol=1e-12)


def test_one_target_keeps_the_plain_names():
    robot = ff.robots.seed_two_link()
    task = PointToPoint(
        robot, q0=[0.1, 0.2], end_effector=(EndEffectorTarget("end_effector", [1.0, 0.5]),)
    )
    names = {c.name for c in task.phase().boundary_constraints}
    assert "end_effector_position" in names


@pytest.mark.parametrize(
    ("targets", "match"),
    [
        ([], "an empty sequence"),
        (
            [EndEffectorTarget("end_effector", [1, 0]), EndEffectorTarget("end_effector", [0, 1])],
            "one target per frame",
        ),
        ([EndEffectorTarget("end_effector", [1, 0]), "link2"], "EndEffectorTarget"),
        ([EndEffectorTarget("hand", [1, 0])], "hand"),
    ],
)
def test_bad_target_lists_are_named(targets, match):
    with pytest.raises(ff.FreefloatError, match=match):
        PointToPoint(ff.robots.seed_two_link(), q0=[0.1, 0.2], end_effector=targets)


def test_a_config_lists_several_targets():
    text = """
[robot]
library = "dual_arm_satellite"
[task]
q0 = [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
tf = 8.0
[[task.end_effector]]
frame = "left_flange"
position = [0.5, 0.8, 1.0]
[[task.end_effector]]
frame = "right_flange"
position = [0.5, -0.8, 1.0]
[task.weights]
effort = 1.0
"""
    config = parse_config(text, "two_hands.toml")
    task = build_task(config, build_robot(config))
    assert [t.frame for t in task.targets] == ["left_flange", "right_flange"]
    bad = text.replace('frame = "right_flange"\n', "")
    with pytest.raises(ff.FreefloatError, match=r"task.end_effector\[1\]"):
        parse_config(bad, "two_hands.toml")
