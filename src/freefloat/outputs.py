"""The complete results directory of a run: data files, figures, animation and report.

This room sits above ``plotting`` and ``io``: the data files and the HTML report are written by
:mod:`freefloat.io`, the figures by :mod:`freefloat.plotting`; this module puts them together.
The command line and sweeps call :func:`write_results`, which writes the whole directory beside
its place and swaps it in (:mod:`freefloat.io.rundir`: one run per directory); :func:`write_run`
writes into a directory being assembled (``freefloat compare`` puts several runs in one).

The figures and the GIF are drawn by a child process where the platform allows (see
:func:`draw_aside`): :class:`FigureHelper`, forked by ``freefloat solve`` before it solves, or a
child forked by :func:`write_run` itself. A child is only a helper: whatever goes wrong in it,
the figures are drawn here instead.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import gc
import json
import os
import pickle
import select
import signal
import sys
import threading
import time
import types
from collections.abc import Callable, Iterator, Mapping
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
    helper: FigureHelper | None = None,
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
    helper : FigureHelper, optional
        A child process started before the solve, to draw the figures and the GIF (see
        :func:`write_run`).
    """
    with results_directory(directory, force=force, what=what) as staging:
        files = write_run(
            staging,
            run,
            figures=figures,
            animation=animation,
            comparison=comparison,
            table=table,
            helper=helper,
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
    helper: FigureHelper | None = None,
) -> dict[str, Path]:
    """Write the config, data files, figures and report of ``run`` into the directory ``path``.

    ``config.toml`` is the text the run's config was parsed from (not the file as it is now on
    disk, which may have changed since).

    The figures and the GIF are drawn by ``helper`` when it is given and can take the run (see
    :meth:`FigureHelper.hand`), else by a child forked here (see :func:`draw_aside`), while
    this process writes the data files; in this process where neither works. Either way
    ``helper`` has ended when this returns or raises: no child writes into ``path`` after.
    """
    path.mkdir(parents=True, exist_ok=True)
    draw = figures and run.result.solution is not None
    drawing = _drawing(path, run, comparison, animation=animation)
    # Whatever happens from here on (Ctrl-C included), the helper has ended when this returns.
    with helper if helper is not None else contextlib.nullcontext():
        job: _Aside
        if helper is not None and draw and helper.hand(drawing):
            job = helper
        else:  # hand() stopped the helper it could not use
            job = _Aside(drawing, start=draw and draw_aside())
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


def _drawing(
    path: Path, run: Run, comparison: Mapping[str, Run] | None, *, animation: bool
) -> _Drawing:
    """What :class:`_Drawing` draws the figures (and the GIF) of ``run`` from, into ``path``."""
    compare: dict[str, Any] | None = None
    if comparison:
        # Pass each method's own simulation along, so it is not simulated again.
        compare = {
            name: other.result if other.simulation is None else (other.result, other.simulation)
            for name, other in comparison.items()
            if other is not run
        }
    return _Drawing(
        path,
        run.result,
        run.task,
        run.simulation,
        tolerance=run.config.method.tolerance,
        label=run.method,
        compare=compare,
        animation=animation,
    )


@dataclasses.dataclass(frozen=True)
class _Drawing:
    """The figures and the GIF of a result, drawn into ``path`` when called.

    Everything :func:`freefloat.plotting.figures` and :func:`freefloat.plotting.animate` are
    given, so that it can be handed to a helper process (see :meth:`portable`).
    """

    path: Path
    result: Any
    task: Any
    simulation: Any
    tolerance: float | None
    label: str
    compare: dict[str, Any] | None
    animation: bool

    def __call__(self) -> tuple[dict[str, Path], Path | None]:
        """Draw: the figures by name, and the GIF or None."""
        from freefloat.plotting import FIGURE_FILES, animate, prepare
        from freefloat.plotting import figures as draw_figures
        from freefloat.plotting.mesh_history import plot_mesh_history

        prepare()  # matplotlib imported once, before the work is split: a forked child inherits it

        common = {"tolerance": self.tolerance, "compare": self.compare, "label": self.label}
        result, task, simulation, path = self.result, self.task, self.simulation, self.path

        def here() -> dict[str, Path]:
            return draw_figures(result, task, simulation, path, names=_HERE, **common)

        def there() -> dict[str, Path]:
            drawn = draw_figures(result, task, simulation, path, names=_THERE, **common)
            drawn["mesh_history"] = plot_mesh_history(result, path / "mesh_history.png")
            if self.animation:
                drawn["animation"] = Path(animate(result, task, path / "animation.gif"))
            return drawn

        mine, theirs = in_two(here, there)
        drawn = {**mine, **theirs}
        gif = drawn.pop("animation", None)
        order = [*FIGURE_FILES, "mesh_history"]
        return {name: drawn[name] for name in order if name in drawn}, gif

    def portable(self) -> _Drawing | None:
        """This drawing without its CasADi graphs, which do not pickle; None where it needs them.

        The figures read a solution's numbers, its mesh and its collocation scheme, and the
        bounds of its problem's states and controls; the CasADi expressions of the
        transcription and the phase layout are only for solving. Without a simulation (or
        without a comparison's) the figures would simulate, which needs the problem's
        dynamics: that stays in the process that has them.
        """
        if self.simulation is None or self.compare:
            return None
        return dataclasses.replace(self, result=_portable_result(self.result))


