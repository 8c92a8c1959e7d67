"""The moon lander without mass (GPOPS-II's moonLander) and its bang-bang solution."""

from __future__ import annotations

import math

import casadi as ca

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem


def moon_lander(g: float = 1.5, u_max: float = 3.0, h0: float = 10.0, v0: float = -2.0) -> Problem:
    r"""Minimum-fuel soft landing of a point mass of constant mass.

    .. math::

        \min \int_0^{t_f} u\,dt, \quad \dot h = v,\; \dot v = -g + u,\; 0 \le u \le u_{max},
        \quad (h, v)(0) = (h_0, v_0),\; (h, v)(t_f) = (0, 0),\; t_f \text{ free}.

    Bounds added for the NLP (inactive at the optimum): ``0 <= h <= 20``, ``|v| <= 20``,
    ``0.1 <= t_f <= 20``.

    Parameters
    ----------
    g : float
        Gravity.
    u_max : float
        Largest thrust acceleration, ``> g``.
    h0, v0 : float
        Initial height (``<= 20``) and vertical speed.

    Returns
    -------
    Problem
        Guess: ``h`` and ``v`` linear to zero over ``t_f = 4``, ``u = u_max/2``. Reference:
        :func:`moon_lander_solution`.
    """
    phase = Phase(
        "main",
        states=[
            State("h", bounds=(0.0, 20.0), initial=h0, final=0.0),
            State("v", bounds=(-20.0, 20.0), initial=v0, final=0.0),
        ],
        controls=[Control("u", bounds=(0.0, u_max))],
        dynamics=lambda t, x, u, p: ca.vertcat(x[1], -g + u[0]),
        lagrange=lambda t, x, u, p: u[0],
        t0=0.0,
        tf=(0.1, 20.0),
        guess=Guess(
            time=[0.0, 4.0],
            states=[[h0, v0], [0.0, 0.0]],
            controls=[[0.5 * u_max], [0.5 * u_max]],
        ),
    )
    return Problem(phase, name="moon_lander")


def moon_lander_solution(
    g: float = 1.5, u_max: float = 3.0, h0: float = 10.0, v0: float = -2.0
) -> tuple[float, float, float]:
    """Optimal cost, final time and switch time of :func:`moon_lander`.

    Free fall (``u = 0``) until the switch, full thrust (``u = u_max``) after it. With
    ``a = u_max - g`` the braking deceleration, energy gives the speed at the switch,
    ``v_s^2 = (v0^2 + 2 g h0) a / u_max``; then ``t_s = (|v_s| + v0)/g``,
    ``t_f = t_s + |v_s|/a`` and ``J = u_max |v_s| / a``.

    Returns
    -------
    cost, tf, t_switch : float
        ``2 sqrt(17) = 8.2462112512``, ``(4 sqrt(17) - 4)/3 = 4.1641408342`` and
        ``1.4154037504`` for the default constants.
    """
    a = u_max - g
    vs = math.sqrt((v0 * v0 + 2.0 * g * h0) * a / u_max)
    t_switch = (vs + v0) / g
    burn = vs / a
    return u_max * burn, t_switch + burn, t_switch


SPECS = (
    ReferenceProblem(
        name="moon_lander",
        title="Moon lander (no mass), GPOPS-II moonLander",
        build=moon_lander,
        reference=moon_lander_solution()[0],
        source="closed form (bang-bang): J* = 2 sqrt(17); GPOPS-II moonLander example",
        kind="bang-bang",
        fixed_mesh=Mesh.uniform(20, 4),
        fixed_mesh_rtol=3e-5,
        notes="Bang-bang: the error of a fixed mesh depends on where the switch falls inside "
        "its interval and is erratic (15 to 320 intervals of 4 points: 2.9e-5 down to 6.8e-8, "
        "not monotone); 20 intervals of 4 points measured 1.4e-5. Bound: the 2.9e-5 envelope "
        "seen from 15 intervals up.",
    ),
)
