"""A small TOML writer for config data (tables, arrays, strings, numbers, booleans).

Each case of a sweep is a config file: its data is written back to TOML so that it is validated
by :func:`freefloat.io.config.parse_config` exactly like a file a user wrote, and so that the
case's results directory holds a ``config.toml`` that ``freefloat solve`` and ``freefloat verify``
read as they are. Only what :mod:`tomllib` reads back to equal data is written; the standard
library has no TOML writer and this avoids a dependency.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

from freefloat._core.errors import excerpt

_BARE = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def dumps(data: Mapping[str, Any]) -> str:
    """TOML text of ``data``, such that ``tomllib.loads(dumps(data)) == data``.

    Tables become ``[section]`` headers (nested ones ``[a.b]``); tables inside arrays become
    inline tables. Raises :class:`TypeError` for a value TOML cannot hold (``None``, objects).
    """
    lines: list[str] = []
    _table(data, [], lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _table(data: Mapping[str, Any], prefix: list[str], lines: list[str]) -> None:
    scalars = {k: v for k, v in data.items() if not isinstance(v, Mapping)}
    tables = {k: v for k, v in data.items() if isinstance(v, Mapping)}
    if prefix and (scalars or not tables):
        lines.append("")
        lines.append("[" + ".".join(_key(k) for k in prefix) + "]")
    for key, value in scalars.items():
        lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in tables.items():
        _table(value, [*prefix, key], lines)


def _key(key: str) -> str:
    # fullmatch: re's "$" also matches before a final newline, and "a\n" is no bare key.
    return key if _BARE.fullmatch(key) else _string(key)


def _string(text: str) -> str:
    """A TOML basic string.

    Not ``json.dumps``: JSON writes a character outside the Basic Multilingual Plane (an emoji
    in a robot name or a URDF path) as a surrogate pair ``\\ud83d\\ude00``, which TOML refuses.
    Here quotes, backslashes and control characters are escaped and every other character is
    written as itself (the file is UTF-8). A lone surrogate cannot be written to UTF-8 at all.
    """
    out = []
    for char in text:
        code = ord(char)
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04x}")
        elif 0xD800 <= code <= 0xDFFF:
            raise TypeError(
                f"TOML cannot hold the string {excerpt(text)}: it holds a lone surrogate "
                f"U+{code:04X}, which is no Unicode character"
            )
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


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
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"TOML cannot hold {type(value).__name__} value {excerpt(value)}")
