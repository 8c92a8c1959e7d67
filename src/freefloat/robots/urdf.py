"""URDF import and export. The root link is the free-floating base.

The file is parsed here with :mod:`xml.etree.ElementTree`, after rejecting any ``DOCTYPE`` or
``ENTITY`` declaration: those are the only way an XML document can make a parser fetch external
files (XXE) or expand entities without bound ("billion laughs"), and a URDF never needs them.
Parsing ourselves (rather than through Pinocchio) keeps Pinocchio optional and lets every error
name the link or joint at fault.

What is supported, with the physics of Pinocchio's URDF parser (``pinocchio.buildModelFromUrdf``
with a free-flyer root joint): ``revolute``, ``continuous`` (as revolute) and ``prismatic``
joints; ``fixed`` joints are merged: the child link's inertia is added to its parent body and the
link becomes a :class:`~freefloat.models.Frame`. A link without ``<inertial>`` is massless. Link
inertias are checked only once merged: a point-mass link (``ixx = iyy = izz = 0``) or one whose
inertia is slightly indefinite is fine when fixed to a body that makes the sum physical; the
merged body's inertia about its centre of mass must be positive semi-definite (up to rounding,
see :class:`~freefloat.models.Body`). Massless links between moving joints (a hip of three
revolute joints) are fine; a tree whose mass matrix is singular (a massless link at the end of a
moving joint, a massless base with one arm) is refused by
:class:`~freefloat.models.KinematicTree`, naming the joint or the base: Pinocchio loads such a
file, but its ABA returns NaN for it.

Mimic joints (``<mimic joint=... multiplier=... offset=...>``) are coupled by default: a mimic
joint follows its master, ``q = multiplier * q_master + offset``, and is no coordinate of the
robot (``robot.coupling``: ``q_full = G q + b``; mass matrix ``G^T M G``, forces ``G^T tau``,
Jacobians ``J G``), the physics of Pinocchio's ``buildModelFromUrdf(..., mimic=True)``; chains
are resolved, and a mimic of a joint the file does not have, or a cycle of mimics, is refused,
naming the joints. ``mimic="independent"`` loads them as joints of their own (Pinocchio's
default) and ``mimic="refuse"`` refuses the file (see :func:`from_urdf`).

Refused, each with a message naming the link or joint: ``floating`` and ``planar`` joints inside
the tree, closed loops (a link that is the child of two joints), negative masses. A xacro file
(``.xacro``, or ``<xacro:...>`` elements) is refused with the command that expands it.
``<limit>`` elements are read into
:class:`~freefloat.models.tree.JointLimits` (``robot.joint_limits``): ``lower``/``upper``
(revolute and prismatic; a continuous joint's position is unbounded), ``velocity`` and
``effort``; a missing attribute is unbounded (the URDF spec requires ``velocity`` and
``effort``, but a file without them is read as unlimited), and ``lower > upper`` is refused,
naming the joint. A planning task takes them as its default bounds
(:class:`~freefloat.planning.PointToPoint`). Dynamics, transmissions, visual and collision
elements are ignored.

An optional, freefloat-specific ``<freefloat planar="true" end_effectors="a b"/>`` element inside
``<robot>`` records the base kind and end-effector frames (other URDF tools ignore it), and
``base_size="x y z"`` the box the base is drawn as (a satellite bus, m).
"""

from __future__ import annotations

import codecs
import dataclasses
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from freefloat._core.errors import ModelError, describe, shorten
from freefloat.models.robot import FreeFloatingRobot
from freefloat.models.spatial import rotation_to_rpy, rpy_to_rotation
from freefloat.models.tree import (
    Body,
    Frame,
    Joint,
    JointLimits,
    Mimic,
    Placement,
    inertia_tolerance,
)

