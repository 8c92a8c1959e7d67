"""URDF import: round trips, Pinocchio's own URDF parser as oracle, and every kind of bad file."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from pinocchio_oracle import Oracle
from random_trees import random_robot, random_state

import freefloat.robots as robots
from freefloat import ModelError
from freefloat.robots import from_urdf, from_urdf_string, to_urdf


def pinocchio_h_star(path, robot, q):
    """H* from Pinocchio's URDF parser and CRBA, in our joint order (matched by joint name)."""
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model.gravity = pin.Motion.Zero()
    config = pin.neutral(model)
    index = [model.joints[model.getJointId(name)].idx_v for name in robot.joint_names]
    for j, name in enumerate(robot.joint_names):
        config[model.joints[model.getJointId(name)].idx_q] = q[j]
    mass = pin.crba(model, model.createData(), config)
    mass = np.triu(mass) + np.triu(mass, 1).T
    order = list(range(6)) + index
    mass = mass[np.ix_(order, order)]
    return mass[6:, 6:] - mass[:6, 6:].T @ np.linalg.solve(mass[:6, :6], mass[:6, 6:])


@pytest.mark.parametrize("name", robots.names())
def test_shipped_urdf_is_the_library_robot(name):
    robot = robots.get(name)
    path = robots.urdf_path(name)
    loaded = from_urdf(path)
    fresh = from_urdf_string(to_urdf(robot))
    # Compared as numbers, not text (the last digit of an rpy angle may differ between libms).
    for a, b in zip(
        loaded.tree.bodies + loaded.tree.joints, fresh.tree.bodies + fresh.tree.joints, strict=True
    ):
        assert a.name == b.name, "regenerate data/ with to_urdf (see docs/models.md)"
        for field in ("mass", "com", "inertia", "axis"):
            if hasattr(a, field):
                np.testing.assert_allclose(
                    getattr(a, field),
                    getattr(b, field),
                    rtol=1e-14,
                    atol=1e-15,
                    err_msg="regenerate data/ (docs/models.md)",
                )
    assert (loaded.planar, loaded.end_effectors, loaded.joint_names) == (
        robot.planar,
        robot.end_effectors,
        robot.joint_names,
    )
    q, qd, tau = random_state(robot, 0)
    np.testing.assert_allclose(
        loaded.generalized_inertia(q), robot.generalized_inertia(q), rtol=1e-13, atol=1e-13
    )
    np.testing.assert_allclose(
        loaded.joint_accelerations(q, qd, tau),
        robot.joint_accelerations(q, qd, tau),
        rtol=1e-12,
        atol=1e-12,
    )


@pytest.mark.parametrize("name", ["satellite_iiwa14", "dual_arm_satellite"])
def test_pinocchio_urdf_parser_agrees(name):
    robot = from_urdf(robots.urdf_path(name))
    q, _, _ = random_state(robot, 1)
    reference = pinocchio_h_star(robots.urdf_path(name), robot, q)
    np.testing.assert_allclose(robot.generalized_inertia(q), reference, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 4])
def test_round_trip_of_random_trees(seed, tmp_path):
    robot = random_robot(seed)
    path = tmp_path / "robot.urdf"
    path.write_text(to_urdf(robot))
    loaded = from_urdf(path)
    # The importer numbers joints depth-first (one arm after the other): match them by name.
    order = [robot.joint_names.index(name) for name in loaded.joint_names]
    q, qd, tau = random_state(robot, seed)
    np.testing.assert_allclose(
        loaded.joint_accelerations(q[order], qd[order], tau[order]),
        robot.joint_accelerations(q, qd, tau)[order],
        rtol=1e-10,
        atol=1e-12,
    )
    reference = pinocchio_h_star(path, loaded, q)
    np.testing.assert_allclose(loaded.generalized_inertia(q), reference, rtol=1e-10, atol=1e-12)


LINK = """<link name="{name}"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/><mass value="{mass}"/>
<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial></link>"""
JOINT = """<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="0 0 0.3" rpy="0.1 0.2 0.3"/><axis xyz="0 1 0"/>
<limit lower="-3" upper="3" effort="10" velocity="1"/></joint>"""


def urdf(*parts: str, head: str = "") -> str:
    return f'<?xml version="1.0"?>{head}<robot name="test">' + "".join(parts) + "</robot>"


def link(name, mass=2.0, i=0.1):
    return LINK.format(name=name, mass=mass, i=i)


def joint(name, parent, child, kind="revolute"):
    return JOINT.format(name=name, parent=parent, child=child, kind=kind)


