"""The solve driver: transcribe -> solve -> estimate -> refine, until done.

The driver owns the loop; a refiner (:mod:`freefloat.refinement`) only decides. Without a
refiner, :func:`solve` solves once on the given mesh.
"""

from __future__ import annotations

import enum
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from freefloat._core.checks import check_int, check_positive
from freefloat._core.errors import ProblemDefinitionError, SolverError, describe
from freefloat._core.status import Status
from freefloat.diagnose import explain
from freefloat.mesh import Mesh
from freefloat.nlp import IPOPT_DEFAULTS, NLPSolver
from freefloat.ocp import Problem
from freefloat.refinement import RefinementStep, Refiner, get_refiner
from freefloat.refinement.between_nodes import (
    DEFAULT_SAMPLES,
    BetweenNodes,
    check_solution,
    passed_bounds,
)
from freefloat.refinement.warm_start import dual_values, primal_values
from freefloat.solution import Solution, build_solution
from freefloat.transcription import (
    BoundWindow,
    Derivatives,
    Radau,
    Scheme,
    Transcription,
    guess_values,
    transcribe,
)
from freefloat.transcription.blocks import BOUNDS_BETWEEN_NODES as BOUNDS_BETWEEN_NODES_BLOCK
from freefloat.transcription.derivatives import as_derivatives, start_deferred_compiles

DEFAULT_MESH = Mesh.uniform(10, 4)
"""Initial mesh when none is given: ten intervals of four points (GPOPS-II's default)."""

WARM_START_MODES = ("primal", "primal-dual")
"""What ``solve(warm_start=...)`` may carry from one mesh to the next (``False``: nothing)."""

DEFAULT_WARM_START = "primal-dual"
"""The mode ``warm_start=True`` means: primal values and multipliers.

Measured over the library problems with both adaptive refiners (``benchmarks/refinement.py``,
table in ``docs/refinement.md``): moving the multipliers too and starting IPOPT with its
warm-start options needs about a third fewer IPOPT iterations than the primal start alone.
"""


@dataclass(frozen=True)
class Limits:
    """When the refinement loop gives up.

    Parameters
    ----------
    max_mesh_iterations : int
        NLP solves, the first included.
    max_points : int
        Collocation points summed over every phase; an initial mesh above it is refused
        (``ProblemDefinitionError``), a proposed mesh above it stops the loop.
    max_wall_time : float
        Seconds; checked between mesh iterations.
    """

    max_mesh_iterations: int = 25
    max_points: int = 20_000
    max_wall_time: float = math.inf

    def __post_init__(self) -> None:
        for name in ("max_mesh_iterations", "max_points"):
            check_int(getattr(self, name), f"limits: {name}", 1, example=25)
        # inf is the default: no limit on the wall time.
        check_positive(
            self.max_wall_time,
            "limits: max_wall_time",
            include_upper=True,
            expected="seconds > 0",
            fix="e.g. 60.",
        )


@dataclass(frozen=True)
class MeshIteration:
    """One row of a solve's history.

    Attributes
    ----------
    iteration : int
        0 for the first solve.
    breakpoints, degrees : tuple of tuple
        The meshes of this iteration, one per phase.
    errors : tuple of ndarray
        Error estimate per interval (empty without a refiner).
    max_error : float
        NaN without a refiner.
    n_points : int
        Collocation points, all phases.
    n_variables, n_constraints : int
        NLP size.
    ipopt_iterations : int
    nlp_status : Status
    nlp_message : str
    objective : float
    build_time, solve_time, estimate_time : float
        Seconds: transcription and solver creation, IPOPT (all attempts), error estimation and
        refinement.
    transcribe_time : float
        The part of ``build_time`` spent transcribing (the rest creates the IPOPT solver).
    compile_time : float
        The part of ``build_time`` spent waiting for derivative code to compile to C
        (``Derivatives(jit=True)`` on an empty cache; ``jit="auto"`` never waits).
    derivative_code : str
        What evaluated the node derivatives: ``"vm"`` (CasADi's virtual machine),
        ``"tinycc"`` (unoptimized C, :mod:`freefloat.transcription.quick`), ``"compiled"``
        (the optimized libraries), or empty (CasADi differentiated the graph).
    warm_start : str
        How the NLP was started: ``"guess"`` (the problem's guess), ``"primal"`` or
        ``"primal-dual"`` (from the previous solution); ``"+retry"`` when the first attempt
        failed and IPOPT was run again from the guess.
    actions : dict
        What the refiner decided after this solve (e.g. ``{"p": 3, "h": 1, "merge": 2}``).
    note : str
        The refiner's reason when it stopped.
    between_nodes : float
        Worst excess of a state bound or path constraint between the nodes, relative to
        ``1 + |bound|`` (:mod:`freefloat.refinement.between_nodes`; 0 when all hold, NaN when
        the NLP failed).
    between_nodes_where : str
        What that excess is and where (empty when all hold).
    bound_rows : int
        Rows that imposed state bounds between the state points in this NLP
        (``solve(bounds_between_nodes="impose")``; 0 otherwise).
    """

    iteration: int
    breakpoints: tuple[tuple[float, ...], ...]
    degrees: tuple[tuple[int, ...], ...]
    errors: tuple[np.ndarray, ...]
    max_error: float
    n_points: int
    n_variables: int
    n_constraints: int
    ipopt_iterations: int
    nlp_status: Status
    nlp_message: str
    objective: float
    build_time: float
    solve_time: float
    estimate_time: float
    transcribe_time: float = 0.0
    compile_time: float = 0.0
    derivative_code: str = ""
    warm_start: str = ""
    actions: dict = field(default_factory=dict)
    note: str = ""
    between_nodes: float = math.nan
    between_nodes_where: str = ""
    bound_rows: int = 0

    @property
    def n_intervals(self) -> int:
        """Mesh intervals, all phases."""
        return sum(len(d) for d in self.degrees)

    @property
    def total_time(self) -> float:
        """Seconds of this mesh iteration: build, solve and estimate."""
        return self.build_time + self.solve_time + self.estimate_time

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return {
            "iteration": self.iteration,
            "breakpoints": [list(b) for b in self.breakpoints],
            "degrees": [list(d) for d in self.degrees],
            "errors": [np.asarray(e).tolist() for e in self.errors],
            "max_error": None if math.isnan(self.max_error) else self.max_error,
            "n_points": self.n_points,
            "n_variables": self.n_variables,
            "n_constraints": self.n_constraints,
            "ipopt_iterations": self.ipopt_iterations,
            "nlp_status": self.nlp_status.value,
            "nlp_message": self.nlp_message,
            "objective": self.objective,
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "estimate_time": self.estimate_time,
            "transcribe_time": self.transcribe_time,
            "compile_time": self.compile_time,
            "derivative_code": self.derivative_code,
            "warm_start": self.warm_start,
            "actions": dict(self.actions),
            "note": self.note,
            "between_nodes": None if math.isnan(self.between_nodes) else self.between_nodes,
            "between_nodes_where": self.between_nodes_where,
            "bound_rows": self.bound_rows,
        }


