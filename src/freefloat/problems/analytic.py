"""Garg et al.'s analytic problem with a closed-form state, control and costate."""

from __future__ import annotations

import math

import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem

_RATE = 2.5  # the 5/2 of the dynamics
SOURCE = "Garg, Patterson, Hager, Rao, Benson, Huntington, Automatica 46(11), 2010 (closed form)"


def garg() -> Problem:
    r"""Garg et al.'s problem with known costate.

    .. math::

        \min -y(2), \quad \dot y = \tfrac52(-y + y u - u^2), \quad y(0) = 1, \quad t \in [0, 2].

    The continuous problem needs no bounds, but the discrete NLP does: without them IPOPT finds
    spurious discrete solutions with ``y`` and ``u`` growing without bound (the collocation
    equations admit them though the ODE does not). ``0 <= y <= 2`` and ``-2 <= u <= 2`` are
    inactive at the optimum (``y*`` decreases from 1 to 0.009, ``u* = y*/2``).

    Returns
    -------
    Problem
        Guess: ``y`` linear from 1 to 0, ``u = 0``. Reference: :data:`GARG_COST`.
    """
    phase = Phase(
        "main",
        states=[State("y", bounds=(0.0, 2.0), initial=1.0)],
        controls=[Control("u", bounds=(-2.0, 2.0))],
        dynamics=lambda t, x, u, p: _RATE * (-x[0] + x[0] * u[0] - u[0] ** 2),
        mayer=lambda t0, x0, tf, xf, p: -xf[0],
        t0=0.0,
        tf=2.0,
        guess=Guess(time=[0.0, 2.0], states=[[1.0], [0.0]], controls=[[0.0], [0.0]]),
    )
    return Problem(phase, name="garg")


GARG_COST = -4.0 / (1.0 + 3.0 * math.exp(5.0))
"""``J* = -y*(2) = -4 / (1 + 3 e^5) = -0.00896379680...``."""


def garg_solution(t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Optimal state, control and costate of :func:`garg` at times ``t``.

    With ``H = lambda (5/2)(-y + y u - u^2)``, ``H_u = 0`` gives ``u* = y*/2``; then
    ``y' = (5/2)(-y + y^2/4)`` gives ``y* = 4 / (1 + 3 e^{5t/2})``. The costate solves
    ``lambda' = -H_y = (5/2) lambda (1 - u*)`` with ``lambda(2) = -1`` (the derivative of the
    Mayer term ``-y(2)``), whose solution is

    .. math::

        \lambda^*(t) = -\frac{e^{5(2 - t)/2} (1 + 3 e^{5t/2})^2}{(1 + 3 e^5)^2}.

    Returns
    -------
    y, u, lam : ndarray, each of shape ``(len(t),)``
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    grow = np.exp(_RATE * t)
    y = 4.0 / (1.0 + 3.0 * grow)
    lam = -np.exp(_RATE * (2.0 - t)) * (1.0 + 3.0 * grow) ** 2 / (1.0 + 3.0 * math.exp(5.0)) ** 2
    return y, 0.5 * y, lam


SPECS = (
    ReferenceProblem(
        name="garg",
        title="Garg et al.'s analytic problem (known costate)",
        build=garg,
        reference=GARG_COST,
        source=SOURCE,
        kind="smooth",
        fixed_mesh=Mesh.uniform(4, 10),
        fixed_mesh_rtol=1e-7,
        notes="Analytic solution: the discretisation error of 4 intervals of 10 points is below "
        "1e-13 (LGR measured 3e-14). The bound is set by IPOPT, not the mesh: tol = 1e-8 "
        "controls errors of order-one quantities, and J* = -y(2) = -0.009 is small, so the "
        "relative error of a converged NLP can reach ~1e-8 (LG on the same mesh: 1.4e-8).",
    ),
)