def test_fixed_joints_merge_into_the_parent_body(tmp_path):
    text = urdf(
        link("base", 50, 5),
        link("arm"),
        link("tool", 1.0, 0.01),
        "<link name='tip'/>",
        joint("shoulder", "base", "arm"),
        joint("tool_mount", "arm", "tool", "fixed"),
        joint("tip_mount", "tool", "tip", "fixed"),
    )
    path = tmp_path / "fixed.urdf"
    path.write_text(text)
    robot = from_urdf(path)
    assert robot.body_names == ("base", "arm") and robot.n_joints == 1
    assert set(robot.frame_names) >= {"tool", "tip"}
    assert robot.total_mass == pytest.approx(53.0)
    q = np.array([0.4])
    np.testing.assert_allclose(
        robot.generalized_inertia(q), pinocchio_h_star(path, robot, q), rtol=1e-10
    )


def test_continuous_joint_and_default_axis():
    text = urdf(
        link("base"),
        link("a"),
        '<joint name="j" type="continuous"><parent link="base"/><child link="a"/></joint>',
    )
    robot = from_urdf_string(text)
    assert robot.tree.joints[0].kind == "revolute"
    np.testing.assert_array_equal(robot.tree.joints[0].axis, [1.0, 0.0, 0.0])


BAD = {
    "no_inertial": (
        urdf(link("base"), "<link name='arm'/>", joint("shoulder", "base", "arm")),
        r"joint 'shoulder': expected a revolute joint that moves some mass.*body 'arm' and the "
        r"bodies beyond it have no mass.*<inertial>",
    ),
    "point_mass_on_its_axis": (
        urdf(
            link("base"),
            link("arm", 1.0, 0.0).replace("0.1 0 0", "0 0 0"),
            joint("j", "base", "arm"),
        ),
        r"joint 'j': expected .*body 'arm' and the bodies beyond it do not resist its motion",
    ),
    "base_no_inertial": (
        urdf("<link name='base'/>", link("arm"), joint("j", "base", "arm")),
        r"body 'base' \(the free-floating base\): expected a base that.*resists every motion.*"
        r"satellite bus \(freefloat.robots.mount",
    ),
    "not_psd": (
        urdf(link("base"), link("arm", 1.0, -0.1), joint("j", "base", "arm")),
        r"link 'arm' inertia: expected a positive semi-definite",
    ),
    "not_psd_once_merged": (
        urdf(
            link("base", 50, 5),
            link("arm"),
            link("plate", 1.0, -0.5),
            joint("j", "base", "arm"),
            joint("bolt", "arm", "plate", "fixed"),
        ),
        r"link 'arm' inertia \(merged with \['plate'\], fixed to it\): expected a positive semi",
    ),
    "mimic": (
        urdf(
            link("base"),
            link("a"),
            link("b"),
            joint("j1", "base", "a"),
            joint("j2", "base", "b").replace(
                "</joint>", '<mimic joint="j9" multiplier="-1"/></joint>'
            ),
        ),
        r"joint 'j2' mimic: expected the name of another moving joint.*got joint 'j9'.*"
        r'mimic="independent"',
    ),
    "xacro_tag": (
        urdf(
            link("base"),
            '<xacro:property name="l" value="0.3"/>',
            head="",
        ).replace("<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" '),
        r"expected a URDF file \(plain XML\), got a xacro file.*Fix: expand it first, `xacro ",
    ),
    "xacro_expression": (
        urdf(link("base").replace('value="2.0"', 'value="${2 * m}"')),
        r"got a xacro file",
    ),
    "xacro_unbound_prefix": (urdf(link("base"), "<xacro:arm/>"), r"got a xacro file"),
    "negative_mass": (
        urdf(link("base"), link("arm", -1.0), joint("j", "base", "arm")),
        r"link 'arm' mass",
    ),
    "missing_mass": (
        urdf(
            link("base"),
            "<link name='a'><inertial><inertia ixx='1' ixy='0' "
            "ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>",
            joint("j", "base", "a"),
        ),
        r"link 'a' <inertial>: expected <mass",
    ),
    "loop": (
        urdf(
            link("base"),
            link("a"),
            link("b"),
            joint("j1", "base", "a"),
            joint("j2", "a", "b"),
            joint("j3", "base", "b"),
        ),
        r"link 'b': expected one parent joint.*'j2' and 'j3'.*closed kinematic loops",
    ),
    "cycle": (
        urdf(link("base"), link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")),
        r"closed loop",
    ),
    "floating": (
        urdf(link("base"), link("a"), joint("j", "base", "a", "floating")),
        r"joint 'j' type: .*got floating.*only the root link floats",
    ),
    "planar": (urdf(link("base"), link("a"), joint("j", "base", "a", "planar")), r"joint 'j' type"),
    "unknown_type": (
        urdf(link("base"), link("a"), joint("j", "base", "a", "spherical")),
        r"joint 'j' type",
    ),
    "unknown_link": (
        urdf(link("base"), joint("j", "base", "ghost")),
        r"joint 'j' child: expected the name of a <link>, got 'ghost'",
    ),
    "two_roots": (urdf(link("base"), link("other")), r"exactly one root link"),
    "bad_number": (
        urdf(link("base").replace('value="2.0"', 'value="heavy"')),
        r"link 'base' <mass value>: expected 1 numbers",
    ),
    "malformed": ("<robot><link name='base'>", r"well-formed XML"),
    "not_robot": ("<sdf/>", r"root element: expected <robot>"),
    "xxe": (
        urdf(
            link("base"), head='<!DOCTYPE robot [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>'
        ).replace('name="test"', 'name="&xxe;"'),
        r"line 1: expected no DOCTYPE or ENTITY declaration",
    ),
    "billion_laughs": (
        '<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
        + "".join(
            f' <!ENTITY lol{k} "{("&lol" + (str(k - 1) if k > 1 else "") + ";") * 10}">\n'
            for k in range(1, 10)
        )
        + ']>\n<robot name="&lol9;"/>',
        r"line 2: expected no DOCTYPE",
    ),
    "entity_only": ('<!ENTITY x "y"><robot/>', r"DOCTYPE or ENTITY"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_urdf_raises_model_error_naming_the_culprit(case, tmp_path):
    text, match = BAD[case]
    path = tmp_path / f"{case}.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=match) as info:
        from_urdf(path)
    assert str(path) in str(info.value)


def test_missing_file():
    with pytest.raises(ModelError, match=r"URDF path: expected a readable file"):
        from_urdf("/nonexistent/robot.urdf")


# -- what real robot descriptions contain (the example-robot-data corpus, in miniature) ---------
def pinocchio_mass_matrix(path, robot, q, **options):
    """Floating-base CRBA mass matrix of Pinocchio's URDF parser, our joint order."""
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), **options)
    config = pin.neutral(model)
    index = list(range(6))
    for j, name in enumerate(robot.joint_names):
        config[model.joints[model.getJointId(name)].idx_q] = q[j]
        index.append(model.joints[model.getJointId(name)].idx_v)
    mass = pin.crba(model, model.createData(), config)
    mass = np.triu(mass) + np.triu(mass, 1).T
    return mass[np.ix_(index, index)]


def point_link(name, mass, inertia="0 0 0 0 0 0", xyz="0.05 0.02 0"):
    ixx, ixy, ixz, iyy, iyz, izz = inertia.split()
    return (
        f'<link name="{name}"><inertial><origin xyz="{xyz}" rpy="0.3 0 0"/>'
        f'<mass value="{mass}"/><inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" '
        f'iyz="{iyz}" izz="{izz}"/></inertial></link>'
    )


def test_point_mass_and_rounded_links_are_valid_once_merged(tmp_path):
    # An IMU as a point mass, a sensor whose inertia rounds to slightly indefinite, and a base
    # whose own inertia has an eigenvalue of -2e-22: each fine on the body it is fixed to.
    text = urdf(
        point_link(
            "base", 20.0, "1e-6 0 0 1e-6 0 3e-6".replace("1e-6 0 0 1e-6", "1e-6 1e-6 0 1e-6")
        ),
        link("trunk", 30.0, 1.0),
        point_link("imu", 0.05),
        point_link("antenna", 0.2, "1e-5 0 1.1e-5 1e-5 0 1e-5"),
        link("arm"),
        point_link("head", 1.3),
        joint("trunk_fixed", "base", "trunk", "fixed"),
        joint("imu_fixed", "trunk", "imu", "fixed"),
        joint("antenna_fixed", "trunk", "antenna", "fixed"),
        joint("shoulder", "trunk", "arm"),
        joint("neck", "trunk", "head"),  # a point mass off the joint axis moves: a body
    )
    path = tmp_path / "dummies.urdf"
    path.write_text(text)
    robot = from_urdf(path)
    assert robot.body_names == ("base", "arm", "head")
    q = np.array([0.4, -1.1])
    np.testing.assert_allclose(
        robot.mass_matrix(q), pinocchio_mass_matrix(path, robot, q), rtol=1e-12, atol=1e-13
    )


def test_massless_links_between_the_joints_of_a_hip(tmp_path):
    # hip_yaw -> (massless) -> hip_roll -> (massless, no <inertial>) -> hip_pitch -> thigh
    text = urdf(
        link("pelvis", 10.0, 0.5),
        '<link name="yaw_link"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" '
        'iyy="0" iyz="0" izz="0"/></inertial></link>',
        "<link name='roll_link'/>",
        link("thigh", 3.0, 0.05),
        joint("hip_yaw", "pelvis", "yaw_link").replace('xyz="0 1 0"', 'xyz="0 0 1"'),
        joint("hip_roll", "yaw_link", "roll_link").replace('xyz="0 1 0"', 'xyz="1 0 0"'),
        joint("hip_pitch", "roll_link", "thigh"),
    )
    path = tmp_path / "hip.urdf"
    path.write_text(text)
    robot = from_urdf(path)
    assert robot.body_names == ("pelvis", "yaw_link", "roll_link", "thigh")
    assert robot.tree.bodies[1].mass == 0.0 == robot.tree.bodies[2].mass
    q, qd, tau = np.array([0.3, -0.7, 1.2]), np.array([0.5, 1.0, -0.4]), np.array([1.0, 2, 3])
    np.testing.assert_allclose(
        robot.mass_matrix(q), pinocchio_mass_matrix(path, robot, q), rtol=1e-12, atol=1e-13
    )
    oracle = Oracle(robot)
    config = oracle.config(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), q)
    twist = robot.base_twist(q, qd)
    np.testing.assert_allclose(
        robot.joint_accelerations(q, qd, tau),
        oracle.aba(config, twist, qd, tau)[6:],
        rtol=1e-10,
    )


def test_a_massless_leaf_is_what_makes_pinocchio_aba_nan(tmp_path):
    text = urdf(link("base"), link("arm"), "<link name='tip'/>", joint("j1", "base", "arm"))
    text = text.replace("</robot>", joint("j2", "arm", "tip") + "</robot>")
    path = tmp_path / "leaf.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=r"joint 'j2': .*body 'tip' and the bodies beyond"):
        from_urdf(path)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    model.gravity = pin.Motion.Zero()
    accel = pin.aba(model, model.createData(), pin.neutral(model), np.zeros(8), np.ones(8))
    assert not np.all(np.isfinite(accel))


def test_a_massless_root_link_needs_a_bus(tmp_path):
    text = urdf("<link name='world'/>", link("arm"), joint("j", "world", "arm"))
    path = tmp_path / "fixed_base_arm.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=r"body 'world' \(the free-floating base\)"):
        from_urdf(path)
    robot = robots.mount(robots.Bus(100.0, (1, 1, 1)), robots.Arm(path, position=(0.5, 0, 0)))
    assert robot.body_names == ("bus", "arm") and "world" in robot.frame_names


def test_mimic_joints_load_as_independent_joints_when_asked(tmp_path):
    gripper = joint("right_finger", "base", "b", "prismatic").replace(
        "</joint>", '<mimic joint="left_finger" multiplier="1" offset="0"/></joint>'
    )
    text = urdf(
        link("base", 10.0, 0.5),
        link("a"),
        link("b"),
        joint("left_finger", "base", "a", "prismatic"),
        gripper,
    )
    path = tmp_path / "gripper.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=r"joint 'right_finger' <mimic joint='left_finger'>"):
        from_urdf(path, mimic="refuse")
    assert from_urdf(path).joint_names == ("left_finger",)  # coupled by default (test_mimic.py)
    robot = from_urdf(path, mimic="independent")
    assert robot.joint_names == ("left_finger", "right_finger")
    q = np.array([0.01, -0.02])
    np.testing.assert_allclose(
        robot.mass_matrix(q), pinocchio_mass_matrix(path, robot, q, mimic=False), rtol=1e-12
    )
    with pytest.raises(ModelError, match=r"mimic: expected one of \['couple', 'independent', 'r"):
        from_urdf(path, mimic="yes")


def test_xacro_namespace_alone_and_xacro_in_comments_are_plain_urdf(tmp_path):
    # What xacro writes keeps the namespace declaration and often commented-out macros.
    text = urdf(link("base"), "<!-- <xacro:property name='x' value='${1 + 1}'/> -->").replace(
        "<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" '
    )
    path = tmp_path / "expanded.urdf.xacro"
    path.write_text(text)
    assert from_urdf(path).body_names == ("base",)


def test_xacro_file_message_names_the_command(tmp_path):
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(urdf(link("base"), '<xacro:include filename="x.xacro"/>'))
    with pytest.raises(ModelError, match=r"`xacro arm.urdf.xacro > arm.urdf`") as info:
        from_urdf(path)
    assert str(path) in str(info.value)


def test_byte_order_mark_in_text_is_dropped():
    text = "\ufeff" + urdf(link("base"))
    assert from_urdf_string(text).body_names == ("base",)
    assert from_urdf_string(text.encode("utf-8")).body_names == ("base",)
