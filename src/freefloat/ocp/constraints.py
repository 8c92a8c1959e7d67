"""Named constraints and linkages a user declares on a phase or between phases.

One rule for the bounds of all three kinds: omitted bounds mean equality, ``function == 0``;
an inequality always says its bounds, e.g. ``(-math.inf, 0.0)`` for ``function <= 0``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.ocp.variables import Interval, _check_name, as_interval

EQUALITY = 0.0
"""The default bounds of every constraint and linkage: ``function == 0``.

One default for all three kinds, so that leaving the bounds out never turns an equality of one
kind into an inequality of another.
"""


def _check_callable(function: object, where: str, signature: str) -> None:
    if not callable(function):
        raise ProblemDefinitionError(
            describe(where, f"a callable {signature}", repr(function), "pass a function or lambda.")
        )


def _check_arity(function: Callable, n: int, where: str, signature: str) -> None:
    """Raise when ``function`` cannot be called with ``n`` positional arguments.

    Checked here rather than left to the first call on symbols, whose TypeError would be
    reported as a function that fails on CasADi symbols. Callables whose signature Python cannot
    read (builtins, CasADi Functions) are left to that call.
    """
    try:
        signature_of = inspect.signature(function)
    except (TypeError, ValueError):
        return
    try:
        signature_of.bind(*range(n))
    except TypeError:
        raise ProblemDefinitionError(
            describe(
                where,
                f"a function of {n} arguments {signature}",
                f"a function with signature {signature_of}",
                "match the arguments to the signature (a linkage that reads the phases' "
                "parameters needs parameters=True and six arguments; one that does not, four).",
            )
        ) from None


@dataclass(frozen=True)
class PathConstraint:
    """``lower <= function(t, x, u, p) <= upper`` at every collocation point.

    Omitted bounds mean equality, ``function == 0``, as for :class:`BoundaryConstraint` and
    :class:`Linkage`.

    Parameters
    ----------
    name : str
        Identifier used in messages and in the solution's multipliers.
    function : callable
        ``(t, x, u, p) -> expression`` on CasADi symbols; scalar or vector.
    bounds : float or (float, float)
        Bounds, broadcast over the components; a single number means equality. Default 0:
        ``function == 0``; write ``(-math.inf, 0.0)`` for ``function <= 0``.
    """

    name: str
    function: Callable
    bounds: Interval | float = EQUALITY

    def __post_init__(self) -> None:
        _check_name(self.name, "path constraint")
        where = f"path constraint '{self.name}'"
        _check_callable(self.function, f"{where}: function", "(t, x, u, p) -> expression")
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))


@dataclass(frozen=True)
class BoundaryConstraint:
    """``lower <= function(t0, x0, tf, xf, p) <= upper``: an event constraint of a phase.

    Omitted bounds mean equality, ``function == 0``, as for :class:`PathConstraint` and
    :class:`Linkage`.

    Parameters
    ----------
    name : str
        Identifier used in messages.
    function : callable
        ``(t0, x0, tf, xf, p) -> expression`` on CasADi symbols; scalar or vector.
    bounds : float or (float, float)
        Bounds, broadcast over the components; a single number means equality. Default 0:
        ``function == 0``.
    """

    name: str
    function: Callable
    bounds: Interval | float = EQUALITY

    def __post_init__(self) -> None:
        _check_name(self.name, "boundary constraint")
        where = f"boundary constraint '{self.name}'"
        _check_callable(self.function, f"{where}: function", "(t0, x0, tf, xf, p) -> expression")
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))


@dataclass(frozen=True)
class Linkage:
    """A constraint between the end of phase ``before`` and the start of phase ``after``.

    ``lower <= function(tf_a, xf_a, t0_b, x0_b) <= upper``, or with ``parameters=True``
    ``lower <= function(tf_a, xf_a, t0_b, x0_b, p_a, p_b) <= upper``. Omitted bounds mean
    equality, ``function == 0``, as for :class:`PathConstraint` and
    :class:`BoundaryConstraint`. Use :meth:`continuity` for the usual time and state continuity
    and :meth:`same_parameter` to give two phases one value of a static parameter.

    Parameters
    ----------
    name : str
        Identifier used in messages.
    before, after : str
        Names of the two phases.
    function : callable
        ``(tf_a, xf_a, t0_b, x0_b) -> expression`` on CasADi symbols (``a`` is ``before``,
        ``b`` is ``after``); with ``parameters=True``, ``(tf_a, xf_a, t0_b, x0_b, p_a, p_b)``.
    bounds : float or (float, float)
        Bounds, broadcast over the components; a single number means equality. Default 0:
        ``function == 0``.
    same_states : bool
        The function needs both phases to have the same number of states (as
        :meth:`continuity` does); checked when the problem is built.
    parameters : bool
        Also pass the static parameter vectors ``p_a`` and ``p_b`` of the two phases (their
        :class:`~freefloat.ocp.Parameter` s, in declaration order). Default False.
    parameter_names : (sequence of str, sequence of str), optional
        With ``parameters=True``: pass only these parameters of ``before`` and of ``after``,
        in this order, as ``p_a`` and ``p_b``; the names are checked when the problem is
        built. Default: every parameter.
    """

    name: str
    before: str
    after: str
    function: Callable
    bounds: Interval | float = EQUALITY
    same_states: bool = field(default=False, kw_only=True)
    parameters: bool = field(default=False, kw_only=True)
    parameter_names: tuple[tuple[str, ...], tuple[str, ...]] | None = field(
        default=None, kw_only=True
    )

    def __post_init__(self) -> None:
        _check_name(self.name, "linkage")
        where = f"linkage '{self.name}'"
        if not isinstance(self.parameters, bool):
            raise ProblemDefinitionError(
                describe(f"{where}: parameters", "True or False", repr(self.parameters), _PASS_P)
            )
        signature = self.signature
        _check_callable(self.function, f"{where}: function", signature)
        _check_arity(self.function, 6 if self.parameters else 4, f"{where}: function", signature)
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))
        if self.parameter_names is not None:
            object.__setattr__(self, "parameter_names", self._checked_names(where))

    @property
    def signature(self) -> str:
        """The arguments the function is called with, as text for messages."""
        return _WITH_PARAMETERS if self.parameters else _WITHOUT_PARAMETERS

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

        return cls(f"continuity_{before}_{after}", before, after, link, EQUALITY, same_states=True)

    @classmethod
    def same_parameter(
        cls, before: str, after: str, name_before: str, name_after: str | None = None
    ) -> Linkage:
        """One value for a static parameter of two phases: ``p_after[name_after] ==
        p_before[name_before]``.

        Parameters
        ----------
        before, after : str
            Names of the two phases.
        name_before : str
            Name of the :class:`~freefloat.ocp.Parameter` in ``before``.
        name_after : str, optional
            Its name in ``after``; default ``name_before``.

        Returns
        -------
        Linkage
            Called ``same_parameter_<before>_<name_before>_<after>_<name_after>``; both names
            are checked when the problem is built.

        Examples
        --------
        >>> tie = Linkage.same_parameter("climb", "cruise", "mass")
        >>> tie.name, tie.parameter_names
        ('same_parameter_climb_mass_cruise_mass', (('mass',), ('mass',)))
        """
        name_after = name_before if name_after is None else name_after

        def tie(tf_a, xf_a, t0_b, x0_b, p_a, p_b):
            return p_b - p_a

        return cls(
            f"same_parameter_{before}_{name_before}_{after}_{name_after}",
            before,
            after,
            tie,
            EQUALITY,
            parameters=True,
            parameter_names=((name_before,), (name_after,)),
        )

    def _checked_names(self, where: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """``parameter_names`` as two tuples of identifiers, given only with parameters=True."""
        where = f"{where}: parameter_names"
        if not self.parameters:
            raise ProblemDefinitionError(
                describe(where, "parameters=True", "parameters=False", _PASS_P)
            )
        names = self.parameter_names
        expected = "a pair (names in before, names in after), e.g. (['k'], ['k'])"
        if isinstance(names, str) or not isinstance(names, Sequence) or len(names) != 2:
            raise ProblemDefinitionError(
                describe(where, expected, repr(names), "give two lists of parameter names.")
            )
        pair = []
        for side in names:
            if isinstance(side, str) or not isinstance(side, Sequence):
                raise ProblemDefinitionError(
                    describe(where, expected, repr(names), "give two lists of parameter names.")
                )
            pair.append(tuple(_check_name(n, f"{where}: parameter") for n in side))
        return pair[0], pair[1]


_WITH_PARAMETERS = "(tf_a, xf_a, t0_b, x0_b, p_a, p_b)"
_WITHOUT_PARAMETERS = "(tf_a, xf_a, t0_b, x0_b)"
_PASS_P = (
    f"pass parameters=True for a function {_WITH_PARAMETERS}, or leave it out for "
    f"{_WITHOUT_PARAMETERS}."
)
