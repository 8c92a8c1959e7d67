"""Baseline refiners: p only (the paper's GPM baseline with Gauss) and h only."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Problem
from freefloat.refinement._common import (
    FieldChecks,
    PhasePlan,
    RefinerState,
    estimate_all,
    initial_state,
    refiner_init,
    refiner_step,
    run_step,
)
from freefloat.refinement._intervals import PhasePolynomials
from freefloat.refinement.base import RefinementStep
from freefloat.refinement.estimates import (
    ErrorEstimate,
    IntegrationError,
    IntervalErrors,
)
from freefloat.refinement.formulas import (
    capped_ratio,
    p_convergence_rate,
    paper_p_increase,
    projected_degree,
)
from freefloat.solution import Solution

DEFAULT_RATE_WINDOW = 3
"""Solves the p-only refiner's convergence rate is measured over (:func:`p_convergence_rate`)."""

STALL_FACTOR = 0.5
"""An error that fell by less than ``1 / STALL_FACTOR`` over the window is reported as stalled
(the stop itself is decided by the projected degree; this only words the message)."""


@dataclass(frozen=True)
class POnlyState:
    """What :class:`POnly` carries between steps.

    Attributes
    ----------
    common : RefinerState
        The state every refiner shares (the meshes solved so far).
    history : tuple of (int, float)
        Per solve, the largest degree among the failing intervals and the largest error.
    """

    common: RefinerState = field(default_factory=RefinerState)
    history: tuple[tuple[int, float], ...] = ()


@dataclass(frozen=True)
class POnly:
    """Raise the degree of every failing interval; never move a breakpoint.

    Started on one interval (``Mesh.uniform(1, 10)``) with the Gauss scheme, this is the seed
    paper's GPM baseline: one global polynomial whose number of nodes grows until the tolerance
    is met. The increase is the paper's ``N_sf = ceil(log10(e_max) - log10(eps)) + 1``, so the
    two methods of the paper's comparison differ only in what they may change.

    The rule is fed a state error (:class:`IntegrationError`), not the midpoint residual the
    hp refiner reads. The residual is a derivative: on one interval of degree ``N`` the support
    points crowd the ends with spacing ``~ 1/N^2``, where differentiating the polynomial
    multiplies its error by up to ``~ N^2`` (Markov's inequality). Measured on hyper-sensitive
    ``t_f = 50`` with a global polynomial, the residual is ``0.2 N^2`` times the state error
    (at ``N = 135``: 9.0e-6 at ``tau = -0.99992`` against a state error of 2.4e-9 measured
    against a degree-220 solution; the integration error reads 2.6e-9), so the residual asked
    for degrees past 150 where the solution was already accurate to 1e-9.

    It stops, with a message that gives the numbers, when the measured convergence cannot
    reach the tolerance within ``max_degree``: over the last ``rate_window`` solves the largest
    error fell ``rate`` decades per added node (:func:`p_convergence_rate`), and at that rate
    the tolerance needs a degree above ``max_degree`` (:func:`projected_degree`), at this solve
    and at the one before (one noisy solve does not decide). An error that fell by less than
    ``1 / STALL_FACTOR`` is reported as stalled: a non-smooth solution, which one polynomial
    resolves only algebraically, or an estimate at its noise floor (the message says which).
    The paper has no such test; without it a run that cannot converge spends the mesh
    iterations up to the cap (25) or ``max_degree``, each a dense NLP.

    Parameters
    ----------
    tolerance : float
        Default 1e-6.
    max_degree : int
        Most nodes per interval; when every failing interval is there, or the measured rate
        says the tolerance lies beyond it, the run stops with "tolerance not met". Default 150
        (the NLP of a dense global polynomial grows with the square of the degree).
    estimate : ErrorEstimate
        Default :class:`IntegrationError` without the jump term, which only a split could
        reduce. ``MidpointResidual(control_jumps=False)`` is the paper's residual (see above
        for why it is not the default here).
    rate_window : int or None
        Solves the convergence rate is measured over. Default :data:`DEFAULT_RATE_WINDOW`;
        ``None`` turns the test off (the paper's baseline as printed: it stops only at
        ``max_degree`` or a limit of the loop).
    """

    tolerance: float = 1e-6
    max_degree: int = 150
    estimate: ErrorEstimate = field(default_factory=lambda: IntegrationError(control_jumps=False))
    rate_window: int | None = DEFAULT_RATE_WINDOW
    name: ClassVar[str] = "p-only"

    def __post_init__(self) -> None:
        check = FieldChecks(self)
        check.tolerance()
        check.degree("max_degree", low=2)
        check.estimate()
        if self.rate_window is not None:
            check.degree("rate_window", low=1)

    def init(self, problem: Problem, meshes: tuple[Mesh, ...]) -> POnlyState:
        """State before the first solve."""
        return POnlyState(common=initial_state(meshes))

    def step(
        self, problem: Problem, solution: Solution, meshes: tuple[Mesh, ...], state: Any
    ) -> RefinementStep:
        """Raise the degree of the failing intervals by ``N_sf``, up to ``max_degree``; stop
        when the measured rate puts the tolerance beyond ``max_degree``."""
        own = state if isinstance(state, POnlyState) else POnlyState()
        polys, estimates = estimate_all(self.estimate, problem, solution)
        common = own.common if isinstance(state, POnlyState) else state
        step = run_step(
            self.tolerance, polys, estimates, solution.phases, tuple(meshes), common, self._plan
        )
        failing = [
            n
            for mesh, est in zip(meshes, estimates, strict=True)
            for n, e in zip(mesh.degrees, est.errors, strict=True)
            if not e <= self.tolerance
        ]
        largest = max((float(np.max(e.errors)) for e in estimates if e.errors.size), default=0.0)
        history = (*own.history, (max(failing, default=0), largest))
        step = replace(step, state=POnlyState(common=step.state, history=history))
        if step.done:
            return step
        why = self.out_of_reach(history)
        if why is None:
            return step
        stuck = {**step.actions, "p": 0, "stuck": len(failing)}
        return replace(step, done=True, meshes=None, reason=why, actions=stuck)

    def out_of_reach(self, history: tuple[tuple[int, float], ...]) -> str | None:
        """Why the tolerance cannot be reached within ``max_degree``, or None.

        Parameters
        ----------
        history : tuple of (int, float)
            Per solve, the largest failing degree and the largest error, oldest first.
        """
        if self.rate_window is None or self._projection(history[:-1]) is None:
            return None
        found = self._projection(history)
        if found is None:
            return None
        rate, n_then, e_then, e_now, needed = found
        n_last, e_last = history[-1]
        window = self.rate_window
        seen = f"{e_then:.2g} at degree {n_then}, at best {e_now:.2g} up to degree {n_last}"
        if e_now > STALL_FACTOR * e_then:
            # Rounding of the estimate itself (an integral of N terms) is about N eps; an error
            # far above it that does not fall is the solution, not noise.
            floor = n_last * float(np.finfo(float).eps)
            noise = (
                f"at its rounding floor (about N eps = {floor:.1e})"
                if e_now <= 1e3 * floor
                else f"far above its rounding floor (about N eps = {floor:.1e})"
            )
            return (
                f"p-only stalled: the largest error fell less than {1 / STALL_FACTOR:g}x over "
                f"the last {window} degree increases ({seen}; now {e_last:.2g}), {noise}; "
                f"a single polynomial converges this way on a non-smooth solution (a switch, a "
                f"corner, an active state bound), which only a split resolves (tolerance "
                f"{self.tolerance:g}, max_degree={self.max_degree})"
            )
        return (
            f"p-only cannot reach the tolerance {self.tolerance:g} within "
            f"max_degree={self.max_degree}: the largest error falls {rate:.3f} decades per added "
            f"node ({seen}), so about degree {needed:.0f} would be needed"
        )

    def _projection(
        self, history: tuple[tuple[int, float], ...]
    ) -> tuple[float, int, float, float, float] | None:
        """``(rate, N_then, e_then, e_now, projected degree)`` when the projection exceeds
        ``max_degree``, else None."""
        assert self.rate_window is not None  # our own invariant: callers check it
        measured = p_convergence_rate(history, self.rate_window)
        if measured is None:
            return None
        rate, n_then, e_then, e_now = measured
        needed = projected_degree(history[-1][0], e_now, self.tolerance, rate)
        return None if needed <= self.max_degree else (rate, n_then, e_then, e_now, needed)

    def _plan(self, poly: PhasePolynomials, errors: IntervalErrors, *_: object) -> PhasePlan:
        mesh = poly.mesh
        out = PhasePlan()
        for k, n in enumerate(mesh.degrees):
            hi, e = mesh.breakpoints[k + 1], float(errors.errors[k])
            if e <= self.tolerance:
                out.add(hi, n)
            elif n < self.max_degree:
                out.add(hi, min(n + paper_p_increase(e, self.tolerance), self.max_degree))
                out.actions["p"] += 1
            else:
                out.keep(hi, n, f"interval {k} is at max_degree={self.max_degree}")
        return out


