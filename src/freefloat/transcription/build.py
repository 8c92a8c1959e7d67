"""Problem x Mesh x Scheme -> NLP, vectorised: every CasADi Function is mapped over all nodes.

The graph has a constant number of operations whatever the mesh size: the dynamics, path
constraints and integrands of a phase are one ``Function.map`` over all its nodes, and
differentiation and quadrature are sparse matrix products. Builds, never solves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.mesh import Mesh
from freefloat.nlp import NLP
from freefloat.problem import Phase, Problem, variable_scales
from freefloat.transcription.derivatives import (
    Derivatives,
    NodeFunctions,
    PhaseNodes,
    PhaseScaling,
    as_derivatives,
    assemble,
    evaluated_functions,
    scaling_constants,
)
from freefloat.transcription.discretisation import Discretisation, discretise
from freefloat.transcription.layout import NLPLayout, PhaseLayout, PhaseValues
from freefloat.transcription.schemes import Gauss, Radau, Scheme


@dataclass(frozen=True)
class Transcription:
    """The NLP of a problem on given meshes, with its layout.

    Attributes
    ----------
    problem : Problem
    meshes : tuple of Mesh
        One per phase.
    scheme : Radau or Gauss
    nlp : NLP
    layout : NLPLayout
    discretisations : tuple of Discretisation
    """

    problem: Problem
    meshes: tuple[Mesh, ...]
    scheme: Scheme
    nlp: NLP
    layout: NLPLayout
    discretisations: tuple[Discretisation, ...]


def _sparse_dm(matrix: sp.spmatrix | sp.sparray) -> ca.DM:
    """A scipy sparse matrix as a sparse CasADi DM."""
    m = sp.csc_matrix(matrix)
    colind: list[int] = np.asarray(m.indptr).tolist()
    row: list[int] = np.asarray(m.indices).tolist()
    n_rows, n_cols = int(matrix.shape[0]), int(matrix.shape[1])  # type: ignore[index]
    sparsity = ca.Sparsity(n_rows, n_cols, colind, row)
    return ca.DM(sparsity, np.asarray(m.data).tolist())


def transcribe(
    problem: Problem,
    meshes: Mesh | Sequence[Mesh],
    scheme: Scheme | None = None,
    *,
    auto_scale: bool = True,
    initial_values: Sequence[PhaseValues] | None = None,
    derivatives: Derivatives | str | None = None,
) -> Transcription:
    """Transcribe ``problem`` on ``meshes`` (one per phase, or one for all) with ``scheme``.

    Parameters
    ----------
    problem : Problem
    meshes : Mesh or sequence of Mesh
    scheme : Radau or Gauss, optional
        Default :class:`Radau`.
    auto_scale : bool
        Scale variables from their bounds (GPOPS-II's rule); explicit scales always apply.
    initial_values : sequence of PhaseValues, optional
        Starting point on these meshes; default: each phase's guess interpolated.
    derivatives : Derivatives or {"nodes", "graph"}, optional
        How the NLP's exact Jacobian and Hessian are computed (default ``Derivatives()``:
        per-node Functions assembled by sparse scatter, see
        :mod:`freefloat.transcription.derivatives`); ``"graph"``: CasADi differentiates the
        whole NLP graph on each mesh (only the nonlinear part of ``g``).
    """
    scheme = Radau() if scheme is None else scheme
    if not isinstance(scheme, Radau | Gauss):
        raise ProblemDefinitionError(
            describe(
                "scheme",
                "freefloat.Radau() or freefloat.Gauss()",
                repr(scheme),
                "pass a scheme object, e.g. scheme=ff.Gauss().",
            )
        )
    options = as_derivatives(derivatives)
    mesh_tuple = _meshes_for(problem, meshes)
    z_parts: list[ca.MX] = []
    offset = 0
    g_offset = 0
    layouts: list[PhaseLayout] = []
    discs: list[Discretisation] = []
    g_parts: list[ca.MX] = []
    linear_parts: list[ca.MX | None] = []
    nonlinear_parts: list[ca.MX | None] = []
    boundary_parts: list[ca.MX | None] = []  # nonlinear rows not made of node outputs
    node_parts: list[tuple[_PhaseBuilder, Discretisation]] = []
    mayer = ca.MX(0)
    lbg: list[np.ndarray] = []
    ubg: list[np.ndarray] = []
    lbz: list[np.ndarray] = []
    ubz: list[np.ndarray] = []
    objective = ca.MX(0)
    ends: list[tuple[ca.MX, ca.MX, ca.MX, ca.MX]] = []  # (t0, x0, tf, xf) physical, per phase
    for phase, mesh in zip(problem.phases, mesh_tuple, strict=True):
        disc = discretise(mesh, scheme)
        built = _PhaseBuilder(phase, mesh, scheme, disc, offset, g_offset, auto_scale)
        z_parts.append(built.z)
        lbz.append(built.lbz)
        ubz.append(built.ubz)
        g_parts.extend(built.g)
        linear_parts.extend(built.linear)
        nonlinear_parts.extend(built.nonlinear)
        boundary_parts.extend(built.boundary)
        node_parts.append((built, disc))
        mayer = mayer + built.mayer
        lbg.extend(built.lbg)
        ubg.extend(built.ubg)
        objective = objective + built.objective
        ends.append(built.ends)
        layouts.append(built.layout)
        discs.append(disc)
        offset += built.z.numel()
        g_offset = built.g_end
    linkage_slices = []
    for link in problem.linkage_functions:
        _, _, tf_a, xf_a = ends[link.before]
        t0_b, x0_b, _, _ = ends[link.after]
        value = link.function(tf_a, xf_a, t0_b, x0_b)
        n = value.numel()
        g_parts.append(value)
        linear_parts.append(None)
        nonlinear_parts.append(value)
        boundary_parts.append(value)
        lbg.append(link.bounds[0])
        ubg.append(link.bounds[1])
        linkage_slices.append(slice(g_offset, g_offset + n))
        g_offset += n
    z = ca.vertcat(*z_parts)
    layout = NLPLayout(
        phases=tuple(layouts),
        linkages=tuple(linkage_slices),
        n_variables=int(offset),
        n_constraints=int(g_offset),
        objective_scale=1.0,
    )
    values = (
        tuple(initial_values)
        if initial_values is not None
        else tuple(guess_values(phase, d) for phase, d in zip(problem.phases, discs, strict=True))
    )
    z0 = layout.pack(values)
    lo, hi = np.concatenate(lbz), np.concatenate(ubz)
    z0 = np.clip(z0, lo, hi)
    # The symbol must be the single MX the NLP is a function of.
    z_symbol = ca.MX.sym("z", offset)

    def stacked(parts: list[ca.MX | None]) -> ca.MX:
        blocks = [
            ca.MX.zeros(whole.numel(), 1) if part is None else part
            for whole, part in zip(g_parts, parts, strict=True)
        ]
        return ca.vertcat(*blocks) if blocks else ca.MX(0, 1)

    has_boundary = any(part is not None for part in boundary_parts)
    f, g, g_linear, g_nonlinear, f_rest, g_rest = ca.substitute(
        [
            objective,
            ca.vertcat(*g_parts),
            stacked(linear_parts),
            stacked(nonlinear_parts),
            mayer,
            stacked(boundary_parts),
        ],
        [z],
        [z_symbol],
    )
    linear_jacobian = ca.evalf(ca.jacobian(g_linear, z_symbol))
    grad_f = jac_g = hess_lag = None
    if options.method == "nodes":
        nodes = [
            built.nodes(
                disc,
                int(g_offset),
                layout.objective_scale,
                evaluated_functions(built.phase, options),
            )
            for built, disc in node_parts
        ]
        grad_f, jac_g, hess_lag = assemble(
            z_symbol,
            f * layout.objective_scale,
            g,
            nodes,
            linear_jacobian,
            f_rest * layout.objective_scale,
            g_rest if has_boundary else None,
            threads=options.threads,
        )
    nlp = NLP(
        z=z_symbol,
        f=f * layout.objective_scale,
        g=g,
        lbz=lo,
        ubz=hi,
        lbg=np.concatenate([np.atleast_1d(v) for v in lbg]) if lbg else np.zeros(0),
        ubg=np.concatenate([np.atleast_1d(v) for v in ubg]) if ubg else np.zeros(0),
        z0=z0,
        g_nonlinear=g_nonlinear,
        linear_jacobian=linear_jacobian,
        grad_f=grad_f,
        jac_g=jac_g,
        hess_lag=hess_lag,
    )
    return Transcription(problem, mesh_tuple, scheme, nlp, layout, tuple(discs))


def _meshes_for(problem: Problem, meshes: Mesh | Sequence[Mesh]) -> tuple[Mesh, ...]:
    if isinstance(meshes, Mesh):
        return (meshes,) * len(problem.phases)
    try:
        result: tuple = tuple(meshes)
    except TypeError:
        result = (meshes,)
    if len(result) != len(problem.phases) or not all(isinstance(m, Mesh) for m in result):
        raise ProblemDefinitionError(
            describe(
                "mesh",
                f"one Mesh, or a sequence of {len(problem.phases)} (one per phase)",
                f"{len(result)} items of types {[type(m).__name__ for m in result]}",
                "pass a Mesh per phase, in phase order.",
            )
        )
    return result


def guess_values(phase: Phase, disc: Discretisation) -> PhaseValues:
    """The phase's guess interpolated onto a discretisation."""
    g = phase.guess
    assert g.controls is not None and g.parameters is not None
    t0, tf = float(g.time[0]), float(g.time[-1])
    return PhaseValues(
        t0=t0,
        tf=tf,
        states=g.interpolate(g.states, t0 + (tf - t0) * disc.state_s),
        controls=g.interpolate(g.controls, t0 + (tf - t0) * disc.node_s),
        parameters=np.asarray(g.parameters, dtype=float),
    )


