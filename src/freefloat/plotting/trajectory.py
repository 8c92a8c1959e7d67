"""Figures of a planned trajectory: the seed paper's Figs 3-6, torques and the base attitude.

Each ``plot_*`` function draws one figure, writes it to ``path`` as a PNG (atomically) and returns
the path. The first argument is a :class:`~freefloat.Result` (or its ``Solution`` or
``PhaseSolution``); ``compare={"GPM": other_result, ...}`` overlays other methods on the same axes
(the paper compares hp-RPM with GPM this way). Joints have one colour each; methods differ by
marker and line style.

* :func:`plot_joint_angles`, :func:`plot_joint_rates`: the state polynomials (lines) and their
  values at the state points (markers): the paper's Figs 3 and 4.
* :func:`plot_angle_errors`, :func:`plot_rate_errors`: ``|simulated - collocated|`` at each state
  point (log scale), against an independent DOP853 simulation (:func:`freefloat.verify.simulate`):
  the paper's Figs 5 and 6.
* :func:`plot_torques`: the control polynomials of each interval and the node values, with the
  torque bounds dashed where they are near the data.
* :func:`plot_base_attitude`: the base rotation caused by the arm motion, in rad (planar: the base
  angle; spatial: roll, pitch, yaw and the rotation angle from the start), see
  :func:`base_motion`.

The y axes are scaled to the data: a bound (rate, torque) is drawn only when it lies within a
quarter of the data's span from the data; the others are named in the title with the nearest
one, so that a 320 N m limit does not flatten a 5 N m torque into a line. Every name from the
user (joint, method) is drawn literally (:func:`~freefloat.plotting._style.plain_text`).
* :func:`figures`: all of them into a directory, under stable file names (:data:`FIGURE_FILES`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.plotting._style import (
    ResultLike,
    arrange,
    color,
    common_unit,
    joint_unit,
    log_y,
    method_style,
    new_figure,
    phase_of,
    plain_text,
    save_png,
    series,
)
from freefloat.solution import PhaseSolution
from freefloat.verify import Simulation, base_motion, simulate

FIGURE_FILES: dict[str, str] = {
    "joint_angles": "joint_angles.png",
    "joint_rates": "joint_rates.png",
    "angle_errors": "angle_errors.png",
    "rate_errors": "rate_errors.png",
    "torques": "torques.png",
    "base_attitude": "base_attitude.png",
}
"""The figures :func:`figures` writes: key -> file name (stable: the report and docs use them)."""

_DENSE = 600  # points per curve: smooth at figure resolution for polynomials of degree <~ 30
_BOUND_REACH = 0.25  # a bound is drawn when within this fraction of the data's span from it


# -- the figures ---------------------------------------------------------------------------------


def plot_joint_angles(
    result: ResultLike,
    task: Any,
    path: str | os.PathLike,
    *,
    compare: Mapping[str, ResultLike] | None = None,
    label: str | None = None,
) -> Path:
    """Joint angles with the collocation (state) points marked: the paper's Fig. 3.

    Parameters
    ----------
    result : Result, Solution or PhaseSolution
    task : PointToPoint
    path : path-like
        PNG file to write.
    compare : mapping of str to result, optional
        Other methods to overlay, by name.
    label : str, optional
        Legend name of ``result`` (default: its scheme, e.g. ``Radau (LGR)``).

    Returns
    -------
    Path
    """
    return _plot_states(result, task, path, compare, label, rates=False)


def plot_joint_rates(
    result: ResultLike,
    task: Any,
    path: str | os.PathLike,
    *,
    compare: Mapping[str, ResultLike] | None = None,
    label: str | None = None,
) -> Path:
    """Joint rates with the collocation (state) points marked: the paper's Fig. 4.

    Same parameters as :func:`plot_joint_angles`; the rate bounds are drawn dashed when finite
    and near the data (see the module's notes).
    """
    return _plot_states(result, task, path, compare, label, rates=True)


def _plot_states(result, task, path, compare, label, *, rates: bool) -> Path:
    n = task.n_joints
    offset = n if rates else 0
    items = series(result, label, compare)
    fig, (ax,) = new_figure()
    for m, (name, item) in enumerate(items):
        phase = phase_of(item, f"compare[{name!r}]" if m else "result")
        t = _dense_time(phase)
        x = phase.state(t)
        # The grid holds the state points, so one line carries both the polynomial and the
        # node markers (and the legend shows them together). The state polynomials
        # interpolate the node values: the markers sit on the collocated values.
        at_nodes = np.searchsorted(t, phase.time).tolist()
        style = method_style(m)
        for j in range(n):
            ax.plot(
                t,
                x[:, offset + j],
                color=color(j),
                linestyle=style["linestyle"],
                lw=1.4,
                marker=style["marker"],
                markevery=at_nodes,
                ms=4.5 if m == 0 else 4.0,
                mfc="none" if m else color(j),
                label=_series_label(task, j, name, len(items)),
            )
    hidden = _draw_bounds(ax, _state_bounds(result, task, offset), task, rate=True) if rates else ""
    _draw_breakpoints(ax, phase_of(result), items)
    symbol = "q\u0307" if rates else "q"  # q with a combining dot: no mathtext
    what = "Joint rates" if rates else "Joint angles"
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"{what.lower()} {symbol} ({common_unit(task, rate=rates)})")
    ax.set_title(
        f"{what}, markers at the collocation points\n{_mesh_text(items)}{hidden}", fontsize=10
    )
    arrange(fig, [ax])
    return save_png(fig, path)


def plot_angle_errors(
    result: ResultLike,
    task: Any,
    simulation: Simulation | None,
    path: str | os.PathLike,
    *,
    tolerance: float | None = None,
    compare: Mapping[str, ResultLike | tuple[ResultLike, Simulation]] | None = None,
    label: str | None = None,
) -> Path:
    """Per-node joint angle errors against an independent simulation: the paper's Fig. 5.

    Parameters
    ----------
    result : Result, Solution or PhaseSolution
    task : PointToPoint
    simulation : Simulation or None
        ``freefloat.verify.simulate(result.solution)``; computed when None.
    path : path-like
        PNG file to write.
    tolerance : float, optional
        Drawn as a horizontal line (e.g. the mesh tolerance ``eps_d``).
    compare : mapping of str to result or (result, simulation), optional
        Other methods to overlay; each is simulated unless its simulation is given.
    label : str, optional
        Legend name of ``result``.

    Notes
    -----
    The error at ``t0`` is exactly zero (the simulation starts from the collocated initial
    state) and is left out of the log-scale plot, as are any other exact zeros.
    """
    return _plot_errors(result, task, simulation, path, tolerance, compare, label, rates=False)


def plot_rate_errors(
    result: ResultLike,
    task: Any,
    simulation: Simulation | None,
    path: str | os.PathLike,
    *,
    tolerance: float | None = None,
    compare: Mapping[str, ResultLike | tuple[ResultLike, Simulation]] | None = None,
    label: str | None = None,
) -> Path:
    """Per-node joint rate errors against an independent simulation: the paper's Fig. 6.

    Same parameters as :func:`plot_angle_errors`.
    """
    return _plot_errors(result, task, simulation, path, tolerance, compare, label, rates=True)


def _plot_errors(result, task, simulation, path, tolerance, compare, label, *, rates) -> Path:
    n = task.n_joints
    offset = n if rates else 0
    items = series(result, label, compare)
    fig, (ax,) = new_figure()
    worst: list[str] = []
    for m, (name, item) in enumerate(items):
        sim = simulation if m == 0 else None
        if m and isinstance(item, tuple):
            item, sim = item
        phase_of(item, f"compare[{name!r}]" if m else "result")  # a clear error if not a result
        sim = sim if sim is not None else _simulate(item, task)
        errors = np.abs(np.asarray(sim.point_errors)[:, offset : offset + n])
        style = method_style(m)
        for j in range(n):
            e = errors[:, j]
            keep = e > 0  # log scale: exact zeros (t0) cannot be drawn
            ax.plot(
                np.asarray(sim.point_time)[keep],
                e[keep],
                color=color(j),
                marker=style["marker"],
                linestyle=style["linestyle"],
                lw=0.8,
                ms=4.0,
                mfc="none" if m else color(j),
                label=_series_label(task, j, name, len(items)),
            )
        largest = float(np.nanmax(errors, initial=0.0))
        worst.append(f"{plain_text(name)} {largest:.3g}" if len(items) > 1 else f"{largest:.3g}")
    if tolerance is not None:
        tol = _positive(tolerance, "tolerance")
        ax.axhline(tol, color="k", linestyle="--", lw=1.0, label=f"tolerance {tol:g}")
    log_y(ax)
    what = "Joint rate" if rates else "Joint angle"
    unit = common_unit(task, rate=rates)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"|{what.lower()} error| ({unit})")
    ax.set_title(
        f"{what} error at the collocation points: |simulated (DOP853) - collocated|\n"
        f"largest: {', '.join(worst)} {unit}",
        fontsize=10,
    )
    arrange(fig, [ax])
    return save_png(fig, path)


def plot_torques(
    result: ResultLike,
    task: Any,
    path: str | os.PathLike,
    *,
    compare: Mapping[str, ResultLike] | None = None,
    label: str | None = None,
    bounds: tuple[Any, Any] | None = None,
) -> Path:
    """Joint torques: each interval's control polynomial (lines) and the node values (markers).

    Parameters
    ----------
    result, task, path, compare, label
        As in :func:`plot_joint_angles`.
    bounds : (lower, upper), optional
        Torque bounds to draw dashed (each a number or one per joint). Default: the bounds of
        the problem's controls, where finite. Only those near the data are drawn (within a
        quarter of the data's span); the title names the nearest of the others.

    Notes
    -----
    A Radau control has no value at an interval's right end; the line there is the polynomial
    through the interval's nodes, so it may jump at a breakpoint.
    """
    n = task.n_joints
    items = series(result, label, compare)
    fig, (ax,) = new_figure()
    for m, (name, item) in enumerate(items):
        phase = phase_of(item, f"compare[{name!r}]" if m else "result")
        t, u = _controls_by_interval(phase)
        style = method_style(m)
        for j in range(n):
            ax.plot(t, u[:, j], color=color(j), linestyle=style["linestyle"], lw=1.4)
            ax.plot(
                phase.node_time,
                phase.controls[:, j],
                color=color(j),
                marker=style["marker"],
                linestyle="none",
                ms=4.0,
                mfc="none" if m else color(j),
                label=_series_label(task, j, name, len(items), symbol="\u03c4"),
            )
    if bounds is None:
        limits = _control_bounds(result, task)
    else:
        lo, hi = bounds
        limits = (np.broadcast_to(lo, (n,)), np.broadcast_to(hi, (n,)))
    hidden = _draw_bounds(ax, limits, task, torque=True)
    _draw_breakpoints(ax, phase_of(result), items)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"joint torque \u03c4 ({torque_unit(task)})")
    ax.set_title(
        f"Joint torques, markers at the collocation nodes\n{_mesh_text(items)}{hidden}",
        fontsize=10,
    )
    arrange(fig, [ax])
    return save_png(fig, path)


def plot_base_attitude(
    result: ResultLike,
    task: Any,
    simulation: Simulation | None,
    path: str | os.PathLike,
    *,
    compare: Mapping[str, ResultLike | tuple[ResultLike, Simulation]] | None = None,
    label: str | None = None,
) -> Path:
    """Base attitude over time: the disturbance the arm motion causes (rad).

    Planar robots: the base angle ``theta0`` about z. Spatial: roll, pitch and yaw, the
    extrinsic x-y-z Euler angles of the base frame in the inertial frame
    (``R = Rz(yaw) Ry(pitch) Rx(roll)``, unwrapped in time; stated on the figure), and the
    rotation angle from the initial attitude. Radians, like ``base_rotation`` in
    ``summary.json`` and the attitude in ``trajectory.csv``. When the task does not carry the
    attitude in its state, it is integrated from the zero-momentum base angular velocity (see
    :func:`base_motion`), on the simulation's states when a simulation is given.

    Parameters
    ----------
    result, task, path, compare, label
        As in :func:`plot_joint_angles`; ``compare`` values may be ``(result, simulation)``.
    simulation : Simulation or None
        The result's simulation (optional here).
    """
    items = series(result, label, compare)
    fig, (ax,) = new_figure()
    sources = set()
    planar = True
    for m, (name, item) in enumerate(items):
        sim = simulation if m == 0 else None
        if m and isinstance(item, tuple):
            item, sim = item
        motion = base_motion(item, task, sim)
        sources.add(motion.source)
        planar = motion.planar
        style = method_style(m)
        suffix = f", {plain_text(name)}" if len(items) > 1 else ""
        if motion.planar:
            ax.plot(
                motion.time,
                motion.attitude[:, 0],
                color=color(0),
                linestyle=style["linestyle"],
                lw=1.6,
                label=f"base angle \u03b8\u2080 about z{suffix}",
            )
        else:
            rpy = motion.roll_pitch_yaw()
            for i, axis in enumerate(("roll (x)", "pitch (y)", "yaw (z)")):
                ax.plot(
                    motion.time,
                    rpy[:, i],
                    color=color(i),
                    linestyle=style["linestyle"],
                    lw=1.4,
                    label=f"{axis}{suffix}",
                )
            ax.plot(
                motion.time,
                motion.rotation_angle(),
                color="k",
                linestyle=style["linestyle"],
                lw=1.0,
                label=f"rotation angle from start{suffix}",
            )
    how = (
        "collocated attitude state"
        if sources == {"state"}
        else "integrated from the zero-momentum base rate \u03c9\u2080"
    )
    convention = (
        "\u03b8\u2080: rotation of the base frame from the inertial frame about z (right hand)"
        if planar
        else "roll, pitch, yaw: extrinsic x-y-z Euler angles, "
        "R(base \u2192 inertial) = Rz(yaw) Ry(pitch) Rx(roll)"
    )
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("base attitude (rad)")
    ax.set_title(f"Base attitude disturbed by the arm motion ({how})\n{convention}", fontsize=10)
    arrange(fig, [ax])
    return save_png(fig, path)


def figures(
    result: ResultLike,
    task: Any,
    simulation: Simulation | None,
    directory: str | os.PathLike,
    tolerance: float | None = None,
    *,
    compare: Mapping[str, ResultLike | tuple[ResultLike, Simulation]] | None = None,
    label: str | None = None,
    names: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Write the trajectory figures into ``directory`` under the names of :data:`FIGURE_FILES`.

    Parameters
    ----------
    result : Result, Solution or PhaseSolution
    task : PointToPoint
    simulation : Simulation or None
        The result's simulation; computed once here when None and an error figure is drawn.
    directory : path-like
        Created if missing.
    tolerance : float, optional
        Drawn on the error figures.
    compare : mapping, optional
        Other methods to overlay (values: results or ``(result, simulation)`` pairs).
    label : str, optional
        Legend name of ``result``.
    names : sequence of str, optional
        Which figures (keys of :data:`FIGURE_FILES`); default all of them.

    Returns
    -------
    dict of str to Path
        The keys of :data:`FIGURE_FILES` drawn, in that order.
    """
    chosen = list(FIGURE_FILES) if names is None else list(names)
    unknown = [n for n in chosen if n not in FIGURE_FILES]
    if unknown or isinstance(names, str):
        raise ProblemDefinitionError(
            describe(
                "figures: names",
                f"a list of some of {list(FIGURE_FILES)}",
                names,
                'e.g. names=["joint_angles", "torques"].',
            )
        )
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    errors = {"angle_errors", "rate_errors"} & set(chosen)
    sim = simulation if simulation is not None or not errors else _simulate(result, task)
    # Simulate each compared method once, for both error figures and the attitude.
    others: dict[str, Any] | None = None
    if compare is not None:
        simulated = bool(errors) or "base_attitude" in chosen
        others = {}
        for name, item in series(result, label, compare)[1:]:
            if isinstance(item, tuple) or not simulated:
                others[name] = item
            else:
                others[name] = (item, _simulate(item, task))
    plain = (
        None
        if others is None
        else {name: v[0] if isinstance(v, tuple) else v for name, v in others.items()}
    )
    draw = {
        "joint_angles": lambda target: plot_joint_angles(
            result, task, target, compare=plain, label=label
        ),
        "joint_rates": lambda target: plot_joint_rates(
            result, task, target, compare=plain, label=label
        ),
        "angle_errors": lambda target: plot_angle_errors(
            result, task, sim, target, tolerance=tolerance, compare=others, label=label
        ),
        "rate_errors": lambda target: plot_rate_errors(
            result, task, sim, target, tolerance=tolerance, compare=others, label=label
        ),
        "torques": lambda target: plot_torques(result, task, target, compare=plain, label=label),
        "base_attitude": lambda target: plot_base_attitude(
            result, task, sim, target, compare=others, label=label
        ),
    }
    return {key: draw[key](folder / FIGURE_FILES[key]) for key in FIGURE_FILES if key in chosen}


# -- helpers -------------------------------------------------------------------------------------


def _simulate(result: Any, task: Any) -> Simulation:
    if isinstance(result, PhaseSolution):
        return simulate(result, getattr(task, "simulation_problem", task.problem)())
    solution = getattr(result, "solution", result)
    return simulate(solution)


def _dense_time(phase: PhaseSolution) -> np.ndarray:
    return np.unique(np.concatenate([np.linspace(phase.t0, phase.tf, _DENSE), phase.time]))


def _controls_by_interval(phase: PhaseSolution) -> tuple[np.ndarray, np.ndarray]:
    """Each interval's control polynomial on its own closed interval, NaN rows in between."""
    per = max(8, _DENSE // max(phase.mesh.n_intervals, 1))
    times, values = [], []
    nu = phase.controls.shape[1]
    for k in range(phase.mesh.n_intervals):
        lo, hi = phase.mesh.breakpoints[k], phase.mesh.breakpoints[k + 1]
        # Nudge the ends inwards so that interval_of picks interval k at both of them.
        s = np.linspace(lo, hi, per)
        s[-1] = hi - 1e-12 * (hi - lo)
        times.append(phase.t0 + (phase.tf - phase.t0) * s)
        values.append(phase.control_at(s))
        times.append(np.array([np.nan]))
        values.append(np.full((1, nu), np.nan))
    return np.concatenate(times), np.concatenate(values)


def _series_label(task: Any, j: int, method: str, count: int, symbol: str = "") -> str:
    joint = task.robot.joint_names[j]
    text = f"{symbol} {joint}".strip() if symbol else joint
    return plain_text(f"{text}, {method}" if count > 1 else text)


def _mesh_text(items: list[tuple[str, Any]]) -> str:
    parts = []
    for m, (name, item) in enumerate(items):
        phase = phase_of(item, f"compare[{name!r}]" if m else "result")
        parts.append(
            f"{plain_text(name)}: {phase.time.size} state points, {phase.mesh.n_intervals} interval"
            + ("s" if phase.mesh.n_intervals != 1 else "")
        )
    return "; ".join(parts)


def _draw_breakpoints(ax: Any, phase: PhaseSolution, items: list[tuple[str, Any]]) -> None:
    """The main result's interior mesh breakpoints, as faint vertical lines."""
    inner = np.asarray(phase.mesh.breakpoints)[1:-1]
    if inner.size == 0:
        return
    times = phase.t0 + (phase.tf - phase.t0) * inner
    text = "mesh breakpoints" + (f" ({plain_text(items[0][0])})" if len(items) > 1 else "")
    for i, t in enumerate(times):
        ax.axvline(t, color="0.6", lw=0.6, ls=":", zorder=0, label=text if i == 0 else None)


def torque_unit(task: Any) -> str:
    """Unit of the joint efforts: N m (revolute), N (prismatic), or ``N m or N``."""
    kinds = {j.kind for j in task.robot.tree.joints}
    return "N m" if kinds == {"revolute"} else "N" if kinds == {"prismatic"} else "N m or N"


def _draw_bounds(
    ax: Any,
    bounds: tuple[np.ndarray, np.ndarray] | None,
    task: Any,
    *,
    rate: bool = False,
    torque: bool = False,
) -> str:
    """Draw the finite bounds near the data dashed; return a title line naming the others.

    Near: within :data:`_BOUND_REACH` of the data's span from the data, so that drawing it
    grows the axis by at most that. Call after the data are plotted (it reads their limits).
    """
    if bounds is None:
        return ""
    lo, hi = bounds
    y0, y1 = (float(v) for v in ax.dataLim.intervaly)
    if not (np.isfinite(y0) and np.isfinite(y1)):
        y0 = y1 = 0.0
    reach = _BOUND_REACH * max(y1 - y0, 1e-3 * max(abs(y0), abs(y1)), 1e-12)
    labelled = False
    hidden: list[tuple[float, float, int, str]] = []  # (distance, value, joint, side)
    for j in range(task.n_joints):
        for value, side in ((lo[j], "lower"), (hi[j], "upper")):
            value = float(value)
            if not np.isfinite(value):
                continue
            distance = max(y0 - value, value - y1, 0.0)
            if distance <= reach:
                text = None if labelled else "bounds"
                ax.axhline(value, color=color(j), ls="--", lw=0.9, alpha=0.7, label=text)
                labelled = True
            else:
                hidden.append((distance, value, j, side))
    if not hidden:
        return ""
    _, value, j, side = min(hidden)
    unit = torque_unit(task) if torque else joint_unit(task, j, rate=rate)
    joint = plain_text(task.robot.joint_names[j])
    count = f"{len(hidden)} bound" + ("s" if len(hidden) > 1 else "")
    shown = f"{value:g}".replace("-", "\u2212")
    return f"\n{count} beyond the data not drawn; nearest: {shown} {unit} ({joint}, {side})"


def _problem_phase(result: Any, task: Any):
    solution = getattr(result, "solution", result)
    transcription = getattr(solution, "transcription", None)
    if transcription is not None:
        return transcription.problem.phases[0]
    return task.phase()


def _state_bounds(result: Any, task: Any, offset: int) -> tuple[np.ndarray, np.ndarray]:
    states = _problem_phase(result, task).states[offset : offset + task.n_joints]
    return (
        np.array([s.bounds[0] for s in states], dtype=float),
        np.array([s.bounds[1] for s in states], dtype=float),
    )


def _control_bounds(result: Any, task: Any) -> tuple[np.ndarray, np.ndarray]:
    controls = _problem_phase(result, task).controls[: task.n_joints]
    return (
        np.array([c.bounds[0] for c in controls], dtype=float),
        np.array([c.bounds[1] for c in controls], dtype=float),
    )


def _positive(value: object, name: str) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number) or number <= 0:
        raise ProblemDefinitionError(
            describe(name, "a positive finite number", value, "e.g. tolerance=1e-3.")
        )
    return number
