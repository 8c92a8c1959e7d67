"""The evidence figures of a capture: distance, relative speed, momentum and clearance in time.

Each ``plot_capture_*`` function draws one figure of a solved
:class:`~freefloat.planning.capture.Capture` from its **independent simulation**
(:func:`freefloat.verify.simulate`, DOP853, or ``run.simulation`` of a config run), writes it to
``path`` as a PNG (atomically) and returns the path. The target is the target's **numeric**
motion (:meth:`~freefloat.models.TargetBody.trajectory`, DOP853, ``rtol 1e-12``: the same
integration as :meth:`Capture.grapple_at`), not the OCP's own target expressions or states, and
the end effector is :meth:`Capture.end_effector_at` of each simulated state: what
:func:`~freefloat.planning.capture.capture_report` checks at ``tf``, along the whole motion.

* :func:`plot_capture_distance`: ``|p_ee(t) - p_g(t)|`` (m, log scale), the capture instant
  marked.
* :func:`plot_capture_speed`: ``|v_ee(t) - v_g(t)|`` (m/s, log scale): impact-free when it is
  zero at capture.
* :func:`plot_capture_momentum`: the chaser's world momentum ``[p; L]`` (components) and its
  drift ``|h(t) - h|`` from the task's momentum (log scale): conservation.
* :func:`plot_capture_clearance`: for a task with ``keep_out``, each kept-out frame's distance
  to the target's CoM less the keep-out radius (m): positive is clear.
* :func:`plot_detumble_grasp_wrench`: for a capture with a detumble phase
  (:class:`~freefloat.planning.CaptureAndDetumble`), the force and torque the end effector
  applies to the held target over the detumble, at the nodes and along its simulation, with the
  limits.
* :func:`capture_evidence`: the arrays the figures draw, computed once (:class:`CaptureEvidence`);
  :func:`capture_figures` writes them all under :data:`CAPTURE_FIGURE_FILES`.

The lines drawn carry a ``gid`` (``capture_distance``, ``capture_speed``,
``capture_momentum_<component>``, ``capture_momentum_drift``, ``capture_clearance_<frame>``,
``grasp_force_simulation``, ``grasp_force_nodes``, ``grasp_torque_simulation``,
``grasp_torque_nodes``) so that a test can read back what was plotted.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.planning.capture import Capture
from freefloat.plotting._style import arrange, color, log_y, new_figure, plain_text, save_png

CAPTURE_FIGURE_FILES: dict[str, str] = {
    "capture_distance": "capture_distance.png",
    "capture_speed": "capture_speed.png",
    "capture_momentum": "capture_momentum.png",
    "capture_clearance": "capture_clearance.png",
}
"""The figures :func:`capture_figures` writes: key -> file name (``capture_clearance`` only for a
task with ``keep_out``). Stable: the report's captions and the docs use them."""

DETUMBLE_FIGURE_FILES: dict[str, str] = {"detumble_grasp_wrench": "detumble_grasp_wrench.png"}
"""The figures :func:`capture_figures` adds after those of :data:`CAPTURE_FIGURE_FILES` for a
capture with a detumble phase (``task.detumble``) and a simulation of both phases (the run's,
:class:`freefloat.io.run.CaptureSimulation`)."""

_SUPERSCRIPT = str.maketrans(
    "-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079"
)


