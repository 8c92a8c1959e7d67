"""Why a solve failed, in the problem's own names.

IPOPT reports ``Infeasible_Problem_Detected`` or ``Invalid_Number_Detected`` about an anonymous
constraint vector. These helpers read the NLP result back through the transcription layout
(:mod:`freefloat.transcription.layout`) and name what went wrong: the most violated constraint
blocks ("defects of state 'x'", a path constraint, an event, a linkage, with the phase, node and
time), and the first node where the user's functions return NaN or inf.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from freefloat.solution import Solution
from freefloat.transcription import ConstraintBlock


@dataclass(frozen=True)
class Violation:
    """One named constraint at its worst point.

    Attributes
    ----------
    phase : str
        Phase name (``""`` for a linkage).
    constraint : str
        What is violated, e.g. ``"defects of state 'x'"``, ``"path constraint 'reach'"``.
    amount : float
        Distance of ``g`` outside its bounds (in the NLP's scaling; 0 when satisfied).
    node : int or None
        Collocation node (or interval for Gauss quadrature rows) of the worst entry.
    time : float or None
        Time of that node, s.
    """

    phase: str
    constraint: str
    amount: float
    node: int | None = None
    time: float | None = None

    def __str__(self) -> str:
        where = f"phase '{self.phase}': " if self.phase else ""
        at = "" if self.node is None else f" at node {self.node}"
        if self.time is not None:
            at += f" (t={self.time:.6g})"
        return f"{where}{self.constraint}{at} violated by {self.amount:.3g}"


def _rows(solution: Solution) -> list[tuple[str, str, slice, np.ndarray | None]]:
    """(phase, label, entries of g, time of each entry or None) of every named constraint.

    Read from the transcription's constraint blocks: each component of a block (a state's
    defects, one path constraint, ...) is one named constraint, its entries strided through the
    block's rows; entries at collocation nodes have a time.
    """
    transcription = solution.transcription
    values = transcription.layout.unpack(np.asarray(solution.nlp.z, dtype=float))
    found: list[tuple[str, str, slice, np.ndarray | None]] = []
    for layout, v in zip(transcription.layout.phases, values, strict=True):
        times = v.t0 + np.asarray(layout.node_s) * (v.tf - v.t0)
        for block in layout.blocks:
            found += _named(layout.name, block, times)
    for block in transcription.layout.linkage_blocks:
        found += _named("", block, None)
    return found


def _named(
    phase: str, block: ConstraintBlock, times: np.ndarray | None
) -> list[tuple[str, str, slice, np.ndarray | None]]:
    """The named constraints of one block."""
    rows, stride = block.rows, block.row_map.n_components
    at = times if block.row_map.entries == "node" else None
    return [
        (phase, label, slice(rows.start + i, rows.stop, stride), at)
        for i, label in enumerate(block.row_map.labels)
    ]


def violated_constraints(solution: Solution, top: int = 5, tol: float = 1e-6) -> list[Violation]:
    """The ``top`` most violated named constraint blocks at the NLP's final point.

    Parameters
    ----------
    solution : Solution
        A solution built from any NLP result (also a failed or infeasible one).
    top : int
        How many to return, worst first.
    tol : float
        Violations at or below this are not reported.

    Returns
    -------
    list of Violation
        Empty when every constraint holds within ``tol`` (or ``g`` is unavailable).
    """
    nlp = solution.transcription.nlp
    g = np.asarray(solution.nlp.g, dtype=float).ravel()
    if g.size != nlp.n_constraints or not np.isfinite(g).any():
        return []
    lbg, ubg = np.asarray(nlp.lbg, dtype=float), np.asarray(nlp.ubg, dtype=float)
    excess = np.maximum(lbg - g, g - ubg)
    excess = np.where(np.isnan(g), math.inf, np.maximum(excess, 0.0))
    found: list[Violation] = []
    for phase, label, block, times in _rows(solution):
        values = excess[block]
        if values.size == 0:
            continue
        worst = int(np.argmax(values))
        amount = float(values[worst])
        if amount <= tol:
            continue
        node = worst if times is not None else (worst if values.size > 1 else None)
        time = float(times[worst]) if times is not None and worst < times.size else None
        found.append(Violation(phase, label, amount, node, time))
    found.sort(key=lambda v: -v.amount)
    return found[:top]


@dataclass(frozen=True)
class InvalidValue:
    """Where a user's function returned NaN or inf.

    Attributes
    ----------
    phase : str
    function : str
        ``"dynamics of state 'x'"``, ``"path constraint 'c'"`` or ``"lagrange 'cost'"``.
    node : int
    time : float
    value : float
    """

    phase: str
    function: str
    node: int
    time: float
    value: float

    def __str__(self) -> str:
        return (
            f"phase '{self.phase}': {self.function} is {self.value} at node {self.node} "
            f"(t={self.time:.6g})"
        )


def invalid_values(solution: Solution, z: np.ndarray | None = None) -> list[InvalidValue]:
    """The first node of each phase where dynamics, path constraints or integrands are not finite.

    Parameters
    ----------
    solution : Solution
    z : ndarray, optional
        Scaled decision vector to evaluate at (default: the NLP's final point).
    """
    transcription = solution.transcription
    point = np.asarray(solution.nlp.z if z is None else z, dtype=float)
    found: list[InvalidValue] = []
    if point.size != transcription.layout.n_variables or not np.isfinite(point).all():
        return found
    values = transcription.layout.unpack(point)
    for phase, layout, v in zip(
        transcription.problem.phases, transcription.layout.phases, values, strict=True
    ):
        functions = phase.functions
        times = v.t0 + np.asarray(layout.node_s) * (v.tf - v.t0)
        x = np.asarray(v.states)[np.asarray(layout.node_state_points)]
        n = times.size
        if n == 0:
            continue
        outputs = functions.continuous.map(n)(
            times[None, :], x.T, np.asarray(v.controls).T, np.asarray(v.parameters)
        )
        names = (
            [f"dynamics of state '{s}'" for s in phase.state_names],
            [f"path constraint '{s}'" for s in functions.path_names],
            [f"lagrange '{s}'" for s in functions.integral_names],
        )
        for output, labels in zip(outputs, names, strict=False):
            array = np.asarray(output, dtype=float).reshape(len(labels), n) if labels else None
            if array is None:
                continue
            bad = np.argwhere(~np.isfinite(array))
            if bad.size:
                row, col = (int(i) for i in bad[bad[:, 1].argmin()])
                found.append(
                    InvalidValue(
                        phase.name, labels[row], col, float(times[col]), float(array[row, col])
                    )
                )
                break
    return found


def explain(solution: Solution) -> str:
    """One sentence naming why the NLP of ``solution`` failed, or ``""`` if nothing is found.

    Non-finite values of the user's functions (at the final point, else at the starting point)
    come first; otherwise the most violated named constraints.
    """
    bad = invalid_values(solution) or invalid_values(solution, solution.transcription.nlp.z0)
    if bad:
        return "non-finite value: " + "; ".join(str(b) for b in bad)
    worst = violated_constraints(solution)
    if worst:
        return "most violated constraints: " + "; ".join(str(w) for w in worst)
    return ""


__all__ = ["InvalidValue", "Violation", "explain", "invalid_values", "violated_constraints"]
