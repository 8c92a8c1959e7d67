"""Immutable mesh of one phase: interval breakpoints on normalised time and a degree per interval.

Normalised phase time ``s`` runs over ``[0, 1]``: ``t = t0 + (tf - t0) s``. Interval ``k`` spans
``[breakpoints[k], breakpoints[k + 1]]`` and is mapped onto the reference interval
``tau in [-1, 1]`` by ``s = (s_k + s_{k+1})/2 + (s_{k+1} - s_k)/2 tau`` (the paper's eq. 12).
``degrees[k]`` is the number of collocation points of interval ``k`` (the paper's ``N_s``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from freefloat._core.checks import check_int
from freefloat._core.errors import ProblemDefinitionError, describe

MAX_DEGREE = 400
"""Largest number of collocation points accepted in one interval."""


@dataclass(frozen=True)
class Mesh:
    """Breakpoints on ``[0, 1]`` and the number of collocation points of each interval.

    Parameters
    ----------
    breakpoints : sequence of float
        Strictly increasing, from 0 to 1; ``len(degrees) + 1`` values.
    degrees : sequence of int
        Collocation points per interval, each in ``[1, MAX_DEGREE]``.

    Examples
    --------
    >>> Mesh.uniform(4, 5).n_points
    20
    """

    breakpoints: tuple[float, ...]
    degrees: tuple[int, ...]

    def __post_init__(self) -> None:
        try:
            b = tuple(float(v) for v in self.breakpoints)
        except (TypeError, ValueError):
            raise ProblemDefinitionError(
                describe(
                    "mesh: breakpoints",
                    "a sequence of numbers from 0 to 1",
                    repr(self.breakpoints),
                    "e.g. (0.0, 0.5, 1.0).",
                )
            ) from None
        if not all(math.isfinite(v) for v in b):
            raise ProblemDefinitionError(
                describe(
                    "mesh: breakpoints", "finite numbers", list(b), "remove NaN or inf values."
                )
            )
        try:
            d = tuple(_as_degree(v, i) for i, v in enumerate(self.degrees))
        except TypeError:
            raise ProblemDefinitionError(
                describe("mesh: degrees", "a sequence of ints", self.degrees, "e.g. (10, 10).")
            ) from None
        if len(b) != len(d) + 1 or len(d) == 0:
            raise ProblemDefinitionError(
                describe(
                    "mesh: breakpoints",
                    f"len(degrees) + 1 = {len(d) + 1} values",
                    f"{len(b)} values",
                    "give one breakpoint more than intervals.",
                )
            )
        if abs(b[0]) > 1e-12 or abs(b[-1] - 1.0) > 1e-12:
            raise ProblemDefinitionError(
                describe(
                    "mesh: breakpoints",
                    "values from 0 to 1 (normalised phase time)",
                    f"[{b[0]}, ..., {b[-1]}]",
                    "scale the breakpoints onto [0, 1].",
                )
            )
        if any(hi <= lo for lo, hi in itertools.pairwise(b)):
            raise ProblemDefinitionError(
                describe("mesh: breakpoints", "strictly increasing values", list(b), "sort them.")
            )
        object.__setattr__(self, "breakpoints", (0.0, *b[1:-1], 1.0))
        object.__setattr__(self, "degrees", d)

    # -- constructors --------------------------------------------------------------------------

    @classmethod
    def uniform(cls, n_intervals: int, degree: int) -> Mesh:
        """``n_intervals`` equal intervals of ``degree`` collocation points each."""
        n = _as_degree(n_intervals, None, what="mesh: n_intervals", limit=10**6)
        return cls(tuple(np.linspace(0.0, 1.0, n + 1)), (degree,) * n)

    @classmethod
    def from_fractions(cls, widths: Sequence[float], degrees: Sequence[int] | int) -> Mesh:
        """Intervals of relative ``widths`` (normalised to sum to 1), like GPOPS-II's mesh input."""
        try:
            w = np.asarray(widths, dtype=float)
        except (TypeError, ValueError):  # "ab", [None], [[1], [2, 3]]
            w = np.array([np.nan])
        if w.ndim != 1 or w.size == 0 or np.any(w <= 0) or not np.all(np.isfinite(w)):
            raise ProblemDefinitionError(
                describe("mesh: widths", "positive finite numbers", widths, "e.g. [0.5, 0.5].")
            )
        b = np.concatenate([[0.0], np.cumsum(w) / w.sum()])
        # A single value (int or not: Mesh reports a bad one) applies to every interval.
        single = isinstance(degrees, str) or not isinstance(degrees, Iterable)
        degs: tuple = (degrees,) * w.size if single else tuple(degrees)  # type: ignore[arg-type]
        return cls(tuple(b), degs)

    # -- sizes ----------------------------------------------------------------------------------

    @property
    def n_intervals(self) -> int:
        """Number of intervals."""
        return len(self.degrees)

    @property
    def n_points(self) -> int:
        """Total number of collocation points."""
        return sum(self.degrees)

    @property
    def widths(self) -> np.ndarray:
        """Interval widths on normalised time, shape ``(n_intervals,)``."""
        return np.diff(self.breakpoints)

    def interval_of(self, s: np.ndarray | float) -> np.ndarray:
        """Index of the interval that contains each normalised time ``s`` (right end: last).

        A breakpoint belongs to the interval on its right, also when ``s`` misses it by rounding
        (``to_s(k, -1)`` may land a few ulps below ``breakpoints[k]``): the Radau control is
        defined at ``tau = -1`` of an interval, not at ``+1`` of the one before.
        """
        nudge = 64 * np.finfo(float).eps
        idx = np.searchsorted(np.asarray(self.breakpoints), np.asarray(s) + nudge, side="right") - 1
        return np.clip(idx, 0, self.n_intervals - 1)

    def to_tau(self, k: int, s: np.ndarray | float) -> np.ndarray:
        """Map normalised time ``s`` into interval ``k``'s reference coordinate ``tau``."""
        lo, hi = self.breakpoints[k], self.breakpoints[k + 1]
        return (2.0 * np.asarray(s) - (lo + hi)) / (hi - lo)

    def to_s(self, k: int, tau: np.ndarray | float) -> np.ndarray:
        """Map ``tau in [-1, 1]`` of interval ``k`` onto normalised time ``s``."""
        lo, hi = self.breakpoints[k], self.breakpoints[k + 1]
        return 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.asarray(tau)

    # -- edits ----------------------------------------------------------------------------------

    def split(self, k: int, taus: Sequence[float]) -> Mesh:
        """Split interval ``k`` at the reference points ``taus`` (in ``(-1, 1)``).

        The new sub-intervals keep interval ``k``'s degree; change it with :meth:`with_degrees`.
        """
        self._check_index(k)
        inner = np.unique(np.asarray(taus, dtype=float))
        if inner.size and (inner[0] <= -1.0 or inner[-1] >= 1.0):
            raise ProblemDefinitionError(
                describe(
                    "mesh.split: taus",
                    "points strictly inside (-1, 1)",
                    list(inner),
                    "drop the end points.",
                )
            )
        new_points = [float(v) for v in self.to_s(k, inner)]
        b = (*self.breakpoints[: k + 1], *new_points, *self.breakpoints[k + 1 :])
        d = (
            *self.degrees[:k],
            *([self.degrees[k]] * (len(new_points) + 1)),
            *self.degrees[k + 1 :],
        )
        return Mesh(b, d)

    def raise_degree(self, k: int, by: int) -> Mesh:
        """Add ``by`` collocation points to interval ``k``."""
        self._check_index(k)
        return self.with_degrees({k: self.degrees[k] + by})

    def with_degrees(self, degrees: dict[int, int] | Sequence[int]) -> Mesh:
        """A copy with new degrees: a full sequence, or a mapping ``{interval: degree}``."""
        if isinstance(degrees, dict):
            new = list(self.degrees)
            for k, n in degrees.items():
                self._check_index(k)
                new[k] = n
            return Mesh(self.breakpoints, tuple(new))
        return Mesh(self.breakpoints, tuple(degrees))

    def merge(self, first: int, last: int, degree: int) -> Mesh:
        """Merge intervals ``first..last`` (inclusive) into one of ``degree`` points."""
        self._check_index(first)
        self._check_index(last)
        if last < first:
            raise ProblemDefinitionError(
                describe("mesh.merge", "first <= last", (first, last), "swap them.")
            )
        b = (*self.breakpoints[: first + 1], *self.breakpoints[last + 1 :])
        d = (*self.degrees[:first], degree, *self.degrees[last + 1 :])
        return Mesh(b, d)

    def _check_index(self, k: int) -> None:
        if not 0 <= k < self.n_intervals:
            raise ProblemDefinitionError(
                describe(
                    "mesh: interval index",
                    f"0 <= k < {self.n_intervals}",
                    k,
                    "use an existing interval.",
                )
            )

    def __repr__(self) -> str:
        return f"Mesh(n_intervals={self.n_intervals}, n_points={self.n_points})"


def _as_degree(value: object, index: int | None, *, what: str = "", limit: int = MAX_DEGREE) -> int:
    where = what or f"mesh: degrees[{index}]"
    # The type and the range are told apart: 3.0 is not a whole number, 0 is one too small.
    check_int(value, where, numpy=True, fix="give whole numbers of collocation points.")
    expected = f"a value in [1, {limit}]"
    return check_int(
        value, where, 1, limit, numpy=True, expected=expected, fix="choose a positive size."
    )
