"""Free-floating dynamics: bias forces (RNEA), articulated-body algorithm and reduced dynamics.

Everything is evaluated in base coordinates, taken as an inertial frame that coincides with the
base frame at the current instant (Featherstone 2008, §7.1: the algorithms hold in any single
inertial frame; motion subspaces then change as ``dS/dt = V x S``). The free base carries no joint
torque, so with the base twist fixed by the momentum the joint accelerations follow from the
floating-base articulated-body algorithm in O(n) (Featherstone 2008, §7.3 and §9.3). Under zero
momentum this is exactly the reduced (joint-space) dynamics of the paper's eq. (7),
``H*(q) qdd + c*(q, qd) = tau``, which :func:`joint_accelerations_schur` solves directly.
"""

from __future__ import annotations

import casadi as ca

from freefloat.models.crba import CompositeTerms, composite_terms, generalized_inertia
from freefloat.models.kinematics import TreeKinematics
from freefloat.models.momentum import (
    PLANAR_ROWS,
    base_twist,
    body_inertias,
    relative_twists,
)
from freefloat.models.spatial import AnyExpr, force_cross, ldl_solve, motion_cross, sym_outer
from freefloat.models.tree import KinematicTree


def body_twists(
    tree: KinematicTree, kin: TreeKinematics, qd: AnyExpr, twist: AnyExpr
) -> list[AnyExpr]:
    """Twist of every body (about the base origin, base axes) for base twist ``twist``."""
    return [twist + rel for rel in relative_twists(tree, kin, qd)]


def bias_forces(
    tree: KinematicTree, kin: TreeKinematics, qd: AnyExpr, twist: AnyExpr, planar: bool
) -> AnyExpr:
    """Floating-base bias forces ``C(q, V) = RNEA(q, V, 0)`` (no gravity).

    Returns
    -------
    (6 + n, 1) or, planar, (3 + n, 1)
        ``[c_b; c_m]``: the wrench about the base origin (base axes) and the joint forces that
        would be needed for zero base and joint accelerations.
    """
    n = tree.n_joints
    inertias = body_inertias(tree, kin)
    twists = body_twists(tree, kin, qd, twist)
    accel: list[AnyExpr] = [ca.DM.zeros(6, 1)] * len(tree.bodies)
    for j in range(n):
        p, c = tree.parent_body[j], tree.child_body[j]
        accel[c] = accel[p] + motion_cross(twists[c], kin.subspace[j] * qd[j])
    forces = []
    for i, inertia in enumerate(inertias):
        forces.append(inertia.apply(accel[i]) + force_cross(twists[i], inertia.apply(twists[i])))
    joint_forces: list[AnyExpr] = [ca.DM(0)] * n
    for j in reversed(range(n)):
        p, c = tree.parent_body[j], tree.child_body[j]
        joint_forces[j] = ca.dot(kin.subspace[j], forces[c])
        forces[p] = forces[p] + forces[c]
    base = forces[tree.base]
    if planar:
        base = base[list(PLANAR_ROWS)]
    return ca.vertcat(base, *joint_forces)


def inverse_dynamics(
    tree: KinematicTree,
    kin: TreeKinematics,
    qd: AnyExpr,
    qdd: AnyExpr,
    twist: AnyExpr,
    base_acceleration: AnyExpr,
    planar: bool,
) -> AnyExpr:
    """Floating-base recursive Newton-Euler: the forces that produce the given accelerations.

    ``RNEA(q, V, A) = H(q) A + C(q, V)`` with ``V = [V_0; qd]`` and ``A = [A_0; qdd]``
    (Featherstone 2008, §9.3, no gravity), in the instantaneous base frame of the module
    docstring: ``A_0`` is the base's spatial acceleration in that frame, the same quantity the
    articulated-body algorithm of :func:`joint_accelerations` solves for.

    Parameters
    ----------
    twist, base_acceleration : (6, 1)
        Base twist ``V_0`` and spatial acceleration ``A_0`` (planar: only ``[0, 1, 5]`` nonzero).

    Returns
    -------
    (6 + n, 1) or, planar, (3 + n, 1)
        ``[f_b; tau]``: the wrench on the base (zero for a free-floating robot) and the joint
        forces.
    """
    n = tree.n_joints
    inertias = body_inertias(tree, kin)
    twists = body_twists(tree, kin, qd, twist)
    accel: list[AnyExpr] = [ca.DM.zeros(6, 1)] * len(tree.bodies)
    accel[tree.base] = base_acceleration
    for j in range(n):
        p, c = tree.parent_body[j], tree.child_body[j]
        s = kin.subspace[j]
        accel[c] = accel[p] + s * qdd[j] + motion_cross(twists[c], s * qd[j])
    forces = [
        inertia.apply(accel[i]) + force_cross(twists[i], inertia.apply(twists[i]))
        for i, inertia in enumerate(inertias)
    ]
    joint_forces: list[AnyExpr] = [ca.DM(0)] * n
    for j in reversed(range(n)):
        p, c = tree.parent_body[j], tree.child_body[j]
        joint_forces[j] = ca.dot(kin.subspace[j], forces[c])
        forces[p] = forces[p] + forces[c]
    base = forces[tree.base]
    if planar:
        base = base[list(PLANAR_ROWS)]
    return ca.vertcat(base, *joint_forces)


