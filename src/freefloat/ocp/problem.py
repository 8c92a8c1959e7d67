"""A (multi-phase) optimal control problem: phases and the linkages between them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._core.immutable import Immutable
from freefloat.ocp.constraints import Linkage
from freefloat.ocp.phase import Phase, _call, _typed_tuple


@dataclass(frozen=True)
class LinkageFunction:
    """A compiled linkage: ``function(tf_a, xf_a, t0_b, x0_b)`` with its bounds."""

    linkage: Linkage
    before: int
    after: int
    function: ca.Function
    bounds: tuple[np.ndarray, np.ndarray]


class Problem(Immutable):
    """An optimal control problem in Bolza form: one or more phases and their linkages.

    The objective is the sum over phases of each phase's Mayer term and Lagrange integrals.

    Parameters
    ----------
    phases : Phase or sequence of Phase
        The phases, in time order.
    linkages : sequence of Linkage, optional
        Constraints between the end of one phase and the start of another, e.g.
        ``Linkage.continuity("burn", "coast")``.
    name : str, optional
        Used in reports.
    maximize : bool
        Maximize the objective instead of minimizing it. The objective is written as the math
        says (no sign to flip by hand); ``Result.objective`` is its value, and the costates are
        those of the maximization (the sensitivities of the optimal objective to the state).
    """

    def __init__(
        self,
        phases: Phase | Sequence[Phase],
        linkages: Sequence[Linkage] = (),
        *,
        name: str = "problem",
        maximize: bool = False,
    ) -> None:
        self.name = name
        if not isinstance(maximize, bool):
            raise ProblemDefinitionError(
                describe("problem: maximize", "True or False", maximize, "e.g. maximize=True.")
            )
        self.maximize = maximize
        self.phases: tuple[Phase, ...] = _typed_tuple(phases, Phase, "problem: phases")
        if not self.phases:
            raise ProblemDefinitionError(
                describe("problem: phases", "at least one Phase", "none", "pass a Phase.")
            )
        names = [p.name for p in self.phases]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ProblemDefinitionError(
                describe(
                    "problem: phases",
                    "phases with distinct names",
                    f"duplicate names {duplicates}",
                    "rename the phases.",
                )
            )
        self.linkages: tuple[Linkage, ...] = _typed_tuple(linkages, Linkage, "problem: linkages")
        self.linkage_functions  # noqa: B018  (validate now)
        self._seal()

    def phase_index(self, name: str) -> int:
        """Index of the phase called ``name``."""
        for i, phase in enumerate(self.phases):
            if phase.name == name:
                return i
        raise ProblemDefinitionError(
            describe(
                "phase name",
                f"one of {[p.name for p in self.phases]}",
                name,
                "check the spelling of the phase name.",
            )
        )

    @cached_property
    def linkage_functions(self) -> tuple[LinkageFunction, ...]:
        """The compiled linkages (built once)."""
        result = []
        for link in self.linkages:
            where = f"linkage '{link.name}'"
            a, b = self._linked_index(link.before, where), self._linked_index(link.after, where)
            pa, pb = self.phases[a], self.phases[b]
            tf_a, t0_b = ca.SX.sym("tf_a"), ca.SX.sym("t0_b")
            xf_a, x0_b = ca.SX.sym("xf_a", pa.n_states), ca.SX.sym("x0_b", pb.n_states)
            if link.same_states and pa.n_states != pb.n_states:
                raise ProblemDefinitionError(
                    describe(
                        where,
                        f"phases with the same number of states ('{pa.name}' has {pa.n_states})",
                        f"'{pb.name}' with {pb.n_states}",
                        "write a Linkage with your own function mapping the states.",
                    )
                )
            value = _call(link.function, (tf_a, xf_a, t0_b, x0_b), where)
            n = value.numel()
            function = ca.Function(link.name, [tf_a, xf_a, t0_b, x0_b], [value])
            lo, hi = link.bounds  # type: ignore[misc]
            result.append(LinkageFunction(link, a, b, function, (np.full(n, lo), np.full(n, hi))))
        return tuple(result)

    def _linked_index(self, name: str, where: str) -> int:
        names = [p.name for p in self.phases]
        if name not in names:
            raise ProblemDefinitionError(
                describe(
                    where, f"a phase name among {names}", name, "check the linkage's phase names."
                )
            )
        return names.index(name)

    def __repr__(self) -> str:
        return f"Problem({self.name!r}, phases={[p.name for p in self.phases]})"
