"""Rigid-body models and free-floating dynamics (knows nothing of optimal control).

The model objects are immutable constants (:class:`Body`, :class:`Joint`, :class:`Frame`,
:class:`KinematicTree`, :class:`FreeFloatingRobot`). The rigid-body algorithms live in small
modules (:mod:`~freefloat.models.spatial`, :mod:`~freefloat.models.kinematics`,
:mod:`~freefloat.models.momentum`, :mod:`~freefloat.models.crba`,
:mod:`~freefloat.models.dynamics`, :mod:`~freefloat.models.quaternion`), and every quantity of a
robot is one free function of :mod:`~freefloat.models.algorithms`, written once on CasADi matrix
types and therefore evaluated on numbers (``DM``) and on symbols (``SX``, ``MX``) alike.
:mod:`~freefloat.models.functions` turns each into a cached CasADi Function (``robot.functions``)
from the table of :mod:`~freefloat.models.signatures`; the robot's numeric API evaluates those
Functions and returns numpy arrays. See ``docs/models.md``.
"""

from freefloat.models.constructors import (
    DHLink,
    combine_bodies,
    from_dh,
    planar_chain,
    planar_inertia,
)
from freefloat.models.functions import RobotExpressions, RobotFunctions
from freefloat.models.quaternion import (
    normalize,
    quaternion_derivative,
    quaternion_product,
    quaternion_to_rotation,
)
from freefloat.models.robot import FreeFloatingRobot
from freefloat.models.spatial import rotation_to_rpy, rpy_to_rotation
from freefloat.models.target import TargetBody, TargetFunctions, TargetState, TargetTrajectory
from freefloat.models.tree import (
    Body,
    Frame,
    Joint,
    JointCoupling,
    JointLimits,
    KinematicTree,
    Mimic,
    Placement,
)

__all__ = [
    "Body",
    "DHLink",
    "Frame",
    "FreeFloatingRobot",
    "Joint",
    "JointCoupling",
    "JointLimits",
    "KinematicTree",
    "Mimic",
    "Placement",
    "RobotExpressions",
    "RobotFunctions",
    "TargetBody",
    "TargetFunctions",
    "TargetState",
    "TargetTrajectory",
    "combine_bodies",
    "from_dh",
    "normalize",
    "planar_chain",
    "planar_inertia",
    "quaternion_derivative",
    "quaternion_product",
    "quaternion_to_rotation",
    "rotation_to_rpy",
    "rpy_to_rotation",
]
