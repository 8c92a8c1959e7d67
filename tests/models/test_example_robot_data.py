"""The example-robot-data corpus: every URDF Pinocchio loads loads here, with Pinocchio's physics.

The corpus is the ``example-robot-data`` package (pinned in ``constraints.txt``, installed by
``make install``); without it these tests skip. Pinocchio is the oracle through its own URDF
parser (``buildModelFromUrdf``), so the parsing, the merging of fixed links and the dynamics are
all checked. The two files of the corpus that are refused are refused for a physical reason that
Pinocchio's own model confirms (a merged inertia that is not positive semi-definite, a massless
leaf that makes its ABA return NaN). Files with mimic joints load coupled by default (their
physics against Pinocchio: ``test_mimic.py``), but one whose mimics name joints it lacks, refused
as Pinocchio's ``mimic=True`` refuses it; with ``mimic="independent"`` every mimic joint is a
joint of its own, as in Pinocchio's default model, which the dynamics here are compared with. Of
the 68 files Pinocchio loads, 65 load by default (58 before mimic joints were coupled: the nine
with mimic joints were refused). The dynamics of every file are in the slow tier; a few arms on
a satellite bus, against Pinocchio's ``appendModel``, are in the fast one.
"""

from __future__ import annotations

import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import freefloat.robots as robots
from freefloat import ModelError
from freefloat.models import algorithms

INSTALL = (
    "example-robot-data is not installed: `make install` installs it (pinned in "
    "constraints.txt), or `pip install -c constraints.txt example-robot-data`"
)


def _corpus() -> Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return folder if folder.is_dir() else None


CORPUS = _corpus()
FILES = sorted(CORPUS.rglob("*.urdf")) + sorted(CORPUS.rglob("*.xacro")) if CORPUS else []

# Refused for physics, in example-robot-data 6.0.0 (the reason each is confirmed below):
REFUSED = {
    "romeo_description/urdf/romeo.urdf": "moves some mass",  # massless finger links at leaves
    "romeo_description/urdf/romeo_laas_small.urdf": "positive semi-definite",
}
# Refused only when its mimic joints are coupled (the default): they follow joints the file does
# not have ('index_q1' for 'Left_index_q1'); Pinocchio's mimic=True refuses it too.
REFUSED_COUPLED = {
    "alex_description/urdf/alex_psyonic_hands.urdf": "which is no joint of the tree",
}
LOADED_BY_DEFAULT = 65
"""Files that load with the default ``mimic="couple"`` (58 when mimic joints were refused)."""


def _params(files: list[Path]) -> list:
    if CORPUS is None:
        return [pytest.param(None, marks=pytest.mark.skip(reason=INSTALL), id="not-installed")]
    return [pytest.param(f, id=f.relative_to(CORPUS).as_posix()) for f in files]


def _pinocchio(path: Path, **options) -> pin.Model | None:
    try:
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), **options)
    except (RuntimeError, ValueError):
        return None
    model.gravity = pin.Motion.Zero()
    return model


def _mimic_joints(path: Path) -> list[str]:
    """Moving joints with a <mimic> element (read with ElementTree, not with our importer)."""
    root = ET.parse(path).getroot()
    return [
        str(j.get("name"))
        for j in root.iter("joint")
        if j.find("mimic") is not None and j.get("type") != "fixed"
    ]


@pytest.mark.parametrize("path", _params(FILES))
def test_what_pinocchio_loads_loads_here(path):
    name = path.relative_to(CORPUS).as_posix()
    model = _pinocchio(path)
    if model is None:  # two xacro sources and an empty file: refused by both, ours says why
        with pytest.raises(ModelError, match=r"xacro file|at least one <link>"):
            robots.from_urdf(path)
        return
    mimic = _mimic_joints(path)
    if mimic:  # never silently independent: coupled, independent when asked, refused when asked
        with pytest.raises(ModelError, match=rf"joint '{mimic[0]}' <mimic joint=.*refuse"):
            robots.from_urdf(path, mimic="refuse")
        if name not in REFUSED:
            _check_coupled(path, name, model, mimic)
    try:
        robot = robots.from_urdf(path, mimic="independent")
    except ModelError as error:
        assert name in REFUSED, f"refused a file Pinocchio loads: {error}"
        assert REFUSED[name] in str(error)
        _confirm_with_pinocchio(model, REFUSED[name])
        return
    assert name not in REFUSED
    assert robot.n_joints == model.nv - 6
    assert set(robot.joint_names) == set(model.names[2:])
    assert robot.total_mass == pytest.approx(sum(i.mass for i in model.inertias), rel=1e-12)


