"""A phase of an optimal control problem in Bolza form, and its CasADi Functions."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._core.immutable import Immutable
from freefloat.ocp.constraints import BoundaryConstraint, PathConstraint
from freefloat.ocp.guess import Guess
from freefloat.ocp.variables import (
    Control,
    Interval,
    Parameter,
    State,
    _check_name,
    as_interval,
    midpoint_guess,
)


@dataclass(frozen=True)
class PhaseFunctions:
    """CasADi Functions of a phase, built once per problem and shared by every mesh.

    Attributes
    ----------
    continuous : casadi.Function
        ``(t[1], x[nx], u[nu], p[np]) -> (xdot[nx], path[n_path], integrands[n_int])``;
        meant to be ``map``-ped over all collocation points.
    path : casadi.Function
        ``(t[1], x[nx], u[nu], p[np]) -> path[n_path]`` alone: the checks between the nodes
        evaluate the path constraints on dense samples, where the dynamics (a robot's whole
        forward dynamics) would cost far more than the constraints.
    boundary : casadi.Function
        ``(t0, x0[nx], tf, xf[nx], p[np]) -> (mayer[1], events[n_events])``.
    path_bounds : (ndarray, ndarray)
        Lower and upper bounds of each component of ``path``.
    event_bounds : (ndarray, ndarray)
        Lower and upper bounds of each component of ``events``.
    path_names, event_names : tuple of str
        Name of the constraint each component belongs to (``name[i]`` for vector constraints).
    integral_names : tuple of str
        Name of each Lagrange integrand, in order.
    """

    continuous: ca.Function
    boundary: ca.Function
    path: ca.Function
    path_bounds: tuple[np.ndarray, np.ndarray]
    event_bounds: tuple[np.ndarray, np.ndarray]
    path_names: tuple[str, ...]
    event_names: tuple[str, ...]
    integral_names: tuple[str, ...]


class Phase(Immutable):
    """One phase: variables, time span, dynamics, constraints and cost terms.

    Parameters
    ----------
    name : str
        Identifier of the phase, used in every message.
    states : sequence of State
        The state vector ``x``, in order.
    controls : sequence of Control
        The control vector ``u``, in order (may be empty).
    dynamics : callable
        ``f(t, x, u, p) -> x_dot`` on CasADi symbols (``t`` scalar, ``x``, ``u``, ``p`` column
        vectors). Return a vector or a list of ``len(states)`` expressions.
    t0, tf : float or (float, float)
        Initial and final time, fixed (a number) or free within bounds (a pair).
    parameters : sequence of Parameter, optional
        Static decision parameters ``p``.
    path_constraints : sequence of PathConstraint, optional
    boundary_constraints : sequence of BoundaryConstraint, optional
        Event constraints on ``(t0, x0, tf, xf, p)``.
    lagrange : callable or mapping of str to callable, optional
        Running cost(s) ``L(t, x, u, p)``, integrated over the phase. A mapping names several
        integrands (each is reported separately in the solution); a single callable is named
        ``"lagrange"``.
    mayer : callable, optional
        Terminal cost ``M(t0, x0, tf, xf, p)``.
    guess : Guess, optional
        Initial guess; default: states linear from their initial to their final value (or the
        middle of their bounds), controls in the middle of their bounds.

    Raises
    ------
    ProblemDefinitionError
        On any inconsistency, naming the phase and the variable: duplicate names, bounds,
        wrong dynamics size, functions that fail on symbols, NaN or inf at the guess.
    """

    def __init__(
        self,
        name: str,
        *,
        states: Sequence[State],
        controls: Sequence[Control] = (),
        dynamics: Callable,
        t0: float | Interval,
        tf: float | Interval,
        parameters: Sequence[Parameter] = (),
        path_constraints: Sequence[PathConstraint] = (),
        boundary_constraints: Sequence[BoundaryConstraint] = (),
        lagrange: Callable | Mapping[str, Callable] | None = None,
        mayer: Callable | None = None,
        guess: Guess | None = None,
    ) -> None:
        self.name = _check_name(name, "phase")
        self.states = _typed_tuple(states, State, f"phase '{name}': states")
        self.controls = _typed_tuple(controls, Control, f"phase '{name}': controls")
        self.parameters = _typed_tuple(parameters, Parameter, f"phase '{name}': parameters")
        self.path_constraints = _typed_tuple(
            path_constraints, PathConstraint, f"phase '{name}': path_constraints"
        )
        self.boundary_constraints = _typed_tuple(
            boundary_constraints, BoundaryConstraint, f"phase '{name}': boundary_constraints"
        )
        if not self.states:
            raise ProblemDefinitionError(
                describe(
                    f"phase '{name}': states",
                    "at least one State",
                    "none",
                    "declare the state vector, e.g. states=[State('x')].",
                )
            )
        self._check_unique_names()
        if not callable(dynamics):
            raise ProblemDefinitionError(
                describe(
                    f"phase '{name}': dynamics",
                    "a callable f(t, x, u, p) -> x_dot",
                    repr(dynamics),
                    "pass a function.",
                )
            )
        self.dynamics = dynamics
        self.t0 = as_interval(t0, f"phase '{name}': t0")
        self.tf = as_interval(tf, f"phase '{name}': tf")
        if self.tf[1] <= self.t0[0]:
            raise ProblemDefinitionError(
                describe(
                    f"phase '{name}': tf",
                    f"an upper bound greater than the lower bound of t0 ({self.t0[0]})",
                    self.tf,
                    "make the phase end after it starts.",
                )
            )
        self.lagrange = _named_integrands(lagrange, name)
        if mayer is not None and not callable(mayer):
            raise ProblemDefinitionError(
                describe(
                    f"phase '{name}': mayer",
                    "a callable M(t0, x0, tf, xf, p)",
                    repr(mayer),
                    "pass a function or None.",
                )
            )
        self.mayer = mayer
        if guess is not None and not isinstance(guess, Guess):
            raise ProblemDefinitionError(
                describe(
                    f"phase '{name}': guess",
                    "a freefloat.Guess",
                    type(guess).__name__,
                    "build it with Guess(time=..., states=...).",
                )
            )
        self.guess = self._complete_guess(guess)
        # Build the Functions now, so every mistake surfaces when the phase is declared.
        self.functions  # noqa: B018
        self._check_at_guess()
        self._seal()

    # -- sizes -------------------------------------------------------------------------------

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def n_controls(self) -> int:
        """Number of controls."""
        return len(self.controls)

    @property
    def n_parameters(self) -> int:
        """Number of static parameters."""
        return len(self.parameters)

    @property
    def free_t0(self) -> bool:
        """True when ``t0`` is a decision variable."""
        return self.t0[0] < self.t0[1]

    @property
    def free_tf(self) -> bool:
        """True when ``tf`` is a decision variable."""
        return self.tf[0] < self.tf[1]

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states, in order."""
        return tuple(s.name for s in self.states)

    @property
    def control_names(self) -> tuple[str, ...]:
        """Names of the controls, in order."""
        return tuple(c.name for c in self.controls)

    # -- functions ---------------------------------------------------------------------------

    @cached_property
    def functions(self) -> PhaseFunctions:
        """The phase's CasADi Functions (built once, independent of any mesh)."""
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", self.n_states)
        u = ca.SX.sym("u", self.n_controls)
        p = ca.SX.sym("p", self.n_parameters)
        where = f"phase '{self.name}'"
        xdot = _call(self.dynamics, (t, x, u, p), f"{where}: dynamics")
        if xdot.numel() != self.n_states:
            raise ProblemDefinitionError(
                describe(
                    f"{where}: dynamics",
                    f"{self.n_states} derivatives (one per state: {', '.join(self.state_names)})",
                    f"{xdot.numel()} values",
                    "return one expression per state, in the order of `states`.",
                )
            )
        path, path_lo, path_hi, path_names = [], [], [], []
        for constraint in self.path_constraints:
            value = _call(
                constraint.function, (t, x, u, p), f"{where}: path constraint '{constraint.name}'"
            )
            path.append(value)
            _extend_bounds(constraint.name, constraint.bounds, value, path_lo, path_hi, path_names)
        integrands = [
            _scalar(
                _call(fn, (t, x, u, p), f"{where}: lagrange '{key}'"),
                f"{where}: lagrange '{key}'",
            )
            for key, fn in self.lagrange.items()
        ]
        continuous = ca.Function(
            f"{self.name}_continuous",
            [t, x, u, p],
            [xdot, ca.vertcat(*path) if path else ca.SX(0, 1), ca.vertcat(*integrands)]
            if integrands
            else [xdot, ca.vertcat(*path) if path else ca.SX(0, 1), ca.SX(0, 1)],
            ["t", "x", "u", "p"],
            ["xdot", "path", "integrands"],
        )
        path_only = ca.Function(
            f"{self.name}_path",
            [t, x, u, p],
            [ca.vertcat(*path) if path else ca.SX(0, 1)],
            ["t", "x", "u", "p"],
            ["path"],
        )
        t0, tf = ca.SX.sym("t0"), ca.SX.sym("tf")
        x0, xf = ca.SX.sym("x0", self.n_states), ca.SX.sym("xf", self.n_states)
        args = (t0, x0, tf, xf, p)
        mayer = (
            _scalar(_call(self.mayer, args, f"{where}: mayer"), f"{where}: mayer")
            if self.mayer is not None
            else ca.SX(0)
        )
        events, event_lo, event_hi, event_names = [], [], [], []
        for constraint in self.boundary_constraints:
            value = _call(
                constraint.function, args, f"{where}: boundary constraint '{constraint.name}'"
            )
            events.append(value)
            _extend_bounds(
                constraint.name, constraint.bounds, value, event_lo, event_hi, event_names
            )
        boundary = ca.Function(
            f"{self.name}_boundary",
            [t0, x0, tf, xf, p],
            [mayer, ca.vertcat(*events) if events else ca.SX(0, 1)],
            ["t0", "x0", "tf", "xf", "p"],
            ["mayer", "events"],
        )
        return PhaseFunctions(
            continuous=continuous,
            boundary=boundary,
            path=path_only,
            path_bounds=(np.array(path_lo, dtype=float), np.array(path_hi, dtype=float)),
            event_bounds=(np.array(event_lo, dtype=float), np.array(event_hi, dtype=float)),
            path_names=tuple(path_names),
            event_names=tuple(event_names),
            integral_names=tuple(self.lagrange),
        )

    # -- guess -------------------------------------------------------------------------------

    def _complete_guess(self, guess: Guess | None) -> Guess:
        where = f"phase '{self.name}': guess"
        if guess is None:
            t0 = _time_guess(self.t0, where, "t0")
            tf = _time_guess(self.tf, where, "tf")
            first = [_end_guess(s.initial_interval, s.bounds) for s in self.states]
            last = [_end_guess(s.final_interval, s.bounds) for s in self.states]
            if tf <= t0:
                # Overlapping time ranges whose midpoints cross: start as early as allowed and
                # end inside the tf range after that start (tf's upper bound exceeds t0's lower).
                t0 = self.t0[0]
                tf = 0.5 * (max(self.tf[0], t0) + self.tf[1])
            guess = Guess(time=[t0, tf], states=[first, last])
        if guess.states.shape[1] != self.n_states:
            raise ProblemDefinitionError(
                describe(
                    f"{where}: states",
                    f"{self.n_states} columns ({', '.join(self.state_names)})",
                    f"{guess.states.shape[1]} columns",
                    "give one column per state, in the order of `states`.",
                )
            )
        controls = guess.controls
        if controls is None:
            controls = np.tile(
                [midpoint_guess(c.bounds) for c in self.controls], (guess.time.size, 1)
            ).reshape(guess.time.size, self.n_controls)
        elif controls.shape[1] != self.n_controls:
            raise ProblemDefinitionError(
                describe(
                    f"{where}: controls",
                    f"{self.n_controls} columns ({', '.join(self.control_names)})",
                    f"{controls.shape[1]} columns",
                    "give one column per control, in the order of `controls`.",
                )
            )
        parameters = guess.parameters
        if parameters is None:
            parameters = np.array(
                [
                    p.guess if p.guess is not None else midpoint_guess(p.bounds)
                    for p in self.parameters
                ]
            )
        elif parameters.shape != (self.n_parameters,):
            raise ProblemDefinitionError(
                describe(
                    f"{where}: parameters",
                    f"{self.n_parameters} values",
                    f"shape {parameters.shape}",
                    "give one value per parameter.",
                )
            )
        for name, bounds, value in (
            ("t0", self.t0, guess.time[0]),
            ("tf", self.tf, guess.time[-1]),
        ):
            if (
                not bounds[0] - 1e-12 * max(1.0, abs(value))
                <= value
                <= bounds[1] + 1e-12 * max(1.0, abs(value))
            ):
                raise ProblemDefinitionError(
                    describe(
                        f"{where}: time",
                        f"{name} within {bounds}",
                        float(value),
                        f"make the guess's {'first' if name == 't0' else 'last'} time a valid "
                        f"{name}.",
                    )
                )
        return Guess(guess.time, guess.states, controls, parameters)

    def _check_at_guess(self) -> None:
        """Evaluate every function at the guess points: NaN or inf is a definition error."""
        g = self.guess
        f = self.functions
        assert g.controls is not None and g.parameters is not None
        n = g.time.size
        xdot, path, integrands = f.continuous.map(n)(
            g.time[None, :], g.states.T, g.controls.T, g.parameters
        )
        outputs = {
            "dynamics": (np.asarray(xdot), self.state_names),
            "path constraint": (np.asarray(path), f.path_names),
            "lagrange": (np.asarray(integrands), f.integral_names),
        }
        for what, (values, names) in outputs.items():
            bad = ~np.isfinite(values)
            if bad.any():
                row, col = np.argwhere(bad)[0]
                raise ProblemDefinitionError(
                    describe(
                        f"phase '{self.name}': {what} '{names[row]}' at guess time "
                        f"t={g.time[col]:g}",
                        "a finite value",
                        float(values[row, col]),
                        "check the expression for division by zero, log or sqrt of a "
                        "non-positive value, or change the guess.",
                    )
                )

    def _check_unique_names(self) -> None:
        seen: dict[str, str] = {}
        groups = (
            ("state", self.states),
            ("control", self.controls),
            ("parameter", self.parameters),
            ("path constraint", self.path_constraints),
            ("boundary constraint", self.boundary_constraints),
        )
        for kind, items in groups:
            for item in items:
                key = (
                    item.name
                    if kind in ("state", "control", "parameter")
                    else f"{kind}:{item.name}"
                )
                if key in seen:
                    raise ProblemDefinitionError(
                        describe(
                            f"phase '{self.name}': {kind} '{item.name}'",
                            "a name not used before in this phase",
                            f"a duplicate of a {seen[key]}",
                            "rename one of them.",
                        )
                    )
                seen[key] = kind

    def __repr__(self) -> str:
        return (
            f"Phase({self.name!r}, states={list(self.state_names)}, "
            f"controls={list(self.control_names)}, t0={self.t0}, tf={self.tf})"
        )