_DECLARATION = re.compile(r"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
# What only a xacro source holds: an element with the xacro: prefix, or a ${...} substitution
# in an attribute value (xacro output keeps the xmlns:xacro declaration, so that says nothing).
_XACRO = re.compile(r"<\s*xacro:|=\s*(\"[^\"]*|'[^']*)\$\{")
MIMIC = ("couple", "independent", "refuse")
"""What :func:`from_urdf` does with ``<mimic>`` joints (see its ``mimic`` parameter)."""
_ENCODING = re.compile(rb"""\s*<\?xml[^>]*?\sencoding\s*=\s*["']([A-Za-z0-9._-]{1,40})["']""")
# Byte-order marks, UTF-32 before UTF-16 (FF FE 00 00 starts like FF FE), and the first bytes
# of "<?" in UTF-16 without one (XML 1.0, appendix F).
_BOMS = (
    (b"\xef\xbb\xbf", "utf-8-sig"),
    (b"\xff\xfe\x00\x00", "utf-32"),
    (b"\x00\x00\xfe\xff", "utf-32"),
    (b"\xff\xfe", "utf-16"),
    (b"\xfe\xff", "utf-16"),
    (b"<\x00?\x00", "utf-16-le"),
    (b"\x00<\x00?", "utf-16-be"),
)


@dataclass
class _Link:
    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # about the CoM, link axes
    has_inertial: bool


@dataclass
class _UrdfJoint:
    name: str
    kind: Literal["revolute", "continuous", "prismatic", "fixed"]
    parent: str
    child: str
    placement: Placement
    axis: np.ndarray
    mimic: Mimic | None  # the joint it mimics, with multiplier and offset, if any
    limits: JointLimits | None = None  # its <limit>, if any (None for fixed joints)


@dataclass(frozen=True)
class UrdfParts:
    """A URDF file read into model objects, before they become a robot.

    Attributes
    ----------
    name : str
        The ``<robot name=...>`` attribute.
    planar : bool
        The file's ``<freefloat planar=...>``, else ``False``.
    end_effectors : tuple of str
        The file's ``<freefloat end_effectors=...>``, else none.
    bodies, joints, frames : tuple
        :class:`~freefloat.models.Body` (the root link's body first), :class:`Joint` in
        depth-first order and :class:`Frame` objects (links on fixed joints).
    base_size : tuple of float or None
        The file's ``<freefloat base_size="x y z">`` (the box drawn for the base), else ``None``.
    """

    name: str
    planar: bool
    end_effectors: tuple[str, ...]
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    frames: tuple[Frame, ...]
    base_size: tuple[float, float, float] | None = None


def from_urdf(
    path: str | Path,
    *,
    planar: bool | None = None,
    name: str | None = None,
    end_effectors: tuple[str, ...] | None = None,
    mimic: str = "couple",
) -> FreeFloatingRobot:
    """Load a robot from a URDF file; its root link becomes the free-floating base.

    Parameters
    ----------
    path : str or Path
        The ``.urdf`` file (UTF-8, or the encoding its byte-order mark or XML declaration says).
    planar : bool, optional
        Planar base (x, y, rotation about z). Default: the file's ``<freefloat planar=...>``
        element, else ``False``.
    name : str, optional
        Robot name; default the ``<robot name=...>`` attribute.
    end_effectors : tuple of str, optional
        End-effector frame names; default the file's ``<freefloat end_effectors=...>``, else none.
    mimic : {"couple", "independent", "refuse"}, optional
        What to do with joints that carry ``<mimic joint=... multiplier=... offset=...>`` (a
        gripper's second finger). ``"couple"`` (default) honours them: a mimic joint follows its
        master, ``q_mimic = multiplier * q_master + offset`` (URDF defaults 1 and 0), as an
        ideal, lossless constraint; it is no coordinate of the robot (``robot.joint_names``
        lists the independent joints, ``robot.coupling`` holds ``q_full = G q + b``) and its
        limits bound its master's (:attr:`~freefloat.models.FreeFloatingRobot.joint_limits`).
        Chains (a mimic of a mimic) are resolved; a master that is no moving joint of the file
        (a typo, a fixed joint) or a cycle of mimics is refused, naming the joints. This is the
        physics of Pinocchio's ``buildModelFromUrdf(..., mimic=True)``. ``"independent"`` loads
        each mimic joint as a joint of its own, an extra degree of freedom (Pinocchio's default,
        ``mimic=False``); ``"refuse"`` refuses such a file, naming the joints.

    Raises
    ------
    ModelError
        For a DOCTYPE/ENTITY declaration, malformed XML, a xacro file, a merged body whose
        inertia is not positive semi-definite, a degenerate tree (a massless link at the end of a
        moving joint), a closed loop, an unsupported joint type, mimic joints that cannot be
        coupled (an unknown master, a cycle; any with ``mimic="refuse"``), unknown link names;
        the message names the file and the link or joint.

    See Also
    --------
    freefloat.robots.mount : one or more arms from URDF files mounted on a satellite bus.
    """
    where, text = read_urdf(path)
    return from_urdf_string(
        text, planar=planar, name=name, end_effectors=end_effectors, where=where, mimic=mimic
    )


def read_urdf(path: object) -> tuple[str, str]:
    """``(str(path), text)`` of a URDF file, decoded by :func:`decode_xml`.

    Raises
    ------
    ModelError
        Naming the path, if it is not a path or the file cannot be read or decoded.
    """
    if not isinstance(path, str | os.PathLike):
        raise ModelError(
            describe(
                "URDF path",
                "a path (str or pathlib.Path)",
                type(path).__name__,
                'e.g. from_urdf("arm.urdf").',
            )
        )
    path = Path(path)
    try:
        data = path.read_bytes()
    except (OSError, ValueError) as error:  # ValueError: a NUL byte in the path
        # strerror, not str(error): that repeats the path, which may be megabytes long.
        reason = getattr(error, "strerror", None) or shorten(str(error), 80)
        raise ModelError(
            describe(
                "URDF path", "a readable file", f"{shorten(str(path))} ({reason})", "check it."
            )
        ) from None
    return str(path), decode_xml(data, str(path))


def decode_xml(data: bytes, where: str = "URDF") -> str:
    """The text of an XML file, decoded as the file says: byte-order mark, XML declaration, or
    UTF-8 (the XML default).

    :func:`xml.etree.ElementTree.fromstring` ignores the declared encoding of a ``str``, so the
    bytes are decoded here; UTF-8 with a byte-order mark, UTF-16/32 (with a mark, or without one
    when the file starts with ``<?``) and any encoding Python knows, declared as in
    ``<?xml version="1.0" encoding="ISO-8859-1"?>``, are read.

    Raises
    ------
    ModelError
        Naming ``where``, for an unknown declared encoding or bytes that are not in the encoding
        (the line of the first bad byte is given).
    """
    encoding, declared = "utf-8", False
    for mark, name in _BOMS:
        if data.startswith(mark):
            encoding = name
            break
    else:
        match = _ENCODING.match(data)
        if match is not None:
            encoding, declared = match.group(1).decode("ascii"), True
            try:
                codecs.lookup(encoding)
            except LookupError:
                raise ModelError(
                    describe(
                        f"{where}, XML declaration",
                        "an encoding Python knows (UTF-8, ISO-8859-1, UTF-16, ...)",
                        f"encoding={encoding!r}",
                        'save the file as UTF-8 and declare encoding="UTF-8".',
                    )
                ) from None
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as error:
        at = f"byte 0x{data[error.start]:02x} at offset {error.start}"
        if encoding.lower().replace("_", "-") in ("utf-8", "utf8", "utf-8-sig"):
            line = data.count(b"\n", 0, error.start) + 1
            at += f" (line {line})"
        what = f"{encoding} text (as its XML declaration says)" if declared else "UTF-8 text"
        raise ModelError(
            describe(
                where,
                what if declared or encoding != "utf-8" else what + " or a declared encoding",
                at,
                "save the file as UTF-8, or declare its encoding, e.g. "
                '<?xml version="1.0" encoding="ISO-8859-1"?>.',
            )
        ) from None


def from_urdf_string(
    text: str | bytes,
    *,
    planar: bool | None = None,
    name: str | None = None,
    end_effectors: tuple[str, ...] | None = None,
    where: str = "URDF",
    mimic: str = "couple",
) -> FreeFloatingRobot:
    """Same as :func:`from_urdf` for URDF text; ``where`` prefixes error messages.

    ``text`` may also be the file's bytes, decoded by :func:`decode_xml`.
    """
    parts = urdf_parts(text, where=where, mimic=mimic)
    if planar is None:
        planar = parts.planar
    if end_effectors is None:
        end_effectors = parts.end_effectors
    try:
        return FreeFloatingRobot.from_parts(
            parts.bodies,
            parts.joints,
            parts.frames,
            planar=planar,
            name=name or parts.name,
            end_effectors=end_effectors,
            source=where,
            base_size=parts.base_size,
        )
    except ModelError as error:
        raise ModelError(f"{where}: {error}") from None


def urdf_parts(text: str | bytes, *, where: str = "URDF", mimic: str = "couple") -> UrdfParts:
    """Read URDF text (or bytes) into bodies, joints and frames, without building a robot.

    The bodies are checked one by one (a merged body's inertia); whether the tree is degenerate
    depends on what it is mounted on, and is checked when a robot is built from them
    (:func:`from_urdf_string`, :func:`freefloat.robots.mount`). Same errors as
    :func:`from_urdf` otherwise.
    """
    if mimic not in MIMIC:
        raise ModelError(
            describe("mimic", f"one of {list(MIMIC)}", mimic, 'e.g. mimic="independent".')
        )
    if isinstance(text, bytes | bytearray):
        text = decode_xml(bytes(text), where)
    if not isinstance(text, str):
        raise ModelError(
            describe(where, "URDF text (str) or bytes", type(text).__name__, "read the file first.")
        )
    text = text.removeprefix("\ufeff")  # a byte-order mark left in text decoded elsewhere
    match = _DECLARATION.search(text)
    if match:
        line = text.count("\n", 0, match.start()) + 1
        raise ModelError(
            describe(
                f"{where}, line {line}",
                "no DOCTYPE or ENTITY declaration (they can fetch external files or expand "
                "without bound, and a URDF never needs them)",
                f"'<!{match.group(1)}'",
                "delete the declaration and expand any entities by hand (xacro output is fine).",
            )
        )
    _refuse_xacro(text, where)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise ModelError(describe(where, "well-formed XML", str(error))) from None
    if root.tag != "robot":
        raise ModelError(describe(f"{where} root element", "<robot>", f"<{root.tag}>"))
    options = root.find("freefloat")
    planar = options is not None and options.get("planar", "false").lower() == "true"
    listed = options.get("end_effectors", "") if options is not None else ""
    base_size = None
    if options is not None and options.get("base_size") is not None:
        size = _floats(options.get("base_size"), 3, f"{where} <freefloat base_size>", ())
        base_size = (float(size[0]), float(size[1]), float(size[2]))
    links = [_parse_link(element, where) for element in root.findall("link")]
    joints = [_parse_joint(element, where) for element in root.findall("joint")]
    _refuse_mimic(joints, where, mimic)
    if mimic != "couple":  # "independent": each mimic joint moves on its own
        joints = [dataclasses.replace(j, mimic=None) for j in joints]
    bodies, tree_joints, frames = _build_tree(links, joints, where)
    return UrdfParts(
        root.get("name", "robot"),
        planar,
        tuple(listed.split()),
        tuple(bodies),
        tuple(tree_joints),
        tuple(frames),
        base_size,
    )


def _refuse_xacro(text: str, where: str) -> None:
    """A xacro source is not a URDF: say so, and how to expand it, before it fails as one."""
    source = _without_comments(text)
    if where.lower().endswith(".xacro") or _XACRO.search(source):
        if not _XACRO.search(source):
            return  # named .xacro but plain URDF inside (already expanded): load it
        name = Path(where).name if where != "URDF" else "robot.urdf.xacro"
        target = name.removesuffix(".xacro")
        target = target if target.endswith(".urdf") else target + ".urdf"
        raise ModelError(
            describe(
                where,
                "a URDF file (plain XML)",
                "a xacro file: it holds <xacro:...> macros or ${...} expressions that only "
                "the xacro tool expands",
                f"expand it first, `xacro {name} > {target}` (xacro comes with ROS, or "
                f"`pip install xacro`), and load {target}.",
            )
        )


def _without_comments(text: str) -> str:
    """``text`` without ``<!-- ... -->`` comments (a linear scan: an unclosed comment ends it)."""
    pieces, start = [], 0
    while (opening := text.find("<!--", start)) >= 0:
        pieces.append(text[start:opening])
        closing = text.find("-->", opening + 4)
        if closing < 0:
            return "".join(pieces)
        start = closing + 3
    pieces.append(text[start:])
    return "".join(pieces)


def _refuse_mimic(joints: list[_UrdfJoint], where: str, mimic: str) -> None:
    coupled = [j for j in joints if j.mimic is not None and j.kind != "fixed"]
    if not coupled or mimic != "refuse":
        return
    first = coupled[0]
    master = first.mimic.joint if first.mimic is not None else "?"
    more = f" (and {len(coupled) - 1} more: {[j.name for j in coupled[1:]]})" if coupled[1:] else ""
    raise ModelError(
        describe(
            f"{where}, joint '{first.name}' <mimic joint='{master}'>{more}",
            'joints that move independently (mimic="refuse" was asked for)',
            f"a mimic joint: its position follows joint '{master}' (multiplier * q + "
            "offset), one degree of freedom for both",
            'couple them (mimic="couple", the default), load them as independent joints '
            '(extra degrees of freedom, as Pinocchio does by default) with mimic="independent", '
            "or make the mimic joints fixed or delete their <mimic> elements.",
        )
    )


# -- parsing ------------------------------------------------------------------------------------
def _floats(text: str | None, count: int, where: str, default: tuple[float, ...]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise ModelError(describe(where, f"{count} numbers", text)) from None
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise ModelError(describe(where, f"{count} finite numbers", text))
    return values


def _origin(element: ET.Element | None, where: str) -> Placement:
    if element is None:
        return Placement()
    xyz = _floats(element.get("xyz"), 3, f"{where} <origin xyz>", (0.0, 0.0, 0.0))
    rpy = _floats(element.get("rpy"), 3, f"{where} <origin rpy>", (0.0, 0.0, 0.0))
    return Placement(rpy_to_rotation(rpy), xyz)


def _parse_link(element: ET.Element, where: str) -> _Link:
    name = element.get("name")
    if not name:
        raise ModelError(describe(f"{where} <link>", "a name attribute", "none"))
    here = f"{where}, link '{name}'"
    inertial = element.find("inertial")
    if inertial is None:
        return _Link(name, 0.0, np.zeros(3), np.zeros((3, 3)), has_inertial=False)
    mass_element = inertial.find("mass")
    inertia_element = inertial.find("inertia")
    if mass_element is None or inertia_element is None:
        raise ModelError(
            describe(
                f"{here} <inertial>",
                "<mass value=...> and <inertia ixx=... .../>",
                "missing " + ("<mass>" if mass_element is None else "<inertia>"),
            )
        )
    mass = _floats(mass_element.get("value"), 1, f"{here} <mass value>", ())[0]
    values = {}
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        raw = inertia_element.get(key)
        if raw is None:
            raise ModelError(describe(f"{here} <inertia>", f"attribute {key}", "none"))
        values[key] = _floats(raw, 1, f"{here} <inertia {key}>", ())[0]
    local = np.array(
        [
            [values["ixx"], values["ixy"], values["ixz"]],
            [values["ixy"], values["iyy"], values["iyz"]],
            [values["ixz"], values["iyz"], values["izz"]],
        ]
    )
    frame = _origin(inertial.find("origin"), f"{here} <inertial>")
    inertia = frame.rotation @ local @ frame.rotation.T
    if mass < 0:
        raise ModelError(describe(f"{here} mass", "a mass >= 0 kg", mass, "check its sign."))
    # The inertia is checked once merged with the links fixed to this one (_merged_body): a
    # point-mass dummy link is fine on a body that has inertia of its own.
    return _Link(name, float(mass), frame.translation.copy(), inertia, has_inertial=True)


def _parse_joint(element: ET.Element, where: str) -> _UrdfJoint:
    name = element.get("name")
    if not name:
        raise ModelError(describe(f"{where} <joint>", "a name attribute", "none"))
    here = f"{where}, joint '{name}'"
    kind = element.get("type", "")
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise ModelError(describe(here, "<parent link=...> and <child link=...>", "missing"))
    if kind not in ("revolute", "continuous", "prismatic", "fixed"):
        fix = (
            "only the root link floats; inside the tree use revolute, continuous, prismatic "
            "or fixed joints."
            if kind in ("floating", "planar")
            else "use revolute, continuous, prismatic or fixed."
        )
        raise ModelError(
            describe(f"{here} type", "revolute, continuous, prismatic or fixed", kind, fix)
        )
    axis_element = element.find("axis")
    axis = _floats(
        axis_element.get("xyz") if axis_element is not None else None,
        3,
        f"{here} <axis xyz>",
        (1.0, 0.0, 0.0),
    )
    if kind != "fixed" and np.linalg.norm(axis) < 1e-12:
        raise ModelError(describe(f"{here} <axis xyz>", "a non-zero axis", axis.tolist()))
    # A fixed joint's <mimic> means nothing (talos files have them): not read.
    mimic = None if kind == "fixed" else _parse_mimic(element.find("mimic"), here)
    return _UrdfJoint(
        name,
        kind,
        str(parent.get("link")),
        str(child.get("link")),
        _origin(element.find("origin"), here),
        axis,
        mimic,
        None if kind == "fixed" else _parse_limits(element.find("limit"), kind, here),
    )


def _parse_mimic(element: ET.Element | None, here: str) -> Mimic | None:
    """A joint's ``<mimic joint=... multiplier=... offset=...>`` (URDF defaults 1 and 0)."""
    if element is None:
        return None
    master = element.get("joint")
    if not master:
        raise ModelError(
            describe(
                f"{here} <mimic>",
                "a joint attribute naming the joint it follows",
                "none",
                'e.g. <mimic joint="finger_joint1" multiplier="-1"/>.',
            )
        )
    values = [
        float(_floats(element.get(key), 1, f"{here} <mimic {key}>", (default,))[0])
        for key, default in (("multiplier", 1.0), ("offset", 0.0))
    ]
    return Mimic(master, *values)


NO_LIMIT = 1e6
"""A ``velocity`` or ``effort`` limit from this value up means none: :func:`to_urdf` writes it
for a joint without limits (urdfdom requires both attributes), and reading it back as a finite
bound would give the planning task bounds never reached but a variable scale of 2e6."""

NO_TRAVEL_LIMIT = 1e3
"""A prismatic joint whose ``lower``/``upper`` reach ``-/+`` this many metres has no travel
limit (what :func:`to_urdf` writes for one)."""


def _parse_limits(element: ET.Element | None, kind: str, here: str) -> JointLimits:
    """The ``<limit>`` of a moving joint; a missing element or attribute is unbounded."""
    if element is None:
        return JointLimits(continuous=kind == "continuous")
    values: dict[str, float] = {}
    keys = (
        ("velocity", "effort") if kind == "continuous" else ("lower", "upper", "velocity", "effort")
    )
    for key in keys:
        raw = element.get(key)
        if raw is not None:
            values[key] = float(_floats(raw, 1, f"{here} <limit {key}>", ())[0])
    for key in ("velocity", "effort"):
        if values.get(key, 0.0) < 0:
            raise ModelError(
                describe(
                    f"{here} <limit {key}>",
                    "a value >= 0",
                    values[key],
                    "give the largest magnitude, without a sign.",
                )
            )
    for key in ("velocity", "effort"):
        if values.get(key, 0.0) >= NO_LIMIT:  # what to_urdf writes for "none"
            values[key] = math.inf
    lower, upper = values.get("lower", -math.inf), values.get("upper", math.inf)
    if kind == "prismatic" and lower <= -NO_TRAVEL_LIMIT and upper >= NO_TRAVEL_LIMIT:
        lower, upper = -math.inf, math.inf
    if lower > upper:
        raise ModelError(
            describe(
                f"{here} <limit lower upper>",
                "lower <= upper",
                f"lower={lower!r}, upper={upper!r}",
                "swap the two values (or make the joint continuous to leave it unbounded).",
            )
        )
    return JointLimits(
        lower,
        upper,
        values.get("velocity", math.inf),
        values.get("effort", math.inf),
        continuous=kind == "continuous",
    )


# -- tree building ------------------------------------------------------------------------------
def _build_tree(
    links: list[_Link], joints: list[_UrdfJoint], where: str
) -> tuple[list[Body], list[Joint], list[Frame]]:
    if not links:
        raise ModelError(describe(where, "at least one <link>", "none"))
    by_name: dict[str, _Link] = {}
    for link in links:
        if link.name in by_name:
            raise ModelError(
                describe(f"{where}, link '{link.name}'", "unique link names", "a duplicate")
            )
        by_name[link.name] = link
    parent_joint: dict[str, _UrdfJoint] = {}
    children: dict[str, list[_UrdfJoint]] = {}
    for joint in joints:
        for role, link_name in (("parent", joint.parent), ("child", joint.child)):
            if link_name not in by_name:
                raise ModelError(
                    describe(
                        f"{where}, joint '{joint.name}' {role}",
                        "the name of a <link>",
                        repr(link_name),
                    )
                )
        if joint.child in parent_joint:
            raise ModelError(
                describe(
                    f"{where}, link '{joint.child}'",
                    "one parent joint (a tree)",
                    f"joints '{parent_joint[joint.child].name}' and '{joint.name}'",
                    "closed kinematic loops are not supported; remove one of the joints.",
                )
            )
        parent_joint[joint.child] = joint
        children.setdefault(joint.parent, []).append(joint)
    roots = [link.name for link in links if link.name not in parent_joint]
    if len(roots) != 1:
        raise ModelError(
            describe(
                where,
                "exactly one root link (the free-floating base)",
                f"roots {roots}" if roots else "none: the joints form a closed loop",
                "connect every link to the base." if roots else "remove one joint of the loop.",
            )
        )
    root = roots[0]

    # Depth-first preorder from the root (so q lists each arm's joints together): every link gets
    # an owner body (itself, unless attached by a fixed joint) and its placement in that body.
    owner: dict[str, str] = {}
    in_owner: dict[str, Placement] = {}
    order: list[str] = []
    body_joints: list[Joint] = []
    frames: list[Frame] = []
    stack = [root]
    while stack:
        link_name = stack.pop()
        order.append(link_name)
        joint = parent_joint.get(link_name)
        if joint is None:
            owner[link_name], in_owner[link_name] = link_name, Placement()
        else:
            placement = in_owner[joint.parent].compose(joint.placement)
            if joint.kind == "fixed":
                owner[link_name], in_owner[link_name] = owner[joint.parent], placement
                frames.append(Frame(link_name, owner[joint.parent], placement))
            else:
                owner[link_name], in_owner[link_name] = link_name, Placement()
                body_joints.append(
                    Joint(
                        joint.name,
                        "prismatic" if joint.kind == "prismatic" else "revolute",
                        owner[joint.parent],
                        link_name,
                        placement,
                        joint.axis,
                        joint.limits,
                        joint.mimic,
                    )
                )
        stack.extend(j.child for j in reversed(children.get(link_name, [])))
    unreached = [link.name for link in links if link.name not in owner]
    if unreached:
        raise ModelError(
            describe(
                where,
                "every link reachable from the root",
                unreached,
                "the joints among these links form a closed loop.",
            )
        )

    bodies = []
    for link_name in order:
        if owner[link_name] != link_name:
            continue
        bodies.append(_merged_body(link_name, order, owner, in_owner, by_name, where))
    return bodies, body_joints, frames


def _merged_body(
    body_name: str,
    order: list[str],
    owner: dict[str, str],
    in_owner: dict[str, Placement],
    by_name: dict[str, _Link],
    where: str,
) -> Body:
    """Combine a link and the links fixed to it into one rigid body (parallel-axis theorem).

    The sum is formed from the links' raw numbers, each link's inertia rotated into the body
    frame, as Pinocchio's URDF parser forms it; only the result must be a physical body.
    """
    parts = [name for name in order if owner[name] == body_name and by_name[name].has_inertial]
    mass = sum(by_name[name].mass for name in parts)
    coms = [
        in_owner[name].translation + in_owner[name].rotation @ by_name[name].com for name in parts
    ]
    com = np.zeros(3)
    if mass > 0:
        com = sum((by_name[name].mass * c for name, c in zip(parts, coms, strict=True)), com) / mass
    inertia = np.zeros((3, 3))
    for name, c in zip(parts, coms, strict=True):
        rotation, link = in_owner[name].rotation, by_name[name]
        offset = c - com
        inertia += rotation @ link.inertia @ rotation.T
        inertia += link.mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    inertia = 0.5 * (inertia + inertia.T)
    eigenvalues = np.linalg.eigvalsh(inertia)
    if eigenvalues.min() < -inertia_tolerance(mass, eigenvalues):
        fixed = [name for name in parts if name != body_name]
        merged = f" (merged with {fixed}, fixed to it)" if fixed else ""
        raise ModelError(
            describe(
                f"{where}, link '{body_name}' inertia{merged}",
                "a positive semi-definite inertia about the centre of mass (kg m^2)",
                f"eigenvalues {eigenvalues.tolist()}",
                "check ixx..izz (units kg m^2, about the CoM, in the <inertial> frame); the "
                "products of inertia must not outweigh the moments.",
            )
        )
    try:
        return Body(body_name, mass, com, inertia)
    except ModelError as error:
        raise ModelError(f"{where}: {error}") from None


# -- export -------------------------------------------------------------------------------------
def _num(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.asarray(values, dtype=float).reshape(-1))


def _inertia_attributes(inertia: np.ndarray) -> str:
    keys = {
        "ixx": (0, 0),
        "ixy": (0, 1),
        "ixz": (0, 2),
        "iyy": (1, 1),
        "iyz": (1, 2),
        "izz": (2, 2),
    }
    return " ".join(f'{key}="{float(inertia[ij])!r}"' for key, ij in keys.items())


def _origin_xml(placement: Placement) -> str:
    rpy = rotation_to_rpy(placement.rotation)
    return f'<origin xyz="{_num(placement.translation)}" rpy="{_num(rpy)}"/>'


def _urdf_kind(joint: Joint) -> str:
    continuous = joint.limits is not None and joint.limits.continuous
    return "continuous" if continuous else joint.kind


def _limit_xml(joint: Joint) -> str:
    """The ``<limit>`` of a joint: its stored limits, else wide-open ones.

    urdfdom needs ``effort`` and ``velocity`` on every moving joint and ``lower``/``upper`` on
    revolute and prismatic ones: an unbounded side is written wide open (``+-pi`` rad or
    ``+-1e3`` m, ``1e6``), as for a robot built in code.
    """
    limits = joint.limits if joint.limits is not None else JointLimits()
    wide = (repr(-math.pi), repr(math.pi)) if joint.kind == "revolute" else ("-1e3", "1e3")

    def finite(value: float, default: str) -> str:
        return repr(value) if math.isfinite(value) else default

    none = "1e6"  # NO_LIMIT, as urdfdom and a reader expect to see it
    rates = f'effort="{finite(limits.effort, none)}" velocity="{finite(limits.velocity, none)}"'
    if limits.continuous:
        return f"<limit {rates}/>"
    lower, upper = finite(limits.lower, wide[0]), finite(limits.upper, wide[1])
    return f'<limit lower="{lower}" upper="{upper}" {rates}/>'


def to_urdf(robot: FreeFloatingRobot) -> str:
    """URDF text of a robot (bodies as links, frames as massless links on fixed joints).

    Inertias are written about the CoM in link axes (``rpy = 0``), placements with ``rpy`` angles;
    floats with ``repr`` precision so that :func:`from_urdf` gives back the same robot to about
    1e-16. The base kind and end effectors go into a ``<freefloat>`` element. A joint's stored
    limits (:class:`~freefloat.models.tree.JointLimits`) are written as its ``<limit>``; a
    joint without them gets wide-open ones (urdfdom requires the element). A mimic joint is
    written with its ``<mimic>`` (the joint it follows, as given, not the end of a chain).
    """
    tree = robot.tree
    lines = ['<?xml version="1.0"?>', f'<robot name="{robot.name}">']
    if robot.source:
        lines.append(f"  <!-- {robot.source.replace('--', '-')} -->")
    planar = "true" if robot.planar else "false"
    size = f' base_size="{_num(np.array(robot.base_size))}"' if robot.base_size else ""
    lines.append(
        f'  <freefloat planar="{planar}" end_effectors="{" ".join(robot.end_effectors)}"{size}/>'
    )
    for body in tree.bodies:
        lines += [
            f'  <link name="{body.name}">',
            "    <inertial>",
            f'      <origin xyz="{_num(body.com)}" rpy="0 0 0"/>',
            f'      <mass value="{float(body.mass)!r}"/>',
            f"      <inertia {_inertia_attributes(body.inertia)}/>",
            "    </inertial>",
            "  </link>",
        ]
    for joint in tree.joints:
        lines += [
            f'  <joint name="{joint.name}" type="{_urdf_kind(joint)}">',
            f'    <parent link="{joint.parent}"/>',
            f'    <child link="{joint.child}"/>',
            f"    {_origin_xml(joint.placement)}",
            f'    <axis xyz="{_num(joint.axis)}"/>',
        ]
        lines.append(f"    {_limit_xml(joint)}")
        if joint.mimic is not None:
            m = joint.mimic
            values = f'multiplier="{m.multiplier!r}" offset="{m.offset!r}"'
            lines.append(f'    <mimic joint="{m.joint}" {values}/>')
        lines.append("  </joint>")
    for frame in tree.frames:
        lines += [
            f'  <link name="{frame.name}"/>',
            f'  <joint name="{frame.name}_fixed" type="fixed">',
            f'    <parent link="{frame.body}"/>',
            f'    <child link="{frame.name}"/>',
            f"    {_origin_xml(frame.placement)}",
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
