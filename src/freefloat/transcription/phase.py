"""One phase of the NLP: its symbols, its list of constraint blocks, its bounds and layout.

A helper of :func:`freefloat.transcription.transcribe`. The dynamics, path constraints and
integrands of the phase are one ``Function.map`` over all its nodes; differentiation and
quadrature are sparse matrix products.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Phase, variable_scales
from freefloat.transcription.blocks import (
    BOUNDS_BETWEEN_NODES,
    COSTATE,
    DEFECTS,
    DENSITY,
    EVENTS,
    KEEP,
    PATH,
    TIME_ORDER,
    ZERO,
    ConstraintBlock,
    NodeTerms,
    PhaseSymbols,
    RowMap,
    labelled,
    place,
    sparse_dm,
)
from freefloat.transcription.bound_windows import BoundWindow, window_rows
from freefloat.transcription.derivatives import PhaseScaling
from freefloat.transcription.discretisation import Discretisation
from freefloat.transcription.layout import PhaseLayout
from freefloat.transcription.schemes import Scheme


@dataclass(frozen=True)
class BuiltPhase:
    """What one phase adds to the NLP.

    Attributes
    ----------
    phase : Phase
    z : casadi.MX
        The phase's decision symbols, stacked in the layout's order.
    lbz, ubz : ndarray
        Their scaled bounds.
    layout : PhaseLayout
        With the phase's constraint blocks placed in ``g``.
    objective, mayer : casadi.MX
        The phase's cost, and its Mayer term alone.
    ends : tuple of casadi.MX
        ``(t0, x0, tf, xf)``, physical: what linkages connect.
    parameters : casadi.MX
        The phase's static parameters, physical (empty when it has none): linkages may read them.
    scaling : PhaseScaling
    column_weights : ndarray, shape (n_nodes,)
        Quadrature weight of each node on normalised time.
    n_path : int
        Path-constraint rows per node.
    """

    phase: Phase
    z: ca.MX
    lbz: np.ndarray
    ubz: np.ndarray
    layout: PhaseLayout
    objective: ca.MX
    mayer: ca.MX
    ends: tuple[ca.MX, ca.MX, ca.MX, ca.MX]
    parameters: ca.MX
    scaling: PhaseScaling
    column_weights: np.ndarray
    n_path: int


@dataclass(frozen=True)
class _Variables:
    """The phase's decision symbols and where they sit in ``z``."""

    z: ca.MX
    x_hat: ca.MX  # (n_states, n_state_points)
    u_hat: ca.MX  # (n_controls, n_nodes)
    p_hat: ca.MX
    t0: ca.MX  # physical
    tf: ca.MX
    t0_index: int | None
    tf_index: int | None
    parameter_index: int


def build_phase(
    phase: Phase,
    mesh: Mesh,
    scheme: Scheme,
    disc: Discretisation,
    z_offset: int,
    g_offset: int,
    auto_scale: bool,
    windows: Sequence[BoundWindow] = (),
) -> BuiltPhase:
    """The symbols, constraint blocks (rows from ``g_offset`` on), bounds and layout of
    ``phase`` on ``disc``, its variables from ``z_offset`` on; ``windows``: where its state
    bounds are also imposed between the state points (:mod:`.bound_windows`)."""
    scaling = _scaling(phase, auto_scale)
    var = _variables(phase, disc, scaling, z_offset)
    nx, n_nodes = phase.n_states, disc.node_s.size
    x = _affine(var.x_hat, scaling.state_scale, scaling.state_shift)
    u = _affine(var.u_hat, scaling.control_scale, scaling.control_shift)
    p = (
        var.p_hat * ca.DM(scaling.parameter_scale) + ca.DM(scaling.parameter_shift)
        if phase.n_parameters
        else ca.MX(0, 1)
    )
    duration = var.tf - var.t0
    t_nodes = var.t0 + duration * ca.DM(disc.node_s).T
    f = phase.functions
    xdot, path, integrands = f.continuous.map(n_nodes)(
        t_nodes, x[:, disc.node_state_points.tolist()], u, p
    )
    n_path = f.path_bounds[0].size
    symbols = PhaseSymbols(
        x_hat=var.x_hat,
        u_hat=var.u_hat,
        xdot=xdot,
        duration=duration,
        inv_state_scale=ca.DM(1.0 / scaling.state_scale),
        disc=disc,
        state_names=phase.state_names,
        control_names=phase.control_names,
        n_outputs=nx + n_path + len(f.integral_names),
    )
    x0, xf = x[:, 0], x[:, disc.state_s.size - 1]
    mayer, events = f.boundary(var.t0, x0, var.tf, xf, p)
    blocks, _ = place(
        [
            _defects(symbols),
            *scheme.constraint_blocks(symbols),
            *_path(phase, symbols, path),
            *_bounds_between_nodes(phase, symbols, mesh, scheme, scaling, windows),
            *_time_order(phase, duration),
            *_events(phase, events),
        ],
        g_offset,
    )
    column_weights = np.asarray(disc.quadrature.sum(axis=0)).reshape(-1, 1)
    objective = mayer
    if f.integral_names:
        objective = mayer + ca.sum1(ca.mtimes(integrands, ca.DM(column_weights)) * duration)
    lbz, ubz = _variable_bounds(phase, disc, scaling)
    return BuiltPhase(
        phase=phase,
        z=var.z,
        lbz=lbz,
        ubz=ubz,
        layout=_layout(phase, mesh, scheme, disc, scaling, var, z_offset, blocks),
        objective=objective,
        mayer=mayer,
        ends=(var.t0, x0, var.tf, xf),
        parameters=p,
        scaling=scaling,
        column_weights=column_weights.ravel(),
        n_path=n_path,
    )


