"""Solves that exercise each feature of a problem declaration against a known answer."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat.collocation import interpolation_matrix

SCHEMES = [pytest.param(ff.Radau(), id="radau"), pytest.param(ff.Gauss(), id="gauss")]


def _solved(result: ff.Result) -> ff.Result:
    assert result.status is ff.Status.SOLVED, result.message
    return result


@pytest.mark.parametrize("scheme", SCHEMES)
def test_free_final_time_minimum_time_double_integrator(scheme):
    # x'' = u, |u| <= 1, (0, 0) -> (1, 0): bang-bang with the switch at t = 1, t_f* = 2.
    phase = ff.Phase(
        "dash",
        states=[ff.State("x", initial=0.0, final=1.0), ff.State("v", initial=0.0, final=0.0)],
        controls=[ff.Control("u", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: [x[1], u[0]],
        mayer=lambda t0, x0, tf, xf, p: tf,
        t0=0.0,
        tf=(0.1, 10.0),
    )
    result = _solved(ff.solve(ff.Problem(phase), ff.Mesh.uniform(10, 4), scheme=scheme))
    solution = result.phase()
    assert solution.tf == pytest.approx(2.0, abs=1e-6)
    assert result.objective == pytest.approx(2.0, abs=1e-6)
    early, late = solution.node_time < 0.9, solution.node_time > 1.1
    np.testing.assert_allclose(solution.controls[early, 0], 1.0, atol=1e-5)
    np.testing.assert_allclose(solution.controls[late, 0], -1.0, atol=1e-5)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_static_parameter_is_optimised(scheme):
    # x' = k, x(0) = 0: min int_0^1 (k t - t^2)^2 dt = k^2/3 - k/2 + 1/5, so k* = 3/4, J* = 1/80.
    phase = ff.Phase(
        "fit",
        states=[ff.State("x", initial=0.0)],
        parameters=[ff.Parameter("k", bounds=(-10.0, 10.0))],
        dynamics=lambda t, x, u, p: p[0],
        lagrange=lambda t, x, u, p: (x[0] - t**2) ** 2,
        t0=0.0,
        tf=1.0,
    )
    result = _solved(ff.solve(ff.Problem(phase), ff.Mesh.uniform(2, 3), scheme=scheme))
    assert result.phase().parameters[0] == pytest.approx(0.75, abs=1e-9)
    assert result.objective == pytest.approx(1.0 / 80.0, abs=1e-12)


def _bryson_denham(limit: float, *, as_path_constraint: bool) -> ff.Problem:
    """x'' = u, x(0) = x(1) = 0, v(0) = 1 = -v(1), x <= l, min 1/2 int u^2: J* = 4/(9 l)."""
    x_bounds = (-math.inf, math.inf) if as_path_constraint else (-math.inf, limit)
    constraints = (
        [ff.PathConstraint("x_max", lambda t, x, u, p: x[0], bounds=(-math.inf, limit))]
        if as_path_constraint
        else []
    )
    phase = ff.Phase(
        "bd",
        states=[
            ff.State("x", bounds=x_bounds, initial=0.0, final=0.0),
            ff.State("v", initial=1.0, final=-1.0),
        ],
        controls=[ff.Control("u")],
        dynamics=lambda t, x, u, p: [x[1], u[0]],
        lagrange=lambda t, x, u, p: 0.5 * u[0] ** 2,
        path_constraints=constraints,
        t0=0.0,
        tf=1.0,
    )
    return ff.Problem(phase)


@pytest.mark.parametrize("as_path_constraint", [False, True], ids=["state-bound", "path"])
def test_active_state_constraint_bryson_denham(as_path_constraint):
    limit = 1.0 / 9.0
    problem = _bryson_denham(limit, as_path_constraint=as_path_constraint)
    result = _solved(ff.solve(problem, ff.Mesh.uniform(20, 4)))
    # Measured error 5.4e-5 on this mesh (the constraint holds only at the nodes).
    assert result.objective == pytest.approx(4.0 / (9.0 * limit), abs=1e-3)
    x = result.phase().states[:, 0]
    assert x.max() == pytest.approx(limit, abs=1e-7)  # the bound is active...
    assert x.max() <= limit + 1e-8  # ...and respected
    assert np.sum(x > limit - 1e-6) >= 3  # on an arc, not at one point
    unconstrained = _solved(
        ff.solve(_bryson_denham(1.0, as_path_constraint=False), ff.Mesh.uniform(4, 4))
    )
    assert unconstrained.objective == pytest.approx(2.0, abs=1e-9)  # u = -2, J = 2 when l >= 1/4


def _fixed_end_lqr_objective(x0: float, xf: float, duration: float) -> float:
    """min 1/2 int (x^2 + u^2), x' = u from x0 to xf: J = ((x0^2 + xf^2) cosh T - 2 x0 xf) /
    (2 sinh T) (x'' = x, integrate by parts)."""
    return ((x0**2 + xf**2) * math.cosh(duration) - 2 * x0 * xf) / (2 * math.sinh(duration))


@pytest.mark.parametrize("scheme", SCHEMES)
def test_event_constraints(scheme, reference):
    mesh = ff.Mesh.uniform(3, 8)

    def with_event(bounds):
        event = ff.BoundaryConstraint("end", lambda t0, x0, tf, xf, p: xf[0], bounds=bounds)
        return reference.lqr(1.0, 1.0, boundary_constraints=[event])

    equality = _solved(ff.solve(with_event(0.2), mesh, scheme=scheme))
    assert equality.objective == pytest.approx(_fixed_end_lqr_objective(1.0, 0.2, 1.0), rel=1e-9)
    assert equality.phase().states[-1, 0] == pytest.approx(0.2, abs=1e-9)
    # Inequality, active: the same answer as the equality, up to IPOPT, which relaxes bounds by
    # bound_relax_factor = 1e-8 (measured: x(tf) = 0.2 + 1.0e-8, J lower by 5.9e-9).
    active = _solved(ff.solve(with_event((-math.inf, 0.2)), mesh, scheme=scheme))
    assert active.phase().states[-1, 0] == pytest.approx(0.2, abs=2e-8)
    assert active.objective == pytest.approx(equality.objective, abs=1e-7)
    # Inequality, inactive (the free end reaches 1/cosh 1 = 0.648 > 0.5): the free-end answer.
    inactive = _solved(ff.solve(with_event((0.5, math.inf)), mesh, scheme=scheme))
    assert inactive.objective == pytest.approx(reference.lqr_objective(1.0, 1.0), rel=1e-9)
    assert inactive.phase().states[-1, 0] == pytest.approx(1.0 / math.cosh(1.0), abs=1e-8)


@pytest.mark.parametrize("free_switch", [False, True], ids=["fixed-switch", "free-switch"])
@pytest.mark.parametrize("scheme", SCHEMES)
def test_two_phases_linked_by_continuity_equal_one_phase(scheme, free_switch, reference):
    def half(name, t0, tf, initial=None):
        return ff.Phase(
            name,
            states=[ff.State("x", initial=initial)],
            controls=[ff.Control("u")],
            dynamics=lambda t, x, u, p: u[0],
            lagrange=lambda t, x, u, p: 0.5 * (x[0] ** 2 + u[0] ** 2),
            t0=t0,
            tf=tf,
        )

    switch = (0.2, 0.8) if free_switch else 0.4
    problem = ff.Problem(
        [half("first", 0.0, switch, initial=1.0), half("second", switch, 1.0)],
        [ff.Linkage.continuity("first", "second")],
    )
    two = _solved(ff.solve(problem, ff.Mesh.uniform(2, 8), scheme=scheme))
    one = _solved(ff.solve(reference.lqr(1.0, 1.0), ff.Mesh.uniform(4, 8), scheme=scheme))
    assert two.objective == pytest.approx(one.objective, rel=1e-9)
    assert two.objective == pytest.approx(reference.lqr_objective(1.0, 1.0), rel=1e-9)
    first, second = two.phase("first"), two.phase("second")
    assert second.t0 == pytest.approx(first.tf, abs=1e-9)
    assert second.states[0, 0] == pytest.approx(first.states[-1, 0], abs=1e-9)
    exact = np.cosh(1.0 - second.time) / np.cosh(1.0)
    np.testing.assert_allclose(second.states[:, 0], exact, atol=1e-8)


def _control_jumps(phase: ff.PhaseSolution) -> np.ndarray:
    """Each interval's control polynomial at tau = +1 minus the control at the next first node."""
    jumps = []
    nodes = phase.discretisation.interval_nodes
    for k in range(phase.mesh.n_intervals - 1):
        support = ff.Radau().points(phase.mesh.degrees[k]).nodes
        end = interpolation_matrix(support, np.array([1.0])) @ phase.controls[nodes[k]]
        jumps.append(end[0] - phase.controls[nodes[k + 1]][0])
    return np.abs(np.array(jumps))


