"""Constraints between the nodes: the check, the estimates counting it, "solved" refused on it."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat.refinement.between_nodes import check_solution
from freefloat.refinement.estimates import IntegrationError, MidpointResidual
from freefloat.solution import Solution


def minimum_time_double_integrator() -> ff.Problem:
    """``x'' = u``, ``|u| <= 1``, rest to rest over a distance 1 in minimum time.

    Closed form (bang-bang, e.g. Bryson & Ho, Applied Optimal Control, 1975, §7.3): ``u = +1``
    then ``-1``, the switch at ``t = 1``, ``t_f = 2``.
    """
    phase = ff.Phase(
        "main",
        states=[
            ff.State("x", bounds=(-2.0, 2.0), initial=0.0, final=1.0),
            ff.State("v", bounds=(-2.0, 2.0), initial=0.0, final=0.0),
        ],
        controls=[ff.Control("u", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: ca.vertcat(x[1], u[0]),
        mayer=lambda t0, x0, tf, xf, p: tf,
        t0=0.0,
        tf=(0.5, 5.0),
        guess=ff.Guess(time=[0.0, 2.5], states=[[0.0, 0.0], [1.0, 0.0]], controls=[[0.0], [0.0]]),
    )
    return ff.Problem(phase, name="minimum_time_double_integrator")


def independent_excess(problem: ff.Problem, solution: Solution, per_interval: int = 25) -> float:
    """Worst state-bound and path-constraint excess relative to ``1 + |bound|`` on
    ``per_interval`` equispaced points of every interval, from the public interpolants."""
    worst = 0.0
    for phase, sol in zip(problem.phases, solution.phases, strict=True):
        b = np.asarray(sol.mesh.breakpoints)
        s = np.concatenate(
            [np.linspace(b[k], b[k + 1], per_interval, endpoint=False) for k in range(b.size - 1)]
        )
        t = sol.t0 + (sol.tf - sol.t0) * s
        x, u = sol.state_at(s), sol.control_at(s)
        lo = np.array([v.bounds[0] for v in phase.states])
        hi = np.array([v.bounds[1] for v in phase.states])
        excess = [
            (x - hi) / (1 + np.abs(np.where(np.isfinite(hi), hi, 0))),
            (lo - x) / (1 + np.abs(np.where(np.isfinite(lo), lo, 0))),
        ]
        f = phase.functions
        if f.path_names:
            g = np.asarray(f.continuous.map(t.size)(t[None, :], x.T, u.T, sol.parameters)[1]).T
            glo, ghi = f.path_bounds
            excess += [
                (g - ghi) / (1 + np.abs(np.where(np.isfinite(ghi), ghi, 0))),
                (glo - g) / (1 + np.abs(np.where(np.isfinite(glo), glo, 0))),
            ]
        worst = max(worst, max(float(np.max(e, initial=0.0)) for e in excess))
    return worst


def test_the_check_finds_a_state_polynomial_above_its_bound_between_the_nodes():
    # Bryson-Denham (x <= 1/9) on a coarse mesh, no refinement: the polynomial bulges over the
    # bound between the nodes while every node satisfies it.
    spec = ff.problems.get("bryson_denham")
    problem = spec.build()
    result = ff.solve(problem, ff.Mesh.uniform(4, 4))
    check = check_solution(result.solution)
    worst = check.worst
    assert worst is not None and worst.kind == "state"
    assert worst.constraint == "state 'x' upper bound"
    assert math.isclose(worst.bound, 1.0 / 9.0)
    assert worst.excess > 1e-6
    dense = independent_excess(problem, result.solution, per_interval=400)
    assert 0.5 * dense <= worst.scaled <= dense * (1 + 1e-9)
    # Every node satisfies the bound (collocation enforces it there).
    assert np.max(result.solution.phase(0).states[:, 0]) <= 1.0 / 9.0 + 1e-8
    # What the result and its history say.
    assert result.between_nodes is not None
    assert result.between_nodes.max_violation == worst.scaled
    assert result.history[-1].between_nodes == worst.scaled
    assert "state 'x' upper bound" in result.history[-1].between_nodes_where
    assert "between nodes" in result.summary()


def test_a_path_constraint_between_the_nodes_is_found_and_refined():
    # x' = u from 0 to 1 with the path constraint x - t^2 <= 0.3 active in the middle.
    phase = ff.Phase(
        "main",
        states=[ff.State("x", bounds=(-5.0, 5.0), initial=0.0, final=1.0)],
        controls=[ff.Control("u", bounds=(-10.0, 10.0))],
        dynamics=lambda t, x, u, p: u[0],
        lagrange=lambda t, x, u, p: (x[0] - 1.0) ** 2 + 0.01 * u[0] ** 2,
        path_constraints=[ff.PathConstraint("corridor", lambda t, x, u, p: x[0] - t, (-1.0, 0.3))],
        t0=0.0,
        tf=1.0,
    )
    problem = ff.Problem(phase)
    coarse = ff.solve(problem, ff.Mesh.uniform(3, 3))
    found = check_solution(coarse.solution).worst
    assert found is not None and found.constraint == "path constraint 'corridor' upper bound"
    result = ff.solve(problem, ff.Mesh.uniform(3, 3), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    assert result.between_nodes is not None
    assert result.between_nodes.max_violation <= 1e-6
    assert independent_excess(problem, result.solution) <= 1e-6


def test_the_estimates_count_the_violation_as_error_of_its_interval():
    spec = ff.problems.get("bryson_denham")
    problem = spec.build()
    result = ff.solve(problem, ff.Mesh.uniform(4, 4))
    from freefloat.refinement._intervals import PhasePolynomials

    poly = PhasePolynomials.of_solution(problem.phases[0], result.solution.phase(0))
    worst = check_solution(result.solution).worst
    assert worst is not None
    for estimate in (MidpointResidual, IntegrationError):
        counted = estimate().estimate(poly).errors
        blind = estimate(state_bounds=False).estimate(poly).errors
        assert counted[worst.interval] >= worst.scaled
        assert counted[worst.interval] >= blind[worst.interval]


def capped_state() -> ff.Problem:
    """``x' = u``, ``x <= 0.1``, minimise the integral of ``u^2/2 - x``: ``x`` rises to its
    bound and rides it. The polynomials solve ``x' = u`` exactly, so an estimate of the
    dynamics alone sees rounding while the state polynomial bulges over the bound near the
    junction."""
    phase = ff.Phase(
        "main",
        states=[ff.State("x", bounds=(-1.0, 0.1), initial=0.0)],
        controls=[ff.Control("u", bounds=(-10.0, 10.0))],
        dynamics=lambda t, x, u, p: u[0],
        lagrange=lambda t, x, u, p: 0.5 * u[0] ** 2 - x[0],
        t0=0.0,
        tf=1.0,
    )
    return ff.Problem(phase)


def test_an_estimate_that_ignores_bounds_cannot_report_solved():
    # The guard of the solve loop: the refiner meets its tolerance with an estimate that does
    # not look between the nodes, and the check refuses "solved".
    blind = IntegrationError(state_bounds=False, path_constraints=False)
    result = ff.solve(
        capped_state(), ff.Mesh.uniform(4, 4), refiner=ff.PHAdaptive(tolerance=1e-6, estimate=blind)
    )
    assert result.status is ff.Status.TOLERANCE_NOT_MET
    assert result.stop is ff.StopReason.BETWEEN_NODES
    assert "state 'x' upper bound" in result.message
    assert "met at the nodes, but between them" in result.message
    assert result.between_nodes is not None and result.between_nodes.max_violation > 1e-6
    # The default estimate counts the bulge and refines until it is within the tolerance.
    fixed = ff.solve(capped_state(), ff.Mesh.uniform(4, 4), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert fixed.status is ff.Status.SOLVED, fixed.message
    assert fixed.between_nodes is not None and fixed.between_nodes.max_violation <= 1e-6
    assert independent_excess(capped_state(), fixed.solution) <= 1e-6


def test_a_control_leaving_its_bounds_between_nodes_is_not_solved_until_the_mesh_fixes_it():
    # Three intervals: the switch at t = 1 (s = 0.5) lies inside the middle one, whose control
    # polynomial through +1 / -1 node values leaves |u| <= 1 between the nodes.
    problem = minimum_time_double_integrator()
    first = ff.solve(problem, ff.Mesh.uniform(3, 6))
    raw = first.solution.phase(0).control(np.linspace(0, first.objective, 2001), admissible=False)
    assert np.max(np.abs(raw)) > 1.05  # the overshoot the test is about
    refiner = ff.PHAdaptive(tolerance=1e-6)
    # Seen through the raw polynomial (the old default), the overshoot feeds the dynamics a
    # thrust beyond its bound and the first mesh looks some 70 times better than it is.
    blind = ff.PHAdaptive(tolerance=1e-6, estimate=IntegrationError(admissible=False))
    step = blind.step(problem, first.solution, first.meshes, blind.init(problem, first.meshes))
    admissible = refiner.step(
        problem, first.solution, first.meshes, refiner.init(problem, first.meshes)
    )
    assert admissible.max_error > 1e-3 > 1e-6
    assert admissible.max_error > 10 * step.max_error
    result = ff.solve(problem, ff.Mesh.uniform(3, 6), refiner=refiner)
    assert result.status is ff.Status.SOLVED, result.message
    assert len(result.history) > 1
    assert result.history[0].max_error > 1e-6
    assert abs(result.objective - 2.0) <= 1e-6
    assert result.between_nodes is not None and result.between_nodes.max_violation <= 1e-6
    # The delivered control is admissible everywhere.
    sol = result.solution.phase(0)
    assert np.max(np.abs(sol.control(np.linspace(0.0, sol.tf, 4001)))) <= 1.0


def test_gpm_on_a_bang_bang_minimum_time_problem_is_not_reported_solved():
    # One global Gauss polynomial cannot represent the switch; seen through the admissible
    # control its error stays large, so p-only stops short of "solved" instead of reporting a
    # solution above the optimum as converged.
    problem = minimum_time_double_integrator()
    result = ff.solve(
        problem,
        ff.Mesh.uniform(1, 10),
        scheme=ff.Gauss(),
        refiner=ff.POnly(tolerance=1e-6, max_degree=40),
    )
    assert result.status is not ff.Status.SOLVED
    assert result.history[-1].max_error > 1e-6


def rate_limited_double_integrator(v_max: float = 0.6, duration: float = 2.0) -> ff.Problem:
    """``x'' = u``, minimum ``int u^2 dt``, rest to rest over a distance 1 in ``duration``, with
    ``|x'| <= v_max``: the rate rides its bound on an arc, as a joint rate does on a robot.

    Closed form (derived for this test; a first-order state constraint with a regular
    Hamiltonian, so the control is continuous at the junctions: Jacobson, Lele & Speyer,
    J. Math. Anal. Appl. 35(2), 1971): off the arc the costate of ``x'`` is linear, so
    ``u = c (t1 - t)`` on ``[0, t1]`` with ``c = 2 v_max / t1^2``, zero on the arc, and the
    mirror image after it. The distance ``v_max (T - 2 t1 / 3) = 1`` gives
    ``t1 = 3 (T - 1 / v_max) / 2 = 0.5`` and ``J* = 8 v_max^2 / (3 t1) = 1.92``.
    """
    phase = ff.Phase(
        "main",
        states=[
            ff.State("x", bounds=(-2.0, 2.0), initial=0.0, final=1.0),
            ff.State("v", bounds=(-v_max, v_max), initial=0.0, final=0.0),
        ],
        controls=[ff.Control("u", bounds=(-10.0, 10.0))],
        dynamics=lambda t, x, u, p: ca.vertcat(x[1], u[0]),
        lagrange=lambda t, x, u, p: u[0] ** 2,
        t0=0.0,
        tf=duration,
        guess=ff.Guess(
            time=[0.0, duration], states=[[0.0, 0.0], [1.0, 0.0]], controls=[[0.0], [0.0]]
        ),
    )
    return ff.Problem(phase, name="rate_limited_double_integrator")


@pytest.mark.parametrize("refiner", ["ph-adaptive", "hp-adaptive"])
def test_a_rate_riding_its_bound_on_an_arc_is_solved_to_the_closed_form(refiner):
    # The joint-rate arcs of the spatial examples in miniature: the bulge at the junctions is
    # refined until the bound holds between the nodes, and J reaches its closed form.
    problem = rate_limited_double_integrator()
    result = ff.solve(problem, refiner=refiner)
    assert result.status is ff.Status.SOLVED, result.message
    assert abs(result.objective - 1.92) / 1.92 <= 1e-6
    assert result.between_nodes is not None and result.between_nodes.max_violation <= 1e-6
    assert independent_excess(problem, result.solution) <= 1e-6
    # The bound is active on the arc [0.5, 1.5] s, and only there.
    sol = result.solution.phase(0)
    v = sol.state(np.array([0.25, 0.75, 1.0, 1.25, 1.75]))[:, 1]
    assert np.allclose(v[1:4], 0.6, atol=1e-6)
    assert np.all(v[[0, 4]] < 0.6 - 0.05)


@pytest.mark.slow
@pytest.mark.parametrize("name", ff.problems.names())
def test_every_library_problem_holds_its_constraints_between_the_nodes(name):
    spec = ff.problems.get(name)
    problem = spec.build()
    tolerance = 1e-6
    result = ff.solve(problem, refiner=ff.PHAdaptive(tolerance=tolerance))
    assert result.status is ff.Status.SOLVED, result.message
    assert result.between_nodes is not None
    assert result.between_nodes.max_violation <= tolerance
    assert independent_excess(problem, result.solution) <= tolerance