def _typed_tuple(items: object, kind: type, where: str) -> tuple:
    if isinstance(items, kind):
        items = (items,)
    try:
        result = tuple(items)  # type: ignore[arg-type]
    except TypeError:
        raise ProblemDefinitionError(
            describe(where, f"a sequence of {kind.__name__}", items, "wrap it in a list.")
        ) from None
    for item in result:
        if not isinstance(item, kind):
            raise ProblemDefinitionError(
                describe(
                    where,
                    f"{kind.__name__} objects",
                    f"a {type(item).__name__} ({item!r})",
                    f"declare each entry as {kind.__name__}(name, ...).",
                )
            )
    return result


def _named_integrands(lagrange: object, phase: str) -> dict[str, Callable]:
    if lagrange is None:
        return {}
    if callable(lagrange):
        return {"lagrange": lagrange}
    if isinstance(lagrange, Mapping):
        result = {}
        for key, fn in lagrange.items():
            _check_name(key, f"phase '{phase}': lagrange integrand")
            if not callable(fn):
                raise ProblemDefinitionError(
                    describe(
                        f"phase '{phase}': lagrange '{key}'",
                        "a callable L(t, x, u, p)",
                        repr(fn),
                        "pass a function.",
                    )
                )
            result[key] = fn
        return result
    raise ProblemDefinitionError(
        describe(
            f"phase '{phase}': lagrange",
            "a callable or a mapping of names to callables",
            repr(lagrange),
            "pass L(t, x, u, p) or {'name': L, ...}.",
        )
    )


