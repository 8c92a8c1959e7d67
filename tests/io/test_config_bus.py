"""Arms from URDF files mounted on a satellite bus by a config: ``[robot.bus]``, ``[[robot.arms]]``.

The config path must build the same robot as the Python API (``robots.mount``) and as the library
robots it reproduces (``satellite_iiwa14``, ``dual_arm_satellite``), agree with Pinocchio for an
example-robot-data arm, and name ``file:key`` for every mistake.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pytest

import freefloat.robots as robots
from freefloat._core.errors import ConfigError
from freefloat.io.build import build_robot, build_task
from freefloat.io.config import load_config, parse_config
from freefloat.models import Body, FreeFloatingRobot
from freefloat.robots.library import _IIWA14_LINK0, BUS_MASS, BUS_SIZE, _iiwa_arm

TASK = """
[task]
q0 = [0, 0, 0, 0, 0, 0, 0]
qf = [0.1, 0.2, 0, 0, 0, 0, 0]
tf = 2.0
[task.weights]
time = 0.0
effort = 1.0
base = 0.0
"""


@pytest.fixture
def arm_urdf(tmp_path: Path) -> Path:
    """The iiwa 14 of the library as a fixed-base arm URDF: root link ``link0``, seven joints."""
    mass, com, principal = _IIWA14_LINK0
    bodies, joints, flange = _iiwa_arm("", "link0", robots.library.Placement())
    arm = FreeFloatingRobot.from_parts(
        [Body("link0", mass, np.array(com), np.diag(principal)), *bodies],
        joints,
        [flange],
        name="iiwa14",
        end_effectors=["flange"],
    )
    path = tmp_path / "iiwa14.urdf"
    path.write_text(robots.to_urdf(arm))
    return path


def _config(tmp_path: Path, robot: str) -> Path:
    path = tmp_path / "mounted.toml"
    path.write_text(robot + TASK)
    return path


def _same_dynamics(a: FreeFloatingRobot, b: FreeFloatingRobot, seed: int = 0) -> None:
    assert a.joint_names == b.joint_names
    rng = np.random.default_rng(seed)
    n = a.n_joints
    q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.normal(0, 1, n), rng.normal(0, 5, n)
    np.testing.assert_allclose(a.mass_matrix(q), b.mass_matrix(q), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        a.joint_accelerations(q, qd, tau), b.joint_accelerations(q, qd, tau), rtol=1e-11
    )


def test_one_arm_on_a_bus_is_the_library_satellite(tmp_path, arm_urdf):
    x, y, z = BUS_SIZE
    config = load_config(
        _config(
            tmp_path,
            f'[robot]\nurdf = "{arm_urdf.name}"\nmount_position = [0.4, 0, "{z}/2"]\n'
            f"[robot.bus]\nmass = {BUS_MASS}\nsize = [{x}, {y}, {z}]\n",
        )
    )
    assert config.robot["bus"] == {
        "mass": BUS_MASS,
        "size": [x, y, z],
        "com": [0.0, 0.0, 0.0],
        "name": "bus",
    }
    robot = build_robot(config)
    assert robot.base_size == BUS_SIZE and robot.end_effectors == ("flange",)
    assert robot.name == "iiwa14_on_bus" and "link0" in robot.frame_names
    _same_dynamics(robot, robots.satellite_iiwa14())
    build_task(config, robot).phase()  # plans like any robot
    api = robots.mount(
        robots.Bus(BUS_MASS, BUS_SIZE), robots.Arm(arm_urdf, position=(0.4, 0, z / 2))
    )
    _same_dynamics(robot, api)


def test_two_arms_on_a_bus_are_the_dual_arm_satellite(tmp_path, arm_urdf):
    x, y, z = BUS_SIZE
    arms = "".join(
        f'[[robot.arms]]\nurdf = "{arm_urdf}"\nmount_position = [0.4, {side}0.35, {z / 2}]\n'
        f'prefix = "{name}_"\n'
        for name, side in (("left", ""), ("right", "-"))
    )
    config = load_config(
        _config(tmp_path, f"[robot.bus]\nmass = {BUS_MASS}\nsize = [{x}, {y}, {z}]\n" + arms)
    )
    assert [arm["prefix"] for arm in config.robot["arms"]] == ["left_", "right_"]
    robot = build_robot(config)
    assert robot.end_effectors == ("left_flange", "right_flange")
    _same_dynamics(robot, robots.dual_arm_satellite(), seed=1)


def test_bus_inertia_com_and_mount_rotation_reach_the_robot(tmp_path, arm_urdf):
    text = (
        f'[robot]\nurdf = "{arm_urdf}"\nmount_position = [0, 0, 0.75]\n'
        'mount_rpy = ["pi/2", 0, "pi"]\n'
        "[robot.bus]\nmass = 300\nsize = [1, 1, 1.5]\ncom = [0.01, 0, -0.02]\n"
        'name = "servicer"\ninertia = [[60, 1, 0], [1, 70, 0], [0, 0, 50]]\n'
    )
    config = load_config(_config(tmp_path, text))
    robot = build_robot(config)
    bus = robots.Bus(
        300.0,
        (1, 1, 1.5),
        inertia=[[60, 1, 0], [1, 70, 0], [0, 0, 50]],
        com=(0.01, 0, -0.02),
        name="servicer",
    )
    api = robots.mount(bus, robots.Arm(arm_urdf, position=(0, 0, 0.75), rpy=(np.pi / 2, 0, np.pi)))
    assert robot.body_names[0] == "servicer"
    _same_dynamics(robot, api, seed=2)
    principal = _config(tmp_path, text.replace("[[60, 1, 0], [1, 70, 0], [0, 0, 50]]", "[6, 7, 5]"))
    np.testing.assert_allclose(
        build_robot(load_config(principal)).tree.bodies[0].mass, 300.0 + _IIWA14_LINK0[0]
    )


def _corpus() -> Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return folder if folder.is_dir() else None


CORPUS = _corpus()


@pytest.mark.skipif(
    CORPUS is None, reason="example-robot-data is not installed (`make install` installs it)"
)
def test_a_config_mounting_a_published_arm_agrees_with_pinocchio(tmp_path):
    import pinocchio as pin

    assert CORPUS is not None
    urdf = CORPUS / "panda_description/urdf/panda.urdf"
    text = (
        f'[robot]\nurdf = "{urdf}"\nmimic = "independent"\n'
        'mount_position = [0.3, 0, 0.75]\nmount_rpy = [0, 0, "pi/4"]\n'
        "[robot.bus]\nmass = 500\nsize = [1.2, 1.2, 1.5]\n"
    )
    robot = build_robot(parse_config(text + TASK, tmp_path / "panda.toml"))
    assert robot.n_joints == 9  # seven joints and two independent fingers
    bus = robots.Bus(500.0, (1.2, 1.2, 1.5))
    model = pin.Model()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    model.appendBodyToJoint(
        root, pin.Inertia(bus.mass, np.zeros(3), np.array(bus.inertia)), pin.SE3.Identity()
    )
    frame = model.addFrame(pin.Frame("bus", root, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    mount = robots.Arm(urdf, position=(0.3, 0, 0.75), rpy=(0, 0, np.pi / 4)).placement
    model = pin.appendModel(
        model,
        pin.buildModelFromUrdf(str(urdf)),
        frame,
        pin.SE3(mount.rotation, mount.translation),
    )
    q = np.random.default_rng(3).uniform(-1, 1, 9)
    config = pin.neutral(model)
    index = list(range(6))
    for name, value in zip(robot.joint_names, q, strict=True):
        joint = model.joints[model.getJointId(name)]
        config[joint.idx_q] = value
        index.append(joint.idx_v)
    mass = pin.crba(model, model.createData(), config)
    mass = (np.triu(mass) + np.triu(mass, 1).T)[np.ix_(index, index)]
    np.testing.assert_allclose(robot.mass_matrix(q), mass, rtol=1e-12, atol=1e-12)


BUS = "[robot.bus]\nmass = 500\nsize = [1.2, 1.2, 1.5]\n"
URDF = '[robot]\nurdf = "arm.urdf"\n'
ARM = '[[robot.arms]]\nurdf = "arm.urdf"\n'

# (id, [robot] text, key named after "file:", fragments of the message)
MISTAKES = [
    ("bus-key", URDF + BUS + "mas = 3\n", "robot.bus.mas", ["unknown key 'mas'", "mass"]),
    (
        "arm-key",
        BUS + ARM + "mount_pos = [0, 0, 1]\n",
        "robot.arms[0].mount_pos",
        ["mount_position"],
    ),
    (
        "robot-key",
        URDF + "mount_positon = [0, 0, 1]\n" + BUS,
        "robot.mount_positon",
        ["mount_position"],
    ),
    ("arms-without-bus", ARM, "robot.bus", ["a [robot.bus] table", "<missing>", "mass = 500"]),
    (
        "bus-with-library",
        '[robot]\nlibrary = "seed_two_link"\n' + BUS,
        "robot.bus",
        ["only with urdf"],
    ),
    (
        "mount-without-bus",
        URDF + "mount_position = [0, 0, 1]\n",
        "robot.mount_position",
        ["[robot.bus]"],
    ),
    (
        "mount-with-arms",
        "[robot]\nmount_rpy = [0, 0, 1]\n" + BUS + ARM,
        "robot.mount_rpy",
        ["[[robot.arms]]"],
    ),
    ("urdf-and-arms", URDF + BUS + ARM, "robot", ["exactly one of library, urdf", "<urdf, arms>"]),
    ("bus-mass-missing", URDF + "[robot.bus]\nsize = [1, 1, 1]\n", "robot.bus.mass", ["<missing>"]),
    ("bus-mass-negative", URDF + BUS.replace("500", "-5"), "robot.bus.mass", ["a positive number"]),
    ("bus-mass-inf", URDF + BUS.replace("500", "inf"), "robot.bus.mass", ["finite"]),
    ("bus-size-missing", URDF + "[robot.bus]\nmass = 5\n", "robot.bus.size", ["size = [1.2"]),
    ("bus-size-two", URDF + BUS.replace("[1.2, 1.2, 1.5]", "[1, 1]"), "robot.bus.size", ["three"]),
    (
        "bus-size-zero",
        URDF + BUS.replace("[1.2, 1.2, 1.5]", "[1, 0, 1]"),
        "robot.bus.size[1]",
        ["positive"],
    ),
    ("bus-inertia", URDF + BUS + "inertia = [1, 2]\n", "robot.bus.inertia", ["[ixx, iyy, izz]"]),
    (
        "bus-inertia-row",
        URDF + BUS + "inertia = [[1, 0], [0, 1], [0, 0]]\n",
        "robot.bus.inertia[0]",
        ["three numbers"],
    ),
    ("bus-name", URDF + BUS + "name = 3\n", "robot.bus.name", ["a string"]),
    (
        "arms-not-tables",
        '[robot]\narms = ["arm.urdf"]\n' + BUS,
        "robot.arms",
        ["[[robot.arms]] tables"],
    ),
    (
        "arm-without-urdf",
        BUS + "[[robot.arms]]\nprefix = 'a_'\n",
        "robot.arms[0].urdf",
        ["<missing>"],
    ),
    ("arm-prefix", BUS + ARM + "prefix = 1\n", "robot.arms[0].prefix", ["a string"]),
    (
        "mimic-value",
        URDF + 'mimic = "yes"\n',
        "robot.mimic",
        ["unknown value 'yes'", "couple"],
    ),
    (
        "mimic-with-library",
        '[robot]\nlibrary = "seed_two_link"\nmimic = "refuse"\n',
        "robot.mimic",
        ["only with urdf"],
    ),
    ("mount-rpy-text", URDF + 'mount_rpy = "up"\n' + BUS, "robot.mount_rpy", ["three numbers"]),
]


@pytest.mark.parametrize(
    ("case", "robot", "key", "fragments"), MISTAKES, ids=[m[0] for m in MISTAKES]
)
def test_mistakes_name_the_key(tmp_path, case, robot, key, fragments):
    path = tmp_path / "c.toml"
    with pytest.raises(ConfigError) as info:
        parse_config(robot + TASK, path)
    message = str(info.value)
    assert message.startswith(f"{path}:{key}: "), message
    for fragment in fragments:
        assert fragment in message, message


def test_build_errors_name_the_robot_section(tmp_path, arm_urdf):
    twice = BUS + "".join(f'[[robot.arms]]\nurdf = "{arm_urdf}"\n' for _ in range(2))
    with pytest.raises(ConfigError, match=r"c.toml:robot: .*arms\[1\].*link0.*prefix"):
        build_robot(parse_config(twice + TASK, tmp_path / "c.toml"))
    missing = URDF.replace("arm.urdf", "nowhere.urdf") + BUS
    with pytest.raises(ConfigError, match=r"c.toml:robot: URDF path: expected a readable file"):
        build_robot(parse_config(missing + TASK, tmp_path / "c.toml"))


@pytest.mark.skipif(CORPUS is None, reason="example-robot-data is not installed")
def test_a_config_couples_mimic_joints_by_default(tmp_path):
    assert CORPUS is not None
    urdf = CORPUS / "panda_description/urdf/panda.urdf"
    text = f'[robot]\nurdf = "{urdf}"\n[robot.bus]\nmass = 500\nsize = [1.2, 1.2, 1.5]\n'
    robot = build_robot(parse_config(text + TASK, tmp_path / "panda.toml"))
    assert robot.n_joints == 8  # seven joints and one finger; the second finger follows it
    assert len(robot.mimic_names) == 1
