"""Argument checks shared by the collocation modules.

Every failure raises :class:`~freefloat._core.errors.ProblemDefinitionError` with a message that
names the parameter, so that a wrong mesh setting is reported where the user wrote it rather than
as a NumPy broadcasting error deep inside a matrix build.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from freefloat._core.checks import check_int
from freefloat._core.errors import ProblemDefinitionError, describe

FloatArray = npt.NDArray[np.float64]


def as_count(value: object, name: str) -> int:
    """Return ``value`` as a Python ``int >= 1`` or raise naming ``name``.

    Booleans are refused although they are ``int`` subclasses: ``True`` as a number of
    collocation points is almost certainly a mistake. NumPy integers are accepted. The given value
    is always shown with ``repr`` so that a string ``"3"`` is not mistaken for the integer 3.
    """
    # One expectation, two fixes: a non-integer and a count below one are different mistakes.
    expected = "an integer >= 1"
    check_int(value, name, numpy=True, expected=expected, fix="pass a number of points such as 4.")
    fix = "use at least one collocation point."
    return check_int(value, name, 1, numpy=True, expected=expected, fix=fix)


def as_vector(value: npt.ArrayLike, name: str) -> FloatArray:
    """Return ``value`` as a finite 1-D float64 array or raise naming ``name``."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ProblemDefinitionError(
            describe(
                name, "a 1-D array of real numbers", repr(value), "pass a list or a 1-D array."
            )
        ) from None
    if array.ndim != 1:
        raise ProblemDefinitionError(
            describe(
                name,
                "a 1-D array",
                f"an array of shape {array.shape}",
                "pass a flat array of points (use .ravel() if needed).",
            )
        )
    if not np.all(np.isfinite(array)):
        raise ProblemDefinitionError(
            describe(name, "finite values", array, "remove NaN and infinite entries.")
        )
    return array


def as_support(value: npt.ArrayLike, name: str = "support") -> FloatArray:
    """Return ``value`` as a non-empty 1-D array of distinct finite points."""
    support = as_vector(value, name)
    if support.size == 0:
        raise ProblemDefinitionError(
            describe(name, "at least one support point", "an empty array", "pass >= 1 point.")
        )
    ordered = np.sort(support)
    repeated = ordered[1:][np.diff(ordered) == 0.0]
    if repeated.size:
        raise ProblemDefinitionError(
            describe(
                name,
                "distinct support points",
                f"the repeated value(s) {repeated.tolist()!r}",
                "a Lagrange basis needs every support point once; remove duplicates.",
            )
        )
    return support


def as_scalar(value: object, name: str) -> float:
    """Return ``value`` as a finite Python float or raise naming ``name``."""
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise ProblemDefinitionError(
            describe(name, "a finite real number", repr(value), "pass e.g. -1.0.")
        )
    number = float(value)
    if not np.isfinite(number):
        raise ProblemDefinitionError(
            describe(name, "a finite real number", repr(value), "pass e.g. -1.0.")
        )
    return number


def read_only(array: FloatArray) -> FloatArray:
    """Mark ``array`` read-only and return it (cached results must not be mutated by callers)."""
    array.setflags(write=False)
    return array