def _call(function: Callable, args: tuple, where: str) -> ca.SX:
    try:
        value = function(*args)
    except ProblemDefinitionError:
        raise
    except Exception as error:  # any failure inside user code on symbols
        raise ProblemDefinitionError(
            describe(
                where,
                "a function that accepts CasADi symbols",
                f"{type(error).__name__}: {error}",
                "use casadi or numpy operations (ca.sin, ca.if_else...) instead of math.* "
                "and Python `if` on variables.",
            )
        ) from error
    try:
        if isinstance(value, list | tuple):
            return ca.vertcat(*[ca.SX(v) if not isinstance(v, ca.SX) else v for v in value])
        if isinstance(value, np.ndarray):
            return ca.vertcat(*[ca.SX(v) if not isinstance(v, ca.SX) else v for v in value.ravel()])
        result = ca.SX(value)
    except Exception:
        raise ProblemDefinitionError(
            describe(
                where,
                "a CasADi expression, a number, or a list of them",
                type(value).__name__,
                "return expressions built from the arguments.",
            )
        ) from None
    result = ca.vec(result)
    if _has_nan_constant(result, args):
        raise ProblemDefinitionError(
            describe(
                where,
                "an expression of the CasADi arguments",
                "an expression containing a NaN constant (CasADi turns a symbol passed to "
                "math.sin, math.sqrt, float() and other math.* functions into NaN)",
                "use casadi or numpy functions (ca.sin, np.sqrt...) on the arguments.",
            )
        )
    return result


