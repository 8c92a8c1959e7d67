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
    """A compiled linkage: ``function(tf_a, xf_a, t0_b, x0_b, p_a, p_b)`` with its bounds.

    Every compiled linkage takes the two phases' whole parameter vectors (``p_a`` of
    ``before``, ``p_b`` of ``after``), whether or not the user's function reads them, so that
    the transcription calls each one the same way.
    """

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
        _check_distinct([p.name for p in self.phases], "problem: phases", "phases")
        self.linkages: tuple[Linkage, ...] = _typed_tuple(linkages, Linkage, "problem: linkages")
        _check_distinct([link.name for link in self.linkages], "problem: linkages", "linkages")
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
        return tuple(self._compiled(link) for link in self.linkages)

    def _compiled(self, link: Linkage) -> LinkageFunction:
        where = f"linkage '{link.name}'"
        a, b = self._linked_index(link.before, where), self._linked_index(link.after, where)
        pa, pb = self.phases[a], self.phases[b]
        if link.same_states and pa.n_states != pb.n_states:
            raise ProblemDefinitionError(
                describe(
                    where,
                    f"phases with the same number of states ('{pa.name}' has {pa.n_states})",
                    f"'{pb.name}' with {pb.n_states}",
                    "write a Linkage with your own function mapping the states.",
                )
            )
        tf_a, t0_b = ca.SX.sym("tf_a"), ca.SX.sym("t0_b")
        xf_a, x0_b = ca.SX.sym("xf_a", pa.n_states), ca.SX.sym("x0_b", pb.n_states)
        p_a, p_b = ca.SX.sym("p_a", pa.n_parameters), ca.SX.sym("p_b", pb.n_parameters)
        args: tuple = (tf_a, xf_a, t0_b, x0_b)
        if link.parameters:
            names = link.parameter_names
            if names is None:
                args += (p_a, p_b)
            else:
                args += (
                    _selected(p_a, pa, names[0], where),
                    _selected(p_b, pb, names[1], where),
                )
        value = _call(link.function, args, where)
        n = value.numel()
        function = ca.Function(link.name, [tf_a, xf_a, t0_b, x0_b, p_a, p_b], [value])
        lo, hi = link.bounds  # type: ignore[misc]
        return LinkageFunction(link, a, b, function, (np.full(n, lo), np.full(n, hi)))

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


def _selected(p: ca.SX, phase: Phase, names: tuple[str, ...], where: str) -> ca.SX:
    """The entries of ``phase``'s parameter vector ``p`` called ``names``, in that order."""
    declared = [q.name for q in phase.parameters]
    for name in names:
        if name not in declared:
            raise ProblemDefinitionError(
                describe(
                    f"{where}: parameter '{name}' of phase '{phase.name}'",
                    f"a parameter of that phase, one of {declared}"
                    if declared
                    else "a parameter of that phase, which declares none",
                    name,
                    "check the spelling, or declare it in the phase's parameters=[...].",
                )
            )
    return ca.vertcat(*(p[declared.index(name)] for name in names)) if names else ca.SX(0, 1)


def _check_distinct(names: list[str], where: str, what: str) -> None:
    """Raise unless ``names`` are distinct (they name rows and multipliers of the NLP)."""
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ProblemDefinitionError(
            describe(
                where,
                f"{what} with distinct names",
                f"duplicate names {duplicates}",
                f"rename the {what}.",
            )
        )
