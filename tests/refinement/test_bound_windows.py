"""State bounds imposed between the state points where a solved mesh passed them."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from tests.refinement.test_between_nodes import independent_excess, rate_limited_double_integrator

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.refinement.between_nodes import passed_bounds
from freefloat.transcription import BoundWindow, Radau
from freefloat.transcription.bound_windows import POINTS_BETWEEN, window_rows


@pytest.mark.parametrize("per_gap", [1, POINTS_BETWEEN])
def test_the_rows_are_the_state_polynomial_between_consecutive_support_points(per_gap):
    problem = rate_limited_double_integrator()
    mesh = ff.Mesh.from_fractions([0.3, 0.2, 0.5], [4, 5, 3])
    result = ff.solve(problem, mesh)
    sol = result.solution.phase(0)
    disc = sol.discretisation
    window = BoundWindow(0.35, 0.6, state=1)  # overlaps intervals 1 and 2 only
    matrix, states = window_rows(
        mesh, Radau(), disc.interval_state_points, 2, disc.state_s.size, [window], per_gap
    )
    assert set(states) == {1}
    assert matrix.shape[0] == per_gap * (5 + 3)  # per_gap points per gap between support points
    values = matrix @ sol.states.ravel()
    # Independently: the public interpolant at equal fractions of each gap between consecutive
    # state points.
    b = mesh.breakpoints
    fractions = np.arange(1, per_gap + 1) / (per_gap + 1)
    expected = []
    for k in (1, 2):
        support = np.asarray(Radau().points(mesh.degrees[k]).support)
        tau = np.concatenate([lo + fractions * (hi - lo) for lo, hi in pairwise(support)])
        s = b[k] + (tau + 1) / 2 * (b[k + 1] - b[k])
        expected.append(sol.state_at(s)[:, 1])
    assert np.allclose(values, np.concatenate(expected), atol=1e-12)


def test_passed_bounds_names_the_intervals_and_states_beyond_their_bounds():
    problem = rate_limited_double_integrator()
    mesh = ff.Mesh.uniform(3, 4)
    result = ff.solve(problem, mesh)
    (windows,) = passed_bounds(problem, result.solution, 0.0, samples=40)
    assert windows, "a coarse mesh's rate polynomial passes its bound"
    assert {w.state for w in windows} == {1}  # the rate, not the position
    for w in windows:
        assert any(np.isclose(w.start, b) for b in mesh.breakpoints)
    (none,) = passed_bounds(problem, result.solution, 1.0)
    assert none == ()


def test_imposing_the_bounds_keeps_the_optimum_and_holds_them_between_the_nodes():
    problem = rate_limited_double_integrator()
    check = ff.solve(problem, refiner="hp-adaptive")
    impose = ff.solve(problem, refiner="hp-adaptive", bounds_between_nodes="impose")
    for result in (check, impose):
        assert result.status is ff.Status.SOLVED, result.message
        assert abs(result.objective - 1.92) / 1.92 <= 1e-6  # the closed form
        assert independent_excess(problem, result.solution) <= 1e-6
    rows = [row.bound_rows for row in impose.history]
    assert rows[0] == 0  # never on the first NLP
    assert max(rows) > 0
    assert all(row.bound_rows == 0 for row in check.history)
    # The rows replace meshes that chase the bulge at the junctions.
    assert len(impose.history) < len(check.history)


def test_imposing_the_bounds_resolves_a_state_constrained_arc_more_accurately():
    # Bryson-Denham (x <= 1/9 on an arc, J* = 4/9): the bound imposed between the nodes near
    # the junctions brings J closer to its closed form than checking it there.
    spec = ff.problems.get("bryson_denham")
    check = ff.solve(spec.build(), refiner="ph-adaptive")
    impose = ff.solve(spec.build(), refiner="ph-adaptive", bounds_between_nodes="impose")
    assert check.status is impose.status is ff.Status.SOLVED
    assert spec.relative_error(impose.objective) <= 5e-7 < spec.relative_error(check.objective)


def test_a_wrong_mode_is_named():
    with pytest.raises(ProblemDefinitionError, match=r"bounds_between_nodes.*'impose'.*'always'"):
        ff.solve(rate_limited_double_integrator(), bounds_between_nodes="always")
