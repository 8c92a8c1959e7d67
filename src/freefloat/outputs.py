"""The complete results directory of a run: data files, figures, animation and report.

This room sits above ``plotting`` and ``io``: the data files and the HTML report are written by
:mod:`freefloat.io`, the figures by :mod:`freefloat.plotting`; this module puts them together.
The command line and sweeps call :func:`write_results`, which writes the whole directory beside
its place and swaps it in (:mod:`freefloat.io.rundir`: one run per directory); :func:`write_run`
writes into a directory being assembled (``freefloat compare`` puts several runs in one).
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import pickle
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from freefloat.io.atomic import write_text
from freefloat.io.report import write_report
from freefloat.io.results import write_data
from freefloat.io.run import Run
from freefloat.io.rundir import results_directory

T = TypeVar("T")
U = TypeVar("U")


def write_results(
    directory: str | Path,
    run: Run,
    *,
    force: bool = False,
    figures: bool = True,
    animation: bool = True,
    comparison: Mapping[str, Run] | None = None,
    table: list[dict[str, Any]] | None = None,
    what: str = "--out",
) -> dict[str, Path]:
    """Write the results directory of ``run`` as a whole; return the files written, by name.

    The files are written into a staging directory beside ``directory``, which then replaces
    it (:func:`freefloat.io.rundir.results_directory`): a failure or an interruption while
    writing leaves what was there before.

    Parameters
    ----------
    directory : str or Path
        Created if needed; one that holds a previous run's results needs ``force``.
    run : Run
        What :func:`freefloat.io.run.run_config` returned.
    force : bool
        Replace a previous run's results.
    figures, animation : bool
        Draw the PNG figures and the GIF.
    comparison : mapping of str to Run, optional
        Other methods' runs, overlaid on the figures (the paper's Figs 3-6 compare two).
    table : list of dict, optional
        The comparison table, shown in the report.
    what : str
        How error messages name the directory.
    """
    with results_directory(directory, force=force, what=what) as staging:
        files = write_run(
            staging,
            run,
            figures=figures,
            animation=animation,
            comparison=comparison,
            table=table,
        )
    final = Path(directory).resolve()
    return {name: final / path.relative_to(staging) for name, path in files.items()}


def write_run(
    path: Path,
    run: Run,
    *,
    figures: bool = True,
    animation: bool = True,
    comparison: Mapping[str, Run] | None = None,
    table: list[dict[str, Any]] | None = None,
) -> dict[str, Path]:
    """Write the config, data files, figures and report of ``run`` into the directory ``path``.

    ``config.toml`` is the text the run's config was parsed from (not the file as it is now on
    disk, which may have changed since).
    """
    path.mkdir(parents=True, exist_ok=True)
    draw = figures and run.result.solution is not None
    # The figures and the GIF are drawn by a child process from here on (see draw_aside), while
    # this one writes the data files; here where it cannot fork.
    job = _Aside(
        lambda: _draw(path, run, comparison, animation=animation), start=draw and draw_aside()
    )
    with job:
        files = {"config": write_text(path / "config.toml", run.config.text)}
        files.update(write_data(path, run))
        figure_files: dict[str, Path] = {}
        gif: Path | None = None
        if draw:
            figure_files, gif = job.result(time.monotonic() + _PATIENCE)
            if gif is not None:
                files["animation"] = gif
            figure_files.update(_draw_capture(path, run))
    files.update(figure_files)
    files["report"] = write_report(
        path,
        json.loads((path / "summary.json").read_text(encoding="utf-8")),
        figure_files,
        animation=gif,
        tables={"Comparison of methods": table} if table else None,
        title=f"freefloat: {run.robot.name}, {run.method}",
    )
    return files


def _draw_capture(path: Path, run: Run) -> dict[str, Path]:
    """The capture figures of a capture run (:mod:`freefloat.plotting.capture`), by name.

    Distance and relative speed of the end effector to the grapple point, the chaser's world
    momentum and, with ``keep_out``, the clearance, all from the run's simulation: none for
    another task or without a successful simulation.
    """
    from freefloat.planning.capture import Capture

    simulation = run.simulation
    if not isinstance(run.task, Capture) or simulation is None or not simulation.success:
        return {}
    from freefloat.plotting.capture import capture_figures

    return capture_figures(run.task, simulation, path)


# The two halves of the drawing, about equal in time on the seed problem (0.3 to 0.4 s each).
_HERE = ("joint_angles", "joint_rates", "angle_errors", "rate_errors", "torques")
_THERE = ("base_attitude",)  # and the mesh history and the animation
# How long a drawing child may take before it is taken for stuck: stopped, and its work done
# here (the seed problem's takes about a second, the 14-joint example's some tens of seconds;
# 15 consecutive seed runs never needed the fallback).
_PATIENCE = 180.0


def _draw(
    path: Path, run: Run, comparison: Mapping[str, Run] | None, *, animation: bool
) -> tuple[dict[str, Path], Path | None]:
    """Draw the figures (and the GIF) of ``run`` into ``path``: by name, and the GIF or None."""
    from freefloat.plotting import FIGURE_FILES, animate, prepare
    from freefloat.plotting import figures as draw_figures
    from freefloat.plotting.mesh_history import plot_mesh_history

    prepare()  # matplotlib imported once, before the work is split: a forked child inherits it

    compare: dict[str, Any] | None = None
    if comparison:
        # Pass each method's own simulation along, so it is not simulated again.
        compare = {
            name: other.result if other.simulation is None else (other.result, other.simulation)
            for name, other in comparison.items()
            if other is not run
        }
    common = {"tolerance": run.config.method.tolerance, "compare": compare, "label": run.method}

    def here() -> dict[str, Path]:
        return draw_figures(run.result, run.task, run.simulation, path, names=_HERE, **common)

    def there() -> dict[str, Path]:
        drawn = draw_figures(run.result, run.task, run.simulation, path, names=_THERE, **common)
        drawn["mesh_history"] = plot_mesh_history(run.result, path / "mesh_history.png")
        if animation:
            drawn["animation"] = Path(animate(run.result, run.task, path / "animation.gif"))
        return drawn

    mine, theirs = in_two(here, there)
    drawn = {**mine, **theirs}
    gif = drawn.pop("animation", None)
    order = [*FIGURE_FILES, "mesh_history"]
    return {name: drawn[name] for name in order if name in drawn}, gif


class _Aside:
    """``job()`` run in a forked child process from the start, or here when asked for.

    The child is only a helper: it writes its files and sends back what ``job`` returned
    (pickled). :meth:`result` returns that; when the child failed in any way or took past the
    deadline, it runs ``job`` here instead, so that a real error (a full disk) is raised here,
    as without a child. Leaving the ``with`` block stops a child still running (an error or
    Ctrl-C here): it never writes after its caller has moved on.
    """

    def __init__(self, job: Callable[[], T], *, start: bool) -> None:
        self.job = job
        self.pid: int | None = None
        self.read = -1
        if start:
            self._fork()

    def _fork(self) -> None:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns, never runs the parent's exit handlers
            code = 1
            try:
                os.close(read)
                signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C and a kill end it at once
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                # What the parent had is never garbage here: the child's collections skip it
                # (and so copy none of its pages).
                gc.freeze()
                data = pickle.dumps(self.job())
                with os.fdopen(write, "wb") as pipe:
                    pipe.write(data)
                code = 0
            except BaseException:  # reported by the exit code: the parent then does it itself
                pass
            finally:
                os._exit(code)
        os.close(write)
        self.pid, self.read = pid, read

    def result(self, deadline: float) -> Any:
        """What ``job()`` returned in the child, or returns here when the child failed."""
        if self.pid is not None:
            data = _read_until_closed(self.read, deadline)
            if data is not None:
                _, status = os.waitpid(self.pid, 0)
                self.pid = None
                if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and data:
                    return pickle.loads(data)
            self.stop()
        return self.job()

    def stop(self) -> None:
        """Stop the child if it still runs."""
        if self.read >= 0:
            os.close(self.read)
            self.read = -1
        if self.pid is not None:
            pid, self.pid = self.pid, None
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)

    def __enter__(self) -> _Aside:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def in_two(here: Callable[[], T], there: Callable[[], U]) -> tuple[T, U]:
    """``(here(), there())``, ``there`` run meanwhile in a forked child process where it can.

    Drawing is pure Python in matplotlib, one core's work: on two idle cores the figures and
    the GIF take about half the time side by side. The child is only a helper (see
    :class:`_Aside`). Serial unless asked for and safe (see :func:`can_fork`).
    """
    if not can_fork():
        return here(), there()
    with _Aside(there, start=True) as helper:
        start = time.monotonic()
        mine = here()
        # A helper that takes ten times as long as this half (a minute at least) is stuck:
        # stopped, and its half done here.
        return mine, helper.result(time.monotonic() + max(60.0, 10 * (time.monotonic() - start)))


def _read_until_closed(fd: int, deadline: float) -> bytes | None:
    """Everything written to the pipe ``fd`` until its writer closes it; None past ``deadline``."""
    chunks = []
    while True:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            return None
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _switch() -> str:
    return os.environ.get("FREEFLOAT_FIGURE_HELPER", "auto").strip().lower() or "auto"


def _may_fork() -> bool:
    """On Linux, from the main thread of a process with no other thread.

    A process with other threads may hold locks a child would wait for forever (a Dask worker
    draws in a thread of its own: serial there); macOS's system libraries are not safe to use
    after a fork.
    """
    if sys.platform != "linux":
        return False
    return threading.current_thread() is threading.main_thread() and threading.active_count() == 1


def draw_aside() -> bool:
    """Whether :func:`write_run` draws the figures and the GIF in a child process.

    By default where it can fork (see :func:`_may_fork`); ``FREEFLOAT_FIGURE_HELPER=off``
    draws them here. The child starts before the data files are written and imports
    matplotlib meanwhile; what it loads and draws (a third of the process's memory, most of
    its objects) is then never torn down by this process at exit, which took about a tenth of
    a second with matplotlib loaded.
    """
    return _switch() not in ("off", "0", "no", "false") and _may_fork()


def can_fork() -> bool:
    """Whether :func:`in_two` forks: asked for, on Linux, two CPUs or more, no other thread.

    Off unless ``FREEFLOAT_FIGURE_HELPER=on`` (or ``1``): on the shared 2-core machine the
    split was measured on (``benchmarks/outputs.py``, rows ``full`` and ``full-helper``) it
    saved time only when the other core was idle, and cost time otherwise (the helper draws
    its first figure and GIF from cold caches, and shares a busy core).
    """
    if _switch() not in ("on", "1", "yes", "true") or not _may_fork():
        return False
    return len(os.sched_getaffinity(0)) >= 2