def _scaling(phase: Phase, auto_scale: bool) -> PhaseScaling:
    sx, dx = variable_scales(phase.states, automatic=auto_scale)
    su, du = variable_scales(phase.controls, automatic=auto_scale)
    sp_, dp = variable_scales(phase.parameters, automatic=auto_scale)
    time_scale, time_shift = _time_scaling(phase, auto_scale)
    return PhaseScaling(sx, dx, su, du, sp_, dp, time_scale, time_shift)


def _variables(
    phase: Phase, disc: Discretisation, scaling: PhaseScaling, z_offset: int
) -> _Variables:
    """Symbols in the layout's order: states, controls, free t0, free tf, parameters."""
    nx, nu = phase.n_states, phase.n_controls
    n_pts, n_nodes = disc.state_s.size, disc.node_s.size
    x_hat = ca.MX.sym(f"{phase.name}_x", nx * n_pts)
    u_hat = ca.MX.sym(f"{phase.name}_u", nu * n_nodes)
    parts = [x_hat, u_hat]
    index = z_offset + nx * n_pts + nu * n_nodes
    times: list[ca.MX] = []
    indices: list[int | None] = []
    for end, free, bounds in (("t0", phase.free_t0, phase.t0), ("tf", phase.free_tf, phase.tf)):
        if free:
            symbol = ca.MX.sym(f"{phase.name}_{end}")
            parts.append(symbol)
            times.append(symbol * scaling.time_scale + scaling.time_shift)
            indices.append(index)
            index += 1
        else:
            times.append(ca.MX(bounds[0]))
            indices.append(None)
    p_hat = ca.MX.sym(f"{phase.name}_p", phase.n_parameters)
    parts.append(p_hat)
    return _Variables(
        z=ca.vertcat(*parts),
        x_hat=ca.reshape(x_hat, nx, n_pts),  # column j: state point j
        u_hat=ca.reshape(u_hat, nu, n_nodes),
        p_hat=p_hat,
        t0=times[0],
        tf=times[1],
        t0_index=indices[0],
        tf_index=indices[1],
        parameter_index=index,
    )


def _defects(s: PhaseSymbols) -> ConstraintBlock:
    """Defects divided by the state scale: ``D xhat - dt/dtau f / s_x`` (``D 1 = 0`` removes
    the shift).

    Each block of g is kept as (linear part, nonlinear part): the NLP Jacobian is then the
    constant Jacobian of the linear parts plus the Jacobian of the nonlinear ones, whose
    sparsity is block-diagonal per node. Left to itself, CasADi colours the Jacobian of the
    whole g, where D couples every state point of an interval: (N+1) n_x colours instead of
    about n_x + n_u, i.e. that many more sweeps through the mapped dynamics.
    """
    disc, nx = s.disc, s.n_states
    n_nodes = disc.node_s.size
    dt_dtau = s.duration * ca.DM(disc.node_half_width).T
    rhs = (s.xdot * ca.repmat(dt_dtau, nx, 1)) * ca.repmat(s.inv_state_scale, 1, n_nodes)
    derivative = ca.vec(ca.mtimes(s.x_hat, sparse_dm(disc.differentiation.T)))
    node, state = np.arange(n_nodes)[:, None], np.arange(nx)
    return ConstraintBlock(
        name=DEFECTS,
        lower=np.zeros(nx * n_nodes),
        upper=np.zeros(nx * n_nodes),
        row_map=RowMap(labelled("defects of state", s.state_names), "node"),
        transfer=COSTATE,
        linear=derivative,
        nonlinear=-ca.vec(rhs),
        # Row (j, i) = -h_j * r_j[i].
        node_terms=NodeTerms(
            rows=(node * nx + state).ravel(),
            columns=(node * s.n_outputs + state).ravel(),
            values=np.repeat(-disc.node_half_width, nx),
        ),
    )


