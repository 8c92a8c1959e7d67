"""Arms from URDF files mounted on a satellite bus: the free-floating robot without a wrapper URDF.

A URDF of a manipulator describes the arm from its mounting flange outwards; its root link is
what it is bolted to. :func:`mount` bolts the root link of each arm to a :class:`Bus` (a rigid
box of given mass and inertia) at a pose in the bus frame. The base of the robot is the bus with
every arm's root link (and the links fixed to it) merged into it; each arm's joints, links and
frames follow, their names prefixed when arms share names. The bus size travels with the robot
(``robot.base_size``) so the animation draws the bus as the box it is.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from freefloat._core.errors import ModelError, describe
from freefloat.models.constructors import combine_bodies
from freefloat.models.robot import FreeFloatingRobot
from freefloat.models.spatial import rpy_to_rotation
from freefloat.models.tree import Body, Frame, Joint, Placement
from freefloat.robots.urdf import MIMIC, UrdfParts, read_urdf, urdf_parts


@dataclass(frozen=True)
class Bus:
    """The satellite bus the arms are mounted on: a rigid body, drawn as a box.

    Parameters
    ----------
    mass : float
        kg, positive.
    size : (float, float, float)
        Extents of the box along the bus frame's x, y, z axes, m; the box is centred at the bus
        frame origin. Used for drawing and for the default inertia.
    inertia : array_like, shape (3,) or (3, 3), optional
        Rotational inertia about the centre of mass in bus axes, kg m^2: the principal moments
        ``(ixx, iyy, izz)`` or the full matrix. Default: a homogeneous box of ``size``,
        ``m / 12 * (y^2 + z^2, x^2 + z^2, x^2 + y^2)``.
    com : array_like, shape (3,), optional
        Centre of mass in the bus frame, m (default the box centre).
    name : str, optional
        Name of the base body (default ``"bus"``).

    Examples
    --------
    >>> Bus(500.0, (1.2, 1.2, 1.5)).body().inertia.diagonal().round(2).tolist()
    [153.75, 153.75, 120.0]
    """

    mass: float
    size: tuple[float, float, float]
    inertia: object = None
    com: object = field(default=(0.0, 0.0, 0.0))
    name: str = "bus"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(describe("Bus name", "a non-empty string", self.name, 'e.g. "bus".'))
        mass = _numbers(self.mass, (), "Bus mass", "a positive mass in kg", "e.g. mass=500.0.")
        if not float(mass) > 0:
            raise ModelError(
                describe("Bus mass", "a positive mass in kg", self.mass, "e.g. mass=500.0.")
            )
        size = _numbers(self.size, (3,), "Bus size", "three positive extents (x, y, z) in m", "")
        if not np.all(size > 0):
            raise ModelError(
                describe(
                    "Bus size",
                    "three positive extents (x, y, z) in m",
                    self.size,
                    "e.g. size=(1.2, 1.2, 1.5).",
                )
            )
        com = _numbers(self.com, (3,), "Bus com", "a point (x, y, z) in the bus frame, m", "")
        object.__setattr__(self, "mass", float(mass))
        object.__setattr__(self, "size", (float(size[0]), float(size[1]), float(size[2])))
        object.__setattr__(self, "com", tuple(float(c) for c in com))
        object.__setattr__(self, "inertia", self._inertia())
        self.body()  # every check of a rigid body, naming the bus

    def _inertia(self) -> np.ndarray:
        if self.inertia is None:
            x, y, z = self.size
            return np.diag(self.mass / 12 * np.array([y * y + z * z, x * x + z * z, x * x + y * y]))
        try:
            value = np.array(self.inertia, dtype=float)
        except (TypeError, ValueError):
            value = np.array(np.nan)
        if value.shape == (3,) and np.all(np.isfinite(value)):
            return np.diag(value)
        if value.shape == (3, 3) and np.all(np.isfinite(value)):
            return value
        raise ModelError(
            describe(
                "Bus inertia",
                "the principal moments (ixx, iyy, izz) or a 3x3 matrix, kg m^2, about the CoM",
                self.inertia,
                "e.g. inertia=(150, 150, 120), or leave it out for a homogeneous box.",
            )
        )

    def body(self) -> Body:
        """The bus as a :class:`~freefloat.models.Body`."""
        try:
            return Body(self.name, self.mass, np.array(self.com), np.array(self.inertia))
        except ModelError as error:
            raise ModelError(f"Bus: {error}") from None


@dataclass(frozen=True)
class Arm:
    """A URDF file and where its root link is bolted to the bus.

    Parameters
    ----------
    urdf : str or Path
        The arm's ``.urdf`` file; its root link is the mounting flange (or base plate).
    position : (float, float, float), optional
        Origin of the root link frame in the bus frame, m (default the bus origin).
    rpy : (float, float, float), optional
        Orientation of the root link frame in the bus frame: roll, pitch, yaw about the bus's
        fixed x, y, z axes, rad (the URDF ``<origin rpy>`` convention). Default ``(0, 0, 0)``.
    prefix : str, optional
        Put in front of every link, joint and frame name of this arm (e.g. ``"left_"``), so that
        two copies of one URDF can share a bus. Default none.
    mimic : {"couple", "independent", "refuse"}, optional
        As in :func:`~freefloat.robots.from_urdf` (default ``"couple"``).
    """

    urdf: str | Path
    position: object = (0.0, 0.0, 0.0)
    rpy: object = (0.0, 0.0, 0.0)
    prefix: str = ""
    mimic: str = "couple"

    def __post_init__(self) -> None:
        if not isinstance(self.urdf, str | os.PathLike):
            raise ModelError(
                describe(
                    "Arm urdf",
                    "a path (str or pathlib.Path)",
                    type(self.urdf).__name__,
                    'e.g. Arm("arm.urdf").',
                )
            )
        position = _numbers(self.position, (3,), "Arm position", "a point (x, y, z), m", "")
        rpy = _numbers(self.rpy, (3,), "Arm rpy", "three angles (roll, pitch, yaw), rad", "")
        if not isinstance(self.prefix, str):
            raise ModelError(describe("Arm prefix", "a string", self.prefix, 'e.g. "left_".'))
        if self.mimic not in MIMIC:
            raise ModelError(
                describe("Arm mimic", f"one of {list(MIMIC)}", self.mimic, 'e.g. "independent".')
            )
        object.__setattr__(self, "position", tuple(float(v) for v in position))
        object.__setattr__(self, "rpy", tuple(float(v) for v in rpy))

    @property
    def placement(self) -> Placement:
        """Pose of the arm's root link frame in the bus frame."""
        return Placement(rpy_to_rotation(self.rpy), np.array(self.position))


