"""Every quantity of a free-floating robot, written once as a free function on CasADi types.

Each function takes the robot first (the *model*: its kinematic tree and whether the base is
planar, as in Pinocchio's ``algorithm(model, data, q, ...)``), then CasADi column vectors of any
one type: ``DM`` evaluates on numbers (eagerly, operation by operation), ``SX``/``MX`` build
symbolic expressions that a transcription can embed in its own graphs. Numpy arrays and lists are
accepted too and become ``DM``.

These are the only definitions of the quantities: :mod:`freefloat.models.functions` turns each into
a cached :class:`casadi.Function` by reading its signature (see :mod:`freefloat.models.signatures`),
and the numeric API of :class:`~freefloat.models.robot.FreeFloatingRobot` evaluates those
Functions. The rigid-body work itself is done by the algorithm modules (:mod:`.kinematics`,
:mod:`.momentum`, :mod:`.crba`, :mod:`.dynamics`, :mod:`.quaternion`), which keep the six-component
layout of twists and wrenches for any base; this module adds the robot's view of them: planar
bases see ``[v_x, v_y, w_z]`` only, and base poses map base-frame results into the world.

Parameter names are the argument names of the numeric API (``q``, ``qd``, ``tau``, ``momentum``,
``base_twist``, ``base_position``, ``base_attitude``, ``com``, ``omega0``, ``quat``; ``frame`` for
per-frame quantities, right after ``q``). Dimensions (``n`` coordinates: the independent joints;
``k`` = 6 for a spatial base, 3 for a planar one):

* twists ``[v; w]`` of the base: ``k`` (planar ``[v_x, v_y, w_z]``), base frame, base origin;
* momenta ``[p; L_com]``: ``k`` (planar ``[p_x, p_y, L_z]``), base axes, angular part about the
  system centre of mass;
* base position: 3 (planar 2), world frame, m; base attitude: quaternion ``[e; n]`` scalar last
  (planar: the angle about ``z``, rad).

Coupled (mimic) joints are applied here, once, for every quantity: ``q`` is expanded to the
whole tree (``q_full = G q + b``, ``qd_full = G qd``, ``qdd_full = G qdd``) where it enters, and
forces, inertias and Jacobians are projected by ``G`` where they leave (``G^T tau_full``,
``G^T M G``, ``J G``; base rows and columns unchanged), see
:class:`~freefloat.models.tree.JointCoupling`. A robot without mimic joints skips both steps, so
its expressions are unchanged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

from freefloat._core.errors import ModelError, describe
from freefloat.models import crba, dynamics, kinematics, quaternion
from freefloat.models import momentum as rigid_momentum
from freefloat.models.momentum import PLANAR_ROWS
from freefloat.models.spatial import AnyExpr, ldl_solve
from freefloat.models.tree import JointCoupling

if TYPE_CHECKING:
    from freefloat.models.robot import FreeFloatingRobot

__all__ = [
    "attitude_derivative",
    "base_angular_velocity",
    "base_linear_velocity",
    "base_momentum",
    "base_position",
    "base_twist",
    "base_twist_matrix",
    "bias_forces",
    "frame_jacobian",
    "frame_orientation",
    "frame_pose",
    "frame_position",
    "generalized_inertia",
    "generalized_jacobian",
    "inverse_dynamics",
    "joint_accelerations",
    "joint_accelerations_schur",
    "mass_matrix",
    "momentum",
    "momentum_world",
    "quaternion_derivative",
    "reduced_coriolis",
    "system_com",
    "system_com_world",
]


# -- coupled (mimic) joints: expand at the entry, project at the exit ---------------------------
def _coupling(robot: FreeFloatingRobot) -> JointCoupling | None:
    """The robot's joint coupling, or ``None`` when it is the identity (no mimic joints)."""
    coupling = robot.tree.coupling
    return None if coupling.is_identity else coupling


def _selection(coupling: JointCoupling, k: int = 0) -> ca.DM:
    """``blockdiag(I_k, G)`` as a sparse ``DM`` (k + n_full, k + n): ``k`` base rows pass."""
    rows = list(range(k)) + [k + j for j in range(coupling.n_full)]
    cols = list(range(k)) + [k + m for m in coupling.master]
    values = [1.0] * k + list(coupling.multiplier)
    shape = (k + coupling.n_full, k + coupling.n_independent)
    return ca.DM(ca.Sparsity.triplet(*shape, rows, cols), values)


