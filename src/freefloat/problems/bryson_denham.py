"""Bryson and Denham's double integrator with a state bound, and its cost for every bound."""

from __future__ import annotations

import casadi as ca

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem


def bryson_denham(l: float = 1.0 / 9.0) -> Problem:
    r"""Bryson-Denham problem (Bryson & Ho, *Applied Optimal Control*, 1975, §3.11).

    .. math::

        \min \tfrac12 \int_0^1 u^2\,dt, \quad \dot x = v,\; \dot v = u,
        \quad x(0) = x(1) = 0,\; v(0) = 1,\; v(1) = -1,\; x \le \ell.

    The bound ``x <= l`` is a second-order state constraint: for ``l < 1/6`` it is active on
    ``[3l, 1 - 3l]`` and the control has kinks at the junctions. Bounds added for the NLP:
    ``x >= 0`` is no restriction (the optimum never goes below 0), ``|v| <= 10``,
    ``|u| <= 50`` (``|u*| <= 2/(3l)``, which is 6 for ``l = 1/9``), so ``l >= 1/75`` keeps them
    inactive.

    Parameters
    ----------
    l : float
        The bound on ``x``, ``> 0``.

    Returns
    -------
    Problem
        Guess: ``x = 0``, ``v`` linear from 1 to -1, ``u = -2``. Reference:
        :func:`bryson_denham_cost`.
    """
    phase = Phase(
        "main",
        states=[
            State("x", bounds=(0.0, l), initial=0.0, final=0.0),
            State("v", bounds=(-10.0, 10.0), initial=1.0, final=-1.0),
        ],
        controls=[Control("u", bounds=(-50.0, 50.0))],
        dynamics=lambda t, x, u, p: ca.vertcat(x[1], u[0]),
        lagrange=lambda t, x, u, p: 0.5 * u[0] ** 2,
        t0=0.0,
        tf=1.0,
        guess=Guess(time=[0.0, 1.0], states=[[0.0, 1.0], [0.0, -1.0]], controls=[[-2.0], [-2.0]]),
    )
    return Problem(phase, name="bryson_denham")


def bryson_denham_cost(l: float = 1.0 / 9.0) -> float:
    """Optimal cost of :func:`bryson_denham` for any bound ``l > 0``.

    * ``l >= 1/4``: the bound is inactive, ``x = t - t^2``, ``J* = 2``;
    * ``1/6 <= l <= 1/4``: the bound is touched at ``t = 1/2`` only, ``J* = 96 l^2 - 48 l + 8``;
    * ``l <= 1/6``: a boundary arc on ``[3l, 1 - 3l]``, ``J* = 4/(9 l)``.

    The three pieces agree at ``l = 1/4`` (2) and ``l = 1/6`` (8/3).
    """
    if l <= 0:
        raise ValueError(f"bryson_denham_cost: l must be > 0, got {l!r}")
    if l >= 0.25:
        return 2.0
    if l >= 1.0 / 6.0:
        return 96.0 * l * l - 48.0 * l + 8.0
    return 4.0 / (9.0 * l)


SPECS = (
    ReferenceProblem(
        name="bryson_denham",
        title="Bryson-Denham, x <= 1/9",
        build=bryson_denham,
        reference=bryson_denham_cost(),
        source="Bryson & Ho, Applied Optimal Control (1975), §3.11: J* = 4/(9 l) = 4",
        kind="state-constrained",
        fixed_mesh=Mesh.uniform(25, 4),
        fixed_mesh_rtol=2e-5,
        notes="Uniform, with breakpoints deliberately not at the junctions 1/3 and 2/3 (30 "
        "intervals would put them there and give 2e-8: the solution is piecewise cubic). "
        "Measured on 10/25/50/100 intervals of 4 points: 8.7e-5, 6.1e-6, 9.0e-7, 6.1e-8 (about "
        "O(h^3): the control is continuous with kinks). Bound: 3x the measured 6.1e-6.",
    ),
)
