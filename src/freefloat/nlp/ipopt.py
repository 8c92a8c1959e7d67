"""IPOPT through ``casadi.nlpsol``: options, warm starts, statuses.

This module is the only place in freefloat that creates an NLP solver.
"""

from __future__ import annotations

import difflib
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._core.status import Status
from freefloat.nlp.data import NLP
from freefloat.nlp.native_blas import use_native_blas

IPOPT_DEFAULTS: dict[str, Any] = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "max_iter": 3000,
    "linear_solver": "mumps",
    "print_level": 0,
    "sb": "yes",
    "mu_strategy": "adaptive",
}
"""IPOPT options freefloat uses unless told otherwise (exact Hessian, MUMPS)."""

WARM_START_OPTIONS: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_bound_frac": 1e-9,
    "warm_start_slack_bound_frac": 1e-9,
    "warm_start_slack_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-6,
}
"""IPOPT options applied when primal and dual starting values are given."""

# IPOPT return statuses (casadi's `return_status` strings) and what they mean for a user.
_STATUS = {
    "Solve_Succeeded": Status.SOLVED,
    "Solved_To_Acceptable_Level": Status.SOLVED,
    "Feasible_Point_Found": Status.SOLVED,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_WallTime_Exceeded": Status.ITERATION_LIMIT,
    "User_Requested_Stop": Status.INTERRUPTED,
}


# Options that name a file IPOPT would write or read, or a library it would load: a config or
# an options dictionary must never choose those (an attacker's shared object runs its
# constructors on load; an output file may be any path). A solver library can be chosen by the
# person running freefloat, through the environment variable named here.
_FILE_OPTIONS: dict[str, str] = {
    "hsllib": "set the environment variable FREEFLOAT_HSLLIB to the HSL library instead.",
    "pardisolib": "set the environment variable FREEFLOAT_PARDISOLIB to the Pardiso library "
    "instead.",
    "output_file": "IPOPT's log goes to the console with print_level (e.g. 5); redirect it with "
    "the shell.",
    "option_file_name": "give the options themselves (freefloat never reads ipopt.opt files).",
}

# Options IPOPT accepts that its documentation does not list.
_UNDOCUMENTED: dict[str, tuple[Any, ...]] = {"sb": ("string", ("yes", "no"))}

LIBRARY_VARIABLES = {"hsllib": "FREEFLOAT_HSLLIB", "pardisolib": "FREEFLOAT_PARDISOLIB"}
"""Environment variables that choose the HSL and Pardiso libraries (never a config)."""

# IPOPT integers are C ints.
_INT_RANGE = (-(2**31), 2**31 - 1)


def ipopt_options(options: Mapping[str, Any] | None) -> dict[str, Any]:
    """Merge user IPOPT options over :data:`IPOPT_DEFAULTS`, each checked by :func:`check_option`.

    Raises
    ------
    ProblemDefinitionError
        For an option IPOPT does not have, one that names a file or library, or a value of the
        wrong type or outside the option's documented range.
    """
    if options is not None and not isinstance(options, Mapping):
        raise ProblemDefinitionError(
            describe(
                "ipopt options",
                "a mapping of option names to values",
                repr(options),
                "pass e.g. {'tol': 1e-10, 'max_iter': 500}.",
            )
        )
    merged = dict(IPOPT_DEFAULTS)
    for key, value in (options or {}).items():
        merged[key] = check_option(key, value)
    _check_linear_solver(merged)
    return merged


