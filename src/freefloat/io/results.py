"""The results directory of a run: data files, figures, animation and report.

Files (every one written atomically, so a failed or interrupted run keeps what it had):

* ``summary.json``: status, objective, final time, J1 J2 J3, mesh iterations, collocation
  points, max mesh error, max simulation error, wall time, method, where each kind of bound
  came from (``bounds_from``: ``"config"``, ``"urdf"`` or ``"default"`` per ``joint_bounds``,
  ``rate_bounds``, ``torque_bounds``), versions, resolved config;
* ``trajectory.csv``: a dense uniform time grid: time, q, qd, tau, base attitude, base angular
  velocity;
* ``nodes.csv``: the collocation solution at its state points and nodes, with their interval;

The CSV headers carry each column's unit in brackets, ``q_joint1 [rad]``, ``tau_joint1 [N m]``
(SI; a prismatic joint's are m, m/s and N; a quaternion component's ``[-]``), and name each
column as the problem names its variable: the joint torques are ``tau_*`` in both files, as in
``solution.json`` and the figures. Every base angle is in rad, as ``base_rotation`` in
``summary.json`` and the attitude figure. A reader that wants the bare names splits on
``" ["``.
* ``trajectory_<phase>.csv`` and ``nodes_<phase>.csv``: the same two tables for each later
  phase of a multi-phase task (the ``detumble`` after a capture): that phase's states and
  controls on a uniform grid of its time span, and at its state points and nodes;
* ``solution.json``: what ``freefloat verify`` needs to rebuild the solution (mesh, scheme,
  values at the state points and nodes), for the first phase at the top level and, with more
  than one phase, for every phase under ``phases``;
* ``mesh_history.json``: one entry per mesh iteration;
* PNG figures, ``animation.gif`` and ``report.html``, written by :mod:`freefloat.outputs`
  (figures are drawn in the plotting room, above this one).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
import platform
import re
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from freefloat._version import __version__
from freefloat.io.atomic import write_json, write_text
from freefloat.io.build import bounds_from
from freefloat.io.run import Run
from freefloat.nlp.native_blas import blas_description
from freefloat.planning.capture import Capture, capture_report
from freefloat.planning.detumble import detumble_report
from freefloat.refinement.between_nodes import BetweenNodes, check_simulation
from freefloat.solution import PhaseSolution
from freefloat.verify import base_motion

DENSE_POINTS = 501
"""Rows of trajectory.csv."""


def versions() -> dict[str, str]:
    """Versions of freefloat, casadi, IPOPT (the library bundled with casadi) and Python, and
    the BLAS its linear solver ran on (:mod:`freefloat.nlp.native_blas`)."""
    return {
        "freefloat": __version__,
        "casadi": ca.__version__,
        "ipopt": _ipopt_version(),
        "blas": blas_description(),
        "python": platform.python_version(),
    }


def _ipopt_version() -> str:
    # casadi's wheel ships libipopt.so.X.Y.Z; its suffix is the IPOPT version.
    folder = Path(ca.__file__).parent
    for library in sorted(folder.glob("libipopt.so.*.*.*")) + sorted(
        folder.glob("libipopt*.dylib")
    ):
        match = re.search(r"(\d+\.\d+\.\d+)", library.name)
        if match:
            return match.group(1)
    return "unknown"


def summary(run: Run) -> dict[str, Any]:
    """The ``summary.json`` dictionary of a run."""
    result = run.result
    last = result.history[-1] if result.history else None
    sol = result.solution
    phase = sol.phase(0) if sol is not None else None
    return {
        "status": result.status.value,
        "message": result.message,
        "success": result.success,
        "objective": result.objective,
        "final_time": phase.tf if phase is not None else None,
        "J1": run.costs.J1 if run.costs else None,
        "J2": run.costs.J2 if run.costs else None,
        "J3": run.costs.J3 if run.costs else None,
        "mesh_iterations": len(result.history),
        "collocation_points": last.n_points if last else 0,
        "intervals": sum(len(d) for d in last.degrees) if last else 0,
        "max_mesh_error": last.max_error if last else None,
        "max_simulation_error": run.simulation.max_error if run.simulation else None,
        "max_relative_simulation_error": (
            run.simulation.max_relative_error if run.simulation else None
        ),
        **_between_nodes(run),
        **_capture(run),
        "base_rotation": _base_rotation(run),
        "wall_time_s": run.wall_time,
        "solve_wall_time_s": result.wall_time,
        "method": run.method,
        "scheme": run.config.method.scheme,
        "refiner": run.config.method.refiner,
        "tolerance": run.config.method.tolerance,
        "robot": run.robot.name,
        "bounds_from": bounds_from(run.task),
        "versions": versions(),
        "config": run.config.resolved(),
    }


def _between_nodes(run: Run) -> dict[str, Any]:
    """The bounds and path constraints checked between the nodes: on the solution's
    polynomials (the solve's own check) and along the independent simulation."""
    result, sim = run.result, run.simulation
    checks: dict[str, BetweenNodes | None] = {"interpolants": result.between_nodes}
    checks["simulation"] = None
    if sim is not None and sim.success and result.solution is not None:
        sol = result.solution
        phase, psol = sol.transcription.problem.phases[0], sol.phase(0)
        checks["simulation"] = check_simulation(
            phase,
            psol.mesh,
            psol.t0,
            psol.tf,
            sim.time,
            sim.states,
            psol.control(sim.time, admissible=False),
            psol.parameters,
            # An inverse-dynamics run's path constraints hold its own residuals (RNEA,
            # momentum) of the collocated accelerations: along the simulated physics only
            # the state bounds mean something.
            path=getattr(run.task, "formulation", "reduced") == "reduced",
        )
    out: dict[str, Any] = {}
    for suffix, check in (("", checks["interpolants"]), ("_simulation", checks["simulation"])):
        out[f"max_between_node_violation{suffix}"] = None if check is None else check.max_violation
        out[f"between_nodes{suffix}"] = _between_text(check)
    out["between_nodes_detail"] = {
        key: None if check is None else check.as_dict() for key, check in checks.items()
    }
    return out


def _capture(run: Run) -> dict[str, Any]:
    """A capture task's evidence: the capture conditions at the collocated and at the simulated
    final state (against the numerically integrated target), base disturbance, momentum."""
    if not isinstance(run.task, Capture) or run.simulation is None or not run.simulation.success:
        return {}
    report = capture_report(run.task, run.result, run.simulation)
    along = run.task.clearance_along(run.simulation.time, run.simulation.states)
    clearance = None
    if along is not None:
        frames, values = along
        worst = np.unravel_index(int(np.argmin(values)), values.shape)
        clearance = {
            "min_clearance": float(values[worst]),
            "frame": frames[worst[1]],
            "time": float(run.simulation.time[worst[0]]),
            "keep_out": run.task.keep_out,
        }
    return {
        "capture": {
            # The kept-out frames' clearance from the target along the simulation (None
            # without keep_out): its minimum, which frame and when.
            "clearance": clearance,
            "capture_time": report.capture_time,
            "solution": dataclasses.asdict(report.solution),
            "simulation": dataclasses.asdict(report.simulation),
            "base_rotation": report.base_rotation,
            "max_base_rate": report.max_base_rate,
            "momentum_drift": report.momentum_drift,
            "momentum_relative_drift": report.momentum_relative_drift,
            # With a [task.detumble] table: the second phase (None without one).
            "detumble": _detumble(run),
        }
    }


def _detumble(run: Run) -> dict[str, Any] | None:
    """The detumble phase's evidence (:func:`~freefloat.planning.detumble.detumble_report`):
    grasp wrench peaks against the limits, joint rates at the end, the total momentum through
    both phases of the simulation, base disturbance. None without a detumble phase."""
    plan = getattr(run.task, "detumble", None)
    sim = run.simulation
    second = getattr(sim, "detumble", None)
    if plan is None or second is None or not second.success or run.result.solution is None:
        return None
    report = detumble_report(plan, run.result, sim, second)
    return {
        "capture_time": report.capture_time,
        "end_time": report.end_time,
        "duration": report.duration,
        "grasp_wrench": {
            "force_limit": report.grasp_force_limit,
            "torque_limit": report.grasp_torque_limit,
            "max_force_solution": report.max_grasp_force_solution,
            "max_torque_solution": report.max_grasp_torque_solution,
            "max_force_simulation": report.max_grasp_force_simulation,
            "max_torque_simulation": report.max_grasp_torque_simulation,
        },
        "final_joint_rates_solution": list(report.final_joint_rates_solution),
        "final_joint_rates_simulation": list(report.final_joint_rates_simulation),
        "momentum": {
            "start": list(report.momentum_start),
            "before_capture": list(report.momentum_before_capture),
            "after_capture": list(report.momentum_after_capture),
            "end": list(report.momentum_end),
            "drift": report.momentum_drift,
            "relative_drift": report.momentum_relative_drift,
        },
        "base_rotation": report.base_rotation,
        "max_base_rate": report.max_base_rate,
        "final_base_rate": report.final_base_rate,
        "max_simulation_error": report.simulation_error,
    }


def _between_text(check: BetweenNodes | None) -> str:
    if check is None:
        return "not checked"
    worst = check.worst
    if worst is None:
        return "every state bound and path constraint holds"
    return worst.describe()


def _base_rotation(run: Run) -> float | None:
    """Base rotation angle at tf from the initial attitude, rad."""
    traj = dense_trajectory(run)
    return None if traj is None else float(traj["base_rotation"][-1])


def dense_trajectory(run: Run, points: int = DENSE_POINTS) -> dict[str, np.ndarray] | None:
    """Time grid, q, qd, u, base attitude and base angular velocity on a uniform grid.

    The base attitude is the state's when the task carries it, else integrated from the base
    angular velocity (:func:`freefloat.verify.base_motion`, as in the figures).
    """
    if run.result.solution is None:
        return None
    phase = run.result.solution.phase(0)
    motion = base_motion(phase, run.task, points=points)
    return {
        "time": motion.time,
        "q": motion.q,
        "qd": motion.qd,
        "u": phase.control(motion.time),
        "attitude": motion.attitude,
        "omega": motion.omega,
        "base_rotation": motion.rotation_angle(),
    }


def joint_units(run: Run) -> tuple[list[str], list[str], list[str]]:
    """Units of each joint's position, rate and effort: rad, rad/s, N m (prismatic: m, m/s, N)."""
    kinds = [joint.kind for joint in run.robot.joints]
    prismatic = [kind == "prismatic" for kind in kinds]
    return (
        ["m" if p else "rad" for p in prismatic],
        ["m/s" if p else "rad/s" for p in prismatic],
        ["N" if p else "N m" for p in prismatic],
    )


def control_units(run: Run, phase: PhaseSolution | None = None) -> list[str]:
    """The unit of each control of ``phase`` (default the first): the joint torques (N m, N),
    then an inverse-dynamics formulation's joint accelerations, base twist and base
    acceleration (``qdd_*``, ``V0_*``, ``A0_*``; linear ``x y z``, angular ``w*``)."""
    q_units, _, tau_units = joint_units(run)
    n = len(tau_units)
    if phase is None and run.result.solution is not None:
        phase = run.result.solution.phase(0)
    names = phase.control_names if phase is not None else ()
    units = list(tau_units)
    for name in names[n:]:
        kind, _, axis = name.partition("_")
        angular = axis.startswith("w")
        if kind == "qdd":
            joint = names[n:].index(name)
            units.append(f"{q_units[joint]}/s^2")
        elif kind == "V0":
            units.append("rad/s" if angular else "m/s")
        else:
            units.append("rad/s^2" if angular else "m/s^2")
    return units


def _attitude_unit(name: str) -> str:
    # theta0 is an angle; the quaternion's components (e0_*, n0, a capture target's
    # target_e_*, target_n) are pure numbers; a target's body rates (target_w_*) are in rad/s.
    if name.startswith("theta"):
        return "rad"
    return "rad/s" if name.startswith("target_w_") else "-"


def _with_unit(name: str, unit: str) -> str:
    return f"{name} [{unit}]"


def state_units(run: Run, names: list[str] | tuple[str, ...]) -> list[str]:
    """The unit of each of the task's states: joint positions, joint rates, then the attitude
    (and a capture target's attitude quaternion and body rates)."""
    q, qd, _ = joint_units(run)
    n = len(q)
    return [*q, *qd, *(_attitude_unit(name) for name in names[2 * n :])][: len(names)]


def _csv(header: list[str], rows: np.ndarray) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(float(v)) for v in row])
    return buffer.getvalue()


