"""The record the registry keeps for each reference problem."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from freefloat.mesh import Mesh
from freefloat.ocp import Problem

KINDS = ("smooth", "bang-bang", "singular", "state-constrained")
"""Solution classes of the library problems: how fast a fixed mesh can converge on them."""


@dataclass(frozen=True)
class ReferenceProblem:
    """A library problem with its trusted optimal objective and a fixed mesh that reaches it.

    Attributes
    ----------
    name : str
        Registry key, e.g. ``"hyper_sensitive_10000"``.
    title : str
        Human-readable name.
    build : callable
        ``() -> Problem``; a fresh :class:`~freefloat.Problem` on every call.
    reference : float
        ``J*`` of *this* version of the problem, as freefloat's objective (a maximisation written
        as the minimisation of the negative has a negative reference).
    source : str
        Citation of the reference value.
    kind : str
        One of :data:`KINDS`: ``"smooth"`` problems allow spectral accuracy; the others converge
        only algebraically (typically ``O(h)``) on a fixed mesh.
    fixed_mesh : Mesh
        A mesh on which freefloat's Radau scheme reaches ``fixed_mesh_rtol``.
    fixed_mesh_rtol : float
        Bound on ``|J - J*| / |J*|`` that ``fixed_mesh`` achieves (measured, with a margin; the
        reason for its size is in ``notes``).
    notes : str
        Justification of ``fixed_mesh`` and ``fixed_mesh_rtol``, and version caveats.
    """

    name: str
    title: str
    build: Callable[[], Problem]
    reference: float
    source: str
    kind: str
    fixed_mesh: Mesh
    fixed_mesh_rtol: float
    notes: str = ""

    def __post_init__(self) -> None:
        # Our own invariant (the library is written by us, not by users).
        assert self.kind in KINDS, self.kind
        assert self.fixed_mesh_rtol > 0, self.fixed_mesh_rtol

    def relative_error(self, objective: float) -> float:
        """``|objective - reference| / |reference|``."""
        return abs(objective - self.reference) / abs(self.reference)
