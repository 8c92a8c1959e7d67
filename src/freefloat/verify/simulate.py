"""Re-simulate a solution: integrate the dynamics under the interpolated optimal control.

The integrator is scipy's ``solve_ivp`` (DOP853, tight tolerances), independent of the
collocation: it only sees the dynamics ``f(t, x, u, p)`` and the control interpolant. It restarts
at every mesh breakpoint, where the control polynomial may jump. Being the phase's own dynamics,
they carry whatever the task put in them: a ``PointToPoint`` with a nonzero total momentum is
simulated under that same (world-axes) momentum, rotated by the simulated base attitude.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from freefloat._core.errors import FreefloatError, ProblemDefinitionError, describe
from freefloat.collocation import barycentric_weights
from freefloat.solution import PhaseSolution, Solution


@dataclass(frozen=True)
class Simulation:
    """Simulated against collocated states of one phase.

    Attributes
    ----------
    time : ndarray, shape (m,)
        Dense, uniform time grid (breakpoints and state points included).
    states : ndarray, shape (m, nx)
        Simulated states.
    collocated : ndarray, shape (m, nx)
        The solution's state polynomials at ``time``.
    point_time : ndarray, shape (n_state_points,)
        Times of the solution's state points.
    point_errors : ndarray, shape (n_state_points, nx)
        ``simulated - collocated`` at the state points (the paper's per-node errors, Figs 5-6).
    max_error : float
        Largest absolute state error at the state points and on the dense grid.
    max_relative_error : float
        Largest error of each state divided by ``1 + max |x|`` of that state.
    final_error : ndarray, shape (nx,)
        Error at ``tf``.
    success : bool
        The integrator reached ``tf``.
    message : str
    """

    time: np.ndarray
    states: np.ndarray
    collocated: np.ndarray
    point_time: np.ndarray
    point_errors: np.ndarray
    max_error: float
    max_relative_error: float
    final_error: np.ndarray
    success: bool
    message: str


def simulate(
    solution: Solution | PhaseSolution,
    problem=None,
    *,
    phase: int | str = 0,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    points: int = 401,
    method: str = "DOP853",
    admissible: bool = True,
    code: str = "auto",
) -> Simulation:
    """Integrate a phase's dynamics under its interpolated control, from its initial state.

    Parameters
    ----------
    solution : Solution or PhaseSolution
        A solution (e.g. ``result.solution``). A PhaseSolution needs ``problem``.
    problem : Problem, optional
        Default: the problem the solution was transcribed from.
    phase : int or str
        Which phase.
    rtol, atol : float
        Integrator tolerances.
    points : int
        Size of the uniform comparison grid.
    method : str
        Any ``solve_ivp`` method; DOP853 (8th order) by default.
    admissible : bool
        Apply the control polynomial projected onto the control bounds (default): the control
        a solution delivers between its nodes (``PhaseSolution.control``). ``False`` applies
        the raw polynomial, which overshoots the bounds next to a bang-bang switch.
    code : {"auto", "vm"}
        What evaluates the dynamics. ``"auto"`` (default): dynamics of at least
        :data:`QUICK_INSTRUCTIONS` instructions run as their C compiled by TinyCC where it is
        installed (:mod:`freefloat.transcription.quick`: the same numbers to the last bit,
        3-4x less per call on the spatial arms), else in CasADi's virtual machine; ``"vm"``:
        the virtual machine.
    """
    if code not in SIMULATION_CODES:
        raise ProblemDefinitionError(
            describe("simulate: code", f"one of {SIMULATION_CODES}", repr(code), 'use "auto".')
        )
    if isinstance(solution, Solution):
        problem = solution.transcription.problem if problem is None else problem
        sol = solution.phase(phase)
    else:
        sol = solution
        if problem is None:
            raise TypeError("simulate(PhaseSolution) needs the problem")
    index = next(i for i, p in enumerate(problem.phases) if p.name == sol.name)
    continuous = problem.phases[index].functions.continuous
    p = np.asarray(sol.parameters, dtype=float)
    duration = sol.tf - sol.t0
    breaks = sol.t0 + duration * np.asarray(sol.mesh.breakpoints)
    grid = np.unique(np.concatenate([np.linspace(sol.t0, sol.tf, points), breaks, sol.time]))

    xdot = _StateDerivative(continuous, quick=code == "auto")

    def rhs_for(k: int):
        control = _ControlPolynomial(sol, k, admissible)

        def rhs(t: float, x: np.ndarray) -> np.ndarray:
            return xdot(t, x, control((t - sol.t0) / duration), p)

        return rhs

    x = np.asarray(sol.states[0], dtype=float)
    states = np.empty((grid.size, x.size))
    states[0] = x
    success, message = True, "reached tf"
    for k in range(sol.mesh.n_intervals):
        lo, hi = breaks[k], breaks[k + 1]
        mask = (grid > lo) & (grid <= hi)
        out = solve_ivp(
            rhs_for(k), (lo, hi), x, method=method, rtol=rtol, atol=atol, t_eval=grid[mask]
        )
        if out.status != 0:
            success, message = False, f"interval {k}: {out.message}"
            states[mask] = np.nan
            break
        states[mask] = out.y.T
        x = out.y[:, -1]
    collocated = sol.state(grid)
    at_points = np.searchsorted(grid, sol.time)
    point_errors = states[at_points] - sol.states
    errors = np.abs(states - collocated)
    scale = 1.0 + np.max(np.abs(sol.states), axis=0)
    return Simulation(
        time=grid,
        states=states,
        collocated=collocated,
        point_time=sol.time,
        point_errors=point_errors,
        max_error=float(np.nanmax(errors)),
        max_relative_error=float(np.nanmax(errors / scale)),
        final_error=states[-1] - sol.states[-1],
        success=success,
        message=message,
    )


SIMULATION_CODES = ("auto", "vm")
"""What may evaluate the dynamics of a simulation (``simulate(code=...)``)."""

QUICK_INSTRUCTIONS = 2000
"""Dynamics of at least this many instructions are evaluated by TinyCC's code under
``code="auto"``. Measured through the buffer of :class:`_StateDerivative`: the 7-joint
satellite's dynamics (5,164 instructions) 47.5 us a call in the virtual machine against 13.7 us,
the 14-joint dual arm's (7,672) 64.5 against 17.6 us, over the 5,000-8,000 calls of a
simulation; the compile takes 0.05-0.07 s once, then the library is cached. The seed's two-link
arm (304 instructions) gains nothing."""


def _quick_copy(function: ca.Function) -> ca.Function | None:
    """``function`` compiled by TinyCC (cached), or None where TinyCC is missing or fails."""
    from freefloat.transcription.quick import compile_quick, quick_compiler

    if function.n_instructions() < QUICK_INSTRUCTIONS or quick_compiler() is None:
        return None
    try:
        return compile_quick([function])[0]
    except (FreefloatError, OSError, RuntimeError):
        # The virtual machine computes the same numbers: a failed compile only costs time.
        return None


class _StateDerivative:
    """``xdot(t, x, u, p)`` of a phase's dynamics, evaluated in place through a CasADi buffer.

    ``solve_ivp`` calls the right-hand side thousands of times. A CasADi Function called from
    Python converts every argument and result: about 90 us a call for the 7-joint satellite's
    dynamics, of which 30 us is the evaluation itself. Here the arguments are written into one
    array that the Function reads in place (``Function.buffer``), and only xdot is computed;
    with ``quick``, by TinyCC's compile of that Function where it pays (:func:`_quick_copy`).
    """

    def __init__(self, continuous: ca.Function, quick: bool = False) -> None:
        symbols = continuous.sx_in()
        sizes = [s.numel() for s in symbols]
        packed = ca.SX.sym("txup", sum(sizes))
        offsets = [0, *itertools.accumulate(sizes)]
        self._slices = [slice(a, b) for a, b in itertools.pairwise(offsets)]
        parts = [
            ca.reshape(packed[where], s.shape)
            for s, where in zip(symbols, self._slices, strict=True)
        ]
        xdot = ca.densify(continuous.call(parts)[0])
        self._function = ca.Function("xdot", [packed], [xdot])
        if quick:
            self._function = _quick_copy(self._function) or self._function
        self._input = np.zeros(offsets[-1])
        self._output = np.zeros(xdot.numel())
        self._buffer, self._evaluate = self._function.buffer()
        # CasADi's wrapper takes the buffer alone (it reads the size from it); its type stub
        # lists the C signature, with the size as a separate argument.
        self._buffer.set_arg(0, memoryview(self._input))  # pyright: ignore[reportCallIssue, reportArgumentType]
        self._buffer.set_res(0, memoryview(self._output))  # pyright: ignore[reportCallIssue, reportArgumentType]

    def __call__(self, *args) -> np.ndarray:
        for where, value in zip(self._slices, args, strict=True):
            self._input[where] = np.ravel(value, order="F")
        self._evaluate()
        return self._output.copy()


class _ControlPolynomial:
    """The control polynomial of one interval, evaluated by the barycentric formula.

    The weights and node values are prepared once, so that each right-hand-side call costs a few
    vector operations (Berrut & Trefethen, SIAM Review 46(3), 2004, eq. 4.2). Times outside the
    interval are clamped to it: the control of interval ``k`` holds up to its right end.
    """

    def __init__(self, sol: PhaseSolution, k: int, admissible: bool = True) -> None:
        ps = sol.scheme.points(sol.mesh.degrees[k])  # type: ignore[attr-defined]
        bounds = sol.control_bounds if admissible else None
        self.low, self.high = (None, None) if bounds is None else bounds
        self.mesh, self.k = sol.mesh, k
        self.nodes = np.asarray(ps.nodes, dtype=float)
        self.weights = barycentric_weights(self.nodes)
        self.values = np.asarray(sol.controls[sol.discretisation.interval_nodes[k]], dtype=float)
        self.lo, self.hi = sol.mesh.breakpoints[k], sol.mesh.breakpoints[k + 1]

    def __call__(self, s: float) -> np.ndarray:
        tau = float(self.mesh.to_tau(self.k, min(max(s, self.lo), self.hi)))
        difference = tau - self.nodes
        exact = np.flatnonzero(np.abs(difference) < 1e-14)
        if exact.size:
            return self._admissible(self.values[exact[0]])
        terms = self.weights / difference
        return self._admissible((terms @ self.values) / terms.sum())

    def _admissible(self, u: np.ndarray) -> np.ndarray:
        return u if self.low is None else np.clip(u, self.low, self.high)
