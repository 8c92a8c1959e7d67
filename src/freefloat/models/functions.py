"""The one place that turns the robot's algorithms into CasADi Functions.

:class:`RobotFunctions` builds each quantity of :data:`~freefloat.models.signatures.QUANTITIES`
once, on first use, as a :class:`casadi.Function` over ``SX`` symbols (common subexpressions
eliminated, outputs dense), reading its inputs from the algorithm's signature. That is what the
numeric API of :class:`~freefloat.models.robot.FreeFloatingRobot` evaluates and what a
transcription calls or ``.map(N)``-s over its collocation nodes. :class:`RobotExpressions` gives
the same algorithms bound to the robot, to call on ``DM``, ``SX`` or ``MX`` directly (to inline
them into another graph).

Dimensions (``n`` joints; ``k`` = 6 for a spatial base, 3 for a planar one) are those of
:mod:`freefloat.models.algorithms`.
"""

from __future__ import annotations

import re
from functools import partial
from typing import TYPE_CHECKING, Any

import casadi as ca

from freefloat.models import algorithms
from freefloat.models.signatures import ARGUMENTS, FRAME, QUANTITIES, Quantity

if TYPE_CHECKING:
    from freefloat.models.robot import FreeFloatingRobot

_WITH_MOMENTUM = "_with_momentum"


class RobotExpressions:
    """The algorithms of :mod:`freefloat.models.algorithms` bound to one robot.

    ``robot.expressions.<name>(*args)`` is ``algorithms.<name>(robot, *args)``: call it on
    ``DM`` (numbers, eagerly), ``SX`` or ``MX`` column vectors, e.g.
    ``robot.expressions.generalized_inertia(ca.SX.sym("q", n))``.

    Parameters
    ----------
    robot : FreeFloatingRobot
    """

    def __init__(self, robot: FreeFloatingRobot) -> None:
        self.robot = robot

    def __getattr__(self, name: str) -> Any:
        if name not in algorithms.__all__:
            raise AttributeError(f"robot expressions have no quantity {name!r}")
        return partial(getattr(algorithms, name), self.robot)

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *algorithms.__all__})


