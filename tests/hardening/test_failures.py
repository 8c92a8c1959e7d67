"""Hard and infeasible problems: the result names what failed, in the problem's own names.

IPOPT says ``Infeasible_Problem_Detected`` or ``Invalid_Number_Detected`` about an anonymous
vector; :func:`freefloat.diagnose.explain` names the constraint blocks, phase, node and
time, and :func:`freefloat.io.run.run_config` (the CLI and sweeps) appends it to the message.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
import freefloat._solve
from freefloat._core.status import Status
from freefloat.diagnose import explain, invalid_values, violated_constraints
from freefloat.io.config import parse_config
from freefloat.io.run import run_config


def _hyper_sensitive(dynamics) -> ff.Problem:
    return ff.Problem(
        ff.Phase(
            "main",
            states=[ff.State("x", bounds=(-50, 50), initial=1.0, final=1.5)],
            controls=[ff.Control("u", bounds=(-50, 50))],
            dynamics=dynamics,
            lagrange=lambda t, x, u, p: 0.5 * (x**2 + u**2),
            t0=0.0,
            tf=50.0,
        )
    )


def test_inf_in_user_dynamics_during_the_solve_names_phase_node_and_time():
    """Finite at the guess (so the definition check passes), inf for 16 < t < 24."""
    problem = _hyper_sensitive(
        lambda t, x, u, p: -(x**3) + u + ca.if_else(ca.fabs(t - 20.0) < 4.0, np.inf, 0.0)
    )
    result = ff.solve(problem, ff.Mesh.uniform(4, 5))
    assert result.status is Status.FAILED
    assert "Invalid_Number_Detected" in result.message
    bad = invalid_values(result.solution, result.solution.transcription.nlp.z0)
    assert len(bad) == 1
    assert bad[0].phase == "main" and bad[0].function == "dynamics of state 'x'"
    assert 16.0 < bad[0].time < 24.0 and bad[0].value == np.inf
    text = explain(result.solution)
    assert text.startswith("non-finite value: phase 'main': dynamics of state 'x' is inf at node")


def test_nan_at_the_guess_is_a_definition_error_naming_the_phase():
    with pytest.raises(ff.ProblemDefinitionError, match="phase 'main': dynamics 'x' at guess"):
        _hyper_sensitive(lambda t, x, u, p: -(x**3) + u + ca.sqrt(t - 25.0))


def test_contradictory_bounds_are_infeasible_and_name_the_constraint():
    """x + u >= 10 cannot hold with |x|, |u| <= 1."""
    phase = ff.Phase(
        "push",
        states=[ff.State("x", bounds=(-1, 1), initial=0.0)],
        controls=[ff.Control("u", bounds=(-1, 1))],
        dynamics=lambda t, x, u, p: u,
        lagrange=lambda t, x, u, p: u**2,
        t0=0.0,
        tf=1.0,
        path_constraints=[ff.PathConstraint("sum", lambda t, x, u, p: x + u, (10, np.inf))],
    )
    result = ff.solve(ff.Problem(phase), ff.Mesh.uniform(2, 4))
    assert result.status is Status.INFEASIBLE
    worst = violated_constraints(result.solution)
    assert worst[0].phase == "push" and worst[0].constraint == "path constraint 'sum'"
    assert worst[0].amount > 7.0  # at least 10 - 1 - 1 short
    assert worst[0].time is not None and 0.0 <= worst[0].time <= 1.0
    assert "path constraint 'sum'" in explain(result.solution)


def test_contradictory_boundary_constraint_is_named():
    """x(tf) = 5 is out of reach in 1 s with |x'| <= 1 from x(0) = 0."""
    phase = ff.Phase(
        "reach",
        states=[ff.State("x", bounds=(-10, 10), initial=0.0)],
        controls=[ff.Control("u", bounds=(-1, 1))],
        dynamics=lambda t, x, u, p: u,
        lagrange=lambda t, x, u, p: u**2,
        t0=0.0,
        tf=1.0,
        boundary_constraints=[
            ff.BoundaryConstraint("goal", lambda t0, x0, tf, xf, p: xf, (5.0, 5.0))
        ],
    )
    result = ff.solve(ff.Problem(phase), ff.Mesh.uniform(2, 4))
    assert result.status is Status.INFEASIBLE
    names = [v.constraint for v in violated_constraints(result.solution)]
    assert "boundary constraint 'goal'" in names or "defects of state 'x'" in names


