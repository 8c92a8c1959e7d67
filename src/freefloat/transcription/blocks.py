"""Named blocks of the constraint vector ``g``: the one description of its order.

Each phase's constraints are one list of :class:`ConstraintBlock`; :func:`place` gives every
block its rows, and the NLP's ``g`` is the concatenation of the placed blocks of all phases and
the linkages. Everything that reads ``g`` back (the derivative assembly, the diagnosis of a
failed solve, the costates, the warm start of the next mesh) walks the same list, so a new kind
of constraint is one more block, built in one place.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import scipy.sparse as sp

if TYPE_CHECKING:
    from freefloat.transcription.discretisation import Discretisation

DEFECTS = "defects"
END_STATE = "gauss_end_state"
CONTROL_CONTINUITY = "control_continuity"
PATH = "path"
TIME_ORDER = "time_order"
EVENTS = "events"
LINKAGE = "linkage"
BOUNDS_BETWEEN_NODES = "bounds_between_nodes"
"""Names (or name prefixes, as ``"linkage:<name>"``) of the blocks a transcription builds."""

ENTRIES = ("node", "interval", "junction", "row")
"""What one entry of a block is: a collocation node (its rows have a time), an interval, the
junction between two intervals, or a plain row (boundary terms)."""

COSTATE = "costate"
END_COSTATE = "end_costate"
DENSITY = "density"
KEEP = "keep"
ZERO = "zero"
TRANSFERS = (COSTATE, END_COSTATE, DENSITY, KEEP, ZERO)
"""How a block's multipliers move to a new mesh (:mod:`freefloat.refinement.warm_start`):

