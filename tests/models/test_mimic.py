"""Mimic joints coupled: ``q_full = G q + b``, the physics of the tree projected by ``G``.

The oracle is Pinocchio's model of the whole tree (every mimic joint a joint of its own,
``buildModelFromUrdf(..., mimic=False)``, on the satellite bus of
``test_example_robot_data.py``), projected in numpy: mass matrix ``S^T M S`` with ``S =
blockdiag(I_6, G)``, bias ``S^T c(q_full, [V; G qd])``, base twist from the centroidal momentum
at ``qd_full = G qd``, frame poses at ``q_full`` and Jacobians ``J S``. Where Pinocchio's own
coupled model loads (``mimic=True``: panda, baxter, pr2, tiago_pro; its ABA refuses mimic
joints, its CRBA does not) its mass matrix is compared too. A hand-built gripper checks the
closed form; the error cases name the joints.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from tests.models.test_example_robot_data import BUS, CORPUS, INSTALL, _bus_model

import freefloat as ff
import freefloat.robots as robots
from freefloat import ModelError
from freefloat.models import FreeFloatingRobot, algorithms
from freefloat.models.tree import Body, Joint, KinematicTree, Mimic
from freefloat.planning import PointToPoint, Weights

# Corpus files whose moving joints carry <mimic> and that Pinocchio loads (example-robot-data
# 6.0.0): file, mounting position and rpy on the bus, frames checked (a mimic joint's child
# first), whether Pinocchio's mimic=True model loads it (alex's mimics name joints the file does
# not have, see test_a_mimic_of_a_joint_the_file_lacks_is_refused; romeo is refused for physics).
MIMIC_FILES = {
    "panda": ("panda_description/urdf/panda.urdf", ("panda_rightfinger", "panda_hand"), True),
    "panda_collision": (
        "panda_description/urdf/panda_collision.urdf",
        ("panda_rightfinger", "panda_leftfinger"),
        True,
    ),
    "baxter": (
        "baxter_description/urdf/baxter.urdf",
        ("l_gripper_r_finger", "r_gripper_r_finger", "l_gripper_l_finger"),
        True,
    ),
    "pr2": (
        "pr2_description/urdf/pr2.urdf",
        ("r_gripper_r_finger_tip_link", "l_gripper_r_parallel_link", "r_gripper_palm_link"),
        True,
    ),
    "tiago_pro": (
        "tiago_pro_description/robots/tiago_pro.urdf",
        ("gripper_left_fingertip_right_link", "gripper_right_inner_finger_left_link"),
        True,
    ),
    "talos_full_v2": (
        "talos_data/robots/talos_full_v2.urdf",
        ("gripper_left_fingertip_3_link", "gripper_right_inner_double_link"),
        False,
    ),
    "talos_full_v2_box": (
        "talos_data/robots/talos_full_v2_box.urdf",
        ("gripper_left_fingertip_1_link",),
        False,
    ),
}
SLOW = {"pr2", "tiago_pro", "talos_full_v2", "talos_full_v2_box"}
TOL = 1e-10


def _selection(robot, k: int = 6) -> np.ndarray:
    coupling = robot.coupling
    s = np.zeros((k + coupling.n_full, k + coupling.n_independent))
    s[:k, :k] = np.eye(k)
    s[k:, k:] = coupling.matrix
    return s


def _config(model: pin.Model, robot, q_full, base_position, quat):
    """Pinocchio's configuration for the whole tree, and where each tree joint sits in v."""
    config = pin.neutral(model)
    config[:3], config[3:7] = base_position, quat
    index = list(range(6))
    for joint, value in zip(robot.tree.joints, q_full, strict=True):
        pj = model.joints[model.getJointId(joint.name)]
        if pj.nq == 2:  # continuous joint: (cos, sin)
            config[pj.idx_q : pj.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            config[pj.idx_q] = value
        index.append(pj.idx_v)
    return config, np.array(index)


def _rel(ours, oracle) -> float:
    ours, oracle = np.asarray(ours, dtype=float), np.asarray(oracle, dtype=float)
    return float(np.abs(ours.reshape(oracle.shape) - oracle).max() / max(np.abs(oracle).max(), 1))


def _oracle_errors(robot, model: pin.Model, frames, seed: int, numeric_api: bool) -> dict:
    """Our coupled quantities against the projected Pinocchio model, relative errors."""
    rng = np.random.default_rng(seed)
    n, data = robot.n_joints, model.createData()
    q, qd, tau = rng.uniform(-1.0, 1.0, n), rng.normal(0, 1, n), rng.normal(0, 5, n)
    h = rng.normal(0, 2, 6)  # a momentum [p; L_com], base axes (identity attitude below)
    g, s = robot.coupling.matrix, _selection(robot)
    api = robot if numeric_api else None

    def ours(name, *args, **kwargs):
        if api is not None:
            return getattr(api, name)(*args, **kwargs)
        if "momentum" in kwargs and kwargs["momentum"] is None:
            del kwargs["momentum"]
        frame = kwargs.pop("frame", None)
        args = (args[0], frame, *args[1:]) if frame is not None else args
        return np.asarray(getattr(algorithms, name)(robot, *args, **kwargs))

    # Velocity-level quantities at the identity attitude: base axes are world axes.
    config, index = _config(model, robot, robot.coupling.expand(q), np.zeros(3), [0, 0, 0, 1])
    mass = pin.crba(model, data, config)
    mass = (np.triu(mass) + np.triu(mass, 1).T)[np.ix_(index, index)]
    reduced = s.T @ mass @ s
    inertia = reduced[6:, 6:] - reduced[6:, :6] @ np.linalg.solve(reduced[:6, :6], reduced[:6, 6:])
    velocity = np.zeros(model.nv)
    velocity[index[6:]] = g @ qd
    centroidal = pin.ccrba(model, data, config, velocity)[:, index]
    errors: dict[str, float] = {}
    for label, momentum in (("", None), ("_h", h)):
        target = np.zeros(6) if momentum is None else momentum
        twist = np.linalg.solve(centroidal[:, :6], target - centroidal[:, 6:] @ g @ qd)
        velocity[index[:6]] = twist
        bias = pin.rnea(model, data, config, velocity, np.zeros(model.nv))[index]
        accel = np.linalg.solve(reduced, np.concatenate([np.zeros(6), tau]) - s.T @ bias)
        errors["base_twist" + label] = _rel(ours("base_twist", q, qd, momentum=momentum), twist)
        errors["qdd" + label] = _rel(
            ours("joint_accelerations", q, qd, tau, momentum=momentum), accel[6:]
        )
        if momentum is None:
            errors["bias_forces"] = _rel(ours("bias_forces", q, qd, twist), s.T @ bias)
            errors["reduced_coriolis"] = _rel(
                ours("reduced_coriolis", q, qd),
                bias[6:] @ s[6:, 6:]
                - reduced[6:, :6] @ np.linalg.solve(reduced[:6, :6], s[:6, :6].T @ bias[:6]),
            )
            # the RNEA of the coupled motion: zero base wrench, the joint forces tau
            a = np.zeros(model.nv)
            a[index] = s @ accel
            rnea = pin.rnea(model, data, config, velocity, a)[index]
            errors["inverse_dynamics"] = _rel(
                ours("inverse_dynamics", q, qd, accel[6:], twist, accel[:6]), s.T @ rnea
            )
    errors["mass_matrix"] = _rel(ours("mass_matrix", q), reduced)
    errors["generalized_inertia"] = _rel(ours("generalized_inertia", q), inertia)
    base_map = -np.linalg.solve(reduced[:6, :6], reduced[:6, 6:])
    errors["base_twist_matrix"] = _rel(ours("base_twist_matrix", q), base_map)
    pin.computeJointJacobians(model, data, config)
    pin.updateFramePlacements(model, data)
    for frame in frames:
        assert model.existFrame(frame), frame
        fid = model.getFrameId(frame)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, index] @ s
        errors[f"frame_jacobian {frame}"] = _rel(ours("frame_jacobian", q, frame=frame), jac)
        errors[f"generalized_jacobian {frame}"] = _rel(
            ours("generalized_jacobian", q, frame=frame), jac[:, :6] @ base_map + jac[:, 6:]
        )
    # Poses at a random base pose.
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    position = rng.normal(size=3)
    config, _ = _config(model, robot, robot.coupling.expand(q), position, quat)
    pin.framesForwardKinematics(model, data, config)
    for frame in frames:
        placement = data.oMf[model.getFrameId(frame)]
        errors[f"frame_position {frame}"] = _rel(
            ours("frame_position", q, frame=frame, base_position=position, base_attitude=quat),
            placement.translation,
        )
        errors[f"frame_orientation {frame}"] = _rel(
            ours("frame_orientation", q, frame=frame, base_attitude=quat), placement.rotation
        )
    return errors


