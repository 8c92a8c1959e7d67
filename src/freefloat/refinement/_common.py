"""Machinery every refiner shares: the state it carries, checks of its fields, its ``init`` and
``step``, estimating all phases, building meshes.

A refiner's ``step`` (:func:`refiner_step`) estimates every phase, stops when every interval
meets the tolerance, and otherwise asks the refiner's own rule for a new mesh per phase: a refiner
keeps only that rule. This module guarantees the contract of :mod:`freefloat.refinement.base`
for all of them: a proposal is never the mesh it was given nor one solved before (the refiner
stops with a reason instead)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from freefloat._core import checks
from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.mesh import MAX_DEGREE, Mesh
from freefloat.ocp import Problem
from freefloat.refinement._intervals import PhasePolynomials
from freefloat.refinement.base import RefinementStep
from freefloat.refinement.estimates import ErrorEstimate, IntervalErrors
from freefloat.solution import PhaseSolution, Solution

Region = tuple[float, float]
"""A span ``(s_lo, s_hi)`` of normalised time."""


@dataclass(frozen=True)
class RefinerState:
    """What a refiner carries from one step to the next.

    Attributes
    ----------
    iteration : int
        Steps taken so far.
    seen : frozenset of tuple of Mesh
        Every set of meshes solved so far: a proposal among them would cycle.
    reduced : tuple of tuple of Region
        Per phase, the spans the last step coarsened (merged or lowered).
    frozen : tuple of tuple of Region
        Per phase, spans where coarsening is off for good: a coarsening there was followed by a
        failed interval (the hysteresis that keeps the ph refiner from cycling).
    """

    iteration: int = 0
    seen: frozenset = frozenset()
    reduced: tuple[tuple[Region, ...], ...] = ()
    frozen: tuple[tuple[Region, ...], ...] = ()


@dataclass
class PhasePlan:
    """A new mesh for one phase under construction, with what was done to it."""

    breakpoints: list[float] = field(default_factory=lambda: [0.0])
    degrees: list[int] = field(default_factory=list)
    actions: dict[str, int] = field(
        default_factory=lambda: {"p": 0, "h": 0, "merge": 0, "lower": 0, "stuck": 0}
    )
    stuck: list[str] = field(default_factory=list)
    reduced: list[Region] = field(default_factory=list)

    def add(self, end: float, degree: int) -> None:
        """Append an interval ending at ``end`` with ``degree`` nodes."""
        self.breakpoints.append(float(end))
        self.degrees.append(int(degree))

    def add_split(
        self, lo: float, hi: float, taus: Sequence[float] | np.ndarray, degrees: Sequence[int]
    ) -> None:
        """Append ``[lo, hi]`` split at reference points ``taus`` (``len(taus) + 1`` degrees)."""
        inner = [lo + 0.5 * (hi - lo) * (1.0 + float(t)) for t in taus]
        for end, degree in zip([*inner, hi], degrees, strict=True):
            self.add(end, degree)

    def keep(self, end: float, degree: int, why: str) -> None:
        """Append a failing interval ending at ``end`` unchanged: the rule cannot refine it,
        for the reason ``why`` (the step reports it when nothing else changes)."""
        self.add(end, degree)
        self.actions["stuck"] += 1
        self.stuck.append(why)

    def raise_or_keep(
        self, lo: float, hi: float, n: int, degree: int, max_degree: int, min_width: float
    ) -> None:
        """Append ``[lo, hi]`` (``n`` nodes), which the rule does not split, with ``degree`` nodes
        capped at ``max_degree``; unchanged, as stuck, when ``n`` is already ``max_degree`` (the
        note says it is too narrow to split: below ``min_width``)."""
        if n < max_degree:
            self.add(hi, min(degree, max_degree))
            self.actions["p"] += 1
        else:
            self.keep(
                hi,
                n,
                f"interval [{lo:.6g}, {hi:.6g}] is at max_degree={max_degree} and "
                f"min_width={min_width:g}",
            )

    def mesh(self) -> Mesh:
        """The mesh planned so far."""
        return Mesh(tuple(self.breakpoints), tuple(self.degrees))


@dataclass(frozen=True)
class FieldChecks:
    """The checks of one refiner's fields, each message naming the refiner and the field.

    The fields the refiners share (``tolerance``, ``estimate``, ``min_width``) are checked the
    same way in all of them; each refiner calls the checks in its own order from
    ``__post_init__``.
    """

    refiner: object

    @property
    def owner(self) -> str:
        """The refiner's class name, which every message starts with."""
        return type(self.refiner).__name__

    def tolerance(self) -> None:
        """Raise unless ``tolerance`` is a number in (0, 1)."""
        where = f"{self.owner}: tolerance"
        checks.check_positive(self._value("tolerance"), where, 1.0, fix="e.g. 1e-6.")

    def degree(self, name: str, low: int = 1) -> None:
        """Raise unless field ``name`` is an int in ``[low, MAX_DEGREE]``."""
        fix = "choose a number of collocation points per interval."
        checks.check_int(self._value(name), f"{self.owner}: {name}", low, MAX_DEGREE, fix=fix)

    def positive(self, name: str, upper: float = math.inf) -> None:
        """Raise unless field ``name`` is a number in ``(0, upper)``."""
        checks.check_positive(
            self._value(name), f"{self.owner}: {name}", upper, fix="see the docs."
        )

    def min_width(self) -> None:
        """Raise unless ``min_width`` (normalised time) is a number in (0, 0.5)."""
        self.positive("min_width", upper=0.5)

    def estimate(self) -> None:
        """Raise unless ``estimate`` implements :class:`ErrorEstimate`."""
        if not isinstance(self._value("estimate"), ErrorEstimate):
            raise self.failure(
                "estimate",
                "an error estimate (MidpointResidual() or IntegrationError())",
                "pass an object with an estimate(polynomials) method.",
            )

    def failure(self, name: str, expected: str, fix: str) -> ProblemDefinitionError:
        """The error for field ``name``, whose value is not ``expected``."""
        return ProblemDefinitionError(
            describe(f"{self.owner}: {name}", expected, self._value(name), fix)
        )

    def _value(self, name: str) -> object:
        return getattr(self.refiner, name)


