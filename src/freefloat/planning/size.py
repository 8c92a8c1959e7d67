"""How large a planning problem may get: a cost estimate, a warning and a joint limit.

The cost of a free-floating task grows with the square of its number of joints ``n``: the base
couples every joint to every other, so the node Hessian of the dynamics (the per-node SX
Functions of :mod:`freefloat.transcription.derivatives`) is dense in ``q, qd, tau``, and its
instruction count ``I`` grows as ``n^2``. Building those Functions, their memory and every IPOPT
iteration (their evaluation at every collocation point) are proportional to ``I``. Measured
with ``benchmarks/large_chains.py`` (planar chains of 3 kg links on the seed robot's base, rest
to rest, 8 intervals of degree 6 = 48 points, CasADi's virtual machine, 2 shared cores):

======  =================  ==============  ===============  ===========  =========
joints  node instructions  node build (s)  transcribe (s)   IPOPT s/it.  peak RSS
======  =================  ==============  ===============  ===========  =========
10      148,548            0.26            0.11             0.17         96 MB
20      570,428            0.98            0.27             0.63         151 MB
30      1,265,308          1.88            0.46             1.41         241 MB
60      4,987,948          9.75            1.89             7.54         733 MB
======  =================  ==============  ===============  ===========  =========

A second run, with the cores busier, read up to 30% more (60 joints: 12 s, 10 s per iteration).
Robot construction (0.02 s at 60 joints, 0.4 s at 1,000) and the robot's dynamics Functions
(1.3 s at 60 joints, 23 s at 1,000; linear in ``n``) are small beside these. The fit:
``I = c n^2`` with ``c = 1,400`` for a planar base (the table: 1,390 to 1,490) and
``c = 7,700`` for a spatial one (the 7-joint satellite arm of ``examples/``: 375k instructions;
the 14-joint dual arm measures 957k, ``c = 4,900``, and the planar chain on a 6-DOF base
``c = 1,450``, so the estimate is an upper bound for trees and parallel axes);
``2e-6 s`` per instruction to build, ``2.5e-8 s`` per instruction and collocation point per
IPOPT iteration, ``150 bytes`` per instruction.

A compile of the node Functions to C (``Derivatives(jit=...)``, the config default ``"auto"``
from 100k instructions) comes on top: measured 300 s and 1.6 GB of compiler memory for the
10-joint chain (148k instructions) on the same machine.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from freefloat._core.checks import check_int
from freefloat._core.errors import ProblemDefinitionError, describe

MAX_JOINTS = 60
"""Joints a :class:`~freefloat.planning.PointToPoint` accepts unless told otherwise
(``max_joints=``; ``[task] max_joints`` in a config).

60 is the largest size measured: 5 million node instructions, 10 s to build, 0.7 GB, 7.5 s per
IPOPT iteration on 48 points, so a first NLP of a few tens of iterations takes minutes and a
refinement several times that. The cost grows as ``n^2``: 100 joints are estimated at 2 GB and
17 s per iteration, 1,000 joints at 200 GB, beyond any machine this runs on. A larger robot is
refused before anything symbolic is built (the refusal costs nothing), with the estimate in the
message; raise the limit to try anyway."""

DEFAULT_POINTS = 40
"""Collocation points the estimate assumes: the solve driver's default first mesh (10 x 4)."""

WARN_ITERATION_SECONDS = 1.0
"""Warn when one IPOPT iteration on :data:`DEFAULT_POINTS` points is estimated to take longer:
a solve needs tens to hundreds of iterations, so from there it takes minutes (about 27 joints
on a planar base, 12 on a spatial one)."""

INSTRUCTIONS_PER_JOINT_SQUARED = {True: 1_400.0, False: 7_700.0}
"""``c`` of ``I = c n^2``, planar base (True) or spatial (False); see the module docstring."""

BUILD_SECONDS_PER_INSTRUCTION = 2e-6
"""Building the node Jacobian and Hessian (CasADi SX), seconds per instruction."""

ITERATION_SECONDS_PER_INSTRUCTION_POINT = 2.5e-8
"""One IPOPT iteration, seconds per node instruction and collocation point (virtual machine)."""

BYTES_PER_INSTRUCTION = 150.0
"""Peak resident memory per node instruction."""


