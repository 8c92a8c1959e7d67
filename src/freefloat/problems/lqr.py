"""A scalar linear-quadratic regulator with free end state and its closed-form solution."""

from __future__ import annotations

import math

import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem


def lqr(T: float = 1.0, x0: float = 1.0) -> Problem:
    r"""Scalar LQR with free end state.

    .. math::

        \min \tfrac12 \int_0^T (x^2 + u^2)\,dt, \quad \dot x = u, \quad x(0) = x_0.

    A convex quadratic program once discretised: no bounds are needed.

    Parameters
    ----------
    T : float
        Horizon.
    x0 : float
        Initial state.

    Returns
    -------
    Problem
        Guess: ``x = x0``, ``u = 0``. Reference: :func:`lqr_cost`.
    """
    phase = Phase(
        "main",
        states=[State("x", initial=x0)],
        controls=[Control("u")],
        dynamics=lambda t, x, u, p: u[0],
        lagrange=lambda t, x, u, p: 0.5 * (x[0] ** 2 + u[0] ** 2),
        t0=0.0,
        tf=float(T),
        guess=Guess(time=[0.0, T], states=[[x0], [x0]], controls=[[0.0], [0.0]]),
    )
    return Problem(phase, name="lqr")


def lqr_cost(T: float = 1.0, x0: float = 1.0) -> float:
    """``J* = x0^2 tanh(T) / 2``."""
    return 0.5 * x0 * x0 * math.tanh(T)


def lqr_solution(
    t: np.ndarray | float, T: float = 1.0, x0: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Optimal state, control and costate of :func:`lqr` at times ``t``.

    ``x* = x0 cosh(T - t)/cosh T``, ``lambda* = x0 sinh(T - t)/cosh T`` (from ``lambda' = -x``,
    ``lambda(T) = 0``) and ``u* = -lambda*``.

    Returns
    -------
    x, u, lam : ndarray, each of shape ``(len(t),)``
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    x = x0 * np.cosh(T - t) / math.cosh(T)
    lam = x0 * np.sinh(T - t) / math.cosh(T)
    return x, -lam, lam


SPECS = (
    ReferenceProblem(
        name="lqr",
        title="Scalar LQR, free end state, T = 1, x0 = 1",
        build=lqr,
        reference=lqr_cost(),
        source="closed form (Riccati): J* = x0^2 tanh(T)/2",
        kind="smooth",
        fixed_mesh=Mesh.uniform(2, 8),
        fixed_mesh_rtol=1e-12,
        notes="Hyperbolic-function solution, spectral in the degree (2 intervals of 8 points: "
        "1e-15); the NLP is a convex QP that IPOPT solves in one Newton step, so the objective is "
        "exact to rounding.",
    ),
)
