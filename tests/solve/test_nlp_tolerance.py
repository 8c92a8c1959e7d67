"""IPOPT's tol follows the mesh tolerance unless the user sets it."""

from __future__ import annotations

import pytest

import freefloat as ff
import freefloat._solve as driver


@pytest.fixture
def ipopt_tols(monkeypatch):
    """The ``tol`` every NLPSolver of a solve was created with."""
    seen: list[float] = []

    class Recording(driver.NLPSolver):
        def __init__(self, nlp, options=None, **kw):
            super().__init__(nlp, options, **kw)
            seen.append(self.options["tol"])

    monkeypatch.setattr(driver, "NLPSolver", Recording)
    return seen


@pytest.mark.parametrize(
    ("tolerance", "expected"), [(1e-3, 1e-8), (1e-6, 1e-8), (1e-7, 1e-9), (1e-9, 1e-11)]
)
def test_tol_is_tied_to_the_refiner_tolerance(ipopt_tols, reference, tolerance, expected):
    ff.solve(reference.lqr(), ff.Mesh.uniform(2, 4), refiner=ff.PHAdaptive(tolerance=tolerance))
    assert ipopt_tols and all(t == pytest.approx(expected) for t in ipopt_tols)


def test_an_explicit_tol_wins_and_no_refiner_keeps_the_default(ipopt_tols, reference):
    mesh = ff.Mesh.uniform(2, 4)
    ff.solve(reference.lqr(), mesh, refiner=ff.PHAdaptive(tolerance=1e-9), ipopt={"tol": 1e-6})
    ff.solve(reference.lqr(), mesh)
    assert ipopt_tols[0] == 1e-6 and ipopt_tols[-1] == 1e-8


def test_a_tight_mesh_tolerance_gives_an_objective_as_accurate(reference):
    """J* = x0^2 tanh(T) / 2 for the LQR of tests/conftest.py (x0 = 1, T = 1)."""
    exact = reference.lqr_objective(1.0, 1.0)
    result = ff.solve(reference.lqr(), ff.Mesh.uniform(2, 4), refiner=ff.PHAdaptive(tolerance=1e-9))
    assert result.status is ff.Status.SOLVED
    assert abs(result.objective - exact) / exact < 1e-9