def _full_q(robot: FreeFloatingRobot, q: AnyExpr) -> AnyExpr:
    """``q_full = G q + b``: the positions of every joint of the tree."""
    q = kinematics.column(q)
    coupling = _coupling(robot)
    if coupling is None:
        return q
    return ca.mtimes(_selection(coupling), q) + ca.DM(coupling.offsets)


def _rate(robot: FreeFloatingRobot, qd: AnyExpr) -> AnyExpr:
    """``G qd``: rates (or accelerations) of every joint of the tree."""
    qd = kinematics.column(qd)
    coupling = _coupling(robot)
    return qd if coupling is None else ca.mtimes(_selection(coupling), qd)


def _project(robot: FreeFloatingRobot, value: AnyExpr, k: int = 0) -> AnyExpr:
    """``blockdiag(I_k, G)^T value``: forces (or Jacobian rows' transpose) on the coordinates."""
    coupling = _coupling(robot)
    return value if coupling is None else ca.mtimes(_selection(coupling, k).T, value)


def _project_columns(robot: FreeFloatingRobot, value: AnyExpr, k: int = 0) -> AnyExpr:
    """``value blockdiag(I_k, G)``: a Jacobian's columns for the coordinates' rates."""
    coupling = _coupling(robot)
    return value if coupling is None else ca.mtimes(value, _selection(coupling, k))


def _project_inertia(robot: FreeFloatingRobot, matrix: AnyExpr, k: int = 0) -> AnyExpr:
    """``S^T matrix S`` with ``S = blockdiag(I_k, G)``, made exactly symmetric."""
    coupling = _coupling(robot)
    if coupling is None:
        return matrix
    selection = _selection(coupling, k)
    reduced = ca.mtimes(selection.T, ca.mtimes(matrix, selection))
    return ca.triu(reduced) + ca.triu(reduced, False).T


def _coupled_accelerations(
    robot: FreeFloatingRobot,
    kin: kinematics.TreeKinematics,
    qd: AnyExpr,
    tau: AnyExpr,
    momentum: AnyExpr | None,
) -> AnyExpr:
    """``qdd`` of a coupled robot: ``(G^T H* G) qdd = tau - G^T c*`` (O(n^3)).

    The base row of the floating-base equations (no external wrench) eliminates the base
    acceleration for any momentum: ``H* = H_m + H_bm^T B`` and ``c* = c_m + B^T c_b`` with the
    bias forces at the actual base twist (from the momentum) and the tree's rates ``G qd``.
    """
    tree, planar = robot.tree, robot.planar
    qd_full = _rate(robot, qd)
    terms = crba.composite_terms(tree, kin, planar)
    twist = rigid_momentum.base_twist(tree, kin, qd_full, planar, momentum)
    bias = dynamics.reduced_bias(tree, kin, qd_full, twist, planar, terms)
    inertia = _project_inertia(robot, crba.generalized_inertia(terms))
    return ldl_solve(inertia, kinematics.column(tau) - _project(robot, bias))


# -- the robot's view of six-component twists ---------------------------------------------------
def _kin(robot: FreeFloatingRobot, q: AnyExpr) -> kinematics.TreeKinematics:
    return kinematics.forward_kinematics(robot.tree, _full_q(robot, q))


def _reduce(robot: FreeFloatingRobot, six: AnyExpr) -> AnyExpr:
    """Planar components ``[0, 1, 5]`` of twists/momenta (identity for a spatial base)."""
    return six[list(PLANAR_ROWS), :] if robot.planar else six


def _expand(robot: FreeFloatingRobot, k: AnyExpr) -> AnyExpr:
    """Inverse of :func:`_reduce` for one column."""
    k = kinematics.column(k)
    if not robot.planar:
        return k
    return ca.vertcat(k[0], k[1], 0, 0, 0, k[2])


def _momentum6(robot: FreeFloatingRobot, momentum: AnyExpr | None) -> AnyExpr | None:
    return None if momentum is None else _expand(robot, momentum)