SEED = """
[robot]
library = "seed_two_link"
[task]
q0 = ["pi/14", "pi/19"]
qd0 = [0, 0]
qdf = [0, 0]
rate_bounds = [-1, 1]
torque_bounds = [[-10, -8], [10, 8]]
tf = {tf}
{target}
[task.weights]
time = 0.7
effort = 0.1
[method]
refiner = "p-only"
max_mesh_iterations = 1
[method.initial_mesh]
degree = 8
"""


def test_unreachable_end_effector_target_is_infeasible_and_named():
    """The arm reaches about 3 m; a target 100 m away is infeasible."""
    text = SEED.format(
        tf="[0.1, 100]",
        target='[task.end_effector]\nframe = "end_effector"\nposition = [100.0, 100.0]',
    )
    run = run_config(parse_config(text, "unreachable.toml"))
    assert run.result.status is Status.INFEASIBLE
    assert "most violated constraints" in run.result.message
    assert "end_effector_position" in run.result.message
    assert run.simulation is None


def test_torque_limits_too_small_for_the_fixed_time_are_infeasible_and_named():
    text = SEED.format(tf="1.0", target='qf = ["pi/3", "4*pi/5"]').replace(
        "torque_bounds = [[-10, -8], [10, 8]]", "torque_bounds = [-0.01, 0.01]"
    )
    run = run_config(parse_config(text, "weak.toml"))
    assert run.result.status is Status.INFEASIBLE
    assert "most violated constraints: phase" in run.result.message
    worst = violated_constraints(run.result.solution)
    assert worst and worst[0].amount > 1e-3


class _FailsOnSecondMesh:
    """Wraps NLPSolver so that the NLP of the second mesh gets max_iter = 2."""

    def __init__(self, real):
        self.real, self.calls = real, 0

    def __call__(self, nlp, ipopt=None, **kwargs):
        self.calls += 1
        if self.calls == 2:
            ipopt = {**(ipopt or {}), "max_iter": 2}
        return self.real(nlp, ipopt, **kwargs)


@pytest.fixture()
def failing_refinement(monkeypatch):
    monkeypatch.setattr(
        freefloat._solve, "NLPSolver", _FailsOnSecondMesh(freefloat._solve.NLPSolver)
    )
    problem = _hyper_sensitive(lambda t, x, u, p: -(x**3) + u)
    return ff.solve(problem, ff.Mesh.uniform(4, 4), refiner=ff.HPAdaptive(tolerance=1e-6))


def test_ipopt_failure_mid_refinement_keeps_the_history(failing_refinement):
    result = failing_refinement
    assert result.status is Status.ITERATION_LIMIT
    assert result.message.startswith("NLP on mesh iteration 1: Maximum_Iterations_Exceeded")
    assert [row.nlp_status for row in result.history] == [Status.SOLVED, Status.ITERATION_LIMIT]
    assert result.history[0].max_error > 1e-6  # the first mesh did need refining
    assert result.solution is not None


def test_ipopt_failure_mid_refinement_keeps_the_best_iterate(failing_refinement):
    result = failing_refinement
    assert result.solution.objective == pytest.approx(result.history[0].objective, rel=1e-12)
    failed = result.failed_solution
    assert failed is not None and failed.status is Status.ITERATION_LIMIT
    assert "the solution kept is mesh iteration 0's" in result.message


def test_plain_solve_names_the_violated_constraints_of_an_infeasible_problem():
    """ff.solve itself (not only the CLI) says which named constraint cannot be met."""
    phase = ff.Phase(
        "reach",
        states=[ff.State("x", initial=0.0, final=5.0)],
        controls=[ff.Control("u", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: u,
        lagrange=lambda t, x, u, p: u**2,
        t0=0.0,
        tf=1.0,
    )
    result = ff.solve(ff.Problem(phase), ff.Mesh.uniform(2, 4))
    assert result.status is Status.INFEASIBLE
    assert "most violated constraints: phase 'reach'" in result.message
    assert "defects of state 'x'" in result.message