def _check_coupled(path: Path, name: str, model: pin.Model, mimic: list[str]) -> None:
    """The default: the mimic joints follow their masters and are no coordinates."""
    try:
        robot = robots.from_urdf(path)
    except ModelError as error:
        assert name in REFUSED_COUPLED, f"refused a file with mimic joints: {error}"
        assert REFUSED_COUPLED[name] in str(error)
        with pytest.raises((RuntimeError, ValueError)):
            pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), mimic=True)
        return
    assert name not in REFUSED_COUPLED
    assert robot.n_joints == model.nv - 6 - len(mimic)
    assert set(robot.mimic_names) == set(mimic)
    assert set(robot.joint_names) == set(model.names[2:]) - set(mimic)


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
def test_how_many_files_load_by_default():
    loaded = 0
    for path in FILES:
        try:
            robots.from_urdf(path)
        except ModelError:
            continue
        loaded += 1
    assert loaded == LOADED_BY_DEFAULT


def _confirm_with_pinocchio(model: pin.Model, reason: str) -> None:
    """What we refuse is broken in Pinocchio's own model of the file too."""
    if reason == "positive semi-definite":
        lowest = min(np.linalg.eigvalsh(i.inertia).min() for i in model.inertias)
        assert lowest < -1e-3
    else:
        data = model.createData()
        rng = np.random.default_rng(0)
        config = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        accel = pin.aba(model, data, config, rng.normal(size=model.nv), rng.normal(size=model.nv))
        assert not np.all(np.isfinite(accel))