def _attitude_matrix(robot: FreeFloatingRobot, base_attitude: AnyExpr) -> AnyExpr:
    if robot.planar:
        return quaternion.planar_rotation(kinematics.column(base_attitude)[0])
    return quaternion.quaternion_to_rotation(base_attitude)


def _in_plane(robot: FreeFloatingRobot, point: AnyExpr) -> AnyExpr:
    """A 3-D point as the robot reports it: ``[x, y]`` for a planar base."""
    return point[0:2] if robot.planar else point


def _com_offset(robot: FreeFloatingRobot, q: AnyExpr, base_attitude: AnyExpr) -> AnyExpr:
    """World vector from the base origin to the system centre of mass, m."""
    rotation = _attitude_matrix(robot, base_attitude)
    com = rigid_momentum.system_com(robot.tree, _kin(robot, q))
    return _in_plane(robot, ca.mtimes(rotation, com))


# -- dynamics -----------------------------------------------------------------------------------
def joint_accelerations(
    robot: FreeFloatingRobot,
    q: AnyExpr,
    qd: AnyExpr,
    tau: AnyExpr,
    momentum: AnyExpr | None = None,
) -> AnyExpr:
    """``qdd`` (n, 1) of the free-floating robot; zero momentum unless ``momentum`` (k, 1)."""
    col = kinematics.column
    if _coupling(robot) is not None:
        return _coupled_accelerations(robot, _kin(robot, q), qd, tau, _momentum6(robot, momentum))
    return dynamics.joint_accelerations(
        robot.tree, _kin(robot, q), col(qd), col(tau), robot.planar, _momentum6(robot, momentum)
    )


def joint_accelerations_schur(
    robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr, tau: AnyExpr
) -> AnyExpr:
    """Zero-momentum ``qdd`` from ``H* qdd = tau - c*`` (cross-check of the ABA route)."""
    col = kinematics.column
    if _coupling(robot) is not None:
        return _coupled_accelerations(robot, _kin(robot, q), qd, tau, None)
    return dynamics.joint_accelerations_schur(
        robot.tree, _kin(robot, q), col(qd), col(tau), robot.planar
    )


def generalized_inertia(robot: FreeFloatingRobot, q: AnyExpr) -> AnyExpr:
    """``H*(q)`` (n, n)."""
    terms = crba.composite_terms(robot.tree, _kin(robot, q), robot.planar)
    return _project_inertia(robot, crba.generalized_inertia(terms))


def reduced_coriolis(robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr) -> AnyExpr:
    """``c*(q, qd)`` (n, 1)."""
    coriolis = dynamics.reduced_coriolis(robot.tree, _kin(robot, q), _rate(robot, qd), robot.planar)
    return _project(robot, coriolis)


def mass_matrix(robot: FreeFloatingRobot, q: AnyExpr) -> AnyExpr:
    """Floating-base mass matrix (k + n, k + n) for ``[base twist; qd]``."""
    terms = crba.composite_terms(robot.tree, _kin(robot, q), robot.planar)
    return _project_inertia(robot, crba.mass_matrix(terms, robot.planar), robot.twist_dim)


def bias_forces(robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr, base_twist: AnyExpr) -> AnyExpr:
    """Floating-base bias forces (k + n, 1) at a base twist (k, 1), no gravity."""
    twist = _expand(robot, base_twist)
    bias = dynamics.bias_forces(robot.tree, _kin(robot, q), _rate(robot, qd), twist, robot.planar)
    return _project(robot, bias, robot.twist_dim)


def inverse_dynamics(
    robot: FreeFloatingRobot,
    q: AnyExpr,
    qd: AnyExpr,
    qdd: AnyExpr,
    base_twist: AnyExpr,
    base_acceleration: AnyExpr,
) -> AnyExpr:
    """Floating-base RNEA (k + n, 1): ``[base wrench; joint forces]`` for the given motion.

    ``base_acceleration`` (k, 1) is the base's spatial acceleration in the instantaneous base
    frame (:func:`freefloat.models.dynamics.inverse_dynamics`); a free-floating motion has a zero
    base wrench.
    """
    forces = dynamics.inverse_dynamics(
        robot.tree,
        _kin(robot, q),
        _rate(robot, qd),
        _rate(robot, qdd),
        _expand(robot, base_twist),
        _expand(robot, base_acceleration),
        robot.planar,
    )
    return _project(robot, forces, robot.twist_dim)


