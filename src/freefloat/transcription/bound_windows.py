"""State bounds imposed between the state points, on windows of the phase.

Collocation imposes a state's bounds at the state points. Where the state joins or leaves an
arc on its bound, the polynomial of the interval that holds the junction bulges past the bound
between its points. A :class:`BoundWindow` names a span of the phase and a state whose bound
the transcription then also imposes between the state points: at :data:`POINTS_BETWEEN`
equispaced points between every pair of consecutive support points of each interval that
overlaps the span (linear rows, the state polynomial's Lagrange interpolation there).
``solve(bounds_between_nodes="impose")`` adds a window where a solved mesh passed a bound
(:func:`freefloat.refinement.between_nodes.passed_bounds`); the windows are kept, as spans of
normalised time, for every later mesh.

This is the pointwise discretisation of a path constraint refined where it is violated
(Chen & Vassiliadis, "Inequality path constraints in optimal control: a finite iteration
epsilon-convergent scheme based on pointwise discretization", J. Process Control 15(3), 2005):
every added row is the same bound at one more time, so the NLP stays a discretisation of the
same problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from freefloat.collocation import interpolation_matrix
from freefloat.mesh import Mesh

POINTS_BETWEEN = 3
"""Points imposed between two consecutive support points (at 1/4, 1/2 and 3/4 of the gap).

The polynomial of an interval that holds a junction bulges between whatever points it is
bounded at. Measured on the 7-DOF satellite reach to 1e-6 (``examples/``): with 1 point (the
midpoint) or 2 per gap, the next meshes passed the bound between those points by 4e-6 to 2e-5
and the solve took 8 NLPs; with 3 or 4, 6 (J 0.07525125421 with 3, against 0.07525124473
with 1: the bound now holds on more of the interval).
The rows are linear in one interval's states, so even 5 per gap cost little in the KKT
system."""


@dataclass(frozen=True)
class BoundWindow:
    """Impose state ``state``'s bounds between the state points on ``[start, end]``.

    Attributes
    ----------
    start, end : float
        The span, in the phase's normalised time (``0 <= start < end <= 1``).
    state : int
        Index of the state in its phase.
    """

    start: float
    end: float
    state: int


def window_rows(
    mesh: Mesh,
    scheme,
    interval_points: Sequence[np.ndarray],
    n_states: int,
    n_state_points: int,
    windows: Sequence[BoundWindow],
    per_gap: int = POINTS_BETWEEN,
) -> tuple[sp.csr_matrix, np.ndarray]:
    """The rows that impose ``windows`` on ``mesh``: a matrix ``S`` with
    ``S @ vec(x_hat) = x_j(tau)`` (``vec`` stacks the states of each state point; the
    interpolation rows sum to 1, so scaled and physical states map alike) and each row's state.

    Each (interval, state) pair is imposed once, at ``per_gap`` equispaced points between its
    consecutive support points (and, for a scheme whose support ends before ``tau = 1``,
    between the last one and 1).
    """
    b = np.asarray(mesh.breakpoints, dtype=float)
    pairs = sorted(
        {
            (k, w.state)
            for w in windows
            for k in range(mesh.n_intervals)
            if b[k] < w.end and b[k + 1] > w.start
        }
    )
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    vals: list[np.ndarray] = []
    states: list[int] = []
    for k, j in pairs:
        support = np.asarray(scheme.points(mesh.degrees[k]).support, dtype=float)
        edges = support if support[-1] >= 1.0 else np.append(support, 1.0)
        fractions = np.arange(1, per_gap + 1) / (per_gap + 1)
        between = edges[:-1, None] + fractions[None, :] * np.diff(edges)[:, None]
        matrix = interpolation_matrix(support, between.ravel())
        points = np.asarray(interval_points[k])
        for row in matrix:
            rows.append(np.full(points.size, len(states)))
            cols.append(points * n_states + j)
            vals.append(row)
            states.append(j)
    shape = (len(states), n_states * n_state_points)
    if not states:
        return sp.csr_matrix(shape), np.zeros(0, dtype=int)
    matrix = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape
    )
    return matrix, np.asarray(states, dtype=int)
