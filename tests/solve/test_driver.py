"""The solve driver: statuses, errors, history rows, summary, progress output, the refine loop."""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

import freefloat as ff
from freefloat.refinement import RefinementStep


def _pattern(*fragments: str) -> str:
    return "(?s)" + ".*".join(re.escape(f) for f in fragments)


def _infeasible() -> ff.Problem:
    # |x'| <= 1 for one second cannot take x from 0 to 5.
    phase = ff.Phase(
        "reach",
        states=[ff.State("x", initial=0.0, final=5.0)],
        controls=[ff.Control("u", bounds=(-1.0, 1.0))],
        dynamics=lambda t, x, u, p: u[0],
        lagrange=lambda t, x, u, p: u[0] ** 2,
        t0=0.0,
        tf=1.0,
    )
    return ff.Problem(phase)


def test_infeasible_problem_returns_a_status_without_raising():
    result = ff.solve(_infeasible(), ff.Mesh.uniform(4, 4))
    assert result.status in (ff.Status.INFEASIBLE, ff.Status.FAILED)
    assert result.status is ff.Status.INFEASIBLE  # what IPOPT reports here today
    assert not result.success
    assert "Infeasible" in result.message
    assert result.solution is not None  # the last iterate is kept for inspection
    assert len(result.history) == 1
    assert result.history[0].nlp_status is ff.Status.INFEASIBLE


def test_throw_raises_solver_error_with_the_status():
    with pytest.raises(ff.SolverError, match=_pattern("infeasible", "Infeasible_Problem_Detected")):
        ff.solve(_infeasible(), ff.Mesh.uniform(4, 4), throw=True)


def test_iteration_limit(reference):
    result = ff.solve(reference.garg(), ff.Mesh.uniform(2, 5), ipopt={"max_iter": 2})
    assert result.status is ff.Status.ITERATION_LIMIT
    assert result.history[0].ipopt_iterations == 2
    with pytest.raises(ff.SolverError, match="iteration limit"):
        ff.solve(reference.garg(), ff.Mesh.uniform(2, 5), ipopt={"max_iter": 2}, throw=True)


def test_history_row_summary_and_callback(reference):
    rows = []
    mesh = ff.Mesh.uniform(3, 5)
    result = ff.solve(reference.garg(), mesh, callback=rows.append)
    assert result.status is ff.Status.SOLVED and result.success
    assert len(result.history) == 1 and rows == list(result.history)
    row = result.history[0]
    tr = result.solution.transcription  # type: ignore[union-attr]
    assert row.iteration == 0
    assert row.breakpoints == (mesh.breakpoints,)
    assert row.degrees == ((5, 5, 5),)
    assert row.n_points == 15
    assert (row.n_variables, row.n_constraints) == (tr.nlp.n_variables, tr.nlp.n_constraints)
    assert row.n_variables == 16 + 15  # state points + controls
    assert row.errors == () and math.isnan(row.max_error)
    assert row.ipopt_iterations > 0
    assert row.nlp_status is ff.Status.SOLVED
    assert row.objective == result.objective
    assert row.build_time > 0 and row.solve_time > 0 and row.estimate_time >= 0
    assert result.wall_time >= row.build_time + row.solve_time
    record = json.loads(json.dumps(row.as_dict()))
    assert record["max_error"] is None and record["nlp_status"] == "solved"
    assert record["degrees"] == [[5, 5, 5]]
    summary = result.summary()
    assert "status          solved" in summary
    assert f"{result.objective:.10g}" in summary
    assert "points          15" in summary
    assert result.meshes == (mesh,)
    assert result.phase("garg") is result.phase(0)


def test_verbose_prints_one_progress_line(reference, capfd):
    ff.solve(reference.garg(), ff.Mesh.uniform(3, 5), verbose=True)
    lines = capfd.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    assert re.search(r"mesh +0 +intervals +3 +points +15 .* ipopt +\d+ it .* s +solved", lines[0])
    ff.solve(reference.garg(), ff.Mesh.uniform(3, 5))
    assert capfd.readouterr().out == ""  # quiet by default (IPOPT included)


def test_default_mesh(reference):
    result = ff.solve(reference.garg())
    assert result.history[0].degrees == (ff.DEFAULT_MESH.degrees,)
    assert result.objective == pytest.approx(reference.garg_objective, abs=1e-6)


@dataclasses.dataclass(frozen=True)
class _Doubling:
    """A stub refiner: doubles the intervals ``rounds`` times, then reports convergence."""

    rounds: int
    tolerance: float = 1e-3

    def init(self, problem, meshes):
        return 0

    def step(self, problem, solution, meshes, state):
        errors = tuple(np.full(m.n_intervals, 10.0 ** -(state + 1)) for m in meshes)
        if state >= self.rounds:
            return RefinementStep(True, True, None, errors, state)
        doubled = tuple(ff.Mesh.uniform(2 * m.n_intervals, m.degrees[0]) for m in meshes)
        return RefinementStep(False, False, doubled, errors, state + 1)


