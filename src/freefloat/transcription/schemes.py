"""Collocation schemes: which points a transcription collocates at, and the constraints that
only a scheme has.

A scheme is a frozen strategy object passed to :func:`freefloat.solve`; swapping Radau for
Gauss is a one-argument change (as in CasADi Opti / rockit). Everything that differs between
schemes is a method here (which support points an interval owns, which are nodes, the
scheme's own constraint blocks), so the rest of the package never asks which scheme it has.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.collocation import PointSet, gauss_points, radau_points
from freefloat.transcription.blocks import (
    CONTROL_CONTINUITY,
    END_COSTATE,
    END_STATE,
    ZERO,
    ConstraintBlock,
    NodeTerms,
    PhaseSymbols,
    RowMap,
    labelled,
    sparse_dm,
)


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

    def owned(self, support: np.ndarray) -> np.ndarray:
        """The entries of an interval's support (``N + 1`` points, in order) that are its own
        state points: all but ``+1``, which is the next interval's first point."""
        return support[:-1]

    def at_nodes(self, support: np.ndarray) -> np.ndarray:
        """The entries of an interval's support that are its collocation nodes (the LGR
        points: all but ``+1``)."""
        return support[:-1]

    def constraint_blocks(self, symbols: PhaseSymbols) -> tuple[ConstraintBlock, ...]:
        """The blocks only this scheme adds after the defects: control continuity, if asked."""
        disc, nu = symbols.disc, len(symbols.control_names)
        if not (self.control_continuity and nu and disc.n_intervals > 1):
            return ()
        rows = ca.vec(ca.mtimes(symbols.u_hat, sparse_dm(disc.control_extrapolation.T)))
        n_rows = nu * (disc.n_intervals - 1)
        labels = labelled("continuity of control", symbols.control_names)
        return (
            ConstraintBlock(
                name=CONTROL_CONTINUITY,
                lower=np.zeros(n_rows),
                upper=np.zeros(n_rows),
                row_map=RowMap(labels, "junction"),
                # A condition between intervals that the next mesh moves: start it afresh.
                transfer=ZERO,
                linear=rows,
            ),
        )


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

    def owned(self, support: np.ndarray) -> np.ndarray:
        """The entries of an interval's support (``-1`` and the LG points) that are its own
        state points: all (its end, reached by quadrature, is the next interval's ``-1``)."""
        return support

    def at_nodes(self, support: np.ndarray) -> np.ndarray:
        """The entries of an interval's support that are its collocation nodes (the LG
        points: all but ``-1``)."""
        return support[1:]

    def constraint_blocks(self, symbols: PhaseSymbols) -> tuple[ConstraintBlock, ...]:
        """The blocks only this scheme adds after the defects: each interval's end state by
        quadrature, ``x_end = x_start + (tf - t0) sum_i w_i h_k f_i``, scaled like the
        defects."""
        disc, nx = symbols.disc, symbols.n_states
        n_intervals = disc.n_intervals
        increments = (
            ca.mtimes(symbols.xdot, sparse_dm(disc.quadrature.T))
            * symbols.duration
            * ca.repmat(symbols.inv_state_scale, 1, n_intervals)
        )
        x_hat = symbols.x_hat
        span = ca.vec(x_hat[:, disc.interval_end.tolist()] - x_hat[:, disc.interval_start.tolist()])
        labels = labelled("end-point quadrature of state", symbols.state_names)
        q = disc.quadrature.tocoo()  # (interval k, node j, w_j h_j)
        state = np.arange(nx)
        terms = NodeTerms(
            rows=(q.row[:, None] * nx + state).ravel(),
            columns=(q.col[:, None] * symbols.n_outputs + state).ravel(),
            values=np.repeat(-np.asarray(q.data, dtype=float), nx),
        )
        return (
            ConstraintBlock(
                name=END_STATE,
                lower=np.zeros(nx * n_intervals),
                upper=np.zeros(nx * n_intervals),
                row_map=RowMap(labels, "interval"),
                transfer=END_COSTATE,
                linear=span,
                nonlinear=-ca.vec(increments),
                node_terms=terms,
            ),
        )


Scheme = Radau | Gauss


def as_scheme(value: Scheme | None) -> Scheme:
    """``value``, or the default :class:`Radau` for None; anything else is our error."""
    scheme = Radau() if value is None else value
    if not isinstance(scheme, Radau | Gauss):
        raise ProblemDefinitionError(
            describe(
                "scheme",
                "freefloat.Radau() or freefloat.Gauss()",
                repr(scheme),
                "pass a scheme object, e.g. scheme=ff.Gauss().",
            )
        )
    return scheme
