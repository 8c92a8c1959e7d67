"""Bad input: every user mistake raises ModelError naming the body, joint, frame or argument."""

from __future__ import annotations

import numpy as np
import pytest

import freefloat.robots as robots
from freefloat import ModelError
from freefloat.models import Body, Frame, FreeFloatingRobot, Joint, Placement


def body(name, **kw):
    return Body(name, kw.pop("mass", 1.0), kw.pop("com", np.zeros(3)), kw.pop("inertia", np.eye(3)))


def build(joints, bodies=None, frames=(), planar=False):
    names = {"base"} | {j.parent for j in joints} | {j.child for j in joints}
    bodies = bodies or [body(n) for n in sorted(names)]
    return FreeFloatingRobot.from_parts(bodies, joints, frames, planar=planar)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Body("link", -1.0), r"body 'link' mass: expected a finite mass >= 0"),
        (lambda: Body("link", np.inf), r"body 'link' mass"),
        (
            lambda: Body("link", 1.0, inertia=np.diag([1.0, 1.0, -0.1])),
            r"body 'link' inertia: expected a positive semi-definite",
        ),
        (
            lambda: Body("link", 0.0, inertia=np.diag([1e-30, 0.0, -1e-30])),
            r"body 'link' inertia: expected a positive semi-definite",
        ),
        (
            lambda: Body("link", 1.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]),
            r"body 'link' inertia: expected a symmetric",
        ),
        (lambda: Body("link", 1.0, com=[0, 0]), r"body 'link' com: expected an array of shape"),
        (lambda: Body("link", 1.0, com=[0, np.nan, 0]), r"body 'link' com: expected finite"),
        (
            lambda: Joint("elbow", "fixed", "a", "b"),
            r"joint 'elbow' kind: .*a fixed joint is a Frame",
        ),
        (lambda: Joint("elbow", "floating", "a", "b"), r"joint 'elbow' kind: .*floating or planar"),
        (lambda: Joint("elbow", "planar", "a", "b"), r"joint 'elbow' kind"),
        (
            lambda: Joint("elbow", "revolute", "a", "b", axis=[0, 0, 0]),
            r"joint 'elbow' axis: expected a non-zero",
        ),
        (
            lambda: Joint("elbow", "revolute", "a", "b", Placement(2 * np.eye(3))),
            r"placement rotation: expected a proper rotation",
        ),
        (
            lambda: Joint("elbow", "revolute", "a", "b", Placement(np.diag([1.0, 1.0, -1.0]))),
            r"placement rotation",
        ),
    ],
)
def test_constant_errors_name_the_culprit(make, match):
    with pytest.raises(ModelError, match=match):
        make()


def test_continuous_counts_as_revolute():
    assert Joint("wrist", "continuous", "a", "b").kind == "revolute"


def test_tree_errors():
    with pytest.raises(
        ModelError, match=r"joint 'j1' parent: expected the name of a body, got 'nowhere'"
    ):
        build([Joint("j1", "revolute", "nowhere", "link")], bodies=[body("base"), body("link")])
    with pytest.raises(ModelError, match=r"body 'c'.*joints 'j2' and 'j3'.*closed kinematic loops"):
        build(
            [
                Joint("j1", "revolute", "base", "a"),
                Joint("j2", "revolute", "a", "c"),
                Joint("j3", "revolute", "base", "c"),
            ]
        )
    with pytest.raises(ModelError, match=r"closed kinematic loop"):
        build(
            [Joint("j1", "revolute", "a", "b"), Joint("j2", "revolute", "b", "a")],
            bodies=[body("base"), body("a"), body("b")],
        )
    with pytest.raises(ModelError, match=r"exactly one root body.*\['base', 'loose'\]"):
        build(
            [Joint("j1", "revolute", "base", "a")], bodies=[body("base"), body("a"), body("loose")]
        )
    with pytest.raises(
        ModelError, match=r"joint 'j2'.*topological order.*move joint 'j2' after joint 'j1'"
    ):
        build([Joint("j2", "revolute", "a", "b"), Joint("j1", "revolute", "base", "a")])
    with pytest.raises(ModelError, match=r"unique names"):
        build([Joint("j1", "revolute", "base", "a"), Joint("j1", "revolute", "a", "b")])
    with pytest.raises(ModelError, match=r"frame 'tool' body: expected the name of a body"):
        build([Joint("j1", "revolute", "base", "a")], frames=[Frame("tool", "ghost")])


def test_planar_model_rejects_out_of_plane_motion():
    with pytest.raises(ModelError, match=r"joint 'j1' axis: expected a revolute axis along z"):
        build([Joint("j1", "revolute", "base", "a", axis=[1, 0, 0])], planar=True)
    with pytest.raises(ModelError, match=r"joint 'j1' axis: expected a prismatic axis in the x-y"):
        build([Joint("j1", "prismatic", "base", "a", axis=[0, 0, 1])], planar=True)
    tilted = Placement(np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]))
    with pytest.raises(ModelError, match=r"joint 'j1' placement: expected a rotation about z"):
        build([Joint("j1", "revolute", "base", "a", tilted)], planar=True)


