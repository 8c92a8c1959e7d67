"""Rao and Mease's hyper-sensitive problem, in its three published versions, and its closed form."""

from __future__ import annotations

import math

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._meshes import graded_mesh
from freefloat.problems._spec import ReferenceProblem

SOURCE = (
    "Rao & Mease, Int. J. Numer. Meth. Eng. 47 (2000); Betts 2010 ex. 4.4; closed form for large "
    "t_f (problem-library.md), exact to about exp(-t_f)"
)


def hyper_sensitive(tf: float = 10000.0, x0: float = 1.0, xf: float = 1.5) -> Problem:
    r"""The hyper-sensitive problem.

    .. math::

        \min \tfrac12 \int_0^{t_f} (x^2 + u^2)\,dt, \quad \dot x = -x^3 + u,
        \quad x(0) = x_0,\; x(t_f) = x_f,\; |x|, |u| \le 50.

    The solution has boundary layers of width ``O(1)`` at both ends and ``x, u ~ 0`` in between,
    so a good mesh has short intervals near both ends and long ones in the middle.

    Parameters
    ----------
    tf : float
        Final time. The published versions are ``(tf, x0, xf) = (10000, 1, 1.5)`` (Rao & Mease;
        GPOPS-II), ``(1000, 1, 1)`` and ``(50, 1.5, 1)``.
    x0, xf : float
        Boundary values of the state.

    Returns
    -------
    Problem
        Guess: ``x`` linear from ``x0`` to ``xf``, ``u = 0``. Reference value:
        :func:`hyper_sensitive_cost` (3.3620569049 for the default version).
    """
    phase = Phase(
        "main",
        states=[State("x", bounds=(-50.0, 50.0), initial=x0, final=xf)],
        controls=[Control("u", bounds=(-50.0, 50.0))],
        dynamics=lambda t, x, u, p: -(x**3) + u,
        lagrange=lambda t, x, u, p: 0.5 * (x**2 + u**2),
        t0=0.0,
        tf=float(tf),
        guess=Guess(time=[0.0, tf], states=[[x0], [xf]], controls=[[0.0], [0.0]]),
    )
    return Problem(phase, name="hyper_sensitive")


def _layer(a: float) -> float:
    """``F(a) = 1/4 [a^2 sqrt(1 + a^4) + asinh(a^2)]``: the cost of a boundary layer from ``a``."""
    return 0.25 * (a * a * math.sqrt(1.0 + a**4) + math.asinh(a * a))


def hyper_sensitive_cost(x0: float = 1.0, xf: float = 1.5) -> float:
    """Optimal cost for large ``t_f``: ``F(x0) - x0^4/4 + F(xf) + xf^4/4``.

    For ``t_f -> inf`` the solution is two independent boundary layers on the stable and the
    unstable manifold of the origin, on which ``u = x^3 -/+ x sqrt(1 + x^4)``; integrating the
    running cost along them gives the formula. It is exact up to terms of order ``exp(-t_f)``.

    Parameters
    ----------
    x0, xf : float
        Boundary values of the state.

    Returns
    -------
    float
        3.3620569049 for ``(1, 1.5)``, 1.1477935747 for ``(1, 1)``, 1.3308069049 for
        ``(1.5, 1)``.
    """
    return _layer(x0) - x0**4 / 4.0 + _layer(xf) + xf**4 / 4.0


def _spec(name: str, tf: float, x0: float, xf: float, mesh: Mesh, rtol: float, notes: str):
    return ReferenceProblem(
        name=name,
        title=f"Hyper-sensitive, t_f = {tf:g}, x: {x0:g} -> {xf:g}",
        build=lambda: hyper_sensitive(tf, x0, xf),
        reference=hyper_sensitive_cost(x0, xf),
        source=SOURCE,
        kind="smooth",
        fixed_mesh=mesh,
        fixed_mesh_rtol=rtol,
        notes=notes,
    )


_MESH_NOTE = (
    "Geometric grading from both ends, graded_mesh(0.25 / t_f, 2.0, 10): first interval 0.25 "
    "time units, widths doubling towards the middle, 10 points each. The steepest layer is the "
    "end one at x = 1.5 (linearised rate 6.6, time constant 0.15); the long middle intervals only "
    "see x = u = 0. Measured |J - J*|/|J*|: 1.4e-12, 3.6e-13, 4.8e-15 (t_f = 10000, 1000, 50); a "
    "first width of 0.5 gives 4.5e-9 and 0.7 gives 1.2e-7 at t_f = 10000. The bound 1e-9 leaves "
    "room for IPOPT's tol = 1e-8 termination."
)

SPECS = tuple(
    _spec(f"hyper_sensitive_{tf:g}", tf, x0, xf, graded_mesh(0.25 / tf, 2.0, 10), 1e-9, _MESH_NOTE)
    for tf, x0, xf in ((10000.0, 1.0, 1.5), (1000.0, 1.0, 1.0), (50.0, 1.5, 1.0))
)