@dataclass(frozen=True)
class CaptureEvidence:
    """What the capture figures draw, on the simulation's time grid (world axes, SI units).

    Attributes
    ----------
    time : ndarray (m,)
        The simulation's times, s.
    capture_time : float
        ``tf``, the last time, s.
    distance : ndarray (m,)
        ``|p_ee - p_g|``, end-effector origin to grapple point, m.
    relative_speed : ndarray (m,)
        ``|v_ee - v_g|``, m/s.
    momentum : ndarray (m, k)
        The chaser's world momentum ``[p; L_com]`` (planar ``[p_x, p_y, L_z]``), kg m/s and
        kg m^2/s, rebuilt as :func:`~freefloat.planning.capture.capture_report` does: from the
        simulated ``q, qd``, attitude and the base twist the reduced dynamics give.
    momentum_reference : ndarray (k,)
        The task's momentum (``Capture.world_momentum``).
    momentum_names : tuple of str
        ``p_x``, ``p_y`` (, ``p_z``), (``L_x``, ``L_y``,) ``L_z``.
    clearance : ndarray (m, f) or None
        Distance of each of ``keep_out_frames`` to the target's CoM less ``keep_out``, m (the
        path constraint ``keep_out`` holds where it is >= 0); None without ``keep_out``.
    keep_out : float or None
        The keep-out radius, m.
    keep_out_frames : tuple of str
        The frames kept out (empty without ``keep_out``).
    """

    time: np.ndarray
    capture_time: float
    distance: np.ndarray
    relative_speed: np.ndarray
    momentum: np.ndarray
    momentum_reference: np.ndarray
    momentum_names: tuple[str, ...]
    clearance: np.ndarray | None
    keep_out: float | None
    keep_out_frames: tuple[str, ...]

    @property
    def momentum_drift(self) -> float:
        """Largest ``|h(t) - h|`` along the simulation (``CaptureReport.momentum_drift``)."""
        return float(np.max(np.linalg.norm(self.momentum - self.momentum_reference, axis=1)))

    @property
    def momentum_relative_drift(self) -> float:
        """``momentum_drift / |h|`` (the drift itself when the momentum is zero)."""
        scale = float(np.linalg.norm(self.momentum_reference))
        return self.momentum_drift / scale if scale > 0 else self.momentum_drift


def capture_evidence(task: Capture, simulation: Any) -> CaptureEvidence:
    """The capture distance, relative speed, momentum and clearance along a simulation.

    Parameters
    ----------
    task : Capture
        The solved task.
    simulation : Simulation
        Its successful independent simulation (``freefloat.verify.simulate(result.solution)``
        or ``run.simulation``): ``time`` (m,) and ``states`` (m, nx).

    Returns
    -------
    CaptureEvidence

    Notes
    -----
    The grapple frame at all the times is one call of :meth:`TargetBody.trajectory` (one DOP853
    integration with ``t_eval``, ``rtol 1e-12``); :meth:`Capture.grapple_at` integrates to each
    time alone. They agree to the integrator's tolerance (about ``1e-12`` m here).
    """
    if not isinstance(task, Capture):
        raise ProblemDefinitionError(
            describe(
                "capture figures: task",
                "a freefloat.planning.Capture",
                type(task).__name__,
                "draw capture figures only for a capture task.",
            )
        )
    if simulation is None or not getattr(simulation, "success", False):
        raise ProblemDefinitionError(
            describe(
                "capture figures: simulation",
                "a successful Simulation of the result",
                "none" if simulation is None else getattr(simulation, "message", "a failed one"),
                "pass freefloat.verify.simulate(result.solution) (or run.simulation).",
            )
        )
    robot, n = task.robot, task.n_joints
    k_att, k = robot.attitude_dim, robot.position_dim
    time = np.asarray(simulation.time, dtype=float)
    x = np.asarray(simulation.states, dtype=float)
    m = time.size
    q, qd = x[:, :n].T, x[:, n : 2 * n].T
    attitude = x[:, 2 * n : 2 * n + k_att].T
    ee = task.functions.end_effector.map(m)(q, qd, attitude, (time - task.t0)[None, :])
    ee_position, ee_velocity = np.asarray(ee[0]).T, np.asarray(ee[1]).T
    target = task.target.trajectory(time)
    distance = np.linalg.norm(ee_position - target.grapple_position[:, :k], axis=1)
    speed = np.linalg.norm(ee_velocity - target.grapple_velocity[:, :k], axis=1)
    names = ("p_x", "p_y", "L_z") if robot.planar else ("p_x", "p_y", "p_z", "L_x", "L_y", "L_z")
    clearance, radius, frames = None, None, ()
    along = task.clearance_along(time, x)
    if along is not None:
        frames, clearance = along
        radius = task.keep_out
    return CaptureEvidence(
        time=time,
        capture_time=float(time[-1]),
        distance=distance,
        relative_speed=speed,
        momentum=world_momentum(task, x),
        momentum_reference=np.asarray(task.world_momentum, dtype=float),
        momentum_names=names,
        clearance=clearance,
        keep_out=radius,
        keep_out_frames=tuple(frames),
    )