@dataclass(frozen=True)
class CostEstimate:
    """What a planning problem of a robot is expected to cost (see :func:`estimate_cost`).

    Attributes
    ----------
    joints : int
    planar : bool
    instructions : float
        SX instructions of the node Jacobian, gradient and Hessian.
    build_seconds : float
        Building them.
    iteration_seconds : float
        One IPOPT iteration on ``points`` collocation points (CasADi's virtual machine; compiled
        node derivatives are several times faster once compiled).
    points : int
    memory_bytes : float
        Peak resident memory of the build.
    """

    joints: int
    planar: bool
    instructions: float
    build_seconds: float
    iteration_seconds: float
    points: int
    memory_bytes: float

    @property
    def slow(self) -> bool:
        """True when one IPOPT iteration on :data:`DEFAULT_POINTS` points (whatever ``points``
        is) is expected above :data:`WARN_ITERATION_SECONDS`: a property of the robot, not of
        the first mesh, which refinement grows anyway."""
        per_point = self.iteration_seconds / self.points
        return per_point * DEFAULT_POINTS > WARN_ITERATION_SECONDS

    def summary(self) -> str:
        """One line, e.g. ``about 5e6 node instructions: 10 s to build, 0.75 GB, ...``."""
        instructions = f"{self.instructions:.2g}".replace("e+0", "e").replace("e+", "e")
        gigabytes = self.memory_bytes / 1e9
        memory = f"{gigabytes:.2g}" if gigabytes < 10 else f"{gigabytes:,.0f}"
        return (
            f"about {instructions} node instructions: {_duration(self.build_seconds)} to "
            f"build, {memory} GB, {_duration(self.iteration_seconds)} per IPOPT iteration on "
            f"{self.points} collocation points"
        )


def estimate_cost(joints: int, planar: bool, points: int = DEFAULT_POINTS) -> CostEstimate:
    """The cost model of the module docstring for ``joints`` joints on a planar or spatial base.

    Parameters
    ----------
    joints : int
        Number of joints ``n``.
    planar : bool
        Planar base (3 DOF) or spatial (6 DOF).
    points : int
        Collocation points of the mesh (default :data:`DEFAULT_POINTS`).

    Examples
    --------
    >>> round(estimate_cost(60, planar=True).instructions / 1e6, 1)
    5.0
    """
    instructions = INSTRUCTIONS_PER_JOINT_SQUARED[bool(planar)] * joints**2
    return CostEstimate(
        joints=joints,
        planar=bool(planar),
        instructions=instructions,
        build_seconds=BUILD_SECONDS_PER_INSTRUCTION * instructions,
        iteration_seconds=ITERATION_SECONDS_PER_INSTRUCTION_POINT * instructions * points,
        points=points,
        memory_bytes=BYTES_PER_INSTRUCTION * instructions,
    )


def check_size(robot, max_joints: int = MAX_JOINTS) -> CostEstimate:
    """Refuse a robot with more than ``max_joints`` joints; warn when its solve will be slow.

    Parameters
    ----------
    robot : FreeFloatingRobot
    max_joints : int
        The limit (default :data:`MAX_JOINTS`).

    Returns
    -------
    CostEstimate
        The estimate on :data:`DEFAULT_POINTS` points.

    Raises
    ------
    ProblemDefinitionError
        Above the limit (or for a limit that is not an int >= 1), with the estimate.

    Warns
    -----
    UserWarning
        When :attr:`CostEstimate.slow`.
    """
    check_int(max_joints, "task: max_joints", 1, example=MAX_JOINTS)
    n = robot.n_joints
    cost = estimate_cost(n, robot.planar)
    base = "planar" if robot.planar else "spatial"
    if n > max_joints:
        raise ProblemDefinitionError(
            describe(
                "task: robot",
                f"at most max_joints = {max_joints} joints (the symbolic derivatives grow as "
                "joints^2; 60 joints measured 5e6 instructions, 0.7 GB, 7.5 s per IPOPT "
                "iteration)",
                f"robot '{robot.name}' with {n} joints on a {base} base ({cost.summary()})",
                f"plan with fewer joints (lock some), or pass max_joints={n} "
                f"([task] max_joints = {n} in a config) to try anyway.",
            )
        )
    if cost.slow:
        warnings.warn(
            f"robot '{robot.name}' has {n} joints on a {base} base: expect {cost.summary()} "
            "in CasADi's virtual machine, and tens to hundreds of iterations, so minutes; with "
            'jit (the config default "auto") the first solve runs on TinyCC\'s unoptimized '
            "compile of the node derivatives, the optimized compile to C runs after it on a "
            "small machine, and later solves of this robot and cost run on that, several "
            "times faster (measured on the 14-joint dual-arm satellite on 2 cores: 38-78 s "
            "first, 12-19 s after).",
            UserWarning,
            stacklevel=4,  # check_size, __post_init__, __init__, the caller
        )
    return cost


def _duration(seconds: float) -> str:
    if seconds < 60:
        return f"{seconds:.2g} s"
    if seconds < 3600:
        return f"{seconds / 60:.2g} min"
    return f"{seconds / 3600:.2g} h"
