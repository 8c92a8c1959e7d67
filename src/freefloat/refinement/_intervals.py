"""Interval polynomials of a phase solution, and the cached matrices the estimates apply to them.

An error estimate looks at one mesh interval at a time: the state polynomial (values at the
``N + 1`` support points of the scheme), the control polynomial (values at the ``N`` nodes), the
interval's place in normalised time and the phase's times and parameters. :class:`PhasePolynomials`
holds these for every interval of a phase; it is built either from a solution (the estimate of
that solution) or by interpolating a solution onto a candidate mesh (the "projection" test the
ph refiner uses before it coarsens a mesh).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from freefloat.collocation import (
    barycentric_weights,
    differentiation_matrix,
    integration_matrix,
    interpolation_matrix,
    radau_points,
)
from freefloat.mesh import Mesh
from freefloat.ocp import Phase
from freefloat.solution import PhaseSolution


@dataclass(frozen=True)
class PhasePolynomials:
    """The piecewise polynomials of one phase on one mesh (physical units).

    Attributes
    ----------
    phase : Phase
        The declared phase (its CasADi Functions evaluate the dynamics).
    mesh : Mesh
    scheme : object
        The collocation scheme (``points(n)`` gives the support and nodes of an interval).
    t0, tf : float
    parameters : ndarray, shape (n_parameters,)
    states : tuple of ndarray
        Per interval, the state at its support points, shape ``(N_k + 1, n_states)``.
    controls : tuple of ndarray
        Per interval, the control at its nodes, shape ``(N_k, n_controls)``.
    """

    phase: Phase
    mesh: Mesh
    scheme: object
    t0: float
    tf: float
    parameters: np.ndarray
    states: tuple[np.ndarray, ...]
    controls: tuple[np.ndarray, ...]

    @classmethod
    def of_solution(cls, phase: Phase, solution: PhaseSolution) -> PhasePolynomials:
        """The polynomials of a solved phase, interval by interval."""
        disc = solution.discretisation
        return cls(
            phase=phase,
            mesh=solution.mesh,
            scheme=solution.scheme,
            t0=solution.t0,
            tf=solution.tf,
            parameters=np.asarray(solution.parameters, dtype=float),
            states=tuple(solution.states[idx] for idx in disc.interval_state_points),
            controls=tuple(solution.controls[sl] for sl in disc.interval_nodes),
        )

    def projected(self, mesh: Mesh, intervals: list[int] | None = None) -> PhasePolynomials:
        """These polynomials interpolated onto another mesh (all intervals, or ``intervals``).

        Intervals left out get empty arrays; estimate only the ones asked for.
        """
        wanted = range(mesh.n_intervals) if intervals is None else intervals
        nx, nu = self.phase.n_states, self.phase.n_controls
        states: list[np.ndarray] = [np.zeros((0, nx))] * mesh.n_intervals
        controls: list[np.ndarray] = [np.zeros((0, nu))] * mesh.n_intervals
        for k in wanted:
            ps = self.scheme.points(mesh.degrees[k])  # type: ignore[attr-defined]
            states[k] = self.state_at(_to_s(mesh, k, np.asarray(ps.support)))
            controls[k] = self.control_at(_to_s(mesh, k, np.asarray(ps.nodes)))
        return PhasePolynomials(
            self.phase,
            mesh,
            self.scheme,
            self.t0,
            self.tf,
            self.parameters,
            tuple(states),
            tuple(controls),
        )

    def state_at(self, s: np.ndarray) -> np.ndarray:
        """The state polynomials at normalised times ``s`` (rows), shape ``(len(s), nx)``."""
        return self._evaluate(s, self.states, support=True)

    def control_at(self, s: np.ndarray) -> np.ndarray:
        """The control polynomials at normalised times ``s``; a breakpoint belongs to the
        interval on its right (a Radau control is not defined at an interval's ``+1`` end, and
        a time computed as ``mid + half * tau`` may land a few ulps below the breakpoint)."""
        return self._evaluate(s, self.controls, support=False)

    def _evaluate(self, s: np.ndarray, values: tuple[np.ndarray, ...], support: bool):
        mesh = self.mesh
        s = np.asarray(s, dtype=float)
        which = mesh.interval_of(s + 1e-12 * float(np.min(mesh.widths)))
        out = np.empty((s.size, values[0].shape[1]))
        for k in np.unique(which):
            mask = which == k
            points, weights = barycentric(self.scheme, mesh.degrees[k], support)
            tau = np.clip(mesh.to_tau(int(k), s[mask]), -1.0, 1.0)
            out[mask] = fast_interpolation(points, weights, tau) @ values[k]
        return out

    def support(self, k: int) -> np.ndarray:
        """Support points (``tau``) of interval ``k``'s state polynomial."""
        return np.asarray(self.scheme.points(self.mesh.degrees[k]).support)  # type: ignore[attr-defined]

    def nodes(self, k: int) -> np.ndarray:
        """Collocation nodes (``tau``) of interval ``k``: where its control is defined."""
        return np.asarray(self.scheme.points(self.mesh.degrees[k]).nodes)  # type: ignore[attr-defined]

    def dt_dtau(self, k: int) -> float:
        """``dt / dtau`` on interval ``k``."""
        return 0.5 * (self.tf - self.t0) * float(self.mesh.widths[k])

    def time(self, k: int, tau: np.ndarray) -> np.ndarray:
        """Absolute time of reference points ``tau`` of interval ``k``."""
        return self.t0 + (self.tf - self.t0) * np.asarray(self.mesh.to_s(k, tau))


