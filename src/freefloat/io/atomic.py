"""Atomic file writes: a temporary file in the same directory, then ``os.replace``.

A reader never sees a half-written file, and a failed or interrupted write leaves the previous
version (or nothing) in place.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from freefloat._core.errors import ConfigError, shorten


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """Open a temporary sibling of ``path`` for writing; rename it onto ``path`` on success."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        # mkstemp creates the file private (0600); give it the permissions open() would have.
        os.fchmod(fd, 0o666 & ~_umask())
    except OSError as error:
        raise _unwritable(target, error) from error
    try:
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException as error:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(error, OSError):
            # A full disk or a read-only folder: our error (exit code 2), not a traceback.
            raise _unwritable(target, error) from error
        raise


def _umask() -> int:
    """The process umask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _unwritable(target: Path, error: OSError) -> ConfigError:
    fix = os_error_fix(error)
    return ConfigError(
        f"{shorten(str(target))}: expected a writable file, got an OS error "
        f"({os_error_reason(error)})." + (f" Fix: {fix}" if fix else "")
    )


_FIXES = {
    errno.ENOSPC: "free disk space, or choose an --out directory on another disk.",
    errno.EDQUOT: "free space within your disk quota, or choose another --out directory.",
    errno.EACCES: "choose a writable --out directory, or change its permissions.",
    errno.EPERM: "choose a writable --out directory, or change its permissions.",
    errno.EROFS: "choose an --out directory on a writable file system.",
    errno.EISDIR: "a directory is in the way: remove it, or choose another --out directory.",
    errno.ENOTDIR: "a file is in the way of a directory: choose another --out directory.",
    errno.EEXIST: "something is in the way: remove it, or choose another --out directory.",
    errno.ENAMETOOLONG: "choose a shorter path.",
}


def os_error_reason(error: OSError) -> str:
    """The operating system's reason for ``error``, without the (possibly huge) file name."""
    if isinstance(error, shutil.SameFileError):
        return shorten(str(error))  # "'a' and 'b' are the same file": it has no strerror
    if error.strerror:
        return error.strerror
    return shorten(str(error) or type(error).__name__)


def os_error_fix(error: OSError) -> str | None:
    """The fix that matches ``error``'s cause, or None when there is no better advice than the
    reason itself (a full disk is one cause among many: "free disk space" for a permission
    error or a named pipe sends the user the wrong way)."""
    if isinstance(error, shutil.SameFileError):
        return "choose an --out directory other than the folder of the input file."
    if isinstance(error, shutil.SpecialFileError):
        return "give a regular file, not a named pipe or a device (save it to a file first)."
    return _FIXES.get(error.errno) if error.errno is not None else None


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as handle:
        handle.write(text)
    return Path(path)


def write_json(path: str | os.PathLike, data: Any) -> Path:
    """Write ``data`` as indented JSON atomically (NaN written as null)."""
    return write_text(path, json.dumps(_clean(data), indent=2, allow_nan=False) + "\n")


def _clean(value: Any) -> Any:
    """JSON-safe copy: NaN and inf become None, numpy scalars and arrays become Python."""
    import math

    import numpy as np

    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
