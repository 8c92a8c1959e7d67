"""TOML configuration files -> a robot, a planning task and solve options.

Every error names ``file:key``, what was expected, what was given and how to fix it; unknown
keys are errors with a "did you mean". Numbers may be written as small arithmetic expressions
("pi/3"), evaluated by :mod:`freefloat.io.expressions` (never by ``eval``).

Layout of a config file (every section but ``[robot]`` and ``[task]`` is optional)::

    [robot]            library = "seed_two_link" | urdf = "arm.urdf" | [robot.planar] table
    [task]             q0, qf, qd0, qdf, tf, t0, joint_bounds, rate_bounds, torque_bounds,
                       base_attitude0, base_attitude_final, max_base_rotation
    [task.weights]     time, effort, base              (alpha, beta, gamma of the paper)
    [task.end_effector] frame, position, orientation
    [method]           scheme, refiner, tolerance, control_continuity, warm_start,
                       max_mesh_iterations, max_points, max_wall_time,
                       derivatives ("nodes" | "graph"), jit (true | false | "auto",
                       default "auto"), threads
    [method.initial_mesh] intervals, degree
    [method.options]   refiner options (e.g. r_max)
    [ipopt]            IPOPT options, passed through
    [output]           directory, figures, animation
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from freefloat._core.errors import ConfigError, FreefloatError
from freefloat.io.expressions import evaluate

SCHEMES = ("radau", "gauss")

METHODS: dict[str, dict[str, str]] = {
    "hp-radau": {"scheme": "radau", "refiner": "hp-adaptive"},
    "ph-radau": {"scheme": "radau", "refiner": "ph-adaptive"},
    "gpm": {"scheme": "gauss", "refiner": "p-only"},
    "p-radau": {"scheme": "radau", "refiner": "p-only"},
    "h-radau": {"scheme": "radau", "refiner": "h-only"},
}
"""Named methods for ``--method`` / ``--methods``: a scheme and a refiner.

``hp-radau`` is the paper's hp-RPM, ``gpm`` its Gauss pseudospectral baseline (one interval
whose degree is raised), ``ph-radau`` the ph method of Patterson, Hager & Rao (2015).
"""

_SECTIONS = ("robot", "task", "method", "ipopt", "output")
_ROBOT_KEYS = ("library", "urdf", "planar")
_PLANAR_KEYS = ("masses", "inertias", "a", "b", "name")
_TASK_KEYS = (
    "type",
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
)
_WEIGHT_KEYS = ("time", "effort", "base")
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
    "threads",
)
_MESH_KEYS = ("intervals", "degree")
_OUTPUT_KEYS = ("directory", "figures", "animation")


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
    threads: int = 1


@dataclass(frozen=True)
class Config:
    """A validated configuration file.

    Attributes
    ----------
    path : Path
        The file it was read from (relative paths inside it are relative to its folder).
    robot : dict
        ``{"library": name}``, ``{"urdf": path}`` or ``{"planar": {...}}``.
    task : dict
        Task keys with numbers evaluated; ``weights`` and ``end_effector`` as dicts.
    method : MethodConfig
    ipopt : dict
    output : dict
        ``directory`` (str or None), ``figures`` and ``animation`` (bool).
    """

    path: Path
    robot: dict[str, Any]
    task: dict[str, Any]
    method: MethodConfig
    ipopt: dict[str, Any]
    output: dict[str, Any]

    def resolved(self) -> dict[str, Any]:
        """The config with every default filled in, as plain data (for summary.json)."""
        method = dict(self.method.__dict__)
        method["initial_mesh"] = {
            "intervals": method.pop("intervals"),
            "degree": method.pop("degree"),
        }
        return {
            "file": str(self.path),
            "robot": self.robot,
            "task": self.task,
            "method": method,
            "ipopt": self.ipopt,
            "output": self.output,
        }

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
                    f"--tol: expected a number in (0, 1), got {tolerance!r}. Fix: e.g. --tol 1e-6."
                )
            method = MethodConfig(**{**method.__dict__, "tolerance": tolerance})
        return Config(self.path, self.robot, self.task, method, self.ipopt, self.output)


def _refiner_fields(method: str) -> set[str]:
    """Option names of the refiner of a named method (all names if refiners are unavailable)."""
    import dataclasses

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
    """The UTF-8 text of a config or sweep file; ConfigError naming the file if unreadable."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file. Fix: check the path.") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot be read ({error}).") from None


