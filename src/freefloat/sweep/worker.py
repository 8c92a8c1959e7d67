"""What runs on a worker for one case: validate, reuse the robot, solve, write, return a row.

:func:`run_case` is the one function a sweep submits to Dask (or calls in process with
``--workers 1``). It takes plain data (the case's TOML text, its directory) so that what crosses
the network is small and a worker needs nothing but an installed ``freefloat``.

Robots are cached per worker process (:data:`_ROBOTS`, keyed by the resolved ``[robot]`` spec):
the robot's CasADi Functions (dynamics, momentum, kinematics) are built on first use and cached
on the robot object, so a worker that solves many cases of one robot builds them once.
:func:`worker_stats` reports the builds, for tests and diagnostics.

A case's directory is complete when its ``case.json`` exists: the table row, written after the
data files into a staging directory that then replaces the case directory as a whole
(:func:`freefloat.io.rundir.results_directory`). A re-run (or Dask re-running a task whose
worker died after finishing it) finds the marker and returns the recorded row without solving again.
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
import traceback
from collections import Counter, OrderedDict
from pathlib import Path
from typing import Any

from freefloat._core.errors import FreefloatError
from freefloat._core.status import Status
from freefloat.io.atomic import write_json, write_text
from freefloat.io.build import build_robot
from freefloat.io.config import Config, parse_config
from freefloat.io.rundir import results_directory
from freefloat.models import FreeFloatingRobot

MARKER = "case.json"
"""The file that marks a case directory as finished (the case's table row)."""

RESULT_COLUMNS = (
    "status",
    "objective",
    "final_time",
    "J1",
    "J2",
    "J3",
    "base_rotation",
    "mesh_iterations",
    "collocation_points",
    "max_mesh_error",
    "max_simulation_error",
    "wall_time_s",
    "worker",
    "error",
)
"""Columns of a row after ``case``, ``index`` and the axis columns; names as in summary.json
(``objective`` is J, ``final_time`` tf, ``base_rotation`` the base's rotation angle at tf in rad,
``wall_time_s`` the case's build + solve + simulation time)."""

ERROR = "error"
"""Status of a case that raised (invalid value caught at build, a bug) or whose worker was lost."""

CACHE_SIZE = 16
"""Robots kept per worker process (a sweep over robot parameters builds one per value)."""

_ROBOTS: OrderedDict[str, FreeFloatingRobot] = OrderedDict()
_BUILDS: Counter[str] = Counter()
_CASES = [0]
_LOCK = threading.Lock()


def robot_key(config: Config) -> str:
    """The cache key of a config's robot: its resolved ``[robot]`` spec as JSON."""
    return json.dumps(config.robot, sort_keys=True)


def cached_robot(config: Config) -> FreeFloatingRobot:
    """The robot of ``config``, built once per worker process (least recently used dropped)."""
    key = robot_key(config)
    with _LOCK:
        robot = _ROBOTS.get(key)
        if robot is not None:
            _ROBOTS.move_to_end(key)
            return robot
    robot = build_robot(config)
    with _LOCK:
        _BUILDS[key] += 1
        _ROBOTS[key] = robot
        while len(_ROBOTS) > CACHE_SIZE:
            _ROBOTS.popitem(last=False)
    return robot


def worker_stats() -> dict[str, Any]:
    """This process's robot builds (by robot key), cases solved and pid."""
    with _LOCK:
        return {"robot_builds": dict(_BUILDS), "cases": _CASES[0], "pid": os.getpid()}


def read_marker(directory: str | Path, case_id: str) -> dict[str, Any] | None:
    """The recorded row of a finished case directory, or None (missing, unreadable, other id)."""
    try:
        row = json.loads((Path(directory) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and row.get("case") == case_id else None


def run_case(payload: dict[str, Any]) -> dict[str, Any]:
    """Solve one case and write its results directory; return its table row.

    Parameters
    ----------
    payload : dict
        ``id``, ``index``, ``toml`` (the case config), ``path`` (the sweep file, for messages and
        relative paths), ``columns`` (axis values of the row), ``directory`` (absolute),
        ``figures`` (draw the PNG figures) and ``rerun`` (solve even if the directory is done).

    Returns
    -------
    dict
        The row: ``case``, ``index``, the axis columns and :data:`RESULT_COLUMNS`. A case that
        raises is returned with status ``"error"`` and the message, never raised: one bad case
        must not stop a sweep. ``KeyboardInterrupt`` still propagates (also when IPOPT caught
        it and the solve ended ``interrupted``), and leaves the case unfinished.
    """
    directory = Path(payload["directory"])
    if not payload.get("rerun"):
        done = read_marker(directory, payload["id"])
        if done is not None:
            return {**done, "reused": True}
    start = time.perf_counter()
    row: dict[str, Any] = {"case": payload["id"], "index": payload["index"], **payload["columns"]}
    row.update(dict.fromkeys(RESULT_COLUMNS))
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    # The case directory is written whole beside its place and swapped in (one run per
    # directory): a re-run never leaves an older attempt's files or marker beside new ones, and
    # a crash while writing leaves the older attempt as it was.
    with results_directory(
        directory, force=True, what="case directory", markers=(MARKER,)
    ) as staging:
        try:
            row.update(_solve_and_write(payload, staging))
        except FreefloatError as error:
            row.update(status=ERROR, error=str(error))
        except Exception as error:  # a bug or a solver crash: record it, keep the sweep going
            last = traceback.extract_tb(error.__traceback__)[-1:]
            place = f" at {Path(last[0].filename).name}:{last[0].lineno}" if last else ""
            row.update(status=ERROR, error=f"{type(error).__name__}: {error}{place}")
        if row["status"] == Status.INTERRUPTED.value:
            # Ctrl-C inside IPOPT (in process): the solver returned "interrupted" instead of
            # raising. Not an outcome of the case: leave it unfinished (no marker) and stop.
            raise KeyboardInterrupt
        if not (staging / "config.toml").exists():  # refused before a run: keep its config
            write_text(staging / "config.toml", payload["toml"])
        if row["wall_time_s"] is None:
            row["wall_time_s"] = time.perf_counter() - start
        write_json(staging / MARKER, row)
    with _LOCK:
        _CASES[0] += 1
    return row


def _solve_and_write(payload: dict[str, Any], directory: Path) -> dict[str, Any]:
    # Imported here: the results writer pulls in the plotting room only when figures are drawn.
    from freefloat.io.run import run_config
    from freefloat.outputs import write_run
    from freefloat.transcription.derivatives import single_threaded

    config = parse_config(payload["toml"], payload["path"])
    # A sweep's cases run side by side on every core: threads = "auto" means one each.
    with single_threaded():
        run = run_config(config, robot=cached_robot(config))
    write_run(directory, run, figures=bool(payload["figures"]), animation=False)
    # The row repeats summary.json (as written: NaN -> null), so the table and the files agree.
    data = json.loads((directory / "summary.json").read_text(encoding="utf-8"))
    values = {k: data.get(k) for k in RESULT_COLUMNS if k in data}
    values["error"] = None if run.result.success else run.result.message
    return values


__all__ = [
    "MARKER",
    "RESULT_COLUMNS",
    "cached_robot",
    "read_marker",
    "robot_key",
    "run_case",
    "worker_stats",
]
