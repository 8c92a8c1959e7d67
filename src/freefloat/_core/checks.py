"""Checks of one user-given value: an int in a range, a positive number, a flag.

Each check returns the value it accepted and otherwise raises ``error`` (by default
:class:`~freefloat._core.errors.ProblemDefinitionError`; the config readers pass
:class:`~freefloat._core.errors.ConfigError`) with a message built by :func:`failure`, so that
the same mistake reads the same wherever it is made: in a dataclass option, a config file key or
a sweep file key.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TypeGuard

import numpy as np

from freefloat._core.errors import (
    ConfigError,
    FreefloatError,
    ProblemDefinitionError,
    describe,
    excerpt,
    shorten,
)

ErrorClass = type[FreefloatError]


def failure(
    where: str,
    expected: str,
    given: object,
    fix: str | None = None,
    error: ErrorClass = ProblemDefinitionError,
) -> FreefloatError:
    """The exception for a wrong value, its message built by :func:`describe`.

    The value is shown as :func:`shown` writes it.

    Parameters
    ----------
    where : str
        The parameter or ``file:key`` at fault.
    expected : str
        What would have been valid.
    given : object
        The value, or a placeholder describing it.
    fix : str, optional
        How to correct it.
    error : type
        The exception class to build.
    """
    return error(describe(where, expected, shown(given), fix))


def shown(given: object) -> str:
    """How a message shows a given value.

    A string starting with ``<`` (``"<missing>"``, ``"<3 x 4 = 12 points>"``) is a placeholder
    that describes the value and is shown as written; anything else is shown as a bounded
    ``repr``, so that the string ``"3"`` is not mistaken for the integer 3.
    """
    return given if isinstance(given, str) and given.startswith("<") else excerpt(given)


def is_int(value: object, *, numpy: bool = False) -> TypeGuard[int | np.integer]:
    """True for an ``int`` (and with ``numpy`` a NumPy integer), never for a bool."""
    kinds = (int, np.integer) if numpy else (int,)
    return isinstance(value, kinds) and not isinstance(value, bool)


def is_number(value: object) -> TypeGuard[int | float]:
    """True for an ``int`` or ``float``, never for a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def as_float(value: int | float) -> float:
    """``float(value)``, with an int beyond the float range read as signed infinity."""
    try:
        return float(value)
    except OverflowError:  # an int of 309 digits or more
        return math.inf if value > 0 else -math.inf


def int_range(low: int | None, high: int | None) -> str:
    """``" in [low, high]"``, ``" >= low"``, ``" <= high"`` or ``""``: a range in words."""
    if low is not None and high is not None:
        return f" in [{low}, {high}]"
    if low is not None:
        return f" >= {low}"
    if high is not None:
        return f" <= {high}"
    return ""


def check_int(
    value: object,
    where: str,
    low: int | None = None,
    high: int | None = None,
    example: object = None,
    *,
    noun: str = "an int",
    expected: str | None = None,
    fix: str | None = None,
    given: object = None,
    numpy: bool = False,
    error: ErrorClass = ProblemDefinitionError,
) -> int:
    """``value`` as an ``int`` in ``[low, high]`` (an open side where None), or raise.

    Parameters
    ----------
    value : object
        What was given.
    where : str
        The parameter or ``file:key``.
    low, high : int, optional
        The closed range.
    example : object, optional
        A valid value: the fix reads ``e.g. {example}.`` unless ``fix`` is given.
    noun : str
        How the message names an integer (``"an integer"`` in config files).
    expected : str, optional
        The whole expectation, in place of ``noun`` and the range.
    fix : str, optional
        How to correct it.
    given : object, optional
        A placeholder shown in place of the value (e.g. ``"<missing>"``).
    numpy : bool
        Accept NumPy integers too.
    error : type
        The exception class raised.
    """
    if is_int(value, numpy=numpy):
        number = int(value)
        if (low is None or low <= number) and (high is None or number <= high):
            return number
    if fix is None and example is not None:
        fix = f"e.g. {example}."
    shown_value = value if given is None else given
    raise failure(where, expected or noun + int_range(low, high), shown_value, fix, error)


def check_positive(
    value: object,
    where: str,
    upper: float = math.inf,
    *,
    include_upper: bool = False,
    expected: str | None = None,
    fix: str | None = None,
    error: ErrorClass = ProblemDefinitionError,
) -> float:
    """``value`` as a float in ``(0, upper)`` (``(0, upper]`` with ``include_upper``), or raise.

    An int too large for a float counts as infinity; NaN is never inside.

    Parameters
    ----------
    value : object
        What was given: an int or a float (not a bool).
    where : str
        The parameter or ``file:key``.
    upper : float
        The upper end of the range.
    include_upper : bool
        Accept ``upper`` itself (``math.inf`` for seconds that may be unlimited).
    expected : str, optional
        The expectation in words; by default ``a number in (0, upper)``.
    fix : str, optional
        How to correct it.
    error : type
        The exception class raised.
    """
    number = as_float(value) if is_number(value) else math.nan
    inside = 0 < number <= upper if include_upper else 0 < number < upper
    if not inside:
        raise failure(where, expected or f"a number in (0, {upper:g})", value, fix, error)
    return number


def check_bool(
    value: object,
    where: str,
    *,
    fix: str = "write true or false.",
    error: ErrorClass = ProblemDefinitionError,
) -> bool:
    """``value`` if it is a bool (not 0 or 1, not ``"yes"``), or raise."""
    if not isinstance(value, bool):
        raise failure(where, "true or false", value, fix, error)
    return value


def did_you_mean(given: str, choices: Iterable[str]) -> str:
    """``" Did you mean 'x'?"`` for the choice closest to ``given``, or ``""``.

    A multi-megabyte name is not compared (difflib is quadratic in its length).
    """
    close = difflib.get_close_matches(given, list(choices), n=1) if len(given) < 1000 else []
    return f" Did you mean '{close[0]}'?" if close else ""


def check_keys(
    table: Mapping[str, object],
    allowed: Sequence[str],
    file: str,
    prefix: str = "",
    error: ErrorClass = ConfigError,
) -> None:
    """Raise naming ``file:prefix.key`` for the first key of ``table`` not in ``allowed``."""
    for key in table:
        if key not in allowed:
            raise error(
                f"{file}:{shorten(prefix + key)}: unknown key {excerpt(key)}."
                f"{did_you_mean(key, allowed)} Allowed here: {', '.join(allowed)}."
            )


__all__ = [
    "as_float",
    "check_bool",
    "check_int",
    "check_keys",
    "check_positive",
    "did_you_mean",
    "failure",
    "int_range",
    "is_int",
    "is_number",
    "shown",
]