class RobotFunctions:
    """CasADi Functions of one robot, each built once on first use (``SX``, then cached).

    Every Function takes and returns dense column vectors (matrices where stated); call it on
    numbers, on ``SX``/``MX`` symbols, or ``.map(N)`` it over collocation nodes. Input names are
    those of :data:`~freefloat.models.signatures.ARGUMENTS` (``q``, ``qd``, ``tau``, ``h`` for the
    momentum, ``twist`` for the base twist, ``base_position``, ``base_attitude``, ``com``,
    ``omega0``, ``quat``).

    Attributes
    ----------
    joint_accelerations : Function
        ``(q[n], qd[n], tau[n]) -> qdd[n]``, zero total momentum.
    joint_accelerations_with_momentum : Function
        ``(q[n], qd[n], tau[n], h[k]) -> qdd[n]``, total momentum ``h = [p; L_com]`` (base axes).
    joint_accelerations_schur : Function
        ``(q[n], qd[n], tau[n]) -> qdd[n]`` by ``H* qdd = tau - c*`` (a cross-check).
    base_twist : Function
        ``(q[n], qd[n]) -> twist[k]``, base frame, zero momentum.
    base_twist_with_momentum : Function
        ``(q[n], qd[n], h[k]) -> twist[k]``.
    base_angular_velocity : Function
        ``(q[n], qd[n]) -> omega0[3]`` (planar ``[1]``, ``w_z``), base frame, rad/s; also
        ``base_angular_velocity_with_momentum``.
    base_linear_velocity : Function
        ``(q[n], qd[n]) -> v0[3]`` (planar ``[2]``): velocity of the base origin, base frame, m/s;
        also ``base_linear_velocity_with_momentum``.
    base_twist_matrix : Function
        ``(q[n]) -> B[k x n]``.
    generalized_inertia : Function
        ``(q[n]) -> H[n x n]``.
    reduced_coriolis : Function
        ``(q[n], qd[n]) -> c[n]``.
    mass_matrix : Function
        ``(q[n]) -> M[(k+n) x (k+n)]``.
    bias_forces : Function
        ``(q[n], qd[n], twist[k]) -> c[k+n]``.
    momentum : Function
        ``(q[n], qd[n], twist[k]) -> h[k]``.
    system_com : Function
        ``(q[n]) -> com[3]`` (planar ``[2]``), base frame.
    system_com_world : Function
        ``(q[n], base_position[3|2], base_attitude[4|1]) -> com[3|2]``, world frame.
    base_position : Function
        ``(q[n], base_attitude[4|1], com[3|2]) -> p0[3|2]``, world frame.
    quaternion_derivative : Function
        ``(quat[4], omega0[3]) -> quat_dot[4]``, scalar-last quaternion, ``omega0`` in the base
        frame. Spatial bases only.
    attitude_derivative : Function
        ``(base_attitude[4|1], omega0[3|1]) -> attitude_dot[4|1]``, any base.
    frame_position : callable
        ``frame_position(frame)``: ``(q[n], base_position[3|2], base_attitude[4|1]) -> p[3|2]``,
        world origin of a body or frame (see ``robot.frame_names``).
    frame_orientation : callable
        ``frame_orientation(frame)``: ``(q[n], base_attitude[4|1]) -> R[3 x 3]`` (planar: angle
        ``[1]``), world frame.
    frame_jacobian : callable
        ``frame_jacobian(frame)``: ``(q[n]) -> J[k x (k+n)]``, frame twist from
        ``[base twist; qd]``, base axes.
    generalized_jacobian : callable
        ``generalized_jacobian(frame)``: ``(q[n]) -> J[k x n]``, frame twist from ``qd`` at zero
        momentum, base axes.
    """

    def __init__(self, robot: FreeFloatingRobot) -> None:
        self.robot = robot
        self._symbols: dict[str, ca.SX] = {}
        self._cache: dict[tuple[str, str | None, bool], ca.Function] = {}

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):  # never resolve internals (copy and pickle probe for them)
            raise AttributeError(name)
        base = name.removesuffix(_WITH_MOMENTUM)
        quantity = QUANTITIES.get(base)
        with_momentum = base != name
        if quantity is None or (with_momentum and not quantity.takes_momentum):
            raise AttributeError(f"robot functions have no Function {name!r}")
        if quantity.per_frame:
            return partial(self.function, base)
        return self.function(base, with_momentum=with_momentum)

    def __dir__(self) -> list[str]:
        names = {*QUANTITIES}
        names |= {q.name + _WITH_MOMENTUM for q in QUANTITIES.values() if q.takes_momentum}
        return sorted({*super().__dir__(), *names})

    def function(
        self, name: str, frame: str | None = None, *, with_momentum: bool = False
    ) -> ca.Function:
        """The cached Function of quantity ``name`` (for ``frame`` if it is per frame).

        Parameters
        ----------
        name : str
            A key of :data:`~freefloat.models.signatures.QUANTITIES`.
        frame : str, optional
            A body or frame name; required exactly for the per-frame quantities.
        with_momentum : bool, optional
            The variant with a momentum input ``h`` (quantities that take ``momentum``).
        """
        quantity = QUANTITIES[name]
        if quantity.per_frame != (frame is not None):
            raise TypeError(f"{name}: pass a frame exactly for per-frame quantities")
        if frame is not None:
            self.robot.tree.locate(frame)  # ModelError naming the frame if it does not exist
        key = (name, frame, with_momentum)
        if key not in self._cache:
            self._cache[key] = self._build(quantity, frame, with_momentum)
        return self._cache[key]

    def _symbol(self, parameter: str) -> ca.SX:
        # One symbol per input, shared by every Function of the robot.
        if parameter not in self._symbols:
            argument = ARGUMENTS[parameter]
            self._symbols[parameter] = ca.SX.sym(argument.symbol, argument.size(self.robot))
        return self._symbols[parameter]

    def _build(self, quantity: Quantity, frame: str | None, with_momentum: bool) -> ca.Function:
        inputs = quantity.inputs(with_momentum)
        symbols = {p: self._symbol(p) for p in inputs}
        extra = {FRAME: frame} if frame is not None else {}
        output = quantity.algorithm(self.robot, **symbols, **extra)
        label = quantity.name + (_WITH_MOMENTUM if with_momentum else "")
        label = f"{self.robot.function_name}_{label}" + (f"_{frame}" if frame else "")
        return ca.Function(
            re.sub(r"[^A-Za-z0-9]+", "_", label).rstrip("_"),
            list(symbols.values()),
            [ca.densify(ca.cse(ca.SX(output)))],
            [ARGUMENTS[p].symbol for p in inputs],
            [quantity.output],
        )