def reduced_coriolis(
    tree: KinematicTree, kin: TreeKinematics, qd: AnyExpr, planar: bool
) -> AnyExpr:
    """Reduced Coriolis and centrifugal term ``c*(q, qd) = C_q(q, qd) qd`` of eq. (7).

    Eliminating the base acceleration from the floating-base equations with zero base wrench and
    zero momentum gives ``c* = c_m - H_bm^T H_b^{-1} c_b = c_m + B^T c_b``, with the bias forces
    evaluated at the zero-momentum base twist ``V_0 = B qd``.
    """
    terms = composite_terms(tree, kin, planar, joint_block=False)
    twist = ca.mtimes(terms.base_map, qd)
    return reduced_bias(tree, kin, qd, twist, planar, terms)


def reduced_bias(
    tree: KinematicTree,
    kin: TreeKinematics,
    qd: AnyExpr,
    twist: AnyExpr,
    planar: bool,
    terms: CompositeTerms,
) -> AnyExpr:
    """``c_m + B^T c_b``: the bias forces at a base twist with the base acceleration eliminated.

    The base row of the floating-base equations with no external wrench, ``H_b A_0 + H_bm qdd +
    c_b = 0``, holds at any momentum; substituted into the joint rows it leaves
    ``H* qdd + c_m + B^T c_b = tau``. At the zero-momentum twist ``B qd`` this is
    :func:`reduced_coriolis`.

    Parameters
    ----------
    twist : (6, 1)
        The base twist the motion has (base frame).
    terms : CompositeTerms
        CRBA at the same configuration (only ``base_map`` is read).
    """
    bias = bias_forces(tree, kin, qd, twist, planar)
    nb = len(PLANAR_ROWS) if planar else 6
    base_map = terms.base_map[list(PLANAR_ROWS), :] if planar else terms.base_map
    return bias[nb:] + ca.mtimes(base_map.T, bias[:nb])


def joint_accelerations(
    tree: KinematicTree,
    kin: TreeKinematics,
    qd: AnyExpr,
    tau: AnyExpr,
    planar: bool,
    momentum: AnyExpr | None = None,
) -> AnyExpr:
    """Joint accelerations of the free-floating system (articulated-body algorithm, O(n)).

    Parameters
    ----------
    qd, tau : (n, 1)
        Joint rates (rad/s or m/s) and joint torques or forces (N m or N).
    momentum : (6, 1), optional
        Total momentum ``[p; L_com]`` in base axes; ``None`` is zero.

    Returns
    -------
    (n, 1)
        ``qdd`` in rad/s^2 (m/s^2 for prismatic joints).
    """
    n = tree.n_joints
    twist0 = base_twist(tree, kin, qd, planar, momentum)
    twists = body_twists(tree, kin, qd, twist0)
    inertias = body_inertias(tree, kin)
    art = [inertia.matrix() for inertia in inertias]
    bias = [force_cross(v, inertia.apply(v)) for v, inertia in zip(twists, inertias, strict=True)]
    u_vec: list[AnyExpr] = [ca.DM(0)] * n
    d_inv: list[AnyExpr] = [ca.DM(0)] * n
    u_scalar: list[AnyExpr] = [ca.DM(0)] * n
    c_vec: list[AnyExpr] = [ca.DM(0)] * n
    for j in reversed(range(n)):
        p, c = tree.parent_body[j], tree.child_body[j]
        s = kin.subspace[j]
        u = ca.mtimes(art[c], s)
        d_inv[j] = 1 / ca.dot(s, u)
        u_scalar[j] = tau[j] - ca.dot(s, bias[c])
        c_vec[j] = motion_cross(twists[c], s * qd[j])
        u_vec[j] = u
        reduced = art[c] - sym_outer(u, d_inv[j])
        art[p] = art[p] + reduced
        bias[p] = bias[p] + bias[c] + ca.mtimes(reduced, c_vec[j]) + u * (u_scalar[j] * d_inv[j])
    base = tree.base
    if planar:
        rows = list(PLANAR_ROWS)
        planar_accel = -ldl_solve(art[base][rows, rows], bias[base][rows])
        accel0 = ca.vertcat(planar_accel[0], planar_accel[1], 0, 0, 0, planar_accel[2])
    else:
        accel0 = -ldl_solve(art[base], bias[base])
    accel: list[AnyExpr] = [ca.DM.zeros(6, 1)] * len(tree.bodies)
    accel[base] = accel0
    qdd: list[AnyExpr] = [ca.DM(0)] * n
    for j in range(n):
        p, c = tree.parent_body[j], tree.child_body[j]
        a = accel[p] + c_vec[j]
        qdd[j] = (u_scalar[j] - ca.dot(u_vec[j], a)) * d_inv[j]
        accel[c] = a + kin.subspace[j] * qdd[j]
    return ca.vertcat(*qdd)


def joint_accelerations_schur(
    tree: KinematicTree, kin: TreeKinematics, qd: AnyExpr, tau: AnyExpr, planar: bool
) -> AnyExpr:
    """Zero-momentum joint accelerations from ``H*(q) qdd = tau - c*(q, qd)`` (O(n^3)).

    The same quantity as :func:`joint_accelerations` computed the textbook way; kept as a
    cross-check and for comparing expression-graph sizes.
    """
    terms = composite_terms(tree, kin, planar)
    return ldl_solve(generalized_inertia(terms), tau - reduced_coriolis(tree, kin, qd, planar))
