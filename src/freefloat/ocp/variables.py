"""Declared variables: states, controls and static parameters, with bounds and scaling."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from freefloat._core.errors import ProblemDefinitionError, describe

Interval = tuple[float, float]
"""A closed interval ``(lower, upper)``; ``-inf`` / ``inf`` for an open side."""

INF = math.inf


def as_interval(value: object, where: str, *, default: Interval = (-INF, INF)) -> Interval:
    """Normalise a bound given as ``None``, a number (fixed value) or a pair ``(lower, upper)``.

    Raises
    ------
    ProblemDefinitionError
        When the value is not a number or a pair of numbers, is NaN, or has lower > upper.
    """
    if value is None:
        return default
    if isinstance(value, bool):
        raise ProblemDefinitionError(
            describe(where, "a number or a pair (lower, upper)", value, "give numbers, not bools.")
        )
    if isinstance(value, numbers.Real):
        pair = (float(value), float(value))
    else:
        try:
            items = list(value)  # type: ignore[call-overload]
        except TypeError:
            raise ProblemDefinitionError(
                describe(
                    where,
                    "a number or a pair (lower, upper)",
                    repr(value),
                    "write e.g. 1.0 for a fixed value or (-1.0, 2.0) for a range.",
                )
            ) from None
        if len(items) != 2 or not all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) for v in items
        ):
            raise ProblemDefinitionError(
                describe(
                    where,
                    "a pair of numbers (lower, upper)",
                    repr(value),
                    "write e.g. (-1.0, 2.0); use -math.inf or math.inf for an open side.",
                )
            )
        pair = (float(items[0]), float(items[1]))
    if math.isnan(pair[0]) or math.isnan(pair[1]):
        raise ProblemDefinitionError(
            describe(where, "numbers, not NaN", value, "use -math.inf / math.inf for no bound.")
        )
    if pair[0] == INF or pair[1] == -INF:
        raise ProblemDefinitionError(
            describe(
                where,
                "a lower bound below +inf and an upper bound above -inf",
                value,
                "give finite values; use -math.inf / math.inf only for an open side.",
            )
        )
    if pair[0] > pair[1]:
        raise ProblemDefinitionError(
            describe(
                where,
                "lower <= upper",
                f"lower={pair[0]!r} > upper={pair[1]!r}",
                "swap the two values.",
            )
        )
    return pair


def _check_name(name: object, what: str) -> str:
    if not isinstance(name, str) or not name.isidentifier():
        raise ProblemDefinitionError(
            describe(
                f"{what} name",
                "a Python identifier such as 'x' or 'theta_1'",
                repr(name),
                "use letters, digits and underscores, not starting with a digit.",
            )
        )
    return name


def _check_scale(scale: float | None, where: str) -> float | None:
    if scale is None:
        return None
    if (
        isinstance(scale, bool)
        or not isinstance(scale, numbers.Real)
        or not math.isfinite(scale)
        or scale <= 0
    ):
        raise ProblemDefinitionError(
            describe(
                f"{where}: scale",
                "a finite positive number",
                repr(scale),
                "omit it for automatic scaling.",
            )
        )
    return float(scale)


def _check_shift(shift: float | None, where: str) -> float | None:
    if shift is None:
        return None
    if isinstance(shift, bool) or not isinstance(shift, numbers.Real) or not math.isfinite(shift):
        raise ProblemDefinitionError(
            describe(
                f"{where}: shift",
                "a finite number",
                repr(shift),
                "omit it for automatic scaling.",
            )
        )
    return float(shift)


@dataclass(frozen=True)
class State:
    """A state variable of a phase.

    Parameters
    ----------
    name : str
        Identifier, unique within the phase.
    bounds : (float, float), optional
        Path bounds, applied at every discretisation point. Default: unbounded.
    initial, final : float or (float, float), optional
        Value (or range) at the phase's initial and final time. ``None`` leaves it free
        within ``bounds``.
    scale : float, optional
        Characteristic magnitude: the NLP works with ``(x - shift) / scale``. Default: from the
        bounds (see :func:`freefloat.ocp.scaling.automatic_scale`).
    shift : float, optional
        Offset of the scaled variable; default from the bounds (their midpoint when finite).
    """

    name: str
    bounds: Interval = (-INF, INF)
    initial: Interval | float | None = None
    final: Interval | float | None = None
    scale: float | None = None
    shift: float | None = None

    def __post_init__(self) -> None:
        _check_name(self.name, "state")
        where = f"state '{self.name}'"
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))
        lo, hi = self.bounds
        for end in ("initial", "final"):
            raw = getattr(self, end)
            if raw is None:
                continue
            interval = as_interval(raw, f"{where}: {end}")
            if interval[1] < lo or interval[0] > hi:
                raise ProblemDefinitionError(
                    describe(
                        f"{where}: {end}",
                        f"a value within the state bounds [{lo}, {hi}]",
                        raw,
                        "widen the bounds or change the boundary value.",
                    )
                )
            object.__setattr__(self, end, interval)
        object.__setattr__(self, "scale", _check_scale(self.scale, where))
        object.__setattr__(self, "shift", _check_shift(self.shift, where))

    @property
    def initial_interval(self) -> Interval:
        """Bounds at the initial time: ``initial`` intersected with ``bounds``."""
        return _intersect(self.bounds, self.initial)

    @property
    def final_interval(self) -> Interval:
        """Bounds at the final time: ``final`` intersected with ``bounds``."""
        return _intersect(self.bounds, self.final)


def _intersect(bounds: Interval, end: object) -> Interval:
    if end is None:
        return bounds
    lo, hi = end  # type: ignore[misc]
    return (max(bounds[0], lo), min(bounds[1], hi))


@dataclass(frozen=True)
class Control:
    """A control variable of a phase.

    Parameters
    ----------
    name : str
        Identifier, unique within the phase.
    bounds : (float, float), optional
        Bounds applied at every collocation point. Default: unbounded.
    scale, shift : float, optional
        As for :class:`State`.
    """

    name: str
    bounds: Interval = (-INF, INF)
    scale: float | None = None
    shift: float | None = None

    def __post_init__(self) -> None:
        _check_name(self.name, "control")
        where = f"control '{self.name}'"
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))
        object.__setattr__(self, "scale", _check_scale(self.scale, where))
        object.__setattr__(self, "shift", _check_shift(self.shift, where))


@dataclass(frozen=True)
class Parameter:
    """A static (time-independent) decision parameter of a phase.

    Parameters
    ----------
    name : str
        Identifier, unique within the phase.
    bounds : (float, float), optional
        Bounds; default unbounded.
    guess : float, optional
        Initial guess; default the midpoint of finite bounds, else 0 clipped into the bounds.
    scale, shift : float, optional
        As for :class:`State`.
    """

    name: str
    bounds: Interval = (-INF, INF)
    guess: float | None = None
    scale: float | None = None
    shift: float | None = None

    def __post_init__(self) -> None:
        _check_name(self.name, "parameter")
        where = f"parameter '{self.name}'"
        object.__setattr__(self, "bounds", as_interval(self.bounds, f"{where}: bounds"))
        object.__setattr__(self, "scale", _check_scale(self.scale, where))
        object.__setattr__(self, "shift", _check_shift(self.shift, where))
        if self.guess is not None:
            if (
                isinstance(self.guess, bool)
                or not isinstance(self.guess, numbers.Real)
                or not math.isfinite(self.guess)
            ):
                raise ProblemDefinitionError(
                    describe(
                        f"{where}: guess", "a finite number", repr(self.guess), "give a float."
                    )
                )
            lo, hi = self.bounds
            if not lo <= self.guess <= hi:
                raise ProblemDefinitionError(
                    describe(
                        f"{where}: guess",
                        f"a value within [{lo}, {hi}]",
                        self.guess,
                        "move the guess inside the bounds.",
                    )
                )
            object.__setattr__(self, "guess", float(self.guess))


def midpoint_guess(bounds: Interval) -> float:
    """A neutral guess inside ``bounds``: the midpoint if finite, else 0 clipped into them."""
    lo, hi = bounds
    if math.isfinite(lo) and math.isfinite(hi):
        return 0.5 * (lo + hi)
    return min(max(0.0, lo), hi)
