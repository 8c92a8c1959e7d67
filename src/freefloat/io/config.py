"""TOML configuration files -> a robot, a planning task and solve options.

Every error names ``file:key``, what was expected, what was given and how to fix it; unknown
keys are errors with a "did you mean". Numbers may be written as small arithmetic expressions
("pi/3"), evaluated by :mod:`freefloat.io.expressions` (never by ``eval``).

Layout of a config file (every section but ``[robot]`` and ``[task]`` is optional)::

    [robot]            library = "seed_two_link" | urdf = "arm.urdf" | [robot.planar] table
                       | [[robot.arms]] tables; mimic ("couple" | "independent" |
                       "refuse") for URDFs;
                       with [robot.bus]: mount_position, mount_rpy (of the urdf arm)
    [robot.bus]        mass, size, inertia, com, name      (the satellite bus the arms are on)
    [[robot.arms]]     urdf, mount_position, mount_rpy, prefix   (one table per arm)
    [task]             kind ("point_to_point" | "capture"; also spelled type),
                       q0, qf, qd0, qdf, tf, t0, joint_bounds, rate_bounds, torque_bounds,
                       base_attitude0, base_attitude_final, max_base_rotation, max_joints,
                       guess ("linear" | "min-jerk", default "linear"),
                       momentum (world axes) | initial_base_twist (base frame),
                       formulation ("reduced" | "inverse-dynamics", default "reduced")
    [task.weights]     time, effort, base              (alpha, beta, gamma of the paper)
    [task.end_effector] frame, position, orientation ([[task.end_effector]]: several targets)
    [task] capture     q0, qd0, frame, tf, t0, the bounds, base_attitude0, momentum |
                       initial_base_twist, approach_axis, keep_out, keep_out_frames, max_joints,
                       orientation ("axis" | "full", default "axis": "full" also fixes the
                       roll about the grasp axis), roll_axis (end-effector frame) and
                       grasp_roll_axis (target body frame), the two axes that meet at
                       capture with orientation = "full";
                       [task.weights] time, effort, base, attitude; [task.tolerances]
                       position, velocity, axis, angular_velocity (docs/capture.md)
    [task.detumble]    (capture only) duration, torque_bounds, max_grasp_force,
                       max_grasp_torque; [task.detumble.weights] time, effort: the detumble
                       phase after the capture (planar robots, or spatial ones with
                       orientation = "full"; docs/capture.md)
    [method]           scheme, refiner, tolerance, control_continuity, warm_start,
                       max_mesh_iterations, max_points, max_wall_time,
                       derivatives ("nodes" | "graph"), jit (true | false | "auto",
                       default "auto"), interim ("tinycc" | "vm": what evaluates the
                       nodes until the compile is ready), threads (an integer or
                       "auto", the default),
                       batch (1, 4, 8 or "auto", the default: nodes per call of the
                       compiled code, docs/user-guide.md),
                       bounds_between_nodes ("check" | "impose", docs/refinement.md)
    [method.initial_mesh] intervals, degree
    [method.options]   refiner options (e.g. r_max)
    [ipopt]            IPOPT options (numbers and named values; none that names a file)
    [output]           directory, figures, animation
    [target]           mass, inertia, position, attitude, velocity, angular_velocity,
                       grapple_point, grasp_axis   (a tumbling body: what a capture task
                       grasps)
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from freefloat._core.checks import check_bool, check_int, check_keys, did_you_mean, shown
from freefloat._core.errors import (
    ConfigError,
    FreefloatError,
    ModelError,
    describe,
    excerpt,
    shorten,
)
from freefloat.io.expressions import evaluate
from freefloat.models.target import TargetBody
from freefloat.planning.point_to_point import FORMULATIONS, GUESSES
from freefloat.refinement.registry import METHODS as _NAMED_METHODS

SCHEMES = ("radau", "gauss")

METHODS: dict[str, dict[str, str]] = {
    name: {"scheme": scheme, "refiner": refiner}
    for name, (scheme, refiner) in _NAMED_METHODS.items()
}
"""Named methods for ``--method`` / ``--methods``: a scheme and a refiner, the same names as
:func:`freefloat.get_method` (:data:`freefloat.refinement.METHODS`)."""

_SECTIONS = ("robot", "task", "method", "ipopt", "output", "target")
_ROBOT_KEYS = ("library", "urdf", "planar", "arms", "bus", "mimic", "mount_position", "mount_rpy")
_ROBOT_SOURCES = ("library", "urdf", "planar", "arms")
_BUS_KEYS = ("mass", "size", "inertia", "com", "name")
_ARM_KEYS = ("urdf", "mount_position", "mount_rpy", "prefix")
_MIMIC = ("couple", "independent", "refuse")
_PLANAR_KEYS = ("masses", "inertias", "a", "b", "name")
_TASK_KINDS = ("point_to_point", "capture")
_TASK_KEYS = (
    "type",
    "kind",
    "q0",
    "qf",
    "qd0",
    "qdf",
    "tf",
    "t0",
    "joint_bounds",
    "rate_bounds",
    "torque_bounds",
    "weights",
    "end_effector",
    "base_attitude0",
    "base_attitude_final",
    "max_base_rotation",
    "max_joints",
    "guess",
    "momentum",
    "initial_base_twist",
    "formulation",
)
_TARGET_KEYS = (
    "mass",
    "inertia",
    "position",
    "attitude",
    "velocity",
    "angular_velocity",
    "grapple_point",
    "grasp_axis",
)
_WEIGHT_KEYS = ("time", "effort", "base")
_CAPTURE_KEYS = (
    "type",
    "kind",
    "q0",
    "qd0",
    "frame",
    "tf",
    "t0",
    "joint_bounds",
    "rate_bounds",
    "torque_bounds",
    "weights",
    "tolerances",
    "base_attitude0",
    "momentum",
    "initial_base_twist",
    "approach_axis",
    "keep_out",
    "keep_out_frames",
    "max_joints",
    "detumble",
    "orientation",
    "roll_axis",
    "grasp_roll_axis",
)
_CAPTURE_ORIENTATIONS = ("axis", "full")
_CAPTURE_WEIGHT_KEYS = ("time", "effort", "base", "attitude")
_CAPTURE_TOLERANCE_KEYS = ("position", "velocity", "axis", "angular_velocity")
_DETUMBLE_KEYS = ("duration", "weights", "torque_bounds", "max_grasp_force", "max_grasp_torque")
_DETUMBLE_WEIGHT_KEYS = ("time", "effort")
_EE_KEYS = ("frame", "position", "orientation")
_METHOD_KEYS = (
    "scheme",
    "refiner",
    "tolerance",
    "control_continuity",
    "warm_start",
    "max_mesh_iterations",
    "max_points",
    "max_wall_time",
    "initial_mesh",
    "options",
    "derivatives",
    "jit",
    "interim",
    "threads",
    "batch",
    "bounds_between_nodes",
)
_MESH_KEYS = ("intervals", "degree")
_OUTPUT_KEYS = ("directory", "figures", "animation")

MAX_DEPTH = 32
"""Most levels of tables and arrays nested in a config or sweep file.

