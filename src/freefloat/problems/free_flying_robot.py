"""Sakawa's free-flying robot (Betts 2010 ex. 6.13; GPOPS-II freeFlyingRobot)."""

from __future__ import annotations

import math

import casadi as ca

from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, PathConstraint, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem


def free_flying_robot(alpha: float = 0.2, beta: float = 0.2, tf: float = 12.0) -> Problem:
    r"""Minimum-fuel manoeuvre of a planar robot with two pairs of thrusters.

    .. math::

        \min \int_0^{t_f} (u_1 + u_2 + u_3 + u_4)\,dt, \\
        \dot x = v_x,\; \dot y = v_y,\; \dot\theta = \omega,\;
        \dot v_x = (u_1 - u_2 + u_3 - u_4)\cos\theta,\;
        \dot v_y = (u_1 - u_2 + u_3 - u_4)\sin\theta,\;
        \dot\omega = \alpha(u_1 - u_2) - \beta(u_3 - u_4), \\
        u_i \ge 0,\; u_1 + u_2 \le 1,\; u_3 + u_4 \le 1,

    from ``(x, y, theta, v_x, v_y, omega) = (-10, -10, pi/2, 0, 0, 0)`` to all zero at
    ``t_f = 12``. The pair sums are path constraints, as in Betts' statement.

    Bounds: ``0 <= u_i <= 1`` (Betts writes ``u_i <= 1000``; with ``u_i >= 0`` and the pair
    constraints ``u_i <= 1`` is implied, and the tight bound gives the automatic scaling a
    sensible range). State bounds added for the NLP, inactive at the optimum:
    ``|x|, |y| <= 10``, ``|theta| <= pi``, ``|v_x|, |v_y| <= 2``, ``|omega| <= 1``.

    Parameters
    ----------
    alpha, beta : float
        Lever arms of the two thruster pairs (0.2 in Sakawa's and Betts' versions).
    tf : float
        Fixed final time.

    Returns
    -------
    Problem
        Guess: states linear between the two end points, ``u_i = 0.5``. Reference for the
        defaults: 7.910154646 (Betts).
    """
    start = [-10.0, -10.0, math.pi / 2, 0.0, 0.0, 0.0]
    bounds = [(-10.0, 10.0), (-10.0, 10.0), (-math.pi, math.pi), (-2.0, 2.0), (-2.0, 2.0)]
    bounds.append((-1.0, 1.0))
    names = ["x", "y", "theta", "vx", "vy", "omega"]
    states = [
        State(n, bounds=b, initial=s, final=0.0)
        for n, b, s in zip(names, bounds, start, strict=True)
    ]

    def dynamics(t, x, u, p):
        thrust = u[0] - u[1] + u[2] - u[3]
        return ca.vertcat(
            x[3],
            x[4],
            x[5],
            thrust * ca.cos(x[2]),
            thrust * ca.sin(x[2]),
            alpha * (u[0] - u[1]) - beta * (u[2] - u[3]),
        )

    phase = Phase(
        "main",
        states=states,
        controls=[Control(f"u{i}", bounds=(0.0, 1.0)) for i in range(1, 5)],
        dynamics=dynamics,
        path_constraints=[
            PathConstraint("pair_12", lambda t, x, u, p: u[0] + u[1], (-math.inf, 1.0)),
            PathConstraint("pair_34", lambda t, x, u, p: u[2] + u[3], (-math.inf, 1.0)),
        ],
        lagrange=lambda t, x, u, p: u[0] + u[1] + u[2] + u[3],
        t0=0.0,
        tf=float(tf),
        guess=Guess(time=[0.0, tf], states=[start, [0.0] * 6], controls=[[0.5] * 4, [0.5] * 4]),
    )
    return Problem(phase, name="free_flying_robot")


SPECS = (
    ReferenceProblem(
        name="free_flying_robot",
        title="Free-flying robot (Sakawa; Betts ex. 6.13)",
        build=free_flying_robot,
        reference=7.910154646,
        source="Betts, Practical Methods for Optimal Control (2010), ex. 6.13 (SOS); "
        "GPOPS-II reports 7.9101902",
        kind="bang-bang",
        fixed_mesh=Mesh.uniform(40, 4),
        fixed_mesh_rtol=3e-4,
        notes="Bang-bang with several switches: O(h) at best on a fixed mesh. Measured on "
        "20/40/80/160 intervals of 4 points: 2.8e-4, 1.2e-4, 1.0e-5, 3.6e-6; the fine meshes "
        "land between Betts' 7.910154646 and GPOPS-II's 7.9101902 (4.5e-6 apart). Bound: 2.5x "
        "the measured 1.2e-4.",
    ),
)