def _pinocchio_state(model: pin.Model, robot, q, base_position, quat):
    """Pinocchio's configuration for ours, and where each of our joints sits in its velocity."""
    config = pin.neutral(model)
    config[:3], config[3:7] = base_position, quat
    index = list(range(6))
    for name, value in zip(robot.joint_names, q, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:  # continuous joint: (cos, sin)
            config[joint.idx_q : joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            config[joint.idx_q] = value
        index.append(joint.idx_v)
    return config, np.array(index)


def _compare(model: pin.Model, robot, seed: int, *, numeric_api: bool) -> float:
    """Largest relative discrepancy of M, the zero-momentum base twist and qdd vs Pinocchio."""
    rng = np.random.default_rng(seed)
    n = robot.n_joints
    q, qd, tau = rng.uniform(-np.pi, np.pi, n), rng.normal(0, 1, n), rng.normal(0, 5, n)
    quat = rng.normal(size=4)
    config, index = _pinocchio_state(
        model, robot, q, rng.normal(size=3), quat / np.linalg.norm(quat)
    )
    data = model.createData()
    mass = pin.crba(model, data, config)
    mass = (np.triu(mass) + np.triu(mass, 1).T)[np.ix_(index, index)]
    velocity = np.zeros(model.nv)
    velocity[index[6:]] = qd
    centroidal = pin.ccrba(model, data, config, velocity)[:, index]
    twist = -np.linalg.solve(centroidal[:, :6], centroidal[:, 6:] @ qd)
    velocity[:6] = twist
    torque = np.zeros(model.nv)
    torque[index[6:]] = tau
    qdd = pin.aba(model, data, config, velocity, torque)[index[6:]]
    if numeric_api:  # the cached CasADi Functions users call
        ours = (
            robot.mass_matrix(q),
            robot.base_twist(q, qd),
            robot.joint_accelerations(q, qd, tau),
        )
    else:  # the same algorithms evaluated on numbers, without building Functions (faster)
        ours = (
            algorithms.mass_matrix(robot, q),
            algorithms.base_twist(robot, q, qd),
            algorithms.joint_accelerations(robot, q, qd, tau),
        )
    errors = [
        np.abs(np.asarray(a).reshape(np.shape(b)) - b).max() / np.abs(b).max()
        for a, b in zip(ours, (mass, twist, qdd), strict=True)
    ]
    assert errors[0] <= 1e-12 and errors[1] <= 1e-12, errors
    # qdd: forward error, in which ill-conditioned models show (tiago_no_hand: 3e-11)
    assert errors[2] <= 1e-10, errors
    return max(errors)


@pytest.mark.slow
@pytest.mark.parametrize("path", _params([f for f in FILES if f.suffix == ".urdf"]))
def test_dynamics_of_every_file_agree_with_pinocchio(path):
    model = _pinocchio(path)
    name = path.relative_to(CORPUS).as_posix()
    if model is None or name in REFUSED or model.nv == 6:
        pytest.skip("refused by Pinocchio or by us (see test_what_pinocchio_loads_loads_here)")
    robot = robots.from_urdf(path, mimic="independent")
    _compare(model, robot, seed=len(name), numeric_api=False)


# -- arms on a satellite bus: robots.mount against Pinocchio's appendModel ----------------------
BUS = robots.Bus(450.0, (1.2, 1.0, 1.5), inertia=(95.0, 120.0, 80.0), com=(0.02, -0.01, 0.03))
ARMS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", (0.4, 0.1, 0.75), (0.1, -0.2, 0.3)),
    "panda": ("panda_description/urdf/panda.urdf", (0.0, 0.3, 0.75), (0.0, 0.0, 1.5)),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", (-0.4, 0.0, 0.75), (0.0, 0.0, 3.1)),
    "kinova": ("kinova_description/robots/kinova.urdf", (0.6, 0.0, 0.0), (0.0, 1.5708, 0.0)),
}


def _bus_model(bus: robots.Bus, arms: list[robots.Arm]) -> pin.Model:
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")
    inertia = pin.Inertia(bus.mass, np.array(bus.com), np.array(bus.inertia))
    model.appendBodyToJoint(root, inertia, pin.SE3.Identity())
    frame = model.addFrame(pin.Frame(bus.name, root, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    for arm in arms:
        fixed_base = pin.buildModelFromUrdf(str(arm.urdf), mimic=False)
        mount = pin.SE3(arm.placement.rotation, arm.placement.translation)
        model = pin.appendModel(model, fixed_base, frame, mount)
    model.gravity = pin.Motion.Zero()
    return model


def _arm(key: str) -> robots.Arm:
    file, position, rpy = ARMS[key]
    assert CORPUS is not None
    return robots.Arm(CORPUS / file, position=position, rpy=rpy, mimic="independent")


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
@pytest.mark.parametrize("arms", [["ur5"], ["xarm7"], ["kinova"], ["ur5", "panda"]])
def test_arms_on_a_bus_agree_with_pinocchio(arms):
    mounted = [_arm(key) for key in arms]
    robot = robots.mount(BUS, mounted)
    assert robot.base_size == BUS.size and robot.body_names[0] == "bus"
    model = _bus_model(BUS, mounted)
    assert robot.n_joints == model.nv - 6
    _compare(model, robot, seed=7, numeric_api=True)


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
def test_two_copies_of_one_arm_need_prefixes():
    arm = _arm("ur5")
    with pytest.raises(ModelError, match=r"arms\[1\] .*link 'world'.*also in arms\[0\].*prefix="):
        robots.mount(BUS, [arm, arm])
    left = robots.Arm(arm.urdf, position=(0.4, 0.3, 0.75), prefix="left_")
    right = robots.Arm(arm.urdf, position=(0.4, -0.3, 0.75), prefix="right_")
    robot = robots.mount(BUS, [left, right])
    assert robot.n_joints == 12 and "right_wrist_3_link" in robot.body_names
    assert "left_base_link" in robot.frame_names  # each arm's root link, now on the bus