def _mounted(key: str):
    file, _, _ = MIMIC_FILES[key]
    assert CORPUS is not None
    arm = robots.Arm(CORPUS / file, position=(0.3, -0.1, 0.75), rpy=(0.2, -0.1, 0.4))
    return arm, robots.mount(BUS, arm)


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
@pytest.mark.parametrize(
    "key", [pytest.param(k, marks=pytest.mark.slow) if k in SLOW else k for k in MIMIC_FILES]
)
def test_coupled_corpus_files_on_a_bus_agree_with_projected_pinocchio(key):
    arm, robot = _mounted(key)
    model = _bus_model(BUS, [arm])
    assert robot.mimic_names and robot.tree.n_joints == model.nv - 6
    assert robot.n_joints == robot.tree.n_joints - len(robot.mimic_names)
    assert set(robot.mimic_names).isdisjoint(robot.joint_names)
    errors = _oracle_errors(robot, model, MIMIC_FILES[key][1], seed=len(key), numeric_api=False)
    worst = max(errors, key=errors.__getitem__)
    assert errors[worst] <= TOL, (worst, errors[worst])


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
def test_the_numeric_api_and_functions_of_a_coupled_robot_agree_with_pinocchio():
    arm, robot = _mounted("panda")
    errors = _oracle_errors(robot, _bus_model(BUS, [arm]), ("panda_rightfinger",), 3, True)
    worst = max(errors, key=errors.__getitem__)
    assert errors[worst] <= TOL, (worst, errors[worst])
    # The CasADi Functions take the coordinates: n inputs, not the tree's n + 1.
    assert robot.functions.mass_matrix.size1_in(0) == robot.n_joints == 8
    rng = np.random.default_rng(0)
    q, qd, tau = rng.normal(size=(3, 8))
    # The ABA-free route and its Schur cross-check agree (one path for coupled robots).
    np.testing.assert_allclose(
        robot.functions.joint_accelerations_schur(q, qd, tau).full().ravel(),
        robot.joint_accelerations(q, qd, tau),
        rtol=1e-10,
        atol=1e-12,
    )


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
@pytest.mark.parametrize(
    "key",
    [
        pytest.param(k, marks=pytest.mark.slow) if k in SLOW else k
        for k, v in MIMIC_FILES.items()
        if v[2]
    ],
)
def test_mass_matrix_agrees_with_pinocchio_own_mimic_model(key):
    path = CORPUS / MIMIC_FILES[key][0]
    robot = robots.from_urdf(path)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), mimic=True)
    assert model.nv - 6 == robot.n_joints
    q = np.random.default_rng(5).uniform(-1.0, 1.0, robot.n_joints)
    config = pin.neutral(model)
    index = list(range(6))
    for name, value in zip(robot.joint_names, q, strict=True):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            config[joint.idx_q : joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            config[joint.idx_q] = value
        index.append(joint.idx_v)
    mass = pin.crba(model, model.createData(), config)
    mass = (np.triu(mass) + np.triu(mass, 1).T)[np.ix_(index, index)]
    assert _rel(algorithms.mass_matrix(robot, q), mass) <= TOL


@pytest.mark.skipif(CORPUS is None, reason=INSTALL)
def test_a_mimic_of_a_joint_the_file_lacks_is_refused():
    path = CORPUS / "alex_description/urdf/alex_psyonic_hands.urdf"
    with pytest.raises(
        ModelError,
        match=r"joint 'Left_index_q2' mimic: expected the name of another moving joint.*"
        r"joint 'index_q1', which is no joint.*correct the name.*mimic=\"independent\"",
    ):
        robots.from_urdf(path)
    assert "Left_index_q2" in robots.from_urdf(path, mimic="independent").joint_names


# -- a hand-built gripper: the closed form ---------------------------------------------------
M0, M1, M2 = 10.0, 0.5, 0.3


def _gripper_urdf(mimic: str = '<mimic joint="j1" multiplier="-1" offset="0.1"/>') -> str:
    def link(name, mass, inertia):
        return (
            f'<link name="{name}"><inertial><mass value="{mass}"/>'
            f'<inertia ixx="{inertia}" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"/>'
            "</inertial></link>"
        )

    return f"""<robot name="gripper">
  {link("palm", M0, 1.0)}{link("finger1", M1, 1e-3)}{link("finger2", M2, 2e-3)}
  <link name="tip2"/>
  <joint name="j1" type="prismatic"><parent link="palm"/><child link="finger1"/>
    <origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.05" upper="0.04" velocity="0.5" effort="20"/></joint>
  <joint name="j2" type="prismatic"><parent link="palm"/><child link="finger2"/>
    <origin xyz="-0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.02" upper="0.08" velocity="0.3" effort="5"/>{mimic}</joint>
  <joint name="tip2_fixed" type="fixed"><parent link="finger2"/><child link="tip2"/>
    <origin xyz="0 0.01 0"/></joint>
</robot>"""


def test_gripper_with_a_mimic_matches_the_closed_form():
    robot = robots.from_urdf_string(_gripper_urdf())
    assert robot.n_joints == 1 and robot.joint_names == ("j1",) and robot.mimic_names == ("j2",)
    np.testing.assert_array_equal(robot.coupling.matrix, [[1.0], [-1.0]])
    np.testing.assert_array_equal(robot.coupling.offsets, [0.0, 0.1])
    total = M0 + M1 + M2
    q, qd, tau = np.array([0.03]), np.array([0.4]), np.array([2.0])
    # Frames: q_full = [q, -q + 0.1]
    np.testing.assert_allclose(robot.frame_position(q, "finger1"), [0.2 + q[0], 0, 0], atol=1e-15)
    np.testing.assert_allclose(
        robot.frame_position(q, "tip2"), [-0.2 - q[0] + 0.1, 0.01, 0], atol=1e-15
    )
    # Both fingers on the x axis moving along it: no rotation, the base recoils along x.
    inertia = (M1 + M2) - (M1 - M2) ** 2 / total
    np.testing.assert_allclose(robot.generalized_inertia(q), [[inertia]], rtol=1e-14)
    np.testing.assert_allclose(
        robot.base_twist(q, qd), [-(M1 - M2) / total * qd[0], 0, 0, 0, 0, 0], atol=1e-15
    )
    np.testing.assert_allclose(robot.reduced_coriolis(q, qd), [0.0], atol=1e-15)
    np.testing.assert_allclose(robot.joint_accelerations(q, qd, tau), tau / inertia, rtol=1e-14)
    mass = robot.mass_matrix(q)
    np.testing.assert_allclose(mass[:3, 6], [M1 - M2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(mass[3:6, 6], 0.0, atol=1e-15)
    np.testing.assert_allclose(mass[6, 6], M1 + M2, rtol=1e-15)
    # J G: finger2's origin moves at -qd along x.
    np.testing.assert_allclose(robot.frame_jacobian(q, "finger2")[:, 6], [-1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(
        robot.generalized_jacobian(q, "finger2")[:, 0],
        [-1 - (M1 - M2) / total, 0, 0, 0, 0, 0],
        rtol=1e-14,
    )
    # Limits: j2 in [-0.02, 0.08] means q in [0.02, 0.12]; intersected with j1's [-0.05, 0.04].
    limits = robot.joint_limits
    np.testing.assert_allclose(limits.position[0], [0.02], rtol=1e-14)
    np.testing.assert_allclose(limits.position[1], [0.04], rtol=1e-14)
    np.testing.assert_allclose(limits.velocity, [0.3])  # 0.3 / |-1| below j1's 0.5
    np.testing.assert_allclose(limits.effort, [20.0])  # the master's own


def test_gripper_modes_independent_and_refuse():
    independent = robots.from_urdf_string(_gripper_urdf(), mimic="independent")
    assert independent.joint_names == ("j1", "j2") and independent.coupling.is_identity
    with pytest.raises(ModelError, match=r"joint 'j2' <mimic joint='j1'>.*mimic=\"couple\""):
        robots.from_urdf_string(_gripper_urdf(), mimic="refuse")
    with pytest.raises(ModelError, match=r"mimic: expected one of \['couple', 'independent'"):
        robots.from_urdf_string(_gripper_urdf(), mimic="yes")


def test_a_coupled_robot_survives_the_urdf_round_trip():
    robot = robots.from_urdf_string(_gripper_urdf())
    again = robots.from_urdf_string(robots.to_urdf(robot))
    assert again.joint_names == ("j1",) and again.mimic_names == ("j2",)
    np.testing.assert_allclose(again.mass_matrix([0.03]), robot.mass_matrix([0.03]), rtol=1e-14)


def _chain(mimics: dict[str, Mimic | None]) -> KinematicTree:
    bodies = [Body("base", 5.0)] + [Body(f"b{i}", 1.0) for i in (1, 2, 3)]
    joints = [
        Joint(f"j{i}", "prismatic", "base", f"b{i}", (np.eye(3), [0.1 * i, 0, 0]), (1, 0, 0))
        for i in (1, 2, 3)
    ]
    joints = [
        Joint(j.name, j.kind, j.parent, j.child, j.placement, j.axis, mimic=mimics.get(j.name))
        for j in joints
    ]
    return KinematicTree(tuple(bodies), tuple(joints))


def test_a_chain_of_mimics_resolves_to_its_independent_joint():
    tree = _chain({"j3": Mimic("j2", 2.0, 0.01), "j2": Mimic("j1", -1.0, 0.1)})
    coupling = tree.coupling
    assert coupling.independent == (0,)
    np.testing.assert_allclose(coupling.matrix, [[1.0], [-1.0], [-2.0]])
    np.testing.assert_allclose(coupling.offsets, [0.0, 0.1, 0.21])  # 2 (-q + 0.1) + 0.01
    robot = FreeFloatingRobot(tree)
    np.testing.assert_allclose(robot.frame_position([0.05], "b3"), [0.3 - 0.1 + 0.21, 0, 0])


@pytest.mark.parametrize(
    ("mimics", "message"),
    [
        (
            {"j2": Mimic("j9")},
            r"joint 'j2' mimic: expected the name of another moving joint.*"
            r"got joint 'j9', which is no joint of the tree.*known joints: \['j1', 'j2', 'j3'\]",
        ),
        ({"j1": Mimic("j2"), "j2": Mimic("j1")}, r"a cycle: 'j1' -> 'j2' -> 'j1'.*remove the"),
        ({"j3": Mimic("j3")}, r"joint 'j3' mimic: .*a cycle: 'j3' -> 'j3'"),
    ],
    ids=["unknown-master", "cycle", "self"],
)
def test_mimics_that_cannot_be_resolved_are_refused_naming_the_joints(mimics, message):
    with pytest.raises(ModelError, match=message):
        _chain(mimics)


def test_limits_that_leave_the_master_no_range_are_refused():
    urdf = _gripper_urdf('<mimic joint="j1" multiplier="-1" offset="0.5"/>')  # q in [0.42, 0.52]
    with pytest.raises(ModelError, match=r"joint 'j1' limits with its mimic joint 'j2'.*no"):
        robots.from_urdf_string(urdf)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (lambda: Mimic(""), r"mimic joint: expected the name of the master joint"),
        (lambda: Mimic("j1", multiplier=math.nan), r"mimic multiplier: expected a finite"),
        (
            lambda: Joint("j", "revolute", "a", "b", mimic="j1"),
            r"joint 'j' mimic: expected a Mimic",
        ),
        (
            lambda: robots.from_urdf_string(_gripper_urdf("<mimic/>")),
            r"joint 'j2' <mimic>: expected a joint attribute",
        ),
    ],
    ids=["empty", "nan", "not-a-mimic", "urdf-no-joint"],
)
def test_malformed_mimics_are_refused(value, message):
    with pytest.raises(ModelError, match=message):
        value()


def test_a_point_to_point_task_plans_in_the_coupled_coordinates():
    robot = robots.from_urdf_string(_gripper_urdf())
    task = PointToPoint(robot, q0=[0.025], qf=[0.035], weights=Weights(time=1.0, effort=0.1))
    assert task.n_joints == 1
    assert set(task.bound_sources.values()) == {"urdf"}  # the intersected limits, below
    result = ff.solve(
        task.problem(),
        ff.Mesh.uniform(1, 8),
        scheme=ff.Radau(),
        refiner=ff.PHAdaptive(tolerance=1e-4),
    )
    assert result.status is ff.Status.SOLVED, result.message
    phase = result.solution.phase(0)
    states = phase.states
    assert states[-1, 0] == pytest.approx(0.035, abs=1e-8)
    assert np.all(states[:, 0] >= 0.02 - 1e-9) and np.all(states[:, 0] <= 0.04 + 1e-9)
    assert np.all(np.abs(states[:, 1]) <= 0.3 + 1e-9)  # the mimic's rate limit, through a = -1