def initial_state(meshes: tuple[Mesh, ...]) -> RefinerState:
    """The state before the first solve."""
    empty: tuple[tuple[Region, ...], ...] = tuple(() for _ in meshes)
    return RefinerState(reduced=empty, frozen=empty)


def estimate_all(
    estimate: ErrorEstimate, problem: Problem, solution: Solution
) -> tuple[tuple[PhasePolynomials, ...], tuple[IntervalErrors, ...]]:
    """Polynomials and error estimate of every phase of ``solution``."""
    polys = tuple(
        PhasePolynomials.of_solution(phase, psol)
        for phase, psol in zip(problem.phases, solution.phases, strict=True)
    )
    return polys, tuple(estimate.estimate(p) for p in polys)


def overlaps(lo: float, hi: float, regions: Sequence[Region]) -> bool:
    """True when ``(lo, hi)`` overlaps one of ``regions`` (touching ends do not count)."""
    return any(lo < r_hi and r_lo < hi for r_lo, r_hi in regions)


class RefinerFields(Protocol):
    """What the shared step reads of a refiner: its tolerance and its error estimate."""

    @property
    def tolerance(self) -> float: ...

    @property
    def estimate(self) -> ErrorEstimate: ...


PlanPhase = Callable[
    [PhasePolynomials, IntervalErrors, PhaseSolution, tuple[Region, ...], bool], PhasePlan
]
"""``(polynomials, errors, phase solution, frozen regions, allow_reduce) -> PhasePlan``: a
refiner's own rule for one phase (a rule that never coarsens ignores the last three)."""


# Bound as every refiner's ``init`` (``init = refiner_init`` in the class body), so its docstring
# is theirs.
def refiner_init(self, problem: Problem, meshes: tuple[Mesh, ...]) -> RefinerState:
    """State before the first solve."""
    return initial_state(meshes)


