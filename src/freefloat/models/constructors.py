"""Ways to build a robot besides listing bodies and joints: barycentric planar parameters, DH.

* :func:`planar_chain`: the parameters of Dubowsky & Papadopoulos (IEEE T-RA 9(5), 1993) as used
  in the seed paper's Table 1: per body a mass ``m``, a moment of inertia ``I`` about the CoM
  (axis ``z``), and the barycentric lengths ``a`` (joint i to CoM i) and ``b`` (CoM i to joint
  i+1).
* :func:`from_dh`: serial arms from Denavit-Hartenberg parameters, standard (Denavit & Hartenberg
  1955, as in Spong et al., *Robot Modeling and Control*) or modified (Craig, *Introduction to
  Robotics*).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from freefloat._core.errors import ModelError, describe
from freefloat.models.robot import FreeFloatingRobot
from freefloat.models.spatial import snap
from freefloat.models.tree import Body, Frame, Joint, JointKind, Placement


def combine_bodies(name: str, parts: Sequence[tuple[Body, Placement]]) -> Body:
    """One rigid body from several rigidly connected ones (parallel-axis theorem).

    Parameters
    ----------
    name : str
        Name of the result; its frame is the common frame the parts are placed in.
    parts : sequence of (Body, Placement)
        Each body and the pose of its frame in the result's frame.
    """
    if not parts:
        raise ModelError(describe(f"body '{name}'", "at least one part", "none"))
    mass = sum(body.mass for body, _ in parts)
    coms = [pl.translation + pl.rotation @ body.com for body, pl in parts]
    com = sum((body.mass * c for (body, _), c in zip(parts, coms, strict=True)), np.zeros(3))
    com = com / mass
    inertia = np.zeros((3, 3))
    for (body, pl), c in zip(parts, coms, strict=True):
        offset = c - com
        inertia += pl.rotation @ body.inertia @ pl.rotation.T
        inertia += body.mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return Body(name, mass, com, 0.5 * (inertia + inertia.T))


def planar_inertia(moment: float) -> np.ndarray:
    """3-D inertia for a planar body with moment ``moment`` about ``z``: ``diag(I/2, I/2, I)``.

    The out-of-plane moments never enter a planar model; these (a thin plate's, by the
    perpendicular-axis theorem) only make the body a valid spatial body, so that the same robot
    can be checked on a 6-DOF base.
    """
    return np.diag([moment / 2, moment / 2, moment])


def planar_chain(
    masses: Sequence[float],
    inertias: Sequence[float],
    a: Sequence[float],
    b: Sequence[float],
    *,
    name: str = "planar_chain",
    planar: bool = True,
    source: str = "",
) -> FreeFloatingRobot:
    """A serial planar arm on a free base from barycentric (Dubowsky-Papadopoulos) parameters.

    Parameters
    ----------
    masses : sequence of float, length n + 1
        ``m_0`` (base) ... ``m_n``, kg.
    inertias : sequence of float, length n + 1
        Moments of inertia about each body's CoM, axis ``z``, kg m^2.
    a, b : sequence of float, length n + 1
        ``a_i``: from joint i to the CoM of body i; ``b_i``: from the CoM of body i to joint i+1
        (for the last body: to the end effector), m, along the body's ``x`` axis. ``a_0`` is not
        used (the base has no joint before it); ``b_0`` puts joint 1 on the base ``x`` axis.
    name : str, optional
    planar : bool, optional
        ``True`` (default) for the planar 3-DOF base; ``False`` gives the same robot on a 6-DOF
        base (its motion stays in the plane when started in it).
    source : str, optional
        Citation for the parameters.

    Returns
    -------
    FreeFloatingRobot
        Bodies ``base``, ``link1`` ... ``linkn``, revolute joints ``joint1`` ... about ``z`` with
        ``q_i`` the angle of link i relative to body i-1, and the frame ``end_effector`` at the
        tip of link n. The base frame is at the base CoM.
    """
    lists = {"masses": masses, "inertias": inertias, "a": a, "b": b}
    for key, value in lists.items():
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):  # None, "ab", [1, "x"], ragged rows
            array = np.array(np.nan)
        # None in a list becomes NaN under dtype=float: finite numbers only.
        if array.ndim != 1 or isinstance(value, str | bytes) or not np.isfinite(array).all():
            raise ModelError(
                describe(
                    f"planar_chain: {key}",
                    "a sequence of finite numbers, base first",
                    value,
                    "e.g. masses=[40, 4, 3] for a base and two links.",
                )
            )
        lists[key] = [float(v) for v in array]
    masses, inertias, a, b = lists["masses"], lists["inertias"], lists["a"], lists["b"]
    sizes = {key: len(value) for key, value in lists.items()}
    if len(set(sizes.values())) != 1 or sizes["masses"] < 2:
        raise ModelError(
            describe(
                "planar_chain",
                "masses, inertias, a and b of equal length n + 1 >= 2 (base first)",
                sizes,
            )
        )
    n = sizes["masses"] - 1
    bodies = [Body("base", masses[0], np.zeros(3), planar_inertia(inertias[0]))]
    joints = []
    for i in range(1, n + 1):
        parent = "base" if i == 1 else f"link{i - 1}"
        offset = b[0] if i == 1 else a[i - 1] + b[i - 1]
        bodies.append(
            Body(f"link{i}", masses[i], np.array([a[i], 0.0, 0.0]), planar_inertia(inertias[i]))
        )
        joints.append(
            Joint(
                f"joint{i}",
                "revolute",
                parent,
                f"link{i}",
                Placement(np.eye(3), np.array([offset, 0.0, 0.0])),
            )
        )
    tip = Frame("end_effector", f"link{n}", Placement(np.eye(3), np.array([a[n] + b[n], 0, 0])))
    return FreeFloatingRobot.from_parts(
        bodies,
        joints,
        [tip],
        planar=planar,
        name=name,
        end_effectors=["end_effector"],
        source=source,
    )


@dataclass(frozen=True)
class DHLink:
    """One row of a DH table and the body it moves.

    Parameters
    ----------
    a, alpha, d, theta : float
        Link length (m), twist (rad), offset (m) and joint angle offset (rad). The joint variable
        adds to ``theta`` (revolute) or to ``d`` (prismatic). With the *modified* convention,
        ``a`` and ``alpha`` are Craig's ``a_{i-1}``, ``alpha_{i-1}``.
    mass : float
        kg.
    com : array_like, shape (3,)
        Centre of mass in DH frame i, m.
    inertia : array_like, shape (3, 3)
        Inertia about the CoM in DH frame i axes, kg m^2.
    kind : {"revolute", "prismatic"}, optional
    name : str, optional
        Body name; the joint is called ``joint_<name>``. Default ``link<i>``.
    """

    a: float
    alpha: float
    d: float
    theta: float
    mass: float
    com: Sequence[float] = (0.0, 0.0, 0.0)
    inertia: Sequence[Sequence[float]] | np.ndarray = field(default_factory=lambda: np.eye(3))
    kind: JointKind = "revolute"
    name: str | None = None


def _rot_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return snap(np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]))


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return snap(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


def _screw_x(a: float, alpha: float) -> Placement:
    """``Tx(a) Rx(alpha)`` (= ``Rx(alpha) Tx(a)``: they commute)."""
    return Placement(_rot_x(alpha), np.array([a, 0.0, 0.0]))


def _screw_z(d: float, theta: float) -> Placement:
    """``Tz(d) Rz(theta)``."""
    return Placement(_rot_z(theta), np.array([0.0, 0.0, d]))


def from_dh(
    base: Body,
    links: Sequence[DHLink],
    *,
    convention: Literal["standard", "modified"] = "standard",
    base_placement: Placement | None = None,
    tool: Placement | None = None,
    name: str = "dh_arm",
    source: str = "",
) -> FreeFloatingRobot:
    """A serial arm on a free base from a Denavit-Hartenberg table.

    Parameters
    ----------
    base : Body
        The free-floating base.
    links : sequence of DHLink
        One row per joint, from the base outwards.
    convention : {"standard", "modified"}
        ``standard``: ``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``, joint i moves about
        ``z_{i-1}``. ``modified`` (Craig): ``T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i)
        Tz(d_i)``, joint i moves about ``z_i``.
    base_placement : Placement, optional
        Pose of DH frame 0 in the base body frame (identity by default).
    tool : Placement, optional
        Pose of the ``end_effector`` frame in the last DH frame (identity by default).
    name, source : str, optional

    Returns
    -------
    FreeFloatingRobot
        Spatial robot with bodies ``base`` and one per link, frame ``end_effector``. With the
        standard convention the internal body frame of link i is DH frame i-1 turned by joint i
        (the joint must move last in our joint model); masses and inertias given in DH frame i are
        transformed accordingly, so every physical quantity is the one the table describes.
    """
    if convention not in ("standard", "modified"):
        raise ModelError(describe("convention", "'standard' or 'modified'", convention))
    if not links:
        raise ModelError(describe("links", "at least one DH row", "none"))
    origin = base_placement or Placement()
    bodies, joints = [base], []
    # pose of the next joint frame in the current parent body frame (before its own z-screw)
    pending = origin
    parent = base.name
    for i, link in enumerate(links, start=1):
        body_name = link.name or f"link{i}"
        if convention == "modified":
            pending = pending.compose(_screw_x(link.a, link.alpha))
        placement = pending.compose(_screw_z(link.d, link.theta))
        joints.append(Joint(f"joint_{body_name}", link.kind, parent, body_name, placement))
        com = np.asarray(link.com, dtype=float)
        inertia = np.asarray(link.inertia, dtype=float)
        if convention == "standard":
            to_dh = _screw_x(link.a, link.alpha)  # DH frame i in our body frame
            com = to_dh.translation + to_dh.rotation @ com
            inertia = to_dh.rotation @ inertia @ to_dh.rotation.T
            pending = to_dh
        else:
            pending = Placement()
        bodies.append(Body(body_name, link.mass, com, inertia))
        parent = body_name
    tip = Frame("end_effector", parent, pending.compose(tool or Placement()))
    return FreeFloatingRobot.from_parts(
        bodies, joints, [tip], name=name, end_effectors=["end_effector"], source=source
    )
