"""Named constraints and linkages a user declares on a phase or between phases."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.ocp.variables import INF, Interval, _check_name, as_interval


def _check_callable(function: object, where: str, signature: str) -> None:
    if not callable(function):
        raise ProblemDefinitionError(
            describe(where, f"a callable {signature}", repr(function), "pass a function or lambda.")
        )


@dataclass(frozen=True)
class PathConstraint:
    """``lower <= function(t, x, u, p) <= upper`` at every collocation point.

    Parameters
    ----------
    name : str
        Identifier used in messages and in the solution's multipliers.
    function : callable
        ``(t, x, u, p) -> expression`` on CasADi symbols; scalar or vector.
    bounds : float or (float, float)
        Bounds, broadcast over the components; a single number means equality.
    """

    name: str
    function: Callable
    bounds: Interval | float = (-INF, 0.0)

    def __post_init__(self) -> None:
        _check_name(self.name, "path constraint")
        where = f"path constraint '{self.name}'"
        _check_callable(self.function, f"{where}: function", "(t, x, u, p) -> expression")
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))


@dataclass(frozen=True)
class BoundaryConstraint:
    """``lower <= function(t0, x0, tf, xf, p) <= upper``: an event constraint of a phase.

    Parameters
    ----------
    name : str
        Identifier used in messages.
    function : callable
        ``(t0, x0, tf, xf, p) -> expression`` on CasADi symbols; scalar or vector.
    bounds : float or (float, float)
        Bounds, broadcast over the components; a single number means equality (default 0).
    """

    name: str
    function: Callable
    bounds: Interval | float = 0.0

    def __post_init__(self) -> None:
        _check_name(self.name, "boundary constraint")
        where = f"boundary constraint '{self.name}'"
        _check_callable(self.function, f"{where}: function", "(t0, x0, tf, xf, p) -> expression")
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))


@dataclass(frozen=True)
class Linkage:
    """A constraint between the end of phase ``before`` and the start of phase ``after``.

    ``lower <= function(tf_before, xf_before, t0_after, x0_after) <= upper``.
    Use :meth:`continuity` for the usual time and state continuity.

    Parameters
    ----------
    name : str
        Identifier used in messages.
    before, after : str
        Names of the two phases.
    function : callable
        ``(tf_a, xf_a, t0_b, x0_b) -> expression`` on CasADi symbols.
    bounds : float or (float, float)
        Default 0: equality.
    same_states : bool
        The function needs both phases to have the same number of states (as
        :meth:`continuity` does); checked when the problem is built.
    """

    name: str
    before: str
    after: str
    function: Callable
    bounds: Interval | float = 0.0
    same_states: bool = field(default=False, kw_only=True)

    def __post_init__(self) -> None:
        _check_name(self.name, "linkage")
        where = f"linkage '{self.name}'"
        _check_callable(self.function, f"{where}: function", "(tf_a, xf_a, t0_b, x0_b)")
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))

    @classmethod
    def continuity(cls, before: str, after: str, *, time: bool = True) -> Linkage:
        """Time (optional) and full-state continuity: ``x0_after = xf_before``.

        Both phases must have the same number of states; checked when the problem is built.
        """
        import casadi as ca

        def link(tf_a, xf_a, t0_b, x0_b):
            parts = [x0_b - xf_a]
            if time:
                parts.insert(0, t0_b - tf_a)
            return ca.vertcat(*parts)

        return cls(f"continuity_{before}_{after}", before, after, link, 0.0, same_states=True)
