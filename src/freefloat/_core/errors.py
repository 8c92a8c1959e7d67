"""Exceptions a user can cause.

Every message names the parameter (or ``file:key``), what was expected, what was given and how to
fix it. Use :func:`describe` to build such messages uniformly.
"""

from __future__ import annotations


class FreefloatError(Exception):
    """Base class of every error freefloat raises on purpose."""


class ProblemDefinitionError(FreefloatError, ValueError):
    """An optimal control problem was declared wrongly (sizes, bounds, dynamics, guess...)."""


class ModelError(FreefloatError, ValueError):
    """A robot model is invalid (inertia, joint type, kinematic loop, unknown frame...)."""


class ConfigError(FreefloatError, ValueError):
    """A configuration file or command-line value is invalid; the message names ``file:key``."""


class SolverError(FreefloatError, RuntimeError):
    """The NLP solver could not run at all (raised only with ``throw=True``)."""


MAX_SHOWN = 200
"""Most characters of a given value an error message shows (the rest is counted, not echoed)."""


def excerpt(value: object, limit: int = MAX_SHOWN) -> str:
    """``repr(value)``, cut to ``limit`` characters with the full length noted.

    A multi-megabyte string or list given by mistake must not fill the terminal, and a value
    whose ``repr`` cannot be built (nested deeper than the interpreter's recursion limit, an
    integer of more than 4300 digits, an object whose ``__repr__`` raises) must still give a
    message rather than a second exception.

    Parameters
    ----------
    value : object
        What was given.
    limit : int
        Longest text kept.
    """
    try:
        text = repr(value)
    except Exception:  # RecursionError, ValueError (int digits), a failing __repr__
        text = _fallback_repr(value)
    return shorten(text, limit)


def shorten(text: str, limit: int = MAX_SHOWN) -> str:
    """``text``, or its first ``limit`` characters followed by ``... (N characters)``."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


def _fallback_repr(value: object) -> str:
    import reprlib

    class _Bounded(reprlib.Repr):
        def repr_int(self, x: int, level: int) -> str:
            try:
                return shorten(repr(x), MAX_SHOWN)
            except ValueError:  # more digits than int -> str converts
                return f"<an integer of about {int(x.bit_length() * 0.30103) + 1} digits>"

        def repr_instance(self, x: object, level: int) -> str:
            return f"<{type(x).__name__} object>"

    bounded = _Bounded()
    bounded.maxlevel, bounded.maxlist, bounded.maxdict = 8, 20, 10
    bounded.maxstring = bounded.maxother = MAX_SHOWN
    try:
        return bounded.repr(value)
    except Exception:
        return f"<{type(value).__name__} object>"


def describe(where: str, expected: str, given: object, fix: str | None = None) -> str:
    """Format an error message: where, what was expected, what was given and the fix.

    Parameters
    ----------
    where : str
        The parameter, variable or ``file:key`` at fault, e.g. ``"phase 'p0', state 'x'"``.
    expected : str
        What would have been valid.
    given : object
        What was received; formatted with ``repr`` unless already a string. Either way at most
        :data:`MAX_SHOWN` characters of it are shown (see :func:`excerpt`).
    fix : str, optional
        One sentence telling the user how to correct it.
    """
    # A string may already be an excerpt ("...'... (1002 characters)"): the margin keeps its
    # count instead of cutting it again and counting the excerpt.
    given_text = shorten(given, MAX_SHOWN + 40) if isinstance(given, str) else excerpt(given)
    message = f"{where}: expected {expected}, got {given_text}."
    if fix:
        message += f" Fix: {fix}"
    return message