A config needs five (``task.end_effector.orientation`` is a list of rows); the limit keeps the
readers, the sweep's TOML writer and ``repr`` in messages from exceeding Python's recursion limit
on a file nested a thousand levels deep.
"""

_BOMS = (
    (b"\xef\xbb\xbf", "utf-8-sig"),
    (b"\xff\xfe\x00\x00", "UTF-32"),
    (b"\x00\x00\xfe\xff", "UTF-32"),
    (b"\xff\xfe", "UTF-16"),
    (b"\xfe\xff", "UTF-16"),
)


@dataclass(frozen=True)
class MethodConfig:
    """How to solve: scheme, refiner and limits (the ``[method]`` section)."""

    scheme: str = "radau"
    refiner: str = "hp-adaptive"
    tolerance: float = 1e-3
    control_continuity: bool = False
    warm_start: bool = True
    max_mesh_iterations: int = 25
    max_points: int = 5000
    max_wall_time: float = math.inf
    intervals: int = 1
    degree: int = 10
    options: dict[str, Any] = field(default_factory=dict)
    derivatives: str = "nodes"
    jit: bool | str = "auto"
    interim: str = "tinycc"
    threads: int | str = "auto"
    batch: int | str = "auto"
    bounds_between_nodes: str = "check"


@dataclass(frozen=True)
class Config:
    """A validated configuration file.

    Attributes
    ----------
    path : Path
        The file it was read from (relative paths inside it are relative to its folder).
    robot : dict
        ``{"library": name}``, ``{"urdf": path}``, ``{"planar": {...}}``, or arms on a bus:
        ``{"urdf": path, "bus": {...}, "mount_position": [...], "mount_rpy": [...]}`` or
        ``{"arms": [{"urdf", "mount_position", "mount_rpy", "prefix"}, ...], "bus": {...}}``
        (paths absolute); ``"mimic"`` when given.
    task : dict
        Task keys with numbers evaluated; ``weights`` and ``end_effector`` as dicts.
    method : MethodConfig
    ipopt : dict
    output : dict
        ``directory`` (str or None), ``figures`` and ``animation`` (bool).
    text : str
        The TOML text it was parsed from: what a results directory records as ``config.toml``
        (the file may change on disk while the run goes on).
    target : TargetBody or None
        The tumbling body of ``[target]``, validated (``None`` without the section). No task
        uses it yet: it is carried for a capture task.
    """

    path: Path
    robot: dict[str, Any]
    task: dict[str, Any]
    method: MethodConfig
    ipopt: dict[str, Any]
    output: dict[str, Any]
    text: str = field(default="", repr=False, compare=False)
    target: TargetBody | None = None

    def resolved(self) -> dict[str, Any]:
        """The config with every default filled in, as plain data (for summary.json)."""
        method = dict(self.method.__dict__)
        method["initial_mesh"] = {
            "intervals": method.pop("intervals"),
            "degree": method.pop("degree"),
        }
        resolved = {
            "file": str(self.path),
            "robot": self.robot,
            "task": self.task,
            "method": method,
            "ipopt": self.ipopt,
            "output": self.output,
        }
        if self.target is not None:
            resolved["target"] = _target_data(self.target)
        return resolved

    def with_method(self, name: str | None = None, tolerance: float | None = None) -> Config:
        """A copy with a named method (:data:`METHODS`) and/or a tolerance applied."""
        method = self.method
        if name is not None:
            if name not in METHODS:
                raise ConfigError(_unknown("--method", name, METHODS))
            options = method.options
            if METHODS[name]["refiner"] != method.refiner:
                # [method.options] belong to the config's refiner: keep those the new one also
                # has (estimate, max_degree...), drop the rest (r_max means nothing to p-only),
                # so that `freefloat compare` can run every method from one config.
                options = {k: v for k, v in options.items() if k in _refiner_fields(name)}
            method = MethodConfig(**{**method.__dict__, **METHODS[name], "options": options})
        if tolerance is not None:
            if not (isinstance(tolerance, float) and 0 < tolerance < 1):
                raise ConfigError(
                    describe("--tol", "a number in (0, 1)", tolerance, "e.g. --tol 1e-6.")
                )
            method = MethodConfig(**{**method.__dict__, "tolerance": tolerance})
        return dataclasses.replace(self, method=method)


def _target_data(target: TargetBody) -> dict[str, Any]:
    """A target as plain data (summary.json): the keys of ``[target]``, SI units."""
    return {key: np.asarray(getattr(target, key)).tolist() for key in _TARGET_KEYS}


def _refiner_fields(method: str) -> set[str]:
    """Option names of the refiner of a named method (all names if refiners are unavailable)."""
    try:
        from freefloat.refinement import REFINERS  # type: ignore[attr-defined]
    except ImportError:  # pragma: no cover - refiners not available
        return set()
    cls = REFINERS[METHODS[method]["refiner"]]
    return {f.name for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else set()


def load_config(path: str | Path) -> Config:
    """Read and validate a TOML config file.

    Raises
    ------
    ConfigError
        If the file is missing, not TOML, or any key is unknown or invalid; the message names
        ``file:key``.
    """
    path = Path(path)
    return parse_config(read_text(path), path)


def read_text(path: Path) -> str:
    """The text of a config or sweep file: UTF-8, with or without a byte-order mark.

    Editors on Windows save UTF-8 with a byte-order mark, which :mod:`tomllib` refuses as an
    invalid statement; it is dropped here. TOML files are UTF-8 by definition, so a UTF-16 or
    UTF-32 file (its byte-order mark says so) or bytes that are not UTF-8 are refused with the
    line of the first bad byte.

    Raises
    ------
    ConfigError
        Naming the file, if it is missing, unreadable or not UTF-8.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file. Fix: check the path.") from None
    except OSError as error:
        raise ConfigError(f"{path}: cannot be read ({error.strerror or error}).") from None
    for mark, encoding in _BOMS:
        if data.startswith(mark) and encoding != "utf-8-sig":
            raise ConfigError(
                f"{path}: cannot be read: expected UTF-8 text, got a {encoding} byte-order mark. "
                "Fix: save the file as UTF-8 (TOML files are UTF-8)."
            )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise ConfigError(
            f"{path}: cannot be read: expected UTF-8 text, got byte "
            f"0x{data[error.start]:02x} at line {line}, column {column}. "
            "Fix: save the file as UTF-8 (TOML files are UTF-8)."
        ) from None


