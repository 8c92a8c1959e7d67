"""The seed paper's hp-adaptive refiner (Zhong et al. 2018, §4; seed-spec §5)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Problem
from freefloat.refinement._common import FieldChecks, PhasePlan, refiner_init, refiner_step
from freefloat.refinement._intervals import PhasePolynomials, curvature_matrices
from freefloat.refinement.base import RefinementStep
from freefloat.refinement.estimates import ErrorEstimate, IntervalErrors, MidpointResidual
from freefloat.refinement.formulas import (
    curvature,
    curvature_ratio,
    density_split_points,
    jump_split_points,
    paper_p_increase,
    paper_split_count,
)
from freefloat.solution import Solution


@dataclass(frozen=True)
class HPAdaptive:
    """hp-adaptive refinement exactly as the seed paper's §4 (its choices made explicit).

    After each solve, for every interval whose error ``e_max`` exceeds ``tolerance``:

    1. take the state component with the largest error in that interval (the paper does not say
       which component; this one is where the refinement is needed) and its curvature
       ``k = |x''| / (1 + x'^2)^(3/2)`` at the nodes (derivatives with respect to ``tau``);
    2. if ``r = max k / mean k < r_max`` (smooth, evenly curved): **p**, add
       ``N_sf = ceil(log10(e_max) - log10(eps)) + 1`` nodes;
    3. otherwise **h**: split into ``n_k = 2 ceil(log10(e_max) - log10(eps))`` subintervals with
       boundaries at the quantiles ``F(tau_i) = i / n_k`` of ``F = int k^(1/3)`` (normalised),
       each with ``split_degree`` nodes;
    4. a p increase that would pass ``max_degree`` becomes an h split instead (the paper sets
       no maximum; without one a p-only run on a kink asks for hundreds of nodes); a split whose
       subintervals would be narrower than ``min_width`` becomes a p increase capped at
       ``max_degree``; an interval that can do neither is reported as stuck.

    Parameters
    ----------
    tolerance : float
        ``eps_d``, compared with the estimate of every interval. Default 1e-6.
    r_max : float
        Curvature-ratio threshold between p and h. The paper gives no value; the default 3.0
        came out of a sensitivity study over the library problems at 1e-6
        (``docs/refinement.md``): 1.5 needs the fewest mesh iterations (51 in all) but splits
        smooth intervals into 18% more points; 5 and above leave the decision to
        ``max_degree`` and take 72 iterations and 50% more time; 3 gives the fewest points of
        the fast settings (63 iterations, 2479 points) and the least time.
    min_degree : int
        Fewest nodes in an interval; subintervals and p increases never go below it. Default 3.
    max_degree : int
        Most nodes in an interval. Default 16.
    split_degree : int, optional
        Nodes of each new subinterval (the paper does not say); default ``min_degree``: the
        subintervals are small, and the p rule raises their degree where needed.
    estimate : ErrorEstimate
        Default :class:`MidpointResidual` with relative scaling (the paper's residual, scaled;
        ``MidpointResidual("absolute")`` is the paper's exact form).
    min_width : float
        Narrowest interval produced by a split, on normalised time. Default 1e-9.
    curvature_points : int
        Points of the grid ``F`` is integrated on, per interval. Default 201.

    References
    ----------
    Zhong, Shao, Xu, Sun, J. Harbin Inst. Technol. 50(4), 2018, §4. Darby, Hager, Rao,
    Optim. Control Appl. Meth. 32(4), 2011. Zhao, Tsiotras, JGCD 34(1), 2011 (density functions).
    """

    tolerance: float = 1e-6
    r_max: float = 3.0
    min_degree: int = 3
    max_degree: int = 16
    split_degree: int | None = None
    estimate: ErrorEstimate = field(default_factory=MidpointResidual)
    min_width: float = 1e-9
    curvature_points: int = 201
    name: ClassVar[str] = "hp-adaptive"

    def __post_init__(self) -> None:
        check = FieldChecks(self)
        check.tolerance()
        check.positive("r_max")
        if not self.r_max > 1:
            expected = "a ratio > 1 (max curvature / mean curvature is >= 1)"
            raise check.failure("r_max", expected, "use 3.0.")
        check.degree("min_degree")
        check.degree("max_degree", low=self.min_degree)
        if self.split_degree is not None:
            check.degree("split_degree", low=self.min_degree)
        check.estimate()
        check.min_width()
        check.degree("curvature_points", low=11)

    @classmethod
    def paper(cls, tolerance: float = 1e-3, **options: Any) -> HPAdaptive:
        """The paper's method with its estimate as printed: the absolute midpoint residual of
        the raw control polynomial, without freefloat's cost, between-node constraint and
        control-jump terms (``options``: the other
        fields, e.g. ``r_max``). The seed experiment uses ``tolerance=1e-3``."""
        estimate = MidpointResidual(
            scaling="absolute",
            admissible=False,
            state_bounds=False,
            path_constraints=False,
            control_jumps=False,
            cost=False,
        )
        return cls(tolerance=tolerance, estimate=estimate, **options)

    init = refiner_init

    def step(
        self, problem: Problem, solution: Solution, meshes: tuple[Mesh, ...], state: Any
    ) -> RefinementStep:
        """Estimate the error and apply the paper's p / h rule to every failing interval."""
        return refiner_step(self, problem, solution, meshes, state, self._rule)

    def _rule(self, poly: PhasePolynomials, errors: IntervalErrors, *_: object) -> PhasePlan:
        return self._plan(poly, errors)[0]

    def _plan(self, poly: PhasePolynomials, errors: IntervalErrors) -> tuple[PhasePlan, np.ndarray]:
        mesh = poly.mesh
        out = PhasePlan()
        ratios = np.full(mesh.n_intervals, np.nan)
        for k in range(mesh.n_intervals):
            n = mesh.degrees[k]
            lo, hi = mesh.breakpoints[k], mesh.breakpoints[k + 1]
            e = float(errors.errors[k])
            if e <= self.tolerance:
                out.add(hi, n)
                continue
            switches = errors.switches[k] if errors.switches else np.zeros(0)
            inside = switches[(switches > -0.98) & (switches < 0.98)]
            if inside.size and (hi - lo) * 0.01 >= self.min_width:
                # freefloat's addition: a bang-bang switch inside the interval (seen through
                # the admissible control) gets a breakpoint, so that each side holds its bound.
                out.add_split(lo, hi, inside, [n] * (inside.size + 1))
                out.actions["h"] += 1
                continue
            grid, first, second = curvature_matrices(poly.scheme, n, self.curvature_points)
            x = poly.states[k][:, int(errors.component[k])]
            # Curvature at rounding level (a straight line) is noise whose max/mean ratio means
            # nothing: a floor of 1e-8 (1 + max |x|) makes such an interval evenly curved.
            k_all = curvature(first @ x, second @ x) + 1e-8 * (1.0 + float(np.max(np.abs(x))))
            r = curvature_ratio(k_all[:n])
            ratios[k] = r
            raised = max(n + paper_p_increase(e, self.tolerance), self.min_degree)
            pieces = paper_split_count(e, self.tolerance)
            can_split = (hi - lo) / pieces >= self.min_width
            # A jump-dominated error (a control jump at an end) shrinks only with the width.
            want_h = r >= self.r_max or raised > self.max_degree or bool(errors.jump_dominated[k])
            if want_h and can_split:
                side = int(errors.jump_side[k])
                if side:
                    taus = jump_split_points(side, e, self.tolerance, pieces)
                else:
                    taus = density_split_points(grid, k_all[n:], pieces)
                degree = self.split_degree if self.split_degree is not None else self.min_degree
                out.add_split(lo, hi, taus, [degree] * pieces)
                out.actions["h"] += 1
            else:
                out.raise_or_keep(lo, hi, n, raised, self.max_degree, self.min_width)
        return out, ratios
