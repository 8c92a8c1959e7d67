"""Numeric structure of one phase's discretisation: points, weights and sparse matrices.

Pure function of (mesh, scheme); no symbols. Used by the transcription to build the NLP and by the
solution to interpolate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from freefloat.collocation import interpolation_matrix
from freefloat.mesh import Mesh

if TYPE_CHECKING:
    from freefloat.transcription.schemes import Scheme


@dataclass(frozen=True)
class Discretisation:
    """Points and matrices of one phase on one mesh.

    Attributes
    ----------
    state_s, node_s : ndarray
        Normalised times of the state points and of the collocation nodes.
    node_interval, node_state_points : ndarray of int
    node_weights : ndarray
        Reference-interval quadrature weight of each node.
    node_half_width : ndarray
        ``(s_{k+1} - s_k) / 2`` of each node's interval: ``dt/dtau = (tf - t0) * this``.
    interval_state_points : tuple of ndarray
    interval_nodes : tuple of slice
    differentiation : scipy.sparse.csr_matrix, shape (n_nodes, n_state_points)
        Block-diagonal: the derivative with respect to ``tau`` of each interval's state
        polynomial at its nodes.
    quadrature : scipy.sparse.csr_matrix, shape (n_intervals, n_nodes)
        ``w_i * half_width``: integral over each interval, on normalised time.
    interval_start, interval_end : ndarray of int
        First and last state point of each interval's span.
    control_extrapolation : scipy.sparse.csr_matrix, shape (n_intervals - 1, n_nodes)
        Value at ``tau = +1`` of each interval's control polynomial (all but the last interval),
        minus the control at the next interval's first node: rows of the control-continuity
        condition.
    """

    state_s: np.ndarray
    node_s: np.ndarray
    node_interval: np.ndarray
    node_state_points: np.ndarray
    node_weights: np.ndarray
    node_half_width: np.ndarray
    interval_state_points: tuple[np.ndarray, ...]
    interval_nodes: tuple[slice, ...]
    differentiation: sp.csr_matrix
    quadrature: sp.csr_matrix
    interval_start: np.ndarray
    interval_end: np.ndarray
    control_extrapolation: sp.csr_matrix

    @property
    def n_intervals(self) -> int:
        """Number of mesh intervals."""
        return len(self.interval_nodes)


def discretise(mesh: Mesh, scheme: Scheme) -> Discretisation:
    """Build the :class:`Discretisation` of ``mesh`` under ``scheme``."""
    state_s: list[np.ndarray] = []
    node_s, node_interval, node_state, node_w, node_h = [], [], [], [], []
    interval_points: list[np.ndarray] = []
    interval_nodes: list[slice] = []
    d_rows, d_cols, d_vals = [], [], []
    q_rows, q_cols, q_vals = [], [], []
    e_rows, e_cols, e_vals = [], [], []
    starts, ends = [], []
    point = 0
    node = 0
    for k, n in enumerate(mesh.degrees):
        ps = scheme.points(n)
        half = 0.5 * mesh.widths[k]
        # Support points of this interval in the global state-point numbering.
        own = scheme.owned(ps.support)
        support_idx = np.arange(point, point + n + 1)
        state_s.append(mesh.to_s(k, own))
        node_idx = np.arange(node, node + n)
        node_s.append(mesh.to_s(k, ps.nodes))
        node_interval.append(np.full(n, k))
        node_state.append(scheme.at_nodes(support_idx))
        node_w.append(ps.weights)
        node_h.append(np.full(n, half))
        interval_points.append(support_idx)
        interval_nodes.append(slice(node, node + n))
        rows, cols = np.meshgrid(node_idx, support_idx, indexing="ij")
        d_rows.append(rows.ravel())
        d_cols.append(cols.ravel())
        d_vals.append(np.asarray(ps.differentiation).ravel())
        q_rows.append(np.full(n, k))
        q_cols.append(node_idx)
        q_vals.append(ps.weights * half)
        starts.append(point)
        ends.append(point + own.size)
        if k + 1 < mesh.n_intervals:
            extrapolate = interpolation_matrix(ps.nodes, np.array([1.0]))[0]
            e_rows.append(np.full(n + 1, k))
            e_cols.append(np.append(node_idx, node + n))
            e_vals.append(np.append(extrapolate, -1.0))
        point += own.size
        node += n
    state_s.append(np.array([1.0]))
    n_points, n_nodes, k_total = point + 1, node, mesh.n_intervals

    def sparse(rows, cols, vals, shape):
        if not rows:
            return sp.csr_matrix(shape)
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=shape
        )

    return Discretisation(
        state_s=np.concatenate(state_s),
        node_s=np.concatenate(node_s),
        node_interval=np.concatenate(node_interval),
        node_state_points=np.concatenate(node_state),
        node_weights=np.concatenate(node_w),
        node_half_width=np.concatenate(node_h),
        interval_state_points=tuple(interval_points),
        interval_nodes=tuple(interval_nodes),
        differentiation=sparse(d_rows, d_cols, d_vals, (n_nodes, n_points)),
        quadrature=sparse(q_rows, q_cols, q_vals, (k_total, n_nodes)),
        interval_start=np.array(starts),
        interval_end=np.array(ends),
        control_extrapolation=sparse(e_rows, e_cols, e_vals, (max(k_total - 1, 0), n_nodes)),
    )
