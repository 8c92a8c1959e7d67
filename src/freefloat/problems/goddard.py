"""The Goddard rocket, COPS 3.0 version (Dolan, Moré, Munson 2004, problem 10)."""

from __future__ import annotations

import math

import casadi as ca

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem


def goddard(
    h_c: float = 500.0, v_c: float = 620.0, m_c: float = 0.6, thrust_max: float = 3.5
) -> Problem:
    r"""Maximum altitude of a vertically ascending rocket with drag (COPS 3.0, problem 10).

    .. math::

        \max h(t_f), \quad \dot h = v,\; \dot v = (T - D)/m - g,\; \dot m = -T/c, \\
        D = D_c v^2 \exp(-h_c (h - h_0)/h_0),\; g = g_0 (h_0/h)^2,\;
        c = \tfrac12\sqrt{g_0 h_0},\; D_c = \tfrac12 v_c m_0 / g_0,

    with ``h0 = m0 = g0 = 1``, ``0 <= T <= 3.5``, ``h(0) = 1, v(0) = 0, m(0) = 1``,
    ``m(t_f) = m_c m_0 = 0.6``, ``h >= 1``, ``v >= 0``, ``t_f`` free. Written as
    ``min -h(t_f)``, so freefloat's objective is ``-h(t_f)``.

    Mind the ``- h0`` in the drag exponent: PSOPT's and PROPT's "Goddard" write
    ``exp(-h_c h / h_0)`` and have the optimum 1.025341, another problem.

    Bounds added for the NLP: ``h <= 1.1``, ``v <= 1``, ``0.01 <= t_f <= 1`` (inactive) and
    ``m_c m_0 <= m <= m_0`` (implied by ``m' <= 0`` and ``m(t_f) = m_c m_0``).

    Parameters
    ----------
    h_c, v_c : float
        Drag constants (COPS: 500 and 620).
    m_c : float
        Final mass as a fraction of the initial mass (COPS: 0.6).
    thrust_max : float
        Largest thrust (COPS: 3.5).

    Returns
    -------
    Problem
        Guess after COPS: ``h = 1``, ``v = s (1 - s)`` in normalised time ``s``, ``m`` linear
        from 1 to 0.6, ``T = T_max / 2``, ``t_f = 0.2`` (close to the optimum 0.19886), given at
        five points. Reference for the defaults: ``-1.012837``.
    """
    h0 = m0 = g0 = 1.0
    c = 0.5 * math.sqrt(g0 * h0)
    d_c = 0.5 * v_c * m0 / g0

    def dynamics(t, x, u, p):
        h, v, m = x[0], x[1], x[2]
        drag = d_c * v**2 * ca.exp(-h_c * (h - h0) / h0)
        gravity = g0 * (h0 / h) ** 2
        return ca.vertcat(v, (u[0] - drag) / m - gravity, -u[0] / c)

    tf_guess = 0.2
    s = [0.0, 0.25, 0.5, 0.75, 1.0]
    phase = Phase(
        "main",
        states=[
            State("h", bounds=(h0, 1.1), initial=h0),
            State("v", bounds=(0.0, 1.0), initial=0.0),
            State("m", bounds=(m_c * m0, m0), initial=m0, final=m_c * m0),
        ],
        controls=[Control("T", bounds=(0.0, thrust_max))],
        dynamics=dynamics,
        mayer=lambda t0, x0, tf, xf, p: -xf[0],
        t0=0.0,
        tf=(0.01, 1.0),
        guess=Guess(
            time=[tf_guess * v for v in s],
            states=[[h0, v * (1.0 - v), m0 + (m_c * m0 - m0) * v] for v in s],
            controls=[[0.5 * thrust_max]] * len(s),
        ),
    )
    return Problem(phase, name="goddard")


SPECS = (
    ReferenceProblem(
        name="goddard",
        title="Goddard rocket, COPS 3.0 version (max h(t_f))",
        build=goddard,
        reference=-1.012837,
        source="Dolan, Moré, Munson, COPS 3.0 (ANL/MCS-TM-246, 2004), problem 10: "
        "h(t_f) = 1.01283 (problem-library.md: 1.012837)",
        kind="singular",
        fixed_mesh=Mesh.uniform(40, 4),
        fixed_mesh_rtol=5e-7,
        notes="Singular arc; the objective converges fast even though the thrust does not. "
        "Measured on 10/20/40/80 intervals of 4 points: 2.5e-6, 4.0e-7, 1.5e-7, 9.1e-8; fine "
        "meshes converge to h(t_f) = 1.0128369, 9e-8 from the 7-digit reference, whose own "
        "rounding is 4.9e-7, the bound.",
    ),
)
