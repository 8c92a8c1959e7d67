"""Error estimates of a collocation solution, interval by interval, as strategy objects.

Two estimates, both frozen dataclasses with one method ``estimate(polynomials, intervals=None)``:

* :class:`MidpointResidual`: the seed paper's estimate (Zhong et al. 2018, §4): the collocation
  residual ``|D X - (dt/dtau) f(X, U, t)|`` of each interval's polynomials at the midpoints
  between consecutive support points. It is a derivative with respect to ``tau``, so it already
  carries the interval's length: it approximates the state error accumulated over the interval.
* :class:`IntegrationError`: the relative error of Patterson, Hager & Rao (Optim. Control Appl.
  Meth. 36(4), 2015, §3): the state polynomial against the state obtained by integrating the
  dynamics, evaluated with the interpolated state and control at ``N + 1`` (or more) LGR points,
  exactly (to rounding) by the integration matrix of those points.

Scaling (both): ``"relative"`` (default) divides the error of state ``i`` by
``1 + max |x_i|`` over the interval (Patterson et al., eq. 31); ``"absolute"`` leaves it as it is
(the paper's residual as printed); ``"state-scale"`` divides by the state's NLP scale (its
declared ``scale`` or the width of its bounds).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Literal, Protocol, runtime_checkable

import numpy as np

from freefloat._core.checks import check_int, check_positive
from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.ocp import variable_scales
from freefloat.refinement._intervals import (
    PhasePolynomials,
    end_rows,
    evaluate_continuous,
    evaluate_dynamics,
    integration_matrices,
    midpoint_matrices,
    node_integration_matrix,
)
from freefloat.refinement.between_nodes import (
    DEFAULT_SAMPLES,
    check_polynomials,
    sample_matrices,
)

Scaling = Literal["relative", "absolute", "state-scale"]
_SCALINGS = ("relative", "absolute", "state-scale")


@dataclass(frozen=True)
class IntervalErrors:
    """An estimate for every interval of one phase.

    Attributes
    ----------
    errors : ndarray, shape (n_intervals,)
        Largest (scaled) error of each interval; ``inf`` where the dynamics could not be
        evaluated (NaN); 0 for intervals that were not estimated.
    component : ndarray of int, shape (n_intervals,)
        Index of the state with the largest error in each interval.
    points : tuple of ndarray
        Per interval, the reference points ``tau`` where the error was evaluated.
    values : tuple of ndarray
        Per interval, the scaled error at those points, shape ``(n_points, n_states)``.
    jump_rates : ndarray, shape (n_intervals - 1, n_states)
        At each inner breakpoint, ``|f(x, u+) - f(x, u-)|``: how fast a misplaced control jump
        there moves each state (zeros when jumps are not checked).
    jump_side : ndarray of int, shape (n_intervals,)
        -1 (+1) where the interval's error is the jump term of its left (right) end, which only
        a split can reduce; 0 elsewhere.
    switches : tuple of ndarray
        Per interval, where (``tau``) its control switches between its bounds inside the
        interval: with admissible controls the projection turns such a switch into error that
        only a split there removes (a higher degree oscillates around it). Empty without
        admissible controls.
    """

    errors: np.ndarray
    component: np.ndarray
    points: tuple[np.ndarray, ...]
    values: tuple[np.ndarray, ...]
    jump_rates: np.ndarray
    jump_side: np.ndarray
    switches: tuple[np.ndarray, ...] = ()

    @property
    def jump_dominated(self) -> np.ndarray:
        """Intervals whose error is a jump term, shape ``(n_intervals,)``."""
        return self.jump_side != 0


@runtime_checkable
class ErrorEstimate(Protocol):
    """The contract of an error estimate: per-interval errors of a phase's polynomials."""

    name: ClassVar[str]

    def estimate(
        self, polynomials: PhasePolynomials, intervals: Sequence[int] | None = None
    ) -> IntervalErrors:
        """Errors of every interval (or only of ``intervals``; the others get 0)."""
        ...


def _bounds(variables) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([v.bounds[0] for v in variables], dtype=float)
    hi = np.array([v.bounds[1] for v in variables], dtype=float)
    return lo, hi


@dataclass(frozen=True)
class _Sample:
    """Where one interval's error is evaluated and what the dynamics are evaluated at."""

    tau: np.ndarray  # evaluation points of the error
    t: np.ndarray  # times of the dynamics samples
    x: np.ndarray  # states at the dynamics samples
    u: np.ndarray  # (admissible) controls at the dynamics samples
    states: np.ndarray  # state polynomial at ``tau`` (scaling and bound checks)
    work: np.ndarray  # estimate-specific: derivative at midpoints, or values at LGR points