@dataclass(frozen=True)
class Result:
    """What :func:`solve` returns.

    Attributes
    ----------
    status : Status
        ``SOLVED`` when the NLP converged (and, with a refiner, the tolerance was met).
    message : str
        Human-readable reason.
    solution : Solution or None
        The last solution (None if no NLP could be solved at all).
    history : tuple of MeshIteration
    wall_time : float
        Seconds in :func:`solve`.
    stop : StopReason or None
        Why the loop stopped.
    tolerance : float or None
        The refiner's mesh tolerance (None without a refiner).
    failed_solution : Solution or None
        When an NLP failed after an earlier one was solved, the failed iterate (``solution``
        is then the earlier one); the diagnosis of the message reads it.
    between_nodes : BetweenNodes or None
        The state bounds and path constraints checked between the nodes of ``solution``
        (:func:`freefloat.refinement.between_nodes.check_solution`). With a refiner, "solved"
        requires its worst excess to be within the tolerance.
    """

    status: Status
    message: str
    solution: Solution | None
    history: tuple[MeshIteration, ...]
    wall_time: float
    stop: StopReason | None = None
    tolerance: float | None = None
    failed_solution: Solution | None = None
    between_nodes: BetweenNodes | None = None

    @property
    def success(self) -> bool:
        """True when ``status`` is ``SOLVED``."""
        return self.status.success

    @property
    def objective(self) -> float:
        """Objective of the last solution (NaN if none)."""
        return self.solution.objective if self.solution is not None else math.nan

    @property
    def meshes(self) -> tuple[Mesh, ...]:
        """Meshes of the last solve."""
        if self.solution is None:
            return ()
        return tuple(p.mesh for p in self.solution.phases)

    def phase(self, name: str | int = 0):
        """A phase of the last solution (see :meth:`Solution.phase`)."""
        if self.solution is None:
            raise SolverError(f"no solution: {self.message}")
        return self.solution.phase(name)

    def summary(self) -> str:
        """A few lines for a terminal."""
        last = self.history[-1] if self.history else None
        lines = [
            f"status          {self.status.value} ({self.message})",
            f"objective       {self.objective:.10g}",
            f"mesh iterations {len(self.history)}",
        ]
        if last is not None:
            lines += [
                f"points          {last.n_points}",
                f"max error       {last.max_error:.3g}",
                f"between nodes   {_between_line(self.between_nodes)}",
                f"NLP size        {last.n_variables} variables, {last.n_constraints} constraints",
            ]
        lines.append(f"wall time       {self.wall_time:.3f} s")
        return "\n".join(lines)


