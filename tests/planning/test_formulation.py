"""The inverse-dynamics formulation of PointToPoint: the same physics as the reduced one.

``formulation="inverse-dynamics"`` makes ``qdd``, the base twist and the base acceleration
controls constrained by the floating-base RNEA and the momentum condition; the optimum, the
motion and the forward-dynamics simulation must be those of ``formulation="reduced"``.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat._core.errors import ConfigError, ProblemDefinitionError
from freefloat.io.build import build_robot, build_task
from freefloat.io.config import parse_config
from freefloat.planning import PointToPoint, Weights
from freefloat.verify import simulate

PI = math.pi
PAPER = {
    "q0": [PI / 14, PI / 19],
    "qf": [PI / 3, 4 * PI / 5],
    "rate_bounds": (-1.0, 1.0),
    "torque_bounds": ([-10.0, -8.0], [10.0, 8.0]),
    "weights": Weights(time=0.7, effort=0.1, base=2.0),
}
"""The seed paper's task (Table 2 and its weights)."""


def _solve(task: PointToPoint, tolerance: float):
    result = ff.solve(
        task.problem(),
        ff.Mesh.uniform(1, 10),
        scheme=ff.Radau(),
        refiner=ff.PHAdaptive(tolerance=tolerance),
    )
    assert result.status is ff.Status.SOLVED, result.message
    return result


def _pair(robot, tolerance: float, **kwargs):
    """Solutions of the reduced and the inverse-dynamics formulation of one task."""
    tasks = [PointToPoint(robot, formulation=f, **kwargs) for f in ("reduced", "inverse-dynamics")]
    return tasks, [_solve(task, tolerance) for task in tasks]


def _rnea_residual(task: PointToPoint, result) -> float:
    """Largest ``|RNEA(q, qd, qdd, V0, A0) - [0; tau]|`` and momentum residual at the nodes."""
    robot, n, k = task.robot, task.n_joints, task.robot.twist_dim
    phase = result.solution.phase(0)
    x = phase.states[phase.discretisation.node_state_points]
    u = phase.controls
    m = u.shape[0]
    q, qd = x[:, :n].T, x[:, n : 2 * n].T
    tau, qdd = u[:, :n].T, u[:, n : 2 * n].T
    twist, acceleration = u[:, 2 * n : 2 * n + k].T, u[:, 2 * n + k :].T
    forces = np.asarray(robot.functions.inverse_dynamics.map(m)(q, qd, qdd, twist, acceleration))
    forces[k:] -= tau
    momentum = np.asarray(robot.functions.momentum.map(m)(q, qd, twist))
    if task.has_momentum:
        attitude = x[:, 2 * n : 2 * n + robot.attitude_dim].T
        world = np.tile(task.world_momentum[:, None], (1, m))
        momentum -= np.asarray(robot.functions.base_momentum.map(m)(attitude, world))
    return float(max(np.max(np.abs(forces)), np.max(np.abs(momentum))))


def _same_motion(tasks, results, tolerance: float) -> None:
    reduced, inverse = (r.solution.phase(0) for r in results)
    grid = np.linspace(0.0, 1.0, 51)
    times = [p.t0 + grid * (p.tf - p.t0) for p in (reduced, inverse)]
    n = tasks[0].n_joints
    a, b = reduced.state(times[0]), inverse.state(times[1])
    assert np.max(np.abs(a - b)) < tolerance
    ua, ub = reduced.control(times[0]), inverse.control(times[1])[:, :n]
    assert np.max(np.abs(ua - ub)) < 100 * tolerance  # torques: the sharper signal
    # The forward dynamics under the interpolated torques reproduce either solution.
    for task, result in zip(tasks, results, strict=True):
        simulation = simulate(result.solution, task.simulation_problem())
        assert simulation.success
        assert simulation.max_error < 10 * tolerance


def test_planar_seed_same_optimum_and_motion():
    robot = ff.robots.get("seed_two_link")
    tasks, results = _pair(robot, 1e-6, **PAPER)
    reduced, inverse = results
    assert inverse.objective == pytest.approx(reduced.objective, abs=1e-6)
    assert inverse.objective == pytest.approx(4.7271916, abs=1e-6)  # the paper's optimum
    _same_motion(tasks, results, 1e-5)
    assert _rnea_residual(tasks[1], inverse) < 1e-8
    # The cost terms see the torques only, not the extra controls.
    a, b = (task.cost_terms(r.solution) for task, r in zip(tasks, results, strict=True))
    np.testing.assert_allclose([b.J1, b.J2, b.J3], [a.J1, a.J2, a.J3], rtol=1e-6)


