"""Where freefloat keeps the libraries it compiles, and which C compiler builds them."""

from __future__ import annotations

import os
import shutil
from pathlib import Path


def cache_directory(configured: str | os.PathLike[str] | None = None) -> Path:
    """Where compiled libraries live: ``configured``, else ``$FREEFLOAT_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/freefloat/jit`` (``~/.cache/freefloat/jit``)."""
    if configured is not None:
        return Path(configured)
    if os.environ.get("FREEFLOAT_CACHE_DIR"):
        return Path(os.environ["FREEFLOAT_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "freefloat" / "jit"


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    return None
