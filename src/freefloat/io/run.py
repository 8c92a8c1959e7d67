"""Solve a config end to end: build, solve, verify by simulation. The CLI and sweeps call this."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from freefloat._core.status import Status
from freefloat._solve import MeshIteration, Result, solve
from freefloat.io.build import (
    SolveSetup,
    build_robot,
    build_setup,
    build_task,
    problem_of,
    simulation_problem,
)
from freefloat.io.config import Config
from freefloat.models import FreeFloatingRobot
from freefloat.ocp import Problem
from freefloat.planning import CostTerms, PointToPoint
from freefloat.planning.capture import Capture
from freefloat.planning.size import estimate_cost
from freefloat.transcription.derivatives import (
    QUICK_CODE,
    VIRTUAL_MACHINE,
    compile_deferred,
    compiled_in_cache,
    compiles,
    compiling,
    defers_compile,
    interim_code,
    node_functions,
    usable_cores,
)
from freefloat.verify import Simulation, simulate


@dataclass(frozen=True)
class CaptureSimulation(Simulation):
    """The capture phase's simulation (every field of :class:`~freefloat.verify.Simulation`),
    with the detumble phase's, for a capture task with a detumble phase (``task.detumble``).

    Each phase is simulated on its own from its collocated initial state
    (``simulate(solution, phase=k)``): what ``Run.simulation`` is for a one-phase task, this is
    for the capture, so that the outputs written for the capture read it unchanged.

    Attributes
    ----------
    detumble : Simulation or None
        The detumble phase's simulation (DOP853, under its interpolated torques).
    detumble_solution : PhaseSolution or None
        The detumble phase of the solution (its controls drive ``detumble``).
    """

    detumble: Simulation | None = None
    detumble_solution: Any = None


@dataclass(frozen=True)
class Run:
    """One solved config: inputs, result, verification."""

    config: Config
    method: str
    robot: FreeFloatingRobot
    task: PointToPoint | Capture
    setup: SolveSetup
    result: Result
    simulation: Simulation | None
    """The independent simulation of the task's (first) phase; a :class:`CaptureSimulation`,
    which also holds the detumble phase's, for a capture with a detumble phase."""
    costs: CostTerms | None
    wall_time: float
    signal: int | None = None
    """The signal that interrupted the run (SIGINT or SIGTERM), if one did."""


def method_label(config: Config) -> str:
    """A short name of the config's method, e.g. ``radau/hp-adaptive``."""
    return f"{config.method.scheme}/{config.method.refiner}"


def run_config(
    config: Config,
    *,
    verbose: bool = False,
    label: str | None = None,
    callback: Any = None,
    robot: FreeFloatingRobot | None = None,
    progress: Callable[[str], None] | None = None,
) -> Run:
    """Build the task of ``config``, solve it with its method and re-simulate the solution.

    Parameters
    ----------
    config : Config
    verbose : bool
        Print one line per mesh iteration.
    label : str, optional
        Method name for reports (default ``scheme/refiner``).
    callback : callable, optional
        Called with each :class:`~freefloat.MeshIteration`.
    robot : FreeFloatingRobot, optional
        Reuse an already built robot (its CasADi Functions are cached on it).
    progress : callable, optional
        Called with a line of text before each build phase that may take long: the node
        derivatives of a robot the task warns about (:mod:`freefloat.planning.size`), a compile
        to C. Default: print the lines when ``verbose`` or a ``callback`` is given (the command
        line's progress), else nothing.
    """
    start = time.perf_counter()
    robot = build_robot(config) if robot is None else robot
    task = build_task(config, robot)
    setup = build_setup(config)
    # A capture with a [task.detumble] table solves both phases (task.detumble.problem()).
    problem = problem_of(task)
    if progress is None and (verbose or callback is not None):
        progress = _print
    if progress is not None:
        _announce_builds(problem, robot, setup, progress)

    def report(row: MeshIteration) -> None:
        if callback is not None:
            callback(row)

    with _watch_interrupts() as interrupted:
        result = solve(
            problem,
            setup.mesh,
            scheme=setup.scheme,
            refiner=setup.refiner,
            ipopt=setup.ipopt,
            limits=setup.limits,
            warm_start=setup.warm_start,
            derivatives=setup.derivatives,
            verbose=verbose,
            callback=report,
            bounds_between_nodes=setup.bounds_between_nodes,
        )
    if interrupted and result.status is not Status.SOLVED:
        result = dataclasses.replace(
            result,
            status=Status.INTERRUPTED,
            message=f"interrupted ({INTERRUPTS[interrupted[-1]]}): {result.message}",
        )
    if progress is not None:
        job = compiling(problem.phases[0], setup.derivatives)
        if compile_deferred(problem.phases[0], setup.derivatives):
            progress(
                "the compile to C starts in the background when this run has written its "
                "results, and fills the cache: the next run of this robot and cost starts compiled"
            )
        elif job is not None:
            progress(
                f"the compile to C runs in the background ({job.elapsed():.0f} s so far) and "
                "fills the cache: the next run of this robot and cost starts compiled"
            )
    simulation = costs = None
    if result.solution is not None and result.status in (
        Status.SOLVED,
        Status.TOLERANCE_NOT_MET,
    ):
        # jit = false: no compiled code at all, the simulation's dynamics included.
        code = "vm" if setup.derivatives.jit is False else "auto"
        simulation = simulate(result.solution, simulation_problem(task), code=code)
        if getattr(task, "detumble", None) is not None:
            # The detumble phase on its own, from its collocated initial state: both phases
            # are checked independently (the capture's simulation is the one above).
            second = simulate(result.solution, phase=1, code=code)
            fields = {f.name: getattr(simulation, f.name) for f in dataclasses.fields(Simulation)}
            simulation = CaptureSimulation(
                **fields, detumble=second, detumble_solution=result.solution.phase(1)
            )
        costs = task.cost_terms(result.solution)
    return Run(
        config=config,
        method=label or method_label(config),
        robot=robot,
        task=task,
        setup=setup,
        result=result,
        simulation=simulation,
        costs=costs,
        wall_time=time.perf_counter() - start,
        signal=interrupted[-1] if interrupted else None,
    )


