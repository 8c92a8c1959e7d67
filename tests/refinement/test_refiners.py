"""Refiner decisions: the paper's p/h rule, the ph rule and its reduction, no cycling."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import freefloat as ff
from freefloat.refinement import (
    REFINERS,
    HOnly,
    HPAdaptive,
    IntervalErrors,
    PHAdaptive,
    PhasePolynomials,
    POnly,
    RefinerState,
)
from freefloat.refinement._common import PhasePlan, _update_frozen
from freefloat.refinement._intervals import curvature_matrices
from freefloat.refinement.formulas import curvature, density_split_points


def _phase():
    return ff.Phase(
        "p",
        states=[ff.State("x", bounds=(-10.0, 10.0))],
        controls=[ff.Control("u", bounds=(-10.0, 10.0))],
        dynamics=lambda t, x, u, p: u,
        t0=0.0,
        tf=1.0,
    )


def _poly(mesh, x_of_tau):
    """Polynomials of a phase whose state on every interval is ``x_of_tau(tau)``."""
    scheme = ff.Radau()
    states = tuple(x_of_tau(np.asarray(scheme.points(n).support))[:, None] for n in mesh.degrees)
    controls = tuple(np.zeros((n, 1)) for n in mesh.degrees)
    return PhasePolynomials(_phase(), mesh, scheme, 0.0, 1.0, np.zeros(0), states, controls)


def _errors(values, side=None):
    values = np.asarray(values, dtype=float)
    k = values.size
    return IntervalErrors(
        values,
        np.zeros(k, dtype=int),
        tuple(np.zeros(0) for _ in range(k)),
        tuple(np.zeros((0, 1)) for _ in range(k)),
        np.zeros((max(k - 1, 0), 1)),
        np.zeros(k, dtype=int) if side is None else np.asarray(side),
    )


# -- HPAdaptive: the paper's rule ----------------------------------------------------------------


def test_hp_raises_the_degree_by_n_sf_where_curvature_is_even():
    # A straight line: k = 0, r = 1 < r_max -> p, N_sf = ceil(log10(1e-3 / 1e-6)) + 1 = 4.
    mesh = ff.Mesh.uniform(2, 4)
    plan, ratios = HPAdaptive(tolerance=1e-6)._plan(
        _poly(mesh, lambda t: 2 * t), _errors([1e-3, 1e-8])
    )
    assert plan.mesh() == ff.Mesh(mesh.breakpoints, (8, 4))
    assert plan.actions["p"] == 1 and plan.actions["h"] == 0
    assert ratios[0] == pytest.approx(1.0, abs=1e-6) and np.isnan(ratios[1])


def test_hp_splits_at_the_quantiles_of_the_curvature_density():
    # A steep front: r >> r_max -> h into n_k = 2 ceil(log10(1e-3/1e-6)) = 6 subintervals whose
    # boundaries are the quantiles of int k^(1/3) of the interval's state polynomial.
    mesh = ff.Mesh.uniform(1, 12)
    poly = _poly(mesh, lambda t: np.tanh(6 * (t - 0.3)))
    refiner = HPAdaptive(tolerance=1e-6)
    plan, ratios = refiner._plan(poly, _errors([1e-3]))
    assert ratios[0] > refiner.r_max
    grid, first, second = curvature_matrices(poly.scheme, 12, refiner.curvature_points)
    x = poly.states[0][:, 0]
    floor = 1e-8 * (1 + np.max(np.abs(x)))  # HPAdaptive's floor on a rounding-level curvature
    taus = density_split_points(grid, curvature(first @ x, second @ x)[12:] + floor, 6)
    new = plan.mesh()
    assert new.n_intervals == 6
    np.testing.assert_allclose(new.breakpoints[1:-1], 0.5 * (1 + taus), rtol=1e-12)
    assert new.degrees == (refiner.min_degree,) * 6
    # Graded, not equal (k peaks at the shoulders of the front: its steep middle has a large
    # x' in the denominator).
    widths = np.diff(new.breakpoints)
    assert widths.max() / widths.min() > 1.5


def test_hp_splits_when_the_p_increase_passes_max_degree():
    mesh = ff.Mesh.uniform(1, 14)
    plan, _ = HPAdaptive(tolerance=1e-6, max_degree=16)._plan(
        _poly(mesh, lambda t: t), _errors([1e-3])
    )
    assert plan.actions["h"] == 1 and plan.mesh().n_intervals == 6


def test_hp_reports_an_interval_it_cannot_refine():
    mesh = ff.Mesh.uniform(1, 16)
    refiner = HPAdaptive(tolerance=1e-6, max_degree=16, min_width=0.4)
    plan, _ = refiner._plan(_poly(mesh, lambda t: t), _errors([1e-3]))
    assert plan.mesh() == mesh
    assert plan.actions["stuck"] == 1 and "max_degree=16" in plan.stuck[0]


def test_hp_splits_jump_dominated_intervals_with_a_narrow_piece_at_the_jump():
    mesh = ff.Mesh.uniform(2, 4)
    plan, _ = HPAdaptive(tolerance=1e-6)._plan(
        _poly(mesh, lambda t: t), _errors([1e-2, 1e-8], side=[1, 0])
    )
    new = plan.mesh()
    assert new.n_intervals == 2 * 4 + 1  # n_k = 8 pieces, then the untouched interval
    # The piece at the jump (s = 0.5): 0.5 sqrt(1e-6 / 1e-2) = 0.5% of the width 0.5.
    assert new.breakpoints[8] - new.breakpoints[7] == pytest.approx(0.5 * 0.005)


# -- PHAdaptive: Patterson-Hager-Rao -------------------------------------------------------------


@pytest.mark.parametrize(
    ("degree", "error", "expected"),
    [
        (4, 1e-3, (9,)),  # P = ceil(log_4(1e3)) = 5
        (10, 1e-2, (14,)),  # P = 4: exactly max_degree
        (10, 1.1e-2, (3,) * 5),  # P = 5: 15 > 14 -> B = ceil(15 / 3) = 5 pieces of 3
    ],
)
def test_ph_degree_increase_or_split(degree, error, expected):
    out = PhasePlan()
    PHAdaptive(tolerance=1e-6)._refine(out, 0.0, 1.0, degree, error, 0)
    mesh = out.mesh()
    assert mesh.degrees == expected
    np.testing.assert_allclose(np.diff(mesh.breakpoints), 1 / len(expected))


@pytest.mark.parametrize(
    ("fraction", "degree", "error", "jump", "expected"),
    [
        (0.6, 10, 1.1e-2, 0, (6,) * 5),  # B = 5 pieces of round(0.6 * 10) = 6
        (0.2, 10, 1.1e-2, 0, (3,) * 5),  # round(2) is below min_degree: 3
        (1.0, 14, 1.0, 0, (14,) * 7),  # P = 6, B = ceil((14 + 6) / 3) = 7 pieces of 14
        (0.6, 10, 1.1e-2, 1, (3,) * 5),  # a jump-dominated error keeps min_degree pieces
        (0.6, 10, 1e-2, 0, (14,)),  # no split: the degree is raised as without the option
    ],
)
def test_ph_split_fraction_sets_the_degree_of_the_pieces(fraction, degree, error, jump, expected):
    out = PhasePlan()
    PHAdaptive(tolerance=1e-6, split_fraction=fraction)._refine(out, 0.0, 1.0, degree, error, jump)
    assert out.mesh().degrees == expected


@pytest.mark.parametrize("bad", [0.0, -0.5, 1.5, float("nan"), "0.6", True])
def test_ph_split_fraction_is_a_fraction_or_none(bad):
    with pytest.raises(ff.ProblemDefinitionError, match="split_fraction"):
        PHAdaptive(split_fraction=bad)


def test_split_fraction_is_read_from_a_config(tmp_path):
    from pathlib import Path

    from freefloat.io.build import build_setup
    from freefloat.io.config import load_config

    example = Path(__file__).parents[2] / "examples" / "satellite_iiwa14_reach.toml"
    text = example.read_text(encoding="utf-8")
    assert "split_fraction = 0.6" in text
    refiner = build_setup(load_config(example)).refiner
    assert isinstance(refiner, PHAdaptive) and refiner.split_fraction == 0.6
    path = tmp_path / "c.toml"
    path.write_text(text.replace("split_fraction = 0.6", "split_fraction = 2.0"), "utf-8")
    with pytest.raises(ff.FreefloatError, match="split_fraction"):
        build_setup(load_config(path))


@pytest.fixture(scope="module")
def hyper_sensitive():
    spec = ff.problems.get("hyper_sensitive_50")
    problem = spec.build()
    result = ff.solve(problem, ff.Mesh.uniform(10, 8))
    assert result.success
    return problem, result.solution


def test_ph_merges_and_lowers_where_the_error_is_far_below_tolerance(hyper_sensitive):
    problem, solution = hyper_sensitive
    meshes = tuple(p.mesh for p in solution.phases)
    refiner = PHAdaptive(tolerance=1e-6)
    step = refiner.step(problem, solution, meshes, refiner.init(problem, meshes))
    assert not step.done
    actions = step.actions
    assert actions["merge"] > 0 and actions["p"] + actions["h"] > 0
    (new,) = step.meshes
    errors = step.errors[0]
    # Coarsened only where every old interval was below reduce_below * tolerance.
    for lo, hi in step.state.reduced[0]:
        old = [k for k in range(10) if meshes[0].breakpoints[k] >= lo - 1e-15]
        old = [k for k in old if meshes[0].breakpoints[k + 1] <= hi + 1e-15]
        assert old and np.all(errors[old] <= 0.1 * 1e-6)
    assert new.n_intervals < meshes[0].n_intervals + 3 * actions["h"]
    assert (
        not PHAdaptive(tolerance=1e-6, reduce=False)
        .step(problem, solution, meshes, None)
        .actions["merge"]
    )


def test_ph_replans_without_coarsening_a_mesh_it_has_seen(hyper_sensitive):
    problem, solution = hyper_sensitive
    meshes = tuple(p.mesh for p in solution.phases)
    refiner = PHAdaptive(tolerance=1e-6)
    first = refiner.step(problem, solution, meshes, refiner.init(problem, meshes))
    state = dataclasses.replace(refiner.init(problem, meshes), seen=frozenset({first.meshes}))
    second = refiner.step(problem, solution, meshes, state)
    assert second.meshes != first.meshes
    assert second.actions["merge"] == 0 and second.actions["lower"] == 0


def test_a_region_coarsened_and_then_failing_is_frozen(hyper_sensitive):
    problem, solution = hyper_sensitive
    meshes = tuple(p.mesh for p in solution.phases)
    refiner = PHAdaptive(tolerance=1e-6)
    polys, estimates = (
        tuple(
            PhasePolynomials.of_solution(ph, ps)
            for ph, ps in zip(problem.phases, solution.phases, strict=True)
        ),
        None,
    )
    estimates = tuple(refiner.estimate.estimate(p) for p in polys)
    failing = int(np.argmax(estimates[0].errors))
    b = meshes[0].breakpoints
    region = (b[failing], b[failing + 1])
    state = RefinerState(reduced=((region,),), frozen=((),))
    assert _update_frozen(state, polys, estimates, 1e-6) == ((region,),)
    quiet = RefinerState(reduced=(((0.3, 0.4),),), frozen=((),))
    assert _update_frozen(quiet, polys, estimates, 1e-6) == ((),)


# -- every refiner ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(REFINERS))
def test_no_refiner_returns_the_mesh_it_was_given(name, hyper_sensitive):
    problem, _ = hyper_sensitive
    refiner = REFINERS[name](tolerance=1e-7)
    meshes = (ff.Mesh.uniform(4, 4),)
    seen = [meshes]
    state = refiner.init(problem, meshes)
    for _ in range(3):
        result = ff.solve(problem, meshes)
        step = refiner.step(problem, result.solution, meshes, state)
        if step.done:
            break
        assert step.meshes not in seen
        # Given its own output afresh (no memory), it still proposes something new.
        again = refiner.step(problem, result.solution, meshes, refiner.init(problem, meshes))
        assert again.done or again.meshes != meshes
        seen.append(step.meshes)
        meshes, state = step.meshes, step.state


def test_p_only_keeps_breakpoints_and_h_only_keeps_degrees(hyper_sensitive):
    problem, solution = hyper_sensitive
    meshes = tuple(p.mesh for p in solution.phases)
    (p_mesh,) = POnly(tolerance=1e-9).step(problem, solution, meshes, None).meshes
    (h_mesh,) = HOnly(tolerance=1e-9).step(problem, solution, meshes, None).meshes
    assert p_mesh.breakpoints == meshes[0].breakpoints and p_mesh.n_points > meshes[0].n_points
    assert set(h_mesh.degrees) == {8} and h_mesh.n_intervals > meshes[0].n_intervals


def test_p_only_stops_at_max_degree_and_says_why(hyper_sensitive):
    problem, solution = hyper_sensitive
    meshes = tuple(p.mesh for p in solution.phases)
    step = POnly(tolerance=1e-12, max_degree=8).step(problem, solution, meshes, None)
    assert step.done and not step.converged
    assert "max_degree=8" in step.reason


@pytest.mark.parametrize(
    ("make", "where"),
    [
        (lambda: HPAdaptive(tolerance=0.0), "tolerance"),
        (lambda: HPAdaptive(tolerance=2.0), "tolerance"),
        (lambda: HPAdaptive(r_max=1.0), "r_max"),
        (lambda: HPAdaptive(min_degree=6, max_degree=5), "max_degree"),
        (lambda: HPAdaptive(split_degree=1), "split_degree"),
        (lambda: PHAdaptive(min_degree=1), "min_degree"),
        (lambda: PHAdaptive(reduce_below=1.5), "reduce_below"),
        (lambda: PHAdaptive(reduce="yes"), "reduce"),
        (lambda: PHAdaptive(estimate="integration-error"), "estimate"),
        (lambda: POnly(max_degree=1000), "max_degree"),
        (lambda: HOnly(max_split=1), "max_split"),
    ],
)
def test_invalid_refiner_options_name_the_field(make, where):
    with pytest.raises(ff.ProblemDefinitionError, match=where):
        make()


def test_refiners_are_frozen_and_hashable():
    refiner = PHAdaptive()
    with pytest.raises(dataclasses.FrozenInstanceError):
        refiner.tolerance = 1.0  # type: ignore[misc]
    assert hash(HPAdaptive()) == hash(HPAdaptive())
