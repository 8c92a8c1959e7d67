"""Problem x Mesh x Scheme -> NLP with a documented decision-vector layout; builds, never solves."""

from freefloat.transcription.blocks import ConstraintBlock, RowMap
from freefloat.transcription.bound_windows import BoundWindow
from freefloat.transcription.derivatives import Derivatives
from freefloat.transcription.discretisation import Discretisation, discretise
from freefloat.transcription.layout import NLPLayout, PhaseLayout, PhaseValues
from freefloat.transcription.schemes import Gauss, Radau, Scheme
from freefloat.transcription.transcribe import Transcription, guess_values, transcribe

__all__ = [
    "BoundWindow",
    "ConstraintBlock",
    "Derivatives",
    "Discretisation",
    "Gauss",
    "NLPLayout",
    "PhaseLayout",
    "PhaseValues",
    "Radau",
    "RowMap",
    "Scheme",
    "Transcription",
    "discretise",
    "guess_values",
    "transcribe",
]