def _to_s(mesh: Mesh, k: int, tau: np.ndarray) -> np.ndarray:
    """``tau`` of interval ``k`` on normalised time, exact at the ends.

    ``Mesh.to_s`` rounds ``tau = -1`` to a hair below the interval's start, where the solution's
    interpolant would extrapolate the previous interval's control polynomial (undefined at its
    ``+1`` end in Radau); this form gives the start exactly.
    """
    lo, hi = mesh.breakpoints[k], mesh.breakpoints[k + 1]
    return np.clip(lo + 0.5 * (hi - lo) * (1.0 + tau), lo, hi)


def evaluate_dynamics(
    phase: Phase, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
) -> np.ndarray:
    """``f(t, x, u, p)`` at many points in one CasADi call; rows are points.

    Non-finite values (a user function evaluated where it is undefined) come back as NaN; the
    estimates turn them into "needs refinement".
    """
    return evaluate_continuous(phase, t, x, u, p)[0]


def evaluate_continuous(
    phase: Phase, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Dynamics and Lagrange integrands at many points in one CasADi call; rows are points."""
    n = t.size
    n_int = len(phase.functions.integral_names)
    if n == 0:
        return np.zeros((0, phase.n_states)), np.zeros((0, n_int))
    mapped = _mapped(phase.functions.continuous, n)
    out = mapped(t[None, :], x.T, u.T, p)
    xdot = np.asarray(out[0], dtype=float).reshape(phase.n_states, n).T
    integrands = np.asarray(out[2], dtype=float).reshape(n_int, n).T
    return xdot, integrands


_MAP_CACHE: dict[tuple[int, int], object] = {}


def _mapped(function, n: int):
    """``function.map(n)``, cached by (function identity, n): creating a map is not free."""
    key = (id(function), n)
    cached = _MAP_CACHE.get(key)
    if cached is None or cached[0] is not function:  # type: ignore[index]
        if len(_MAP_CACHE) > 512:
            _MAP_CACHE.clear()
        cached = (function, function.map(n))
        _MAP_CACHE[key] = cached  # type: ignore[assignment]
    return cached[1]  # type: ignore[index]


# -- cached matrices (per scheme kind and degree) ----------------------------------------------


@lru_cache(maxsize=1024)
def barycentric(scheme, n: int, support: bool) -> tuple[np.ndarray, np.ndarray]:
    """Support points (``support=True``) or nodes of the scheme's ``n``-point interval, with
    their barycentric weights."""
    ps = scheme.points(n)
    points = np.asarray(ps.support if support else ps.nodes, dtype=float)
    return points, barycentric_weights(points)


def fast_interpolation(points: np.ndarray, weights: np.ndarray, where: np.ndarray) -> np.ndarray:
    """:func:`freefloat.collocation.interpolation_matrix` for already validated, well-spaced
    points (LG/LGR) and evaluation points in ``[-1, 1]``, without the checks: the estimates call
    it thousands of times per mesh iteration."""
    diff = where[:, None] - points[None, :]
    hit = np.abs(diff) < 1e-14
    rows = np.any(hit, axis=1)
    diff[hit] = 1.0
    terms = weights[None, :] / diff
    matrix = terms / terms.sum(axis=1, keepdims=True)
    if np.any(rows):
        matrix[rows] = hit[rows].astype(float)
    return matrix


@lru_cache(maxsize=512)
def end_rows(scheme, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows evaluating an ``n``-point interval's state polynomial at ``+1`` and its control
    polynomial at ``+1`` and ``-1`` (the two sides of a breakpoint)."""
    ps = scheme.points(n)
    end, start = np.array([1.0]), np.array([-1.0])
    return (
        interpolation_matrix(np.asarray(ps.support), end)[0],
        interpolation_matrix(np.asarray(ps.nodes), end)[0],
        interpolation_matrix(np.asarray(ps.nodes), start)[0],
    )


@lru_cache(maxsize=512)
def midpoint_matrices(scheme, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Midpoints of consecutive support points and the matrices evaluating there.

    Returns ``(tau_mid, state_interp, state_diff, control_interp)``: the ``N`` midpoints, the
    ``N x (N + 1)`` interpolation and differentiation matrices of the state polynomial and the
    ``N x N`` interpolation matrix of the control polynomial at them.
    """
    ps = scheme.points(n)
    support = np.asarray(ps.support)
    mid = 0.5 * (support[:-1] + support[1:])
    return (
        mid,
        interpolation_matrix(support, mid),
        differentiation_matrix(support, mid),
        interpolation_matrix(np.asarray(ps.nodes), mid),
    )


@lru_cache(maxsize=512)
def integration_matrices(
    scheme, n: int, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Points and matrices of the Patterson-Hager-Rao estimate with ``m`` LGR points.

    Returns ``(tau_eval, state_interp, control_interp, integrate)``: the ``m`` LGR points plus
    ``+1``; the state polynomial's interpolation matrix there (``(m + 1) x (N + 1)``); the
    control polynomial's interpolation matrix at the ``m`` LGR points (``m x N``); and the matrix
    integrating the degree ``m - 1`` interpolant of values at the LGR points from ``-1`` to each
    evaluation point (``(m + 1) x m``).
    """
    ps = scheme.points(n)
    lgr = np.asarray(radau_points(m).nodes)
    where = np.append(lgr, 1.0)
    return (
        where,
        interpolation_matrix(np.asarray(ps.support), where),
        interpolation_matrix(np.asarray(ps.nodes), lgr),
        integration_matrix(lgr, where),
    )


@lru_cache(maxsize=512)
def node_integration_matrix(scheme, n: int, where: tuple[float, ...]) -> np.ndarray:
    """Integral from -1 of the degree ``N - 1`` interpolant through the nodes, at ``where``.

    Collocating ``q' = (dt/dtau) L`` at the nodes makes the running integral of a Lagrange
    integrand exactly this (times ``dt/dtau``): the "cost state" of an interval.
    """
    return integration_matrix(np.asarray(scheme.points(n).nodes), np.asarray(where))


@lru_cache(maxsize=512)
def curvature_matrices(scheme, n: int, n_grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First and second derivative matrices of the state polynomial at the nodes and on a grid.

    Returns ``(grid, first, second)`` where ``first`` and ``second`` have the nodes' rows first
    (``N`` rows) and then the grid's (``n_grid`` equispaced points on ``[-1, 1]``).
    """
    ps = scheme.points(n)
    support = np.asarray(ps.support)
    grid = np.linspace(-1.0, 1.0, n_grid)
    where = np.concatenate([np.asarray(ps.nodes), grid])
    first = differentiation_matrix(support, where)
    second = first @ differentiation_matrix(support)
    return grid, first, second
