"""Problem x Mesh x Scheme -> NLP, vectorised: every CasADi Function is mapped over all nodes.

The graph has a constant number of operations whatever the mesh size: the dynamics, path
constraints and integrands of a phase are one ``Function.map`` over all its nodes, and
differentiation and quadrature are sparse matrix products (:mod:`.phase`). The NLP's ``g`` is
the concatenation of every phase's constraint blocks and the linkages' (:mod:`.blocks`).
Builds, never solves.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.mesh import Mesh
from freefloat.nlp import NLP
from freefloat.ocp import Phase, Problem
from freefloat.transcription.blocks import (
    KEEP,
    LINKAGE,
    ConstraintBlock,
    RowMap,
    place,
    stacked,
)
from freefloat.transcription.bound_windows import BoundWindow
from freefloat.transcription.derivatives import (
    Derivatives,
    as_derivatives,
    assemble,
    evaluated_functions,
    node_threads,
    phase_nodes,
    scaling_constants,
)
from freefloat.transcription.discretisation import Discretisation, discretise
from freefloat.transcription.layout import NLPLayout, PhaseValues
from freefloat.transcription.phase import BuiltPhase, build_phase
from freefloat.transcription.schemes import Scheme, as_scheme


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


def transcribe(
    problem: Problem,
    meshes: Mesh | Sequence[Mesh],
    scheme: Scheme | None = None,
    *,
    auto_scale: bool = True,
    initial_values: Sequence[PhaseValues] | None = None,
    derivatives: Derivatives | str | None = None,
    bound_windows: Sequence[Sequence[BoundWindow]] | None = None,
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
    bound_windows : sequence of sequences of BoundWindow, optional
        One per phase: where its state bounds are also imposed between the state points
        (:mod:`freefloat.transcription.bound_windows`); default nowhere.
    """
    scheme = as_scheme(scheme)
    options = as_derivatives(derivatives)
    mesh_tuple = _meshes_for(problem, meshes)
    discs = tuple(discretise(mesh, scheme) for mesh in mesh_tuple)
    built: list[BuiltPhase] = []
    z_offset = g_offset = 0
    windows = (
        tuple(tuple(w) for w in bound_windows)
        if bound_windows is not None
        else ((),) * len(problem.phases)
    )
    for phase, mesh, disc, own in zip(problem.phases, mesh_tuple, discs, windows, strict=True):
        built.append(build_phase(phase, mesh, scheme, disc, z_offset, g_offset, auto_scale, own))
        z_offset += built[-1].z.numel()
        g_offset = built[-1].layout.blocks[-1].rows.stop
    linkages, g_offset = place(_linkage_blocks(problem, built), g_offset)
    layout = NLPLayout(
        phases=tuple(b.layout for b in built),
        linkage_blocks=linkages,
        n_variables=int(z_offset),
        n_constraints=int(g_offset),
    )
    values = (
        tuple(initial_values)
        if initial_values is not None
        else tuple(guess_values(phase, d) for phase, d in zip(problem.phases, discs, strict=True))
    )
    nlp = _nlp(built, discs, layout, values, options, -1.0 if problem.maximize else 1.0)
    return Transcription(problem, mesh_tuple, scheme, nlp, layout, discs)


def _linkage_blocks(problem: Problem, built: list[BuiltPhase]) -> list[ConstraintBlock]:
    """One block per linkage, on the physical ends and parameters of the phases it connects."""
    blocks = []
    for link in problem.linkage_functions:
        _, _, tf_a, xf_a = built[link.before].ends
        t0_b, x0_b, _, _ = built[link.after].ends
        p_a, p_b = built[link.before].parameters, built[link.after].parameters
        name = link.linkage.name
        blocks.append(
            ConstraintBlock(
                name=f"{LINKAGE}:{name}",
                lower=link.bounds[0],
                upper=link.bounds[1],
                row_map=RowMap((f"linkage '{name}'",), "row"),
                transfer=KEEP,
                nonlinear=link.function(tf_a, xf_a, t0_b, x0_b, p_a, p_b),
            )
        )
    return blocks


def _nlp(
    built: list[BuiltPhase],
    discs: tuple[Discretisation, ...],
    layout: NLPLayout,
    values: tuple[PhaseValues, ...],
    options: Derivatives,
    sense: float = 1.0,
) -> NLP:
    """The NLP of the placed blocks, on one decision symbol, with its derivatives if asked.

    IPOPT minimizes: a problem to maximize gives it ``sense * J`` with ``sense = -1``.
    """
    blocks = layout.blocks
    z = ca.vertcat(*(b.z for b in built))
    lo = np.concatenate([b.lbz for b in built])
    hi = np.concatenate([b.ubz for b in built])
    z0 = np.clip(layout.pack(values), lo, hi)
    objective = mayer = ca.MX(0)
    for b in built:
        objective = objective + sense * b.objective
        mayer = mayer + sense * b.mayer
    # The symbol must be the single MX the NLP is a function of.
    z_symbol = ca.MX.sym("z", layout.n_variables)
    g, g_linear, g_nonlinear, g_rest = (
        stacked(blocks, part) for part in ("all", "linear", "nonlinear", "boundary")
    )
    f, g, g_linear, g_nonlinear, f_rest, g_rest = ca.substitute(
        [objective, g, g_linear, g_nonlinear, mayer, g_rest],
        [z],
        [z_symbol],
    )
    linear_jacobian = ca.evalf(ca.jacobian(g_linear, z_symbol))
    grad_f = jac_g = hess_lag = None
    code, compile_time = "", 0.0
    if options.method == "nodes":
        functions = [evaluated_functions(b.phase, options) for b in built]
        codes = sorted({f.code for f in functions})
        code = codes[0] if len(codes) == 1 else "+".join(codes)
        compile_time = sum(f.compile_time for f in functions)
        nodes = [
            phase_nodes(
                b.layout,
                node_functions,
                scaling_constants(b.phase, b.scaling),
                sense * b.column_weights,
                b.n_path,
                layout.n_constraints,
            )
            for b, node_functions in zip(built, functions, strict=True)
        ]
        has_boundary = any(block.is_boundary for block in blocks)
        f, g, grad_f, jac_g, hess_lag = assemble(
            z_symbol,
            g_linear,
            nodes,
            linear_jacobian,
            f_rest,
            g_rest if has_boundary else None,
            # The slowest phase's code sets the threads: any phase off the optimized
            # libraries makes the evaluation worth spreading.
            threads=max(node_threads(options, phase_code) for phase_code in codes),
        )
    return NLP(
        z=z_symbol,
        f=f,
        g=g,
        lbz=lo,
        ubz=hi,
        lbg=_bounds(blocks, "lower"),
        ubg=_bounds(blocks, "upper"),
        z0=z0,
        g_nonlinear=g_nonlinear,
        linear_jacobian=linear_jacobian,
        grad_f=grad_f,
        jac_g=jac_g,
        hess_lag=hess_lag,
        derivative_code=code,
        compile_time=compile_time,
    )


def _bounds(blocks: tuple[ConstraintBlock, ...], which: str) -> np.ndarray:
    parts = [np.atleast_1d(getattr(b, which)) for b in blocks]
    return np.concatenate(parts) if parts else np.zeros(0)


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