def solve(
    problem: Problem,
    mesh: Mesh | Sequence[Mesh] | None = None,
    *,
    scheme: Scheme | None = None,
    refiner: Refiner | str | None = None,
    ipopt: Mapping[str, Any] | None = None,
    limits: Limits | None = None,
    auto_scale: bool = True,
    warm_start: bool | str = True,
    expand: bool | None = None,
    derivatives: Derivatives | str | None = None,
    throw: bool = False,
    verbose: bool = False,
    callback: Callable[[MeshIteration], None] | None = None,
    bounds_between_nodes: str = "check",
) -> Result:
    """Solve an optimal control problem by direct collocation.

    Parameters
    ----------
    problem : Problem
    mesh : Mesh or sequence of Mesh, optional
        Initial mesh (one for all phases, or one per phase). Default :data:`DEFAULT_MESH`.
    scheme : Radau or Gauss, optional
        Default ``Radau()``.
    refiner : Refiner or str, optional
        Mesh refinement strategy (or its name, see :func:`freefloat.refinement.get_refiner`);
        without one, a single NLP is solved on ``mesh``.
    ipopt : mapping, optional
        IPOPT options over :data:`freefloat.nlp.IPOPT_DEFAULTS`. Without a ``tol`` of its own
        and with a refiner, IPOPT's ``tol`` is ``min(1e-8, NLP_TOLERANCE_RATIO * tolerance)``
        of the refiner: a mesh tolerance of 1e-7 gets ``tol = 1e-9`` (an NLP solved to 1e-8
        caps the accuracy of J near 1e-7 even on an exact mesh).
    limits : Limits, optional
        Stopping limits of the refinement loop.
    auto_scale : bool
        Scale variables from their bounds.
    warm_start : bool or {"primal", "primal-dual"}
        Start each NLP from the previous solution interpolated onto the new mesh: its primal
        values, or also its multipliers (IPOPT then runs with its warm-start options). ``True``
        means :data:`DEFAULT_WARM_START`; ``False`` starts every NLP from the problem's guess.
        A warm-started NLP that fails is run once more from the guess.
    expand : bool, optional
        Expand the NLP to SX before creating IPOPT (see :class:`freefloat.nlp.NLPSolver`);
        default: the NLP layer's default.
    derivatives : Derivatives or {"nodes", "graph"}, optional
        How the exact Jacobian and Hessian are computed: per-node Functions assembled by
        sparse scatter (the default), optionally compiled to C (``Derivatives(jit="auto")``)
        and threaded; or CasADi's differentiation of the whole graph (``"graph"``).
    throw : bool
        Raise :class:`~freefloat.SolverError` when the status is not ``SOLVED`` instead of
        returning a result with that status.
    verbose : bool
        Print one line per mesh iteration.
    callback : callable, optional
        Called with each :class:`MeshIteration` as it completes.
    bounds_between_nodes : {"check", "impose"}
        ``"check"`` (default): the state bounds are imposed at the state points and checked
        between them (the refiner adds points where they fail). ``"impose"``: also imposed
        between the state points, by linear rows at three points between each pair of
        consecutive support points of the intervals and states where a solved mesh passed
        them (:mod:`freefloat.transcription.bound_windows`), from
        the second mesh on and once the worst excess is at most :data:`IMPOSE_FROM`. Where
        states ride their bounds along arcs (a robot's joint rates), that replaces a long tail
        of meshes that chase the polynomial's bulge at the junctions: on the 7-DOF satellite
        reach 6 NLPs instead of 17 for the same optimum (``docs/refinement.md``).

    Returns
    -------
    Result
    """
    start = time.perf_counter()
    _check_problem(problem)
    limits = Limits() if limits is None else limits
    if isinstance(refiner, str):
        refiner = get_refiner(refiner)
    _check_arguments(limits, refiner, callback)
    if bounds_between_nodes not in BOUNDS_BETWEEN_NODES:
        raise ProblemDefinitionError(
            describe(
                "solve: bounds_between_nodes",
                " or ".join(repr(m) for m in BOUNDS_BETWEEN_NODES),
                repr(bounds_between_nodes),
                'use "impose" to impose the bounds between the state points where they fail.',
            )
        )
    settings = _Settings(
        problem=problem,
        scheme=Radau() if scheme is None else scheme,
        refiner=refiner,
        ipopt=_nlp_tolerance(ipopt, refiner),
        limits=limits,
        auto_scale=auto_scale,
        mode=_warm_start_mode(warm_start),
        derivatives=as_derivatives(derivatives),
        solver_options={} if expand is None else {"expand": bool(expand)},
        verbose=verbose,
        callback=callback,
        start=start,
        impose_bounds=bounds_between_nodes == "impose" and refiner is not None,
    )
    meshes = _initial_meshes(problem, mesh)
    _check_initial_size(meshes, limits)
    state = _init(settings, meshes)
    while state.stop is None:
        try:
            state = _step(settings, state)
            _report(settings, state.history[-1])
        except KeyboardInterrupt:
            state = _interrupted(state)
    result = _terminate(settings, state)
    start_deferred_compiles()  # jit="auto" on a small machine: compile for the next solve
    if throw and not result.success:
        raise SolverError(f"solve failed: {result.status.value}: {result.message}")
    return result


def _check_problem(problem: object) -> None:
    if not isinstance(problem, Problem):
        raise ProblemDefinitionError(
            describe(
                "solve: problem",
                "a freefloat Problem",
                type(problem).__name__,
                "wrap your phases in Problem(...).",
            )
        )