def test_radau_control_continuity_option(reference):
    mesh = ff.Mesh.uniform(4, 3)
    plain = _solved(ff.solve(reference.garg(), mesh, scheme=ff.Radau()))
    continuous = _solved(ff.solve(reference.garg(), mesh, scheme=ff.Radau(control_continuity=True)))
    # Measured without the option: jumps of 1e-3 on this coarse mesh; with it: round-off.
    assert _control_jumps(plain.phase()).max() > 1e-4
    assert _control_jumps(continuous.phase()).max() < 1e-8
    assert continuous.objective == pytest.approx(reference.garg_objective, abs=1e-4)


def _scaled_orbit_like(scale: float | None, shift: float | None) -> ff.Problem:
    """LQR on large numbers: x in [0, 2e4], x(0) = 1.5e4, tracking 1e4 (answer independent of
    scaling): with y = x - 1e4 it is the unit-free LQR of y0 = 5e3."""
    phase = ff.Phase(
        "big",
        states=[ff.State("x", bounds=(0.0, 2e4), initial=1.5e4, scale=scale, shift=shift)],
        controls=[ff.Control("u", bounds=(-1e5, 1e5))],
        dynamics=lambda t, x, u, p: u[0],
        lagrange=lambda t, x, u, p: 0.5 * ((x[0] - 1e4) ** 2 + u[0] ** 2) * 1e-6,
        t0=0.0,
        tf=1.0,
    )
    return ff.Problem(phase)


