"""Costate estimates from the defect multipliers against closed-form costates.

LQR: min 1/2 int (x^2 + u^2), x' = u, x(0) = x0, free end: lambda(t) = x0 sinh(T - t) / cosh T.
Garg: lambda(t) = -(1 + 3 e^{5t/2})^2 e^{-5t/2} / (e^{-5} + 6 + 9 e^5), lambda(2) = -1
(derivation in tests/conftest.py). Both are smooth, so every scheme and mesh below should
reproduce them to far better than the 1e-6 asked for; the tolerance is the one asked for.
"""

from __future__ import annotations

import numpy as np
import pytest

import freefloat as ff

SCHEMES = [pytest.param(ff.Radau(), id="radau"), pytest.param(ff.Gauss(), id="gauss")]
MESHES = [
    pytest.param(ff.Mesh.uniform(1, 20), id="one-interval"),
    pytest.param(ff.Mesh.uniform(4, 8), id="four-intervals"),
    pytest.param(ff.Mesh.from_fractions([0.1, 0.3, 0.6], (6, 8, 10)), id="uneven"),
]
TOLERANCE = 1e-6
# Costates come from IPOPT's multipliers: converge the NLP tightly so they are accurate.
TIGHT = {"tol": 1e-12}


def _check(phase: ff.PhaseSolution, costate, tf: float) -> None:
    assert phase.costates.shape == (phase.mesh.n_points, 1)
    np.testing.assert_allclose(
        phase.costates[:, 0], costate(phase.node_time), rtol=0, atol=TOLERANCE
    )
    times = np.linspace(phase.t0, phase.tf, 57)
    np.testing.assert_allclose(phase.costate(times)[:, 0], costate(times), rtol=0, atol=TOLERANCE)
    assert phase.final_costate.shape == (1,)
    assert phase.final_costate[0] == pytest.approx(float(costate(tf)), abs=TOLERANCE)


@pytest.mark.parametrize("mesh", MESHES)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_lqr_costate(scheme, mesh, reference):
    x0, duration = 1.5, 2.0
    result = ff.solve(reference.lqr(x0, duration), mesh, scheme=scheme, ipopt=TIGHT)
    assert result.status is ff.Status.SOLVED
    _check(result.phase(), reference.lqr_costate(x0, duration), duration)
    # The free end makes the final costate vanish; the initial one is dJ/dx0 = x0 tanh T.
    assert result.phase().final_costate[0] == pytest.approx(0.0, abs=TOLERANCE)
    assert result.phase().costate(0.0)[0, 0] == pytest.approx(x0 * np.tanh(duration), abs=1e-6)


@pytest.mark.parametrize("mesh", MESHES)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_garg_costate(scheme, mesh, reference):
    result = ff.solve(reference.garg(), mesh, scheme=scheme, ipopt=TIGHT)
    assert result.status is ff.Status.SOLVED
    _check(result.phase(), reference.garg_costate, 2.0)
    assert result.phase().final_costate[0] == pytest.approx(-1.0, abs=TOLERANCE)


def test_costate_sign_convention_follows_the_hamiltonian(reference):
    # lambda = dJ/dx: raising x0 raises the LQR cost, so lambda(0) > 0, and the optimal
    # control minimises H = L + lambda u, i.e. u = -lambda.
    result = ff.solve(reference.lqr(1.0, 1.0), ff.Mesh.uniform(2, 8), ipopt=TIGHT)
    phase = result.phase()
    assert phase.costates[0, 0] > 0.5
    np.testing.assert_allclose(phase.controls[:, 0], -phase.costates[:, 0], atol=1e-7)