def world_momentum(task: Capture, states: np.ndarray) -> np.ndarray:
    """The chaser's world momentum ``[p; L_com]`` (m, k) along chaser states ``(m, nx)``.

    The pieces of :func:`~freefloat.planning.capture.capture_report`'s momentum drift: the base
    twist from the reduced dynamics (under the task's momentum, seen in base axes through the
    attitude), then ``robot.momentum_world`` of ``q, qd``, that twist and the attitude. It checks
    that the attitude carries the momentum's direction, not the physics of the twist map.
    """
    robot, n, k_att = task.robot, task.n_joints, task.robot.attitude_dim
    f = robot.functions
    x = np.asarray(states, dtype=float)
    m = x.shape[0]
    q, qd = x[:, :n].T, x[:, n : 2 * n].T
    attitude = x[:, 2 * n : 2 * n + k_att].T
    if task.has_momentum:
        h = f.base_momentum.map(m)(attitude, np.tile(task.world_momentum[:, None], (1, m)))
        twist = f.base_twist_with_momentum.map(m)(q, qd, h)
    else:
        twist = f.base_twist.map(m)(q, qd)
    if not robot.planar:
        attitude = attitude / np.linalg.norm(attitude, axis=0, keepdims=True)
    return np.asarray(f.momentum_world.map(m)(q, qd, twist, attitude)).T


# -- the figures ---------------------------------------------------------------------------------


def plot_capture_distance(
    task: Capture,
    simulation: Any,
    path: str | os.PathLike,
    *,
    evidence: CaptureEvidence | None = None,
) -> Path:
    """End-effector origin to grapple point distance over time (m, log scale).

    Parameters
    ----------
    task : Capture
    simulation : Simulation
        The result's independent simulation (see :func:`capture_evidence`).
    path : path-like
        PNG file to write.
    evidence : CaptureEvidence, optional
        Computed once by :func:`capture_evidence` for several figures; default computed here.

    Returns
    -------
    Path
    """
    ev = evidence if evidence is not None else capture_evidence(task, simulation)
    return _plot_residual(
        ev,
        ev.distance,
        path,
        gid="capture_distance",
        label="|p_ee \u2212 p_g|",
        unit="m",
        ylabel="end effector to grapple point (m)",
        title="Distance from the end effector to the grapple point",
    )


def plot_capture_speed(
    task: Capture,
    simulation: Any,
    path: str | os.PathLike,
    *,
    evidence: CaptureEvidence | None = None,
) -> Path:
    """Speed of the end effector relative to the grapple point over time (m/s, log scale).

    Zero at capture is the impact-free condition ``v_ee(tf) = v_g(tf)``. Parameters as in
    :func:`plot_capture_distance`.
    """
    ev = evidence if evidence is not None else capture_evidence(task, simulation)
    return _plot_residual(
        ev,
        ev.relative_speed,
        path,
        gid="capture_speed",
        label="|v_ee \u2212 v_g|",
        unit="m/s",
        ylabel="relative speed (m/s)",
        title="Speed of the end effector relative to the grapple point",
    )