def test_scaling_does_not_change_the_optimum(reference):
    mesh = ff.Mesh.uniform(3, 8)
    exact = reference.lqr_objective(5e3, 1.0) * 1e-6
    answers = []
    for problem, auto in (
        (_scaled_orbit_like(None, None), True),
        (_scaled_orbit_like(None, None), False),
        (_scaled_orbit_like(5e3, 1e4), True),
        (_scaled_orbit_like(5e3, 1e4), False),
    ):
        result = _solved(ff.solve(problem, mesh, auto_scale=auto))
        answers.append(result.objective)
        np.testing.assert_allclose(
            result.phase().states[:, 0] - 1e4,
            5e3 * np.cosh(1.0 - result.phase().time) / np.cosh(1.0),
            rtol=1e-7,
        )
    np.testing.assert_allclose(answers, exact, rtol=1e-8)


def test_explicit_scale_reaches_the_nlp():
    from freefloat.transcription import transcribe

    auto = transcribe(_scaled_orbit_like(None, None), ff.Mesh.uniform(2, 3))
    manual = transcribe(_scaled_orbit_like(5e3, 1e4), ff.Mesh.uniform(2, 3), auto_scale=False)
    raw = transcribe(_scaled_orbit_like(None, None), ff.Mesh.uniform(2, 3), auto_scale=False)
    states = auto.layout.phases[0].states
    assert auto.nlp.ubz[states].max() == pytest.approx(0.5)  # [0, 2e4] onto [-1/2, 1/2]
    assert manual.nlp.ubz[states].max() == pytest.approx(2.0)  # (2e4 - 1e4) / 5e3
    assert raw.nlp.ubz[states].max() == pytest.approx(2e4)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_costate_and_objective_of_a_vector_problem(scheme):
    # Two decoupled LQRs in one phase with a named integrand each: each integral is reported.
    phase = ff.Phase(
        "pair",
        states=[ff.State("a", initial=1.0), ff.State("b", initial=-2.0)],
        controls=[ff.Control("ua"), ff.Control("ub")],
        dynamics=lambda t, x, u, p: ca.vertcat(u[0], u[1]),
        lagrange={
            "a_cost": lambda t, x, u, p: 0.5 * (x[0] ** 2 + u[0] ** 2),
            "b_cost": lambda t, x, u, p: 0.5 * (x[1] ** 2 + u[1] ** 2),
        },
        t0=0.0,
        tf=1.0,
    )
    result = _solved(ff.solve(ff.Problem(phase), ff.Mesh.uniform(2, 10), scheme=scheme))
    integrals = result.phase().integrals
    assert integrals["a_cost"] == pytest.approx(0.5 * math.tanh(1.0), rel=1e-9)
    assert integrals["b_cost"] == pytest.approx(0.5 * 4.0 * math.tanh(1.0), rel=1e-9)
    assert result.objective == pytest.approx(sum(integrals.values()), rel=1e-12)


