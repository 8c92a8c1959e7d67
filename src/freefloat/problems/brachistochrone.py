"""The brachistochrone: minimum time along a curve under gravity, with its cycloid solution."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem


def brachistochrone(g: float = 9.81, xf: float = 2.0, yf: float = 2.0) -> Problem:
    r"""The brachistochrone with ``y`` pointing down.

    .. math::

        \min t_f, \quad \dot x = v \sin\theta,\; \dot y = v \cos\theta,\; \dot v = g\cos\theta,
        \quad (x, y, v)(0) = 0,\; (x, y)(t_f) = (x_f, y_f),\; 0 \le \theta \le \pi.

    Bounds the continuous problem does not need but the NLP benefits from:
    ``0 <= x <= 10 x_f``, ``0 <= y <= 10 y_f``, ``0 <= v <= 10 sqrt(2 g y_f)``,
    ``0.01 <= t_f <= 10``; none is active at the optimum.

    Parameters
    ----------
    g : float
        Gravity (9.81 in GPOPS-II's and PSOPT's versions; 9.8 in some others).
    xf, yf : float
        End point, ``xf / yf`` not too large (the cycloid must reach it before its bottom,
        i.e. ``xf / yf < pi / 2``, for the bounds on ``theta`` to be inactive).

    Returns
    -------
    Problem
        Guess: straight line to the end point at the speed of free fall, ``theta = pi/4``,
        ``t_f = 1``. Reference: :func:`brachistochrone_time` (0.8243386694 for g = 9.81).
    """
    vmax = 10.0 * math.sqrt(2.0 * g * yf)
    phase = Phase(
        "main",
        states=[
            State("x", bounds=(0.0, 10.0 * xf), initial=0.0, final=xf),
            State("y", bounds=(0.0, 10.0 * yf), initial=0.0, final=yf),
            State("v", bounds=(0.0, vmax), initial=0.0),
        ],
        controls=[Control("theta", bounds=(0.0, math.pi))],
        dynamics=lambda t, x, u, p: ca.vertcat(
            x[2] * ca.sin(u[0]), x[2] * ca.cos(u[0]), g * ca.cos(u[0])
        ),
        mayer=lambda t0, x0, tf, xf_, p: tf,
        t0=0.0,
        tf=(0.01, 10.0),
        guess=Guess(
            time=[0.0, 1.0],
            states=[[0.0, 0.0, 0.0], [xf, yf, math.sqrt(2.0 * g * yf)]],
            controls=[[math.pi / 4], [math.pi / 4]],
        ),
    )
    return Problem(phase, name="brachistochrone")


def _cycloid_angle(xf: float, yf: float) -> float:
    """The cycloid parameter ``phi_f`` at the end point: root of ``(phi - sin phi)/(1 - cos phi)``.

    The ratio grows monotonically from 0 to infinity on ``(0, 2 pi)``, so bisection is safe.
    """
    target = xf / yf
    lo, hi = 1e-9, 2.0 * math.pi - 1e-9
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (mid - math.sin(mid)) / (1.0 - math.cos(mid)) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def brachistochrone_time(g: float = 9.81, xf: float = 2.0, yf: float = 2.0) -> float:
    """Minimum time of the cycloid ``x = R(phi - sin phi), y = R(1 - cos phi)`` through the end.

    ``t_f = phi_f sqrt(R/g)`` with ``R = yf / (1 - cos phi_f)``.

    Returns
    -------
    float
        0.8243386694 for ``g = 9.81`` and end point ``(2, 2)``; 0.8247591432 for ``g = 9.8``.
    """
    phi = _cycloid_angle(xf, yf)
    radius = yf / (1.0 - math.cos(phi))
    return phi * math.sqrt(radius / g)


def brachistochrone_solution(
    t: np.ndarray | float, g: float = 9.81, xf: float = 2.0, yf: float = 2.0
) -> tuple[np.ndarray, np.ndarray]:
    """States ``(x, y, v)`` and control ``theta`` of the optimal cycloid at times ``t``.

    The cycloid parameter grows linearly, ``phi = t sqrt(g/R)``, the speed is
    ``v = sqrt(2 g y)`` and the path angle from the downward vertical is ``theta = phi / 2``.

    Returns
    -------
    states : ndarray, shape (len(t), 3)
    theta : ndarray, shape (len(t),)
    """
    phi_f = _cycloid_angle(xf, yf)
    radius = yf / (1.0 - math.cos(phi_f))
    phi = np.atleast_1d(np.asarray(t, dtype=float)) * math.sqrt(g / radius)
    x = radius * (phi - np.sin(phi))
    y = radius * (1.0 - np.cos(phi))
    v = np.sqrt(2.0 * g * y)
    return np.stack([x, y, v], axis=1), 0.5 * phi


SPECS = (
    ReferenceProblem(
        name="brachistochrone",
        title="Brachistochrone, g = 9.81, end point (2, 2)",
        build=brachistochrone,
        reference=brachistochrone_time(),
        source="cycloid, closed form (Bernoulli 1697); GPOPS-II, PSOPT example",
        kind="smooth",
        fixed_mesh=Mesh.uniform(2, 8),
        fixed_mesh_rtol=1e-9,
        notes="Analytic solution (theta linear in t): spectral convergence in the degree; two "
        "intervals of 8 points give 6e-12 (LGR) and 2e-11 (LG). The bound 1e-9 leaves room for "
        "IPOPT's tol = 1e-8 termination.",
    ),
)
