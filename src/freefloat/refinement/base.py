"""The contract between the solve driver and a mesh refiner.

A refiner is a frozen strategy object (diffrax / optimistix style): the driver owns the loop and
calls ``init`` once, then ``step`` after every NLP solve. A refiner must

* be a pure function of (problem, solution, meshes, state): no hidden mutation, so the same
  inputs give the same decision;
* return a :class:`RefinementStep` whose ``errors`` hold one array per phase with one entry per
  mesh interval (the estimate it compared with its tolerance);
* set ``done=True`` when every interval meets the tolerance, and otherwise propose new meshes;
* never propose the meshes it was given (that would cycle); return ``done=True`` with
  ``converged=False`` and a ``reason`` when it cannot improve further.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from freefloat.mesh import Mesh
from freefloat.ocp import Problem
from freefloat.solution import Solution


@dataclass(frozen=True)
class RefinementStep:
    """A refiner's decision after one solve.

    Attributes
    ----------
    done : bool
        Stop the loop.
    converged : bool
        Every interval meets the tolerance.
    meshes : tuple of Mesh or None
        The meshes to solve on next (None when done).
    errors : tuple of ndarray
        Error estimate per interval, one array per phase.
    state : Any
        Whatever the refiner carries to its next step (e.g. hysteresis counters).
    reason : str
        Why it stopped, when ``done`` without convergence.
    actions : dict of str to int
        What the refiner decided, counted over the phases' intervals (e.g. ``{"p": 3, "h": 1,
        "merge": 2}``); the driver copies it into the mesh history.
    components : tuple of ndarray
        Per phase, the index of the state or control component whose error was largest in each
        interval (empty when the refiner does not say).
    """

    done: bool
    converged: bool
    meshes: tuple[Mesh, ...] | None
    errors: tuple[np.ndarray, ...]
    state: Any = None
    reason: str = ""
    actions: dict[str, int] = field(default_factory=dict)
    components: tuple[np.ndarray, ...] = ()

    @property
    def max_error(self) -> float:
        """Largest error over every interval of every phase."""
        values = [float(np.max(e)) for e in self.errors if np.size(e)]
        return max(values) if values else 0.0


@runtime_checkable
class Refiner(Protocol):
    """A mesh refinement strategy (see the module docstring for the contract)."""

    # Read-only, so a frozen dataclass (every refiner here) satisfies the protocol for pyright.
    @property
    def tolerance(self) -> float: ...

    def init(self, problem: Problem, meshes: tuple[Mesh, ...]) -> Any:
        """State before the first solve."""
        ...

    def step(
        self, problem: Problem, solution: Solution, meshes: tuple[Mesh, ...], state: Any
    ) -> RefinementStep:
        """Estimate the error of ``solution`` and decide what to solve next."""
        ...