def parse_config(text: str, path: str | Path = "<config>") -> Config:
    """Validate TOML ``text`` as if read from ``path``."""
    path = Path(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML ({error}). Fix: correct the syntax.") from None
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
    )


def _unknown(where: str, given: str, choices) -> str:
    close = difflib.get_close_matches(given, list(choices), n=1)
    hint = f" Did you mean '{close[0]}'?" if close else ""
    return f"{where}: unknown value '{given}'; expected one of {sorted(choices)}.{hint}"


class _Reader:
    """Typed access to TOML values with ``file:key`` messages."""

    def __init__(self, file: str) -> None:
        self.file = file

    def where(self, key: str) -> str:
        return f"{self.file}:{key}"

    def fail(self, key: str, expected: str, given: object, fix: str) -> ConfigError:
        shown = given if isinstance(given, str) and given.startswith("<") else repr(given)
        return ConfigError(f"{self.where(key)}: expected {expected}, got {shown}. Fix: {fix}")

    def keys(self, table: Mapping[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f" Did you mean '{close[0]}'?" if close else ""
                raise ConfigError(
                    f"{self.where(prefix + key)}: unknown key '{key}'.{hint} "
                    f"Allowed here: {', '.join(allowed)}."
                )

    def table(self, data: Mapping[str, Any], key: str, *, optional: bool = False, prefix: str = ""):
        value = data.get(key, {} if optional else None)
        if not isinstance(value, dict):
            raise self.fail(prefix + key, "a table", value, f"write it as [{prefix}{key}].")
        return value

    # -- scalars -------------------------------------------------------------------------------

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool):
            raise self.fail(key, "a number", value, 'write e.g. 1.5 or "pi/3".')
        if isinstance(value, int | float):
            if math.isnan(value):
                raise self.fail(key, "a number, not nan", value, "write a number.")
            return float(value)
        if isinstance(value, str):
            return evaluate(value, self.where(key))
        raise self.fail(key, "a number", value, 'write e.g. 1.5 or "pi/3".')

    def positive(self, value: Any, key: str) -> float:
        number = self.number(value, key)
        if not number > 0:
            raise self.fail(key, "a positive number", value, "e.g. 1e-3.")
        return number

    def integer(self, value: Any, key: str, low: int = 1, high: int = 10**7) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(key, f"an integer in [{low}, {high}]", value, f"e.g. {max(low, 10)}.")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, "true or false", value, "write true or false (no quotes).")
        return value

    def string(self, value: Any, key: str, choices: tuple[str, ...] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(key, "a string", value, "quote it.")
        if choices is not None and value not in choices:
            raise ConfigError(_unknown(self.where(key), value, choices))
        return value

    def vector(self, value: Any, key: str) -> list[float]:
        if isinstance(value, list):
            return [self.number(v, f"{key}[{i}]") for i, v in enumerate(value)]
        return [self.number(value, key)]

    def scalar_or_vector(self, value: Any, key: str) -> float | list[float]:
        return self.vector(value, key) if isinstance(value, list) else self.number(value, key)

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
        return [
            self.scalar_or_vector(v, f"{key}.{side}")
            for v, side in zip(pair, ("lower", "upper"), strict=True)
        ]

    # -- sections ------------------------------------------------------------------------------

    def robot(self, table: dict[str, Any]) -> dict[str, Any]:
        self.keys(table, _ROBOT_KEYS, "robot.")
        given = [k for k in _ROBOT_KEYS if k in table]
        if len(given) != 1:
            raise self.fail(
                "robot",
                "exactly one of library, urdf or [robot.planar]",
                f"<{', '.join(given) or 'none'}>",
                'e.g. library = "seed_two_link" (see `freefloat robots`).',
            )
        kind = given[0]
        if kind == "library":
            return {"library": self.string(table["library"], "robot.library")}
        if kind == "urdf":
            urdf = Path(self.string(table["urdf"], "robot.urdf"))
            if not urdf.is_absolute():
                # Absolute, so that summary.json records a path that works from anywhere
                # (``freefloat verify`` falls back to it: the config copied into a results
                # directory no longer sits next to the URDF).
                urdf = (Path(self.file).parent / urdf).absolute()
            return {"urdf": str(urdf)}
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

    def task(self, table: dict[str, Any]) -> dict[str, Any]:
        self.keys(table, _TASK_KEYS, "task.")
        out: dict[str, Any] = {
            "type": self.string(
                table.get("type", "point_to_point"), "task.type", ("point_to_point",)
            )
        }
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
                else self.positive(value, "task.tf")
            )
        if "t0" in table:
            out["t0"] = self.number(table["t0"], "task.t0")
        if "max_base_rotation" in table:
            out["max_base_rotation"] = self.positive(
                table["max_base_rotation"], "task.max_base_rotation"
            )
        weights = self.table(table, "weights", optional=True, prefix="task.")
        self.keys(weights, _WEIGHT_KEYS, "task.weights.")
        out["weights"] = {
            k: self.number(weights.get(k, 0.0), f"task.weights.{k}") for k in _WEIGHT_KEYS
        }
        if "end_effector" in table:
            ee = self.table(table, "end_effector", prefix="task.")
            self.keys(ee, _EE_KEYS, "task.end_effector.")
            if "frame" not in ee or "position" not in ee:
                raise self.fail(
                    "task.end_effector",
                    "frame and position",
                    ee,
                    'e.g. frame = "end_effector", position = [1.0, 0.5].',
                )
            target: dict[str, Any] = {
                "frame": self.string(ee["frame"], "task.end_effector.frame"),
                "position": self.vector(ee["position"], "task.end_effector.position"),
            }
            if "orientation" in ee:
                value = ee["orientation"]
                if isinstance(value, list) and value and isinstance(value[0], list):
                    target["orientation"] = [
                        self.vector(row, f"task.end_effector.orientation[{i}]")
                        for i, row in enumerate(value)
                    ]
                else:
                    target["orientation"] = self.number(value, "task.end_effector.orientation")
            out["end_effector"] = target
        if "qf" not in out and "end_effector" not in out:
            raise self.fail(
                "task.qf",
                "a joint target qf or a [task.end_effector] table",
                "<neither>",
                "add qf = [...] or [task.end_effector].",
            )
        return out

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
        if "derivatives" in table:
            values["derivatives"] = self.string(
                table["derivatives"], "method.derivatives", ("nodes", "graph")
            )
        if "jit" in table:
            jit = table["jit"]
            if not (isinstance(jit, bool) or jit == "auto"):
                raise self.fail("method.jit", 'true, false or "auto"', jit, 'e.g. jit = "auto".')
            values["jit"] = jit
        if "threads" in table:
            values["threads"] = self.integer(table["threads"], "method.threads", 1, 256)
        options = self.table(table, "options", optional=True, prefix="method.")
        values["options"] = {k: self._option(v, f"method.options.{k}") for k, v in options.items()}
        return MethodConfig(**values)

    def _option(self, value: Any, key: str) -> Any:
        """A refiner option: names and flags as given, integers kept integers (``max_degree``),
        tables (``estimate = {name = ...}``) option by option, other values as numbers."""
        if isinstance(value, bool | str) or (
            isinstance(value, int) and not isinstance(value, bool)
        ):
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
        out: dict[str, Any] = {}
        for key, value in table.items():
            if isinstance(value, bool) or not isinstance(value, int | float | str):
                raise self.fail(
                    f"ipopt.{key}",
                    "a number or a string",
                    value,
                    "see the IPOPT options reference.",
                )
            out[key] = value
        return out

    def output(self, table: dict[str, Any]) -> dict[str, Any]:
        self.keys(table, _OUTPUT_KEYS, "output.")
        directory = table.get("directory")
        if directory is not None:
            directory = self.string(directory, "output.directory")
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