def mount(
    bus: Bus,
    arms: Arm | Sequence[Arm],
    *,
    name: str | None = None,
    end_effectors: Sequence[str] | None = None,
) -> FreeFloatingRobot:
    """One or more arms from URDF files mounted on a satellite bus (a spatial free-floating robot).

    Parameters
    ----------
    bus : Bus
        The base: mass, inertia and size of the bus.
    arms : Arm or sequence of Arm
        Each arm's URDF file and mounting pose; joints are numbered arm by arm, in this order.
    name : str, optional
        Robot name; default ``"<robot name of the URDF>_on_<bus name>"`` for one arm,
        ``"<bus name>_<n>_arms"`` for several.
    end_effectors : sequence of str, optional
        End-effector frame names (after prefixing); default those the files list in their
        ``<freefloat end_effectors=...>``, prefixed, else none.

    Returns
    -------
    FreeFloatingRobot
        Base body ``bus.name``: the bus with each arm's root link and the links fixed to it
        merged in; each root link remains as a frame (prefixed). ``robot.base_size`` is
        ``bus.size``.

    Raises
    ------
    ModelError
        For a bad bus or arm, any URDF error (naming the file and the link or joint), arms that
        share link or joint names (the fix names ``prefix``), or a degenerate robot.

    Examples
    --------
    >>> import freefloat.robots as robots
    >>> bus = robots.Bus(500.0, (1.2, 1.2, 1.5))
    >>> arm = robots.Arm(robots.urdf_path("seed_two_link"), position=(0.6, 0, 0), prefix="a_")
    >>> robot = robots.mount(bus, arm)
    >>> robot.body_names, robot.joint_names, robot.base_size
    (('bus', 'a_link1', 'a_link2'), ('a_joint1', 'a_joint2'), (1.2, 1.2, 1.5))
    """
    if not isinstance(bus, Bus):
        raise ModelError(
            describe(
                "bus", "a freefloat.robots.Bus", type(bus).__name__, "e.g. Bus(500, (1, 1, 1))."
            )
        )
    arm_list = [arms] if isinstance(arms, Arm) else arms
    if (
        isinstance(arm_list, str | bytes | os.PathLike)
        or not isinstance(arm_list, Sequence)
        or not arm_list
        or not all(isinstance(a, Arm) for a in arm_list)
    ):
        raise ModelError(
            describe(
                "arms",
                "an Arm or a non-empty sequence of Arm",
                arms,
                'e.g. Arm("arm.urdf", position=(0.4, 0, 0.75)).',
            )
        )
    bodies: list[Body] = []
    joints: list[Joint] = []
    frames: list[Frame] = []
    pieces: list[tuple[Body, Placement]] = [(bus.body(), Placement())]
    effectors: list[str] = []
    owners: dict[str, str] = {bus.name: "the bus"}
    names: list[str] = []
    for k, arm in enumerate(arm_list):
        where, text = read_urdf(arm.urdf)
        parts = urdf_parts(text, where=where, mimic=arm.mimic)
        names.append(parts.name)
        renamed = _prefixed(parts, arm.prefix)
        label = f"arms[{k}] ({where})"
        for item in (*renamed.bodies, *renamed.frames, *renamed.joints):
            kind = "joint" if isinstance(item, Joint) else "link"
            key = f"{kind}:{item.name}" if kind == "joint" else item.name
            if key in owners:
                raise ModelError(
                    describe(
                        f"{label}, {kind} '{item.name}'",
                        "names not used by the bus or another arm",
                        f"a name also in {owners[key]}",
                        f'give the arms different prefixes, e.g. prefix="arm{k}_" (an Arm\'s '
                        "prefix, or prefix under [[robot.arms]]).",
                    )
                )
            owners[key] = label
        root, mounted = renamed.bodies[0], arm.placement
        pieces.append((root, mounted))
        frames.append(Frame(root.name, bus.name, mounted))
        for joint in renamed.joints:
            if joint.parent == root.name:
                joint = dataclasses.replace(
                    joint, parent=bus.name, placement=mounted.compose(joint.placement)
                )
            joints.append(joint)
        for frame in renamed.frames:
            if frame.body == root.name:
                frame = Frame(frame.name, bus.name, mounted.compose(frame.placement))
            frames.append(frame)
        bodies += renamed.bodies[1:]
        effectors += renamed.end_effectors
    base = combine_bodies(bus.name, pieces)
    if name is None:
        name = f"{names[0]}_on_{bus.name}" if len(names) == 1 else f"{bus.name}_{len(names)}_arms"
    try:
        return FreeFloatingRobot.from_parts(
            [base, *bodies],
            joints,
            frames,
            name=name,
            end_effectors=tuple(effectors) if end_effectors is None else tuple(end_effectors),
            source=f"{len(names)} arm(s) from URDF ({', '.join(names)}) on a {bus.mass:g} kg bus",
            base_size=bus.size,
        )
    except ModelError as error:
        raise ModelError(f"mount: {error}") from None


def _prefixed(parts: UrdfParts, prefix: str) -> UrdfParts:
    """The same parts with every body, joint and frame name prefixed."""
    if not prefix:
        return parts
    bodies = tuple(Body(prefix + b.name, b.mass, b.com, b.inertia) for b in parts.bodies)
    joints = tuple(
        dataclasses.replace(
            j,
            name=prefix + j.name,
            parent=prefix + j.parent,
            child=prefix + j.child,
            mimic=None
            if j.mimic is None
            else dataclasses.replace(j.mimic, joint=prefix + j.mimic.joint),
        )
        for j in parts.joints
    )
    frames = tuple(Frame(prefix + f.name, prefix + f.body, f.placement) for f in parts.frames)
    effectors = tuple(prefix + e for e in parts.end_effectors)
    return UrdfParts(parts.name, parts.planar, effectors, bodies, joints, frames, parts.base_size)


def _numbers(value: object, shape: tuple[int, ...], where: str, expected: str, fix: str):
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        array = np.array(np.nan)
    if (
        isinstance(value, str | bytes | bool)
        or array.shape != shape
        or not np.all(np.isfinite(array))
    ):
        raise ModelError(describe(where, expected, value, fix or None))
    return array
