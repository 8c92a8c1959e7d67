"""NLP data and the one place that calls IPOPT (``casadi.nlpsol``)."""

from freefloat.nlp.data import NLP
from freefloat.nlp.ipopt import IPOPT_DEFAULTS, NLPResult, NLPSolver, ipopt_options

__all__ = ["IPOPT_DEFAULTS", "NLP", "NLPResult", "NLPSolver", "ipopt_options"]