def _reach(maximize: bool) -> ff.Problem:
    # x' = u, x(0) = 0 on [0, 1], J = x(1) - 0.5 int u^2: the maximum principle gives a costate
    # of 1 and u = 1 (inside its bounds), so x(1) = 1 and J = 0.5 exactly, which the collocation
    # polynomials represent exactly. Maximizing J and minimizing -J are the same problem.
    sign = 1.0 if maximize else -1.0
    phase = ff.Phase(
        "reach",
        states=[ff.State("x", bounds=(-5, 5), initial=0.0)],
        controls=[ff.Control("u", bounds=(-2, 2))],
        dynamics=lambda t, x, u, p: u,
        lagrange=lambda t, x, u, p: -sign * 0.5 * u**2,
        mayer=lambda t0, x0, tf, xf, p: sign * xf[0],
        t0=0.0,
        tf=1.0,
    )
    return ff.Problem(phase, maximize=maximize)


@pytest.mark.parametrize("derivatives", ["nodes", "graph"])
def test_maximize_needs_no_sign_flipped_by_hand(derivatives):
    best = ff.solve(_reach(True), ff.Mesh.uniform(2, 4), derivatives=derivatives)
    negated = ff.solve(_reach(False), ff.Mesh.uniform(2, 4), derivatives=derivatives)
    assert best.success and negated.success
    assert best.objective == pytest.approx(0.5, abs=1e-9)
    assert negated.objective == pytest.approx(-0.5, abs=1e-9)
    # The control at each interval's first Radau node carries the smallest quadrature weight, so
    # IPOPT's tolerance (1e-8 on the scaled KKT conditions) fixes it only to about 2e-7 here.
    np.testing.assert_allclose(best.phase().controls, 1.0, atol=1e-6)
    np.testing.assert_allclose(best.phase().controls, negated.phase().controls, atol=1e-7)
    # Costates are the sensitivities of each problem's own objective: opposite signs.
    np.testing.assert_allclose(
        best.phase().costates, -negated.phase().costates, rtol=1e-6, atol=1e-9
    )
    assert best.phase().costates[:, 0] == pytest.approx(1.0, abs=1e-6)  # d x(1) / d x(t)


@pytest.mark.parametrize("scheme", [ff.Radau(), ff.Gauss()], ids=["radau", "gauss"])
def test_maximize_through_refinement_and_warm_starts(scheme):
    result = ff.solve(
        _reach(True), ff.Mesh.uniform(2, 3), scheme=scheme, refiner=ff.PHAdaptive(tolerance=1e-7)
    )
    assert result.success and result.objective == pytest.approx(0.5, abs=1e-9)


def test_maximize_must_be_a_bool():
    with pytest.raises(ff.ProblemDefinitionError, match="problem: maximize"):
        ff.Problem(_reach(True).phases, maximize="yes")  # type: ignore[arg-type]
