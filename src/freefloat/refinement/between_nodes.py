"""Constraints between the collocation nodes: bounds and path constraints on dense samples.

Collocation enforces state and control bounds and path constraints at its nodes only (so do
GPOPS-II, PSOPT, MAPTOR and pycollo). Between the nodes the state polynomial can leave its
bounds, a path constraint can fail, and the control polynomial through bang-bang node values
overshoots its bounds. This module samples each interval densely (``samples`` equispaced points
per interval, 20 by default) and reports the worst excursion of every constraint: the error
estimates add it to the error of its interval, so that the refiners put points where a
constraint fails, and :func:`freefloat.solve` refuses "solved" while it exceeds the mesh
tolerance.

The control between the nodes is *admissible* by default: the control polynomial projected onto
the control bounds, ``clip(U(tau), u_min, u_max)``. That projection is the control a solution
delivers (``PhaseSolution.control``), the control the independent simulation applies and the one
the path constraints and the error estimates are evaluated with. The raw polynomial's overshoot
is still measured and reported (``control_overshoot``) but, being projected away, is not a
violation.

Scaling: an excess ``e`` beyond a bound ``b`` counts as ``e / (1 + |b|)``, the same relative
measure the mesh tolerance applies to the states (Patterson, Hager & Rao, Optim. Control Appl.
Meth. 36(4), 2015, eq. 31, with the bound standing for the state's magnitude where it is
reached). An equality path constraint counts ``|g - b| / (1 + |b|)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal

import numpy as np

from freefloat.collocation import interpolation_matrix
from freefloat.mesh import Mesh
from freefloat.ocp import Phase, Problem
from freefloat.refinement._intervals import PhasePolynomials, _mapped
from freefloat.solution import Solution
from freefloat.transcription import BoundWindow

DEFAULT_SAMPLES = 20
"""Equispaced samples per mesh interval where the constraints are checked."""

Kind = Literal["state", "path", "control"]


@dataclass(frozen=True)
class Violation:
    """The worst excursion of the constraints of one check.

    Attributes
    ----------
    constraint : str
        What failed, e.g. ``"state 'x' upper bound"`` or ``"path constraint 'g[1]'"``.
    kind : {"state", "path", "control"}
    phase : str
    interval : int
        Mesh interval of the sample.
    time : float
        Time of the sample.
    value : float
        The constrained quantity there.
    bound : float
        The bound it passes.
    excess : float
        How far beyond the bound, in the quantity's units (> 0).
    scaled : float
        ``excess / (1 + |bound|)``: what is compared with the mesh tolerance.
    """

    constraint: str
    kind: Kind
    phase: str
    interval: int
    time: float
    value: float
    bound: float
    excess: float
    scaled: float

    def describe(self) -> str:
        """One line: what, where, by how much."""
        return (
            f"{self.constraint} of phase '{self.phase}' by {self.excess:.3g} "
            f"({self.value:.10g} against {self.bound:.10g}; {self.scaled:.3g} relative) "
            f"at t = {self.time:.6g}, interval {self.interval}"
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return {
            "constraint": self.constraint,
            "kind": self.kind,
            "phase": self.phase,
            "interval": self.interval,
            "time": self.time,
            "value": self.value,
            "bound": self.bound,
            "excess": self.excess,
            "scaled": self.scaled,
        }


@dataclass(frozen=True)
class PhaseViolations:
    """The between-node check of one phase.

    Attributes
    ----------
    phase : str
    intervals : ndarray, shape (n_intervals,)
        Worst scaled excess of the counted constraints in each interval (0 where all hold;
        ``inf`` where a path constraint could not be evaluated).
    worst : Violation or None
        The worst counted excursion (None when every constraint holds everywhere sampled).
    control_overshoot : Violation or None
        With admissible controls: the raw control polynomial's worst excursion beyond its
        bounds, which the projection removes (reported, not counted).
    """

    phase: str
    intervals: np.ndarray
    worst: Violation | None
    control_overshoot: Violation | None


@dataclass(frozen=True)
class BetweenNodes:
    """The between-node check of a whole solution (or of its simulation).

    Attributes
    ----------
    source : {"interpolants", "simulation"}
        What was sampled: the solution's polynomials, or the independently simulated states
        (under the same admissible control).
    samples : int
        Samples per mesh interval; for a simulation, the points of its grid.
    admissible : bool
        Whether the control was projected onto its bounds.
    phases : tuple of PhaseViolations
    """

    source: str
    samples: int
    admissible: bool
    phases: tuple[PhaseViolations, ...]

    @property
    def worst(self) -> Violation | None:
        """The worst counted excursion over every phase."""
        found = [p.worst for p in self.phases if p.worst is not None]
        return max(found, key=lambda v: v.scaled) if found else None

    @property
    def max_violation(self) -> float:
        """Its scaled excess (0 when every constraint holds)."""
        worst = self.worst
        return 0.0 if worst is None else worst.scaled

    @property
    def control_overshoot(self) -> Violation | None:
        """The raw control polynomials' worst excursion, projected away (admissible only)."""
        found = [p.control_overshoot for p in self.phases if p.control_overshoot is not None]
        return max(found, key=lambda v: v.scaled) if found else None

    def holds(self, tolerance: float) -> bool:
        """True when the worst scaled excess is at most ``tolerance``."""
        return self.max_violation <= tolerance

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        worst, overshoot = self.worst, self.control_overshoot
        return {
            "source": self.source,
            ("samples_per_interval" if self.source == "interpolants" else "points"): self.samples,
            "admissible_control": self.admissible,
            "max_violation": self.max_violation,
            "worst": None if worst is None else worst.as_dict(),
            "control_overshoot": None if overshoot is None else overshoot.as_dict(),
        }