NLP_TOLERANCE_RATIO = 1e-2
"""IPOPT's ``tol`` over the mesh tolerance when the user does not set it (see :func:`solve`):
the NLP is solved two orders below what the error estimate compares, so that the estimate
measures the discretisation, not the NLP's residual."""


def _nlp_tolerance(ipopt: Mapping[str, Any] | None, refiner: Refiner | None) -> Any:
    """The IPOPT options with ``tol`` tied to the refiner's tolerance, unless given."""
    if refiner is None or not isinstance(ipopt or {}, Mapping) or "tol" in (ipopt or {}):
        return ipopt  # nothing to tie, or not options at all: NLPSolver names the mistake
    tolerance = getattr(refiner, "tolerance", None)
    if not isinstance(tolerance, float | int) or not tolerance > 0:
        return ipopt
    tied = min(float(IPOPT_DEFAULTS["tol"]), NLP_TOLERANCE_RATIO * float(tolerance))
    return {**(ipopt or {}), "tol": tied}


class StopReason(enum.Enum):
    """Why the loop of :func:`solve` stopped, and the status it gives.

    ``NLP_FAILED`` takes the NLP's own status (infeasible, failed, iteration limit).
    """

    NLP_SOLVED = "nlp solved"
    """No refiner: the one NLP converged."""
    TOLERANCE_MET = "tolerance met"
    """Every mesh interval meets the refiner's tolerance."""
    REFINER_STOPPED = "refiner stopped"
    """The refiner cannot improve further (its reason is in the message)."""
    CYCLE = "cycle"
    """The refiner proposed a mesh solved before."""
    BETWEEN_NODES = "constraints between nodes"
    """The refiner met its tolerance, yet a bound or path constraint fails between the nodes
    by more (an estimate that does not count them, e.g. the paper's as printed)."""
    MAX_POINTS = "max points"
    """The next mesh would exceed ``Limits.max_points``."""
    MAX_WALL_TIME = "max wall time"
    """``Limits.max_wall_time`` was reached (between meshes, or inside IPOPT)."""
    MAX_MESH_ITERATIONS = "max mesh iterations"
    """``Limits.max_mesh_iterations`` NLPs were solved."""
    NLP_FAILED = "nlp failed"
    """IPOPT did not converge on the last mesh."""
    INTERRUPTED = "interrupted"
    """Ctrl-C or SIGTERM."""

    @property
    def status(self) -> Status | None:
        """The status this reason gives (None for ``NLP_FAILED``: the NLP's own)."""
        return _STOP_STATUS.get(self)


_STOP_STATUS = {
    StopReason.NLP_SOLVED: Status.SOLVED,
    StopReason.TOLERANCE_MET: Status.SOLVED,
    StopReason.REFINER_STOPPED: Status.TOLERANCE_NOT_MET,
    StopReason.CYCLE: Status.TOLERANCE_NOT_MET,
    StopReason.BETWEEN_NODES: Status.TOLERANCE_NOT_MET,
    StopReason.MAX_POINTS: Status.TOLERANCE_NOT_MET,
    StopReason.MAX_WALL_TIME: Status.TOLERANCE_NOT_MET,
    StopReason.MAX_MESH_ITERATIONS: Status.TOLERANCE_NOT_MET,
    StopReason.INTERRUPTED: Status.INTERRUPTED,
}


@dataclass(frozen=True)
class _Settings:
    """What :func:`solve` was asked: fixed for the whole loop."""

    problem: Problem
    scheme: Scheme
    refiner: Refiner | None
    ipopt: Mapping[str, Any] | None
    limits: Limits
    auto_scale: bool
    mode: str
    derivatives: Derivatives
    solver_options: dict[str, Any]
    verbose: bool
    callback: Callable[[MeshIteration], None] | None
    start: float
    impose_bounds: bool = False


@dataclass(frozen=True)
class SolveState:
    """The loop's state between two mesh iterations (the optimistix pattern: init, step,
    terminate over frozen state).

    Attributes
    ----------
    meshes : tuple of Mesh
        The meshes the next iteration solves on.
    refiner_state : Any
        The refiner's own state.
    history : tuple of MeshIteration
    solution : Solution or None
        The solution the result will carry.
    previous : Solution or None
        The last solved NLP's solution: the warm start of the next one.
    failed : Solution or None
        The iterate of an NLP that failed after an earlier one was solved (for diagnosis).
    seen : frozenset
        Every mesh tuple solved so far.
    stop : StopReason or None
        Set when the loop is over.
    status : Status
    message : str
    """

    meshes: tuple[Mesh, ...]
    refiner_state: Any
    history: tuple[MeshIteration, ...] = ()
    solution: Solution | None = None
    previous: Solution | None = None
    failed: Solution | None = None
    seen: frozenset[tuple[Mesh, ...]] = frozenset()
    between_nodes: BetweenNodes | None = None
    previous_between_nodes: BetweenNodes | None = None
    bound_windows: tuple[tuple[BoundWindow, ...], ...] | None = None
    stop: StopReason | None = None
    status: Status = Status.FAILED
    message: str = "not started"