* ``"costate"``: per node, through the costate ``lambda``: ``-w_i (lambda_i + mu_k)`` (the
  collocation defects; ``mu_k`` is the ``"end_costate"`` block's multiplier, absent: 0);
* ``"end_costate"``: per interval, ``mu_k = -lambda`` at the interval's end;
* ``"density"``: per node, a density times the quadrature weight: the nearest old node's
  density times the new weight;
* ``"keep"``: mesh-independent, copied;
* ``"zero"``: restarted at zero.
"""


@dataclass(frozen=True)
class RowMap:
    """Which named quantity and which point each row of a block belongs to.

    Rows are entry-major: entry ``e`` (a node, an interval, ...) holds rows
    ``e * len(labels) + c`` for each component ``c``.

    Attributes
    ----------
    labels : tuple of str
        The constraint each component is, as a diagnosis names it, e.g.
        ``"defects of state 'x'"``.
    entries : str
        What an entry is, one of :data:`ENTRIES`.
    """

    labels: tuple[str, ...]
    entries: str

    def __post_init__(self) -> None:
        assert self.entries in ENTRIES, self.entries

    @property
    def n_components(self) -> int:
        """Rows per entry."""
        return len(self.labels)


@dataclass(frozen=True, eq=False)
class NodeTerms:
    """A nonlinear part made of node outputs: ``g[rows] = sum values * vec(r)[columns]``.

    ``vec(r)`` stacks the node outputs node after node (``n_outputs`` each, see
    :mod:`freefloat.transcription.derivatives`); ``rows`` count from the block's first row.
    """

    rows: np.ndarray
    columns: np.ndarray
    values: np.ndarray


@dataclass(frozen=True, eq=False)
class ConstraintBlock:
    """One named block of ``g``.

    Attributes
    ----------
    name : str
        ``"defects"``, ``"path"``, ``"linkage:<name>"``, ... (unique within a phase).
    lower, upper : ndarray
        Bounds of its rows.
    row_map : RowMap
        Labels and points of its rows (diagnosis, warm start).
    transfer : str
        How its multipliers move to a new mesh, one of :data:`TRANSFERS`.
    linear : casadi.MX or None
        Part linear in the scaled decision vector (its Jacobian is a constant).
    nonlinear : casadi.MX or None
        The rest; the block's rows are ``linear + nonlinear``.
    node_terms : NodeTerms or None
        How ``nonlinear`` is made of node outputs (the derivative assembly differentiates it
        per node); None for a boundary term, which is left to CasADi.
    rows : slice
        Its rows in ``g``, set by :func:`place`.
    """

    name: str
    lower: np.ndarray
    upper: np.ndarray
    row_map: RowMap
    transfer: str
    linear: ca.MX | None = None
    nonlinear: ca.MX | None = None
    node_terms: NodeTerms | None = None
    rows: slice = field(default_factory=lambda: slice(0, 0))

    def __post_init__(self) -> None:
        assert self.transfer in TRANSFERS, self.transfer
        assert self.linear is not None or self.nonlinear is not None, self.name

    @property
    def size(self) -> int:
        """Number of rows."""
        return int(np.size(self.lower))

    @property
    def n_entries(self) -> int:
        """Number of entries (nodes, intervals, ...)."""
        return self.size // max(self.row_map.n_components, 1)

    @property
    def is_boundary(self) -> bool:
        """Whether the nonlinear part is a boundary term (not made of node outputs)."""
        return self.nonlinear is not None and self.node_terms is None

    @property
    def expression(self) -> ca.MX:
        """The block's rows of ``g``."""
        if self.linear is None:
            assert self.nonlinear is not None
            return self.nonlinear
        return self.linear if self.nonlinear is None else self.linear + self.nonlinear


def place(blocks: Iterable[ConstraintBlock], start: int) -> tuple[tuple[ConstraintBlock, ...], int]:
    """The blocks with their rows from ``start`` on, in order, and the row after the last."""
    placed = []
    for block in blocks:
        placed.append(dataclasses.replace(block, rows=slice(start, start + block.size)))
        start += block.size
    return tuple(placed), start


def stacked(blocks: Sequence[ConstraintBlock], part: str) -> ca.MX:
    """One part of every block (``"linear"``, ``"nonlinear"``, ``"boundary"``, ``"all"``),
    zeros where a block has none, stacked like ``g``."""
    pieces = [_part(b, part) for b in blocks]
    return ca.vertcat(*pieces) if pieces else ca.MX(0, 1)


def _part(block: ConstraintBlock, part: str) -> ca.MX:
    if part == "all":
        return block.expression
    if part == "boundary":
        value = block.nonlinear if block.is_boundary else None
    else:
        value = getattr(block, part)
    return ca.MX.zeros(block.size, 1) if value is None else value


@dataclass(frozen=True)
class PhaseSymbols:
    """The symbols of one phase that its constraint blocks are built from.

    Attributes
    ----------
    x_hat : casadi.MX, shape (n_states, n_state_points)
        Scaled states, column ``j``: state point ``j``.
    u_hat : casadi.MX, shape (n_controls, n_nodes)
        Scaled controls.
    xdot : casadi.MX, shape (n_states, n_nodes)
        Physical dynamics at the nodes.
    duration : casadi.MX
        ``tf - t0``.
    inv_state_scale : casadi.DM
        ``1 / s_x``: defect-like blocks are divided by the state scale.
    disc : Discretisation
    state_names, control_names : tuple of str
    n_outputs : int
        Node outputs per node (columns of :class:`NodeTerms` are ``node * n_outputs + i``).
    """

    x_hat: ca.MX
    u_hat: ca.MX
    xdot: ca.MX
    duration: ca.MX
    inv_state_scale: ca.DM
    disc: Discretisation
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    n_outputs: int

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.state_names)


def labelled(what: str, names: Sequence[str]) -> tuple[str, ...]:
    """``"<what> '<name>'"`` for each name."""
    return tuple(f"{what} '{name}'" for name in names)


def sparse_dm(matrix: sp.spmatrix | sp.sparray) -> ca.DM:
    """A scipy sparse matrix as a sparse CasADi DM."""
    m = sp.csc_matrix(matrix)
    colind: list[int] = np.asarray(m.indptr).tolist()
    row: list[int] = np.asarray(m.indices).tolist()
    n_rows, n_cols = int(matrix.shape[0]), int(matrix.shape[1])  # type: ignore[index]
    sparsity = ca.Sparsity(n_rows, n_cols, colind, row)
    return ca.DM(sparsity, np.asarray(m.data).tolist())
