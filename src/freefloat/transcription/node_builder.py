"""The per-node derivative Functions of a phase, and the recipe that names their compiled code.

:mod:`freefloat.transcription.derivatives` assembles the NLP's exact derivatives from them; this
module only builds them. It is its own module so that the recipe of their compiled libraries
(:func:`node_functions`) can hash exactly the code that builds them: its syntax tree, without
docstrings or comments (:func:`code_digest`).
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from freefloat.ocp import Phase
from freefloat.transcription import jit as _jit

VIRTUAL_MACHINE = "vm"
QUICK_CODE = "tinycc"
COMPILED_CODE = "compiled"
"""What evaluates the node Functions of a mesh (its history's ``derivative_code``): CasADi's
virtual machine, TinyCC's unoptimized code (:mod:`freefloat.transcription.quick`), or the
optimized libraries (:mod:`freefloat.transcription.jit`)."""


@dataclass(frozen=True)
class NodeFunctions:
    """Per-node derivative Functions of one phase.

    They depend on the phase's functions and on which of ``t0`` / ``tf`` are free, not on the
    mesh nor on the scaling (passed as the input ``c``), so one compiled copy serves every mesh
    and every set of bounds (see :mod:`freefloat.transcription.jit`).

    Attributes
    ----------
    n_local : int
        Local variables per node: ``nx + nu + 2 + np`` (``t0`` and ``tf`` always present; their
        derivatives are zero when the time is fixed).
    n_outputs : int
        Node outputs ``r_j``: ``nx + n_path + n_integrals``.
    n_constants : int
        Length of ``c``: see :func:`scaling_constants`.
    jacobian : casadi.Function
        ``(v[n_local], s, c) -> nonzeros of dr/dv``, column-major.
    jacobian_rows, jacobian_cols : ndarray of int
        Output and local-variable index of each Jacobian nonzero.
    gradient : casadi.Function
        ``(v, s, c, m[n_outputs]) -> d(m' r)/dv``: with ``m`` the objective's coefficients,
        the node's part of the objective gradient (reverse mode, only through the integrands).
    hessian : casadi.Function
        ``(v, s, c, m[n_outputs]) -> nonzeros of triu(d2(m' r)/dv2)``, column-major.
    hessian_rows, hessian_cols : ndarray of int
        Local-variable indices of each Hessian nonzero (``row <= col``).
    values : casadi.Function
        ``(v, s, c) -> r``: the node outputs themselves. The NLP's objective and nonlinear
        constraints are assembled from them, so that compiled code evaluates them too (in
        CasADi's virtual machine they were a fifth to a third of an iteration on a spatial arm).
    code : str
        What evaluates them: :data:`VIRTUAL_MACHINE`, :data:`QUICK_CODE` or
        :data:`COMPILED_CODE`.
    compile_time : float
        Seconds a solve waited for their compile (``jit=True`` on an empty cache), else 0.
    """

    n_local: int
    n_outputs: int
    n_constants: int
    jacobian: ca.Function
    jacobian_rows: np.ndarray
    jacobian_cols: np.ndarray
    gradient: ca.Function
    hessian: ca.Function
    hessian_rows: np.ndarray
    hessian_cols: np.ndarray
    values: ca.Function
    code: str = VIRTUAL_MACHINE
    compile_time: float = 0.0

    @property
    def compiled_set(self) -> list[ca.Function]:
        """The Functions a compile to C turns into one library each, in :meth:`with_compiled`'s
        order."""
        return [self.jacobian, self.gradient, self.hessian, self.values]

    def with_compiled(
        self, functions: Sequence[ca.Function], code: str = COMPILED_CODE
    ) -> NodeFunctions:
        """A copy that evaluates the compiled ``functions`` (in :attr:`compiled_set` order),
        by ``code``."""
        jacobian, gradient, hessian, values = functions
        return dataclasses.replace(
            self,
            jacobian=jacobian,
            gradient=gradient,
            hessian=hessian,
            values=values,
            code=code,
        )


_CACHE: weakref.WeakKeyDictionary[Phase, NodeFunctions] = weakref.WeakKeyDictionary()


def node_functions(phase: Phase) -> NodeFunctions:
    """The :class:`NodeFunctions` of ``phase``, built on first use and cached with the phase.

    Their compiled libraries are named after a recipe (:func:`freefloat.transcription.jit.
    name_by_recipe`): :func:`_build_node_functions` makes them from the phase's dynamics Function,
    its sizes, name and free times alone, so those and this module's code determine them
    (:func:`code_digest`: its documentation does not).
    """
    if phase not in _CACHE:
        functions = _build_node_functions(phase)
        recipe = _node_recipe(phase)
        for role in ("jacobian", "gradient", "hessian", "values"):
            _jit.name_by_recipe(getattr(functions, role), f"{role}:{recipe}")
        _CACHE[phase] = functions
    return _CACHE[phase]


def _node_recipe(phase: Phase) -> str:
    """What :func:`_build_node_functions` reads from ``phase``, and a digest of its code."""
    shape = (phase.name, phase.n_states, phase.n_controls, phase.n_parameters)
    times = (bool(phase.free_t0), bool(phase.free_tf))
    dynamics = phase.functions.continuous.serialize()
    return f"{_builder_digest()}:{shape!r}:{times!r}:{dynamics}"


@functools.cache
def _builder_digest() -> str:
    """A digest of this module's code, the code that builds the node Functions."""
    return code_digest(Path(__file__).read_text(encoding="utf-8"))


class _WithoutDocstrings(ast.NodeTransformer):
    def visit_Expr(self, node: ast.Expr) -> ast.Expr | None:
        # A bare string statement (a docstring, or one after an assignment) does nothing.
        if isinstance(node.value, ast.Constant) and isinstance(node.value.value, str):
            return None
        return node


def code_digest(source: str) -> str:
    """A digest of what ``source`` does: its syntax tree without docstrings, comments, layout
    or line numbers, so that editing the documentation of the code that builds the node
    Functions does not rename (and so recompile) every robot's libraries."""
    tree = _WithoutDocstrings().visit(ast.parse(source))
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()


def derivative_size(functions: NodeFunctions) -> int:
    """SX instructions of the Jacobian, gradient and Hessian: what :data:`JIT_AUTO_INSTRUCTIONS`
    compares (the values Function is a small part of the same work)."""
    return sum(
        f.n_instructions() for f in (functions.jacobian, functions.gradient, functions.hessian)
    )


def _build_node_functions(phase: Phase) -> NodeFunctions:
    nx, nu, npar = phase.n_states, phase.n_controls, phase.n_parameters
    n_local = nx + nu + 2 + npar
    v = ca.SX.sym("v", n_local)
    s = ca.SX.sym("s")
    n_constants = 2 * (nx + nu + npar) + 4
    c = ca.SX.sym("c", n_constants)
    x_hat, u_hat = v[:nx], v[nx : nx + nu]
    t0_hat, tf_hat, p_hat = v[nx + nu], v[nx + nu + 1], v[nx + nu + 2 :]
    sx, dx = c[:nx], c[nx : 2 * nx]
    su, du = c[2 * nx : 2 * nx + nu], c[2 * nx + nu : 2 * (nx + nu)]
    at = 2 * (nx + nu)
    sp_, dp = c[at : at + npar], c[at + npar : at + 2 * npar]
    time_scale, time_shift, t0_fixed, tf_fixed = (c[n_constants - 4 + i] for i in range(4))
    x = x_hat * sx + dx
    u = u_hat * su + du
    p = p_hat * sp_ + dp
    t0 = t0_hat * time_scale + time_shift if phase.free_t0 else t0_fixed
    tf = tf_hat * time_scale + time_shift if phase.free_tf else tf_fixed
    duration = tf - t0
    xdot, path, integrands = phase.functions.continuous(t0 + duration * s, x, u, p)
    r = ca.vertcat(xdot * duration / sx, path, integrands * duration)
    m = ca.SX.sym("m", r.numel())

    jacobian = ca.jacobian(r, v)
    gradient = ca.gradient(ca.dot(m, r), v)
    hessian = ca.triu(ca.hessian(ca.dot(m, r), v)[0])
    j_rows, j_cols = _pattern(jacobian)
    h_rows, h_cols = _pattern(hessian)
    name = f"{phase.name}_node"
    return NodeFunctions(
        n_local=n_local,
        n_outputs=int(r.numel()),
        n_constants=n_constants,
        jacobian=ca.Function(
            f"{name}_jac", [v, s, c], [_nonzeros(jacobian)], ["v", "s", "c"], ["nz"]
        ),
        jacobian_rows=j_rows,
        jacobian_cols=j_cols,
        gradient=ca.Function(f"{name}_grad", [v, s, c, m], [gradient], ["v", "s", "c", "m"], ["g"]),
        hessian=ca.Function(
            f"{name}_hess", [v, s, c, m], [_nonzeros(hessian)], ["v", "s", "c", "m"], ["nz"]
        ),
        hessian_rows=h_rows,
        hessian_cols=h_cols,
        values=ca.Function(f"{name}_val", [v, s, c], [r], ["v", "s", "c"], ["r"]),
    )


def _pattern(matrix: ca.SX) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each structural nonzero, in CasADi's (column-major) order."""
    sparsity = matrix.sparsity()
    return (
        np.asarray(sparsity.row(), dtype=np.int64),
        np.asarray(sparsity.get_col(), dtype=np.int64),
    )


def _nonzeros(matrix: ca.SX) -> ca.SX:
    """The structural nonzeros of ``matrix`` as a dense column, in column-major order."""
    return ca.sparsity_cast(matrix, ca.Sparsity.dense(matrix.nnz(), 1))