def write_data(directory: Path, run: Run) -> dict[str, Path]:
    """summary.json, trajectory.csv, nodes.csv, solution.json and mesh_history.json."""
    files: dict[str, Path] = {}
    files["mesh_history"] = write_json(
        directory / "mesh_history.json", [row.as_dict() for row in run.result.history]
    )
    sol = run.result.solution
    labels = run.task.joint_labels
    if sol is not None:
        phase = sol.phase(0)
        traj = dense_trajectory(run)
        assert traj is not None
        n = len(labels)
        # The attitude states only: a capture task carries its target's states after them.
        att_names = (
            list(phase.state_names[2 * n : 2 * n + run.robot.attitude_dim])
            if run.task.tracks_attitude
            else (["theta0"] if run.robot.planar else ["e0_x", "e0_y", "e0_z", "n0"])
        )
        omega_names = ["w0_z"] if run.robot.planar else ["w0_x", "w0_y", "w0_z"]
        q_units, qd_units, tau_units = joint_units(run)
        header = (
            [_with_unit("time", "s")]
            + [_with_unit(f"q_{j}", u) for j, u in zip(labels, q_units, strict=True)]
            + [_with_unit(f"qd_{j}", u) for j, u in zip(labels, qd_units, strict=True)]
            + [_with_unit(f"tau_{j}", u) for j, u in zip(labels, tau_units, strict=True)]
            + [_with_unit(a, _attitude_unit(a)) for a in att_names]
            + [_with_unit(w, "rad/s") for w in omega_names]
        )
        table = np.column_stack(
            # The torques: an inverse-dynamics formulation's other controls (qdd, base twist
            # and acceleration) are in nodes.csv and solution.json.
            [traj["time"], traj["q"], traj["qd"], traj["u"][:, :n], traj["attitude"], traj["omega"]]
        )
        files["trajectory"] = write_text(directory / "trajectory.csv", _csv(header, table))
        files["nodes"] = write_text(directory / "nodes.csv", _nodes_csv(phase, run))
        for k in range(1, len(sol.phases)):
            # A later phase (the detumble after a capture): its own two tables, named after it.
            later = sol.phase(k)
            files[f"trajectory_{later.name}"] = write_text(
                directory / f"trajectory_{later.name}.csv", _phase_trajectory_csv(later, run)
            )
            files[f"nodes_{later.name}"] = write_text(
                directory / f"nodes_{later.name}.csv", _nodes_csv(later, run)
            )
        files["solution"] = write_json(directory / "solution.json", solution_data(run))
    files["summary"] = write_json(directory / "summary.json", summary(run))
    return files