@pytest.fixture(scope="module")
def seed():
    return robots.seed_two_link()


def test_unknown_frame_names_list_the_known_ones(seed):
    with pytest.raises(ModelError, match=r"frame: expected .*'end_effector'.*got 'hand'"):
        seed.frame_position([0, 0], "hand")
    with pytest.raises(ModelError, match=r"frame: expected"):
        seed.functions.generalized_jacobian("hand")
    with pytest.raises(ModelError, match=r"end_effectors: frame: expected"):
        FreeFloatingRobot(seed.tree, planar=True, end_effectors=("hand",))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda r: r.joint_accelerations([0, 0, 0], [0, 0], [0, 0]),
            r"q: expected an array of shape \(2,\).*got shape \(3,\).*2 joints",
        ),
        (
            lambda r: r.joint_accelerations([0, 0], [0], [0, 0]),
            r"qd: expected an array of shape \(2,\)",
        ),
        (lambda r: r.joint_accelerations([0, 0], [0, 0], np.zeros((2, 2))), r"tau: expected"),
        (
            lambda r: r.joint_accelerations([0, 0], [0, 0], [0, 0], momentum=np.zeros(6)),
            r"momentum: expected an array of shape \(3,\)",
        ),
        (lambda r: r.momentum([0, 0], [0, 0], np.zeros(6)), r"base_twist: expected .*\(3,\)"),
        (
            lambda r: r.frame_position([0, 0], "end_effector", [0, 0, 0]),
            r"base_position: expected an array of shape \(2,\)",
        ),
        (
            lambda r: r.frame_position([0, 0], "end_effector", None, [0, 0, 0, 1]),
            r"base_attitude: expected an array of shape \(1,\)",
        ),
        (lambda r: r.generalized_inertia("abc"), r"q: expected 2 numbers"),
        (lambda r: r.base_twist([0, np.inf], [0, 0]), r"q: expected finite numbers"),
    ],
)
def test_wrong_array_sizes_name_the_argument(seed, call, match):
    with pytest.raises(ModelError, match=match):
        call(seed)


def test_quaternion_derivative_is_for_spatial_bases(seed):
    with pytest.raises(ModelError, match=r"quaternion_derivative.*attitude_derivative"):
        _ = seed.functions.quaternion_derivative
    np.testing.assert_array_equal(seed.attitude_derivative([0.3], [2.0]), [2.0])


def test_point_masses_rods_and_massless_bodies_are_bodies():
    # Physical limits of a rigid body: positive semi-definite, and rounding below zero is kept.
    assert Body("imu", 0.05, inertia=np.zeros((3, 3))).mass == 0.05
    assert Body("rod", 1.0, inertia=np.diag([1.0, 1.0, 0.0])).inertia[2, 2] == 0.0
    assert Body("hip", 0.0, inertia=np.zeros((3, 3))).mass == 0.0
    rounded = np.diag([3e-6, 1e-22, -2e-22])
    np.testing.assert_array_equal(Body("base", 1.0, inertia=rounded).inertia, rounded)


def test_degenerate_trees_name_the_joint_or_the_base():
    massless = Body("tip", 0.0, inertia=np.zeros((3, 3)))
    with pytest.raises(ModelError, match=r"joint 'wrist': .*body 'tip' and the bodies beyond it "):
        build(
            [Joint("elbow", "revolute", "base", "arm"), Joint("wrist", "revolute", "arm", "tip")],
            bodies=[body("base"), body("arm"), massless],
        )
    # a point mass on the axis of its joint: mass, but nothing the joint moves
    on_axis = Body("tip", 1.0, inertia=np.zeros((3, 3)))
    with pytest.raises(ModelError, match=r"joint 'wrist': .*do not resist its motion"):
        build([Joint("wrist", "revolute", "base", "tip")], bodies=[body("base"), on_axis])
    # the same massless body between two joints is fine: the hip of a leg
    build(
        [
            Joint("yaw", "revolute", "base", "hip"),
            Joint("pitch", "revolute", "hip", "leg", axis=[0, 1, 0]),
        ],
        bodies=[body("base"), Body("hip", 0.0, inertia=np.zeros((3, 3))), body("leg")],
    )
    base = Body("base", 0.0, inertia=np.zeros((3, 3)))
    with pytest.raises(ModelError, match=r"body 'base' \(the free-floating base\): .*singular"):
        build([Joint("j", "revolute", "base", "arm")], bodies=[base, body("arm")])