def _path(phase: Phase, s: PhaseSymbols, path: ca.MX) -> tuple[ConstraintBlock, ...]:
    f = phase.functions
    n_path, n_nodes = f.path_bounds[0].size, s.disc.node_s.size
    if not n_path:
        return ()
    node, row = np.arange(n_nodes)[:, None], np.arange(n_path)
    block = ConstraintBlock(
        name=PATH,
        lower=np.tile(f.path_bounds[0], n_nodes),
        upper=np.tile(f.path_bounds[1], n_nodes),
        row_map=RowMap(labelled("path constraint", f.path_names), "node"),
        transfer=DENSITY,
        nonlinear=ca.vec(path),
        node_terms=NodeTerms(
            rows=(node * n_path + row).ravel(),
            columns=(node * s.n_outputs + s.n_states + row).ravel(),
            values=np.ones(n_nodes * n_path),
        ),
    )
    return (block,)


def _bounds_between_nodes(
    phase: Phase,
    s: PhaseSymbols,
    mesh: Mesh,
    scheme: Scheme,
    scaling: PhaseScaling,
    windows: Sequence[BoundWindow],
) -> tuple[ConstraintBlock, ...]:
    """The state bounds at points between the state points, on ``windows`` (linear rows)."""
    if not windows:
        return ()
    disc = s.disc
    matrix, states = window_rows(
        mesh, scheme, disc.interval_state_points, phase.n_states, disc.state_s.size, windows
    )
    if not states.size:
        return ()
    lo = np.array([phase.states[j].bounds[0] for j in states], dtype=float)
    hi = np.array([phase.states[j].bounds[1] for j in states], dtype=float)
    scale, shift = scaling.state_scale[states], scaling.state_shift[states]
    return (
        ConstraintBlock(
            name=BOUNDS_BETWEEN_NODES,
            lower=(lo - shift) / scale,
            upper=(hi - shift) / scale,
            row_map=RowMap(
                tuple(f"bound of state '{phase.state_names[j]}' between nodes" for j in states),
                "row",
            ),
            # Rows of a new mesh are at new times: their multipliers start again from zero.
            transfer=ZERO,
            linear=ca.mtimes(sparse_dm(matrix), ca.vec(s.x_hat)),
        ),
    )


def _time_order(phase: Phase, duration: ca.MX) -> tuple[ConstraintBlock, ...]:
    """``tf - t0 >= 0``, needed only where the ranges of free times overlap."""
    if not ((phase.free_t0 or phase.free_tf) and phase.tf[0] <= phase.t0[1]):
        return ()
    block = ConstraintBlock(
        name=TIME_ORDER,
        lower=np.zeros(1),
        upper=np.full(1, np.inf),
        row_map=RowMap(("tf - t0 >= 0",), "row"),
        transfer=KEEP,
        linear=duration,
    )
    return (block,)


def _events(phase: Phase, events: ca.MX) -> tuple[ConstraintBlock, ...]:
    f = phase.functions
    if not f.event_bounds[0].size:
        return ()
    block = ConstraintBlock(
        name=EVENTS,
        lower=f.event_bounds[0],
        upper=f.event_bounds[1],
        row_map=RowMap(labelled("boundary constraint", f.event_names), "row"),
        transfer=KEEP,
        nonlinear=events,
    )
    return (block,)