def check_option(key: object, value: object, where: str | None = None) -> Any:
    """The value IPOPT gets for option ``key``; refuse what freefloat does not pass on.

    Every option is checked against the catalogue of the installed IPOPT
    (:mod:`freefloat.nlp._ipopt_catalogue`): numbers must be finite and in the option's range,
    integers integral and within a C int, strings one of the option's values. Options that name
    files or libraries are refused.

    Parameters
    ----------
    key, value
        The option.
    where : str, optional
        How messages name the option (default ``ipopt option 'key'``), e.g. ``file:ipopt.key``.

    Raises
    ------
    ProblemDefinitionError
    """
    from freefloat.nlp._ipopt_catalogue import OPTIONS

    if not isinstance(key, str):
        raise ProblemDefinitionError(
            describe("ipopt options", "option names as strings", key, "use e.g. 'tol'.")
        )
    where = where or f"ipopt option '{key}'"
    if key in _FILE_OPTIONS:
        raise ProblemDefinitionError(
            describe(
                where,
                "an option that names no file or library (freefloat does not let options "
                "choose what IPOPT opens or loads)",
                f"{key} = {_short(value)}",
                _FILE_OPTIONS[key],
            )
        )
    spec = _UNDOCUMENTED.get(key) or OPTIONS.get(key)
    if spec is None:
        close = difflib.get_close_matches(key, [*OPTIONS, *_UNDOCUMENTED], n=1)
        fix = f"did you mean '{close[0]}'?" if close else "see the list of IPOPT's options."
        raise ProblemDefinitionError(describe(where, "an IPOPT option name", _short(key), fix))
    if spec[0] == "string":
        value = _string_option(where, value, spec[1])
        if key == "linear_solver" and value == "custom":
            # A solver object handed to IPOPT in C++, which freefloat never does.
            raise ProblemDefinitionError(
                describe(
                    where,
                    "mumps, spral, or an HSL or Pardiso solver whose library is installed",
                    "'custom' (IPOPT would end Invalid_Option)",
                    "use linear_solver = 'mumps' (the default).",
                )
            )
        return value
    return _number_option(where, value, *spec)