# -- the checks ----------------------------------------------------------------------------------


def check_solution(
    solution: Solution,
    problem: Problem | None = None,
    *,
    samples: int = DEFAULT_SAMPLES,
    admissible: bool = True,
) -> BetweenNodes:
    """State bounds, path constraints (and control bounds) between the nodes of a solution.

    Parameters
    ----------
    solution : Solution
    problem : Problem, optional
        Default: the problem the solution was transcribed from.
    samples : int
        Equispaced samples per mesh interval (at least 2).
    admissible : bool
        Project the control polynomial onto its bounds (the delivered control) before the
        path constraints see it; its raw overshoot is then reported, not counted.
    """
    problem = solution.transcription.problem if problem is None else problem
    phases = []
    for phase, sol in zip(problem.phases, solution.phases, strict=True):
        poly = PhasePolynomials.of_solution(phase, sol)
        phases.append(check_polynomials(poly, samples=samples, admissible=admissible))
    return BetweenNodes("interpolants", samples, admissible, tuple(phases))


def check_polynomials(
    poly: PhasePolynomials,
    intervals: Sequence[int] | None = None,
    *,
    samples: int = DEFAULT_SAMPLES,
    admissible: bool = True,
    states: bool = True,
    path: bool = True,
    controls: bool = True,
) -> PhaseViolations:
    """The check of one phase's polynomials (every interval, or only ``intervals``).

    ``states``, ``path`` and ``controls`` (the raw polynomial's bounds, counted only without
    ``admissible``) select what is counted; the others give 0.
    """
    mesh = poly.mesh
    wanted = list(range(mesh.n_intervals)) if intervals is None else list(intervals)
    t_rows, s_rows, x_rows, u_rows, owner = [], [], [], [], []
    for k in wanted:
        tau, interp_x, interp_u = sample_matrices(poly.scheme, mesh.degrees[k], samples)
        if k == mesh.n_intervals - 1:
            # The phase's final state too (a Radau support point; Gauss extrapolates to it). The
            # control there is the last interval's polynomial at its end.
            tau = np.append(tau, 1.0)
            interp_x = np.vstack([interp_x, _end_row(poly.scheme, mesh.degrees[k], True)])
            interp_u = np.vstack([interp_u, _end_row(poly.scheme, mesh.degrees[k], False)])
        t_rows.append(poly.time(k, tau))
        s_rows.append(tau)
        x_rows.append(interp_x @ poly.states[k])
        u_rows.append(interp_u @ poly.controls[k])
        owner.append(np.full(tau.size, k))
    if not wanted:
        return PhaseViolations(poly.phase.name, np.zeros(mesh.n_intervals), None, None)
    return check_samples(
        poly.phase,
        np.concatenate(t_rows),
        np.vstack(x_rows),
        np.vstack(u_rows),
        poly.parameters,
        np.concatenate(owner),
        n_intervals=mesh.n_intervals,
        admissible=admissible,
        states=states,
        path=path,
        controls=controls,
    )


