"""The refinement loop on library problems: convergence, limits, warm starts, cycles."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import freefloat as ff
from freefloat.refinement import RefinementStep
from freefloat.refinement.warm_start import dual_values

# Objective accuracy the issue asks for at mesh tolerance 1e-6.
ACCURACY = {"smooth": 1e-6, "bang-bang": 1e-5, "singular": 1e-5, "state-constrained": 1e-5}

CONVERGENCE = ["hyper_sensitive_50", "garg", "bryson_denham", "moon_lander", "goddard"]


@pytest.mark.slow
@pytest.mark.parametrize("refiner", [ff.HPAdaptive, ff.PHAdaptive], ids=["hp", "ph"])
@pytest.mark.parametrize("name", CONVERGENCE)
def test_refiner_meets_tolerance_and_reference(name, refiner):
    spec = ff.problems.get(name)
    result = ff.solve(spec.build(), refiner=refiner(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    assert result.history[-1].max_error <= 1e-6
    assert spec.relative_error(result.objective) <= ACCURACY[spec.kind]
    assert len(result.history) <= 12


@pytest.mark.slow
def test_hyper_sensitive_acceptance_mesh_figures():
    # The targets for t_f = 10,000 at 1e-7 with the default refiner (timing lives in
    # benchmarks/refinement.py): <= 8 mesh iterations, <= 150 points at the end.
    spec = ff.problems.get("hyper_sensitive_10000")
    result = ff.solve(spec.build(), refiner=ff.PHAdaptive(tolerance=1e-7))
    assert result.success
    assert len(result.history) <= 8
    assert result.history[-1].n_points <= 150
    assert spec.relative_error(result.objective) <= 1e-7


def test_gpm_baseline_raises_one_global_polynomial():
    spec = ff.problems.get("garg")
    result = ff.solve(
        spec.build(), ff.Mesh.uniform(1, 4), scheme=ff.Gauss(), refiner=ff.POnly(tolerance=1e-8)
    )
    assert result.success
    assert all(len(row.degrees[0]) == 1 for row in result.history)
    degrees = [row.degrees[0][0] for row in result.history]
    assert degrees == sorted(degrees) and degrees[-1] > 4
    assert spec.relative_error(result.objective) < 1e-8


@pytest.fixture(scope="module")
def hyper_sensitive():
    return ff.problems.get("hyper_sensitive_50").build()


@pytest.mark.parametrize(
    ("limits", "refiner", "message"),
    [
        (ff.Limits(max_mesh_iterations=2), ff.PHAdaptive(), "max_mesh_iterations=2 reached"),
        (ff.Limits(max_points=50), ff.HPAdaptive(), "next mesh would exceed max_points=50"),
        (ff.Limits(), ff.PHAdaptive(max_degree=4, min_width=0.3), "cannot refine further"),
        (ff.Limits(), ff.POnly(max_degree=6), "max_degree=6"),
    ],
    ids=["iterations", "points", "stuck", "p-only-cap"],
)
def test_limits_return_tolerance_not_met_with_history(hyper_sensitive, limits, refiner, message):
    result = ff.solve(hyper_sensitive, refiner=refiner, limits=limits)
    assert result.status is ff.Status.TOLERANCE_NOT_MET
    assert message in result.message
    assert result.history and result.solution is not None
    assert result.history[-1].max_error > refiner.tolerance
    assert all(row.nlp_status is ff.Status.SOLVED for row in result.history)


def test_max_wall_time_is_honoured_inside_ipopt(hyper_sensitive):
    # The budget reaches IPOPT as its own max_wall_time: a first NLP longer than the budget
    # stops at it instead of running to the end before the limit is looked at.
    result = ff.solve(
        hyper_sensitive, refiner=ff.PHAdaptive(), limits=ff.Limits(max_wall_time=1e-6)
    )
    assert result.stop is ff.StopReason.MAX_WALL_TIME
    assert result.status is ff.Status.ITERATION_LIMIT  # nothing solved yet: the NLP's status
    assert "Maximum_WallTime_Exceeded" in result.message
    assert len(result.history) == 1 and result.history[0].warm_start == "guess"


def test_every_stop_has_a_reason_with_its_status(hyper_sensitive):
    result = ff.solve(hyper_sensitive, refiner=ff.PHAdaptive(), limits=ff.Limits(max_points=50))
    assert result.stop is ff.StopReason.MAX_POINTS
    assert result.stop.status is result.status is ff.Status.TOLERANCE_NOT_MET
    single = ff.solve(hyper_sensitive, ff.Mesh.uniform(10, 4))
    assert single.stop is ff.StopReason.NLP_SOLVED and single.success
    assert all(reason.status is not None for reason in ff.StopReason if reason.name != "NLP_FAILED")


@dataclasses.dataclass(frozen=True)
class _BackAndForth:
    """A faulty refiner that alternates between two meshes."""

    tolerance: float = 1e-9

    def init(self, problem, meshes):
        return meshes

    def step(self, problem, solution, meshes, state):
        errors = tuple(np.ones(m.n_intervals) for m in meshes)
        other = (ff.Mesh.uniform(4, 4),) if meshes != (ff.Mesh.uniform(4, 4),) else state
        return RefinementStep(False, False, other, errors, state)


def test_driver_stops_a_refiner_that_would_cycle(hyper_sensitive):
    result = ff.solve(hyper_sensitive, ff.Mesh.uniform(2, 4), refiner=_BackAndForth())
    assert result.status is ff.Status.TOLERANCE_NOT_MET
    assert "cycle" in result.message
    assert len(result.history) == 2


@pytest.mark.parametrize("mode", [False, "primal", "primal-dual"])
def test_warm_start_modes_reach_the_same_solution(hyper_sensitive, mode):
    result = ff.solve(hyper_sensitive, refiner=ff.PHAdaptive(tolerance=1e-6), warm_start=mode)
    assert result.success
    expected = "guess" if mode is False else mode
    assert [row.warm_start for row in result.history[1:]] == [expected] * (len(result.history) - 1)
    assert result.history[0].warm_start == "guess"
    assert ff.problems.get("hyper_sensitive_50").relative_error(result.objective) < 1e-6


def test_dual_transfer_onto_the_same_mesh_reproduces_the_multipliers():
    spec = ff.problems.get("free_flying_robot")  # path constraints and active control bounds
    result = ff.solve(spec.build(), ff.Mesh.uniform(6, 5))
    solution = result.solution
    lam_z, lam_g = dual_values(solution, solution.transcription)
    layout = solution.transcription.layout.phases[0]
    np.testing.assert_allclose(lam_g[layout.defects], solution.nlp.lam_g[layout.defects], atol=1e-9)
    np.testing.assert_allclose(lam_g[layout.path], solution.nlp.lam_g[layout.path], atol=1e-12)
    np.testing.assert_allclose(lam_z, solution.nlp.lam_z, atol=1e-12)


def test_history_rows_carry_times_actions_and_serialise(hyper_sensitive):
    result = ff.solve(hyper_sensitive, refiner=ff.PHAdaptive(tolerance=1e-6))
    for row in result.history:
        assert 0 < row.transcribe_time <= row.build_time
        assert row.total_time == pytest.approx(row.build_time + row.solve_time + row.estimate_time)
        assert row.n_intervals == len(row.degrees[0])
        json.dumps(row.as_dict())
    assert set(result.history[0].actions) == {"p", "h", "merge", "lower", "stuck"}
    assert result.history[-1].actions == {}
    assert result.tolerance == 1e-6


def test_invalid_warm_start_mode(hyper_sensitive):
    with pytest.raises(ff.ProblemDefinitionError, match="warm_start"):
        ff.solve(hyper_sensitive, warm_start="dual")
