"""freefloat: optimal trajectories for free-floating space robots.

hp-adaptive Radau pseudospectral collocation (and the Gauss pseudospectral baseline) for general
optimal control problems in Bolza form, with free-floating multi-arm manipulator models.

The rooms ``robots``, ``models``, ``problems``, ``refinement``, ``collocation``, ``planning``,
``verify``, ``plotting``, ``io`` and ``sweep`` are imported on first use
(``ff.robots.seed_two_link()``, ``ff.planning.PointToPoint``), so ``import freefloat`` stays
fast and does not load matplotlib or Dask.
"""

import importlib as _importlib

from freefloat._core import (
    ConfigError,
    FreefloatError,
    ModelError,
    ProblemDefinitionError,
    SolverError,
    Status,
)
from freefloat._solve import DEFAULT_MESH, Limits, MeshIteration, Result, StopReason, solve
from freefloat._version import __version__
from freefloat.mesh import Mesh
from freefloat.ocp import (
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
from freefloat.refinement import HOnly, HPAdaptive, Method, PHAdaptive, POnly, get_method
from freefloat.solution import PhaseSolution, Solution
from freefloat.transcription import Derivatives, Gauss, Radau

_LAZY_ROOMS = (
    "collocation",
    "io",
    "models",
    "planning",
    "plotting",
    "problems",
    "refinement",
    "robots",
    "sweep",
    "verify",
)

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
    "Method",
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
    "StopReason",
    "__version__",
    "get_method",
    "solve",
]


def __getattr__(name: str) -> object:
    if name in _LAZY_ROOMS:
        return _importlib.import_module(f"freefloat.{name}")
    raise AttributeError(f"module 'freefloat' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*__all__, *_LAZY_ROOMS})
