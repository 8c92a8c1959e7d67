"""Figures of a refinement run: the mesh history and the error per interval.

matplotlib is imported inside the functions (Agg canvas, no ``pyplot`` state), like the rest of
the plotting room.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._solve import Result
from freefloat.plotting._style import arrange, colorbar, log_y, new_figure, save_png

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _check(result: object, phase: int) -> Result:
    if not isinstance(result, Result) or not result.history:
        raise ProblemDefinitionError(
            describe(
                "plot: result",
                "a freefloat Result with a mesh history",
                type(result).__name__,
                "pass what ff.solve(...) returned.",
            )
        )
    n_phases = len(result.history[0].breakpoints)
    if not isinstance(phase, int) or not 0 <= phase < n_phases:
        raise ProblemDefinitionError(
            describe("plot: phase", f"an index in [0, {n_phases})", phase, "use 0.")
        )
    return result


def _times(result: Result, phase: int, breakpoints) -> tuple[np.ndarray, str]:
    """Breakpoints in the phase's time when the final solution gives it, else normalised."""
    b = np.asarray(breakpoints, dtype=float)
    if result.solution is None:
        return b, _NORMALISED
    p = result.solution.phases[phase]
    return p.t0 + (p.tf - p.t0) * b, "time t (s)"


_NORMALISED = "normalised time (0 at t0, 1 at tf)"


def mesh_history_figure(result: Result, phase: int = 0) -> Figure:
    """Interval boundaries and degrees of every mesh iteration, against time.

    One row per mesh iteration (0 at the top, its collocation points and intervals in total
    beside its number): each interval is a bar from its start to its end, coloured by the
    number of collocation points in that interval (the colour bar: points per interval, not
    per mesh), with the boundaries drawn as ticks. Times are the final solution's (a free final
    time is drawn at its final value).
    """
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    result = _check(result, phase)
    rows = result.history
    degrees = [d for row in rows for d in row.degrees[phase]]
    norm = Normalize(vmin=min(degrees), vmax=max(max(degrees), min(degrees) + 1))
    cmap = colormaps["viridis"]
    fig, (ax,) = new_figure(1, height=max(2.4, 0.42 * len(rows) + 1.4))
    label = _NORMALISED
    for row in rows:
        b, label = _times(result, phase, row.breakpoints[phase])
        y = row.iteration
        for k, n in enumerate(row.degrees[phase]):
            ax.barh(y, b[k + 1] - b[k], left=b[k], height=0.7, color=cmap(norm(n)), linewidth=0)
        ax.vlines(b, y - 0.38, y + 0.38, color="black", linewidth=0.5)
    ax.set_ylim(len(rows) - 0.5, -0.5)
    # The mesh's totals as tick labels: inside the layout, never over the bars.
    ax.set_yticks(
        range(len(rows)),
        [f"{r.iteration}: {r.n_points} pts, {r.n_intervals} int." for r in rows],
        fontsize=8,
    )
    ax.set_ylabel("mesh iteration")
    ax.set_xlabel(label)
    ax.set_title(f"Mesh history ({result.status.value})", fontsize=10)
    arrange(fig, [ax], legend=False, right=1.0)
    colorbar(
        fig,
        ax,
        ScalarMappable(norm=norm, cmap=cmap),
        "collocation points per interval",
    )
    return fig


def interval_errors_figure(
    result: Result, phase: int = 0, iterations: list[int] | None = None
) -> Figure:
    """Estimated error of every interval (a step line over the interval) per mesh iteration.

    Parameters
    ----------
    result : Result
    phase : int
    iterations : list of int, optional
        Which mesh iterations to draw (default: all). The refiner's tolerance is the dashed line.
    """
    result = _check(result, phase)
    rows = [r for r in result.history if len(r.errors) > phase and np.size(r.errors[phase])]
    if iterations is not None:
        rows = [r for r in rows if r.iteration in set(iterations)]
    fig, (ax,) = new_figure(1)
    from matplotlib import colormaps

    cmap = colormaps["plasma"]
    label = _NORMALISED
    for i, row in enumerate(rows):
        b, label = _times(result, phase, row.breakpoints[phase])
        e = np.maximum(np.asarray(row.errors[phase], dtype=float), 1e-17)
        colour = cmap(i / max(len(rows) - 1, 1) * 0.85)
        ax.stairs(e, b, color=colour, label=f"iteration {row.iteration}", linewidth=1.2)
    tolerance = result.tolerance
    if tolerance is not None:
        ax.axhline(float(tolerance), color="black", linestyle="--", linewidth=1, label="tolerance")
    log_y(ax)
    ax.set_xlabel(label)
    ax.set_ylabel("estimated error per interval")
    if rows:
        ax.legend(fontsize=7, ncol=2 if len(rows) > 6 else 1)
    ax.set_title("Error per interval", fontsize=10)
    arrange(fig, [ax], legend=False)
    return fig


def plot_mesh_history(result: Result, path: str | os.PathLike, phase: int = 0) -> Path:
    """Write :func:`mesh_history_figure` to ``path`` (PNG); returns the path."""
    return save_png(mesh_history_figure(result, phase), path)


def plot_interval_errors(
    result: Result, path: str | os.PathLike, phase: int = 0, iterations: list[int] | None = None
) -> Path:
    """Write :func:`interval_errors_figure` to ``path`` (PNG); returns the path."""
    return save_png(interval_errors_figure(result, phase, iterations), path)
