"""Sweep files (TOML): a base config, axes over config keys, grid or random samples -> cases.

A sweep file::

    base = "seed_two_link.toml"       # a config file, relative to this file; or a [base] table
    mode = "grid"                     # the Cartesian product of the axes (default), or "random"

    [axes]
    "task.qf[0]" = ["pi/6", "pi/4", "pi/3"]          # a list of values
    "task.weights.base" = {low = 0, high = 4, num = 5}   # grid: num values from low to high

    [output]
    directory = "out/my_sweep"        # default out/<sweep file name>
    figures = false                   # per-case PNG figures (default false)

``[base]`` may hold config sections that override the base file's, and ``file`` for the base
file itself (a base table without ``file`` is a complete config). With ``mode = "random"``,
``samples = N`` cases are drawn with ``seed = S``; an axis is then a list to choose from or a
range ``{low = .., high = ..}`` (``log = true`` draws uniformly in log space).

Each case is built as TOML and validated by :func:`freefloat.io.config.parse_config`, so a case
is checked exactly like a config file; a mistake is reported as the sweep file's key
(``sweep.toml:axes."task.qff"[0]: task.qff: unknown key 'qff'. Did you mean 'qf'?``).
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from freefloat._core.checks import check_bool, check_int, check_keys, did_you_mean, shown
from freefloat._core.errors import ConfigError, describe, excerpt, shorten
from freefloat.io.config import Config, load_toml, parse_config, read_text
from freefloat.io.expressions import evaluate
from freefloat.sweep._keys import Step, covers, flatten, get_value, parse_key, set_value
from freefloat.sweep._toml import dumps

SWEEP_KEYS = ("base", "mode", "samples", "seed", "axes", "output")
"""Top-level keys of a sweep file."""
MODES = ("grid", "random")
OUTPUT_KEYS = ("directory", "figures")
AXIS_SECTIONS = ("robot", "task", "method", "ipopt")
"""Config sections an axis may vary (``output`` belongs to the sweep, not to its cases)."""
MAX_CASES = 100_000
"""Most cases one sweep file may define (a typo in a grid should not allocate millions)."""


@dataclass(frozen=True)
class Axis:
    """One varied config key.

    Attributes
    ----------
    key : str
        The config key as written, e.g. ``"task.qf[0]"``.
    values : tuple or None
        The grid values, or the values a random sample chooses from; None for a range.
    low, high : float
        The range of a random axis (``values`` is None).
    log : bool
        Draw a random range uniformly in log space.
    """

    key: str
    steps: tuple[Step, ...]
    values: tuple[Any, ...] | None = None
    low: float = math.nan
    high: float = math.nan
    log: bool = False


@dataclass(frozen=True)
class Case:
    """One config of a sweep.

    Attributes
    ----------
    id : str
        12 hex digits of the SHA-256 of the resolved inputs (robot, task, method, ipopt), so
        the same inputs give the same id in any sweep and on any machine.
    index : int
        Position in the sweep (grid order, or sample number).
    values : dict
        Axis key -> the value as written in the sweep file (an expression stays a string).
    columns : dict
        Flattened table columns of the resolved axis values (``task.qf[0]`` -> 1.047...).
    config : Config
        The validated config of the case.
    toml : str
        Its TOML text (the case directory's ``config.toml``).
    """

    id: str
    index: int
    values: dict[str, Any]
    columns: dict[str, Any]
    config: Config
    toml: str


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file and its cases.

    Attributes
    ----------
    path : Path
        The sweep file.
    base : Path or None
        The base config file, if any.
    mode : str
        ``"grid"`` or ``"random"``.
    axes : tuple of Axis
    cases : tuple of Case
        Distinct cases in sweep order (a combination that resolves to the same inputs as an
        earlier one is kept once; ``duplicates`` counts them).
    columns : tuple of str
        The axis columns of the table, flattened (``task.qf[0]``, ``task.qf[1]``...).
    output : dict
        ``directory`` (str or None) and ``figures`` (bool).
    samples, seed : int or None
        Of a random sweep.
    duplicates : int
    """

    path: Path
    base: Path | None
    mode: str
    axes: tuple[Axis, ...]
    cases: tuple[Case, ...]
    columns: tuple[str, ...]
    output: dict[str, Any] = field(default_factory=dict)
    samples: int | None = None
    seed: int | None = None
    duplicates: int = 0

    def numeric_columns(self) -> list[str]:
        """Axis columns whose values are all numbers and take more than one value."""
        out = []
        for column in self.columns:
            values = [case.columns.get(column) for case in self.cases]
            if all(_is_number(v) for v in values) and len(set(values)) > 1:
                out.append(column)
        return out


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file and every case it defines.

    Raises
    ------
    ConfigError
        If the file (or its base config) is missing or not TOML, or any key, axis or case is
        invalid; the message names ``file:key``.
    """
    path = Path(path)
    return parse_sweep(read_text(path), path)


def parse_sweep(text: str, path: str | Path = "<sweep>") -> Sweep:
    """Validate sweep TOML ``text`` as if read from ``path`` (relative paths start there)."""
    path = Path(path)
    data = load_toml(text, path)
    reader = _SweepReader(path)
    reader.known(data, SWEEP_KEYS, "")
    base_file, overrides, base_data = reader.base(data)
    mode = reader.mode(data)
    samples, seed = reader.sampling(data, mode)
    axes = reader.axes(data, mode)
    output = reader.output(data)
    combos = reader.combinations(axes, mode, samples, seed)
    builder = _CaseBuilder(path, base_file, base_data, overrides, axes)
    cases: list[Case] = []
    seen: set[str] = set()
    for index, combo in enumerate(combos):
        case = builder.build(index, combo)
        if case.id in seen:
            continue
        seen.add(case.id)
        cases.append(case)
    columns: list[str] = []
    for case in cases:
        columns += [c for c in case.columns if c not in columns]
    return Sweep(
        path=path,
        base=base_file,
        mode=mode,
        axes=tuple(axes),
        cases=tuple(cases),
        columns=tuple(columns),
        output=output,
        samples=samples,
        seed=seed,
        duplicates=len(combos) - len(cases),
    )


def case_id(config: Config) -> str:
    """12 hex digits identifying the resolved inputs of ``config`` (not its file or output)."""
    resolved = config.resolved()
    inputs = {k: resolved[k] for k in ("robot", "task", "method", "ipopt")}
    text = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class _SweepReader:
    """The sweep file's own keys, with ``file:key`` messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, expected: str, given: Any, fix: str) -> ConfigError:
        return ConfigError(describe(f"{self.path}:{key}", expected, shown(given), fix))

    def known(self, table: dict[str, Any], allowed: tuple[str, ...], prefix: str) -> None:
        check_keys(table, allowed, str(self.path), prefix)

    def count(self, table: dict[str, Any], key: str, what: str, fix: str, prefix: str = "") -> int:
        """``table[key]``: a number of ``what`` (cases or grid values), in [1, MAX_CASES]."""
        return check_int(
            table.get(key),
            f"{self.path}:{prefix}{key}",
            1,
            MAX_CASES,
            noun=f"the number of {what}, an integer",
            fix=fix,
            given="<missing>" if key not in table else None,
            error=ConfigError,
        )

    def base(self, data: dict[str, Any]) -> tuple[Path | None, dict[str, Any], dict[str, Any]]:
        """(base file, inline overrides, merged config data)."""
        if "base" not in data:
            raise self.fail(
                "base",
                'a base config: base = "config.toml" or a [base] table',
                "<missing>",
                'add e.g. base = "seed_two_link.toml".',
            )
        value = data["base"]
        if isinstance(value, str):
            file, overrides = value, {}
        elif isinstance(value, dict):
            overrides = dict(value)
            file = overrides.pop("file", None)
            if file is not None and not isinstance(file, str):
                raise self.fail("base.file", "a path (a string)", file, "quote it.")
        else:
            raise self.fail(
                "base", "a path or a table", value, 'write base = "config.toml" or [base].'
            )
        if "output" in overrides:
            raise ConfigError(
                f"{self.path}:base.output: a sweep's output is its own [output] table "
                "(directory, figures), not a case's. Fix: move it to [output]."
            )
        _absolute_urdf(overrides, self.path.parent)
        merged: dict[str, Any] = {}
        base_file = None
        if file is not None:
            base_file = Path(file) if Path(file).is_absolute() else self.path.parent / file
            try:
                missing = not base_file.exists()
            except (OSError, ValueError):  # a name too long, a NUL byte
                missing = True
            if missing:
                raise self.fail(
                    "base" if isinstance(value, str) else "base.file",
                    "an existing config file (relative to the sweep file)",
                    file,
                    f"check the path; it was looked for at {shorten(str(base_file))}.",
                )
            # As a config file: UTF-8 with or without a byte-order mark, nesting bounded.
            merged = load_toml(read_text(base_file), base_file)
            _absolute_urdf(merged, base_file.parent)
            merged.pop("output", None)  # the sweep's [output] decides where cases go
        elif not overrides:
            raise self.fail(
                "base", "a base config file or config sections", value, 'add file = "...".'
            )
        return base_file, overrides, _merge(merged, overrides)

    def mode(self, data: dict[str, Any]) -> str:
        mode = data.get("mode", "grid")
        if mode not in MODES:
            raise ConfigError(
                f"{self.path}:mode: unknown value {excerpt(mode)}; expected one of "
                f"{list(MODES)}.{did_you_mean(str(mode), MODES)}"
            )
        return mode

    def sampling(self, data: dict[str, Any], mode: str) -> tuple[int | None, int | None]:
        if mode == "grid":
            for key in ("samples", "seed"):
                if key in data:
                    raise ConfigError(
                        f'{self.path}:{key}: only for mode = "random" (a grid takes every '
                        f'combination of the axes). Fix: remove {key}, or set mode = "random".'
                    )
            return None, None
        samples = self.count(data, "samples", "random cases", "add e.g. samples = 20.")
        seed = check_int(
            data.get("seed", 0),
            f"{self.path}:seed",
            0,
            expected="a non-negative integer",
            fix="e.g. seed = 0.",
            error=ConfigError,
        )
        return samples, seed

    def axes(self, data: dict[str, Any], mode: str) -> list[Axis]:
        table = data.get("axes")
        if not isinstance(table, dict) or not table:
            raise self.fail(
                "axes",
                "an [axes] table of config keys and their values",
                "<missing>" if table is None else table,
                'add e.g. [axes] "task.weights.base" = [0, 1, 2].',
            )
        axes = []
        for key, value in table.items():
            where = f'axes."{shorten(key)}"'
            steps = parse_key(key)
            if steps is None or steps[0].name not in AXIS_SECTIONS:
                expected = (
                    f'a dotted config key in {", ".join(AXIS_SECTIONS)}, like "task.qf", '
                    '"task.qf[0]" or "task.weights.base"'
                )
                if steps is not None and steps[0].name is not None:
                    close = difflib.get_close_matches(steps[0].name, AXIS_SECTIONS, n=1)
                    if close:
                        expected += f" (did you mean '{close[0]}{key[len(steps[0].name) :]}'?)"
                raise self.fail(where, expected, key, "quote the key and check its spelling.")
            axes.append(self.axis(where, key, steps, value, mode))
        return axes

    def axis(self, where: str, key: str, steps: tuple[Step, ...], value: Any, mode: str) -> Axis:
        if isinstance(value, list):
            if not value:
                raise self.fail(where, "a non-empty list of values", value, "give values.")
            if mode == "grid":
                texts = [json.dumps(v, sort_keys=True) for v in value]
                repeated = [v for i, v in enumerate(value) if texts[i] in texts[:i]]
                if repeated:
                    raise self.fail(
                        where,
                        "distinct values",
                        value,
                        f"remove the repeated {excerpt(repeated[0])}.",
                    )
            return Axis(key, steps, values=tuple(value))
        if isinstance(value, dict):
            allowed = ("low", "high", "num", "log") if mode == "grid" else ("low", "high", "log")
            self.known(value, allowed, where + ".")
            for side in ("low", "high"):
                if side not in value:
                    raise self.fail(
                        where, "both low and high", value, f"add {side} = ... to the range."
                    )
            low = self.number(value["low"], where + ".low")
            high = self.number(value["high"], where + ".high")
            log = check_bool(value.get("log", False), f"{self.path}:{where}.log", error=ConfigError)
            if not high >= low:
                raise self.fail(where, "low <= high", value, "swap them.")
            if log and not low > 0:
                raise self.fail(
                    where + ".low",
                    "a positive number with log = true",
                    low,
                    "make low positive, or drop log.",
                )
            if mode == "random":
                return Axis(key, steps, low=low, high=high, log=log)
            fix = "add num = 5 (or give a list of values)."
            num = self.count(value, "num", "grid values", fix, prefix=where + ".")
            points = np.geomspace(low, high, num) if log else np.linspace(low, high, num)
            return Axis(key, steps, values=tuple(float(p) for p in points))
        fix = (
            "give a list, e.g. [0, 1, 2], or {low = 0, high = 2, num = 3}."
            if mode == "grid"
            else "give a list to choose from, or {low = 0, high = 2}."
        )
        raise self.fail(where, "a list of values or a range table", value, fix)

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise self.fail(key, "a number", value, 'write e.g. 1.5 or "pi/3".')
        if isinstance(value, str):
            number = evaluate(value, f"{self.path}:{key}")
        else:
            try:
                number = float(value)
            except OverflowError:  # an integer of 309 digits or more
                number = math.inf
        # "inf" as an expression too: a range to inf gives NaN or inf grid values and draws.
        if not math.isfinite(number):
            raise self.fail(key, "a finite number", value, "write a finite number.")
        return number

    def output(self, data: dict[str, Any]) -> dict[str, Any]:
        table = data.get("output", {})
        if not isinstance(table, dict):
            raise self.fail("output", "a table", table, "write it as [output].")
        self.known(table, OUTPUT_KEYS, "output.")
        directory = table.get("directory")
        if directory is not None and not isinstance(directory, str):
            raise self.fail("output.directory", "a path (a string)", directory, "quote it.")
        if directory is not None:
            from freefloat.io.rundir import confined_directory

            confined_directory(directory, f"{self.path}:output.directory")
        figures = check_bool(
            table.get("figures", False), f"{self.path}:output.figures", error=ConfigError
        )
        return {"directory": directory, "figures": figures}

    def combinations(
        self, axes: list[Axis], mode: str, samples: int | None, seed: int | None
    ) -> list[list[tuple[Any, int | None]]]:
        """Per case, per axis: (value, its index in the axis's list or None for a range)."""
        if mode == "grid":
            count = math.prod(len(a.values or ()) for a in axes)
            if count > MAX_CASES:
                raise self.fail(
                    "axes",
                    f"at most {MAX_CASES} cases",
                    f"<{' x '.join(str(len(a.values or ())) for a in axes)} = {count}>",
                    'use fewer values, or mode = "random" with samples = N.',
                )
            lists = [list(enumerate(a.values or ())) for a in axes]
            return [[(v, i) for i, v in combo] for combo in itertools.product(*lists)]
        rng = np.random.default_rng(seed)
        out = []
        for _ in range(samples or 0):
            combo: list[tuple[Any, int | None]] = []
            for axis in axes:
                if axis.values is not None:
                    i = int(rng.integers(len(axis.values)))
                    combo.append((axis.values[i], i))
                elif axis.log:
                    draw = math.exp(rng.uniform(math.log(axis.low), math.log(axis.high)))
                    combo.append((float(draw), None))
                else:
                    combo.append((float(rng.uniform(axis.low, axis.high)), None))
            out.append(combo)
        return out


class _CaseBuilder:
    """Case configs from the merged base data and one combination of axis values."""

    def __init__(
        self,
        path: Path,
        base_file: Path | None,
        base_data: dict[str, Any],
        overrides: dict[str, Any],
        axes: list[Axis],
    ) -> None:
        self.path = path
        self.base_file = base_file
        self.base_data = base_data
        self.override_keys = [k for name, v in overrides.items() for k in flatten(name, v)]
        self.axes = axes

    def build(self, index: int, combo: list[tuple[Any, int | None]]) -> Case:
        data = copy.deepcopy(self.base_data)
        for axis, (value, _) in zip(self.axes, combo, strict=True):
            why = set_value(data, axis.steps, copy.deepcopy(value))
            if why is not None:
                raise ConfigError(
                    f'{self.path}:axes."{shorten(axis.key)}": cannot set it in the base config: '
                    f"{why}. Fix: give the list in the base config (or [base]), or vary the "
                    f"whole '{shorten(_list_key(axis.key))}'."
                )
        try:
            toml = dumps(data)
        except TypeError as error:
            raise ConfigError(f"{self.path}:axes: {error}.") from None
        try:
            config = parse_config(toml, self.path)
        except ConfigError as error:
            raise self.relocate(error, combo) from None
        resolved = config.resolved()
        columns: dict[str, Any] = {}
        values: dict[str, Any] = {}
        for axis, (value, _) in zip(self.axes, combo, strict=True):
            values[axis.key] = value
            columns.update(flatten(axis.key, get_value(resolved, axis.steps, value)))
        return Case(case_id(config), index, values, columns, config, toml)

    def relocate(self, error: ConfigError, combo: list[tuple[Any, int | None]]) -> ConfigError:
        """The config's ``file:key`` message, pointed at the sweep file key that caused it."""
        text = str(error)
        prefix = f"{self.path}:"
        if not text.startswith(prefix):
            return error
        rest = text[len(prefix) :]
        key = rest.split(":", 1)[0].strip()
        for axis, (value, i) in zip(self.axes, combo, strict=True):
            if covers(axis.key, key) or covers(key, axis.key):
                which = f"[{i}]" if i is not None else f" (value {excerpt(value)})"
                return ConfigError(f'{self.path}:axes."{shorten(axis.key)}"{which}: {rest}')
        if any(covers(k, key) or covers(key, k) for k in self.override_keys):
            return ConfigError(f"{self.path}:base.{rest}")
        if self.base_file is not None:
            return ConfigError(f"{self.base_file}:{rest}")
        return ConfigError(f"{self.path}:base.{rest}")


def _list_key(key: str) -> str:
    """``task.qf`` of ``task.qf[1]``: the key of the list an indexed key points into."""
    return key.split("[", 1)[0]


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` applied: tables merge key by key, other values replace."""
    out = copy.deepcopy(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _absolute_urdf(data: dict[str, Any], folder: Path) -> None:
    """Make ``robot.urdf`` and every ``[[robot.arms]]`` ``urdf`` absolute, relative to the file
    that wrote them (cases run elsewhere)."""
    robot = data.get("robot")
    if not isinstance(robot, dict):
        return
    holders = [robot] + [arm for arm in robot.get("arms") or [] if isinstance(arm, dict)]
    for holder in holders:
        if isinstance(holder.get("urdf"), str):
            urdf = Path(holder["urdf"])
            if not urdf.is_absolute():
                holder["urdf"] = str((folder / urdf).absolute())


__all__ = ["MAX_CASES", "Axis", "Case", "Sweep", "case_id", "load_sweep", "parse_sweep"]
