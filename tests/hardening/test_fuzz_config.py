"""Fuzzing the config reader: whatever the text, ``parse_config`` returns a Config or raises
ConfigError, never another exception.

Three generators: valid configs built over the schema (they must parse), mutations of valid
configs (deleted keys, wrong types, random strings, out-of-range numbers, unknown keys), and
arbitrary text. Examples per test: ``FUZZ_EXAMPLES`` below; ``FREEFLOAT_FUZZ=1`` raises it to
20,000 (``make fuzz``).
"""

from __future__ import annotations

import math
import os
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from freefloat._core.errors import ConfigError
from freefloat.io.config import Config, parse_config

FUZZ = bool(os.environ.get("FREEFLOAT_FUZZ"))
FUZZ_EXAMPLES = {"valid": 300, "mutated": 400, "text": 200}
"""Default examples per generator (900 configs; parsing one takes well under a millisecond)."""


def _examples(kind: str) -> int:
    return 20_000 if FUZZ else FUZZ_EXAMPLES[kind]


def _settings(kind: str):
    return settings(
        max_examples=_examples(kind),
        deadline=None,
        derandomize=not FUZZ,  # the default run is reproducible; make fuzz explores
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        database=None,
    )


# -- a tiny TOML writer for the subset configs use ---------------------------------------------


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_string(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def _string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    return (
        '"'
        + "".join(
            f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F or c in '"\\' else c for c in text
        )
        + '"'
    )


def to_toml(data: dict[str, Any]) -> str:
    """Top-level keys as ``[section]`` headers when tables, nested tables inline."""
    lines = []
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"[{_string(key)}]")
            lines += [f"{_string(k)} = {_value(v)}" for k, v in value.items()]
        else:
            lines.insert(0, f"{_string(key)} = {_value(value)}")
    return "\n".join(lines) + "\n"


# -- valid configs over the schema --------------------------------------------------------------

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
expression = st.sampled_from(["pi/3", "4*pi/5", "-pi", "pi/14", "2*pi", "sqrt(2)", "-1e-3"])
number = st.one_of(finite, st.integers(-100, 100), expression)


def _vector(n: int):
    return st.lists(number, min_size=n, max_size=n)


@st.composite
def _bounds(draw, n: int):
    lo = draw(st.lists(finite, min_size=n, max_size=n))
    hi = [v + draw(st.floats(0.1, 100)) for v in lo]
    if draw(st.booleans()):
        return {"lower": lo, "upper": hi}
    return [lo, hi] if n > 1 or draw(st.booleans()) else [lo[0], hi[0]]


