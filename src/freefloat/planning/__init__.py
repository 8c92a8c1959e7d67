"""Free-floating manipulator planning problems built from a robot model and a task."""

from freefloat.planning.capture import (
    Capture,
    CaptureReport,
    CaptureTolerances,
    CaptureWeights,
    capture_report,
)
from freefloat.planning.detumble import CaptureAndDetumble, DetumbleWeights
from freefloat.planning.point_to_point import (
    CostTerms,
    EndEffectorTarget,
    PointToPoint,
    Weights,
)

__all__ = [
    "Capture",
    "CaptureAndDetumble",
    "CaptureReport",
    "CaptureTolerances",
    "CaptureWeights",
    "CostTerms",
    "DetumbleWeights",
    "EndEffectorTarget",
    "PointToPoint",
    "Weights",
    "capture_report",
]