def _print(line: str) -> None:
    print(line, flush=True)


def _announce_builds(
    problem: Problem, robot: FreeFloatingRobot, setup: SolveSetup, say: Callable[[str], None]
) -> None:
    """Say what the first mesh iteration will build before it builds it, when that is long.

    The solve driver builds the node derivatives on its first mesh and prints nothing until that
    mesh is solved: minutes of silence for a large robot. They are built here (the same Phase
    goes on to the driver, whose caches find them), between two lines. A compile to C is only
    announced, and left to the driver, which handles a failing compiler.
    """
    if setup.derivatives.method != "nodes":
        return
    phase = problem.phases[0]
    if compiled_in_cache(phase, setup.derivatives):
        return  # loaded in a moment, nothing built
    cost = estimate_cost(robot.n_joints, robot.planar, points=max(1, setup.mesh.n_points))
    if cost.slow:
        say(f"building the node derivatives ({robot.n_joints} joints): expect {cost.summary()}")
        begin = time.perf_counter()
        built = node_functions(phase)
        size = sum(f.n_instructions() for f in (built.jacobian, built.gradient, built.hessian))
        say(f"node derivatives built: {size:,} instructions in {time.perf_counter() - begin:.1f} s")
    if compiles(phase, setup.derivatives):
        built = node_functions(phase)
        size = sum(f.n_instructions() for f in (built.jacobian, built.gradient, built.hessian))
        if setup.derivatives.jit is True:
            say(
                f"compiling the node derivatives to C ({size:,} instructions, once per robot "
                "and cost, then cached) before solving: minutes and GBs of memory for a large "
                'robot; [method] jit = "auto" solves meanwhile, jit = false skips it'
            )
        elif defers_compile():
            say(
                f"solving {_MEANWHILE[interim_code(setup.derivatives)]}; the node derivatives "
                f"({size:,} instructions) compile to optimized C in the background after this "
                f"solve, once per robot and cost, then cached (with {usable_cores()} cores, a "
                "compile beside the solve would slow it)"
            )
        else:
            say(
                f"compiling the node derivatives to optimized C in the background ({size:,} "
                "instructions, once per robot and cost, then cached); solving meanwhile "
                f"{_MEANWHILE[interim_code(setup.derivatives)]}"
            )


_MEANWHILE = {
    VIRTUAL_MACHINE: "in CasADi's virtual machine",
    QUICK_CODE: "on TinyCC's unoptimized C (compiled in a second)",
}
"""How the announcement names what evaluates the nodes until the optimized compile is ready."""


INTERRUPTS: dict[int, str] = {signal.SIGINT: "Ctrl-C", signal.SIGTERM: "SIGTERM"}
"""The signals that interrupt a run (and how its message names them)."""


@contextlib.contextmanager
def _watch_interrupts() -> Iterator[list[int]]:
    """Record a Ctrl-C (SIGINT) or SIGTERM while solving, and raise KeyboardInterrupt for both.

    Inside IPOPT, CasADi catches the KeyboardInterrupt and IPOPT ends with
    ``NonIpopt_Exception_Thrown``, which the driver reports as ``failed``; with this record the
    run says ``interrupted`` instead (and the command line exits 130, or 143 for SIGTERM).
    Outside IPOPT the driver stops with what it has. SIGTERM (what ``kill``, ``timeout`` and
    job schedulers send) used to end the process at once and lose the run; it now takes the same
    path as Ctrl-C. Only the main thread can own signal handlers.
    """
    seen: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return
    previous = {number: signal.getsignal(number) for number in INTERRUPTS}

    def handler(signum, frame) -> None:
        before = previous[signum]
        if before is signal.SIG_IGN:
            return
        seen.append(signum)
        if callable(before):
            before(signum, frame)  # Python's default SIGINT handler raises KeyboardInterrupt
        raise KeyboardInterrupt

    for number, before in previous.items():
        if before is not None:  # None: a handler installed outside Python; leave it alone
            signal.signal(number, handler)
    try:
        yield seen
    finally:
        for number, before in previous.items():
            if before is not None:
                signal.signal(number, before)