def _phase_trajectory_csv(phase, run: Run, points: int = DENSE_POINTS) -> str:
    """A later phase's states and controls on a uniform grid of its time span."""
    time_grid = np.linspace(phase.t0, phase.tf, points)
    header = [
        _with_unit("time", "s"),
        *(
            _with_unit(name, unit)
            for name, unit in zip(
                phase.state_names, state_units(run, phase.state_names), strict=True
            )
        ),
        *(
            _with_unit(name, unit)
            for name, unit in zip(phase.control_names, control_units(run, phase), strict=True)
        ),
    ]
    table = np.column_stack([time_grid, phase.state(time_grid), phase.control(time_grid)])
    return _csv(header, table)


def _nodes_csv(phase, run: Run) -> str:
    """State points with their interval, and the control where the point is a node."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    states = [
        _with_unit(name, unit)
        for name, unit in zip(phase.state_names, state_units(run, phase.state_names), strict=True)
    ]
    controls = [
        _with_unit(name, unit)
        for name, unit in zip(phase.control_names, control_units(run, phase), strict=True)
    ]
    writer.writerow(["kind", "interval", _with_unit("time", "s"), *states, *controls])
    disc = phase.discretisation
    node_of_point = {int(p): i for i, p in enumerate(disc.node_state_points)}
    # From the discretisation's numbering, not from the times: a Radau node on a breakpoint
    # (tau = -1 of interval k+1) rounds to just below it and interval_of gave k.
    starts = np.searchsorted(np.asarray(disc.interval_start), np.arange(len(phase.time)), "right")
    interval_of_point = starts - 1
    for point, node in node_of_point.items():
        interval_of_point[point] = int(disc.node_interval[node])
    for p, t in enumerate(phase.time):
        node = node_of_point.get(p)
        controls = (
            phase.controls[node] if node is not None else [math.nan] * len(phase.control_names)
        )
        kind = "node" if node is not None else "end"
        writer.writerow(
            [kind, int(interval_of_point[p]), repr(float(t))]
            + [repr(float(v)) for v in phase.states[p]]
            + [repr(float(v)) for v in controls]
        )
    return buffer.getvalue()


def solution_data(run: Run) -> dict[str, Any]:
    """Mesh, scheme and node values: enough to rebuild the solution's interpolants."""
    assert run.result.solution is not None
    sol = run.result.solution
    data = _phase_data(run, sol.phase(0))
    if len(sol.phases) > 1:
        # Every phase (the first one's keys stay at the top level, which `verify` reads).
        data["phases"] = [_phase_data(run, sol.phase(k)) for k in range(len(sol.phases))]
    return data


def _phase_data(run: Run, phase: PhaseSolution) -> dict[str, Any]:
    return {
        "phase": phase.name,
        "scheme": run.config.method.scheme,
        "breakpoints": list(phase.mesh.breakpoints),
        "degrees": list(phase.mesh.degrees),
        "t0": phase.t0,
        "tf": phase.tf,
        "states": phase.states.tolist(),
        "controls": phase.controls.tolist(),
        "parameters": np.asarray(phase.parameters).tolist(),
        "state_names": list(phase.state_names),
        "control_names": list(phase.control_names),
    }
