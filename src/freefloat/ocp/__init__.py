"""What a user declares: phases, variables, constraints, costs, guesses and linkages.

Knows nothing of meshes, solvers or robots.
"""

from freefloat.ocp.constraints import BoundaryConstraint, Linkage, PathConstraint
from freefloat.ocp.guess import Guess
from freefloat.ocp.phase import Phase, PhaseFunctions
from freefloat.ocp.problem import LinkageFunction, Problem
from freefloat.ocp.scaling import automatic_scale, variable_scales
from freefloat.ocp.variables import Control, Parameter, State

__all__ = [
    "BoundaryConstraint",
    "Control",
    "Guess",
    "Linkage",
    "LinkageFunction",
    "Parameter",
    "PathConstraint",
    "Phase",
    "PhaseFunctions",
    "Problem",
    "State",
    "automatic_scale",
    "variable_scales",
]