@dataclass(frozen=True)
class _Estimate:
    """Options every estimate shares (see the module docstring)."""

    scaling: Scaling = "relative"
    admissible: bool = True
    state_bounds: bool = True
    control_jumps: bool = True
    jump_threshold: float = 0.25
    cost: bool = True
    path_constraints: bool = True
    constraint_samples: int = DEFAULT_SAMPLES

    def __post_init__(self) -> None:
        owner = type(self).__name__
        check_positive(self.jump_threshold, f"{owner}: jump_threshold", 1.0, fix="0.25.")
        check_int(self.constraint_samples, f"{owner}: constraint_samples", 2, 1000, fix="use 20.")
        if self.scaling not in _SCALINGS:
            raise ProblemDefinitionError(
                describe(f"{owner}: scaling", f"one of {_SCALINGS}", self.scaling, "'relative'.")
            )
        for flag in ("admissible", "state_bounds", "control_jumps", "cost", "path_constraints"):
            if not isinstance(getattr(self, flag), bool):
                raise ProblemDefinitionError(
                    describe(f"{owner}: {flag}", "True or False", getattr(self, flag), "True.")
                )

    # -- what each estimate defines ------------------------------------------------------------

    def _sample(self, poly: PhasePolynomials, k: int) -> _Sample:
        raise NotImplementedError

    def _error(self, poly: PhasePolynomials, k: int, sample: _Sample, f: np.ndarray):
        raise NotImplementedError

    # -- shared ---------------------------------------------------------------------------------

    def _controls(self, poly: PhasePolynomials, u: np.ndarray) -> np.ndarray:
        if not self.admissible or not poly.phase.n_controls:
            return u
        lo, hi = _bounds(poly.phase.controls)
        return np.clip(u, lo, hi)

    def _scale(self, poly: PhasePolynomials, states: np.ndarray) -> np.ndarray:
        """Divisor of each state's error on one interval (rows: the interval's states)."""
        if self.scaling == "absolute":
            return np.ones(poly.phase.n_states)
        if self.scaling == "state-scale":
            return variable_scales(poly.phase.states)[0]
        return 1.0 + np.max(np.abs(states), axis=0)

    def estimate(
        self, polynomials: PhasePolynomials, intervals: Sequence[int] | None = None
    ) -> IntervalErrors:
        """Errors of every interval (or only of ``intervals``; the others get 0).

        Jumps of the control at breakpoints are checked only when every interval is estimated.
        """
        poly = polynomials
        mesh = poly.mesh
        nx = poly.phase.n_states
        wanted = list(range(mesh.n_intervals)) if intervals is None else list(intervals)
        samples = [self._sample(poly, k) for k in wanted]
        parts = [(s.t, s.x, s.u) for s in samples]
        with_cost = self.cost and bool(poly.phase.functions.integral_names) and bool(wanted)
        if with_cost:
            # The integrands at the nodes too, in the same CasADi call (a call costs ~0.3 ms).
            at_nodes = poly.scheme.at_nodes  # type: ignore[attr-defined]
            parts += [
                (poly.time(k, poly.nodes(k)), at_nodes(poly.states[k]), poly.controls[k])
                for k in wanted
            ]
        f, integrands = _dynamics(poly, parts)
        n = len(wanted)
        costs = (
            self._cost_errors(poly, wanted, samples, integrands[:n], integrands[n:])
            if with_cost
            else None
        )
        f = f[:n]
        errors = np.zeros(mesh.n_intervals)
        component = np.zeros(mesh.n_intervals, dtype=int)
        points: list[np.ndarray] = [np.zeros(0)] * mesh.n_intervals
        values: list[np.ndarray] = [np.zeros((0, nx))] * mesh.n_intervals
        scales: dict[int, np.ndarray] = {}
        for k, sample, fk in zip(wanted, samples, f, strict=True):
            error = self._error(poly, k, sample, fk)
            scales[k] = self._scale(poly, np.vstack([poly.states[k], sample.states]))
            error = np.where(np.isfinite(error), error / scales[k][None, :], np.inf)
            if error.size:
                flat = int(np.argmax(error))
                errors[k], component[k] = float(error.flat[flat]), flat % nx
            cost = costs.get(k) if costs is not None else None
            if cost is not None and cost.size:
                error = np.hstack([error, cost])
                errors[k] = max(errors[k], float(np.max(cost)))
            points[k], values[k] = sample.tau, error
        if (self.state_bounds or self.path_constraints) and wanted:
            # Bounds and path constraints hold at the nodes only; a sample between them beyond
            # a bound is error of its interval (relative to the bound, as the mesh tolerance).
            outside = check_polynomials(
                poly,
                wanted,
                samples=self.constraint_samples,
                admissible=self.admissible,
                states=self.state_bounds,
                path=self.path_constraints,
                # A control polynomial's overshoot is the refiner's business only through its
                # effect on the states: projected (admissible), or not at all.
                controls=False,
            ).intervals
            errors[wanted] = np.maximum(errors[wanted], outside[wanted])
        rates = np.zeros((max(mesh.n_intervals - 1, 0), nx))
        side = np.zeros(mesh.n_intervals, dtype=int)
        if self.control_jumps and intervals is None and mesh.n_intervals > 1:
            rates = self.jump_rates(poly)
            for k in wanted:
                for b, where in ((k - 1, -1), (k, 1)):
                    if not 0 <= b < mesh.n_intervals - 1:
                        continue
                    jump = (rates[b] * poly.dt_dtau(k) * 2.0 / scales[k]) ** 2
                    largest = float(np.max(jump))
                    if largest > errors[k]:
                        errors[k], component[k], side[k] = largest, int(np.argmax(jump)), where
        switches = tuple(
            self._switches(poly, k) if k in wanted and errors[k] > 0 else np.zeros(0)
            for k in range(mesh.n_intervals)
        )
        return IntervalErrors(
            errors, component, tuple(points), tuple(values), rates, side, switches
        )

    def _switches(self, poly: PhasePolynomials, k: int) -> np.ndarray:
        """Where interval ``k``'s control polynomial crosses the middle of its bounds while the
        projection clips it (a bang-bang switch the polynomial smooths over), as ``tau``."""
        if not self.admissible or not poly.phase.n_controls:
            return np.zeros(0)
        lo, hi = _bounds(poly.phase.controls)
        bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        if not np.any(bounded):
            return np.zeros(0)
        tau, _, interp_u = sample_matrices(
            poly.scheme, poly.mesh.degrees[k], self.constraint_samples
        )
        u = (interp_u @ poly.controls[k])[:, bounded]
        lo, hi = lo[bounded], hi[bounded]
        width = hi - lo
        clipped = np.max(np.maximum(u - hi, lo - u) / width, axis=0) > 1e-3
        spans = (np.max(u, axis=0) - np.min(u, axis=0)) / width > self.jump_threshold
        found: list[float] = []
        for j in np.flatnonzero(clipped & spans):
            side = u[:, j] - 0.5 * (lo[j] + hi[j])
            for i in np.flatnonzero(side[:-1] * side[1:] < 0):
                # Linear interpolation between the two samples around the crossing.
                a, b = side[i], side[i + 1]
                found.append(float(tau[i] + (tau[i + 1] - tau[i]) * a / (a - b)))
        return np.unique(np.round(found, 6))

    def _cost_errors(
        self,
        poly: PhasePolynomials,
        wanted: list[int],
        samples: list[_Sample],
        integrands: list[np.ndarray],
        at_nodes: list[np.ndarray],
    ) -> dict[int, np.ndarray]:
        """Error of each Lagrange integral, treated as a state ``q' = L`` that starts at 0 on
        every interval (its collocated value is the node quadrature the NLP uses), divided by
        ``1 + max |q|``."""
        out: dict[int, np.ndarray] = {}
        for k, sample, l_sample, l_node in zip(wanted, samples, integrands, at_nodes, strict=True):
            error, q = self._cost_error(poly, k, sample, l_sample, l_node)
            scale = 1.0 + np.max(np.abs(q), axis=0)
            out[k] = np.where(np.isfinite(error), error / scale[None, :], np.inf)
        return out

    def _cost_error(self, poly, k, sample, l_sample, l_node) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def jump_rates(self, polynomials: PhasePolynomials) -> np.ndarray:
        """``|f(t_b, x_b, u_b+) - f(t_b, x_b, u_b-)|`` at every inner breakpoint ``b``.

        ``u_b-`` is interval ``k``'s control polynomial at its end, ``u_b+`` interval
        ``k + 1``'s at its start (both made admissible). A switch that the mesh forced onto a
        breakpoint, when the optimal one lies up to one interval width ``h`` away, leaves a state
        error up to ``h`` times this rate: the refiners charge that to both neighbours. For a
        continuous control the rate is the (spectrally small) extrapolation error.
        """
        poly = polynomials
        mesh = poly.mesh
        n = mesh.n_intervals - 1
        if n <= 0:
            return np.zeros((0, poly.phase.n_states))
        x_b, u_minus, u_plus = [], [], []
        for k in range(n):
            x_end, u_end, _ = end_rows(poly.scheme, mesh.degrees[k])
            u_start = end_rows(poly.scheme, mesh.degrees[k + 1])[2]
            x_b.append(x_end @ poly.states[k])
            u_minus.append(u_end @ poly.controls[k])
            u_plus.append(u_start @ poly.controls[k + 1])
        t = poly.t0 + (poly.tf - poly.t0) * np.asarray(mesh.breakpoints[1:-1])
        x = np.vstack(x_b)
        plus, minus = (
            self._controls(poly, np.vstack(u_plus)),
            self._controls(poly, np.vstack(u_minus)),
        )
        f = evaluate_dynamics(
            poly.phase,
            np.concatenate([t, t]),
            np.vstack([x, x]),
            np.vstack([plus, minus]),
            poly.parameters,
        )
        rates = np.abs(f[:n] - f[n:])
        rates = np.where(np.isfinite(rates), rates, np.inf)
        # Only a switch counts: a control difference above jump_threshold of the control's range
        # (its bounds' width, or 1 + |u| when unbounded). Below it lie the extrapolation error of
        # a smooth control, the NLP's tolerance and the wandering of a control on a (nearly)
        # singular arc, none of which a finer mesh removes: counting them splits forever.
        lo, hi = _bounds(poly.phase.controls)
        width = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
        size = np.where(width > 0, width, 1.0 + np.maximum(np.abs(plus), np.abs(minus)))
        real = np.any(np.abs(plus - minus) > self.jump_threshold * size, axis=1)
        return np.where(real[:, None], rates, 0.0)