# -- momentum and base motion -------------------------------------------------------------------
def base_twist(
    robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr, momentum: AnyExpr | None = None
) -> AnyExpr:
    """Base twist (k, 1), base frame, at the base origin; zero momentum unless ``momentum``."""
    twist = rigid_momentum.base_twist(
        robot.tree, _kin(robot, q), _rate(robot, qd), robot.planar, _momentum6(robot, momentum)
    )
    return _reduce(robot, twist)


def base_angular_velocity(
    robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr, momentum: AnyExpr | None = None
) -> AnyExpr:
    """Base angular velocity ``w0`` (3, 1), base frame, rad/s (planar: (1, 1), ``w_z``)."""
    twist = base_twist(robot, q, qd, momentum)
    return twist[2:3] if robot.planar else twist[3:6]


def base_linear_velocity(
    robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr, momentum: AnyExpr | None = None
) -> AnyExpr:
    """Velocity of the base frame origin (3, 1), base frame, m/s (planar: (2, 1))."""
    twist = base_twist(robot, q, qd, momentum)
    return twist[0:2] if robot.planar else twist[0:3]


def base_twist_matrix(robot: FreeFloatingRobot, q: AnyExpr) -> AnyExpr:
    """``B(q)`` (k, n): zero-momentum base twist per unit joint rate."""
    terms = crba.composite_terms(robot.tree, _kin(robot, q), robot.planar, joint_block=False)
    return _project_columns(robot, _reduce(robot, terms.base_map))


def momentum(robot: FreeFloatingRobot, q: AnyExpr, qd: AnyExpr, base_twist: AnyExpr) -> AnyExpr:
    """Total momentum ``[p; L_com]`` (k, 1), base axes, of a motion with a base twist (k, 1)."""
    h = rigid_momentum.total_momentum(
        robot.tree, _kin(robot, q), _rate(robot, qd), _expand(robot, base_twist)
    )
    return _reduce(robot, h)


def momentum_world(
    robot: FreeFloatingRobot,
    q: AnyExpr,
    qd: AnyExpr,
    base_twist: AnyExpr,
    base_attitude: AnyExpr,
) -> AnyExpr:
    """Total momentum ``[p; L_com]`` (k, 1) in **world** axes, for a base attitude.

    ``diag(R0, R0)`` times :func:`momentum`: free floating, this is the vector that stays
    constant along a motion (no external force or torque; the angular part is taken about the
    system CoM, which moves at ``p / M``).
    """
    h = rigid_momentum.total_momentum(
        robot.tree, _kin(robot, q), _rate(robot, qd), _expand(robot, base_twist)
    )
    rotation = _attitude_matrix(robot, base_attitude)
    return _reduce(robot, ca.vertcat(ca.mtimes(rotation, h[0:3]), ca.mtimes(rotation, h[3:6])))


def base_momentum(
    robot: FreeFloatingRobot, base_attitude: AnyExpr, world_momentum: AnyExpr
) -> AnyExpr:
    """A world-axes momentum ``[p; L_com]`` (k, 1) in base axes: ``diag(R0^T, R0^T) h_world``.

    What :func:`base_twist` and :func:`joint_accelerations` take as ``momentum`` when the
    conserved (world) momentum of a task is given. The quaternion need not have unit norm
    (:func:`~freefloat.models.quaternion.quaternion_to_rotation` normalises it), so an
    integrated attitude state can be passed as it is. Planar: ``p`` turns by ``-theta``,
    ``L_z`` is unchanged.
    """
    h = _expand(robot, world_momentum)
    rotation_t = _attitude_matrix(robot, base_attitude).T
    return _reduce(robot, ca.vertcat(ca.mtimes(rotation_t, h[0:3]), ca.mtimes(rotation_t, h[3:6])))


def system_com(robot: FreeFloatingRobot, q: AnyExpr) -> AnyExpr:
    """System centre of mass in the base frame (3, 1) (planar: (2, 1)), m."""
    return _in_plane(robot, rigid_momentum.system_com(robot.tree, _kin(robot, q)))