def _portable_result(result: Any) -> Any:
    """``result`` with each solution's transcription cut down to its problem's bounds."""

    def cut(solution: Any) -> Any:
        if solution is None:
            return None
        # What freefloat.plotting reads of a transcription: problem.phases[i].states/controls.
        problem = types.SimpleNamespace(
            phases=tuple(
                types.SimpleNamespace(states=phase.states, controls=phase.controls)
                for phase in solution.transcription.problem.phases
            )
        )
        return dataclasses.replace(
            solution,
            phases=tuple(dataclasses.replace(p, layout=None) for p in solution.phases),
            transcription=types.SimpleNamespace(problem=problem),
        )

    return dataclasses.replace(
        result, solution=cut(result.solution), failed_solution=cut(result.failed_solution)
    )


class _Aside:
    """``job()`` run in a forked child process from the start, or here when asked for.

    The child is only a helper: it writes its files and sends back what ``job`` returned
    (pickled). :meth:`result` returns that; when the child failed in any way or took past the
    deadline, it runs ``job`` here instead, so that a real error (a full disk) is raised here,
    as without a child. Leaving the ``with`` block stops a child still running (an error or
    Ctrl-C here): it never writes after its caller has moved on.
    """

    def __init__(self, job: Callable[[], Any], *, start: bool) -> None:
        self.job = job
        self.pid: int | None = None
        self.read = -1
        if start:
            self._fork(job)

    def _fork(self, work: Callable[[], Any], keep: int = -1, drop: int = -1) -> None:
        """Fork a child that runs ``work()`` and pickles what it returned into ``self.read``.

        ``keep``: a descriptor the child keeps and this process closes; ``drop``: one this
        process keeps and the child closes (the two ends of a pipe to the child).
        """
        read, write = os.pipe()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: never returns, never runs the parent's exit handlers
            code = 1
            try:
                os.close(read)
                if drop >= 0:
                    os.close(drop)
                signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C and a kill end it at once
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                _die_with_parent(parent)
                # What the parent had is never garbage here: the child's collections skip it
                # (and so copy none of its pages).
                gc.freeze()
                data = pickle.dumps(work())
                with os.fdopen(write, "wb") as pipe:
                    pipe.write(data)
                code = 0
            except BaseException:  # reported by the exit code: the parent then does it itself
                pass
            finally:
                os._exit(code)
        os.close(write)
        if keep >= 0:
            os.close(keep)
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


class FigureHelper(_Aside):
    """A child process, forked before the solve, that draws the run's figures and the GIF.

    ``freefloat solve`` starts it (:func:`figure_helper`) once its own imports are done (the
    child inherits them) and before it solves: meanwhile the child imports matplotlib, Pillow
    and :mod:`freefloat.plotting` and loads the font (:func:`_warm_up`), a third of a second
    to half a second that :func:`write_run`'s own child would spend after the solve. Then it
    waits for :meth:`hand` to send it a :class:`_Drawing` (pickled, through a pipe), draws it
    and sends back what it drew, as :class:`_Aside`'s child does; a child that failed, died or
    took past the deadline is stopped and the drawing done here (:meth:`_Aside.result`).

    It forks before the solve starts anything: the only threads then are the BLAS libraries'
    idle workers, which the child does not use before OpenBLAS's fork handler reset them, as
    after a fork at :func:`write_run`. It ignores Ctrl-C: a Ctrl-C during the solve stops the
    solve, whose results are still written and drawn; this process stops the child when the
    Ctrl-C ends the command, and the kernel does when this process dies (Linux's parent-death
    signal).
    """

    def __init__(self) -> None:
        super().__init__(_nothing, start=False)
        self.request = -1  # this end sends the drawing; closed once it is sent
        self._pending = memoryview(b"")
        read, write = os.pipe()
        try:
            self._fork(lambda: _serve(read), keep=read, drop=write)
        except BaseException:  # no child (the process limit): no pipe either
            os.close(read)
            os.close(write)
            raise
        self.request = write

    def hand(self, drawing: _Drawing) -> bool:
        """Send ``drawing`` to the child; False (and the child stopped) where it cannot be.

        What fits in the pipe is sent at once, the rest by :meth:`result`: this process does
        not wait for a child still importing.
        """
        data = None
        if self.pid is not None and self.request >= 0:
            try:
                portable = drawing.portable()
                if portable is not None:
                    data = pickle.dumps(portable, protocol=pickle.HIGHEST_PROTOCOL)
            except Exception:  # a task or result of a kind that does not pickle: drawn here
                data = None
        if data is None:
            self.stop()
            return False
        self.job = drawing
        self._pending = memoryview(data)
        with contextlib.suppress(OSError):  # a larger pipe where allowed (Linux: up to 1 MiB)
            fcntl.fcntl(self.request, _F_SETPIPE_SZ, min(max(len(data), 1 << 16), 1 << 20))
        os.set_blocking(self.request, False)
        self._send(time.monotonic())
        return True

    def _send(self, deadline: float) -> bool:
        """Write what is left of the drawing before ``deadline``; whether all of it went."""
        while self._pending:
            try:
                sent = os.write(self.request, self._pending)
            except BlockingIOError:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([], [self.request], [], left)[1]:
                    return False
                continue
            except OSError:  # the child is gone (EPIPE)
                self._pending = memoryview(b"")
                self._close_request()
                return False
            self._pending = self._pending[sent:]
        self._close_request()  # the end of the drawing, for the child
        return True

    def result(self, deadline: float) -> Any:
        """What the child drew; drawn here when the child failed (see :meth:`_Aside.result`)."""
        if self.pid is not None and not self._send(deadline):
            self.stop()
        return super().result(deadline)

    def _close_request(self) -> None:
        if self.request >= 0:
            os.close(self.request)
            self.request = -1

    def stop(self) -> None:
        """Stop the child if it still runs."""
        self._close_request()
        super().stop()


