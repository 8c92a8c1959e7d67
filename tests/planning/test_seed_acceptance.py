"""Acceptance on the paper's experiment (examples/seed_two_link.toml) at tolerance 1e-6.

hp-RPM (Radau, the paper's hp rule), GPM (Gauss, p-only) and the ph refiner must converge to the
same optimum (relative difference in J <= 1e-6), and the re-simulated state error must be
consistent with the mesh error estimate: at most 10x the tolerance.

Measured (casadi 3.8.2, IPOPT 3.14.19, the refiners of this checkout): J = 4.7271916033
for all three, relative differences 9.3e-12 (hp-radau vs gpm and vs ph-radau) and 2e-16 (gpm vs
ph-radau); max simulation error 2.1e-8 (hp-radau), 1.6e-8 (gpm), 2.9e-8 (ph-radau), against
10 x 1e-6 allowed.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import pytest

from freefloat._core.status import Status
from freefloat.io.config import load_config
from freefloat.io.run import run_config

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"
TOLERANCE = 1e-6
METHODS = ("hp-radau", "gpm", "ph-radau")


@pytest.fixture(scope="module")
def runs():
    base = load_config(EXAMPLE)
    out, robot = {}, None
    for name in METHODS:
        run = run_config(base.with_method(name, TOLERANCE), label=name, robot=robot)
        robot = run.robot
        out[name] = run
    return out


def test_methods_are_what_the_issue_names(runs):
    assert (runs["hp-radau"].config.method.scheme, runs["hp-radau"].config.method.refiner) == (
        "radau",
        "hp-adaptive",
    )
    assert (runs["gpm"].config.method.scheme, runs["gpm"].config.method.refiner) == (
        "gauss",
        "p-only",
    )
    assert runs["ph-radau"].config.method.refiner == "ph-adaptive"
    for run in runs.values():
        assert run.setup.mesh.n_intervals == 1 and run.setup.mesh.degrees == (10,)  # P=10, S=1


@pytest.mark.parametrize("name", METHODS)
def test_each_method_meets_the_tolerance(runs, name):
    result = runs[name].result
    assert result.status is Status.SOLVED, result.message
    assert result.history[-1].max_error <= TOLERANCE
    if name == "gpm":
        assert all(len(row.degrees[0]) == 1 for row in result.history)  # one global interval


@pytest.mark.parametrize(("a", "b"), list(itertools.combinations(METHODS, 2)))
def test_same_optimum(runs, a, b):
    ja, jb = runs[a].result.objective, runs[b].result.objective
    assert abs(ja - jb) <= 1e-6 * abs(jb), (a, ja, b, jb)
    ta, tb = runs[a].result.phase().tf, runs[b].result.phase().tf
    assert abs(ta - tb) <= 1e-6 * tb


@pytest.mark.parametrize("name", METHODS)
def test_simulation_error_is_consistent_with_the_mesh_error(runs, name):
    sim = runs[name].simulation
    assert sim is not None and sim.success
    assert sim.max_error <= 10 * TOLERANCE, (name, sim.max_error)
    assert abs(sim.final_error).max() <= 10 * TOLERANCE