def _plot_residual(
    ev: CaptureEvidence,
    values: np.ndarray,
    path: str | os.PathLike,
    *,
    gid: str,
    label: str,
    unit: str,
    ylabel: str,
    title: str,
) -> Path:
    fig, (ax,) = new_figure()
    positive = np.where(values > 0, values, np.nan)
    ax.plot(ev.time, positive, color=color(0), lw=1.6, label=label, gid=gid)
    final = float(values[-1])
    _mark_capture(ax, ev.capture_time)
    if final > 0:
        ax.plot(
            [ev.capture_time],
            [final],
            "o",
            color=color(3),
            ms=5,
            label=f"at capture: {_sci(final)} {unit}",
        )
    if np.any(np.isfinite(positive)):
        log_y(ax)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(
        f"{title}, at capture {_sci(final)} {unit}\n"
        "independent simulation (DOP853) against the target's numeric motion; world axes",
        fontsize=10,
    )
    arrange(fig, [ax])
    return save_png(fig, path)


def plot_capture_momentum(
    task: Capture,
    simulation: Any,
    path: str | os.PathLike,
    *,
    evidence: CaptureEvidence | None = None,
) -> Path:
    """The chaser's world momentum over time: its components and their drift (conservation).

    Top: ``p`` (kg m/s) and ``L`` about the system CoM (kg m^2/s), world axes, rebuilt from the
    simulated states (:func:`world_momentum`). Bottom: ``|h(t) - h|`` against the task's
    momentum ``h`` (log scale; exactly zero values are not drawn). Parameters as in
    :func:`plot_capture_distance`.
    """
    ev = evidence if evidence is not None else capture_evidence(task, simulation)
    fig, (top, bottom) = new_figure(rows=2)
    for i, name in enumerate(ev.momentum_names):
        unit = "kg m/s" if name.startswith("p") else "kg m\u00b2/s"
        top.plot(
            ev.time,
            ev.momentum[:, i],
            color=color(i),
            lw=1.6,
            label=f"{name} ({unit})",
            gid=f"capture_momentum_{name}",
        )
    _mark_capture(top, ev.capture_time)
    top.set_ylabel("momentum (kg m/s, kg m\u00b2/s)")
    drift = np.linalg.norm(ev.momentum - ev.momentum_reference, axis=1)
    # Flat lines at the task's values, not rounding noise blown up to fill the axes.
    reference = ev.momentum_reference
    pad = max(0.1 * float(np.max(np.abs(reference))), 10.0 * float(np.max(drift)), 1e-3)
    top.set_ylim(float(reference.min()) - pad, float(reference.max()) + pad)
    shown = np.where(drift > 0, drift, np.nan)
    bottom.plot(
        ev.time,
        shown,
        color="k",
        lw=1.2,
        label="drift |h(t) \u2212 h| (mixed units)",
        gid="capture_momentum_drift",
    )
    bottom.axvline(ev.capture_time, color="0.3", linestyle="--", lw=1.0)
    if np.any(np.isfinite(shown)):
        log_y(bottom)
    bottom.set_ylabel("drift")
    relative = (
        f"{_sci(ev.momentum_relative_drift)} relative"
        if np.any(reference != 0)
        else "zero momentum: absolute"
    )
    bottom.set_xlabel("time t (s)")
    top.set_title(
        "Chaser's world momentum along the independent simulation (DOP853), world axes\n"
        f"largest drift {_sci(ev.momentum_drift)} ({relative}); "
        "p linear, L about the system CoM\n"
        "rebuilt from the simulated q, q\u0307, base attitude and the reduced dynamics' "
        "base twist",
        fontsize=10,
    )
    arrange(fig, [top, bottom])
    return save_png(fig, path)


