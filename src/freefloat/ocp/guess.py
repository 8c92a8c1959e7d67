"""Initial guesses given at a few time points and interpolated onto any mesh."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe


@dataclass(frozen=True)
class Guess:
    """An initial guess of one phase, given at a few times and linearly interpolated.

    Parameters
    ----------
    time : sequence of float
        Strictly increasing absolute times, at least two; the first and last also guess
        ``t0`` and ``tf`` when those are free.
    states : array_like, shape (len(time), n_states)
        State values at those times. A 1-D array is accepted for a single state.
    controls : array_like, shape (len(time), n_controls), optional
        Control values; default: a neutral value inside each control's bounds.
    parameters : sequence of float, optional
        One value per static parameter; default each parameter's own guess.
    """

    time: np.ndarray
    states: np.ndarray
    controls: np.ndarray | None = None
    parameters: np.ndarray | None = None

    def __init__(
        self,
        time: Sequence[float] | np.ndarray,
        states: Sequence | np.ndarray,
        controls: Sequence | np.ndarray | None = None,
        parameters: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        t = _as_float_array(time, "guess: time")
        if t.ndim != 1 or t.size < 2:
            raise ProblemDefinitionError(
                describe(
                    "guess: time",
                    "a 1-D sequence of at least two times",
                    f"shape {t.shape}",
                    "give e.g. time=[t0, tf].",
                )
            )
        if np.any(np.diff(t) <= 0):
            raise ProblemDefinitionError(
                describe("guess: time", "strictly increasing values", t.tolist(), "sort the times.")
            )
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "states", _as_table(states, t.size, "guess: states"))
        object.__setattr__(
            self,
            "controls",
            None if controls is None else _as_table(controls, t.size, "guess: controls"),
        )
        object.__setattr__(
            self,
            "parameters",
            None if parameters is None else _as_float_array(parameters, "guess: parameters"),
        )

    def interpolate(self, values: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Interpolate a ``(len(self.time), n)`` table linearly at ``times`` (clamped at the ends).

        Returns
        -------
        ndarray, shape (len(times), n)
        """
        columns = [np.interp(times, self.time, values[:, j]) for j in range(values.shape[1])]
        return np.stack(columns, axis=1) if columns else np.zeros((len(times), 0))


def _as_float_array(value: object, where: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ProblemDefinitionError(
            describe(where, "numbers", value, "give a list or array of floats.")
        ) from None
    if not np.all(np.isfinite(array)):
        raise ProblemDefinitionError(
            describe(where, "finite numbers", value, "replace NaN or inf values.")
        )
    return array


def _as_table(value: object, n_rows: int, where: str) -> np.ndarray:
    array = _as_float_array(value, where)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] != n_rows:
        raise ProblemDefinitionError(
            describe(
                where,
                f"an array of shape ({n_rows}, n): one row per guess time",
                f"shape {array.shape}",
                "give one row per entry of `time` and one column per variable.",
            )
        )
    return array
