"""The ph refiner of Patterson, Hager & Rao (2015), with mesh reduction and hysteresis."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from freefloat._core.checks import check_positive
from freefloat.mesh import Mesh
from freefloat.ocp import Problem
from freefloat.refinement._common import (
    FieldChecks,
    PhasePlan,
    Region,
    overlaps,
    refiner_init,
    refiner_step,
)
from freefloat.refinement._intervals import PhasePolynomials
from freefloat.refinement.base import RefinementStep
from freefloat.refinement.estimates import ErrorEstimate, IntegrationError, IntervalErrors
from freefloat.refinement.formulas import jump_split_points, ph_degree_increase, ph_split_count
from freefloat.solution import PhaseSolution, Solution


@dataclass(frozen=True)
class PHAdaptive:
    """ph mesh refinement (Patterson, Hager & Rao 2015) with mesh reduction.

    For every interval with error ``e > tolerance`` and ``N`` nodes: raise the degree by
    ``P = ceil(log_N(e / eps))``; if ``N + P > max_degree``, split the interval instead into
    ``B = max(ceil((N + P) / min_degree), 2)`` equal subintervals of ``min_degree`` nodes
    (Patterson et al. §4, eqs. 37-38), or, with ``split_fraction = f``, of
    ``max(min_degree, round(f N))`` nodes.

    Mesh reduction (``reduce=True``), on intervals whose error is below
    ``reduce_below * tolerance``, in the same step as a refinement elsewhere:

    * **merge** runs of such neighbours into one interval of the larger degree, and
    * **lower** an interval's degree (never below ``min_degree``),

    each only when the *current* solution, interpolated onto the coarser interval, still has an
    estimated error below ``reduce_below * tolerance`` (the test predicts the coarse mesh's error
    from the solution in hand instead of from a convergence-rate model).

    Hysteresis, so that it never cycles: the band between ``reduce_below * tolerance`` and
    ``tolerance`` is left alone; a span that was coarsened and then fails is never coarsened
    again; and a proposal equal to any mesh solved before is re-planned without coarsening.

    Parameters
    ----------
    tolerance : float
        Relative error tolerance. Default 1e-6.
    min_degree, max_degree : int
        ``N_min`` and ``N_max``. Defaults 3 and 14: over the library problems 14 gave the
        fewest points on the hyper-sensitive problem (149 at 1e-7 against 174 with GPOPS-II's
        10) at the same total cost elsewhere (``docs/refinement.md``).
    estimate : ErrorEstimate
        Default :class:`IntegrationError` (Patterson et al.'s relative error).
    reduce : bool
        Coarsen where the error is far below the tolerance. Default True.
    reduce_below : float
        The hysteresis factor (0 < value < 1). Default 0.1.
    min_width : float
        Narrowest interval a split may create, on normalised time. Default 1e-9.
    split_fraction : float, optional
        ``None`` (default): the pieces of a split start at ``min_degree`` nodes, as in
        Patterson et al. A fraction ``f`` in ``(0, 1]``: they start at ``round(f N)`` nodes
        (at least ``min_degree``, at most ``max_degree``), ``N`` the degree of the interval
        split. Splits at a bang-bang switch or a control jump keep their rule. Where the
        interval was split because its smooth solution needed more than ``max_degree`` nodes,
        pieces of ``min_degree`` make a mesh less accurate than the one before, and the next
        NLP raises their degrees again; on the spatial reaches (tolerance 1e-6, tens of
        variables per node, where MUMPS's dense interval blocks make the NLPs costly) ``0.6``
        skips that mesh: 7-DOF reach 5 NLPs / 195 points against 6 / 203 (2.80 s against 3.50 s
        in-process, the mean of five alternated runs), dual arm 6 NLPs / 301 points, 13.1 s
        against 16.3 s (three), UR5 5 NLPs against 6, 7-DOF capture 5 against 8, each at the
        same local minimum (J within 8e-8 relative). The spatial examples set it.

    References
    ----------
    Patterson, Hager, Rao, "A ph mesh refinement method for optimal control", Optim. Control
    Appl. Meth. 36(4):398-421, 2015. Liu, Hager, Rao, J. Franklin Inst. 352(10), 2015 (mesh
    reduction by merging and degree lowering).
    """

    tolerance: float = 1e-6
    min_degree: int = 3
    max_degree: int = 14
    estimate: ErrorEstimate = field(default_factory=IntegrationError)
    reduce: bool = True
    reduce_below: float = 0.1
    min_width: float = 1e-9
    split_fraction: float | None = None
    name: ClassVar[str] = "ph-adaptive"

    def __post_init__(self) -> None:
        check = FieldChecks(self)
        check.tolerance()
        check.degree("min_degree", low=2)
        check.degree("max_degree", low=self.min_degree)
        check.estimate()
        if not isinstance(self.reduce, bool):
            raise check.failure("reduce", "True or False", "use True.")
        check.positive("reduce_below", upper=1.0)
        check.min_width()
        if self.split_fraction is not None:
            check_positive(
                self.split_fraction,
                "ph-adaptive: split_fraction",
                1.0,
                include_upper=True,
                fix="use a fraction of the split interval's degree, e.g. 0.6, or None.",
            )

    init = refiner_init

    def step(
        self, problem: Problem, solution: Solution, meshes: tuple[Mesh, ...], state: Any
    ) -> RefinementStep:
        """Estimate the error; refine failing intervals and coarsen over-resolved ones."""
        return refiner_step(self, problem, solution, meshes, state, self._plan)

    # -- the rule -------------------------------------------------------------------------------

    def _plan(
        self,
        poly: PhasePolynomials,
        errors: IntervalErrors,
        psol: PhaseSolution,
        frozen: tuple[Region, ...],
        allow_reduce: bool,
    ) -> PhasePlan:
        mesh = poly.mesh
        b, e = mesh.breakpoints, errors.errors
        quiet_level = self.reduce_below * self.tolerance
        reduce = allow_reduce and self.reduce
        quiet = [
            reduce and e[k] <= quiet_level and not overlaps(b[k], b[k + 1], frozen)
            for k in range(mesh.n_intervals)
        ]
        out = PhasePlan()
        k = 0
        while k < mesh.n_intervals:
            n, lo, hi = mesh.degrees[k], b[k], b[k + 1]
            if e[k] > self.tolerance:
                switches = errors.switches[k] if errors.switches else np.zeros(0)
                self._refine(out, lo, hi, n, float(e[k]), int(errors.jump_side[k]), switches)
                k += 1
                continue
            if not quiet[k]:
                out.add(hi, n)
                k += 1
                continue
            # A run of quiet intervals: merge greedily from the left, then lower the degree.
            last = k
            degree = n
            while last + 1 < mesh.n_intervals and quiet[last + 1]:
                trial = max(degree, mesh.degrees[last + 1])
                if not self._passes(poly, psol, errors, (k, last + 1), trial, quiet_level):
                    break
                last, degree = last + 1, trial
            hi = b[last + 1]
            lowered = degree
            while lowered > self.min_degree and self._passes(
                poly, psol, errors, (k, last), lowered - 1, quiet_level
            ):
                lowered -= 1
            out.add(hi, lowered)
            if last > k:
                out.actions["merge"] += last - k
            if lowered < degree:
                out.actions["lower"] += 1
            if last > k or lowered < degree:
                out.reduced.append((lo, hi))
            k = last + 1
        return out

    def _refine(
        self,
        out: PhasePlan,
        lo: float,
        hi: float,
        n: int,
        error: float,
        jump: int,
        switches: np.ndarray | None = None,
    ) -> None:
        switches = np.zeros(0) if switches is None else switches
        inside = switches[(switches > -0.98) & (switches < 0.98)]
        if inside.size and (hi - lo) * 0.01 >= self.min_width:
            # A bang-bang switch inside the interval: a breakpoint there lets each side hold its
            # bound (a higher degree only oscillates around the switch).
            out.add_split(lo, hi, inside, [n] * (inside.size + 1))
            out.actions["h"] += 1
            return
        # A jump-dominated error shrinks only with the width: always split those.
        raised = n + ph_degree_increase(error, self.tolerance, n)
        if raised <= self.max_degree and not jump:
            out.add(hi, raised)
            out.actions["p"] += 1
            return
        pieces = ph_split_count(max(raised, n), self.min_degree)
        if (hi - lo) / pieces >= self.min_width:
            if jump:
                taus = jump_split_points(jump, error, self.tolerance, pieces)
            else:
                taus = np.linspace(-1.0, 1.0, pieces + 1)[1:-1]
            out.add_split(lo, hi, taus, [self._piece_degree(n, bool(jump))] * pieces)
            out.actions["h"] += 1
        else:
            out.raise_or_keep(lo, hi, n, self.max_degree, self.max_degree, self.min_width)

    def _piece_degree(self, n: int, jump: bool) -> int:
        """Nodes of each piece when an interval of ``n`` nodes is split (``split_fraction``)."""
        if self.split_fraction is None or jump:
            # A jump-dominated error shrinks with the width, not with the degree.
            return self.min_degree
        degree = round(self.split_fraction * n)
        return int(min(max(degree, self.min_degree), self.max_degree))

    def _passes(
        self,
        poly: PhasePolynomials,
        psol,
        errors: IntervalErrors,
        span: tuple[int, int],
        degree: int,
        level: float,
    ) -> bool:
        """Whether intervals ``span[0]..span[1]`` merged into one of ``degree`` nodes would still
        have an estimated error at most ``level``: the solution interpolated onto it, plus the
        jump term of its outer ends at the merged width."""
        mesh = poly.mesh
        lo, hi = mesh.breakpoints[span[0]], mesh.breakpoints[span[1] + 1]
        inner = tuple(v for v in (lo, hi) if 0.0 < v < 1.0)
        index = 1 if lo > 0.0 else 0
        degrees = [1] * (len(inner) + 1)
        degrees[index] = degree
        candidate = Mesh((0.0, *inner, 1.0), tuple(degrees))
        projected = poly.projected(candidate, [index])
        if float(self.estimate.estimate(projected, [index]).errors[index]) > level:
            return False
        rates = errors.jump_rates
        ends = [b for b in (span[0] - 1, span[1]) if 0 <= b < rates.shape[0]]
        if not ends or not np.any(rates):
            return True
        duration = (poly.tf - poly.t0) * (hi - lo)
        scale = 1.0 + np.max(np.abs(projected.states[index]), axis=0)
        return float(np.max(np.max(rates[ends], axis=0) * duration / scale)) <= level
