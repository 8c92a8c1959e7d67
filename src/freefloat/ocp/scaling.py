"""Affine variable scaling: the NLP sees ``(v - shift) / scale``.

Automatic scaling follows GPOPS-II (Patterson & Rao, ACM TOMS 41(1), 2014, §4.8): a variable with
finite bounds is mapped onto ``[-1/2, 1/2]``; an unbounded variable is left as it is. The user's
``scale`` / ``shift`` on a variable overrides the automatic value.
"""

from __future__ import annotations

import math

import numpy as np

from freefloat.ocp.variables import Interval


def automatic_scale(bounds: Interval) -> tuple[float, float]:
    """Return ``(scale, shift)`` mapping finite ``bounds`` onto ``[-1/2, 1/2]``.

    Unbounded or degenerate bounds give ``(1, 0)`` (or a shift to the fixed value).
    """
    lo, hi = bounds
    if math.isfinite(lo) and math.isfinite(hi) and hi > lo:
        return hi - lo, 0.5 * (lo + hi)
    return 1.0, 0.0


def variable_scales(variables, *, automatic: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Scales and shifts of a sequence of State / Control / Parameter objects.

    Parameters
    ----------
    variables : sequence
        Objects with ``bounds``, ``scale`` and ``shift`` attributes.
    automatic : bool
        When False, variables without an explicit scale get ``(1, 0)``.
    """
    scales, shifts = [], []
    for v in variables:
        scale, shift = automatic_scale(v.bounds) if automatic else (1.0, 0.0)
        scales.append(v.scale if v.scale is not None else scale)
        shifts.append(v.shift if v.shift is not None else (shift if v.scale is None else 0.0))
    return np.array(scales, dtype=float), np.array(shifts, dtype=float)