def check_simulation(
    phase: Phase,
    mesh: Mesh,
    t0: float,
    tf: float,
    time: np.ndarray,
    states: np.ndarray,
    controls: np.ndarray,
    parameters: np.ndarray,
    *,
    admissible: bool = True,
    path: bool = True,
) -> BetweenNodes:
    """The check along a simulated motion of one phase (states integrated independently).

    ``controls`` are the raw control polynomials at ``time``; with ``admissible`` they are
    projected as in the simulation itself. ``path=False`` checks the state bounds only.
    """
    s = (np.asarray(time, dtype=float) - t0) / (tf - t0)
    owner = mesh.interval_of(np.clip(s, 0.0, 1.0))
    found = check_samples(
        phase,
        np.asarray(time, dtype=float),
        np.asarray(states, dtype=float),
        np.asarray(controls, dtype=float),
        np.asarray(parameters, dtype=float),
        np.asarray(owner, dtype=int),
        n_intervals=mesh.n_intervals,
        admissible=admissible,
        path=path,
    )
    return BetweenNodes("simulation", int(np.asarray(time).size), admissible, (found,))


def check_samples(
    phase: Phase,
    t: np.ndarray,
    x: np.ndarray,
    u: np.ndarray,
    p: np.ndarray,
    owner: np.ndarray,
    *,
    n_intervals: int,
    admissible: bool = True,
    states: bool = True,
    path: bool = True,
    controls: bool = True,
) -> PhaseViolations:
    """The check on given samples: times ``t`` (m,), states ``x`` (m, nx), raw controls
    ``u`` (m, nu), the interval ``owner`` (m,) of each sample."""
    lo_u, hi_u = _bounds(phase.controls)
    overshoot = None
    found: list[tuple[np.ndarray, Violation | None]] = []
    if phase.n_controls:
        excess_u = _excess(u, lo_u, hi_u)
        control = _worst("control", phase, phase.control_names, u, lo_u, hi_u, excess_u, t, owner)
        if admissible:
            overshoot = control[1]
            u = np.clip(u, lo_u, hi_u)
        elif controls:
            found.append(control)
    if states:
        lo_x, hi_x = _bounds(phase.states)
        excess_x = _excess(x, lo_x, hi_x)
        found.append(_worst("state", phase, phase.state_names, x, lo_x, hi_x, excess_x, t, owner))
    functions = phase.functions
    if path and functions.path_names:
        values = _path_values(phase, t, x, u, p)
        lo_g, hi_g = functions.path_bounds
        excess_g = _excess(values, lo_g, hi_g)
        found.append(
            _worst("path", phase, functions.path_names, values, lo_g, hi_g, excess_g, t, owner)
        )
    per_interval = np.zeros(n_intervals)
    for per_point, _ in found:
        np.maximum.at(per_interval, owner, per_point)
    violations = [v for _, v in found if v is not None]
    worst = max(violations, key=lambda v: v.scaled) if violations else None
    return PhaseViolations(phase.name, per_interval, worst, overshoot)


# -- helpers -------------------------------------------------------------------------------------