def _init(settings: _Settings, meshes: tuple[Mesh, ...]) -> SolveState:
    refiner = settings.refiner
    return SolveState(
        meshes=meshes,
        refiner_state=refiner.init(settings.problem, meshes) if refiner is not None else None,
    )


@dataclass(frozen=True)
class _Attempt:
    """One mesh iteration's NLP: its transcription, IPOPT's result and timings."""

    transcription: Any
    nlp: Any
    build_time: float
    transcribe_time: float
    solve_time: float
    started: str


def _step(settings: _Settings, state: SolveState) -> SolveState:
    """Solve on ``state.meshes``, estimate, record the row and decide whether to go on.

    Returns the new state; the caller reports the row (an interrupt in the user's callback
    then finds the row already recorded).
    """
    iteration = len(state.history)
    meshes = state.meshes
    attempt = _solve_nlp(settings, state)
    solution = build_solution(attempt.transcription, attempt.nlp)
    t_est = time.perf_counter()
    step: RefinementStep | None = None
    refiner_state, previous = state.refiner_state, state.previous
    between = state.between_nodes
    solved = attempt.nlp.status is Status.SOLVED
    windows = state.bound_windows
    if solved:
        between = _check_between_nodes(settings, solution)
        windows = _more_windows(settings, state, solution, between)
    if settings.refiner is not None and solved:
        step = settings.refiner.step(settings.problem, solution, meshes, refiner_state)
        refiner_state, previous = step.state, solution
    row = _row(iteration, meshes, attempt, solution, step, time.perf_counter() - t_est)
    row = replace(row, bound_rows=_bound_rows(attempt.transcription))
    if solved and between is not None:
        worst = between.worst
        row = replace(
            row,
            between_nodes=between.max_violation,
            between_nodes_where="" if worst is None else worst.describe(),
        )
    state = replace(
        state,
        refiner_state=refiner_state,
        history=(*state.history, row),
        solution=solution,
        previous=previous,
        seen=state.seen | {meshes},
        previous_between_nodes=state.between_nodes,
        between_nodes=between if solved else None,
        bound_windows=windows,
    )
    return _decide(settings, state, attempt.nlp, step)


def _report(settings: _Settings, row: MeshIteration) -> None:
    """The progress line and the user's callback, once the row is part of the state."""
    if settings.verbose:
        print(_progress_line(row), flush=True)
    if settings.callback is not None:
        settings.callback(row)


def _solve_nlp(settings: _Settings, state: SolveState) -> _Attempt:
    """Transcribe on the state's meshes, create IPOPT, solve (once more from the guess when a
    warm start fails)."""
    problem, previous = settings.problem, state.previous
    t_build = time.perf_counter()
    values = None
    if previous is not None and settings.mode:
        values = primal_values(previous, state.meshes, settings.scheme)
    transcription = transcribe(
        problem,
        state.meshes,
        settings.scheme,
        auto_scale=settings.auto_scale,
        initial_values=values,
        derivatives=settings.derivatives,
        bound_windows=state.bound_windows,
    )
    transcribe_time = time.perf_counter() - t_build
    duals = None
    if previous is not None and settings.mode == "primal-dual":
        duals = dual_values(previous, transcription)
    progress = (
        _NLPProgress(len(state.history), transcription, settings.derivatives)
        if settings.verbose
        else None
    )
    solver = NLPSolver(
        transcription.nlp, _ipopt_within(settings), progress=progress, **settings.solver_options
    )
    solver.build(warm=duals is not None)
    build_time = time.perf_counter() - t_build
    started = "guess" if values is None else ("primal-dual" if duals else "primal")
    result = solver.solve(
        lam_z0=None if duals is None else duals[0],
        lam_g0=None if duals is None else duals[1],
    )
    solve_time = result.solve_time
    out_of_time = result.message == "Maximum_WallTime_Exceeded"
    if result.status is not Status.SOLVED and values is not None and not out_of_time:
        # A warm start can land where IPOPT fails; the guess is the documented fallback.
        retry = solver.solve(z0=guess_point(problem, transcription))
        solve_time += retry.solve_time
        started += "+retry"
        if retry.status is Status.SOLVED or result.status is Status.FAILED:
            result = retry
    return _Attempt(transcription, result, build_time, transcribe_time, solve_time, started)


def _ipopt_within(settings: _Settings) -> Mapping[str, Any] | None:
    """The IPOPT options, with IPOPT's own wall-time limit set to what ``Limits`` has left.

    ``Limits.max_wall_time`` is otherwise checked only between meshes, so one long NLP could
    overrun it by its whole length. An explicit ``max_wall_time`` IPOPT option wins.
    """
    budget, options = settings.limits.max_wall_time, settings.ipopt
    if not math.isfinite(budget) or not isinstance(options or {}, Mapping):
        return options  # nothing to add, or not options at all: NLPSolver names the mistake
    if "max_wall_time" in (options or {}):
        return options
    left = max(budget - (time.perf_counter() - settings.start), 1e-3)
    return {**(options or {}), "max_wall_time": left}


