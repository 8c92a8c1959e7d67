"""Objects validated once, when constructed, and immutable afterwards.

A problem is checked as a whole when it is declared (sizes, bounds, functions at the guess); an
attribute changed later (``phase.tf = (0, -5)``) would skip every check and reach the
transcription unvalidated. Classes with a hand-written ``__init__`` that must stay consistent
derive from :class:`Immutable` and call :meth:`Immutable._seal` at its end; dataclasses use
``frozen=True`` instead.
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError


class Immutable:
    """Attributes may be set while ``__init__`` runs; after :meth:`_seal` they are fixed.

    ``functools.cached_property`` still works: it stores into ``__dict__`` directly.
    """

    _sealed: bool = False

    def _seal(self) -> None:
        object.__setattr__(self, "_sealed", True)

    def _refuse(self, name: str) -> FrozenInstanceError:
        kind = type(self).__name__
        return FrozenInstanceError(
            f"{kind}.{name}: a {kind} is validated when it is built and cannot be changed "
            f"afterwards. Fix: build a new {kind} with the value you want."
        )

    def __setattr__(self, name: str, value: object) -> None:
        if self._sealed:
            raise self._refuse(name)
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        if self._sealed:
            raise self._refuse(name)
        object.__delattr__(self, name)