def plot_capture_clearance(
    task: Capture,
    simulation: Any,
    path: str | os.PathLike,
    *,
    evidence: CaptureEvidence | None = None,
) -> Path:
    """Clearance of the kept-out frames from the target over time (m): distance less radius.

    For a task with ``keep_out = r``: ``|p_frame(t) - r_T(t)| - r`` for each of
    ``keep_out_frames``, ``r_T`` the target's CoM. Non-negative where the path constraint
    ``keep_out`` holds (it is imposed at the collocation nodes only). Parameters as in
    :func:`plot_capture_distance`.

    Raises
    ------
    ProblemDefinitionError
        If the task has no ``keep_out``.
    """
    ev = evidence if evidence is not None else capture_evidence(task, simulation)
    if ev.clearance is None or ev.keep_out is None:
        raise ProblemDefinitionError(
            describe(
                "plot_capture_clearance: task",
                "a Capture with keep_out",
                "no keep_out",
                "give keep_out=... (m), or leave this figure out.",
            )
        )
    fig, (ax,) = new_figure()
    for i, name in enumerate(ev.keep_out_frames):
        ax.plot(
            ev.time,
            ev.clearance[:, i],
            color=color(i),
            lw=1.6,
            label=plain_text(name),
            gid=f"capture_clearance_{name}",
        )
    ax.axhline(0.0, color="k", linestyle=":", lw=1.0, label=f"keep-out radius {ev.keep_out:g} m")
    _mark_capture(ax, ev.capture_time)
    worst = int(np.argmin(np.min(ev.clearance, axis=0)))
    lowest = float(np.min(ev.clearance))
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("clearance (m)")
    ax.set_title(
        f"Clearance from the target: distance to its CoM less {ev.keep_out:g} m; smallest "
        f"{lowest:.3g} m ({plain_text(ev.keep_out_frames[worst])})\n"
        "independent simulation (DOP853); constrained at the collocation nodes",
        fontsize=10,
    )
    arrange(fig, [ax])
    return save_png(fig, path)


@dataclass(frozen=True)
class WrenchEvidence:
    """The grasp wrench over a detumble phase (world axes, SI units).

    Attributes
    ----------
    node_time, node_force, node_torque : ndarray (k,)
        At the collocation nodes (the constrained points), from the collocated states and
        torques: time (s), ``|F|`` (N), torque about the target's CoM (N m).
    time, force, torque : ndarray (m,)
        Along the independent simulation of the detumble phase, under its interpolated torques.
    force_limit, torque_limit : float or None
        The task's limits.
    """

    node_time: np.ndarray
    node_force: np.ndarray
    node_torque: np.ndarray
    time: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    force_limit: float | None
    torque_limit: float | None


def wrench_evidence(plan: Any, phase: Any, simulation: Any) -> WrenchEvidence:
    """The grasp wrench of a solved detumble phase at its nodes and along its simulation.

    Parameters
    ----------
    plan : CaptureAndDetumble
    phase : PhaseSolution
        The detumble phase of the solution (``result.solution.phase(1)``).
    simulation : Simulation
        Its successful simulation (``freefloat.verify.simulate(result.solution, phase=1)``).
    """
    if simulation is None or not getattr(simulation, "success", False):
        raise ProblemDefinitionError(
            describe(
                "detumble figures: simulation",
                "a successful Simulation of the detumble phase",
                "none" if simulation is None else getattr(simulation, "message", "a failed one"),
                "pass freefloat.verify.simulate(result.solution, phase=1).",
            )
        )
    nodes = phase.discretisation.node_state_points
    node_time = np.asarray(phase.time)[nodes]
    f_nodes, tau_nodes = plan.grasp_wrench_along(node_time, phase.states[nodes], phase.controls)
    time = np.asarray(simulation.time, dtype=float)
    f_sim, tau_sim = plan.grasp_wrench_along(time, simulation.states, phase.control(time))
    # A planar torque is signed (about z); a spatial one is drawn as its norm, as it is bounded.
    return WrenchEvidence(
        node_time=node_time,
        node_force=np.linalg.norm(f_nodes, axis=1),
        node_torque=_signed_or_norm(tau_nodes),
        time=time,
        force=np.linalg.norm(f_sim, axis=1),
        torque=_signed_or_norm(tau_sim),
        force_limit=None if plan.max_grasp_force is None else float(plan.max_grasp_force),
        torque_limit=None if plan.max_grasp_torque is None else float(plan.max_grasp_torque),
    )