def _row(
    iteration: int,
    meshes: tuple[Mesh, ...],
    attempt: _Attempt,
    solution: Solution,
    step: RefinementStep | None,
    estimate_time: float,
) -> MeshIteration:
    nlp = attempt.transcription.nlp
    return MeshIteration(
        iteration=iteration,
        breakpoints=tuple(m.breakpoints for m in meshes),
        degrees=tuple(m.degrees for m in meshes),
        errors=step.errors if step is not None else (),
        max_error=step.max_error if step is not None else math.nan,
        n_points=sum(m.n_points for m in meshes),
        n_variables=nlp.n_variables,
        n_constraints=nlp.n_constraints,
        ipopt_iterations=attempt.nlp.iterations,
        nlp_status=attempt.nlp.status,
        nlp_message=attempt.nlp.message,
        objective=solution.objective,
        build_time=attempt.build_time,
        solve_time=attempt.solve_time,
        estimate_time=estimate_time,
        transcribe_time=attempt.transcribe_time,
        compile_time=nlp.compile_time,
        derivative_code=nlp.derivative_code,
        warm_start=attempt.started,
        actions=dict(step.actions) if step is not None else {},
        note=step.reason if step is not None and step.done else "",
    )


def _decide(
    settings: _Settings, state: SolveState, nlp: Any, step: RefinementStep | None
) -> SolveState:
    """The state after a mesh iteration: stopped with a reason, or the next meshes."""
    iteration = len(state.history) - 1
    limits, tolerance = settings.limits, getattr(settings.refiner, "tolerance", math.nan)
    if nlp.status is not Status.SOLVED:
        return _nlp_failed(state, nlp, iteration)
    if step is None:
        return _stop(state, StopReason.NLP_SOLVED, nlp.message)
    if step.done:
        between = state.between_nodes
        if step.converged and between is not None and not between.holds(tolerance):
            worst = between.worst
            assert worst is not None
            return _stop(
                state,
                StopReason.BETWEEN_NODES,
                f"mesh tolerance {tolerance:g} met at the nodes, but between them "
                f"{worst.describe()} > {tolerance:g}; use an error estimate that counts bounds "
                "and path constraints (state_bounds, path_constraints)",
            )
        if step.converged:
            return _stop(state, StopReason.TOLERANCE_MET, f"mesh tolerance {tolerance:g} met")
        return _stop(state, StopReason.REFINER_STOPPED, step.reason or "refiner stopped")
    assert step.meshes is not None
    proposal = tuple(step.meshes)
    if proposal in state.seen:
        return _stop(
            state,
            StopReason.CYCLE,
            "the refiner proposed a mesh solved before (it would cycle); "
            f"max error {step.max_error:.3g} > {tolerance:g}",
        )
    if sum(m.n_points for m in proposal) > limits.max_points:
        return _stop(
            state, StopReason.MAX_POINTS, f"next mesh would exceed max_points={limits.max_points}"
        )
    if time.perf_counter() - settings.start > limits.max_wall_time:
        return _stop(
            state, StopReason.MAX_WALL_TIME, f"max_wall_time={limits.max_wall_time:g} s reached"
        )
    if iteration + 1 == limits.max_mesh_iterations:
        return _stop(
            state,
            StopReason.MAX_MESH_ITERATIONS,
            f"max_mesh_iterations={limits.max_mesh_iterations} reached",
        )
    return replace(state, meshes=proposal)


def _check_between_nodes(settings: _Settings, solution: Solution) -> BetweenNodes:
    """The between-node check of a solved mesh, with the refiner's estimate's view of the
    control (admissible or not) and sampling."""
    estimate = getattr(settings.refiner, "estimate", None)
    return check_solution(
        solution,
        settings.problem,
        samples=_constraint_samples(settings),
        admissible=getattr(estimate, "admissible", True),
    )


def _constraint_samples(settings: _Settings) -> int:
    """Samples per interval of the refiner's estimate's bound check."""
    estimate = getattr(settings.refiner, "estimate", None)
    return int(getattr(estimate, "constraint_samples", DEFAULT_SAMPLES))


BOUNDS_BETWEEN_NODES = ("check", "impose")
"""What ``solve(bounds_between_nodes=...)`` accepts."""

IMPOSE_FROM = 1e-3
"""``bounds_between_nodes="impose"`` adds windows once a mesh's worst between-node excess is at
most this, and never after the first NLP. Before that a mesh is too coarse for its excursions
to say where the bounds are ridden, and rows imposed there steer the next NLPs: measured on the
UR5 satellite reach, windows from the first mesh on end in its worse local minimum (J = 0.2812
against 0.2644); from the second, 6 NLPs instead of 11 and the same optimum. On the 7-DOF reach
this level starts them on the fifth mesh (6 NLPs, the same optimum); at 1e-2 (measured with
one point per gap) they start on the second and the reach ends in its worse minimum
(J = 0.0796 against 0.07525)."""

IMPOSE_ABOVE = 0.1
"""A window is added where the excess passes this fraction of the mesh tolerance."""