def test_refinement_loop_records_every_mesh(reference):
    result = ff.solve(reference.garg(), ff.Mesh.uniform(2, 4), refiner=_Doubling(2))
    assert result.status is ff.Status.SOLVED
    assert result.message == "mesh tolerance 0.001 met"
    assert [row.n_points for row in result.history] == [8, 16, 32]
    assert [row.max_error for row in result.history] == pytest.approx([0.1, 0.01, 0.001])
    assert result.meshes == (ff.Mesh.uniform(8, 4),)
    # Warm starts from the previous mesh: later solves need fewer IPOPT iterations.
    assert result.history[-1].ipopt_iterations <= result.history[0].ipopt_iterations


@pytest.mark.parametrize(
    ("limits", "message"),
    [
        (ff.Limits(max_mesh_iterations=2), "max_mesh_iterations=2 reached"),
        (ff.Limits(max_points=20), "next mesh would exceed max_points=20"),
    ],
)
def test_refinement_limits(reference, limits, message):
    result = ff.solve(reference.garg(), ff.Mesh.uniform(2, 4), refiner=_Doubling(5), limits=limits)
    assert result.status is ff.Status.TOLERANCE_NOT_MET
    assert result.message == message
    assert not result.success
    assert result.solution is not None


MISUSES = [
    pytest.param(
        {"ipopt": {"tol": "abc"}},
        ("ipopt option 'tol'", "a number (real)", "'abc'"),
        id="ipopt-value-type",
    ),
    pytest.param(
        {"ipopt": {"no_such_option": 1}},
        ("ipopt option 'no_such_option'", "an IPOPT option name", "'no_such_option'"),
        id="ipopt-unknown-option",
    ),
    pytest.param(
        {"ipopt": {"tol": -1.0}},
        ("ipopt option 'tol'", "a real with 0 < value", "-1.0"),
        id="ipopt-value-out-of-range",
    ),
    pytest.param(
        {"ipopt": {"print_level": [1]}},
        ("ipopt option 'print_level'", "a number (integer)", "[1]"),
        id="ipopt-value-list",
    ),
    pytest.param(
        {"ipopt": "tol=1e-9"},
        ("ipopt options", "a mapping of option names to values", "'tol=1e-9'"),
        id="ipopt-not-mapping",
    ),
    pytest.param(
        {"mesh": [ff.Mesh.uniform(2, 3)] * 2},
        ("solve: mesh", "a Mesh or 1 Meshes (one per phase)", "Mesh(n_intervals=2"),
        id="mesh-count",
    ),
    pytest.param(
        {"mesh": 10},
        ("solve: mesh", "a Mesh or 1 Meshes", "got 10"),
        id="mesh-int",
    ),
    pytest.param(
        {"scheme": "radau"},
        ("scheme", "freefloat.Radau() or freefloat.Gauss()", "got 'radau'"),
        id="scheme-name",
    ),
    pytest.param(
        {"limits": 5},
        ("solve: limits", "a freefloat.Limits", "got 5"),
        id="limits-not-limits",
    ),
    pytest.param(
        {"refiner": object()},
        ("solve: refiner", "the Refiner protocol", "got object"),
        id="refiner-not-refiner",
    ),
    pytest.param(
        {"callback": 3},
        ("solve: callback", "a callable", "got 3"),
        id="callback-not-callable",
    ),
]


@pytest.mark.parametrize(("arguments", "fragments"), MISUSES)
def test_misused_solve_arguments_raise_our_error(reference, arguments, fragments):
    arguments = {"mesh": ff.Mesh.uniform(2, 3), **arguments}
    with pytest.raises(ff.ProblemDefinitionError, match=_pattern(*fragments)):
        ff.solve(reference.garg(), **arguments)


def test_solve_needs_a_problem(reference):
    with pytest.raises(ff.ProblemDefinitionError, match=_pattern("solve: problem", "got Phase")):
        ff.solve(reference.garg().phases[0])  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("options", "fragments"),
    [
        ({"max_mesh_iterations": 0}, ("limits: max_mesh_iterations", "an int >= 1", "got 0")),
        ({"max_mesh_iterations": 2.0}, ("limits: max_mesh_iterations", "an int", "got 2.0")),
        ({"max_points": True}, ("limits: max_points", "an int >= 1", "got True")),
        ({"max_wall_time": 0.0}, ("limits: max_wall_time", "seconds > 0", "got 0.0")),
        ({"max_wall_time": math.nan}, ("limits: max_wall_time", "seconds > 0", "got nan")),
    ],
)
def test_invalid_limits(options, fragments):
    with pytest.raises(ff.ProblemDefinitionError, match=_pattern(*fragments)):
        ff.Limits(**options)
