"""Robot library and URDF import/export.

>>> import freefloat.robots as robots
>>> robot = robots.seed_two_link()          # the seed paper's Table 1, planar
>>> robot.n_joints
2
>>> sorted(robots.names())
['dual_arm_satellite', 'satellite_iiwa14', 'seed_two_link', 'seed_two_link_rods']

Every library robot is also shipped as a URDF file: ``robots.urdf_path(name)`` and
``robots.from_urdf(robots.urdf_path(name))`` gives the same robot. Arms described by URDF files
are mounted on a satellite bus with ``robots.mount(robots.Bus(...), [robots.Arm(...), ...])``.
"""

from __future__ import annotations

from pathlib import Path

from freefloat._core.errors import ModelError, describe
from freefloat.models.robot import FreeFloatingRobot
from freefloat.robots.bus import Arm, Bus, mount
from freefloat.robots.library import (
    LIBRARY,
    dual_arm_satellite,
    satellite_iiwa14,
    seed_two_link,
    seed_two_link_rods,
)
from freefloat.robots.urdf import UrdfParts, from_urdf, from_urdf_string, to_urdf, urdf_parts

DATA = Path(__file__).parent / "data"


def names() -> tuple[str, ...]:
    """Names of the library robots."""
    return tuple(LIBRARY)


def get(name: str) -> FreeFloatingRobot:
    """A library robot by name (see :func:`names`)."""
    if not isinstance(name, str) or name not in LIBRARY:  # a list is unhashable: TypeError
        raise ModelError(describe("robot name", f"one of {list(LIBRARY)}", repr(name)))
    return LIBRARY[name]()


def urdf_path(name: str) -> Path:
    """Path of the shipped URDF file of a library robot."""
    if not isinstance(name, str) or name not in LIBRARY:
        raise ModelError(describe("robot name", f"one of {list(LIBRARY)}", repr(name)))
    return DATA / f"{name}.urdf"


__all__ = [
    "DATA",
    "Arm",
    "Bus",
    "UrdfParts",
    "dual_arm_satellite",
    "from_urdf",
    "from_urdf_string",
    "get",
    "mount",
    "names",
    "satellite_iiwa14",
    "seed_two_link",
    "seed_two_link_rods",
    "to_urdf",
    "urdf_parts",
    "urdf_path",
]