def _short(value: object, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _string_option(where: str, value: object, choices: tuple[str, ...]) -> str:
    if isinstance(value, str) and value.lower() in choices:
        return value.lower()
    raise ProblemDefinitionError(
        describe(where, f"one of {', '.join(choices)}", _short(value), f"e.g. '{choices[0]}'.")
    )


def _number_option(
    where: str,
    value: object,
    kind: str,
    lower: float | None,
    lower_strict: bool,
    upper: float | None,
    upper_strict: bool,
) -> int | float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ProblemDefinitionError(
            describe(where, f"a number ({kind})", _short(value), "write it without quotes.")
        )
    if kind == "integer":
        low, high = _INT_RANGE
        if (isinstance(value, float) and not value.is_integer()) or not low <= value <= high:
            raise ProblemDefinitionError(
                describe(where, f"an integer in [{low}, {high}]", _short(value), "e.g. 500.")
            )
        value = int(value)
    elif not math.isfinite(value):
        raise ProblemDefinitionError(
            describe(where, "a finite number", value, "e.g. 1e-8, or 1e20 for no limit.")
        )
    text = _range_text(kind, lower, lower_strict, upper, upper_strict)
    below = lower is not None and (value <= lower if lower_strict else value < lower)
    above = upper is not None and (value >= upper if upper_strict else value > upper)
    if below or above:
        raise ProblemDefinitionError(describe(where, text, value, "see IPOPT's options."))
    return value


def _range_text(kind, lower, lower_strict, upper, upper_strict) -> str:
    def show(bound: float) -> str:
        return str(int(bound)) if kind == "integer" else f"{bound:g}"

    parts = []
    if lower is not None:
        parts.append(f"{show(lower)} {'<' if lower_strict else '<='} ")
    parts.append("value")
    if upper is not None:
        parts.append(f" {'<' if upper_strict else '<='} {show(upper)}")
    return f"a{'n' if kind == 'integer' else ''} {kind} with {''.join(parts)}"


# Linear solvers IPOPT loads from a separate library at run time, and the option naming it.
_LOADED_SOLVERS = {
    **dict.fromkeys(("ma27", "ma57", "ma77", "ma86", "ma97"), ("hsllib", "libhsl.so")),
    "pardiso": ("pardisolib", "libpardiso.so"),
}


def solver_library(name: str) -> tuple[str, str] | None:
    """``(option, library)`` IPOPT loads for linear solver ``name``, or None (built in).

    The library is the one the environment variable of :data:`LIBRARY_VARIABLES` names, else
    IPOPT's default name, found by the system's dynamic loader (never the working directory).
    """
    if name not in _LOADED_SOLVERS:
        return None
    option, default = _LOADED_SOLVERS[name]
    return option, os.environ.get(LIBRARY_VARIABLES[option]) or default


def _check_linear_solver(options: dict[str, Any]) -> None:
    """Refuse an HSL or Pardiso linear solver whose library cannot be loaded; name the library.

    Without it IPOPT ends ``Invalid_Option`` (ma27, ma57, ma86, pardiso), or crashes the
    interpreter with a segmentation fault (ma97, measured with the casadi wheel). The library
    comes from the environment (:func:`solver_library`) and is written into ``options``.
    """
    import ctypes

    name = options.get("linear_solver")
    library = solver_library(str(name))
    if library is None:
        return
    option, path = library
    try:
        ctypes.CDLL(path)
    except OSError:
        raise ProblemDefinitionError(
            describe(
                f"ipopt option linear_solver={name!r}",
                f"a linear solver whose library is installed ({path} for {name})",
                f"{path} not found",
                "use linear_solver='mumps' (the default), or install it and set "
                f"{LIBRARY_VARIABLES[option]} to its path.",
            )
        ) from None
    options[option] = path


def _rejected_options(options: Mapping[str, Any]) -> list[str]:
    """The ``name=value`` entries IPOPT refuses, found by creating a tiny solver with each alone.

    CasADi's message for a wrongly typed value ("type mismatch") does not name the option.
    """
    x = ca.SX.sym("x")
    quiet = {"print_level": 0, "sb": "yes"}
    rejected = []
    for key, value in options.items():
        try:
            ca.nlpsol(  # type: ignore[call-overload]
                "probe", "ipopt", {"x": x, "f": x**2}, {"ipopt": {**quiet, key: value}}
            )
        except RuntimeError:
            rejected.append(f"{key}={value!r}")
    return rejected


@dataclass(frozen=True)
class NLPResult:
    """What IPOPT returned.

    Attributes
    ----------
    z : ndarray
        Final (scaled) decision vector.
    f : float
        Objective value (scaled objective).
    g : ndarray
        Constraint values.
    lam_z, lam_g : ndarray
        Multipliers of the variable bounds and of the constraints (IPOPT's sign convention:
        the Lagrangian is ``f + lam_g^T g + lam_z^T z``).
    status : Status
    message : str
        IPOPT's return status string.
    iterations : int
    solve_time : float
        Seconds in IPOPT (including derivative evaluations).
    stats : dict
        CasADi's solver statistics.
    """

    z: np.ndarray
    f: float
    g: np.ndarray
    lam_z: np.ndarray
    lam_g: np.ndarray
    status: Status
    message: str
    iterations: int
    solve_time: float
    stats: dict = field(repr=False)


class NLPSolver:
    """An IPOPT solver for one :class:`~freefloat.nlp.NLP`.

    Parameters
    ----------
    nlp : NLP
    options : mapping, optional
        IPOPT options, merged over :data:`IPOPT_DEFAULTS`.
    progress : callable, optional
        Called after every IPOPT iteration with ``(iteration, objective)`` (IPOPT's scaled
        objective); it must be quick. A KeyboardInterrupt raised in it (Ctrl-C, or SIGTERM
        under the command line) stops IPOPT and is raised again by :meth:`solve`; any other
        exception is CasADi's to report.
    expand : bool
        Expand the MX graph to SX before creating the solver. Default False: the NLP is built
        from Functions mapped over the nodes, whose derivatives CasADi maps too, so the MX graph
        stays small; expanding makes each IPOPT iteration about 1.5-2x cheaper but the Hessian
        construction grows with the size of the expanded graph (measured on the seed FFSM with
        80 nodes: build 0.52 s expanded vs 0.11 s not, solve 0.04 s vs 0.08 s; hyper-sensitive
        with 3,200 nodes in degree-200 intervals: build 40 s vs 1.6 s).
    """

    def __init__(
        self,
        nlp: NLP,
        options: Mapping[str, Any] | None = None,
        *,
        expand: bool = False,
        progress: Callable[[int, float], None] | None = None,
    ) -> None:
        self.nlp = nlp
        self.options = ipopt_options(options)
        self._expand = expand
        self._solvers: dict[bool, ca.Function] = {}
        self._iterations = (
            None
            if progress is None
            else _IterationCallback(nlp.n_variables, nlp.n_constraints, progress)
        )

    def _solver(self, warm: bool) -> ca.Function:
        if warm not in self._solvers:
            # IPOPT reads ipopt.opt from the working directory unless told otherwise: a file
            # there could name a library to load. Only the checked options reach IPOPT.
            ipopt = {**self.options, "option_file_name": ""}
            if warm:
                ipopt = {**WARM_START_OPTIONS, **ipopt}
            opts = {
                "ipopt": ipopt,
                "print_time": False,
                "expand": self._expand,
                "error_on_fail": False,
            }
            if self._iterations is not None:
                opts["iteration_callback"] = self._iterations
            nlp: dict[str, Any] = {"x": self.nlp.z, "f": self.nlp.f, "g": self.nlp.g}
            supplied = {
                "grad_f": self.nlp.grad_f,
                "jac_g": self.nlp.jac_g,
                "hess_lag": self.nlp.hess_lag,
            }
            if all(fn is not None for fn in supplied.values()):
                opts.update(supplied)
                # The NLP has no parameters; without this CasADi differentiates f and g once
                # more for their (empty) multipliers, through node Functions that may be
                # compiled code without derivatives.
                opts["calc_lam_p"] = False
                opts["no_nlp_grad"] = True
            elif not self._expand:
                opts.update(_split_derivatives(self.nlp))
            # Before CasADi loads IPOPT's plugin, whose BLAS is fixed once it is loaded.
            use_native_blas()
            try:
                self._solvers[warm] = ca.nlpsol("freefloat_nlp", "ipopt", nlp, opts)  # type: ignore[call-overload]
            except RuntimeError as error:
                culprits = _rejected_options(ipopt)
                where = f"ipopt option {', '.join(culprits)}" if culprits else "ipopt options"
                raise ProblemDefinitionError(
                    describe(
                        where,
                        "option names and values IPOPT accepts",
                        str(error).splitlines()[-1][:300],
                        "check the option names and values against the IPOPT manual.",
                    )
                ) from error
        return self._solvers[warm]

    def build(self, warm: bool = False) -> None:
        """Create the solver now (derivative graphs included), to time it apart from solving.

        ``warm=True`` creates the one :meth:`solve` uses when given multipliers.
        """
        self._solver(warm)

    def solve(
        self,
        z0: np.ndarray | None = None,
        lam_z0: np.ndarray | None = None,
        lam_g0: np.ndarray | None = None,
    ) -> NLPResult:
        """Run IPOPT from ``z0`` (default ``nlp.z0``); with multipliers, warm-start IPOPT."""
        nlp = self.nlp
        warm = lam_z0 is not None and lam_g0 is not None
        solver = self._solver(warm)
        args: dict[str, Any] = {
            "x0": nlp.z0 if z0 is None else z0,
            "lbx": nlp.lbz,
            "ubx": nlp.ubz,
            "lbg": nlp.lbg,
            "ubg": nlp.ubg,
        }
        if warm:
            args["lam_x0"] = lam_z0
            args["lam_g0"] = lam_g0
        start = time.perf_counter()
        if self._iterations is not None:
            self._iterations.count = -1  # IPOPT calls back at iteration 0 too
            self._iterations.interrupted = False
        try:
            out = solver(**args)
        except RuntimeError as error:  # evaluation errors (NaN in user functions, ...)
            elapsed = time.perf_counter() - start
            z = np.asarray(args["x0"], dtype=float).ravel()
            return NLPResult(
                z=z,
                f=float("nan"),
                g=np.full(nlp.n_constraints, np.nan),
                lam_z=np.zeros_like(z),
                lam_g=np.zeros(nlp.n_constraints),
                status=Status.FAILED,
                message=f"IPOPT stopped with an error: {str(error).splitlines()[-1][:300]}",
                iterations=0,
                solve_time=elapsed,
                stats={},
            )
        elapsed = time.perf_counter() - start
        if self._iterations is not None and self._iterations.interrupted:
            raise KeyboardInterrupt
        stats = dict(solver.stats())
        raw = str(stats.get("return_status", "unknown"))
        status = _STATUS.get(raw, Status.FAILED)
        return NLPResult(
            z=np.asarray(out["x"]).ravel(),
            f=float(out["f"]),
            g=np.asarray(out["g"]).ravel(),
            lam_z=np.asarray(out["lam_x"]).ravel(),
            lam_g=np.asarray(out["lam_g"]).ravel(),
            status=status,
            message=raw,
            iterations=int(stats.get("iter_count", 0)),
            solve_time=elapsed,
            stats=stats,
        )


class _IterationCallback(ca.Callback):
    """IPOPT's per-iteration callback (CasADi ``iteration_callback``): counts and reports."""

    def __init__(self, n_x: int, n_g: int, report: Callable[[int, float], None]) -> None:
        ca.Callback.__init__(self)
        self.n_x, self.n_g, self.report, self.count = n_x, n_g, report, -1
        self.construct("freefloat_iterations", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.n_x)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.n_g)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        self.count += 1
        try:
            self.report(self.count, float(arg[ca.nlpsol_out().index("f")]))
        except KeyboardInterrupt:
            # A Ctrl-C or SIGTERM that lands in this Python callback would be swallowed by
            # CasADi and IPOPT would go on: ask IPOPT to stop, and raise after it has.
            self.interrupted = True
            return [1]
        return [0]

    interrupted: bool = False