def system_com_world(
    robot: FreeFloatingRobot, q: AnyExpr, base_position: AnyExpr, base_attitude: AnyExpr
) -> AnyExpr:
    """System centre of mass in the world (3, 1) (planar: (2, 1)) for a base pose, m."""
    return kinematics.column(base_position) + _com_offset(robot, q, base_attitude)


def base_position(
    robot: FreeFloatingRobot, q: AnyExpr, base_attitude: AnyExpr, com: AnyExpr
) -> AnyExpr:
    """World position of the base origin that puts the system CoM at ``com`` (world)."""
    return kinematics.column(com) - _com_offset(robot, q, base_attitude)


def quaternion_derivative(robot: FreeFloatingRobot, quat: AnyExpr, omega0: AnyExpr) -> AnyExpr:
    """Quaternion derivative (4, 1) of a spatial base (scalar last, ``omega0`` base frame)."""
    if robot.planar:
        raise ModelError(
            describe(
                f"robot '{robot.name}' quaternion_derivative",
                "a spatial (6-DOF) base",
                "a planar base, whose attitude is one angle",
                "use functions.attitude_derivative (theta_dot = omega0).",
            )
        )
    return quaternion.quaternion_derivative(quat, omega0)


def attitude_derivative(
    robot: FreeFloatingRobot, base_attitude: AnyExpr, omega0: AnyExpr
) -> AnyExpr:
    """Quaternion derivative (spatial) or ``theta_dot = w_z`` (planar)."""
    if robot.planar:
        return kinematics.column(omega0)
    return quaternion.quaternion_derivative(base_attitude, omega0)


# -- frames -------------------------------------------------------------------------------------
def frame_pose(
    robot: FreeFloatingRobot,
    q: AnyExpr,
    frame: str,
    base_position: AnyExpr,
    base_attitude: AnyExpr,
) -> tuple[AnyExpr, AnyExpr]:
    """World rotation (3, 3) and world origin (3, 1) of a frame, for a base pose."""
    rot_b, pos_b = kinematics.frame_pose(robot.tree, _kin(robot, q), frame)
    rotation = _attitude_matrix(robot, base_attitude)
    position = kinematics.column(base_position)
    if robot.planar:
        position = ca.vertcat(position, 0)
    return ca.mtimes(rotation, rot_b), position + ca.mtimes(rotation, pos_b)


def frame_position(
    robot: FreeFloatingRobot,
    q: AnyExpr,
    frame: str,
    base_position: AnyExpr,
    base_attitude: AnyExpr,
) -> AnyExpr:
    """World origin of a frame (3, 1) (planar: (2, 1)), m."""
    return _in_plane(robot, frame_pose(robot, q, frame, base_position, base_attitude)[1])


def frame_orientation(
    robot: FreeFloatingRobot, q: AnyExpr, frame: str, base_attitude: AnyExpr
) -> AnyExpr:
    """World rotation (3, 3) of a frame (planar: its angle about ``z``, (1, 1), rad)."""
    origin = ca.DM.zeros(robot.position_dim, 1)
    rotation = frame_pose(robot, q, frame, origin, base_attitude)[0]
    if robot.planar:
        return ca.atan2(rotation[1, 0], rotation[0, 0])
    return rotation


def frame_jacobian(robot: FreeFloatingRobot, q: AnyExpr, frame: str) -> AnyExpr:
    """(k, k + n): frame twist (origin velocity, angular velocity; base axes) from
    ``[base twist; qd]``."""
    jac = kinematics.frame_jacobian(robot.tree, _kin(robot, q), frame)
    if robot.planar:
        rows = list(PLANAR_ROWS)
        cols = rows + list(range(6, 6 + robot.tree.n_joints))
        jac = jac[rows, cols]
    return _project_columns(robot, jac, robot.twist_dim)


def generalized_jacobian(robot: FreeFloatingRobot, q: AnyExpr, frame: str) -> AnyExpr:
    """``J*(q)`` (k, n), base axes, zero momentum."""
    kin = _kin(robot, q)
    terms = crba.composite_terms(robot.tree, kin, robot.planar, joint_block=False)
    jac = crba.generalized_jacobian(robot.tree, kin, terms, frame, robot.planar)
    return _project_columns(robot, jac)
