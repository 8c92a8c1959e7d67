"""Assembled node derivatives against CasADi's differentiation of the whole NLP graph.

The oracle is ``derivatives="graph"``: CasADi's own Jacobian, gradient and Hessian of the same
``f`` and ``g``. Every library problem (free times, parameters, paths, events, integrals), both
schemes, a two-phase problem with a free switch time (linkages), and the seed two-link robot.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat import problems
from freefloat.transcription import transcribe
from freefloat.transcription.derivatives import (
    AUTO_THREADS_MAX,
    COMPILED_CODE,
    QUICK_CODE,
    VIRTUAL_MACHINE,
    node_threads,
    single_threaded,
    usable_cores,
)

SCHEMES = [pytest.param(ff.Radau(), id="radau"), pytest.param(ff.Gauss(), id="gauss")]


def _graph_derivatives(nlp, z, lam_f, lam_g):
    jac = ca.Function("j", [nlp.z], [ca.jacobian(nlp.g, nlp.z)])(z)
    grad = ca.Function("g", [nlp.z], [ca.gradient(nlp.f, nlp.z)])(z)
    lagrangian = lam_f * nlp.f + ca.dot(ca.DM(lam_g), nlp.g)
    hess = ca.Function("h", [nlp.z], [ca.triu(ca.hessian(lagrangian, nlp.z)[0])])(z)
    return _dense(jac), np.asarray(grad).ravel(), _dense(hess)


def _dense(m) -> np.ndarray:
    return np.asarray(ca.densify(m))


def _assert_same_derivatives(problem: ff.Problem, mesh, scheme, seed: int = 0) -> None:
    graph = transcribe(problem, mesh, scheme, derivatives="graph").nlp
    nodes = transcribe(problem, mesh, scheme, derivatives="nodes").nlp
    assert graph.jac_g is None and nodes.jac_g is not None
    rng = np.random.default_rng(seed)
    z = graph.z0 + 0.05 * rng.standard_normal(graph.z0.size)
    lam_g = rng.standard_normal(graph.n_constraints)
    lam_f = 0.7
    jac, grad, hess = _graph_derivatives(graph, z, lam_f, lam_g)
    assert nodes.grad_f is not None and nodes.hess_lag is not None
    f, grad_nodes = nodes.grad_f(z, [])
    g, jac_nodes = nodes.jac_g(z, [])
    hess_nodes = nodes.hess_lag(z, [], lam_f, lam_g)
    f_graph = float(ca.Function("f", [graph.z], [graph.f])(z))
    g_graph = np.asarray(ca.Function("g", [graph.z], [graph.g])(z)).ravel()
    assert float(f) == pytest.approx(f_graph, rel=1e-14, abs=1e-14)
    np.testing.assert_allclose(np.asarray(g).ravel(), g_graph, rtol=1e-14, atol=1e-14)
    for ours, theirs in ((jac_nodes, jac), (hess_nodes, hess)):
        ours = _dense(ours)
        assert ours.shape == theirs.shape
        scale = max(1.0, np.abs(theirs).max())
        assert np.abs(ours - theirs).max() <= 1e-12 * scale
    np.testing.assert_allclose(np.asarray(grad_nodes).ravel(), grad, rtol=1e-12, atol=1e-12)
    # Only the upper triangle, as IPOPT expects.
    assert np.all(np.tril(_dense(hess_nodes), -1) == 0)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("name", problems.names())
def test_library_problem_derivatives_match_graph(name, scheme):
    _assert_same_derivatives(problems.get(name).build(), ff.Mesh.uniform(3, 4), scheme)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_two_phases_with_free_switch_match_graph(scheme):
    def half(name, t0, tf, initial=None):
        return ff.Phase(
            name,
            states=[ff.State("x", initial=initial), ff.State("y")],
            controls=[ff.Control("u", bounds=(-3.0, 3.0))],
            parameters=[ff.Parameter("k", bounds=(0.5, 2.0))],
            dynamics=lambda t, x, u, p: [x[1] * p[0], u[0] - ca.sin(x[0]) * t],
            path_constraints=[
                ff.PathConstraint("g", lambda t, x, u, p: x[0] ** 2 + u[0] ** 2, (-10.0, 10.0))
            ],
            lagrange={
                "effort": lambda t, x, u, p: u[0] ** 2 * x[0],
                "time": lambda t, x, u, p: 1.0 + 0 * t,
            },
            mayer=lambda t0, x0, tf, xf, p: xf[0] ** 2 * tf + p[0] ** 2,
            t0=t0,
            tf=tf,
        )

    problem = ff.Problem(
        [half("first", 0.0, (0.2, 0.8), initial=1.0), half("second", (0.2, 0.8), (1.0, 2.0))],
        [ff.Linkage.continuity("first", "second")],
    )
    _assert_same_derivatives(problem, ff.Mesh([0.0, 0.3, 1.0], [3, 5]), scheme)


def test_seed_robot_derivatives_match_graph():
    from freefloat.planning import PointToPoint, Weights
    from freefloat.robots import seed_two_link

    task = PointToPoint(
        seed_two_link(),
        q0=[0.0, 0.0],
        qf=[0.6, -0.4],
        tf=(1.0, 10.0),
        weights=Weights(time=1.0, effort=0.1, base=10.0),
        max_base_rotation=0.3,
    )
    _assert_same_derivatives(task.problem(), ff.Mesh.uniform(3, 5), ff.Radau())


def test_threads_give_the_same_values():
    problem = problems.get("free_flying_robot").build()
    mesh = ff.Mesh.uniform(4, 6)
    serial = transcribe(problem, mesh).nlp
    threaded = transcribe(problem, mesh, derivatives=ff.Derivatives(threads=2)).nlp
    rng = np.random.default_rng(1)
    z = serial.z0 + 0.1 * rng.standard_normal(serial.z0.size)
    lam_g = rng.standard_normal(serial.n_constraints)
    for a, b in (
        (serial.jac_g(z, [])[1], threaded.jac_g(z, [])[1]),  # type: ignore[misc]
        (serial.hess_lag(z, [], 1.0, lam_g), threaded.hess_lag(z, [], 1.0, lam_g)),  # type: ignore[misc]
        (serial.grad_f(z, [])[1], threaded.grad_f(z, [])[1]),  # type: ignore[misc]
    ):
        np.testing.assert_array_equal(_dense(a), _dense(b))


def test_auto_threads_are_the_cores_until_the_optimized_code_and_one_on_it():
    auto = ff.Derivatives(threads="auto")
    cores = min(AUTO_THREADS_MAX, usable_cores())
    assert node_threads(auto, VIRTUAL_MACHINE) == cores
    assert node_threads(auto, QUICK_CODE) == cores
    assert node_threads(auto, COMPILED_CODE) == 1
    with single_threaded():  # a sweep's case
        assert node_threads(auto, VIRTUAL_MACHINE) == 1
        assert node_threads(auto, QUICK_CODE) == 1
    assert node_threads(auto, VIRTUAL_MACHINE) == cores
    assert node_threads(ff.Derivatives(threads=3), COMPILED_CODE) == 3


def test_auto_threads_solve_to_the_same_optimum():
    problem = problems.get("free_flying_robot").build()
    mesh = ff.Mesh.uniform(4, 6)
    serial = ff.solve(problem, mesh, derivatives=ff.Derivatives(threads=1))
    auto = ff.solve(problem, mesh, derivatives=ff.Derivatives(threads="auto"))
    assert serial.status is auto.status is ff.Status.SOLVED
    assert auto.objective == pytest.approx(serial.objective, rel=1e-12)
    assert auto.history[0].ipopt_iterations == serial.history[0].ipopt_iterations


@pytest.mark.parametrize("name", ["hyper_sensitive_50", "free_flying_robot", "brachistochrone"])
def test_solutions_agree_between_methods(name):
    reference = problems.get(name)
    results = [
        ff.solve(reference.build(), ff.Mesh.uniform(8, 6), derivatives=method)
        for method in ("nodes", "graph")
    ]
    assert all(r.status is ff.Status.SOLVED for r in results)
    nodes, graph = results
    assert nodes.objective == pytest.approx(graph.objective, rel=1e-9)
    np.testing.assert_allclose(
        nodes.solution.phase().states, graph.solution.phase().states, atol=1e-7
    )


def test_node_functions_are_built_once_per_phase():
    from freefloat.transcription.derivatives import node_functions

    problem = problems.get("goddard").build()
    transcribe(problem, ff.Mesh.uniform(2, 3))
    first = node_functions(problem.phases[0])
    transcribe(problem, ff.Mesh.uniform(7, 9))
    assert node_functions(problem.phases[0]) is first


@pytest.mark.parametrize(
    ("kwargs", "fragments"),
    [
        ({"method": "exact"}, ("derivatives: method", "'nodes', 'graph'", "'exact'")),
        ({"jit": "yes"}, ("derivatives: jit", "True, False or 'auto'", "'yes'")),
        ({"threads": 0}, ("derivatives: threads", "an int >= 1", "0")),
        ({"threads": True}, ("derivatives: threads", "an int >= 1", "True")),
        ({"threads": "many"}, ("derivatives: threads", '"auto"', "'many'")),
        ({"flags": ("-O1", 3)}, ("derivatives: flags", "strings")),
    ],
)
def test_bad_derivative_options_are_named(kwargs, fragments):
    with pytest.raises(ff.ProblemDefinitionError) as error:
        ff.Derivatives(**kwargs)
    for fragment in fragments:
        assert fragment in str(error.value)


def test_bad_derivatives_argument_is_named():
    with pytest.raises(ff.ProblemDefinitionError, match="derivatives: method"):
        ff.solve(problems.get("garg").build(), derivatives="symbolic")
    with pytest.raises(ff.ProblemDefinitionError, match=r"a freefloat\.Derivatives"):
        ff.solve(problems.get("garg").build(), derivatives=3)  # type: ignore[arg-type]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_no_controls_parameters_and_time_varying_dynamics_match_graph(scheme):
    phase = ff.Phase(
        "p",
        states=[ff.State("x", initial=1.0), ff.State("v", initial=0.0)],
        parameters=[ff.Parameter("k", bounds=(0.1, 5.0))],
        dynamics=lambda t, x, u, p: [x[1], -p[0] * x[0] - 0.1 * x[1] * ca.cos(t)],
        boundary_constraints=[
            ff.BoundaryConstraint("end", lambda t0, x0, tf, xf, p: xf[0] * p[0], bounds=0.2)
        ],
        t0=0.0,
        tf=(1.0, 3.0),
        mayer=lambda t0, x0, tf, xf, p: tf**2 + p[0],
    )
    _assert_same_derivatives(ff.Problem(phase), ff.Mesh.uniform(3, 4), scheme)
