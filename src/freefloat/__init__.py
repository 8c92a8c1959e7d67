"""freefloat: optimal trajectories for free-floating space robots.

hp-adaptive Radau pseudospectral collocation (and the Gauss pseudospectral baseline) for general
optimal control problems in Bolza form, with free-floating multi-arm manipulator models.

The rooms ``robots``, ``models``, ``problems`` and ``refinement`` are imported on first use
(``ff.robots.seed_two_link()``), so ``import freefloat`` stays fast.
"""

from __future__ import annotations

import importlib
from typing import Any

from freefloat._core import (
    ConfigError,
    FreefloatError,
    ModelError,
    ProblemDefinitionError,
    SolverError,
    Status,
)
from freefloat._solve import DEFAULT_MESH, Limits, MeshIteration, Result, solve
from freefloat._version import __version__
from freefloat.mesh import Mesh
from freefloat.problem import (
    BoundaryConstraint,
    Control,
    Guess,
    Linkage,
    Parameter,
    PathConstraint,
    Phase,
    Problem,
    State,
)
from freefloat.refinement import HOnly, HPAdaptive, PHAdaptive, POnly
from freefloat.solution import PhaseSolution, Solution
from freefloat.transcription import Derivatives, Gauss, Radau

_LAZY_ROOMS = ("models", "robots", "problems", "refinement", "collocation")

__all__ = [
    "DEFAULT_MESH",
    "BoundaryConstraint",
    "ConfigError",
    "Control",
    "Derivatives",
    "FreefloatError",
    "Gauss",
    "Guess",
    "HOnly",
    "HPAdaptive",
    "Limits",
    "Linkage",
    "Mesh",
    "MeshIteration",
    "ModelError",
    "PHAdaptive",
    "POnly",
    "Parameter",
    "PathConstraint",
    "Phase",
    "PhaseSolution",
    "Problem",
    "ProblemDefinitionError",
    "Radau",
    "Result",
    "Solution",
    "SolverError",
    "State",
    "Status",
    "__version__",
    "solve",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY_ROOMS:
        return importlib.import_module(f"freefloat.{name}")
    raise AttributeError(f"module 'freefloat' has no attribute {name!r}")