def _dynamics(poly: PhasePolynomials, parts) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Dynamics and integrands at every interval's samples in one call, split per interval."""
    if not parts:
        return [], []
    f, integrands = evaluate_continuous(
        poly.phase,
        np.concatenate([p[0] for p in parts]),
        np.vstack([p[1] for p in parts]),
        np.vstack([p[2] for p in parts]),
        poly.parameters,
    )
    out, out_l, start = [], [], 0
    for p in parts:
        rows = slice(start, start + p[0].size)
        out.append(f[rows])
        out_l.append(integrands[rows])
        start += p[0].size
    return out, out_l


@dataclass(frozen=True)
class MidpointResidual(_Estimate):
    """The seed paper's error: collocation residual at the midpoints between support points.

    ``R = | D_mid X - (dt/dtau) f(X_mid, U_mid, t_mid) |`` where ``X_mid``, ``U_mid`` are the
    state and control polynomials of the interval evaluated at the ``N`` midpoints of
    consecutive support points, and ``D_mid`` differentiates the state polynomial there.

    Parameters
    ----------
    scaling : {"relative", "absolute", "state-scale"}
        ``"absolute"`` is the paper's formula as printed (Zhong et al. 2018, §4);
        ``"relative"`` (default) divides state ``i``'s residual by ``1 + max |x_i|`` over the
        interval, so one tolerance means the same for states of any magnitude.
    admissible : bool
        Evaluate the dynamics (and the path constraints) with the interpolated control
        projected onto its bounds (default): that projection is the control a solution
        delivers and the simulation applies. The control polynomial through bang-bang node
        values overshoots its bounds between the nodes; projected, the switch it smooths over
        shows as state error, which only a finer mesh removes. Without it the estimate sees
        the overshooting polynomial, which can satisfy the dynamics to rounding while no
        admissible control does (a minimum-time problem with GPM reported "solved" 3.4e-3
        above its optimum that way).
    state_bounds : bool
        Count the state polynomial's excursions outside the state bounds between the nodes as
        error of their interval (default): bounds are enforced only at the nodes. Checked on
        ``constraint_samples`` equispaced points per interval, relative to ``1 + |bound|``
        (:mod:`freefloat.refinement.between_nodes`).
    path_constraints : bool
        The same for the path constraints, evaluated with the (admissible) interpolated
        control (default).
    constraint_samples : int
        Equispaced points per interval where bounds and path constraints are checked.
        Default 20.
    control_jumps : bool
        Charge each interval with its width times the jump of ``f`` caused by a control jump at
        its ends (default; see :meth:`jump_rates`). Without it, a switch the mesh pinned to a
        breakpoint is invisible to the estimate (the solution is consistent, just suboptimal).
    jump_threshold : float
        A control difference across a breakpoint counts as a jump when it exceeds this fraction
        of the control's range (the width of its bounds, or ``1 + |u|`` without bounds).
        Default 0.25: bang-bang switches count, singular-arc wandering does not.
    cost : bool
        Also estimate each Lagrange integral as a state ``q' = L`` starting at 0 on every
        interval (default): the objective is what a user reads, and a state error below the
        tolerance can leave a larger error in an integral of the control.

    References
    ----------
    Zhong, Shao, Xu, Sun, J. Harbin Inst. Technol. 50(4), 2018, §4. Darby, Hager, Rao,
    Optim. Control Appl. Meth. 32(4), 2011 (the same residual at midpoints).
    """

    name: ClassVar[str] = "midpoint-residual"

    def _sample(self, poly: PhasePolynomials, k: int) -> _Sample:
        tau, interp_x, diff_x, interp_u = midpoint_matrices(poly.scheme, poly.mesh.degrees[k])
        x = interp_x @ poly.states[k]
        u = self._controls(poly, interp_u @ poly.controls[k])
        return _Sample(tau, poly.time(k, tau), x, u, x, diff_x @ poly.states[k])

    def _error(self, poly: PhasePolynomials, k: int, sample: _Sample, f: np.ndarray):
        return np.abs(sample.work - poly.dt_dtau(k) * f)

    def _cost_error(self, poly, k, sample, l_sample, l_node):
        # q' at the midpoints is (dt/dtau) times the node interpolant of L there.
        interp_u = midpoint_matrices(poly.scheme, poly.mesh.degrees[k])[3]
        dt = poly.dt_dtau(k)
        where = tuple(float(v) for v in np.append(sample.tau, 1.0))
        q = dt * (node_integration_matrix(poly.scheme, poly.mesh.degrees[k], where) @ l_node)
        return np.abs(dt * (interp_u @ l_node - l_sample)), q