def load_toml(text: str, path: str | Path) -> dict[str, Any]:
    """``tomllib.loads(text)``, every failure a ConfigError naming ``path``.

    Besides syntax errors, :mod:`tomllib` raises RecursionError for arrays or inline tables
    nested some hundreds of levels deep, and ValueError for an integer of more than 4300
    digits; and data it reads may nest deeper than :data:`MAX_DEPTH` (dotted keys).
    """
    text = text.removeprefix("\ufeff")  # a byte-order mark in text read elsewhere
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error}). Fix: correct the syntax.") from None
    except RecursionError:
        raise ConfigError(
            f"{path}: expected at most {MAX_DEPTH} levels of nested arrays and tables, got "
            "more than the TOML reader can follow. Fix: remove the extra brackets."
        ) from None
    except ValueError as error:  # int("1" * 5000): more digits than Python converts
        raise ConfigError(
            f"{path}: not valid TOML for freefloat ({shorten(str(error).split(';')[0], 120)}). "
            "Fix: write long numbers as floats (e.g. 1e400) or fewer digits."
        ) from None
    _check_depth(data, path)
    return data


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _check_depth(data: dict[str, Any], path: str | Path) -> None:
    """Refuse data nested deeper than :data:`MAX_DEPTH`, naming the key where it goes too deep."""
    stack: list[tuple[Any, int, str]] = [(data, 0, "")]
    while stack:
        node, depth, key = stack.pop()
        if depth > MAX_DEPTH:
            raise ConfigError(
                f"{path}:{shorten(key, 120)}: expected at most {MAX_DEPTH} levels of nested "
                "arrays and tables, got more. Fix: remove the extra nesting (a config needs "
                "five levels at most)."
            )
        if isinstance(node, dict):
            for name, value in node.items():
                if isinstance(value, dict | list):
                    name = name if _BARE_KEY.fullmatch(name) else f'"{name}"'
                    stack.append((value, depth + 1, f"{key}.{name}" if key else name))
        elif isinstance(node, list):
            for i, value in enumerate(node):
                if isinstance(value, dict | list):
                    stack.append((value, depth + 1, f"{key}[{i}]"))


def parse_config(text: str, path: str | Path = "<config>") -> Config:
    """Validate TOML ``text`` as if read from ``path``."""
    path = Path(path)
    data = load_toml(text, path)
    reader = _Reader(str(path))
    reader.keys(data, _SECTIONS, "")
    for required in ("robot", "task"):
        if required not in data:
            raise ConfigError(
                f"{path}:{required}: missing section [{required}]. Fix: add it "
                + (
                    '(e.g. library = "seed_two_link").'
                    if required == "robot"
                    else "(at least q0 and qf)."
                )
            )
    return Config(
        path=path,
        robot=reader.robot(reader.table(data, "robot")),
        task=reader.task(reader.table(data, "task")),
        method=reader.method(reader.table(data, "method", optional=True)),
        ipopt=reader.ipopt(reader.table(data, "ipopt", optional=True)),
        output=reader.output(reader.table(data, "output", optional=True)),
        text=text,
        target=reader.target(data["target"]) if "target" in data else None,
    )


def _unknown(where: str, given: str, choices) -> str:
    # A multi-megabyte name is echoed as an excerpt (and did_you_mean does not compare it).
    hint = did_you_mean(given, choices)
    return f"{where}: unknown value {excerpt(given)}; expected one of {sorted(choices)}.{hint}"


