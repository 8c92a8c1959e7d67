"""Refiners and error estimates by name: the one registry configuration files and the CLI use."""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping
from typing import Any

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.refinement.base import Refiner
from freefloat.refinement.estimates import ESTIMATES, ErrorEstimate
from freefloat.refinement.hp_adaptive import HPAdaptive
from freefloat.refinement.ph_adaptive import PHAdaptive
from freefloat.refinement.simple import HOnly, POnly

REFINERS: dict[str, type] = {
    "hp-adaptive": HPAdaptive,
    "ph-adaptive": PHAdaptive,
    "p-only": POnly,
    "h-only": HOnly,
}
"""Refiner classes by name: ``"hp-adaptive"`` (the seed paper), ``"ph-adaptive"``
(Patterson-Hager-Rao, the default), ``"p-only"`` (GPM baseline with Gauss), ``"h-only"``."""

DEFAULT_REFINER = "ph-adaptive"
"""Name of the refiner used when a configuration asks for adaptive refinement without naming one.

PHAdaptive: on the library problems it meets 1e-6 to 1e-8 in fewer mesh iterations and with
fewer points than the paper's rule (``benchmarks/results/refinement.md``).
"""


def _normalise(name: str) -> str:
    return name.strip().lower().replace("_", "-").replace(" ", "-")


def _suggest(name: str, choices: list[str]) -> str:
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.5)
    hint = f"did you mean '{close[0]}'? " if close else ""
    return f"{hint}choose one of {choices}."


def get_estimate(name: str | ErrorEstimate, /, **options: Any) -> ErrorEstimate:
    """An error estimate by name (``"midpoint-residual"``, ``"integration-error"``).

    ``name`` is positional-only, so that an option called ``name`` is reported as an unknown
    option rather than a ``TypeError`` ("got multiple values for argument").
    """
    if isinstance(name, ErrorEstimate) and not isinstance(name, str):
        return name
    if not isinstance(name, str):
        raise ProblemDefinitionError(
            describe("estimate", "a name or an ErrorEstimate", name, _suggest("", [*ESTIMATES]))
        )
    key = _normalise(name)
    if key not in ESTIMATES:
        raise ProblemDefinitionError(
            describe("estimate", f"one of {list(ESTIMATES)}", name, _suggest(key, [*ESTIMATES]))
        )
    return _construct(ESTIMATES[key], f"estimate '{key}'", options)


def get_refiner(name: str, /, **options: Any) -> Refiner:
    """A refiner by name, with its options as keywords.

    Parameters
    ----------
    name : str
        One of :data:`REFINERS` (case, ``_`` and ``-`` do not matter); ``"default"`` gives
        :data:`DEFAULT_REFINER`. Positional-only: ``get_refiner("hp-adaptive", **{"name": 1})``
        reports ``name`` as an unknown option instead of raising a ``TypeError``.
    **options
        Fields of the refiner (``tolerance=1e-6``, ``max_degree=12``, ...). ``estimate`` may be
        a name, a mapping ``{"name": ..., **options}`` or an :class:`ErrorEstimate`.

    Raises
    ------
    ProblemDefinitionError
        For an unknown name (with the nearest valid one) or option.

    Examples
    --------
    >>> get_refiner("hp-adaptive", tolerance=1e-4, r_max=3.0).r_max
    3.0
    """
    if not isinstance(name, str):
        raise ProblemDefinitionError(
            describe("refiner", "a refiner name", name, _suggest("", [*REFINERS]))
        )
    key = _normalise(name)
    key = DEFAULT_REFINER if key == "default" else key
    if key not in REFINERS:
        raise ProblemDefinitionError(
            describe("refiner", f"one of {list(REFINERS)}", name, _suggest(key, [*REFINERS]))
        )
    options = dict(options)
    if "estimate" in options:
        spec = options["estimate"]
        if isinstance(spec, Mapping):
            spec = dict(spec)
            options["estimate"] = get_estimate(spec.pop("name", ""), **spec)
        else:
            options["estimate"] = get_estimate(spec)
    return _construct(REFINERS[key], f"refiner '{key}'", options)


def _construct(cls: type, where: str, options: dict[str, Any]) -> Any:
    fields = [f.name for f in dataclasses.fields(cls) if f.init]
    for option in options:
        if option not in fields:
            raise ProblemDefinitionError(
                describe(f"{where}: option", f"one of {fields}", option, _suggest(option, fields))
            )
    return cls(**options)


METHODS: dict[str, tuple[str, str]] = {
    "hp-radau": ("radau", "hp-adaptive"),
    "ph-radau": ("radau", "ph-adaptive"),
    "gpm": ("gauss", "p-only"),
    "p-radau": ("radau", "p-only"),
    "h-radau": ("radau", "h-only"),
}
"""Named methods, ``name -> (scheme, refiner)``: the names of the command line's ``--method``.

``hp-radau`` is the seed paper's hp-RPM, ``gpm`` its Gauss pseudospectral baseline (one
interval whose degree is raised), ``ph-radau`` the ph method of Patterson, Hager & Rao (2015).
"""


@dataclasses.dataclass(frozen=True)
class Method:
    """A transcription scheme and a refiner, as :func:`freefloat.solve` takes them.

    ``ff.solve(problem, mesh, scheme=m.scheme, refiner=m.refiner)``, or unpacked:
    ``scheme, refiner = ff.get_method("gpm", tolerance=1e-6)``.
    """

    name: str
    scheme: Any
    refiner: Refiner

    def __iter__(self):
        return iter((self.scheme, self.refiner))


def get_method(name: str, /, *, control_continuity: bool = False, **options: Any) -> Method:
    """A named method (:data:`METHODS`): its scheme and its refiner with ``options``.

    Parameters
    ----------
    name : str
        ``"hp-radau"``, ``"ph-radau"``, ``"gpm"``, ``"p-radau"`` or ``"h-radau"``.
    control_continuity : bool
        Radau only: the control's continuity constraints (see :class:`freefloat.Radau`).
    **options
        Options of the refiner, e.g. ``tolerance=1e-6``.

    Examples
    --------
    >>> scheme, refiner = get_method("gpm", tolerance=1e-6)
    >>> type(scheme).__name__, type(refiner).__name__, refiner.tolerance
    ('Gauss', 'POnly', 1e-06)
    """
    from freefloat.transcription import Gauss, Radau

    key = _normalise(name) if isinstance(name, str) else name
    if key not in METHODS:
        raise ProblemDefinitionError(
            describe("method", f"one of {list(METHODS)}", name, _suggest(str(key), [*METHODS]))
        )
    scheme_name, refiner_name = METHODS[key]
    if scheme_name == "gauss":
        if control_continuity:
            raise ProblemDefinitionError(
                describe(
                    f"method '{key}': control_continuity",
                    "False (a Gauss scheme has no control continuity constraints)",
                    control_continuity,
                    "drop it, or use a Radau method.",
                )
            )
        scheme = Gauss()
    else:
        scheme = Radau(control_continuity=control_continuity)
    return Method(key, scheme, get_refiner(refiner_name, **options))
