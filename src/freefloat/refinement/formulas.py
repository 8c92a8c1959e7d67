"""The refinement formulas, as pure functions of numbers (tested on synthetic data).

Seed paper (Zhong et al. 2018, §4, after Darby, Hager & Rao 2011 and Zhao & Tsiotras 2011):

* p increase: ``N_sf = ceil(log10(e_max) - log10(eps)) + 1`` more nodes;
* h split: ``n_k = 2 ceil(log10(e_max) - log10(eps))`` subintervals whose boundaries ``tau_i``
  solve ``F(tau_i) = i / n_k`` with ``F`` the normalised integral of ``k(tau)^(1/3)``;
* curvature ``k = |x''| / (1 + x'^2)^(3/2)`` and its ratio ``r = max k / mean k``.

Patterson, Hager & Rao (Optim. Control Appl. Meth. 36(4), 2015, §4):

* degree increase ``P = ceil(log_N(e_max / eps))``;
* when ``N + P`` exceeds ``N_max``: ``B = max(ceil((N + P) / N_min), 2)`` equal subintervals of
  ``N_min`` nodes each.

freefloat's stopping test for the p-only refiner (not in either paper): the measured convergence
rate of a sequence of degree increases, in decades of error per added node, and the degree it
projects for the tolerance.
"""

from __future__ import annotations

import math

import numpy as np

ERROR_CAP = 1e10
"""Errors above ``ERROR_CAP * tolerance`` (or not finite) count as that much in the formulas.

One interval whose estimate blew up (NaN from a user function, or a poor initial guess) would
otherwise ask for hundreds of nodes or subintervals in one step.
"""


def capped_ratio(error: float, tolerance: float) -> float:
    """``error / tolerance``, with non-finite or huge errors capped at :data:`ERROR_CAP`."""
    if not math.isfinite(error):
        return ERROR_CAP
    return min(max(error / tolerance, 0.0), ERROR_CAP)


def paper_p_increase(error: float, tolerance: float) -> int:
    """The seed paper's ``N_sf = ceil(log10(e_max) - log10(eps)) + 1`` (nodes to add)."""
    ratio = capped_ratio(error, tolerance)
    return max(math.ceil(math.log10(ratio)), 0) + 1 if ratio > 0 else 1


def paper_split_count(error: float, tolerance: float) -> int:
    """The seed paper's ``n_k = 2 ceil(log10(e_max) - log10(eps))`` (at least 2)."""
    ratio = capped_ratio(error, tolerance)
    return max(2 * math.ceil(math.log10(ratio)), 2) if ratio > 1 else 2