class _Reader:
    """Typed access to TOML values with ``file:key`` messages."""

    def __init__(self, file: str) -> None:
        self.file = file

    def where(self, key: str) -> str:
        return f"{self.file}:{key}"

    def fail(self, key: str, expected: str, given: object, fix: str) -> ConfigError:
        return ConfigError(describe(self.where(key), expected, shown(given), fix))

    def keys(self, table: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
        check_keys(table, allowed, self.file, prefix)

    def _target(self, ee: Any, where: str) -> dict[str, Any]:
        """One end-effector target table: frame, position and optional orientation."""
        if not isinstance(ee, dict):
            raise self.fail(where, "a table", ee, "write frame = ... and position = [...].")
        self.keys(ee, _EE_KEYS, f"{where}.")
        if "frame" not in ee or "position" not in ee:
            raise self.fail(
                where,
                "frame and position",
                ee,
                'e.g. frame = "end_effector", position = [1.0, 0.5].',
            )
        target: dict[str, Any] = {
            "frame": self.string(ee["frame"], f"{where}.frame"),
            "position": self.vector(ee["position"], f"{where}.position"),
        }
        if "orientation" in ee:
            value = ee["orientation"]
            if isinstance(value, list) and value and isinstance(value[0], list):
                target["orientation"] = [
                    self.vector(row, f"{where}.orientation[{i}]") for i, row in enumerate(value)
                ]
            else:
                target["orientation"] = self.finite(value, f"{where}.orientation")
        return target

    def table(self, data: Mapping[str, Any], key: str, *, optional: bool = False, prefix: str = ""):
        value = data.get(key, {} if optional else None)
        if not isinstance(value, dict):
            raise self.fail(prefix + key, "a table", value, f"write it as [{prefix}{key}].")
        return value

    # -- scalars -------------------------------------------------------------------------------

    def number(self, value: Any, key: str, *, finite: bool = False) -> float:
        """A number or an expression; ``finite`` refuses inf (where only a bound may be open)."""
        if isinstance(value, bool):
            raise self.fail(key, "a number", value, 'write e.g. 1.5 or "pi/3".')
        if isinstance(value, int):
            try:
                number = float(value)
            except OverflowError:  # an integer of 309 digits or more
                raise self.fail(
                    key,
                    "a number within the floating-point range (magnitude below 1.8e308)",
                    value,
                    "write a smaller number.",
                ) from None
        elif isinstance(value, float):
            if math.isnan(value):
                raise self.fail(key, "a number, not nan", value, "write a number.")
            number = value
        elif isinstance(value, str):
            number = evaluate(value, self.where(key))
        else:
            raise self.fail(key, "a number", value, 'write e.g. 1.5 or "pi/3".')
        if finite and math.isinf(number):
            # inf here would only fail later, in a message about the guess or the NLP that
            # does not name this key; 1e400 is read as inf too.
            raise self.fail(key, "a finite number", value, "write a finite number.")
        return number

    def finite(self, value: Any, key: str) -> float:
        return self.number(value, key, finite=True)

    def positive(self, value: Any, key: str, *, finite: bool = False) -> float:
        number = self.number(value, key, finite=finite)
        if not number > 0:
            raise self.fail(key, "a positive number", value, "e.g. 1e-3.")
        return number

    def integer(self, value: Any, key: str, low: int = 1, high: int = 10**7) -> int:
        example = max(low, 10)
        return check_int(
            value, self.where(key), low, high, example, noun="an integer", error=ConfigError
        )

    def boolean(self, value: Any, key: str) -> bool:
        fix = "write true or false (no quotes)."
        return check_bool(value, self.where(key), fix=fix, error=ConfigError)

    def string(self, value: Any, key: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(key, "a string", value, "quote it.")
        if choices is not None and value not in choices:
            raise ConfigError(_unknown(self.where(key), value, choices))
        return value

    def vector(self, value: Any, key: str, *, finite: bool = True) -> list[float]:
        if isinstance(value, list):
            return [self.number(v, f"{key}[{i}]", finite=finite) for i, v in enumerate(value)]
        return [self.number(value, key, finite=finite)]

    def scalar_or_vector(self, value: Any, key: str, *, finite: bool = True):
        if isinstance(value, list):
            return self.vector(value, key, finite=finite)
        return self.number(value, key, finite=finite)

    def bounds(self, value: Any, key: str) -> list[Any]:
        """``[lower, upper]``, each a number or a list; or ``{lower = ..., upper = ...}``."""
        if isinstance(value, dict):
            self.keys(value, ("lower", "upper"), key + ".")
            if set(value) != {"lower", "upper"}:
                raise self.fail(key, "both lower and upper", value, "give both.")
            pair = [value["lower"], value["upper"]]
        elif isinstance(value, list) and len(value) == 2:
            pair = value
        else:
            raise self.fail(
                key, "[lower, upper] or {lower = ..., upper = ...}", value, "e.g. [-1, 1]."
            )
        sides = [
            self.scalar_or_vector(v, f"{key}.{side}", finite=False)
            for v, side in zip(pair, ("lower", "upper"), strict=True)
        ]
        # inf is an open side, but only -inf below and +inf above: a lower bound of +inf
        # would surface as "q0 outside its bounds" or a failed guess, not naming this key.
        for side, closed, sign in (("lower", sides[0], math.inf), ("upper", sides[1], -math.inf)):
            values = closed if isinstance(closed, list) else [closed]
            if sign in values:
                i = values.index(sign)
                where = f"{key}.{side}" + (f"[{i}]" if isinstance(closed, list) else "")
                raise self.fail(
                    where,
                    f"a {side} bound {'below +inf' if side == 'lower' else 'above -inf'}",
                    sign,
                    "use -inf for no lower bound and inf for no upper bound.",
                )
        return sides

    # -- sections ------------------------------------------------------------------------------

    def robot(self, table: dict[str, Any]) -> dict[str, Any]:
        self.keys(table, _ROBOT_KEYS, "robot.")
        given = [k for k in _ROBOT_SOURCES if k in table]
        if len(given) != 1:
            raise self.fail(
                "robot",
                "exactly one of library, urdf or [robot.planar] (or [[robot.arms]] with "
                "[robot.bus])",
                f"<{', '.join(given) or 'none'}>",
                'e.g. library = "seed_two_link" (see `freefloat robots`).',
            )
        kind = given[0]
        self._robot_extras(table, kind)
        if kind == "library":
            return {"library": self._library(table["library"])}
        if kind in ("urdf", "arms"):
            spec: dict[str, Any] = {}
            if kind == "urdf":
                spec["urdf"] = self._urdf(table["urdf"], "robot.urdf")
            if "mimic" in table:
                spec["mimic"] = self.string(table["mimic"], "robot.mimic", _MIMIC)
            if "bus" in table:
                spec["bus"] = self._bus(self.table(table, "bus", prefix="robot."))
                if kind == "urdf":
                    spec["mount_position"] = self._triple(table, "mount_position", "robot.")
                    spec["mount_rpy"] = self._triple(table, "mount_rpy", "robot.")
            if kind == "arms":
                spec["arms"] = self._arms(table["arms"])
            return spec
        planar = self.table(table, "planar", prefix="robot.")
        self.keys(planar, _PLANAR_KEYS, "robot.planar.")
        out: dict[str, Any] = {}
        for key in ("masses", "inertias", "a", "b"):
            if key not in planar:
                raise self.fail(
                    f"robot.planar.{key}",
                    "a list with one value per body",
                    "<missing>",
                    "give base and link values, e.g. [40, 4, 3].",
                )
            out[key] = self.vector(planar[key], f"robot.planar.{key}")
        out["name"] = self.string(planar.get("name", "planar_robot"), "robot.planar.name")
        return {"planar": out}

    def _robot_extras(self, table: dict[str, Any], kind: str) -> None:
        """The keys of ``[robot]`` that go with some robot sources only."""
        if kind == "arms" and "bus" not in table:
            raise self.fail(
                "robot.bus",
                "a [robot.bus] table: the bus the [[robot.arms]] are mounted on",
                "<missing>",
                "add [robot.bus] with mass and size, e.g. mass = 500 and size = [1.2, 1.2, 1.5].",
            )
        rules = (
            ("bus", ("urdf", "arms"), "with urdf = ... or [[robot.arms]]"),
            ("mimic", ("urdf", "arms"), "with urdf = ... or [[robot.arms]]"),
            ("mount_position", ("urdf",), "with urdf = ... and [robot.bus]"),
            ("mount_rpy", ("urdf",), "with urdf = ... and [robot.bus]"),
        )
        for key, kinds, where in rules:
            if key in table and (
                kind not in kinds or (key.startswith("mount") and "bus" not in table)
            ):
                fix = (
                    "give each arm its own mount_position in [[robot.arms]]."
                    if kind == "arms"
                    else f"remove it, or mount a URDF arm on a bus ({where})."
                )
                raise self.fail(
                    f"robot.{key}",
                    f"{key} only {where}",
                    f"<robot given by {kind}{' without [robot.bus]' if kind == 'urdf' else ''}>",
                    fix,
                )

    def _urdf(self, value: Any, key: str) -> str:
        urdf = Path(self.string(value, key))
        if not urdf.is_absolute():
            # Absolute, so that summary.json records a path that works from anywhere
            # (``freefloat verify`` falls back to it: the config copied into a results
            # directory no longer sits next to the URDF).
            urdf = (Path(self.file).parent / urdf).absolute()
        return str(urdf)

    def _triple(self, table: dict[str, Any], key: str, prefix: str, default=(0.0, 0.0, 0.0)):
        """Three finite numbers (a position or rpy angles), or the default."""
        if key not in table:
            return list(default)
        value = table[key]
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(prefix + key, "a list of three numbers", value, "e.g. [0.4, 0, 0.75].")
        return self.vector(value, prefix + key)

    def _bus(self, bus: dict[str, Any]) -> dict[str, Any]:
        self.keys(bus, _BUS_KEYS, "robot.bus.")
        for key in ("mass", "size"):
            if key not in bus:
                raise self.fail(
                    f"robot.bus.{key}",
                    "the bus mass (kg)" if key == "mass" else "the bus size [x, y, z] (m)",
                    "<missing>",
                    "e.g. mass = 500" if key == "mass" else "e.g. size = [1.2, 1.2, 1.5].",
                )
        out: dict[str, Any] = {"mass": self.positive(bus["mass"], "robot.bus.mass", finite=True)}
        size = self._triple(bus, "size", "robot.bus.")
        for i, extent in enumerate(size):
            if not extent > 0:
                raise self.fail(
                    f"robot.bus.size[{i}]", "a positive extent (m)", bus["size"][i], "e.g. 1.2."
                )
        out["size"] = size
        if "inertia" in bus:
            out["inertia"] = self._inertia(bus["inertia"])
        out["com"] = self._triple(bus, "com", "robot.bus.")
        out["name"] = self.string(bus.get("name", "bus"), "robot.bus.name")
        if not out["name"]:
            raise self.fail("robot.bus.name", "a non-empty name", "", 'e.g. "bus".')
        return out

    def _inertia(self, value: Any) -> list[Any]:
        """``[ixx, iyy, izz]`` (principal moments) or three rows of three numbers, kg m^2."""
        key = "robot.bus.inertia"
        if isinstance(value, list) and len(value) == 3 and all(isinstance(r, list) for r in value):
            for i, row in enumerate(value):
                if len(row) != 3:
                    raise self.fail(
                        f"{key}[{i}]", "a row of three numbers", row, "e.g. [150, 0, 0]."
                    )
            return [self.vector(row, f"{key}[{i}]") for i, row in enumerate(value)]
        if isinstance(value, list) and len(value) == 3:
            return self.vector(value, key)
        raise self.fail(
            key,
            "[ixx, iyy, izz] (principal moments about the CoM, kg m^2) or a 3x3 matrix",
            value,
            "e.g. inertia = [150, 150, 120], or leave it out for a homogeneous box.",
        )

    def _arms(self, value: Any) -> list[dict[str, Any]]:
        if not isinstance(value, list) or not value or not all(isinstance(a, dict) for a in value):
            raise self.fail(
                "robot.arms",
                "one or more [[robot.arms]] tables",
                value,
                'write each arm as [[robot.arms]] with urdf = "arm.urdf" and mount_position.',
            )
        arms = []
        for i, arm in enumerate(value):
            prefix = f"robot.arms[{i}]."
            self.keys(arm, _ARM_KEYS, prefix)
            if "urdf" not in arm:
                raise self.fail(
                    prefix + "urdf", "the arm's URDF file", "<missing>", 'e.g. urdf = "arm.urdf".'
                )
            arms.append(
                {
                    "urdf": self._urdf(arm["urdf"], prefix + "urdf"),
                    "mount_position": self._triple(arm, "mount_position", prefix),
                    "mount_rpy": self._triple(arm, "mount_rpy", prefix),
                    "prefix": self.string(arm.get("prefix", ""), prefix + "prefix"),
                }
            )
        return arms

    def _library(self, value: Any) -> str:
        """A library robot's name, checked here so that a sweep refuses it before any case runs
        and a mistyped (or multi-megabyte) name is shown as an excerpt."""
        name = self.string(value, "robot.library")
        try:
            from freefloat import robots
        except ImportError:  # pragma: no cover - models not available
            return name
        known = robots.names()
        if name not in known:
            raise ConfigError(
                f"{self.where('robot.library')}: unknown robot {excerpt(name)}."
                f"{did_you_mean(name, known)} "
                f"Expected one of {list(known)} (see `freefloat robots`)."
            )
        return name

    def task_kind(self, table: dict[str, Any]) -> str:
        """``kind`` (or its older name ``type``) of the ``[task]`` table."""
        kind, type_ = table.get("kind"), table.get("type")
        if kind is not None and type_ is not None and kind != type_:
            raise self.fail(
                "task.kind",
                "kind or type, not two different kinds",
                f"{kind} and {type_}",
                "keep kind = ... only.",
            )
        name = "task.kind" if kind is not None else "task.type"
        given = kind if kind is not None else type_
        if isinstance(given, str) and given.replace("_", "-") in (
            "capture-detumble",
            "capture-and-detumble",
        ):
            raise self.fail(
                name,
                f"one of {list(_TASK_KINDS)}: the detumble phase is a table of a capture task",
                given,
                'write kind = "capture" and add a [task.detumble] table (duration, '
                "max_grasp_force, ...; docs/capture.md).",
            )
        return self.string(
            kind if kind is not None else (type_ or "point_to_point"), name, _TASK_KINDS
        )

    def task(self, table: dict[str, Any]) -> dict[str, Any]:
        kind = self.task_kind(table)
        if kind == "capture":
            return self.capture_task(table)
        if "detumble" in table:
            raise self.fail(
                "task.detumble",
                'a [task.detumble] table only on a capture task (kind = "capture")',
                f"<a {kind} task with [task.detumble]>",
                'set kind = "capture" with a [target], or remove [task.detumble].',
            )
        self.keys(table, _TASK_KEYS, "task.")
        out: dict[str, Any] = {"type": kind}
        if "q0" not in table:
            raise self.fail(
                "task.q0", "the initial joint positions", "<missing>", "add q0 = [...]."
            )
        for key in ("q0", "qf", "qd0", "qdf", "base_attitude0", "base_attitude_final"):
            if key in table:
                out[key] = self.vector(table[key], f"task.{key}")
        for key in ("joint_bounds", "rate_bounds", "torque_bounds"):
            if key in table:
                out[key] = self.bounds(table[key], f"task.{key}")
        if "tf" in table:
            value = table["tf"]
            out["tf"] = (
                self.bounds(value, "task.tf")
                if isinstance(value, list | dict)
                else self.positive(value, "task.tf", finite=True)
            )
        if "t0" in table:
            out["t0"] = self.finite(table["t0"], "task.t0")
        if "max_base_rotation" in table:
            out["max_base_rotation"] = self.positive(
                table["max_base_rotation"], "task.max_base_rotation", finite=True
            )
        if "max_joints" in table:
            # Only the limit's type here: the robot (built later) is checked by the task.
            out["max_joints"] = self.integer(table["max_joints"], "task.max_joints", 1, 100_000)
        if "guess" in table:
            out["guess"] = self.string(table["guess"], "task.guess", GUESSES)
        if "formulation" in table:
            out["formulation"] = self.string(table["formulation"], "task.formulation", FORMULATIONS)
        if "momentum" in table and "initial_base_twist" in table:
            raise self.fail(
                "task.momentum",
                "at most one of momentum and initial_base_twist (the twist gives the momentum)",
                "<both>",
                "remove one of the two keys.",
            )
        for key, what, example in (
            ("momentum", "[p; L] in world axes", "[0, 0, 2.0] (planar: p_x, p_y, L_z)"),
            ("initial_base_twist", "[v0; w0] in the base frame", "[0, 0, 0.1] (planar)"),
        ):
            if key in table:
                value = table[key]
                # The robot (planar or spatial) is not built yet: its size is checked by the
                # task, whose message build_task reports under this file's task section.
                if not isinstance(value, list) or len(value) not in (3, 6):
                    raise self.fail(
                        f"task.{key}",
                        f"3 numbers (planar robot) or 6 (spatial robot): {what}",
                        value,
                        f"e.g. {key} = {example}.",
                    )
                out[key] = self.vector(value, f"task.{key}")
        weights = self.table(table, "weights", optional=True, prefix="task.")
        self.keys(weights, _WEIGHT_KEYS, "task.weights.")
        out["weights"] = {
            k: self.finite(weights.get(k, 0.0), f"task.weights.{k}") for k in _WEIGHT_KEYS
        }
        if "end_effector" in table:
            value = table["end_effector"]
            if isinstance(value, list):  # [[task.end_effector]]: one table per target
                if not value:
                    raise self.fail(
                        "task.end_effector",
                        "one or more [[task.end_effector]] tables",
                        "an empty list",
                        "add frame and position to each target.",
                    )
                out["end_effector"] = [
                    self._target(item, f"task.end_effector[{i}]") for i, item in enumerate(value)
                ]
            else:
                ee = self.table(table, "end_effector", prefix="task.")
                out["end_effector"] = self._target(ee, "task.end_effector")
        if "qf" not in out and "end_effector" not in out:
            raise self.fail(
                "task.qf",
                "a joint target qf or a [task.end_effector] table",
                "<neither>",
                "add qf = [...] or [task.end_effector].",
            )
        return out

    def capture_task(self, table: dict[str, Any]) -> dict[str, Any]:
        """A ``[task]`` of kind ``"capture"`` (docs/capture.md): the keys the capture task
        takes, numbers evaluated; the target itself is the ``[target]`` section."""
        self.keys(table, _CAPTURE_KEYS, "task.")
        out: dict[str, Any] = {"type": "capture", "kind": "capture"}
        if "q0" not in table:
            raise self.fail(
                "task.q0", "the initial joint positions", "<missing>", "add q0 = [...]."
            )
        for key in ("q0", "qd0", "base_attitude0", "approach_axis", "roll_axis", "grasp_roll_axis"):
            if key in table:
                out[key] = self.vector(table[key], f"task.{key}")
        if "orientation" in table:
            out["orientation"] = self.string(
                table["orientation"], "task.orientation", _CAPTURE_ORIENTATIONS
            )
        for key in ("momentum", "initial_base_twist"):
            if key in table:
                out[key] = self.vector(table[key], f"task.{key}")
        if "momentum" in out and "initial_base_twist" in out:
            raise self.fail(
                "task.momentum",
                "at most one of momentum and initial_base_twist (the twist gives the momentum)",
                "<both>",
                "remove one of the two keys.",
            )
        for key in ("joint_bounds", "rate_bounds", "torque_bounds"):
            if key in table:
                out[key] = self.bounds(table[key], f"task.{key}")
        if "tf" in table:
            value = table["tf"]
            out["tf"] = (
                self.bounds(value, "task.tf")
                if isinstance(value, list | dict)
                else self.positive(value, "task.tf", finite=True)
            )
        if "t0" in table:
            out["t0"] = self.finite(table["t0"], "task.t0")
        if "frame" in table:
            out["frame"] = self.string(table["frame"], "task.frame")
        if "keep_out" in table:
            out["keep_out"] = self.positive(table["keep_out"], "task.keep_out", finite=True)
        if "keep_out_frames" in table:
            frames = table["keep_out_frames"]
            if not isinstance(frames, list) or not all(isinstance(f, str) for f in frames):
                raise self.fail(
                    "task.keep_out_frames",
                    "a list of frame names",
                    frames,
                    'e.g. keep_out_frames = ["link2", "end_effector"].',
                )
            out["keep_out_frames"] = list(frames)
        if "max_joints" in table:
            out["max_joints"] = self.integer(table["max_joints"], "task.max_joints", 1, 100_000)
        weights = self.table(table, "weights", optional=True, prefix="task.")
        self.keys(weights, _CAPTURE_WEIGHT_KEYS, "task.weights.")
        out["weights"] = {
            k: self.finite(weights[k], f"task.weights.{k}")
            for k in _CAPTURE_WEIGHT_KEYS
            if k in weights
        } or {"time": 1.0}
        if "tolerances" in table:
            tolerances = self.table(table, "tolerances", prefix="task.")
            self.keys(tolerances, _CAPTURE_TOLERANCE_KEYS, "task.tolerances.")
            out["tolerances"] = {
                k: self.finite(tolerances[k], f"task.tolerances.{k}") for k in tolerances
            }
        if "detumble" in table:
            out["detumble"] = self.detumble(self.table(table, "detumble", prefix="task."))
        return out

    def detumble(self, table: dict[str, Any]) -> dict[str, Any]:
        """The ``[task.detumble]`` table of a capture task: the phase after the capture."""
        self.keys(table, _DETUMBLE_KEYS, "task.detumble.")
        out: dict[str, Any] = {}
        if "duration" in table:
            value = table["duration"]
            out["duration"] = (
                self.bounds(value, "task.detumble.duration")
                if isinstance(value, list | dict)
                else self.positive(value, "task.detumble.duration", finite=True)
            )
        if "torque_bounds" in table:
            out["torque_bounds"] = self.bounds(
                table["torque_bounds"], "task.detumble.torque_bounds"
            )
        for key in ("max_grasp_force", "max_grasp_torque"):
            if key in table:
                out[key] = self.positive(table[key], f"task.detumble.{key}", finite=True)
        weights = self.table(table, "weights", optional=True, prefix="task.detumble.")
        self.keys(weights, _DETUMBLE_WEIGHT_KEYS, "task.detumble.weights.")
        out["weights"] = {
            k: self.finite(weights[k], f"task.detumble.weights.{k}")
            for k in _DETUMBLE_WEIGHT_KEYS
            if k in weights
        } or {"time": 1.0}
        return out

    def target(self, table: Any) -> TargetBody:
        """The ``[target]`` table as a validated :class:`~freefloat.models.TargetBody`."""
        if not isinstance(table, dict):
            raise self.fail("target", "a table", table, "write it as [target].")
        self.keys(table, _TARGET_KEYS, "target.")
        for required, example in (("mass", "mass = 800"), ("inertia", "inertia = [120, 150, 90]")):
            if required not in table:
                raise self.fail(
                    f"target.{required}",
                    "the target's mass (kg)"
                    if required == "mass"
                    else "its inertia about the CoM, body axes (kg m^2)",
                    "<missing>",
                    f"add {example}.",
                )
        values: dict[str, Any] = {"mass": self.finite(table["mass"], "target.mass")}
        inertia = table["inertia"]
        if isinstance(inertia, list) and inertia and all(isinstance(r, list) for r in inertia):
            values["inertia"] = [
                self.vector(row, f"target.inertia[{i}]") for i, row in enumerate(inertia)
            ]
        else:
            values["inertia"] = self.vector(inertia, "target.inertia")
        for key in _TARGET_KEYS[2:]:
            if key in table:
                values[key] = self.vector(table[key], f"target.{key}")
        try:
            return TargetBody(**values)
        except ModelError as error:
            # The model names "target: <key>: ..."; here it is this file's target.<key>.
            text = str(error)
            match = re.match(r"target: (\w+): ", text)
            key, rest = (match.group(1), text[match.end() :]) if match else ("", text)
            where = self.where(f"target.{key}" if key else "target")
            raise ConfigError(f"{where}: {rest}") from None

    def method(self, table: dict[str, Any]) -> MethodConfig:
        self.keys(table, _METHOD_KEYS, "method.")
        values: dict[str, Any] = {}
        if "scheme" in table:
            values["scheme"] = self.string(table["scheme"], "method.scheme", SCHEMES)
        if "refiner" in table:
            values["refiner"] = self._refiner(table["refiner"])
        if "tolerance" in table:
            tol = self.positive(table["tolerance"], "method.tolerance")
            if tol >= 1:
                raise self.fail(
                    "method.tolerance", "a number in (0, 1)", table["tolerance"], "e.g. 1e-3."
                )
            values["tolerance"] = tol
        for key in ("control_continuity", "warm_start"):
            if key in table:
                values[key] = self.boolean(table[key], f"method.{key}")
        if "max_mesh_iterations" in table:
            values["max_mesh_iterations"] = self.integer(
                table["max_mesh_iterations"], "method.max_mesh_iterations", 1, 1000
            )
        if "max_points" in table:
            values["max_points"] = self.integer(table["max_points"], "method.max_points", 1, 10**6)
        if "max_wall_time" in table:
            values["max_wall_time"] = self.positive(table["max_wall_time"], "method.max_wall_time")
        mesh = self.table(table, "initial_mesh", optional=True, prefix="method.")
        self.keys(mesh, _MESH_KEYS, "method.initial_mesh.")
        if "intervals" in mesh:
            values["intervals"] = self.integer(
                mesh["intervals"], "method.initial_mesh.intervals", 1, 10**5
            )
        if "degree" in mesh:
            values["degree"] = self.integer(mesh["degree"], "method.initial_mesh.degree", 1, 400)
        defaults = MethodConfig()
        intervals = values.get("intervals", defaults.intervals)
        degree = values.get("degree", defaults.degree)
        max_points = values.get("max_points", defaults.max_points)
        if intervals * degree > max_points:
            # The task has one phase: intervals x degree is every point the first NLP gets.
            # Refused here, before the robot is built, rather than left to the solve driver.
            raise self.fail(
                "method.initial_mesh",
                f"at most method.max_points = {max_points} collocation points (intervals x degree)",
                f"<{intervals} x {degree} = {intervals * degree} points>",
                "start coarse and let the refiner add points where the error needs them "
                "(e.g. intervals = 10, degree = 4), or raise method.max_points.",
            )
        if "derivatives" in table:
            values["derivatives"] = self.string(
                table["derivatives"], "method.derivatives", ("nodes", "graph")
            )
        if "jit" in table:
            jit = table["jit"]
            if not (isinstance(jit, bool) or jit == "auto"):
                raise self.fail("method.jit", 'true, false or "auto"', jit, 'e.g. jit = "auto".')
            values["jit"] = jit
        if "interim" in table:
            values["interim"] = self.string(table["interim"], "method.interim", ("tinycc", "vm"))
        if "threads" in table:
            threads = table["threads"]
            if isinstance(threads, str) and threads != "auto":
                raise self.fail(
                    "method.threads",
                    'an integer from 1 to 256 or "auto"',
                    threads,
                    'e.g. threads = 2, or threads = "auto" (the default).',
                )
            values["threads"] = (
                threads if threads == "auto" else self.integer(threads, "method.threads", 1, 256)
            )
        if "batch" in table:
            batch = table["batch"]
            if batch != "auto" and (isinstance(batch, bool) or batch not in (1, 4, 8)):
                raise self.fail(
                    "method.batch",
                    '1, 4, 8 or "auto"',
                    batch,
                    'e.g. batch = "auto" (the default: the widest this processor runs), or '
                    "batch = 1 for scalar compiled code.",
                )
            values["batch"] = batch
        if "bounds_between_nodes" in table:
            values["bounds_between_nodes"] = self.string(
                table["bounds_between_nodes"], "method.bounds_between_nodes", ("check", "impose")
            )
        options = self.table(table, "options", optional=True, prefix="method.")
        # Keys that [method] itself sets: passed on as refiner options they would collide
        # with get_refiner's own arguments (a TypeError "got multiple values").
        elsewhere = {
            "tolerance": "write tolerance = ... under [method] (or use --tol).",
            "name": "choose the refiner with refiner = ... under [method].",
        }
        for key in options:
            if key in elsewhere:
                raise self.fail(
                    f"method.options.{key}",
                    f"a refiner option ('{key}' belongs to [method], not [method.options])",
                    f"<{key} = {options[key]!r}>",
                    elsewhere[key],
                )
        values["options"] = {k: self._option(v, f"method.options.{k}") for k, v in options.items()}
        return MethodConfig(**values)

    def _option(self, value: Any, key: str) -> Any:
        """A refiner option: names and flags as given, integers kept integers (``max_degree``),
        tables (``estimate = {name = ...}``) option by option, other values as numbers."""
        if isinstance(value, int) and not isinstance(value, bool):
            self.number(value, key)  # an int beyond the float range is refused here
            return value
        if isinstance(value, bool | str):
            return value
        if isinstance(value, dict):
            return {k: self._option(v, f"{key}.{k}") for k, v in value.items()}
        return self.number(value, key)

    def _refiner(self, value: Any) -> str:
        name = self.string(value, "method.refiner")
        try:
            from freefloat.refinement import REFINERS  # type: ignore[attr-defined]
        except ImportError:  # pragma: no cover - refiners not available
            return name
        if name not in REFINERS:
            raise ConfigError(_unknown(self.where("method.refiner"), name, REFINERS))
        return name

    def ipopt(self, table: dict[str, Any]) -> dict[str, Any]:
        """IPOPT options, each checked against the installed IPOPT's catalogue.

        An allow-list, not a pass-through: unknown names, values outside an option's range and
        every option that names a file or a library (``hsllib``, ``output_file``, ...) are
        refused, so that a config can neither load code into the process nor write a file.
        """
        from freefloat.nlp.ipopt import check_option

        out: dict[str, Any] = {}
        for key, value in table.items():
            try:
                out[key] = check_option(key, value, self.where(f"ipopt.{key}"))
            except FreefloatError as error:
                raise ConfigError(str(error)) from None
        return out

    def output(self, table: dict[str, Any]) -> dict[str, Any]:
        self.keys(table, _OUTPUT_KEYS, "output.")
        directory = table.get("directory")
        if directory is not None:
            from freefloat.io.rundir import confined_directory

            directory = self.string(directory, "output.directory")
            confined_directory(directory, self.where("output.directory"))
        return {
            "directory": directory,
            "figures": self.boolean(table.get("figures", True), "output.figures"),
            "animation": self.boolean(table.get("animation", True), "output.animation"),
        }


__all__ = [
    "METHODS",
    "Config",
    "ConfigError",
    "FreefloatError",
    "MethodConfig",
    "load_config",
    "parse_config",
]
