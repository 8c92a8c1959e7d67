"""Warm start of the next NLP: a solution's primal and dual values moved onto new meshes.

Primal values are the solution's interpolants at the new points (what the driver always did).
Duals are moved as the functions they approximate, not as vectors (the new NLP has other sizes):

* collocation-defect multipliers through the **costate**: ``lambda_i = -nu_i / w_i`` (Garg et
  al. 2010) is mesh-independent, so the costate polynomial is evaluated at the new nodes and
  multiplied back by the new weights (Gauss: with the end-point quadrature multipliers, which
  approximate ``-lambda`` at each interval's end);
* path-constraint and bound multipliers are densities times the local quadrature weight
  ``w_i h_i``: the density of the **nearest** old node (these multipliers switch on and off
  across junctions, where interpolation would smear them) times the new weight; the multipliers
  of the first and last state points (boundary conditions: point values, not densities) are
  copied;
* event, linkage and time-ordering multipliers, whose constraints do not depend on the mesh, are
  copied; control-continuity multipliers start at zero.

Which rule moves which rows is read from the transcription's constraint blocks (each names its
rule, :data:`freefloat.transcription.blocks.TRANSFERS`), matched by name between the two NLPs.
"""

from __future__ import annotations

import numpy as np

from freefloat.refinement._intervals import PhasePolynomials
from freefloat.solution import PhaseSolution, Solution
from freefloat.transcription import PhaseValues, Transcription
from freefloat.transcription.blocks import COSTATE, DENSITY, END_COSTATE, KEEP, ZERO
from freefloat.transcription.layout import PhaseLayout