def _split_derivatives(nlp: NLP) -> dict[str, ca.Function]:
    """Custom ``jac_g`` and ``hess_lag`` Functions that differentiate only the nonlinear part.

    ``J = A + d(g_nonlinear)/dz`` with ``A`` the constant Jacobian of the linear part; the
    Hessian of the Lagrangian ignores the linear part, which contributes nothing. CasADi then
    colours only the nonlinear sparsity (block-diagonal per node) instead of the whole ``g``.
    Measured on the 7-joint satellite arm, 24 nodes: 53 ms -> 21 ms per Jacobian evaluation
    (the Hessian is unchanged, 55 ms).
    """
    z, g, f, g_nonlinear = nlp.z, nlp.g, nlp.f, nlp.g_nonlinear
    if nlp.linear_jacobian is None or not isinstance(g_nonlinear, ca.MX):
        return {}
    assert isinstance(z, ca.MX) and isinstance(g, ca.MX) and isinstance(f, ca.MX)
    p = ca.MX.sym("p", 0, 1)
    jacobian = nlp.linear_jacobian + ca.jacobian(g_nonlinear, z)
    jac_g = ca.Function("nlp_jac_g", [z, p], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    lagrangian = lam_f * f + ca.dot(lam_g, g_nonlinear)
    hessian = ca.triu(ca.hessian(lagrangian, z)[0])
    hess_lag = ca.Function(
        "nlp_hess_l",
        [z, p, lam_f, lam_g],
        [hessian],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return {"jac_g": jac_g, "hess_lag": hess_lag}