def _signed_or_norm(torque: Any) -> np.ndarray:
    values = np.asarray(torque, dtype=float)
    return values if values.ndim == 1 else np.linalg.norm(values, axis=1)


def plot_detumble_grasp_wrench(
    plan: Any,
    phase: Any,
    simulation: Any,
    path: str | os.PathLike,
    *,
    evidence: WrenchEvidence | None = None,
) -> Path:
    """The force and torque the end effector applies to the held target over the detumble.

    Top: ``|F|`` (N); bottom: the torque about the target's CoM (N m); each along the
    independent simulation (line) and at the collocation nodes (markers), the limits dotted.

    Parameters
    ----------
    plan : CaptureAndDetumble
    phase : PhaseSolution
        The detumble phase of the solution.
    simulation : Simulation
        Its simulation.
    path : path-like
        PNG file to write.
    evidence : WrenchEvidence, optional
        Computed by :func:`wrench_evidence`; default computed here.

    Returns
    -------
    Path
    """
    ev = evidence if evidence is not None else wrench_evidence(plan, phase, simulation)
    fig, (top, bottom) = new_figure(rows=2)
    spatial = not plan.capture.robot.planar
    torque_label = "|torque| (N m)" if spatial else "torque (N m)"
    rows = (
        (top, ev.force, ev.node_force, ev.force_limit, "force", "|F| (N)", "N"),
        (bottom, ev.torque, ev.node_torque, ev.torque_limit, "torque", torque_label, "N m"),
    )
    for row, (ax, along, nodes, limit, what, label, unit) in enumerate(rows):
        ax.plot(
            ev.time,
            along,
            color=color(0),
            lw=1.6,
            label="simulation" if row == 0 else None,
            gid=f"grasp_{what}_simulation",
        )
        ax.plot(
            ev.node_time,
            nodes,
            "o",
            color=color(3),
            ms=3.5,
            label="collocation nodes" if row == 0 else None,
            gid=f"grasp_{what}_nodes",
        )
        reach = float(np.max(np.abs(along)))
        if limit is not None:
            ax.axhline(limit, color="k", linestyle=":", lw=1.0, label=f"limit {limit:g} {unit}")
            if what == "torque" and not spatial:
                ax.axhline(-limit, color="k", linestyle=":", lw=1.0)
            reach = max(reach, limit)
        # From zero (the force) or symmetric (the torque): a bound held along the phase shows
        # as a flat line at the limit, not as rounding noise blown up to fill the axes.
        reach = 1.15 * reach if reach > 0 else 1.0
        ax.set_ylim(0.0 if what == "force" or spatial else -reach, reach)
        ax.set_ylabel(label)
    bottom.set_xlabel("time t (s)")
    peak_f, peak_t = float(np.max(ev.force)), float(np.max(np.abs(ev.torque)))
    top.set_title(
        "Grasp wrench on the held target over the detumble phase, world axes\n"
        f"peak |F| {peak_f:.4g} N, peak |torque| {peak_t:.4g} N m along the independent "
        "simulation (DOP853)",
        fontsize=10,
    )
    arrange(fig, [top, bottom])
    return save_png(fig, path)


