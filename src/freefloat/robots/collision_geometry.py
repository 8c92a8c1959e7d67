"""Collision shapes of a robot: from a URDF's ``<collision>`` elements, or from its link frames.

:func:`urdf_collision_bodies` reads every ``<collision>`` of every link of a URDF file and gives
one :class:`~freefloat.models.collision.CollisionBody` per element, attached to the robot frame
named after the link (``prefix`` + link name: a link fixed to its parent is merged into the
parent body but keeps its frame, so every link name is a robot frame):

* ``<sphere radius>``: a :class:`~freefloat.models.collision.Sphere` at the origin;
* ``<cylinder radius length>`` (and the ``<capsule>`` some files use): the capsule of that radius
  whose segment is the cylinder's axis, ``length`` long along the origin's ``z``. It contains the
  cylinder (conservative: the flat ends become half-spheres);
* ``<box size>``: a :class:`~freefloat.models.collision.Box` at the origin;
* ``<mesh filename scale>``: meshes are not primitives. An ASCII or binary STL file that can be
  found (``package://pkg/...`` searched for under ``package_dirs`` and the folders above the
  URDF) becomes the smallest capsule along the principal axis of its vertices that holds every
  vertex (``mesh="capsule"``, default) or the sphere about the centre of the vertices' bounding
  box that holds every vertex (``mesh="sphere"``); either contains the mesh. A mesh that cannot
  be read is left out with a warning (give ``frame_capsules`` for those links instead).

:func:`frame_capsules` builds shapes without a URDF: one capsule per link from its frame origin
(its joint) to each child joint's origin (or to each extra frame on a leaf link, e.g. an end
effector), radius given or estimated from the link's inertia.

The file is parsed with :mod:`xml.etree.ElementTree` after refusing any ``DOCTYPE`` or ``ENTITY``
declaration, as :func:`freefloat.robots.from_urdf` does.
"""

from __future__ import annotations

import math
import re
import struct
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from freefloat._core.errors import ModelError, describe
from freefloat.models.collision import Box, Capsule, CollisionBody, Shape, Sphere
from freefloat.models.robot import FreeFloatingRobot
from freefloat.models.spatial import rpy_to_rotation
from freefloat.robots.urdf import read_urdf

MESH_APPROXIMATIONS = ("capsule", "sphere")


class MeshApproximationWarning(UserWarning):
    """A mesh collision element could not be read and was left out."""