def passed_bounds(
    problem: Problem,
    solution: Solution,
    level: float,
    *,
    samples: int = DEFAULT_SAMPLES,
) -> tuple[tuple[BoundWindow, ...], ...]:
    """Per phase, a :class:`~freefloat.transcription.BoundWindow` for each interval and state
    whose state polynomial passes the state's bound by more than ``level`` (scaled as the check
    scales it) on ``samples`` equispaced points of the interval."""
    found: list[tuple[BoundWindow, ...]] = []
    for phase, sol in zip(problem.phases, solution.phases, strict=True):
        lo, hi = _bounds(phase.states)
        if not np.any(np.isfinite(lo) | np.isfinite(hi)):
            found.append(())
            continue
        poly = PhasePolynomials.of_solution(phase, sol)
        b = np.asarray(poly.mesh.breakpoints, dtype=float)
        windows: list[BoundWindow] = []
        for k in range(poly.mesh.n_intervals):
            _, interp_x, _ = sample_matrices(poly.scheme, poly.mesh.degrees[k], samples)
            excess = _excess(interp_x @ poly.states[k], lo, hi)
            windows += [
                BoundWindow(float(b[k]), float(b[k + 1]), int(j))
                for j in np.flatnonzero(np.max(excess, axis=0) > level)
            ]
        found.append(tuple(windows))
    return tuple(found)


def _bounds(variables) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([v.bounds[0] for v in variables], dtype=float)
    hi = np.array([v.bounds[1] for v in variables], dtype=float)
    return lo, hi


def _excess(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Scaled excess beyond the bounds, shape of ``values``; ``inf`` for non-finite values."""
    above = (values - hi[None, :]) / (1.0 + np.abs(np.where(np.isfinite(hi), hi, 0.0)))[None, :]
    below = (lo[None, :] - values) / (1.0 + np.abs(np.where(np.isfinite(lo), lo, 0.0)))[None, :]
    excess = np.maximum(np.maximum(above, below), 0.0)
    return np.where(np.isfinite(values), excess, np.inf)


def _worst(
    kind: Kind,
    phase: Phase,
    names: Sequence[str],
    values: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    excess: np.ndarray,
    t: np.ndarray,
    owner: np.ndarray,
) -> tuple[np.ndarray, Violation | None]:
    """Per-sample worst scaled excess, and the single worst excursion (None if none)."""
    if excess.size == 0:
        return np.zeros(t.size), None
    per_point = np.max(excess, axis=1)
    flat = int(np.argmax(excess))
    row, column = divmod(flat, excess.shape[1])
    scaled = float(excess[row, column])
    if not scaled > 0.0:
        return per_point, None
    value = float(values[row, column])
    below = bool(value < lo[column])  # False for NaN: reported against the upper bound
    bound = float(lo[column] if below else hi[column])
    side = "lower bound" if below else "upper bound"
    if lo[column] == hi[column]:
        side = "equality"
    label = {"state": "state", "control": "control", "path": "path constraint"}[kind]
    return per_point, Violation(
        constraint=f"{label} '{names[column]}' {side}",
        kind=kind,
        phase=phase.name,
        interval=int(owner[row]),
        time=float(t[row]),
        value=value,
        bound=bound,
        excess=abs(value - bound) if np.isfinite(value) else float("inf"),
        scaled=scaled,
    )


def _path_values(phase: Phase, t: np.ndarray, x: np.ndarray, u: np.ndarray, p: np.ndarray):
    n = t.size
    n_path = len(phase.functions.path_names)
    out = _mapped(phase.functions.path, n)(t[None, :], x.T, u.T, p)  # type: ignore[operator]
    values = np.asarray(out, dtype=float).reshape(n_path, n).T
    return np.where(np.isfinite(values), values, np.nan)


@lru_cache(maxsize=512)
def sample_matrices(scheme, n: int, samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Equispaced ``tau`` in ``[-1, 1)`` and the state and control interpolation matrices there.

    ``+1`` is left to the next interval, whose control holds there (a Radau control is not
    defined at its interval's end).
    """
    ps = scheme.points(n)
    tau = np.linspace(-1.0, 1.0, max(int(samples), 2) + 1)[:-1]
    return (
        tau,
        interpolation_matrix(np.asarray(ps.support), tau),
        interpolation_matrix(np.asarray(ps.nodes), tau),
    )


@lru_cache(maxsize=512)
def _end_row(scheme, n: int, support: bool) -> np.ndarray:
    ps = scheme.points(n)
    points = np.asarray(ps.support if support else ps.nodes)
    return interpolation_matrix(points, np.array([1.0]))
