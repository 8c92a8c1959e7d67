"""Tumor anti-angiogenesis (Ledzewicz & Schättler; Betts 2010 ex. 6.17; GPOPS-II)."""

from __future__ import annotations

import casadi as ca

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.mesh import Mesh
from freefloat.ocp import Control, Guess, Phase, Problem, State
from freefloat.problems._spec import ReferenceProblem

SCALE = 1e4
"""Characteristic size of the tumour and vascular volumes ``p`` and ``q``."""


def tumor_anti_angiogenesis(
    amount: float = 15.0, u_max: float = 75.0, *, vascular: str = "gpops"
) -> Problem:
    r"""Minimum tumour volume after a limited amount of anti-angiogenic agent.

    .. math::

        \min p(t_f), \quad \dot p = -\xi p \ln(p/q),\;
        \dot q = q\,[b - (\mu + d p^{2/3} + G u)],\; \dot y = u, \\
        y(t_f) \le A,\; 0 \le u \le u_{max},\; t_f \in [0.1, 5],

    with ``xi = 0.084, b = 5.85, d = 0.00873, G = 0.15, mu = 0.02``,
    ``p_max = q_max = ((b - mu)/d)^{3/2}``, ``p(0) = p_max/2``, ``q(0) = q_max/4``,
    ``y(0) = 0``. This is the GPOPS-II / Betts form, optimum 7571.67. Writing
    ``q' = b p - (mu + d p^{2/3}) q - G u q`` instead (Hahnfeldt et al.'s vascular dynamics,
    ``vascular="hahnfeldt"``) gives another problem under the same name, with optimum 8458.15
    (problem-library.md; freefloat reaches 8458.142 on 200 intervals of degree 10 and is still
    rising slowly, so that value is consistent but not independently verified here).

    ``p`` and ``q`` are of order 1e4: the states carry ``scale=1e4`` so the NLP works with
    ``p/1e4`` and ``q/1e4`` while the objective stays in the original units. (The same problem
    written in scaled units, ``P = p/1e4``, has the optimum 0.757167.) Bounds for the NLP:
    ``0.01 <= p <= p_max``, ``0.01 <= q <= q_max`` (``ln(p/q)`` needs both positive),
    ``0 <= y <= A``.

    Parameters
    ----------
    amount : float
        ``A``, the total amount of agent.
    u_max : float
        Largest dose rate.
    vascular : {"gpops", "hahnfeldt"}
        Which vascular dynamics (see above); the registry's reference is for ``"gpops"``.

    Returns
    -------
    Problem
        Guess: ``p`` constant, ``q`` linear from ``q(0)`` up to ``p(0)``, ``y`` linear from 0 to
        ``A``, ``u = u_max/2``, ``t_f = 1``.

    Raises
    ------
    ProblemDefinitionError
        For an unknown ``vascular``.
    """
    if vascular not in ("gpops", "hahnfeldt"):
        raise ProblemDefinitionError(
            describe(
                "tumor_anti_angiogenesis: vascular",
                "'gpops' or 'hahnfeldt'",
                vascular,
                "use 'gpops' for the GPOPS-II / Betts version (7571.67).",
            )
        )
    xi, b, d, g_, mu = 0.084, 5.85, 0.00873, 0.15, 0.02
    p_max = q_max = ((b - mu) / d) ** 1.5
    p0, q0 = p_max / 2.0, q_max / 4.0

    def dynamics(t, x, u, p):
        pp, qq = x[0], x[1]
        loss = mu + d * pp ** (2.0 / 3.0) + g_ * u[0]
        qdot = qq * (b - loss) if vascular == "gpops" else b * pp - loss * qq
        return ca.vertcat(-xi * pp * ca.log(pp / qq), qdot, u[0])

    phase = Phase(
        "main",
        states=[
            State("p", bounds=(0.01, p_max), initial=p0, scale=SCALE),
            State("q", bounds=(0.01, q_max), initial=q0, scale=SCALE),
            State("y", bounds=(0.0, amount), initial=0.0),
        ],
        controls=[Control("u", bounds=(0.0, u_max))],
        dynamics=dynamics,
        mayer=lambda t0, x0, tf, xf, p: xf[0],
        t0=0.0,
        tf=(0.1, 5.0),
        guess=Guess(
            time=[0.0, 1.0],
            states=[[p0, q0, 0.0], [p0, p0, amount]],
            controls=[[0.5 * u_max], [0.5 * u_max]],
        ),
    )
    return Problem(phase, name="tumor_anti_angiogenesis")


TUMOR_COST = 7571.67
"""Optimal ``p(t_f)`` of :func:`tumor_anti_angiogenesis` (problem-library.md, verified)."""

SPECS = (
    ReferenceProblem(
        name="tumor_anti_angiogenesis",
        title="Tumor anti-angiogenesis (GPOPS-II / Betts form)",
        build=tumor_anti_angiogenesis,
        reference=TUMOR_COST,
        source="GPOPS-II tumorAntiAngiogenesis 7571.66986; Betts 2010 ex. 6.17 7571.6831; "
        "problem-library.md verified 7571.6700",
        kind="singular",
        fixed_mesh=Mesh.uniform(40, 8),
        fixed_mesh_rtol=2e-6,
        notes="Singular arc. Measured on 40x4/160x4/40x8/100x10 (intervals x points): 1.5e-5, "
        "7.2e-7, 6.6e-7, 2.8e-7; 6.6e-7 is also the rounding of the 6-digit reference 7571.67. "
        "Bound: 3x the measured 6.6e-7.",
    ),
)
