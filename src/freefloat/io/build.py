"""From a validated :class:`~freefloat.io.config.Config` to the objects that solve it."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from freefloat._core.errors import ConfigError, FreefloatError
from freefloat._solve import Limits
from freefloat.io.config import Config
from freefloat.mesh import Mesh
from freefloat.models import FreeFloatingRobot
from freefloat.planning import EndEffectorTarget, PointToPoint, Weights
from freefloat.planning.capture import Capture, CaptureTolerances, CaptureWeights
from freefloat.planning.detumble import CaptureAndDetumble, DetumbleWeights
from freefloat.refinement import Refiner, get_refiner
from freefloat.transcription import Derivatives, Gauss, Radau, Scheme


@dataclass(frozen=True)
class SolveSetup:
    """Everything :func:`freefloat.solve` needs, from a config."""

    scheme: Scheme
    refiner: Refiner
    mesh: Mesh
    limits: Limits
    ipopt: dict[str, Any]
    warm_start: bool
    derivatives: Derivatives = field(default_factory=Derivatives)
    bounds_between_nodes: str = "check"


def _reraise(config: Config, section: str, error: FreefloatError) -> ConfigError:
    text = str(error)
    # The task's own messages start with "task: "; do not repeat it after "file:task: ".
    text = text.removeprefix(f"{section}: ")
    return ConfigError(f"{config.path}:{section}: {text}")


def build_robot(config: Config) -> FreeFloatingRobot:
    """The robot of ``[robot]``."""
    from freefloat import robots
    from freefloat.models import planar_chain

    spec = config.robot
    try:
        if "library" in spec:
            if spec["library"] not in robots.names():
                import difflib

                close = difflib.get_close_matches(spec["library"], robots.names(), n=1)
                hint = f" Did you mean '{close[0]}'?" if close else ""
                raise ConfigError(
                    f"{config.path}:robot.library: unknown robot '{spec['library']}'.{hint} "
                    f"Expected one of {list(robots.names())} (see `freefloat robots`)."
                )
            return robots.get(spec["library"])
        mimic = spec.get("mimic", "couple")
        if "bus" in spec:
            bus = spec["bus"]
            arms = spec.get("arms") or [
                {
                    "urdf": spec["urdf"],
                    "mount_position": spec.get("mount_position", [0.0, 0.0, 0.0]),
                    "mount_rpy": spec.get("mount_rpy", [0.0, 0.0, 0.0]),
                }
            ]
            return robots.mount(
                robots.Bus(
                    bus["mass"],
                    tuple(bus["size"]),
                    inertia=bus.get("inertia"),
                    com=tuple(bus.get("com", (0.0, 0.0, 0.0))),
                    name=bus.get("name", "bus"),
                ),
                [
                    robots.Arm(
                        arm["urdf"],
                        position=tuple(arm.get("mount_position", (0.0, 0.0, 0.0))),
                        rpy=tuple(arm.get("mount_rpy", (0.0, 0.0, 0.0))),
                        prefix=arm.get("prefix", ""),
                        mimic=mimic,
                    )
                    for arm in arms
                ],
            )
        if "urdf" in spec:
            return robots.from_urdf(spec["urdf"], mimic=mimic)
        planar = spec["planar"]
        return planar_chain(
            planar["masses"], planar["inertias"], planar["a"], planar["b"], name=planar["name"]
        )
    except ConfigError:
        raise
    except FreefloatError as error:
        raise _reraise(config, "robot", error) from None


def build_task(config: Config, robot: FreeFloatingRobot) -> PointToPoint | Capture:
    """The planning task of ``[task]`` for ``robot``.

    ``joint_bounds``, ``rate_bounds`` and ``torque_bounds`` given under ``[task]`` override the
    robot's URDF limits; those not given come from them (see :func:`bounds_from`). A task of
    kind ``"capture"`` is built by :func:`build_capture`.
    """
    if is_capture(config.task):
        # A Capture has the interface the runner and the outputs read from a task (problem,
        # phase, cost_terms, joint_labels, tracks_attitude, bound_sources, the momentum).
        return build_capture(config, robot)
    t = config.task
    kwargs: dict[str, Any] = {}
    for key in (
        "qf",
        "qd0",
        "qdf",
        "base_attitude_final",
        "max_base_rotation",
        "t0",
        "max_joints",
        "guess",
        "momentum",
        "initial_base_twist",
        "formulation",
    ):
        if key in t:
            kwargs[key] = t[key]
    if "base_attitude0" in t:
        kwargs["base_attitude0"] = t["base_attitude0"]
    for key in ("joint_bounds", "rate_bounds", "torque_bounds"):
        if key in t:
            kwargs[key] = tuple(t[key])
    if "tf" in t:
        kwargs["tf"] = tuple(t["tf"]) if isinstance(t["tf"], list) else t["tf"]
    if "end_effector" in t:
        ee = t["end_effector"]
        targets = [_target(item) for item in ee] if isinstance(ee, list) else _target(ee)
        kwargs["end_effector"] = targets
    try:
        weights = Weights(**t["weights"])
        task = PointToPoint(robot, q0=t["q0"], weights=weights, **kwargs)
        task.phase()  # validate every size and bound now, with the task's own messages
    except FreefloatError as error:
        raise _reraise(config, "task", error) from None
    return task


CAPTURE_KEYS = (
    "qd0",
    "frame",
    "t0",
    "base_attitude0",
    "momentum",
    "initial_base_twist",
    "approach_axis",
    "keep_out",
    "keep_out_frames",
    "max_joints",
    "orientation",
    "roll_axis",
    "grasp_roll_axis",
)
"""``[task]`` keys a capture task takes as they are (besides ``q0``, ``tf``, the bounds, the
``weights`` and ``tolerances`` tables)."""


def is_capture(task: dict[str, Any]) -> bool:
    """True when a ``[task]`` table asks for a capture (``kind`` or ``type`` = ``"capture"``)."""
    return task.get("kind", task.get("type")) == "capture"


def build_capture(config: Config, robot: FreeFloatingRobot) -> Capture:
    """The :class:`~freefloat.planning.Capture` of ``[task]`` (kind ``"capture"``) and
    ``[target]``.

    ``[task]`` keys: ``q0`` (required), ``qd0``, ``frame``, ``tf``, ``t0``, the three bounds,
    ``base_attitude0``, ``momentum`` | ``initial_base_twist``, ``approach_axis``,
    ``keep_out``, ``keep_out_frames``, ``max_joints``, ``orientation`` (``"axis"`` |
    ``"full"``), ``roll_axis``, ``grasp_roll_axis``; ``[task.weights]`` ``time``, ``effort``,
    ``base``, ``attitude``; ``[task.tolerances]`` ``position``, ``velocity``, ``axis``,
    ``angular_velocity``.
    """
    t = config.task
    if config.target is None:
        raise ConfigError(
            f"{config.path}:target: missing section [target] for a capture task. Fix: add "
            "[target] with mass, inertia, position, velocity, attitude, angular_velocity, "
            "grapple_point and grasp_axis."
        )
    kwargs: dict[str, Any] = {key: t[key] for key in CAPTURE_KEYS if key in t}
    for key in ("joint_bounds", "rate_bounds", "torque_bounds"):
        if key in t:
            kwargs[key] = tuple(t[key])
    if "tf" in t:
        kwargs["tf"] = tuple(t["tf"]) if isinstance(t["tf"], list) else t["tf"]
    try:
        kwargs["weights"] = CaptureWeights(**t.get("weights", {"time": 1.0}))
        if "tolerances" in t:
            kwargs["tolerances"] = CaptureTolerances(**t["tolerances"])
        task = Capture(robot, config.target, q0=t["q0"], **kwargs)
        task.phase()  # validate every size and bound now, with the task's own messages
    except FreefloatError as error:
        raise _reraise(config, "task", error) from None
    except TypeError as error:  # an unknown key in a table built in Python
        raise ConfigError(f"{config.path}:task: {error}") from None
    if "detumble" in t:
        build_detumble(config, task)
    return task


DETUMBLE_KEYS = ("duration", "torque_bounds", "max_grasp_force", "max_grasp_torque")
"""``[task.detumble]`` keys taken as they are (besides the ``weights`` table)."""


def build_detumble(config: Config, capture: Capture) -> CaptureAndDetumble:
    """The :class:`~freefloat.planning.CaptureAndDetumble` of ``[task.detumble]`` after
    ``capture``; afterwards ``capture.detumble`` is it.

    ``[task.detumble]`` keys: ``duration`` (s, fixed or ``[lo, hi]``; default ``[0.1, 60]``),
    ``torque_bounds`` (default the capture's), ``max_grasp_force`` (N), ``max_grasp_torque``
    (N m); ``[task.detumble.weights]`` ``time``, ``effort`` (default ``time = 1``).
    """
    from freefloat._core.checks import check_keys

    table = config.task["detumble"]
    where = f"{config.path}:task.detumble"
    # A Config assembled in Python has not been through parse_config: check its keys here too.
    check_keys(table, (*DETUMBLE_KEYS, "weights"), str(config.path), "task.detumble.")
    check_keys(
        table.get("weights", {}), ("time", "effort"), str(config.path), "task.detumble.weights."
    )
    kwargs: dict[str, Any] = {key: table[key] for key in DETUMBLE_KEYS if key in table}
    for key in ("duration", "torque_bounds"):
        if isinstance(kwargs.get(key), list):
            kwargs[key] = tuple(kwargs[key])
    try:
        plan = CaptureAndDetumble(
            capture, weights=DetumbleWeights(**table.get("weights", {"time": 1.0})), **kwargs
        )
        plan.phase()  # validate the bounds and sizes now, with the task's own messages
    except FreefloatError as error:
        raise ConfigError(_detumble_message(where, str(error))) from None
    return plan


def _detumble_message(where: str, text: str) -> str:
    """``detumble: weights: time: expected ...`` as ``file:task.detumble.weights.time: ...``."""
    for prefix in ("detumble: ", "task: "):
        text = text.removeprefix(prefix)
    keys = []
    parts = text.split(": ")
    while len(parts) > 1 and re.fullmatch(r"[a-z_]+", parts[0]):
        keys.append(parts.pop(0))
    return f"{'.'.join([where, *keys])}: {': '.join(parts)}"


def problem_of(task: PointToPoint | Capture):
    """The problem a run solves: the task's, or the two-phase problem of a capture with a
    detumble phase (``capture.detumble``)."""
    plan = getattr(task, "detumble", None)
    return plan.problem() if plan is not None else task.problem()


def simulation_problem(task: PointToPoint | Capture):
    """The problem the independent simulation integrates: the task's forward dynamics under the
    interpolated torques (:meth:`PointToPoint.simulation_problem`; a task without one
    simulates its own problem)."""
    build = getattr(task, "simulation_problem", None)
    return build() if build is not None else task.problem()


def bounds_from(task: PointToPoint | Capture) -> dict[str, str]:
    """Where the task's bounds come from, as ``summary.json`` records them.

    ``"config"`` (given under ``[task]``, which overrides the URDF), ``"urdf"`` (the robot's
    URDF ``<limit>`` elements) or ``"default"`` (neither: ``q`` in ``[-pi, pi]``, rates and
    torques unbounded), for each of ``joint_bounds``, ``rate_bounds`` and ``torque_bounds``
    (see :attr:`freefloat.planning.PointToPoint.bound_sources`).
    """
    return {
        key: "config" if source == "task" else source for key, source in task.bound_sources.items()
    }


def _target(ee: dict[str, Any]) -> EndEffectorTarget:
    orientation = ee.get("orientation")
    return EndEffectorTarget(
        ee["frame"],
        ee["position"],
        None if orientation is None else np.asarray(orientation, dtype=float),
    )


def build_setup(config: Config) -> SolveSetup:
    """Scheme, refiner, initial mesh, limits and IPOPT options of ``[method]`` / ``[ipopt]``."""
    m = config.method
    scheme: Scheme = (
        Gauss() if m.scheme == "gauss" else Radau(control_continuity=m.control_continuity)
    )
    if "tolerance" in m.options:
        # parse_config refuses it; a MethodConfig built in Python may still carry it, and
        # get_refiner(tolerance=..., **options) would raise a bare TypeError.
        raise ConfigError(
            f"{config.path}:method.options.tolerance: expected a refiner option other than "
            f"tolerance, got tolerance = {m.options['tolerance']!r}. Fix: set "
            "MethodConfig.tolerance (tolerance = ... under [method])."
        )
    try:
        refiner = get_refiner(m.refiner, tolerance=m.tolerance, **m.options)
        limits = Limits(
            max_mesh_iterations=m.max_mesh_iterations,
            max_points=m.max_points,
            max_wall_time=m.max_wall_time if math.isfinite(m.max_wall_time) else math.inf,
        )
        mesh = Mesh.uniform(m.intervals, m.degree)
        derivatives = Derivatives(
            method=m.derivatives, jit=m.jit, interim=m.interim, threads=m.threads, batch=m.batch
        )
    except FreefloatError as error:
        raise _reraise(config, "method", error) from None
    _check_ipopt(config)
    return SolveSetup(
        scheme,
        refiner,
        mesh,
        limits,
        dict(config.ipopt),
        m.warm_start,
        derivatives,
        m.bounds_between_nodes,
    )


def _check_ipopt(config: Config) -> None:
    """Check the ``[ipopt]`` options of a config built in Python, naming ``file:ipopt.key``.

    :func:`freefloat.io.config.load_config` has checked them already; a ``Config`` assembled
    by hand has not, and would otherwise fail only when the first NLP solver is created.
    """
    from freefloat.nlp.ipopt import check_option

    for key, value in config.ipopt.items():
        try:
            check_option(key, value, f"{config.path}:ipopt.{key}")
        except FreefloatError as error:
            raise ConfigError(str(error)) from None
