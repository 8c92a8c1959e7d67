"""Shared fixtures: two small problems with closed-form answers, used by several test rooms.

Kept here (not in the reference problem library) so the foundation's tests do not depend on
``freefloat.problems``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import SimpleNamespace

import numpy as np
import pytest

import freefloat as ff

GARG_OBJECTIVE = -4.0 / (1.0 + 3.0 * math.exp(5.0))
"""J* of :func:`garg_problem`: ``y(t) = 4 / (1 + 3 exp(5t/2))``, so ``-y(2) = -4/(1 + 3e^5)``."""


def garg_problem() -> ff.Problem:
    """Garg et al., Automatica 46(11), 2010, example 1: min -y(2), y' = 5/2 (-y + y u - u^2).

    y(0) = 1 on t in [0, 2]; the bounds y in [0, 2], u in [-2, 2] are inactive at the optimum
    ``u = y / 2``.
    """
    phase = ff.Phase(
        "garg",
        states=[ff.State("y", bounds=(0.0, 2.0), initial=1.0)],
        controls=[ff.Control("u", bounds=(-2.0, 2.0))],
        dynamics=lambda t, x, u, p: 2.5 * (-x[0] + x[0] * u[0] - u[0] ** 2),
        mayer=lambda t0, x0, tf, xf, p: -xf[0],
        t0=0.0,
        tf=2.0,
    )
    return ff.Problem(phase)


def garg_costate(t: np.ndarray) -> np.ndarray:
    """Costate of :func:`garg_problem`.

    With H = lambda 5/2 (-y + y u - u^2) and u = y/2, lambda' = -H_y = 5/2 lambda (1 - y/2),
    lambda(2) = -1; with y = 4 / (1 + 3 e^{5t/2}) this integrates to
    lambda(t) = -(1 + 3 e^{5t/2})^2 e^{-5t/2} / (e^{-5} + 6 + 9 e^5).
    """
    t = np.asarray(t, dtype=float)
    return (
        -((1.0 + 3.0 * np.exp(2.5 * t)) ** 2)
        * np.exp(-2.5 * t)
        / (math.exp(-5) + 6 + 9 * math.e**5)
    )


def lqr_problem(x0: float = 1.0, duration: float = 1.0, **phase_options) -> ff.Problem:
    """min 1/2 int (x^2 + u^2), x' = u, x(0) = x0, free end on [0, duration].

    Optimum: x = x0 cosh(T - t) / cosh T, u = -x0 sinh(T - t)/cosh T, J = x0^2 tanh(T) / 2,
    costate lambda = x0 sinh(T - t) / cosh T. ``phase_options`` override Phase arguments.
    """
    options: dict = {
        "states": [ff.State("x", initial=x0)],
        "controls": [ff.Control("u")],
        "dynamics": lambda t, x, u, p: u[0],
        "lagrange": lambda t, x, u, p: 0.5 * (x[0] ** 2 + u[0] ** 2),
        "t0": 0.0,
        "tf": duration,
    }
    options.update(phase_options)
    return ff.Problem(ff.Phase("lqr", **options))


def lqr_costate(x0: float, duration: float) -> Callable[[np.ndarray], np.ndarray]:
    """The costate of :func:`lqr_problem` as a function of time."""
    return lambda t: x0 * np.sinh(duration - np.asarray(t)) / math.cosh(duration)


def garg_state(t: np.ndarray) -> np.ndarray:
    """Optimal state of :func:`garg_problem`: ``y(t) = 4 / (1 + 3 exp(5t/2))``."""
    return 4.0 / (1.0 + 3.0 * np.exp(2.5 * np.asarray(t, dtype=float)))


def lqr_objective(x0: float, duration: float) -> float:
    """J* of :func:`lqr_problem`."""
    return 0.5 * x0**2 * math.tanh(duration)


@pytest.fixture
def reference() -> SimpleNamespace:
    """The shared problems and their closed forms, e.g. ``reference.garg()``."""
    return SimpleNamespace(
        garg=garg_problem,
        garg_objective=GARG_OBJECTIVE,
        garg_state=garg_state,
        garg_costate=garg_costate,
        lqr=lqr_problem,
        lqr_objective=lqr_objective,
        lqr_costate=lqr_costate,
    )


# Whole modules in the slow tier (`make test-fast` skips them; `make test` runs everything):
# Dask clusters, subprocesses, fuzzing, figures, and the many-robot Pinocchio cross-checks.
# Measured with `pytest --durations=0`: together about three quarters of the suite's time.
SLOW_MODULES = {
    "tests/cli/test_cli.py",
    "tests/hardening/test_cli_and_files.py",
    "tests/hardening/test_fuzz_config.py",
    "tests/hardening/test_fuzz_problem.py",
    "tests/hardening/test_input_classes.py",
    "tests/hardening/test_resources.py",
    "tests/hardening/test_security.py",
    "tests/io/test_report_chromium.py",
    "tests/io/test_results.py",
    "tests/models/test_pinocchio_oracle.py",
    "tests/models/test_signatures.py",
    "tests/models/test_simulation.py",
    "tests/models/test_symbolic.py",
    "tests/models/test_urdf.py",
    "tests/planning/test_seed_acceptance.py",
    "tests/plotting/test_animation.py",
    "tests/plotting/test_trajectory.py",
    "tests/refinement/test_plots.py",
    "tests/sweep/test_cluster.py",
    "tests/sweep/test_local.py",
    "tests/sweep/test_outputs.py",
}


def pytest_collection_modifyitems(config, items) -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    for item in items:
        if Path(item.path).resolve().relative_to(root).as_posix() in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