def _has_nan_constant(expression: ca.SX, args: tuple) -> bool:
    """True when the expression graph holds a NaN constant.

    CasADi 3.8 converts an SX symbol to ``nan`` when Python asks for a float, so
    ``math.sin(x)`` silently becomes the constant NaN; no valid model contains one.
    """
    inputs = [a for a in args if isinstance(a, ca.SX)]
    function = ca.Function("nan_probe", inputs, [expression], {"allow_free": True})
    return any(
        function.instruction_id(k) == ca.OP_CONST and math.isnan(function.instruction_constant(k))
        for k in range(function.n_instructions())
    )


def _scalar(value: ca.SX, where: str) -> ca.SX:
    if value.numel() != 1:
        raise ProblemDefinitionError(
            describe(where, "a scalar expression", f"{value.numel()} values", "return one value.")
        )
    return value


def _extend_bounds(name, bounds, value, lower, upper, names) -> None:
    n = value.numel()
    lower.extend([bounds[0]] * n)
    upper.extend([bounds[1]] * n)
    names.extend([name] if n == 1 else [f"{name}[{i}]" for i in range(n)])


def _time_guess(bounds: Interval, where: str, which: str) -> float:
    lo, hi = bounds
    if lo == hi:
        return lo
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    raise ProblemDefinitionError(
        describe(
            where,
            f"a guess for the free {which}, whose bounds {bounds} are not both finite",
            "no guess",
            f"give finite bounds for {which} or a Guess(time=[...], ...).",
        )
    )


def _end_guess(end: Interval, bounds: Interval) -> float:
    lo, hi = end
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    return midpoint_guess(bounds) if (lo, hi) == bounds else midpoint_guess(end)
