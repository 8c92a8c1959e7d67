"""One run per results directory: written whole beside it, then swapped into its place.

A results directory (``freefloat solve``, ``compare``, a sweep's case) is never written in
place. :func:`results_directory` yields a new, private staging directory next to the target
(``.NAME.partial-XXXX``); the run's files are written there; then a manifest, ``run.json``,
is written last (every file's SHA-256, the run's id and status) and the staging directory
replaces the target in one step. So:

* a results directory always holds the files of exactly one run, complete, with its manifest;
  a run that fails or is interrupted while writing leaves the previous results untouched (and
  at worst a hidden ``.NAME.partial-*`` directory, which no reader takes for results);
* ``--force`` never mixes two runs: no old figure is left beside new data, and two concurrent
  runs into one directory leave the one that finished last, whole;
* nothing is written through a link planted in an old results directory: the new files are
  created in a fresh directory;
* ``freefloat verify`` checks the files against the manifest, so a config edited or swapped
  after the run is detected.

``--force`` replaces only a directory that holds a freefloat run (a manifest or a
``summary.json``) or nothing; any other non-empty directory is refused, so that a mistyped
``--out`` cannot delete a user's files.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from freefloat._core.errors import ConfigError
from freefloat._version import __version__
from freefloat.io.atomic import write_json

MANIFEST = "run.json"
"""The file written last into a results directory: the run's id, status and every file's hash."""

_RESULT_MARKERS = (MANIFEST, "summary.json")


def check_target(
    directory: str | Path, *, force: bool, what: str = "--out", markers: tuple[str, ...] = ()
) -> Path:
    """The absolute, symlink-resolved path of a results directory that may be (re)written.

    Checked before any work is done, so that a refusal costs nothing; checked again when the
    new run is swapped in. ``markers`` are more file names that mark a directory as results
    (a sweep's ``case.json``).

    Raises
    ------
    ConfigError
        If it is a file; if it holds files and ``force`` is false; or if it holds files that
        are not a freefloat run (``force`` replaces only results directories).
    """
    path = Path(directory)
    if "\0" in str(path):
        raise ConfigError(f"{what} {path!r}: expected a path, got one with a NUL character.")
    try:
        path = path.resolve()  # a link to a directory: write beside its target, keep the link
        if path.exists() and not path.is_dir():
            raise ConfigError(
                f"{what} {path}: expected a directory, got a file. Fix: choose another path."
            )
        entries = sorted(p.name for p in path.iterdir()) if path.is_dir() else []
    except OSError as error:
        raise ConfigError(f"{what} {path}: cannot be used ({error.strerror or error}).") from None
    if not entries:
        return path
    if not force:
        raise ConfigError(
            f"{what} {path}: expected an empty or new directory, got one with files in it. "
            "Fix: pass --force to replace the results there, or choose another directory."
        )
    if not any(name in entries for name in (*_RESULT_MARKERS, *markers)):
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        raise ConfigError(
            f"{what} {path}: expected a freefloat results directory to replace (with "
            f"{MANIFEST} or summary.json), got a directory with other files ({shown}). "
            "Fix: choose another directory; --force replaces only a previous run's results."
        )
    return path


def confined_directory(value: str, where: str) -> Path:
    """A directory named in a config file: relative, below the working directory.

    A config may come from someone else; the one who runs it chooses where results go outside
    the working directory, with ``--out``. So a config's ``output.directory`` may not be
    absolute, climb with ``..``, or hold a NUL character.

    Raises
    ------
    ConfigError
        Naming ``where`` (``file:key``).
    """
    path = Path(value)
    fix = "give a relative path such as out/NAME, or choose the directory with --out."
    if not value.strip() or "\0" in value:
        raise ConfigError(f"{where}: expected a directory name, got {value[:80]!r}. Fix: {fix}")
    if path.is_absolute() or value.startswith("~"):
        raise ConfigError(
            f"{where}: expected a path relative to the working directory, got the absolute "
            f"path {value[:200]!r}. Fix: {fix}"
        )
    if ".." in path.parts:
        raise ConfigError(
            f"{where}: expected a path below the working directory, got {value[:200]!r} "
            f"(with '..'). Fix: {fix}"
        )
    return path


@contextlib.contextmanager
def results_directory(
    directory: str | Path, *, force: bool, what: str = "--out", markers: tuple[str, ...] = ()
) -> Iterator[Path]:
    """Yield an empty staging directory; on success, make it the results directory ``directory``.

    Parameters
    ----------
    directory : str or Path
        The results directory; see :func:`check_target` for what may be replaced.
    force : bool
        Replace a previous run's results.
    what : str
        How messages name the directory (``--out``, ``case directory``).
    markers : tuple of str
        More file names that mark a directory as results, see :func:`check_target`.

    Raises
    ------
    ConfigError
        As :func:`check_target`, also when another run filled the directory meanwhile.
    """
    target = check_target(directory, force=force, what=what, markers=markers)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
        os.chmod(staging, 0o777 & ~_umask())  # mkdtemp makes it private (0700)
    except OSError as error:
        raise ConfigError(f"{what} {target}: cannot be created ({error.strerror}).") from None
    try:
        yield staging
        write_manifest(staging)
        with _locked(target.parent):
            check_target(target, force=force, what=what, markers=markers)
            _swap_in(staging, target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def write_manifest(directory: Path, **fields: Any) -> Path:
    """Write ``run.json``: a new run id, the freefloat version and the SHA-256 of every file.

    The status and the config's hash are read from the directory's ``summary.json`` and
    ``config.toml`` when present.
    """
    files = {
        path.relative_to(directory).as_posix(): file_hash(path)
        for path in sorted(directory.rglob("*"))
        if path.is_file() and not path.is_symlink() and path.name != MANIFEST
    }
    status = None
    with contextlib.suppress(OSError, ValueError, AttributeError):
        status = json.loads((directory / "summary.json").read_text(encoding="utf-8")).get("status")
    return write_json(
        directory / MANIFEST,
        {
            "run_id": uuid.uuid4().hex,
            "freefloat": __version__,
            "status": status,
            "complete": True,
            **fields,
            "files": files,
        },
    )


def file_hash(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_manifest(directory: str | Path, names: tuple[str, ...] | None = None) -> list[str]:
    """What is wrong with a results directory's files against its manifest ([] when nothing).

    Parameters
    ----------
    directory : str or Path
    names : tuple of str, optional
        The files to check (default: every file the manifest lists).
    """
    path = Path(directory)
    try:
        manifest = json.loads((path / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return [f"{MANIFEST} is missing: the directory is not marked as one complete run"]
    except (OSError, ValueError) as error:
        return [f"{MANIFEST} is unreadable ({error})"]
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, dict):
        return [f"{MANIFEST} lists no files"]
    problems = []
    for name in names if names is not None else tuple(files):
        recorded = files.get(name)
        file = path / name
        if recorded is None:
            problems.append(f"{name} is not part of the recorded run")
        elif file.is_symlink() or not file.is_file():
            problems.append(f"{name} is missing or not a plain file")
        elif file_hash(file) != recorded:
            problems.append(f"{name} was changed after the run (its SHA-256 differs)")
    return problems


def copy_file(source: str | Path, directory: Path, name: str) -> Path:
    """Copy ``source``'s bytes to ``directory/name`` atomically (never through a link there)."""
    from freefloat.io.atomic import atomic_open

    data = Path(source).read_bytes()
    with atomic_open(directory / name, "wb") as handle:
        handle.write(data)
    return directory / name


def _swap_in(staging: Path, target: Path) -> None:
    """Put ``staging`` where ``target`` is, in one step where the system allows it."""
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        shutil.rmtree(staging, ignore_errors=True)  # now holds the previous run
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
    os.rename(target, old / "previous")
    os.rename(staging, target)
    shutil.rmtree(old, ignore_errors=True)


_RENAME_EXCHANGE = 2


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd = -100
    done = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE)
    if done == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EPERM):
        return False  # a file system without exchange: fall back to two renames
    raise OSError(code, os.strerror(code), str(b))


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """An exclusive lock on ``folder`` (flock on the directory itself: no lock file left)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


__all__ = [
    "MANIFEST",
    "check_manifest",
    "check_target",
    "confined_directory",
    "copy_file",
    "file_hash",
    "results_directory",
    "write_manifest",
]
