"""Error estimates and mesh refiners, as strategy objects the solve driver calls.

* Refiners (frozen dataclasses, the protocol of :mod:`freefloat.refinement.base`):
  :class:`HPAdaptive` (the seed paper's hp rule), :class:`PHAdaptive` (Patterson-Hager-Rao ph,
  with mesh reduction; the default), :class:`POnly` (the GPM baseline with ``Gauss``),
  :class:`HOnly`.
* Error estimates: :class:`MidpointResidual` (the paper's), :class:`IntegrationError`
  (Patterson-Hager-Rao).
* By name: :func:`get_refiner`, :data:`REFINERS`, :func:`get_estimate`; the command line's
  named methods (a scheme and a refiner): :func:`get_method`, :data:`METHODS`.
"""

from freefloat.refinement._common import RefinerState
from freefloat.refinement._intervals import PhasePolynomials
from freefloat.refinement.base import RefinementStep, Refiner
from freefloat.refinement.estimates import (
    ESTIMATES,
    ErrorEstimate,
    IntegrationError,
    IntervalErrors,
    MidpointResidual,
)
from freefloat.refinement.hp_adaptive import HPAdaptive
from freefloat.refinement.ph_adaptive import PHAdaptive
from freefloat.refinement.registry import (
    DEFAULT_REFINER,
    METHODS,
    REFINERS,
    Method,
    get_estimate,
    get_method,
    get_refiner,
)
from freefloat.refinement.simple import HOnly, POnly

__all__ = [
    "DEFAULT_REFINER",
    "ESTIMATES",
    "METHODS",
    "REFINERS",
    "ErrorEstimate",
    "HOnly",
    "HPAdaptive",
    "IntegrationError",
    "IntervalErrors",
    "Method",
    "MidpointResidual",
    "PHAdaptive",
    "POnly",
    "PhasePolynomials",
    "RefinementStep",
    "Refiner",
    "RefinerState",
    "get_estimate",
    "get_method",
    "get_refiner",
]
