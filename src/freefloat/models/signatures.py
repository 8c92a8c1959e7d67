"""What each robot quantity takes and returns: the one table the Functions and the numeric API read.

An algorithm of :mod:`freefloat.models.algorithms` declares its inputs by its parameter names; each
name is an :class:`Argument` of :data:`ARGUMENTS` (its size, its meaning, its default in the
numeric API, its input name in the CasADi Function). :data:`QUANTITIES` adds what the signature
cannot say: the output's name and whether it is a vector or a matrix. Two parameters are special:

* ``frame`` (a body or frame name, right after ``q``) makes a per-frame quantity: one Function per
  frame, ``robot.functions.<name>(frame)``;
* ``momentum=None`` makes two Functions: ``<name>`` at zero momentum and ``<name>_with_momentum``
  with one more input ``h`` (``[p; L_com]``, base axes).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import casadi as ca
import numpy as np

from freefloat._core.errors import ModelError, describe
from freefloat.models import algorithms
from freefloat.models.spatial import AnyExpr

if TYPE_CHECKING:
    from freefloat.models.robot import FreeFloatingRobot

Shape = Literal["vector", "matrix", "rotation"]  # rotation: a matrix, or an angle if planar
MOMENTUM = "momentum"
FRAME = "frame"


@dataclass(frozen=True)
class Argument:
    """One input of the robot's quantities.

    Attributes
    ----------
    symbol : str
        Its name as an input of the CasADi Functions.
    size : callable
        ``size(robot)``: its length.
    what : (str, str)
        What it holds, for error messages: spatial robot, planar robot.
    default : callable or None
        ``default(robot)``: the value the numeric API uses for ``None``; ``None`` when required.
    """

    symbol: str
    size: Callable[[FreeFloatingRobot], int]
    what: tuple[str, str]
    default: Callable[[FreeFloatingRobot], np.ndarray] | None = None

    def check(self, robot: FreeFloatingRobot, value: object, name: str) -> np.ndarray:
        """``value`` as a float array of shape ``(size,)``, or a ModelError naming ``name``."""
        if value is None and self.default is not None:
            return self.default(robot)
        size, what = self.size(robot), self.what[robot.planar]
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ModelError(describe(name, f"{size} numbers ({what})", value)) from None
        if array.ndim > 1 and array.size == size and max(array.shape) == size:
            array = array.reshape(size)
        if array.shape != (size,):
            raise ModelError(
                describe(
                    name,
                    f"an array of shape ({size},): {what}",
                    f"shape {array.shape}",
                    f"pass one value per entry; robot '{robot.name}' has {robot.n_joints} joints "
                    f"{list(robot.joint_names)}.",
                )
            )
        if not np.all(np.isfinite(array)):
            raise ModelError(describe(name, "finite numbers", array.tolist()))
        return array


def _origin(robot: FreeFloatingRobot) -> np.ndarray:
    return np.zeros(robot.position_dim)


def _identity(robot: FreeFloatingRobot) -> np.ndarray:
    return np.array([0.0]) if robot.planar else np.array([0.0, 0.0, 0.0, 1.0])


_PER_JOINT = ("one entry per joint", "one entry per joint")
_TWIST = ("[v0 (3), w0 (3)] in the base frame", "[v_x, v_y, w_z]")
_ACCELERATION = ("[a0 (3), alpha0 (3)] in the base frame", "[a_x, a_y, alpha_z]")
_MOMENTUM = ("[p (3), L_com (3)] in base axes", "[p_x, p_y, L_z] in base axes")
_WORLD_MOMENTUM = ("[p (3), L_com (3)] in world axes", "[p_x, p_y, L_z] in world axes")
_QUATERNION = "a quaternion [e_x, e_y, e_z, n]"
_ATTITUDE = (_QUATERNION, "the base angle about z, rad")
_OMEGA = ("base angular velocity", "base angular velocity")
_POSITION = ("a world-frame position, m", "a world-frame position, m")

# Keyed by the parameter name of the algorithms, which is also the numeric API's argument name.
ARGUMENTS: dict[str, Argument] = {
    "q": Argument("q", lambda r: r.n_joints, _PER_JOINT),
    "qd": Argument("qd", lambda r: r.n_joints, _PER_JOINT),
    "qdd": Argument("qdd", lambda r: r.n_joints, _PER_JOINT),
    "tau": Argument("tau", lambda r: r.n_joints, _PER_JOINT),
    MOMENTUM: Argument("h", lambda r: r.twist_dim, _MOMENTUM),
    "world_momentum": Argument("h_world", lambda r: r.twist_dim, _WORLD_MOMENTUM),
    "base_twist": Argument("twist", lambda r: r.twist_dim, _TWIST),
    "base_acceleration": Argument("base_acceleration", lambda r: r.twist_dim, _ACCELERATION),
    "base_position": Argument("base_position", lambda r: r.position_dim, _POSITION, _origin),
    "com": Argument("com", lambda r: r.position_dim, _POSITION, _origin),
    "base_attitude": Argument("base_attitude", lambda r: r.attitude_dim, _ATTITUDE, _identity),
    "omega0": Argument("omega0", lambda r: 1 if r.planar else 3, _OMEGA),
    "quat": Argument("quat", lambda r: 4, (_QUATERNION, _QUATERNION)),
}


@dataclass(frozen=True)
class Quantity:
    """An algorithm and what its Function returns.

    Attributes
    ----------
    algorithm : callable
        ``algorithm(robot, *inputs)`` of :mod:`freefloat.models.algorithms`.
    output : str
        Name of the Function's one output.
    shape : {"vector", "matrix", "rotation"}
        How the numeric API returns it: a 1-D array, a 2-D array, or a 2-D rotation for a spatial
        base and a 1-D angle for a planar one.
    parameters : tuple of str
        The algorithm's parameters after ``robot``, read from its signature.
    """

    algorithm: Callable[..., AnyExpr]
    output: str
    shape: Shape = "vector"
    parameters: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        names = tuple(inspect.signature(self.algorithm).parameters)[1:]
        unknown = [p for p in names if p not in ARGUMENTS and p != FRAME]
        assert not unknown, f"{self.algorithm.__name__}: no Argument for {unknown}"
        object.__setattr__(self, "parameters", names)

    @property
    def name(self) -> str:
        return self.algorithm.__name__

    @property
    def per_frame(self) -> bool:
        """One Function per frame (the algorithm takes ``frame``)."""
        return FRAME in self.parameters

    @property
    def takes_momentum(self) -> bool:
        """Also a ``<name>_with_momentum`` Function (the algorithm takes ``momentum``)."""
        return MOMENTUM in self.parameters

    def inputs(self, with_momentum: bool = False) -> tuple[str, ...]:
        """The Function's inputs, as parameter names (keys of :data:`ARGUMENTS`)."""
        return tuple(p for p in self.parameters if p != FRAME and (with_momentum or p != MOMENTUM))

    def to_numpy(self, value: ca.DM, planar: bool) -> np.ndarray:
        """A Function output (``DM``) as the numeric API returns it."""
        array = np.array(value.full(), dtype=float)
        matrix = self.shape == "matrix" or (self.shape == "rotation" and not planar)
        return array if matrix else array.reshape(-1)


