"""The GPM baseline (Gauss + p-only from one interval) converges, or stops and says why.

Reference values: ``freefloat.problems`` (hyper-sensitive ``t_f = 50``: Rao & Mease 2000 and the
closed form of ``hyper_sensitive_cost``; moon lander: the closed form J* = 2 sqrt(17) of
the bang-bang solution, as the GPOPS-II moonLander example).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import freefloat as ff
from freefloat.refinement._common import estimate_all
from freefloat.refinement.estimates import IntegrationError, MidpointResidual
from freefloat.refinement.formulas import p_convergence_rate, projected_degree
from freefloat.refinement.simple import DEFAULT_RATE_WINDOW, POnly, POnlyState


def gpm(name: str, **limits: float):
    spec = ff.problems.get(name)
    scheme, refiner = ff.get_method("gpm", tolerance=1e-6)
    result = ff.solve(
        spec.build(),
        ff.Mesh.uniform(1, 10),
        scheme=scheme,
        refiner=refiner,
        limits=ff.Limits(**limits),  # type: ignore[arg-type]
    )
    return spec, result


def test_gpm_reaches_the_tolerance_on_the_smooth_boundary_layer():
    # Before the estimate fed to N_sf was a state error, this run ended at the 25-iteration cap
    # (degree 135, estimate 9e-6) with J already right to 3e-16.
    spec, result = gpm("hyper_sensitive_50")
    assert result.status is ff.Status.SOLVED, result.message
    assert result.history[-1].max_error <= 1e-6
    assert len(result.history) <= 25
    assert all(len(row.degrees[0]) == 1 for row in result.history)
    assert result.history[-1].degrees[0][0] <= 150
    assert spec.relative_error(result.objective) <= 1e-9


@pytest.mark.parametrize("name", ["brachistochrone", "garg", "lqr"])
def test_gpm_meets_the_tolerance_on_fast_smooth_problems(name):
    spec, result = gpm(name)
    assert result.status is ff.Status.SOLVED, result.message
    assert spec.relative_error(result.objective) <= 1e-8


def test_gpm_stops_early_on_a_bang_bang_problem_and_says_why():
    _, result = gpm("moon_lander")
    assert result.status is ff.Status.TOLERANCE_NOT_MET
    assert result.stop is ff.StopReason.REFINER_STOPPED
    assert "p-only" in result.message and "max_degree=150" in result.message
    assert "decades per added node" in result.message or "stalled" in result.message
    # Long before the cap: the measured rate already puts the tolerance beyond max_degree.
    assert len(result.history) < 10 and result.history[-1].degrees[0][0] < 150


def test_midpoint_residual_of_one_high_degree_interval_overstates_the_state_error():
    # Why POnly is fed the integration error: at the ends of a degree-N interval the residual
    # (a derivative) carries the state error times ~N^2 (measured: 0.2 N^2).
    n = 100
    spec = ff.problems.get("hyper_sensitive_50")
    problem = spec.build()
    result = ff.solve(problem, ff.Mesh.uniform(1, n), scheme=ff.Gauss())
    assert result.solution is not None
    residual = estimate_all(MidpointResidual(control_jumps=False), problem, result.solution)[1]
    state = estimate_all(IntegrationError(control_jumps=False), problem, result.solution)[1]
    ratio = float(residual[0].errors[0]) / float(state[0].errors[0])
    assert ratio > n**2 / 20, ratio
    assert float(residual[0].errors[0]) > 1e-4 > 1e-6 > float(state[0].errors[0])
    assert spec.relative_error(result.objective) < 1e-10


def test_rate_of_a_geometric_sequence_and_its_projection():
    history = tuple((n, 10.0 ** (-0.1 * n)) for n in (10, 14, 18, 22, 26))
    rate, n_then, e_then, e_now = p_convergence_rate(history, 3)  # type: ignore[misc]
    assert rate == pytest.approx(0.1)
    assert (n_then, e_then, e_now) == (14, history[1][1], history[-1][1])
    assert projected_degree(26, e_now, 1e-6, rate) == pytest.approx(60.0)
    assert projected_degree(26, 1e-7, 1e-6, rate) == 26
    assert projected_degree(26, 1e-3, 1e-6, 0.0) == math.inf
    assert p_convergence_rate(history[:3], 3) is None  # too short to judge


@pytest.mark.parametrize(
    ("errors", "expected"),
    [
        ((1e-1, 1e-2, 1e-3, 1e-4, 1e-5), None),  # a decade per 4 nodes: degree 30 suffices
        ((2e-3, 1e-3, 9e-4, 1.1e-3, 9.5e-4), "stalled"),
        ((2e-2, 1e-2, 5e-3, 3e-3, 2e-3), "decades per added node"),  # about degree 90 needed
    ],
    ids=["converging", "stalled", "slow"],
)
def test_out_of_reach_says_which(errors, expected):
    history = tuple((10 + 4 * i, e) for i, e in enumerate(errors))
    assert len(history) == DEFAULT_RATE_WINDOW + 2
    refiner = POnly(tolerance=1e-6, max_degree=40)
    why = refiner.out_of_reach(history)
    if expected is None:
        assert why is None
    else:
        assert why is not None and expected in why and "max_degree=40" in why
        assert f"{min(errors[2:]):.2g}" in why  # the numbers it judged by
        # One solve fewer: the projection before this one was not yet judged, so no stop.
        assert refiner.out_of_reach(history[:-1]) is None
        assert POnly(tolerance=1e-6, max_degree=40, rate_window=None).out_of_reach(history) is None


def test_without_the_rate_test_it_runs_to_max_degree():
    # The paper's baseline as printed: nothing stops a run that cannot converge before the cap.
    spec = ff.problems.get("moon_lander")
    result = ff.solve(
        spec.build(),
        ff.Mesh.uniform(1, 10),
        scheme=ff.Gauss(),
        refiner=POnly(max_degree=30, rate_window=None),
    )
    assert result.status is ff.Status.TOLERANCE_NOT_MET
    assert "max_degree=30" in result.message and "p-only" not in result.message
    assert result.history[-1].degrees[0][0] == 30


def test_state_carries_the_history_between_steps():
    spec = ff.problems.get("hyper_sensitive_50")
    problem = spec.build()
    refiner = POnly()
    meshes = (ff.Mesh.uniform(1, 10),)
    state = refiner.init(problem, meshes)
    assert isinstance(state, POnlyState) and state.history == ()
    result = ff.solve(problem, meshes[0], scheme=ff.Gauss())
    assert result.solution is not None
    step = refiner.step(problem, result.solution, meshes, state)
    assert not step.done and step.meshes is not None
    assert isinstance(step.state, POnlyState)
    ((degree, error),) = step.state.history
    assert degree == 10 and error == pytest.approx(float(np.max(step.errors[0])))
