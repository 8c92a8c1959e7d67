"""Baseline refiners: p only (the paper's GPM baseline with Gauss) and h only."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Problem
from freefloat.refinement._common import FieldChecks, PhasePlan, refiner_init, refiner_step
from freefloat.refinement._intervals import PhasePolynomials
from freefloat.refinement.base import RefinementStep
from freefloat.refinement.estimates import (
    ErrorEstimate,
    IntegrationError,
    IntervalErrors,
    MidpointResidual,
)
from freefloat.refinement.formulas import capped_ratio, paper_p_increase
from freefloat.solution import Solution


@dataclass(frozen=True)
class POnly:
    """Raise the degree of every failing interval; never move a breakpoint.

    Started on one interval (``Mesh.uniform(1, 10)``) with the Gauss scheme, this is the seed
    paper's GPM baseline: one global polynomial whose number of nodes grows until the tolerance
    is met. The increase is the paper's ``N_sf = ceil(log10(e_max) - log10(eps)) + 1``, so the
    two methods of the paper's comparison differ only in what they may change.

    Parameters
    ----------
    tolerance : float
        Default 1e-6.
    max_degree : int
        Most nodes per interval; when every failing interval is there, the run stops with
        "tolerance not met". Default 150 (the NLP of a dense global polynomial grows with the
        square of the degree).
    estimate : ErrorEstimate
        Default :class:`MidpointResidual` (relative) without the jump term, which only a split
        could reduce.
    """

    tolerance: float = 1e-6
    max_degree: int = 150
    estimate: ErrorEstimate = field(default_factory=lambda: MidpointResidual(control_jumps=False))
    name: ClassVar[str] = "p-only"

    def __post_init__(self) -> None:
        check = FieldChecks(self)
        check.tolerance()
        check.degree("max_degree", low=2)
        check.estimate()

    init = refiner_init

    def step(
        self, problem: Problem, solution: Solution, meshes: tuple[Mesh, ...], state: Any
    ) -> RefinementStep:
        """Raise the degree of the failing intervals by ``N_sf``, up to ``max_degree``."""
        return refiner_step(self, problem, solution, meshes, state, self._plan)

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
