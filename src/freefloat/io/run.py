"""Solve a config end to end: build, solve, verify by simulation. The CLI and sweeps call this."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from freefloat._core.status import Status
from freefloat._solve import MeshIteration, Result, solve
from freefloat.io.build import SolveSetup, build_robot, build_setup, build_task
from freefloat.io.config import Config
from freefloat.models import FreeFloatingRobot
from freefloat.planning import CostTerms, PointToPoint
from freefloat.verify import Simulation, simulate


@dataclass(frozen=True)
class Run:
    """One solved config: inputs, result, verification."""

    config: Config
    method: str
    robot: FreeFloatingRobot
    task: PointToPoint
    setup: SolveSetup
    result: Result
    simulation: Simulation | None
    costs: CostTerms | None
    wall_time: float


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
    """
    start = time.perf_counter()
    robot = build_robot(config) if robot is None else robot
    task = build_task(config, robot)
    setup = build_setup(config)

    def report(row: MeshIteration) -> None:
        if callback is not None:
            callback(row)

    with _watch_interrupts() as interrupted:
        result = solve(
            task.problem(),
            setup.mesh,
            scheme=setup.scheme,
            refiner=setup.refiner,
            ipopt=setup.ipopt,
            limits=setup.limits,
            warm_start=setup.warm_start,
            derivatives=setup.derivatives,
            verbose=verbose,
            callback=report,
        )
    if interrupted and result.status is not Status.SOLVED:
        result = dataclasses.replace(
            result,
            status=Status.INTERRUPTED,
            message=f"interrupted (Ctrl-C): {result.message}",
        )
    simulation = costs = None
    if result.solution is not None and result.status in (
        Status.SOLVED,
        Status.TOLERANCE_NOT_MET,
    ):
        simulation = simulate(result.solution)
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
    )


@contextlib.contextmanager
def _watch_interrupts() -> Iterator[list[bool]]:
    """Record a Ctrl-C (SIGINT) while solving, and still raise KeyboardInterrupt as usual.

    Inside IPOPT, CasADi catches the KeyboardInterrupt and IPOPT ends with
    ``NonIpopt_Exception_Thrown``, which the driver reports as ``failed``; with this record the
    run says ``interrupted`` instead (and the command line exits 130). Outside IPOPT the
    KeyboardInterrupt propagates as before. Only the main thread can own signal handlers.
    """
    seen: list[bool] = []
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous is None:  # a handler installed outside Python: leave it alone
        yield seen
        return

    def handler(signum, frame) -> None:
        if previous is signal.SIG_IGN:
            return
        seen.append(True)
        if callable(previous):
            previous(signum, frame)  # Python's default raises KeyboardInterrupt
            return
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, handler)
    try:
        yield seen
    finally:
        signal.signal(signal.SIGINT, previous)