@contextlib.contextmanager
def figure_helper(wanted: bool) -> Iterator[FigureHelper | None]:
    """A :class:`FigureHelper` for the ``with`` block, where ``wanted`` and one can fork.

    None where it cannot (see :func:`draw_aside`) or the fork failed: the figures are then
    drawn as without it. Leaving the block stops the child, if :func:`write_run` did not end
    it already.
    """
    helper = None
    if wanted and draw_aside():
        with contextlib.suppress(OSError):
            helper = FigureHelper()
    try:
        yield helper
    finally:
        if helper is not None:
            helper.stop()


# fcntl.F_SETPIPE_SZ (Python 3.10+ on Linux; the number is Linux's).
_F_SETPIPE_SZ = getattr(fcntl, "F_SETPIPE_SZ", 1031)


def _nothing() -> tuple[dict[str, Path], Path | None]:
    """A :class:`FigureHelper` not yet handed a drawing draws nothing."""
    return {}, None


def _serve(request: int) -> tuple[dict[str, Path], Path | None]:
    """The :class:`FigureHelper` child's work: warm up, read the drawing, draw it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # see FigureHelper: its parent decides
    _warm_up()
    # matplotlib's modules live until the end too: the collections while drawing skip them
    # (they were half of the garbage collector's time, 0.05 of 0.1 s).
    gc.freeze()
    chunks = []
    while chunk := os.read(request, 1 << 20):
        chunks.append(chunk)
    os.close(request)
    if not chunks:  # the parent closed the pipe without a drawing: nothing to draw
        raise SystemExit(1)
    drawing = pickle.loads(b"".join(chunks))
    return drawing()


def _warm_up() -> None:
    """Import what drawing needs and load the font, ahead of the drawing (in the child).

    matplotlib without the docstrings of its artists (see :func:`_import_matplotlib`), then
    the font (:func:`freefloat.plotting.prepare`) and Pillow's image formats, which the first
    PNG would load.
    """
    from PIL import Image

    _import_matplotlib()
    from freefloat.plotting import prepare

    prepare()
    Image.preinit()


def _import_matplotlib() -> None:
    """Import matplotlib's figure and Agg canvas without building the ``Artist.set`` docstrings.

    Every artist class matplotlib defines builds, as it is defined, the docstring of its
    ``set`` method: the list of all its properties (``matplotlib.artist.kwdoc``). That was a
    quarter to a third of the helper's warm-up on the loaded 2-core machine (0.1 to 0.2 s of
    0.4 to 0.6 s of CPU time), and a drawing process never reads a docstring: here only, in
    the helper child (one thread, its own interpreter), ``kwdoc`` gives an empty text during
    the import, and is put back after it. The figures do not change: a test compares them
    byte for byte with those drawn in one process.
    """
    import matplotlib.artist

    kwdoc = getattr(matplotlib.artist, "kwdoc", None)
    if kwdoc is None:  # another matplotlib: imported as it is
        return
    matplotlib.artist.kwdoc = lambda artist: ""
    try:
        from matplotlib import font_manager  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
        from matplotlib.figure import Figure  # noqa: F401
    finally:
        matplotlib.artist.kwdoc = kwdoc


def _die_with_parent(parent: int) -> None:
    """Have the kernel end this child process when its parent ``parent`` dies (Linux).

    A parent killed outright (SIGKILL, the out-of-memory killer) cannot stop its helper: the
    helper would go on drawing into a staging directory nobody will swap in.
    """
    with contextlib.suppress(Exception):
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it died before the call: nobody to draw for
        os._exit(1)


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
    """Whether the figures and the GIF are drawn in a child process.

    By default where it can fork (see :func:`_may_fork`); ``FREEFLOAT_FIGURE_HELPER=off``
    draws them here. The child of ``freefloat solve`` starts before the solve
    (:func:`figure_helper`), that of :func:`write_run` before the data files are written; each
    imports matplotlib meanwhile, and what it loads and draws (a third of the process's
    memory, most of its objects) is then never torn down by this process at exit, which took
    about a tenth of a second with matplotlib loaded.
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