def test_spatial_arm_with_momentum_same_optimum_and_motion():
    """A spatial two-link arm, a tumbling start: the momentum and the quaternion enter."""
    robot = ff.robots.seed_two_link(planar=False)
    kwargs = {
        "q0": [0.2, 0.3],
        "qf": [0.9, 1.4],
        "tf": 3.0,
        "torque_bounds": (-20.0, 20.0),
        "weights": Weights(effort=1.0, base=1.0),
        "momentum": [0.0, 0.0, 0.0, 0.0, 0.0, 0.5],
    }
    tasks, results = _pair(robot, 1e-5, **kwargs)
    assert tasks[1].tracks_attitude
    assert results[1].objective == pytest.approx(results[0].objective, rel=1e-6)
    _same_motion(tasks, results, 1e-4)
    assert _rnea_residual(tasks[1], results[1]) < 1e-8


def test_inverse_dynamics_phase_layout():
    robot = ff.robots.get("seed_two_link")
    task = PointToPoint(robot, formulation="inverse-dynamics", **PAPER)
    phase = task.phase()
    names = [c.name for c in phase.controls]
    assert names[:2] == [f"tau_{j}" for j in task.joint_labels]
    assert len(names) == 2 + 2 + 3 + 3  # tau, qdd, V0, A0 (planar twist: 3)
    assert [c.name for c in phase.path_constraints][-2:] == ["rnea", "momentum"]
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 10)
    xdot = phase.dynamics(ca.SX.sym("t"), x, u, ca.SX.sym("p", 0))
    assert ca.is_equal(ca.SX(xdot), ca.vertcat(x[2:4], u[2:4]), 10)
    # The guess's extra controls are the guess's own motion: zero RNEA base wrench.
    guess = phase.guess
    assert guess is not None and guess.controls is not None
    q, qd = guess.states[:, :2], guess.states[:, 2:4]
    qdd, twist, acceleration = (guess.controls[:, a:b] for a, b in ((2, 4), (4, 7), (7, 10)))
    for i in range(len(guess.time)):
        np.testing.assert_allclose(robot.base_twist(q[i], qd[i]), twist[i], atol=1e-12)
        forces = robot.inverse_dynamics(q[i], qd[i], qdd[i], twist[i], acceleration[i])
        np.testing.assert_allclose(forces[:3], 0.0, atol=1e-9)


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        ("inverse_dynamics", r"Did you mean 'inverse-dynamics'\?"),
        ("rnea", r"got 'rnea'"),
        (3, r"got 3"),
    ],
)
def test_bad_formulation_is_named(value, fragment):
    robot = ff.robots.get("seed_two_link")
    with pytest.raises(
        ProblemDefinitionError,
        match=r"task: formulation: expected one of \"reduced\" or \"inverse-dynamics\".*"
        + fragment,
    ):
        PointToPoint(robot, formulation=value, **PAPER)


def test_reduced_simulation_problem_is_the_problem():
    robot = ff.robots.get("seed_two_link")
    task = PointToPoint(robot, **PAPER)
    assert task.simulation_problem().phases[0] is task.phase()


# -- the config key ----------------------------------------------------------------------------

SEED_CONFIG = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"


def _config_with(line: str) -> str:
    text = SEED_CONFIG.read_text(encoding="utf-8")
    assert "\n[task]\n" in text
    return text.replace("\n[task]\n", f"\n[task]\n{line}\n", 1)


@pytest.mark.parametrize("kind", ["reduced", "inverse-dynamics"])
def test_config_formulation_reaches_the_task(kind):
    config = parse_config(_config_with(f'formulation = "{kind}"'))
    assert config.task["formulation"] == kind
    assert build_task(config, build_robot(config)).formulation == kind


def test_config_formulation_default_and_mistakes():
    default = parse_config(SEED_CONFIG.read_text(encoding="utf-8"))
    assert build_task(default, build_robot(default)).formulation == "reduced"
    with pytest.raises(ConfigError) as caught:
        parse_config(_config_with('formulation = "inverse_dynamics"'), "c.toml")
    message = str(caught.value)
    assert message.startswith("c.toml:task.formulation: "), message
    assert "'inverse-dynamics'" in message and "'reduced'" in message, message