def _more_windows(
    settings: _Settings, state: SolveState, solution: Solution, between: BetweenNodes
) -> tuple[tuple[BoundWindow, ...], ...] | None:
    """The bound windows for the next mesh: the kept ones and those this solution asks for."""
    windows = state.bound_windows
    tolerance = getattr(settings.refiner, "tolerance", None)
    if not settings.impose_bounds or not state.history or not isinstance(tolerance, float | int):
        return windows
    if windows is None and between.max_violation > IMPOSE_FROM:
        return None
    new = passed_bounds(
        settings.problem,
        solution,
        IMPOSE_ABOVE * float(tolerance),
        samples=_constraint_samples(settings),
    )
    old = windows or ((),) * len(new)
    merged = tuple(
        tuple(dict.fromkeys((*kept, *added))) for kept, added in zip(old, new, strict=True)
    )
    return merged if any(merged) else windows


def _bound_rows(transcription: Transcription) -> int:
    """Rows imposing state bounds between the state points in ``transcription``."""
    return sum(
        block.size
        for layout in transcription.layout.phases
        for block in layout.blocks
        if block.name == BOUNDS_BETWEEN_NODES_BLOCK
    )


def _between_line(between: BetweenNodes | None) -> str:
    if between is None:
        return "not checked"
    worst = between.worst
    if worst is None:
        return f"every bound and path constraint holds ({between.samples} samples per interval)"
    return f"{worst.scaled:.3g}: {worst.describe()}"


def _stop(state: SolveState, reason: StopReason, message: str) -> SolveState:
    assert reason.status is not None
    return replace(state, stop=reason, status=reason.status, message=message)


def _nlp_failed(state: SolveState, nlp: Any, iteration: int) -> SolveState:
    """Stop after a failed NLP, keeping the last solved mesh's solution when there is one."""
    message = f"NLP on mesh iteration {iteration}: {nlp.message}"
    if nlp.message == "Maximum_WallTime_Exceeded":
        reason = StopReason.MAX_WALL_TIME
    elif nlp.status is Status.INTERRUPTED:
        reason = StopReason.INTERRUPTED
    else:
        reason = StopReason.NLP_FAILED
    if state.previous is None:
        return replace(state, stop=reason, status=nlp.status, message=message)
    # Out of time inside IPOPT with an earlier mesh solved: as when the time runs out between
    # meshes, that mesh's solution stands, short of the tolerance.
    timed_out = reason is StopReason.MAX_WALL_TIME
    status = Status.TOLERANCE_NOT_MET if timed_out else nlp.status
    # Keep the best iterate: the last mesh whose NLP was solved. The failed iterate stays
    # available (Result.failed_solution) for diagnosis.
    message += (
        f"; the solution kept is mesh iteration {iteration - 1}'s "
        f"(max error {state.history[-2].max_error:.3g})"
    )
    return replace(
        state,
        stop=reason,
        status=status,
        message=message,
        failed=state.solution,
        solution=state.previous,
        between_nodes=state.previous_between_nodes,
    )


def _interrupted(state: SolveState) -> SolveState:
    """Ctrl-C or SIGTERM outside IPOPT (building, estimating): stop with what was done, as
    IPOPT does for an interrupt inside it, instead of losing every mesh iteration."""
    message = f"interrupted during mesh iteration {len(state.history)}"
    solution = state.solution
    if state.previous is not None:
        solution = state.previous
        message += "; the solution kept is the last solved mesh's"
    return replace(
        state,
        stop=StopReason.INTERRUPTED,
        status=Status.INTERRUPTED,
        message=message,
        solution=solution,
    )


def _terminate(settings: _Settings, state: SolveState) -> Result:
    """The :class:`Result` of a stopped loop; failures name the constraints that failed."""
    message = state.message
    diagnosed = state.failed or state.solution
    if state.status in (Status.INFEASIBLE, Status.FAILED) and diagnosed is not None:
        # IPOPT's status names no constraint: say which named ones (or which NaN) failed.
        why = explain(diagnosed)
        if why:
            message = f"{message}; {why}"
    return Result(
        status=state.status,
        message=message,
        solution=state.solution,
        history=state.history,
        wall_time=time.perf_counter() - settings.start,
        stop=state.stop,
        tolerance=getattr(settings.refiner, "tolerance", None),
        between_nodes=state.between_nodes,
        failed_solution=state.failed,
    )


def _check_arguments(limits: object, refiner: object, callback: object) -> None:
    """Reject driver arguments of the wrong kind before any work is done."""
    if not isinstance(limits, Limits):
        raise ProblemDefinitionError(
            describe("solve: limits", "a freefloat.Limits", repr(limits), "pass Limits(...).")
        )
    if refiner is not None and not isinstance(refiner, Refiner):
        raise ProblemDefinitionError(
            describe(
                "solve: refiner",
                "an object with `tolerance`, `init` and `step` (the Refiner protocol)",
                type(refiner).__name__,
                "pass a refiner from freefloat.refinement, or None for a single solve.",
            )
        )
    if callback is not None and not callable(callback):
        raise ProblemDefinitionError(
            describe(
                "solve: callback",
                "a callable taking a MeshIteration",
                repr(callback),
                "pass a function or None.",
            )
        )


