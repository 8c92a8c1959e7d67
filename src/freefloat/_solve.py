"""The solve driver: transcribe -> solve -> estimate -> refine, until done.

The driver owns the loop; a refiner (:mod:`freefloat.refinement`) only decides. Without a
refiner, :func:`solve` solves once on the given mesh.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, SolverError, describe
from freefloat._core.status import Status
from freefloat.diagnose import explain
from freefloat.mesh import Mesh
from freefloat.nlp import NLPSolver
from freefloat.problem import Problem
from freefloat.refinement import RefinementStep, Refiner, get_refiner
from freefloat.refinement.warm_start import dual_values, primal_values
from freefloat.solution import Solution, build_solution
from freefloat.transcription import Derivatives, Radau, Scheme, guess_values, transcribe
from freefloat.transcription.derivatives import as_derivatives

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
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ProblemDefinitionError(
                    describe(f"limits: {name}", "an int >= 1", value, "e.g. 25.")
                )
        wall = self.max_wall_time
        if isinstance(wall, bool) or not isinstance(wall, int | float) or not wall > 0:
            raise ProblemDefinitionError(
                describe("limits: max_wall_time", "seconds > 0", self.max_wall_time, "e.g. 60.")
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
    warm_start : str
        How the NLP was started: ``"guess"`` (the problem's guess), ``"primal"`` or
        ``"primal-dual"`` (from the previous solution); ``"+retry"`` when the first attempt
        failed and IPOPT was run again from the guess.
    actions : dict
        What the refiner decided after this solve (e.g. ``{"p": 3, "h": 1, "merge": 2}``).
    note : str
        The refiner's reason when it stopped.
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
    warm_start: str = ""
    actions: dict = field(default_factory=dict)
    note: str = ""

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
            "warm_start": self.warm_start,
            "actions": dict(self.actions),
            "note": self.note,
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
    """

    status: Status
    message: str
    solution: Solution | None
    history: tuple[MeshIteration, ...]
    wall_time: float
    extra: dict = field(default_factory=dict)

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
        IPOPT options over :data:`freefloat.nlp.IPOPT_DEFAULTS`.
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

    Returns
    -------
    Result
    """
    start = time.perf_counter()
    if not isinstance(problem, Problem):
        raise ProblemDefinitionError(
            describe(
                "solve: problem",
                "a freefloat Problem",
                type(problem).__name__,
                "wrap your phases in Problem(...).",
            )
        )
    scheme = Radau() if scheme is None else scheme
    limits = Limits() if limits is None else limits
    if isinstance(refiner, str):
        refiner = get_refiner(refiner)
    _check_arguments(limits, refiner, callback)
    mode = _warm_start_mode(warm_start)
    derivative_options = as_derivatives(derivatives)
    solver_options: dict[str, Any] = {} if expand is None else {"expand": bool(expand)}
    meshes = _initial_meshes(problem, mesh)
    _check_initial_size(meshes, limits)
    state = refiner.init(problem, meshes) if refiner is not None else None
    history: list[MeshIteration] = []
    solution: Solution | None = None
    previous: Solution | None = None  # the last solved NLP: the warm start of the next one
    seen: set[tuple[Mesh, ...]] = set()
    status, message = Status.FAILED, "not started"
    failed: Solution | None = None
    try:
        for iteration in range(limits.max_mesh_iterations):
            seen.add(meshes)
            t_build = time.perf_counter()
            values = primal_values(previous, meshes, scheme) if previous and mode else None
            transcription = transcribe(
                problem,
                meshes,
                scheme,
                auto_scale=auto_scale,
                initial_values=values,
                derivatives=derivative_options,
            )
            transcribe_time = time.perf_counter() - t_build
            duals = None
            if previous and mode == "primal-dual":
                duals = dual_values(previous, transcription)
            solver = NLPSolver(transcription.nlp, ipopt, **solver_options)
            solver.build(warm=duals is not None)
            build_time = time.perf_counter() - t_build
            started = "guess" if values is None else ("primal-dual" if duals else "primal")
            nlp_result = solver.solve(
                lam_z0=None if duals is None else duals[0],
                lam_g0=None if duals is None else duals[1],
            )
            solve_time = nlp_result.solve_time
            if nlp_result.status is not Status.SOLVED and values is not None:
                # A warm start can land where IPOPT fails; the guess is the documented fallback.
                guess = guess_point(problem, transcription)
                retry = solver.solve(z0=guess)
                solve_time += retry.solve_time
                started += "+retry"
                if retry.status is Status.SOLVED or nlp_result.status is Status.FAILED:
                    nlp_result = retry
            solution = build_solution(transcription, nlp_result)
            t_est = time.perf_counter()
            step: RefinementStep | None = None
            if refiner is not None and nlp_result.status is Status.SOLVED:
                step = refiner.step(problem, solution, meshes, state)
                state = step.state
                previous = solution
            estimate_time = time.perf_counter() - t_est
            row = MeshIteration(
                iteration=iteration,
                breakpoints=tuple(m.breakpoints for m in meshes),
                degrees=tuple(m.degrees for m in meshes),
                errors=step.errors if step is not None else (),
                max_error=step.max_error if step is not None else math.nan,
                n_points=sum(m.n_points for m in meshes),
                n_variables=transcription.nlp.n_variables,
                n_constraints=transcription.nlp.n_constraints,
                ipopt_iterations=nlp_result.iterations,
                nlp_status=nlp_result.status,
                nlp_message=nlp_result.message,
                objective=solution.objective,
                build_time=build_time,
                solve_time=solve_time,
                estimate_time=estimate_time,
                transcribe_time=transcribe_time,
                warm_start=started,
                actions=dict(step.extra.get("actions", {})) if step is not None else {},
                note=step.reason if step is not None and step.done else "",
            )
            history.append(row)
            if verbose:
                print(_progress_line(row), flush=True)
            if callback is not None:
                callback(row)
            if nlp_result.status is not Status.SOLVED:
                status = nlp_result.status
                message = f"NLP on mesh iteration {iteration}: {nlp_result.message}"
                if previous is not None:
                    # Keep the best iterate: the last mesh whose NLP was solved. The failed
                    # iterate stays available (extra["failed_solution"]) for diagnosis.
                    failed = solution
                    solution = previous
                    message += (
                        f"; the solution kept is mesh iteration {iteration - 1}'s "
                        f"(max error {history[-2].max_error:.3g})"
                    )
                break
            if step is None:
                status, message = Status.SOLVED, nlp_result.message
                break
            if step.done:
                if step.converged:
                    status, message = Status.SOLVED, f"mesh tolerance {refiner.tolerance:g} met"  # type: ignore[union-attr]
                else:
                    status, message = Status.TOLERANCE_NOT_MET, step.reason or "refiner stopped"
                break
            assert step.meshes is not None
            if tuple(step.meshes) in seen:
                status = Status.TOLERANCE_NOT_MET
                message = (
                    "the refiner proposed a mesh solved before (it would cycle); "
                    f"max error {step.max_error:.3g} > {refiner.tolerance:g}"  # type: ignore[union-attr]
                )
                break
            if sum(m.n_points for m in step.meshes) > limits.max_points:
                status = Status.TOLERANCE_NOT_MET
                message = f"next mesh would exceed max_points={limits.max_points}"
                break
            if time.perf_counter() - start > limits.max_wall_time:
                status = Status.TOLERANCE_NOT_MET
                message = f"max_wall_time={limits.max_wall_time:g} s reached"
                break
            if iteration + 1 == limits.max_mesh_iterations:
                status = Status.TOLERANCE_NOT_MET
                message = f"max_mesh_iterations={limits.max_mesh_iterations} reached"
                break
            meshes = tuple(step.meshes)
    except KeyboardInterrupt:
        # Ctrl-C or SIGTERM outside IPOPT (building, estimating): stop with what was done,
        # like IPOPT does for an interrupt inside it, instead of losing every mesh iteration.
        status = Status.INTERRUPTED
        message = f"interrupted during mesh iteration {len(history)}"
        if previous is not None:
            solution = previous
            message += "; the solution kept is the last solved mesh's"
    if status in (Status.INFEASIBLE, Status.FAILED) and (failed or solution) is not None:
        # IPOPT's status names no constraint: say which named ones (or which NaN) failed.
        why = explain(failed or solution)  # type: ignore[arg-type]
        if why:
            message = f"{message}; {why}"
    result = Result(
        status=status,
        message=message,
        solution=solution,
        history=tuple(history),
        wall_time=time.perf_counter() - start,
        extra={
            "refiner": refiner,
            "tolerance": getattr(refiner, "tolerance", None),
            "failed_solution": failed,
        },
    )
    if throw and not result.success:
        raise SolverError(f"solve failed: {result.status.value}: {result.message}")
    return result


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


def _progress_line(row: MeshIteration) -> str:
    err = "      -   " if math.isnan(row.max_error) else f"{row.max_error:10.3e}"
    intervals = sum(len(d) for d in row.degrees)
    return (
        f"mesh {row.iteration:3d}  intervals {intervals:4d}  points {row.n_points:6d}  "
        f"max error {err}  ipopt {row.ipopt_iterations:4d} it  "
        f"{row.build_time + row.solve_time + row.estimate_time:7.3f} s  {row.nlp_status.value}"
    )