@dataclass(frozen=True)
class HOnly:
    """Split every failing interval into equal parts of the same degree; never change a degree.

    The number of parts assumes the interpolation error of a degree-``N`` polynomial falls like
    ``h^(N+1)``: ``ceil((e / eps)^(1/(N+1)))``, at least 2 and at most ``max_split``.

    Parameters
    ----------
    tolerance : float
        Default 1e-6.
    degree : int, optional
        Nodes of every new subinterval; default: the degree of the interval split.
    max_split : int
        Most parts one interval is split into in one step. Default 10.
    estimate : ErrorEstimate
        Default :class:`IntegrationError`.
    min_width : float
        Narrowest interval a split may create, on normalised time. Default 1e-9.
    """

    tolerance: float = 1e-6
    degree: int | None = None
    max_split: int = 10
    estimate: ErrorEstimate = field(default_factory=IntegrationError)
    min_width: float = 1e-9
    name: ClassVar[str] = "h-only"

    def __post_init__(self) -> None:
        check = FieldChecks(self)
        check.tolerance()
        if self.degree is not None:
            check.degree("degree")
        check.degree("max_split", low=2)
        check.estimate()
        check.min_width()

    init = refiner_init

    def step(
        self, problem: Problem, solution: Solution, meshes: tuple[Mesh, ...], state: Any
    ) -> RefinementStep:
        """Split the failing intervals."""
        return refiner_step(self, problem, solution, meshes, state, self._plan)

    def _plan(self, poly: PhasePolynomials, errors: IntervalErrors, *_: object) -> PhasePlan:
        mesh = poly.mesh
        out = PhasePlan()
        for k, n in enumerate(mesh.degrees):
            lo, hi, e = mesh.breakpoints[k], mesh.breakpoints[k + 1], float(errors.errors[k])
            if e <= self.tolerance:
                out.add(hi, n)
                continue
            ratio = capped_ratio(e, self.tolerance)
            pieces = min(max(math.ceil(ratio ** (1.0 / (n + 1))), 2), self.max_split)
            if (hi - lo) / pieces < self.min_width:
                out.keep(hi, n, f"interval {k} is at min_width={self.min_width:g}")
                continue
            taus = np.linspace(-1.0, 1.0, pieces + 1)[1:-1]
            degree = n if self.degree is None else self.degree
            out.add_split(lo, hi, taus, [degree] * pieces)
            out.actions["h"] += 1
        return out