QUANTITIES: dict[str, Quantity] = {
    q.name: q
    for q in (
        Quantity(algorithms.joint_accelerations, "qdd"),
        Quantity(algorithms.joint_accelerations_schur, "qdd"),
        Quantity(algorithms.generalized_inertia, "H", "matrix"),
        Quantity(algorithms.reduced_coriolis, "c"),
        Quantity(algorithms.mass_matrix, "M", "matrix"),
        Quantity(algorithms.bias_forces, "c"),
        Quantity(algorithms.inverse_dynamics, "f"),
        Quantity(algorithms.base_twist, "twist"),
        Quantity(algorithms.base_angular_velocity, "omega0"),
        Quantity(algorithms.base_linear_velocity, "v0"),
        Quantity(algorithms.base_twist_matrix, "B", "matrix"),
        Quantity(algorithms.momentum, "h"),
        Quantity(algorithms.momentum_world, "h_world"),
        Quantity(algorithms.base_momentum, "h"),
        Quantity(algorithms.system_com, "com"),
        Quantity(algorithms.system_com_world, "com"),
        Quantity(algorithms.base_position, "p0"),
        Quantity(algorithms.quaternion_derivative, "quat_dot"),
        Quantity(algorithms.attitude_derivative, "attitude_dot"),
        Quantity(algorithms.frame_position, "p"),
        Quantity(algorithms.frame_orientation, "R", "rotation"),
        Quantity(algorithms.frame_jacobian, "J", "matrix"),
        Quantity(algorithms.generalized_jacobian, "J", "matrix"),
    )
}
