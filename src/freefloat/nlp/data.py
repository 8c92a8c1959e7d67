"""The data of a nonlinear program ``min f(z) s.t. lbg <= g(z) <= ubg, lbz <= z <= ubz``."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class NLP:
    """A nonlinear program on CasADi symbols, with bounds and a starting point.

    Attributes
    ----------
    z : casadi.MX or casadi.SX
        Decision vector (column), already scaled.
    f : casadi expression
        Objective, scalar.
    g : casadi expression
        Constraint vector.
    lbz, ubz : ndarray
        Bounds of ``z``.
    lbg, ubg : ndarray
        Bounds of ``g``.
    z0 : ndarray
        Starting point.
    g_nonlinear : casadi expression, optional
        The nonlinear part of ``g``: with ``linear_jacobian`` (the constant Jacobian of
        ``g - g_nonlinear``), lets the solver differentiate only what is nonlinear. Both or
        neither.
    linear_jacobian : casadi.DM, optional
        Constant sparse Jacobian of the linear part of ``g``.
    grad_f, jac_g, hess_lag : casadi.Function, optional
        Exact derivatives supplied by the caller, in nlpsol's signatures (``(x, p) -> (f,
        grad_f_x)``, ``(x, p) -> (g, jac_g_x)`` and ``(x, p, lam_f, lam_g) ->
        triu_hess_gamma_x_x``); all or none. The solver uses them instead of differentiating
        ``f`` and ``g`` itself.
    derivative_code : str
        What evaluates the supplied derivatives (e.g. ``"vm"``, CasADi's virtual machine, or
        ``"compiled"``); empty when CasADi differentiates ``f`` and ``g`` itself.
    compile_time : float
        Seconds spent waiting for derivative code to compile while building this NLP.
    """

    z: ca.MX | ca.SX
    f: ca.MX | ca.SX
    g: ca.MX | ca.SX
    lbz: np.ndarray
    ubz: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    z0: np.ndarray
    g_nonlinear: ca.MX | ca.SX | None = None
    linear_jacobian: ca.DM | None = None
    grad_f: ca.Function | None = None
    jac_g: ca.Function | None = None
    hess_lag: ca.Function | None = None
    derivative_code: str = ""
    compile_time: float = 0.0

    @property
    def n_variables(self) -> int:
        """Number of decision variables."""
        return int(self.z.numel())

    @property
    def n_constraints(self) -> int:
        """Number of constraints."""
        return int(self.g.numel())
