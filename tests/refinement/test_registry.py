"""Refiners and estimates by name (the registry configuration files and the CLI use)."""

from __future__ import annotations

import re

import pytest

import freefloat as ff
from freefloat.refinement import (
    DEFAULT_REFINER,
    REFINERS,
    IntegrationError,
    MidpointResidual,
    get_estimate,
    get_refiner,
)


@pytest.mark.parametrize(
    ("name", "cls"),
    [
        ("hp-adaptive", ff.HPAdaptive),
        ("HP_Adaptive", ff.HPAdaptive),
        ("ph-adaptive", ff.PHAdaptive),
        ("p-only", ff.POnly),
        ("h only", ff.HOnly),
        ("default", ff.PHAdaptive),
    ],
)
def test_names(name, cls):
    assert isinstance(get_refiner(name), cls)


def test_every_registered_refiner_builds_with_a_tolerance():
    assert set(REFINERS) == {"hp-adaptive", "ph-adaptive", "p-only", "h-only"}
    assert DEFAULT_REFINER in REFINERS
    for name in REFINERS:
        assert get_refiner(name, tolerance=1e-5).tolerance == 1e-5


def test_options_and_estimates_by_name():
    refiner = get_refiner("hp-adaptive", r_max=5.0, estimate="integration-error")
    assert refiner.r_max == 5.0 and isinstance(refiner.estimate, IntegrationError)
    refiner = get_refiner(
        "ph-adaptive", estimate={"name": "midpoint-residual", "scaling": "absolute"}
    )
    assert refiner.estimate == MidpointResidual(scaling="absolute")
    assert get_estimate(MidpointResidual()) == MidpointResidual()


@pytest.mark.parametrize(
    ("call", "expected"),
    [
        (lambda: get_refiner("hp-adaptve"), "did you mean 'hp-adaptive'"),
        (lambda: get_refiner("gpm"), "choose one of"),
        (lambda: get_refiner(3), "a refiner name"),
        (lambda: get_refiner("hp-adaptive", r_mx=3), "did you mean 'r_max'"),
        (lambda: get_refiner("ph-adaptive", estimate="integration"), "integration-error"),
        (lambda: get_estimate("midpoint", scaling="relative"), "midpoint-residual"),
        (lambda: get_estimate("integration-error", points=3), "extra_points"),
    ],
)
def test_unknown_names_and_options(call, expected):
    with pytest.raises(ff.ProblemDefinitionError, match=expected):
        call()


def test_solve_accepts_a_refiner_name():
    spec = ff.problems.get("lqr")
    result = ff.solve(spec.build(), refiner="ph-adaptive")
    assert result.success and result.message == "mesh tolerance 1e-06 met"


def test_the_papers_exact_form_is_available():
    refiner = ff.HPAdaptive.paper()
    assert refiner.tolerance == 1e-3
    assert refiner.estimate == MidpointResidual(
        scaling="absolute",
        admissible=False,
        state_bounds=False,
        path_constraints=False,
        control_jumps=False,
        cost=False,
    )
    spec = ff.problems.get("garg")
    result = ff.solve(spec.build(), ff.Mesh.uniform(1, 10), refiner=ff.HPAdaptive.paper(1e-6))
    assert result.success


def test_the_named_methods_of_the_command_line_are_available_in_python():
    from freefloat.io.config import METHODS as CONFIG_METHODS

    scheme, refiner = ff.get_method("gpm", tolerance=1e-6)
    assert isinstance(scheme, ff.Gauss) and isinstance(refiner, ff.POnly)
    assert refiner.tolerance == 1e-6
    method = ff.get_method("HP_Radau", control_continuity=True, r_max=3.0)
    assert method.name == "hp-radau" and method.scheme.control_continuity
    assert method.refiner.r_max == 3.0
    assert set(CONFIG_METHODS) == set(ff.refinement.METHODS)  # one list of names


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: ff.get_method("gmp"), "did you mean 'gpm'?"),
        (lambda: ff.get_method(5), "method: expected one of"),
        (lambda: ff.get_method("gpm", control_continuity=True), "no control continuity"),
        (lambda: ff.get_method("hp-radau", r_maxx=2), "did you mean 'r_max'?"),
    ],
)
def test_named_method_mistakes_are_named(call, fragment):
    with pytest.raises(ff.ProblemDefinitionError, match=re.escape(fragment)):
        call()