@st.composite
def valid_config(draw) -> dict[str, Any]:
    n = draw(st.integers(1, 3))
    robot = draw(
        st.one_of(
            st.builds(
                lambda name: {"library": name},
                st.sampled_from(["seed_two_link", "seed_two_link_rods", "satellite_iiwa14"]),
            ),
            st.builds(lambda u: {"urdf": u}, st.sampled_from(["arm.urdf", "/tmp/x.urdf"])),
            st.builds(
                lambda m, name: {
                    "planar": {"masses": m, "inertias": m, "a": m, "b": m, "name": name}
                },
                st.lists(st.floats(0.1, 50), min_size=n + 1, max_size=n + 1),
                st.text(min_size=0, max_size=20),
            ),
        )
    )
    task: dict[str, Any] = {"q0": draw(_vector(n))}
    if draw(st.booleans()):
        task["qf"] = draw(_vector(n))
    else:
        task["end_effector"] = {"frame": "end_effector", "position": draw(_vector(2))}
        if draw(st.booleans()):
            task["end_effector"]["orientation"] = draw(number)
    for key in ("qd0", "qdf"):
        if draw(st.booleans()):
            task[key] = draw(_vector(n))
    for key in ("joint_bounds", "rate_bounds", "torque_bounds"):
        if draw(st.booleans()):
            task[key] = draw(_bounds(n))
    task["tf"] = draw(st.one_of(st.floats(0.01, 1e3), _bounds(1)))
    if draw(st.booleans()):
        task["max_base_rotation"] = draw(st.floats(0.01, 3.0))
    task["weights"] = draw(
        st.dictionaries(st.sampled_from(["time", "effort", "base"]), finite, max_size=3)
    )
    method: dict[str, Any] = {}
    if draw(st.booleans()):
        method["scheme"] = draw(st.sampled_from(["radau", "gauss"]))
    if draw(st.booleans()):
        method["refiner"] = draw(st.sampled_from(["hp-adaptive", "ph-adaptive", "p-only"]))
    if draw(st.booleans()):
        method["tolerance"] = draw(st.floats(1e-12, 0.99))
    for key in ("control_continuity", "warm_start"):
        if draw(st.booleans()):
            method[key] = draw(st.booleans())
    if draw(st.booleans()):
        method["max_mesh_iterations"] = draw(st.integers(1, 1000))
    if draw(st.booleans()):
        method["initial_mesh"] = {
            # within the default max_points (5000): a larger first mesh is refused
            "intervals": (intervals := draw(st.integers(1, 100))),
            "degree": draw(st.integers(1, min(400, 5000 // intervals))),
        }
    data: dict[str, Any] = {"robot": robot, "task": task}
    if method:
        data["method"] = method
    if draw(st.booleans()):
        # Valid values of each option (its range in IPOPT's catalogue): the reader checks them.
        values = {
            "tol": st.floats(1e-12, 1.0),
            "max_iter": st.integers(0, 10**4),
            "print_level": st.integers(0, 12),
            "linear_solver": st.just("mumps"),
        }
        keys = draw(st.lists(st.sampled_from(sorted(values)), max_size=3, unique=True))
        data["ipopt"] = {key: draw(values[key]) for key in keys}
    if draw(st.booleans()):
        data["output"] = {"directory": "out/x", "figures": draw(st.booleans())}
    return data


@_settings("valid")
@given(valid_config())
def test_valid_configs_parse(data):
    config = parse_config(to_toml(data), "fuzz.toml")
    assert isinstance(config, Config)
    assert len(config.task["q0"]) == len(data["task"]["q0"])


# -- mutations -------------------------------------------------------------------------------------

junk = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=30),
    st.sampled_from(["pi/0", "1e308*10", "__import__('os')", "10**10**10", "nan", "", "-"]),
    st.lists(st.one_of(st.integers(), st.text(max_size=5)), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path (dict keys and list indices) inside ``data``."""
    found = []
    if isinstance(data, dict):
        for k, v in data.items():
            found.append((*prefix, k))
            found += _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            found.append((*prefix, i))
            found += _paths(v, (*prefix, i))
    return found


def _strip_none(value: Any) -> Any:
    """TOML has no null: a ``None`` drawn as junk means "key deleted"."""
    if isinstance(value, dict):
        return {k: _strip_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        return [_strip_none(v) for v in value if v is not None]
    return value


@st.composite
def mutated_config(draw) -> dict[str, Any]:
    data = draw(valid_config())
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(data)
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["delete", "replace", "unknown"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "replace":
            parent[path[-1]] = draw(junk)
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=12))] = draw(junk)
        if not data:
            break
    return _strip_none(data)


@_settings("mutated")
@given(mutated_config())
def test_mutated_configs_give_a_config_or_a_config_error(data):
    try:
        text = to_toml(data)
    except TypeError:  # pragma: no cover - the writer only sees TOML types
        return
    try:
        parse_config(text, "mutant.toml")
    except ConfigError as error:
        message = str(error)
        assert message.startswith("mutant.toml"), message  # names the file (and key)


# -- arbitrary text --------------------------------------------------------------------------------

toml_ish = st.lists(
    st.one_of(
        st.sampled_from(["[robot]", "[task]", "[method]", "[ipopt]", "[output]", "[task.weights]"]),
        st.builds(
            lambda k, v: f"{k} = {v}",
            st.sampled_from(["library", "q0", "qf", "tf", "tolerance", "degree", "x", "time"]),
            st.one_of(
                st.text(max_size=15),
                st.sampled_from(['"seed_two_link"', "[1, 2]", '["pi", "e"]', "{lower = 1}"]),
            ),
        ),
        st.text(max_size=40),
    ),
    max_size=12,
).map("\n".join)


@_settings("text")
@given(toml_ish)
def test_arbitrary_text_gives_a_config_or_a_config_error(text):
    try:
        parse_config(text, "text.toml")
    except ConfigError as error:
        assert str(error).startswith("text.toml")