def curvature(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Curvature ``|x''| / (1 + x'^2)^(3/2)`` of a graph from its first and second derivatives.

    The paper prints the denominator as ``[1 + x']^(3/2)``; the square is restored here
    (seed-spec §5).
    """
    first = np.asarray(first, dtype=float)
    return np.abs(np.asarray(second, dtype=float)) / (1.0 + first**2) ** 1.5


def curvature_ratio(k: np.ndarray) -> float:
    """``r = max k / mean k``; 1 for a straight line (all curvatures zero)."""
    k = np.asarray(k, dtype=float)
    mean = float(np.mean(k)) if k.size else 0.0
    if not mean > 0 or not math.isfinite(mean):
        return 1.0
    return float(np.max(k)) / mean


def density_split_points(grid: np.ndarray, k: np.ndarray, n: int) -> np.ndarray:
    """Interior boundaries ``tau_1 < ... < tau_{n-1}`` with ``F(tau_i) = i / n``.

    ``F(tau) = int_{grid[0]}^{tau} rho / int rho`` with density ``rho = k^(1/3)`` (Zhao &
    Tsiotras, JGCD 34(1), 2011), integrated by the trapezoidal rule on ``grid`` and inverted by
    linear interpolation. A density that vanishes everywhere gives equal subintervals.

    Parameters
    ----------
    grid : ndarray, shape (m,)
        Increasing points covering the interval (``[-1, 1]`` in the refiners).
    k : ndarray, shape (m,)
        Curvature (any non-negative function) at ``grid``.
    n : int
        Number of subintervals, ``n >= 1``.
    """
    grid = np.asarray(grid, dtype=float)
    rho = np.cbrt(np.maximum(np.nan_to_num(np.asarray(k, dtype=float), posinf=0.0), 0.0))
    targets = np.arange(1, n) / n
    total = float(np.trapezoid(rho, grid))
    if not total > 0 or not math.isfinite(total):
        return grid[0] + (grid[-1] - grid[0]) * targets
    # A floor of 1e-9 of the mean keeps F strictly increasing where k vanishes, so the inverse is
    # well defined; it moves the quantiles by ~1e-9 of the interval.
    rho = rho + 1e-9 * total / (grid[-1] - grid[0])
    steps = 0.5 * (rho[1:] + rho[:-1]) * np.diff(grid)
    cumulative = np.concatenate([[0.0], np.cumsum(steps)])
    cumulative /= cumulative[-1]
    return np.interp(targets, cumulative, grid)


def ph_degree_increase(error: float, tolerance: float, degree: int) -> int:
    """Patterson-Hager-Rao ``P = ceil(log_N(e_max / eps))``, at least 1 (``N >= 2`` assumed)."""
    ratio = capped_ratio(error, tolerance)
    if ratio <= 1:
        return 1
    return max(math.ceil(math.log(ratio) / math.log(max(degree, 2))), 1)


def ph_split_count(new_degree: int, min_degree: int) -> int:
    """Patterson-Hager-Rao ``B = max(ceil(N_new / N_min), 2)`` subintervals."""
    return max(math.ceil(new_degree / min_degree), 2)


def jump_split_points(side: int, error: float, tolerance: float, pieces: int) -> np.ndarray:
    """Interior boundaries (``tau``) for splitting an interval whose error is a control jump.

    The jump term grows with the interval's width, so the piece next to the jump (``side``:
    -1 left, +1 right) gets the fraction ``tolerance / (2 error)`` of the width, which brings the
    term to half the tolerance if the switch stays there; the rest is split into
    ``pieces - 1`` equal parts, among which the optimiser may move the switch. When that piece
    would be no narrower than an equal part, the split is equal.
    """
    fraction = 0.5 * math.sqrt(1.0 / capped_ratio(error, tolerance))
    if pieces < 2 or fraction * pieces >= 1.0:
        return np.linspace(-1.0, 1.0, max(pieces, 2) + 1)[1:-1]
    edge = 1.0 - 2.0 * fraction  # boundary of the narrow piece, seen from the right end
    rest = np.linspace(-1.0, edge, pieces)[1:]
    taus = rest if side > 0 else -rest[::-1]
    return np.asarray(taus, dtype=float)


def p_convergence_rate(
    history: tuple[tuple[int, float], ...], window: int
) -> tuple[float, int, float, float] | None:
    """Decades of error gained per added node over the last ``window`` solves of a p sequence.

    ``history`` holds ``(degree, largest error)`` per solve, oldest first. The rate compares the
    smallest error before the window (``e_then``, at degree ``N_then``) with the smallest error
    inside it (``e_now``), over the degrees added since, up to the latest degree ``N_last``:
    ``rate = log10(e_then / e_now) / (N_last - N_then)``. Taking the smallest error on each side
    keeps one lucky (or unlucky) solve of an oscillating sequence from deciding; measuring up to
    the latest degree charges the nodes that did not help. A geometric convergence
    ``e ~ rho^-N`` gives ``log10(rho)``; an error that stopped falling gives 0 or less.

    Parameters
    ----------
    history : tuple of (int, float)
        ``(degree, error)`` per solve.
    window : int
        Solves in the recent part, ``>= 1``.

    Returns
    -------
    tuple of (float, int, float, float) or None
        ``(rate, N_then, e_then, e_now)``, or None when the history is shorter than
        ``window + 1`` solves or the degree has not grown since ``N_then``.
    """
    if window < 1 or len(history) < window + 1:
        return None
    before, recent = history[:-window], history[-window:]
    n_then, e_then = min(before, key=lambda row: row[1])
    e_now = min(row[1] for row in recent)
    n_last = history[-1][0]
    if n_last <= n_then or not (math.isfinite(e_then) and math.isfinite(e_now)):
        return None
    tiny = np.finfo(float).tiny
    rate = math.log10(max(e_then, tiny) / max(e_now, tiny)) / (n_last - n_then)
    return rate, n_then, e_then, e_now


def projected_degree(degree: int, error: float, tolerance: float, rate: float) -> float:
    """Degree at which ``error`` reaches ``tolerance`` at ``rate`` decades per node.

    ``degree + log10(error / tolerance) / rate``; ``inf`` for a rate that is not positive and
    ``degree`` when the error already meets the tolerance.
    """
    if error <= tolerance:
        return float(degree)
    if not rate > 0:
        return math.inf
    return degree + math.log10(error / tolerance) / rate