def _initial_meshes(problem: Problem, mesh: Mesh | Sequence[Mesh] | None) -> tuple[Mesh, ...]:
    if mesh is None:
        return (DEFAULT_MESH,) * len(problem.phases)
    if isinstance(mesh, Mesh):
        return (mesh,) * len(problem.phases)
    try:
        meshes = tuple(mesh)
    except TypeError:
        meshes = ()
    if len(meshes) != len(problem.phases) or not all(isinstance(m, Mesh) for m in meshes):
        raise ProblemDefinitionError(
            describe(
                "solve: mesh",
                f"a Mesh or {len(problem.phases)} Meshes (one per phase)",
                repr(mesh),
                "pass Mesh.uniform(n_intervals, degree) or one per phase.",
            )
        )
    return meshes


def _check_initial_size(meshes: tuple[Mesh, ...], limits: Limits) -> None:
    """Refuse a first mesh above ``limits.max_points`` before anything is transcribed.

    The loop stops when a *proposed* mesh exceeds the limit; the first one must obey it too,
    or e.g. ``Mesh.uniform(100000, 400)`` (40 million points) goes straight into transcription
    and runs until memory runs out.
    """
    points = sum(m.n_points for m in meshes)
    if points <= limits.max_points:
        return
    sizes = []
    for m in meshes[:3]:
        low, high = min(m.degrees), max(m.degrees)
        degree = f"{low}" if low == high else f"{low}-{high}"
        sizes.append(f"{m.n_intervals} intervals x {degree} points")
    if len(meshes) > 3:
        sizes.append(f"... ({len(meshes)} phases)")
    raise ProblemDefinitionError(
        describe(
            "solve: mesh",
            f"at most limits.max_points = {limits.max_points} collocation points (all phases)",
            f"{points} ({'; '.join(sizes)})",
            "start coarse and let the refiner add points where the error needs them "
            "(e.g. Mesh.uniform(10, 4)), or raise Limits(max_points=...).",
        )
    )


def _warm_start_mode(warm_start: object) -> str:
    """``""`` (no warm start), ``"primal"`` or ``"primal-dual"``."""
    if warm_start is True:
        return DEFAULT_WARM_START
    if warm_start is False:
        return ""
    if isinstance(warm_start, str) and warm_start in WARM_START_MODES:
        return warm_start
    raise ProblemDefinitionError(
        describe(
            "solve: warm_start",
            f"True, False or one of {WARM_START_MODES}",
            repr(warm_start),
            "use True (the measured default).",
        )
    )


def guess_point(problem: Problem, transcription) -> np.ndarray:
    """The scaled decision vector of the problem's guess on ``transcription``'s meshes."""
    values = tuple(
        guess_values(phase, disc)
        for phase, disc in zip(problem.phases, transcription.discretisations, strict=True)
    )
    nlp = transcription.nlp
    return np.clip(transcription.layout.pack(values), nlp.lbz, nlp.ubz)


PROGRESS_EVERY = 10.0
"""Seconds between two progress lines inside one long NLP (``verbose=True``)."""


class _NLPProgress:
    """Prints a line every :data:`PROGRESS_EVERY` seconds while IPOPT iterates on one mesh:
    its iteration count, the time spent, and whether derivative code is compiling meanwhile."""

    def __init__(self, mesh_iteration: int, transcription, derivatives: Derivatives) -> None:
        self.mesh_iteration = mesh_iteration
        self.transcription = transcription
        self.derivatives = derivatives
        self.start = self.last = time.perf_counter()

    def __call__(self, iteration: int, objective: float) -> None:
        now = time.perf_counter()
        if now - self.last < PROGRESS_EVERY:
            return
        self.last = now
        line = (
            f"mesh {self.mesh_iteration:3d}  ipopt iteration {iteration:4d}  "
            f"{now - self.start:6.0f} s  objective {objective:.6g}"
        )
        compiling = self._compiling()
        if compiling is not None:
            line += f"  (compiling derivative code to C for the next mesh: {compiling:.0f} s)"
        print(line, flush=True)

    def _compiling(self) -> float | None:
        from freefloat.transcription.derivatives import COMPILED_CODE, compiling

        nlp = self.transcription.nlp
        if nlp.derivative_code == COMPILED_CODE:
            return None
        for phase in self.transcription.problem.phases:
            job = compiling(phase, self.derivatives)
            if job is not None:
                return job.elapsed()
        return None


def _progress_line(row: MeshIteration) -> str:
    err = "      -   " if math.isnan(row.max_error) else f"{row.max_error:10.3e}"
    intervals = sum(len(d) for d in row.degrees)
    return (
        f"mesh {row.iteration:3d}  intervals {intervals:4d}  points {row.n_points:6d}  "
        f"max error {err}  ipopt {row.ipopt_iterations:4d} it  "
        f"{row.build_time + row.solve_time + row.estimate_time:7.3f} s  {row.nlp_status.value}"
        + (f"  [{row.derivative_code}]" if row.derivative_code else "")
        + (f"  compile {row.compile_time:.1f} s" if row.compile_time else "")
    )