@dataclass(frozen=True)
class IntegrationError(_Estimate):
    """Patterson-Hager-Rao relative error: state polynomial vs integrated dynamics.

    On an interval of ``N`` nodes, take ``M = N + extra_points`` LGR points ``tau_1 .. tau_M``
    (``tau_1 = -1``) and ``tau_{M+1} = +1``. With ``X``, ``U`` the state and control polynomials
    there, the integrated state is ``X^(tau_j) = X(-1) + (dt/dtau) sum_l I_jl f(X_l, U_l, t_l)``
    (``I``: the LGR integration matrix), and the estimate is ``|X^ - X|`` at the ``M + 1`` points,
    scaled.

    Parameters
    ----------
    scaling, admissible, state_bounds, control_jumps, jump_threshold, cost, path_constraints, \
    constraint_samples
        As :class:`MidpointResidual`; ``"relative"`` is Patterson et al.'s eq. (31).
    extra_points : int
        ``M - N``; Patterson et al. use 1. More points sample the control polynomial more densely
        (a better estimate for high degrees at a small cost).

    References
    ----------
    Patterson, Hager, Rao, "A ph mesh refinement method for optimal control", Optim. Control
    Appl. Meth. 36(4):398-421, 2015, §3.
    """

    extra_points: int = 1
    name: ClassVar[str] = "integration-error"

    def __post_init__(self) -> None:
        super().__post_init__()
        fix = "use 1 (Patterson et al.)."
        check_int(self.extra_points, "IntegrationError: extra_points", 1, 50, fix=fix)

    def _sample(self, poly: PhasePolynomials, k: int) -> _Sample:
        n = poly.mesh.degrees[k]
        where, interp_x, interp_u, _ = integration_matrices(poly.scheme, n, n + self.extra_points)
        x = interp_x @ poly.states[k]
        u = self._controls(poly, interp_u @ poly.controls[k])
        return _Sample(where, poly.time(k, where[:-1]), x[:-1], u, x, x)

    def _error(self, poly: PhasePolynomials, k: int, sample: _Sample, f: np.ndarray):
        n = poly.mesh.degrees[k]
        integrate = integration_matrices(poly.scheme, n, n + self.extra_points)[3]
        x = sample.work
        return np.abs(x[0][None, :] + poly.dt_dtau(k) * (integrate @ f) - x)

    def _cost_error(self, poly, k, sample, l_sample, l_node):
        n = poly.mesh.degrees[k]
        integrate = integration_matrices(poly.scheme, n, n + self.extra_points)[3]
        where = tuple(float(v) for v in sample.tau)
        dt = poly.dt_dtau(k)
        q = dt * (node_integration_matrix(poly.scheme, n, where) @ l_node)
        return np.abs(dt * (integrate @ l_sample) - q), q


ESTIMATES = {"midpoint-residual": MidpointResidual, "integration-error": IntegrationError}
"""Error estimates by name (for configuration files)."""