def capture_figures(
    task: Capture,
    simulation: Any,
    directory: str | os.PathLike,
    *,
    names: Sequence[str] | None = None,
) -> dict[str, Path]:
    """Write the capture figures into ``directory`` under :data:`CAPTURE_FIGURE_FILES`, and
    for a capture with a detumble phase those of :data:`DETUMBLE_FIGURE_FILES`.

    Parameters
    ----------
    task : Capture
    simulation : Simulation
        The result's successful simulation; a run's :class:`freefloat.io.run.CaptureSimulation`
        (``run.simulation``) also carries the detumble phase's simulation and solution.
    directory : path-like
        Created if missing.
    names : sequence of str, optional
        Which figures; default all of them (``capture_clearance`` only when the task has
        ``keep_out``, ``detumble_grasp_wrench`` only with a detumble phase and its simulation).

    Returns
    -------
    dict of str to Path
        In the order of :data:`CAPTURE_FIGURE_FILES`, then :data:`DETUMBLE_FIGURE_FILES`.
    """
    every = {**CAPTURE_FIGURE_FILES, **DETUMBLE_FIGURE_FILES}
    chosen = list(every) if names is None else list(names)
    unknown = [name for name in chosen if name not in every]
    if unknown or isinstance(names, str):
        raise ProblemDefinitionError(
            describe(
                "capture_figures: names",
                f"a list of some of {list(every)}",
                names,
                'e.g. names=["capture_distance"].',
            )
        )
    evidence = capture_evidence(task, simulation)
    if evidence.clearance is None and names is None:
        chosen.remove("capture_clearance")
    # A capture with a detumble phase: the run's simulation (io.run.CaptureSimulation) also
    # holds the detumble phase's simulation and solution.
    plan = getattr(task, "detumble", None)
    second = getattr(simulation, "detumble", None)
    second_phase = getattr(simulation, "detumble_solution", None)
    has_detumble = plan is not None and second is not None and second_phase is not None
    if not has_detumble and "detumble_grasp_wrench" in chosen:
        if names is not None:
            raise ProblemDefinitionError(
                describe(
                    "capture_figures: names",
                    "detumble_grasp_wrench only for a capture with a detumble phase and the "
                    "run's simulation of both phases",
                    names,
                    "leave detumble_grasp_wrench out, or pass run.simulation of such a run.",
                )
            )
        chosen.remove("detumble_grasp_wrench")
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True)
    draw = {
        "capture_distance": plot_capture_distance,
        "capture_speed": plot_capture_speed,
        "capture_momentum": plot_capture_momentum,
        "capture_clearance": plot_capture_clearance,
    }
    written = {}
    for key in every:
        if key not in chosen:
            continue
        target = folder / every[key]
        if key == "detumble_grasp_wrench":
            written[key] = plot_detumble_grasp_wrench(plan, second_phase, second, target)
        else:
            written[key] = draw[key](task, simulation, target, evidence=evidence)
    return written


# -- helpers -------------------------------------------------------------------------------------


def _mark_capture(ax: Any, tf: float) -> None:
    """The capture instant: a dashed vertical line, labelled with ``tf``."""
    ax.axvline(tf, color="0.3", linestyle="--", lw=1.0, label=f"capture, t_f = {tf:.4g} s")


def _sci(value: float) -> str:
    """``6.7e-10`` as ``6.7×10⁻¹⁰`` (two digits; plain text, no mathtext)."""
    if value == 0 or not math.isfinite(value):
        return f"{value:g}"
    exponent = math.floor(math.log10(abs(value)))
    if -2 <= exponent <= 3:
        return f"{value:.3g}"
    mantissa = value / 10.0**exponent
    if round(mantissa, 1) >= 10:
        mantissa, exponent = mantissa / 10, exponent + 1
    power = "10" + str(exponent).translate(_SUPERSCRIPT)
    return f"{mantissa:.2g}\u00d7{power}"


__all__ = [
    "CAPTURE_FIGURE_FILES",
    "DETUMBLE_FIGURE_FILES",
    "CaptureEvidence",
    "WrenchEvidence",
    "capture_evidence",
    "capture_figures",
    "plot_capture_clearance",
    "plot_capture_distance",
    "plot_capture_momentum",
    "plot_capture_speed",
    "plot_detumble_grasp_wrench",
    "world_momentum",
    "wrench_evidence",
]