def node_values(psol: PhaseSolution, table: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Values at normalised times ``s`` of the per-interval polynomials through the nodes of
    ``table`` (controls, costates: one row per node).

    Unlike :meth:`PhaseSolution.control_at`, a point at a breakpoint belongs to the interval on
    its right: normalised times computed as ``mid + half * tau`` land a few ulps below a
    breakpoint, where ``control_at`` extrapolates the previous interval's polynomial to its
    ``+1`` end (a Radau control is not defined there; across a switch that value is far off).
    """
    return _polynomials(psol, table).control_at(s)


def _polynomials(psol: PhaseSolution, table: np.ndarray | None = None) -> PhasePolynomials:
    disc = psol.discretisation
    table = psol.controls if table is None else table
    return PhasePolynomials(
        phase=None,  # type: ignore[arg-type]  (only interpolation is used)
        mesh=psol.mesh,
        scheme=psol.scheme,
        t0=psol.t0,
        tf=psol.tf,
        parameters=np.asarray(psol.parameters, dtype=float),
        states=tuple(psol.states[idx] for idx in disc.interval_state_points),
        controls=tuple(table[sl] for sl in disc.interval_nodes),
    )


def primal_values(solution: Solution, meshes, scheme) -> tuple[PhaseValues, ...]:
    """The solution's interpolants at the points of ``meshes`` (one per phase)."""
    out = []
    for psol, mesh in zip(solution.phases, meshes, strict=True):
        state_s, node_s = _points(mesh, scheme)
        poly = _polynomials(psol)
        out.append(
            PhaseValues(
                t0=psol.t0,
                tf=psol.tf,
                states=poly.state_at(state_s),
                controls=poly.control_at(node_s),
                parameters=np.asarray(psol.parameters),
            )
        )
    return tuple(out)


def _points(mesh, scheme) -> tuple[np.ndarray, np.ndarray]:
    """Normalised times of the state points and nodes of ``mesh`` (the order of
    :mod:`freefloat.transcription.layout`), without building the discretisation's matrices."""
    states, nodes = [], []
    for k, n in enumerate(mesh.degrees):
        ps = scheme.points(n)
        states.append(mesh.to_s(k, scheme.owned(np.asarray(ps.support))))
        nodes.append(mesh.to_s(k, np.asarray(ps.nodes)))
    states.append(np.array([1.0]))
    return np.concatenate(states), np.concatenate(nodes)


def dual_values(solution: Solution, new: Transcription) -> tuple[np.ndarray, np.ndarray]:
    """Multipliers ``(lam_z0, lam_g0)`` for the NLP of ``new`` from ``solution``'s.

    Both NLPs must come from the same problem and scheme (only the meshes differ).
    """
    old = solution.transcription
    lam_z_old, lam_g_old = solution.nlp.lam_z, solution.nlp.lam_g
    lam_z = np.zeros(new.layout.n_variables)
    lam_g = np.zeros(new.layout.n_constraints)
    for psol, old_l, new_l, new_d in zip(
        solution.phases, old.layout.phases, new.layout.phases, new.discretisations, strict=True
    ):
        _phase_duals(psol, old_l, new_l, new_d, lam_z_old, lam_g_old, lam_z, lam_g)
    for old_block, new_block in zip(
        old.layout.linkage_blocks, new.layout.linkage_blocks, strict=True
    ):
        assert new_block.transfer == KEEP
        lam_g[new_block.rows] = lam_g_old[old_block.rows]
    return lam_z, lam_g


def _nearest(old_s: np.ndarray, new_s: np.ndarray) -> np.ndarray:
    """Index of the nearest old point to each new point."""
    right = np.clip(np.searchsorted(old_s, new_s), 1, old_s.size - 1) if old_s.size > 1 else None
    if right is None:
        return np.zeros(new_s.size, dtype=int)
    left = right - 1
    return np.where(np.abs(new_s - old_s[left]) <= np.abs(old_s[right] - new_s), left, right)


def _phase_duals(
    psol: PhaseSolution, old_l, new_l, new_d, lam_z_old, lam_g_old, lam_z, lam_g
) -> None:
    # Densities (path constraints, bounds at nodes): nearest old node, reweighted.
    old_w = old_l.node_weights * psol.discretisation.node_half_width
    new_w = new_l.node_weights * new_d.node_half_width
    near = _nearest(old_l.node_s, new_l.node_s)
    ratio = (new_w / old_w[near])[:, None]
    _constraint_duals(psol, old_l, new_l, near, ratio, lam_g_old, lam_g)
    nx, nu = new_l.n_states, new_l.n_controls
    if nu:
        old_u = lam_z_old[old_l.controls].reshape(old_l.n_nodes, nu)
        lam_z[new_l.controls] = (old_u[near] * ratio).ravel()

    # State bound multipliers: densities at interior points, point values at the two ends.
    old_x = lam_z_old[old_l.states].reshape(old_l.n_state_points, nx)
    new_x = np.zeros((new_l.n_state_points, nx))
    point_weight_old = np.zeros(old_l.n_state_points)
    point_weight_old[old_l.node_state_points] = old_w
    point_weight_new = np.zeros(new_l.n_state_points)
    point_weight_new[new_l.node_state_points] = new_w
    near_x = _nearest(old_l.state_s, new_l.state_s)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(
            point_weight_old[near_x] > 0, point_weight_new / point_weight_old[near_x], 1.0
        )
    new_x[:] = old_x[near_x] * factor[:, None]
    new_x[0], new_x[-1] = old_x[0], old_x[-1]
    lam_z[new_l.states] = new_x.ravel()

    # Mesh-independent variables: copied.
    lam_z[new_l.parameters] = lam_z_old[old_l.parameters]
    for index in ("t0", "tf"):
        i_old, i_new = getattr(old_l, index), getattr(new_l, index)
        if i_old is not None and i_new is not None:
            lam_z[i_new] = lam_z_old[i_old]


def _constraint_duals(
    psol: PhaseSolution,
    old_l: PhaseLayout,
    new_l: PhaseLayout,
    near: np.ndarray,
    ratio: np.ndarray,
    lam_g_old: np.ndarray,
    lam_g: np.ndarray,
) -> None:
    """Each constraint block's multipliers by its transfer rule."""
    scale = new_l.state_scale
    # Defects (and an end-state block): through the costate.
    costate = node_values(psol, psol.costates, new_l.node_s)
    mu = None if new_l.with_transfer(END_COSTATE) is None else _end_multipliers(psol, new_l)
    for block in new_l.blocks:
        old = old_l.block(block.name)
        if block.transfer == COSTATE:
            shifted = costate if mu is None else costate + mu[new_l.node_interval]
            nu_new = -shifted * new_l.node_weights[:, None]
            lam_g[block.rows] = (nu_new * scale).ravel()
        elif block.transfer == END_COSTATE and mu is not None:
            lam_g[block.rows] = (mu * scale).ravel()
        elif block.transfer == DENSITY and old is not None:
            old_values = lam_g_old[old.rows].reshape(old.n_entries, old.row_map.n_components)
            lam_g[block.rows] = (old_values[near] * ratio).ravel()
        elif block.transfer == KEEP and old is not None:
            lam_g[block.rows] = lam_g_old[old.rows]
        else:  # restarted at zero, or no old block to move from
            assert block.transfer in (ZERO, DENSITY, KEEP), block.transfer


def _end_multipliers(psol: PhaseSolution, new_l: PhaseLayout) -> np.ndarray:
    """``mu_k = -lambda`` at each interval's end, seen from inside it (nudged left of the
    breakpoint)."""
    ends = np.asarray(new_l.mesh.breakpoints[1:]) - 1e-12 * np.min(new_l.mesh.widths)
    return -psol.costate(psol.t0 + (psol.tf - psol.t0) * ends)