def _variable_bounds(
    phase: Phase, disc: Discretisation, scaling: PhaseScaling
) -> tuple[np.ndarray, np.ndarray]:
    """Scaled bounds of the phase's variables, in the layout's order."""
    n_pts, n_nodes = disc.state_s.size, disc.node_s.size
    sx, dx = scaling.state_scale, scaling.state_shift
    su, du = scaling.control_scale, scaling.control_shift
    x_lo = np.tile([s.bounds[0] for s in phase.states], (n_pts, 1))
    x_hi = np.tile([s.bounds[1] for s in phase.states], (n_pts, 1))
    x_lo[0], x_hi[0] = zip(*(s.initial_interval for s in phase.states), strict=True)
    x_lo[-1], x_hi[-1] = zip(*(s.final_interval for s in phase.states), strict=True)
    u_lo = np.tile([c.bounds[0] for c in phase.controls], (n_nodes, 1))
    u_hi = np.tile([c.bounds[1] for c in phase.controls], (n_nodes, 1))
    lo = [((x_lo - dx) / sx).ravel(), ((u_lo - du) / su).ravel()]
    hi = [((x_hi - dx) / sx).ravel(), ((u_hi - du) / su).ravel()]
    for free, bounds in ((phase.free_t0, phase.t0), (phase.free_tf, phase.tf)):
        if free:
            lo.append(np.array([(bounds[0] - scaling.time_shift) / scaling.time_scale]))
            hi.append(np.array([(bounds[1] - scaling.time_shift) / scaling.time_scale]))
    sp_, dp = scaling.parameter_scale, scaling.parameter_shift
    p_lo = np.array([v.bounds[0] for v in phase.parameters])
    p_hi = np.array([v.bounds[1] for v in phase.parameters])
    lo.append((p_lo - dp) / sp_ if phase.n_parameters else np.zeros(0))
    hi.append((p_hi - dp) / sp_ if phase.n_parameters else np.zeros(0))
    return np.concatenate(lo), np.concatenate(hi)


def _layout(
    phase: Phase,
    mesh: Mesh,
    scheme: Scheme,
    disc: Discretisation,
    scaling: PhaseScaling,
    var: _Variables,
    z0: int,
    blocks: tuple[ConstraintBlock, ...],
) -> PhaseLayout:
    nx, nu = phase.n_states, phase.n_controls
    n_x_rows = nx * disc.state_s.size
    return PhaseLayout(
        name=phase.name,
        mesh=mesh,
        scheme=scheme.kind,
        n_states=nx,
        n_controls=nu,
        n_parameters=phase.n_parameters,
        state_s=disc.state_s,
        node_s=disc.node_s,
        node_interval=disc.node_interval,
        node_state_points=disc.node_state_points,
        node_weights=disc.node_weights,
        interval_state_points=disc.interval_state_points,
        interval_nodes=disc.interval_nodes,
        states=slice(z0, z0 + n_x_rows),
        controls=slice(z0 + n_x_rows, z0 + n_x_rows + nu * disc.node_s.size),
        parameters=slice(var.parameter_index, var.parameter_index + phase.n_parameters),
        t0=var.t0_index,
        tf=var.tf_index,
        t0_value=float(phase.t0[0]),
        tf_value=float(phase.tf[0]),
        state_scale=scaling.state_scale,
        state_shift=scaling.state_shift,
        control_scale=scaling.control_scale,
        control_shift=scaling.control_shift,
        parameter_scale=scaling.parameter_scale,
        parameter_shift=scaling.parameter_shift,
        time_scale=scaling.time_scale,
        time_shift=scaling.time_shift,
        blocks=blocks,
    )


def _affine(hat: ca.MX, scale: np.ndarray, shift: np.ndarray) -> ca.MX:
    """``diag(scale) hat + shift``, column by column, without a dense repmat of the scale."""
    if hat.size1() == 0:
        return hat
    n = hat.size2()
    scaled = ca.mtimes(ca.diag(ca.DM(scale)), hat)
    if np.any(shift != 0):
        scaled = scaled + ca.repmat(ca.DM(shift), 1, n)
    return scaled


def _time_scaling(phase: Phase, auto_scale: bool) -> tuple[float, float]:
    """Scale and shift shared by the free times of a phase (so ``tf - t0`` stays well scaled)."""
    if not auto_scale:
        return 1.0, 0.0
    lo = min(phase.t0[0], phase.tf[0])
    hi = max(phase.t0[1], phase.tf[1])
    if math.isfinite(lo) and math.isfinite(hi) and hi > lo:
        return hi - lo, 0.5 * (lo + hi)
    magnitude = max(1.0, float(np.max(np.abs(phase.guess.time))))
    return magnitude, 0.0