def _floats(text: str | None, count: int, where: str, default: tuple[float, ...]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        values = np.array([])
    if values.shape != (count,) or not np.all(np.isfinite(values)):
        raise ModelError(describe(where, f"{count} numbers", text, "fix the URDF attribute."))
    return values


def _positive(element: ET.Element, attribute: str, where: str) -> float:
    value = _floats(element.get(attribute), 1, f"{where} {attribute}", (math.nan,))[0]
    if not value > 0:
        raise ModelError(
            describe(f"{where} {attribute}", "a positive number (m)", element.get(attribute))
        )
    return float(value)


def _parse(path: object) -> tuple[str, ET.Element]:
    where, text = read_urdf(path)
    if re.search(r"<!\s*(DOCTYPE|ENTITY)", text, re.IGNORECASE):
        raise ModelError(
            describe(
                where,
                "a URDF without DOCTYPE or ENTITY declarations",
                "a DOCTYPE/ENTITY declaration",
                "remove the declaration (entities are never expanded).",
            )
        )
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        raise ModelError(describe(where, "well-formed XML", str(error))) from None
    return where, root


def urdf_collision_bodies(
    robot: FreeFloatingRobot,
    urdf: object,
    *,
    prefix: str = "",
    mesh: str = "capsule",
    package_dirs: Sequence[object] = (),
) -> list[CollisionBody]:
    """One collision body per ``<collision>`` element of ``urdf``, on the robot's link frames.

    Parameters
    ----------
    robot : FreeFloatingRobot
        The robot loaded from (or mounted with) this file.
    urdf : str or Path
        The URDF file.
    prefix : str
        The prefix its link names carry in ``robot`` (``Arm(prefix=...)``).
    mesh : {"capsule", "sphere"}
        How a mesh is approximated (both contain it).
    package_dirs : sequence of paths
        Where ``package://NAME/...`` is looked for (``DIR/NAME/...``); the folders above the URDF
        are searched too.

    Returns
    -------
    list of CollisionBody
        Named ``{prefix}{link}`` (``{prefix}{link}_{k}`` when a link has several elements), with
        ``frame = prefix + link``.
    """
    if mesh not in MESH_APPROXIMATIONS:
        raise ModelError(
            describe("mesh", f"one of {MESH_APPROXIMATIONS}", mesh, 'e.g. mesh="capsule".')
        )
    where, root = _parse(urdf)
    folder = Path(where).parent
    bodies: list[CollisionBody] = []
    for link in root.iter("link"):
        name = link.get("name", "")
        elements = link.findall("collision")
        frame = prefix + name
        if elements and frame not in robot.frame_names:
            raise ModelError(
                describe(
                    f"{where}: link '{name}'",
                    f"a frame of robot '{robot.name}'",
                    frame,
                    "pass the prefix the robot's link names carry (prefix=...).",
                )
            )
        for k, element in enumerate(elements):
            here = f"{where}: link '{name}' collision {k}"
            shape = _shape(element, here, folder, mesh, package_dirs)
            if shape is None:
                continue
            label = frame if len(elements) == 1 else f"{frame}_{k}"
            bodies.append(CollisionBody(label, shape, frame=frame))
    return bodies


def _shape(
    element: ET.Element,
    where: str,
    folder: Path,
    mesh: str,
    package_dirs: Sequence[object],
) -> Shape | None:
    origin = element.find("origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), 3, f"{where} origin xyz", (0,) * 3)
    rpy = _floats(None if origin is None else origin.get("rpy"), 3, f"{where} origin rpy", (0,) * 3)
    rotation = rpy_to_rotation(rpy)
    geometry = element.find("geometry")
    child = None if geometry is None else next(iter(geometry), None)
    if child is None:
        raise ModelError(describe(f"{where} geometry", "one shape element", "none"))
    tag = child.tag
    if tag == "sphere":
        return Sphere(_positive(child, "radius", where), xyz)
    if tag in ("cylinder", "capsule"):
        radius, length = _positive(child, "radius", where), _positive(child, "length", where)
        axis = rotation[:, 2] * length / 2
        return Capsule(radius, xyz - axis, xyz + axis)
    if tag == "box":
        size = _floats(child.get("size"), 3, f"{where} box size", (math.nan,) * 3)
        return Box(size, xyz, rotation)
    if tag == "mesh":
        filename = child.get("filename", "")
        scale = _floats(child.get("scale"), 3, f"{where} mesh scale", (1.0, 1.0, 1.0))
        path = _resolve(filename, folder, package_dirs)
        vertices = None if path is None else _stl_vertices(path)
        if vertices is None or len(vertices) == 0:
            warnings.warn(
                f"{where}: mesh {filename!r} could not be read as STL; left out "
                "(use frame_capsules for this link)",
                MeshApproximationWarning,
                stacklevel=3,
            )
            return None
        points = (rotation @ (vertices * scale).T).T + xyz
        return bounding_capsule(points) if mesh == "capsule" else bounding_sphere(points)
    raise ModelError(
        describe(
            f"{where} geometry",
            "a sphere, cylinder, capsule, box or mesh",
            tag,
            "use one of the URDF shapes.",
        )
    )


def _resolve(filename: str, folder: Path, package_dirs: Sequence[object]) -> Path | None:
    if filename.startswith("file://"):
        candidate = Path(filename[len("file://") :])
        return candidate if candidate.is_file() else None
    if filename.startswith("package://"):
        relative = filename[len("package://") :]
        roots = [Path(str(d)) for d in package_dirs] + list(folder.parents) + [folder]
        for root in roots:
            candidate = root / relative
            if candidate.is_file():
                return candidate
            # package://pkg/rest may live as <root>/rest when root is the package itself
            parts = Path(relative).parts
            for cut in range(1, len(parts)):
                candidate = root / Path(*parts[cut:])
                if candidate.is_file():
                    return candidate
        return None
    candidate = Path(filename)
    candidate = candidate if candidate.is_absolute() else folder / candidate
    return candidate if candidate.is_file() else None


def _stl_vertices(path: Path) -> np.ndarray | None:
    """Unique vertices (m, 3) of an ASCII or binary STL file, or None."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if len(data) >= 84:
        count = struct.unpack("<I", data[80:84])[0]
        if 84 + 50 * count == len(data):
            records = np.frombuffer(
                data[84:],
                dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                count=count,
            )
            return np.unique(records["v"].reshape(-1, 3).astype(float), axis=0)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        return None
    found = re.findall(r"vertex\s+(\S+)\s+(\S+)\s+(\S+)", text)
    if not found:
        return None
    return np.unique(np.array(found, dtype=float), axis=0)


def bounding_capsule(points: np.ndarray) -> Capsule:
    """A capsule holding every point: its axis the principal axis, through the points' mean.

    The segment spans the points' projections on the axis and the radius is their largest
    distance from it, so every point lies within the capsule's cylinder.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    centre = points.mean(axis=0)
    offsets = points - centre
    axis = np.linalg.svd(offsets, full_matrices=False)[2][0]
    along = offsets @ axis
    radial = float(np.linalg.norm(offsets - np.outer(along, axis), axis=1).max())
    radius = max(radial, 1e-6)
    # Shorten the segment by the radius at each end where the end cap still holds the points.
    lo, hi = float(along.min()), float(along.max())
    start, end = lo, hi
    for _ in range(2):
        start = _shrink(offsets, axis, along, radius, lo, hi, lower=True)
        end = _shrink(offsets, axis, along, radius, lo, hi, lower=False)
    if end < start:
        start = end = (lo + hi) / 2
        radius = float(np.linalg.norm(offsets - start * axis, axis=1).max())
    return Capsule(radius, centre + start * axis, centre + end * axis)


def _shrink(offsets, axis, along, radius, lo, hi, *, lower: bool) -> float:
    """Move a segment end inwards as far as its half-sphere cap still holds the points there."""
    candidates = np.linspace(lo, lo + radius, 21) if lower else np.linspace(hi, hi - radius, 21)
    best = lo if lower else hi
    for end in candidates:
        beyond = along < end if lower else along > end
        if not np.any(beyond):
            best = end
            continue
        dist = np.linalg.norm(offsets[beyond] - end * axis, axis=1)
        if dist.max() <= radius:
            best = end
        else:
            break
    return float(best)


def bounding_sphere(points: np.ndarray) -> Sphere:
    """The sphere about the centre of the points' bounding box that holds every point."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    radius = float(np.linalg.norm(points - centre, axis=1).max())
    return Sphere(max(radius, 1e-6), centre)


def frame_capsules(
    robot: FreeFloatingRobot, *, radius: float | dict[str, float] | None = None
) -> list[CollisionBody]:
    """Capsules along the links, from each link's frame origin to its child joints' origins.

    Parameters
    ----------
    robot : FreeFloatingRobot
    radius : float or dict of str to float, optional
        Capsule radius (m), one for all links or per body name. Default estimated per link from
        its inertia as a solid cylinder about the capsule axis, ``r = sqrt(2 I_axis / m)``,
        capped at ``0.2 L`` (a link whose mass is not rod-like would give a fat capsule), and
        ``0.1 L`` for a massless link.

    Returns
    -------
    list of CollisionBody
        For each body other than the base: one capsule per child joint (``{body}`` or
        ``{body}_{k}``), or, for a leaf, one per extra frame on it (an end effector); a leaf
        without frames gets none.
    """
    tree = robot.tree
    bodies: list[CollisionBody] = []
    for index, body in enumerate(tree.bodies):
        if index == tree.base:
            continue
        ends = [j.placement.translation for j in tree.joints if j.parent == body.name]
        if not ends:
            ends = [f.placement.translation for f in tree.frames if f.body == body.name]
        ends = [np.asarray(e, dtype=float) for e in ends if np.linalg.norm(e) > 1e-9]
        for k, end in enumerate(ends):
            length = float(np.linalg.norm(end))
            r = _link_radius(body, end, length, radius)
            label = body.name if len(ends) == 1 else f"{body.name}_{k}"
            bodies.append(CollisionBody(label, Capsule(r, (0.0, 0.0, 0.0), end), frame=body.name))
    return bodies


def _link_radius(body, end: np.ndarray, length: float, radius) -> float:
    if isinstance(radius, dict):
        if body.name in radius:
            return float(radius[body.name])
        radius = None
    if radius is not None:
        return float(radius)
    if body.mass <= 0:
        return 0.1 * length
    axis = end / length
    axial = float(axis @ np.asarray(body.inertia) @ axis)
    return min(math.sqrt(max(2 * axial / body.mass, 0.0)), 0.2 * length) or 0.1 * length


__all__ = [
    "MESH_APPROXIMATIONS",
    "MeshApproximationWarning",
    "bounding_capsule",
    "bounding_sphere",
    "frame_capsules",
    "urdf_collision_bodies",
]
