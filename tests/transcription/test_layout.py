"""The NLP a transcription builds: layout, bounds, exact defects and graph size (no IPOPT)."""

from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat.transcription import PhaseValues, transcribe

SCHEMES = [
    pytest.param(ff.Radau(), id="radau"),
    pytest.param(ff.Radau(control_continuity=True), id="radau-cc"),
    pytest.param(ff.Gauss(), id="gauss"),
]
MESH = ff.Mesh((0.0, 0.2, 0.7, 1.0), (3, 5, 4))


def _rich_problem(free_times: bool = True) -> ff.Problem:
    """Two phases with every block: parameters, free times, path, events and a linkage."""
    burn = ff.Phase(
        "burn",
        states=[
            ff.State("x", bounds=(-10.0, 10.0), initial=0.0),
            ff.State("v", bounds=(-5.0, 5.0), initial=(-1.0, 1.0), final=(0.0, 2.0)),
        ],
        controls=[ff.Control("u", bounds=(-1.0, 1.0)), ff.Control("w", bounds=(0.0, 2.0))],
        parameters=[ff.Parameter("k", bounds=(0.5, 1.5)), ff.Parameter("c", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: [x[1], p[0] * u[0] + p[1] * u[1]],
        path_constraints=[
            ff.PathConstraint("box", lambda t, x, u, p: ca.vertcat(x[0] + u[0], u[1]), (-3, 3))
        ],
        boundary_constraints=[ff.BoundaryConstraint("gap", lambda t0, x0, tf, xf, p: xf[0] - 1)],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        t0=(0.0, 0.5) if free_times else 0.0,
        tf=(1.0, 3.0) if free_times else 2.0,
    )
    coast = ff.Phase(
        "coast",
        states=[ff.State("x", bounds=(-10.0, 10.0)), ff.State("v", bounds=(-5.0, 5.0))],
        controls=[ff.Control("u", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: [x[1], u[0]],
        mayer=lambda t0, x0, tf, xf, p: xf[0] ** 2,
        t0=(1.0, 3.0) if free_times else 2.0,
        tf=(2.0, 5.0) if free_times else 4.0,
    )
    return ff.Problem([burn, coast], [ff.Linkage.continuity("burn", "coast")])


def _indices(block: slice | int | None) -> list[int]:
    if block is None:
        return []
    if isinstance(block, int):
        return [block]
    return list(range(block.start, block.stop))


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("free_times", [True, False])
def test_variable_blocks_cover_z_exactly(scheme, free_times):
    tr = transcribe(_rich_problem(free_times), [MESH, ff.Mesh.uniform(2, 3)], scheme)
    used: list[int] = []
    for p in tr.layout.phases:
        for block in (p.states, p.controls, p.t0, p.tf, p.parameters):
            used += _indices(block)
    assert sorted(used) == list(range(tr.nlp.n_variables))
    assert tr.layout.n_variables == tr.nlp.n_variables
    burn, coast = tr.layout.phases
    assert (burn.t0 is None, burn.tf is None) == (not free_times, not free_times)
    assert len(_indices(burn.parameters)) == 2
    assert len(_indices(coast.parameters)) == 0


@pytest.mark.parametrize("scheme", SCHEMES)
def test_constraint_blocks_cover_g_exactly_with_the_documented_sizes(scheme):
    meshes = [MESH, ff.Mesh.uniform(2, 3)]
    tr = transcribe(_rich_problem(), meshes, scheme)
    used: list[int] = []
    for p, mesh in zip(tr.layout.phases, meshes, strict=True):
        nx, nu, k = p.n_states, p.n_controls, mesh.n_intervals
        sizes = {
            "defects": nx * mesh.n_points,
            "quadrature": nx * k if scheme.kind == "gauss" else 0,
            "control_continuity": nu * (k - 1) if getattr(scheme, "control_continuity", 0) else 0,
            "path": (2 if p.name == "burn" else 0) * mesh.n_points,
            # tf - t0 >= 0 only where the ranges of t0 and tf overlap (coast, not burn).
            "time_order": 1 if p.name == "coast" else 0,
            "events": 1 if p.name == "burn" else 0,
        }
        for name, size in sizes.items():
            block = _indices(getattr(p, name))
            assert len(block) == size, (p.name, name)
            used += block
    for link in tr.layout.linkages:
        assert link.stop - link.start == 3  # time and two states
        used += _indices(link)
    assert sorted(used) == list(range(tr.nlp.n_constraints))
    assert tr.layout.n_constraints == tr.nlp.n_constraints == tr.nlp.lbg.size == tr.nlp.ubg.size


@pytest.mark.parametrize("scheme", SCHEMES)
def test_pack_inverts_unpack(scheme):
    tr = transcribe(_rich_problem(), [MESH, ff.Mesh.uniform(2, 3)], scheme)
    z = np.random.default_rng(0).normal(size=tr.nlp.n_variables)
    np.testing.assert_allclose(tr.layout.pack(tr.layout.unpack(z)), z, rtol=1e-14, atol=1e-14)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_numbers_of_points(scheme):
    tr = transcribe(_rich_problem(), [MESH, ff.Mesh.uniform(2, 3)], scheme)
    burn = tr.layout.phases[0]
    degrees = MESH.degrees
    expected = sum(degrees) + 1 if scheme.kind == "radau" else sum(n + 1 for n in degrees) + 1
    assert burn.n_state_points == expected
    assert burn.n_nodes == sum(degrees)
    assert burn.state_s[0] == 0.0 and burn.state_s[-1] == 1.0
    assert np.all(np.diff(burn.state_s) > 0)
    assert np.all(np.diff(burn.node_s) > 0)
    # Radau collocates at the left end of each interval, Gauss strictly inside.
    starts = np.array(MESH.breakpoints[:-1])
    first_nodes = burn.node_s[np.cumsum([0, *degrees[:-1]])]
    if scheme.kind == "radau":
        np.testing.assert_allclose(first_nodes, starts, atol=1e-15)
    else:
        assert np.all(first_nodes > starts)
    np.testing.assert_allclose(burn.state_s[burn.node_state_points], burn.node_s, atol=1e-15)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_bounds_at_the_initial_and_final_points(scheme):
    tr = transcribe(_rich_problem(), [MESH, ff.Mesh.uniform(2, 3)], scheme)
    lower, upper = tr.layout.unpack(tr.nlp.lbz), tr.layout.unpack(tr.nlp.ubz)
    burn_lo, burn_hi = lower[0], upper[0]
    np.testing.assert_allclose(burn_lo.states[0], [0.0, -1.0])
    np.testing.assert_allclose(burn_hi.states[0], [0.0, 1.0])
    np.testing.assert_allclose(burn_lo.states[-1], [-10.0, 0.0])
    np.testing.assert_allclose(burn_hi.states[-1], [10.0, 2.0])
    np.testing.assert_allclose(
        burn_lo.states[1:-1], np.tile([-10.0, -5.0], (burn_lo.states.shape[0] - 2, 1))
    )
    np.testing.assert_allclose(
        burn_hi.states[1:-1], np.tile([10.0, 5.0], (burn_hi.states.shape[0] - 2, 1))
    )
    np.testing.assert_allclose(burn_lo.controls, np.tile([-1.0, 0.0], (MESH.n_points, 1)))
    np.testing.assert_allclose(burn_hi.controls, np.tile([1.0, 2.0], (MESH.n_points, 1)))
    np.testing.assert_allclose(burn_lo.parameters, [0.5, -1.0])
    np.testing.assert_allclose(burn_hi.parameters, [1.5, 1.0])
    assert (burn_lo.t0, burn_hi.t0, burn_lo.tf, burn_hi.tf) == pytest.approx((0.0, 0.5, 1.0, 3.0))
    # Automatic scaling maps every finite range onto [-1/2, 1/2].
    finite = np.isfinite(tr.nlp.lbz) & np.isfinite(tr.nlp.ubz) & (tr.nlp.lbz < tr.nlp.ubz)
    assert np.all(tr.nlp.lbz[finite] >= -0.5 - 1e-12)
    assert np.all(tr.nlp.ubz[finite] <= 0.5 + 1e-12)


def _polynomial_problem(free_tf: bool) -> ff.Problem:
    """a' = 1, b' = u, c' = p t: exact solution a = t, b = t^3 (u = 3 t^2), c = t^2 (p = 2)."""
    phase = ff.Phase(
        "poly",
        states=[ff.State("a"), ff.State("b", bounds=(-100.0, 100.0)), ff.State("c")],
        controls=[ff.Control("u", bounds=(-50.0, 50.0))],
        parameters=[ff.Parameter("p", bounds=(0.0, 4.0))],
        dynamics=lambda t, x, u, p: [1.0, u[0], p[0] * t],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        path_constraints=[ff.PathConstraint("ab", lambda t, x, u, p: x[0] * x[1], (-9e9, 9e9))],
        t0=0.5,
        tf=(1.0, 3.0) if free_tf else 2.0,
    )
    return ff.Problem(phase)


def _exact_values(tr, t0: float, tf: float, wobble: float = 0.0) -> np.ndarray:
    """The packed exact polynomial solution (plus ``wobble * t^4`` in ``b``)."""
    p = tr.layout.phases[0]
    t = t0 + (tf - t0) * p.state_s
    tn = t0 + (tf - t0) * p.node_s
    states = np.stack([t, t**3 + wobble * t**4, t**2], axis=1)
    values = PhaseValues(t0, tf, states, (3 * tn**2)[:, None], np.array([2.0]))
    return tr.layout.pack([values])


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("free_tf", [False, True])
def test_exact_polynomial_trajectory_has_zero_defects(scheme, free_tf):
    # Degrees >= 3 represent the cubic state exactly; quadrature of u^2 = 9 t^4 is exact too.
    tr = transcribe(_polynomial_problem(free_tf), ff.Mesh((0.0, 0.3, 1.0), (3, 4)), scheme)
    evaluate = ca.Function("nlp", [tr.nlp.z], [tr.nlp.f, tr.nlp.g])
    z = _exact_values(tr, 0.5, 2.0)
    f, g = (np.asarray(v).ravel() for v in evaluate(z))
    layout = tr.layout.phases[0]
    assert np.max(np.abs(g[layout.defects])) < 1e-12
    assert np.max(np.abs(g[layout.quadrature]), initial=0.0) < 1e-12
    assert f[0] == pytest.approx(9.0 / 5.0 * (2.0**5 - 0.5**5), rel=1e-13)
    tn = 0.5 + 1.5 * layout.node_s
    np.testing.assert_allclose(g[layout.path], tn * tn**3, rtol=1e-12)
    # A quartic is not representable on the degree-3 interval: the same check then fails.
    f, g = (np.asarray(v).ravel() for v in evaluate(_exact_values(tr, 0.5, 2.0, wobble=0.1)))
    assert np.max(np.abs(np.concatenate([g[layout.defects], g[layout.quadrature]]))) > 1e-4


def test_initial_point_interpolates_the_guess():
    phase = ff.Phase(
        "p",
        states=[ff.State("x", bounds=(-10.0, 10.0))],
        controls=[ff.Control("u", bounds=(-5.0, 5.0))],
        dynamics=lambda t, x, u, p: u[0],
        t0=0.0,
        tf=(1.0, 4.0),
        guess=ff.Guess([0.0, 1.0, 3.0], [[0.0], [2.0], [-2.0]], controls=[[1.0], [1.0], [-3.0]]),
    )
    tr = transcribe(ff.Problem(phase), ff.Mesh.uniform(3, 4))
    (v,) = tr.layout.unpack(tr.nlp.z0)
    assert v.tf == pytest.approx(3.0)
    t = v.t0 + (v.tf - v.t0) * tr.layout.phases[0].state_s
    np.testing.assert_allclose(v.states[:, 0], np.interp(t, [0, 1, 3], [0, 2, -2]), atol=1e-12)


def _graph(problem: ff.Problem, mesh: ff.Mesh, scheme) -> tuple[int, list[str]]:
    """Number of MX operations of the NLP and the names of the Functions it calls."""
    nlp = transcribe(problem, mesh, scheme).nlp
    function = ca.Function("nlp", [nlp.z], [nlp.f, nlp.g])
    calls = [
        function.instruction_MX(k).which_function().name()
        for k in range(function.n_instructions())
        if function.instruction_MX(k).is_call()
    ]
    return function.n_instructions(), calls


@pytest.mark.parametrize("scheme", SCHEMES)
def test_graph_size_does_not_grow_with_the_mesh(scheme):
    problem = _rich_problem()
    small, small_calls = _graph(problem, [ff.Mesh.uniform(25, 4)] * 2, scheme)
    large, large_calls = _graph(problem, [ff.Mesh.uniform(500, 4)] * 2, scheme)
    assert small == large  # 100 vs 2000 nodes per phase: same number of operations
    for calls, n in ((small_calls, 100), (large_calls, 2000)):
        # The dynamics, path constraints and integrands of a phase (its node outputs, which
        # compiled code may evaluate): one mapped call each phase.
        mapped = [c for c in calls if re.fullmatch(r"map\d+_\w+_node_val", c)]
        assert sorted(mapped) == [f"map{n}_burn_node_val", f"map{n}_coast_node_val"]


@pytest.mark.parametrize(
    ("meshes", "fragments"),
    [
        ([ff.Mesh.uniform(2, 3)] * 3, ("mesh", "a sequence of 2 (one per phase)", "3 items")),
        ([ff.Mesh.uniform(2, 3), 4], ("mesh", "sequence of 2", "['Mesh', 'int']")),
        (7, ("mesh", "one Mesh, or a sequence of 2", "['int']")),
    ],
)
def test_wrong_meshes_are_reported(meshes, fragments):
    pattern = "(?s)" + ".*".join(re.escape(f) for f in fragments)
    with pytest.raises(ff.ProblemDefinitionError, match=pattern):
        transcribe(_rich_problem(), meshes)


def test_a_scheme_name_instead_of_a_scheme_is_reported():
    with pytest.raises(ff.ProblemDefinitionError, match=r"scheme: expected .*Radau.*got 'gauss'"):
        transcribe(_rich_problem(), ff.Mesh.uniform(2, 3), "gauss")  # type: ignore[arg-type]