class _PhaseBuilder:
    """Symbols, constraints and bounds of one phase (a helper of :func:`transcribe`)."""

    def __init__(
        self,
        phase: Phase,
        mesh: Mesh,
        scheme: Scheme,
        disc: Discretisation,
        z_offset: int,
        g_offset: int,
        auto_scale: bool,
    ) -> None:
        nx, nu, npar = phase.n_states, phase.n_controls, phase.n_parameters
        n_pts, n_nodes = disc.state_s.size, disc.node_s.size
        sx, dx = variable_scales(phase.states, automatic=auto_scale)
        su, du = variable_scales(phase.controls, automatic=auto_scale)
        sp_, dp = variable_scales(phase.parameters, automatic=auto_scale)
        time_scale, time_shift = _time_scaling(phase, auto_scale)
        self.phase = phase
        self.scaling = PhaseScaling(sx, dx, su, du, sp_, dp, time_scale, time_shift)

        x_hat = ca.MX.sym(f"{phase.name}_x", nx * n_pts)
        u_hat = ca.MX.sym(f"{phase.name}_u", nu * n_nodes)
        parts = [x_hat, u_hat]
        index = z_offset + nx * n_pts + nu * n_nodes
        t0_index = tf_index = None
        if phase.free_t0:
            t0_sym = ca.MX.sym(f"{phase.name}_t0")
            parts.append(t0_sym)
            t0 = t0_sym * time_scale + time_shift
            t0_index, index = index, index + 1
        else:
            t0 = ca.MX(phase.t0[0])
        if phase.free_tf:
            tf_sym = ca.MX.sym(f"{phase.name}_tf")
            parts.append(tf_sym)
            tf = tf_sym * time_scale + time_shift
            tf_index, index = index, index + 1
        else:
            tf = ca.MX(phase.tf[0])
        p_hat = ca.MX.sym(f"{phase.name}_p", npar)
        parts.append(p_hat)
        self.z = ca.vertcat(*parts)

        x_hat_m = ca.reshape(x_hat, nx, n_pts)  # column j: state point j
        u_hat_m = ca.reshape(u_hat, nu, n_nodes)
        x = _affine(x_hat_m, sx, dx)
        u = _affine(u_hat_m, su, du)
        p = p_hat * ca.DM(sp_) + ca.DM(dp) if npar else ca.MX(0, 1)
        duration = tf - t0
        t_nodes = t0 + duration * ca.DM(disc.node_s).T
        x_nodes = x[:, disc.node_state_points.tolist()]
        f = phase.functions
        xdot, path, integrands = f.continuous.map(n_nodes)(t_nodes, x_nodes, u, p)

        inv_sx = ca.DM(1.0 / sx)
        # Defects, divided by the state scale: D xhat - dt/dtau f / s_x (D . 1 = 0 removes shift).
        dt_dtau = duration * ca.DM(disc.node_half_width).T
        rhs = (xdot * ca.repmat(dt_dtau, nx, 1)) * ca.repmat(inv_sx, 1, n_nodes)
        # Each block of g is kept as (linear part, nonlinear part): the NLP Jacobian is then the
        # constant Jacobian of the linear parts plus the Jacobian of the nonlinear ones, whose
        # sparsity is block-diagonal per node. Left to itself, CasADi colours the Jacobian of the
        # whole g, where D couples every state point of an interval: (N+1) n_x colours instead
        # of about n_x + n_u, i.e. that many more sweeps through the mapped dynamics.
        derivative = ca.vec(ca.mtimes(x_hat_m, _sparse_dm(disc.differentiation.T)))
        g: list[ca.MX] = [derivative - ca.vec(rhs)]
        self.linear: list[ca.MX | None] = [derivative]
        self.nonlinear: list[ca.MX | None] = [-ca.vec(rhs)]
        self.boundary: list[ca.MX | None] = [None]
        lbg: list[np.ndarray] = [np.zeros(nx * n_nodes)]
        ubg: list[np.ndarray] = [np.zeros(nx * n_nodes)]
        cursor = g_offset
        defect_slice = slice(cursor, cursor + nx * n_nodes)
        cursor += nx * n_nodes

        quad_slice = slice(cursor, cursor)
        if scheme.kind == "gauss":
            # x_end = x_start + (tf - t0) sum_i w_i h_k f_i, scaled like the defects.
            q = _sparse_dm(disc.quadrature.T)
            increments = ca.mtimes(xdot, q) * duration * ca.repmat(inv_sx, 1, mesh.n_intervals)
            span = ca.vec(
                x_hat_m[:, disc.interval_end.tolist()] - x_hat_m[:, disc.interval_start.tolist()]
            )
            g.append(span - ca.vec(increments))
            self.linear.append(span)
            self.nonlinear.append(-ca.vec(increments))
            self.boundary.append(None)
            lbg.append(np.zeros(nx * mesh.n_intervals))
            ubg.append(np.zeros(nx * mesh.n_intervals))
            quad_slice = slice(cursor, cursor + nx * mesh.n_intervals)
            cursor += nx * mesh.n_intervals

        cc_slice = slice(cursor, cursor)
        if isinstance(scheme, Radau) and scheme.control_continuity and nu and mesh.n_intervals > 1:
            cc = ca.mtimes(u_hat_m, _sparse_dm(disc.control_extrapolation.T))
            n_cc = nu * (mesh.n_intervals - 1)
            g.append(ca.vec(cc))
            self.linear.append(g[-1])
            self.nonlinear.append(None)
            self.boundary.append(None)
            lbg.append(np.zeros(n_cc))
            ubg.append(np.zeros(n_cc))
            cc_slice = slice(cursor, cursor + n_cc)
            cursor += n_cc

        n_path = f.path_bounds[0].size
        path_slice = slice(cursor, cursor + n_path * n_nodes)
        if n_path:
            g.append(ca.vec(path))
            self.linear.append(None)
            self.nonlinear.append(g[-1])
            self.boundary.append(None)
            lbg.append(np.tile(f.path_bounds[0], n_nodes))
            ubg.append(np.tile(f.path_bounds[1], n_nodes))
            cursor += n_path * n_nodes

        order_slice = slice(cursor, cursor)
        if (phase.free_t0 or phase.free_tf) and phase.tf[0] <= phase.t0[1]:
            g.append(duration)
            self.linear.append(duration)
            self.nonlinear.append(None)
            self.boundary.append(None)
            lbg.append(np.zeros(1))
            ubg.append(np.full(1, np.inf))
            order_slice = slice(cursor, cursor + 1)
            cursor += 1

        x0, xf = x[:, 0], x[:, n_pts - 1]
        mayer, events = f.boundary(t0, x0, tf, xf, p)
        n_events = f.event_bounds[0].size
        event_slice = slice(cursor, cursor + n_events)
        if n_events:
            g.append(events)
            self.linear.append(None)
            self.nonlinear.append(events)
            self.boundary.append(events)
            lbg.append(f.event_bounds[0])
            ubg.append(f.event_bounds[1])
            cursor += n_events

        n_int = len(f.integral_names)
        column_weights = np.asarray(disc.quadrature.sum(axis=0)).reshape(-1, 1)
        integrals = (
            ca.mtimes(integrands, ca.DM(column_weights)) * duration if n_int else ca.MX(0, 1)
        )
        self.integrals = integrals
        self.objective = mayer + (ca.sum1(integrals) if n_int else 0)
        self.mayer = mayer
        self.column_weights = column_weights.ravel()
        self.n_path = n_path
        self.g, self.lbg, self.ubg, self.g_end = g, lbg, ubg, cursor
        self.ends = (t0, x0, tf, xf)

        # Variable bounds, scaled.
        x_lo = np.tile([s.bounds[0] for s in phase.states], (n_pts, 1))
        x_hi = np.tile([s.bounds[1] for s in phase.states], (n_pts, 1))
        x_lo[0], x_hi[0] = zip(*(s.initial_interval for s in phase.states), strict=True)
        x_lo[-1], x_hi[-1] = zip(*(s.final_interval for s in phase.states), strict=True)
        u_lo = np.tile([c.bounds[0] for c in phase.controls], (n_nodes, 1))
        u_hi = np.tile([c.bounds[1] for c in phase.controls], (n_nodes, 1))
        lo = [((x_lo - dx) / sx).ravel(), ((u_lo - du) / su).ravel()]
        hi = [((x_hi - dx) / sx).ravel(), ((u_hi - du) / su).ravel()]
        if phase.free_t0:
            lo.append(np.array([(phase.t0[0] - time_shift) / time_scale]))
            hi.append(np.array([(phase.t0[1] - time_shift) / time_scale]))
        if phase.free_tf:
            lo.append(np.array([(phase.tf[0] - time_shift) / time_scale]))
            hi.append(np.array([(phase.tf[1] - time_shift) / time_scale]))
        p_lo = np.array([v.bounds[0] for v in phase.parameters])
        p_hi = np.array([v.bounds[1] for v in phase.parameters])
        lo.append((p_lo - dp) / sp_ if npar else np.zeros(0))
        hi.append((p_hi - dp) / sp_ if npar else np.zeros(0))
        self.lbz, self.ubz = np.concatenate(lo), np.concatenate(hi)

        z0 = z_offset
        self.layout = PhaseLayout(
            name=phase.name,
            mesh=mesh,
            scheme=scheme.kind,
            n_states=nx,
            n_controls=nu,
            n_parameters=npar,
            state_s=disc.state_s,
            node_s=disc.node_s,
            node_interval=disc.node_interval,
            node_state_points=disc.node_state_points,
            node_weights=disc.node_weights,
            interval_state_points=disc.interval_state_points,
            interval_nodes=disc.interval_nodes,
            states=slice(z0, z0 + nx * n_pts),
            controls=slice(z0 + nx * n_pts, z0 + nx * n_pts + nu * n_nodes),
            parameters=slice(index, index + npar),
            t0=t0_index,
            tf=tf_index,
            t0_value=float(phase.t0[0]),
            tf_value=float(phase.tf[0]),
            state_scale=sx,
            state_shift=dx,
            control_scale=su,
            control_shift=du,
            parameter_scale=sp_,
            parameter_shift=dp,
            time_scale=time_scale,
            time_shift=time_shift,
            defects=defect_slice,
            quadrature=quad_slice,
            control_continuity=cc_slice,
            path=path_slice,
            time_order=order_slice,
            events=event_slice,
        )

    def nodes(
        self,
        disc: Discretisation,
        n_constraints: int,
        objective_scale: float,
        functions: NodeFunctions,
    ) -> PhaseNodes:
        """This phase's part of the assembled derivatives (see :mod:`.derivatives`)."""
        lay = self.layout
        nx, nu, npar = lay.n_states, lay.n_controls, lay.n_parameters
        n_nodes = disc.node_s.size
        n_out = functions.n_outputs
        z0 = lay.states.start
        index = np.full((n_nodes, functions.n_local), -1, dtype=np.int64)
        index[:, :nx] = z0 + disc.node_state_points[:, None] * nx + np.arange(nx)
        node_u = np.arange(n_nodes)[:, None] * nu
        index[:, nx : nx + nu] = lay.controls.start + node_u + np.arange(nu)
        if lay.t0 is not None:
            index[:, nx + nu] = lay.t0
        if lay.tf is not None:
            index[:, nx + nu + 1] = lay.tf
        index[:, nx + nu + 2 :] = lay.parameters.start + np.arange(npar)
        node = np.arange(n_nodes)
        rows, cols, vals = [], [], []
        # Defects: row (j, i) = -h_j * r_j[i].
        state = np.arange(nx)
        rows.append((lay.defects.start + node[:, None] * nx + state).ravel())
        cols.append((node[:, None] * n_out + state).ravel())
        vals.append(np.repeat(-disc.node_half_width, nx))
        if lay.scheme == "gauss":
            q = disc.quadrature.tocoo()  # (interval k, node j, w_j h_j)
            rows.append((lay.quadrature.start + q.row[:, None] * nx + state).ravel())
            cols.append((q.col[:, None] * n_out + state).ravel())
            vals.append(np.repeat(-np.asarray(q.data, dtype=float), nx))
        if self.n_path:
            path = np.arange(self.n_path)
            rows.append((lay.path.start + node[:, None] * self.n_path + path).ravel())
            cols.append((node[:, None] * n_out + nx + path).ravel())
            vals.append(np.ones(n_nodes * self.n_path))
        coefficients = sp.csc_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n_constraints, n_nodes * n_out),
        )
        objective = np.zeros((n_nodes, n_out))
        objective[:, nx + self.n_path :] = (self.column_weights * objective_scale)[:, None]
        constants = scaling_constants(self.phase, self.scaling)
        return PhaseNodes(functions, constants, disc.node_s, index, coefficients, objective.ravel())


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
