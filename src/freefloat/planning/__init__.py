"""Free-floating manipulator planning problems built from a robot model and a task."""

from freefloat.planning.capture import (
    Capture,
    CaptureReport,
    CaptureTolerances,
    CaptureWeights,
    capture_report,
    target_collision_body,
)
from freefloat.planning.detumble import (
    CaptureAndDetumble,
    DetumbleReport,
    DetumbleWeights,
    detumble_report,
)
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
    "DetumbleReport",
    "DetumbleWeights",
    "EndEffectorTarget",
    "PointToPoint",
    "Weights",
    "capture_report",
    "detumble_report",
    "target_collision_body",
]
