"""Collocation schemes: which points a transcription collocates at.

A scheme is a frozen strategy object passed to :func:`freefloat.solve`; swapping Radau for
Gauss is a one-argument change (as in CasADi Opti / rockit).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.collocation import PointSet, gauss_points, radau_points


@dataclass(frozen=True)
class Radau:
    """Multi-interval Legendre-Gauss-Radau collocation (the paper's §3; GPOPS-II).

    In each interval the state is a polynomial of degree ``N`` through the ``N`` LGR points
    (``tau = -1`` included) and ``tau = +1``; the dynamics are collocated at the LGR points, where
    the control is defined. The ``+1`` point of an interval is the first LGR point of the next,
    which makes the state continuous.

    Parameters
    ----------
    control_continuity : bool
        Also require the control polynomial of each interval, extrapolated to its end, to equal
        the control at the first point of the next interval (the condition written in the paper).
        Off by default, as in GPOPS-II: it over-constrains bang-bang solutions.

    References
    ----------
    Garg, Patterson, Hager, Rao, Benson, Huntington, "A unified framework for the numerical
    solution of optimal control problems using pseudospectral methods", Automatica 46(11), 2010.
    """

    control_continuity: bool = False
    kind: ClassVar[str] = "radau"

    def __post_init__(self) -> None:
        # A string such as "no" is truthy: it would switch the condition on.
        if not isinstance(self.control_continuity, bool | np.bool_):
            raise ProblemDefinitionError(
                describe(
                    "Radau: control_continuity",
                    "True or False",
                    self.control_continuity,
                    "e.g. Radau(control_continuity=True).",
                )
            )

    def points(self, n: int) -> PointSet:
        """The LGR point set with ``n`` collocation points."""
        return radau_points(n)


@dataclass(frozen=True)
class Gauss:
    """Legendre-Gauss collocation, the Gauss pseudospectral method (the paper's GPM baseline).

    The state is a polynomial through ``tau = -1`` and the ``N`` LG points; the dynamics are
    collocated at the LG points, and the state at ``tau = +1`` is given by Gauss quadrature of
    the dynamics.

    References
    ----------
    Benson, Huntington, Thorvaldsen, Rao, "Direct trajectory optimization and costate estimation
    via an orthogonal collocation method", JGCD 29(6), 2006.
    """

    kind: ClassVar[str] = "gauss"

    def points(self, n: int) -> PointSet:
        """The LG point set with ``n`` collocation points."""
        return gauss_points(n)


Scheme = Radau | Gauss