def refiner_step(
    refiner: RefinerFields,
    problem: Problem,
    solution: Solution,
    meshes: tuple[Mesh, ...],
    state: RefinerState | None,
    rule: PlanPhase,
) -> RefinementStep:
    """A refiner's ``step``: estimate every phase with ``refiner.estimate``, then stop or plan
    every phase with ``rule`` (:func:`run_step`)."""
    polys, estimates = estimate_all(refiner.estimate, problem, solution)
    return run_step(
        refiner.tolerance, polys, estimates, solution.phases, tuple(meshes), state, rule
    )


def run_step(
    tolerance: float,
    polys: tuple[PhasePolynomials, ...],
    estimates: tuple[IntervalErrors, ...],
    phases: tuple[PhaseSolution, ...],
    meshes: tuple[Mesh, ...],
    state: RefinerState | None,
    plan_phase: PlanPhase,
) -> RefinementStep:
    """Decide, from per-phase estimates, whether to stop or which meshes to solve next.

    ``plan_phase`` is the refiner's own rule. A proposal that repeats an earlier mesh is planned
    again without coarsening; if it still repeats one (or is the current mesh), the step stops
    and says why.
    """
    state = initial_state(meshes) if state is None else state
    errors = tuple(e.errors for e in estimates)
    seen = state.seen | {meshes}
    components = tuple(e.component.copy() for e in estimates)
    largest = max((float(np.max(e)) for e in errors if e.size), default=0.0)
    if largest <= tolerance:
        return RefinementStep(
            done=True,
            converged=True,
            meshes=None,
            errors=errors,
            state=replace(state, iteration=state.iteration + 1, seen=seen),
            reason=f"every interval meets the tolerance {tolerance:g}",
            components=components,
        )
    frozen = _update_frozen(state, polys, estimates, tolerance)
    plans: list[PhasePlan] = []
    for allow_reduce in (True, False):
        plans = [
            plan_phase(p, e, s, frozen[i], allow_reduce)
            for i, (p, e, s) in enumerate(zip(polys, estimates, phases, strict=True))
        ]
        proposal = tuple(plan.mesh() for plan in plans)
        if proposal not in seen:
            break
        if not any(plan.actions["merge"] or plan.actions["lower"] for plan in plans):
            break
    proposal = tuple(plan.mesh() for plan in plans)
    actions = {key: sum(plan.actions[key] for plan in plans) for key in plans[0].actions}
    stuck = [note for plan in plans for note in plan.stuck]
    next_state = RefinerState(
        iteration=state.iteration + 1,
        seen=seen,
        reduced=tuple(tuple(plan.reduced) for plan in plans),
        frozen=frozen,
    )
    if proposal == meshes or proposal in seen:
        why = "; ".join(stuck[:5]) if stuck else "the refiner proposed a mesh it had solved"
        return RefinementStep(
            done=True,
            converged=False,
            meshes=None,
            errors=errors,
            state=next_state,
            reason=f"cannot refine further: {why} (max error {largest:.3g} > {tolerance:g})",
            actions=actions,
            components=components,
        )
    return RefinementStep(
        done=False,
        converged=False,
        meshes=proposal,
        errors=errors,
        state=next_state,
        reason="",
        actions=actions,
        components=components,
    )


def _update_frozen(
    state: RefinerState,
    polys: tuple[PhasePolynomials, ...],
    estimates: tuple[IntervalErrors, ...],
    tolerance: float,
) -> tuple[tuple[Region, ...], ...]:
    """Freeze every region coarsened by the last step where an interval now fails."""
    reduced = state.reduced or tuple(() for _ in polys)
    frozen_in = state.frozen or tuple(() for _ in polys)
    frozen: list[tuple[Region, ...]] = []
    for poly, est, regions, old in zip(polys, estimates, reduced, frozen_in, strict=True):
        b = poly.mesh.breakpoints
        failed = [
            (b[k], b[k + 1]) for k in range(poly.mesh.n_intervals) if est.errors[k] > tolerance
        ]
        newly = tuple(r for r in regions if overlaps(r[0], r[1], failed))
        frozen.append(tuple(old) + newly)
    return tuple(frozen)
