"""C code generation of the per-node derivative Functions, compiled once and cached on disk.

CasADi evaluates an SX Function in its virtual machine, one instruction at a time; the C code
it generates for the same Function, compiled by the system compiler, runs the same arithmetic
without the interpreter. For the 7-joint satellite arm the node Hessian (276k instructions) goes
from 1.17 ms to 0.25 ms per node and the node Jacobian (81k) from 0.34 to 0.024 ms with
``-O1`` (``benchmarks/derivatives.py``), for a one-off compile of about 45 s. The node Functions
do not depend on the mesh nor on the bounds (:mod:`.derivatives`), so a library is compiled
once per robot and cost structure and found again by every later solve, every mesh of a
refinement and every worker of a sweep (the file name is a hash of the Function).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import casadi as ca

from freefloat._core.errors import SolverError, describe

DEFAULT_FLAGS = ("-O1",)
"""Compiler flags. ``-O1``: measured on the 7-joint node Hessian, ``-O0`` compiles in 8 s but
runs 2.7x slower; ``-O2`` takes 8x longer to compile (259 s) for no gain."""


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


def library_path(function: ca.Function, flags: Sequence[str], directory: Path) -> Path:
    """The cache file of ``function`` compiled with ``flags`` (content-addressed)."""
    digest = hashlib.sha256()
    for part in (ca.CasadiMeta.version(), " ".join(flags), function.serialize()):
        digest.update(part.encode())
    return directory / f"{function.name()}_{digest.hexdigest()[:20]}.so"


def compile_functions(
    functions: Sequence[ca.Function],
    *,
    flags: Sequence[str] = DEFAULT_FLAGS,
    directory: str | os.PathLike[str] | None = None,
) -> list[ca.Function]:
    """Compiled copies of ``functions``: loaded from the cache, else generated and compiled.

    The compilers run in parallel, one process per missing library; each library is written
    under a temporary name and renamed into place, so concurrent solves (sweep workers) never
    load a half-written file; and a lock on the cache makes a second process wait for the
    first one's compile instead of compiling the same Function again (gcc needs 3-4 GB for the
    14-joint Hessian).

    Raises
    ------
    SolverError
        When no C compiler is found or compiling fails (with the compiler's last message).
    """
    folder = cache_directory(directory)
    paths = [library_path(f, flags, folder) for f in functions]
    missing = [(f, p) for f, p in zip(functions, paths, strict=True) if not p.exists()]
    if missing:
        compiler = find_compiler()
        if compiler is None:
            raise SolverError(
                describe(
                    "derivatives: jit",
                    "a C compiler on the PATH ($CC, cc, gcc or clang)",
                    "none found",
                    "install gcc, or use jit=False (CasADi's virtual machine).",
                )
            )
        _make_directory(folder)
        with _locked(folder / ".lock"):
            # Another process may have compiled them while this one waited for the lock.
            missing = [(f, p) for f, p in missing if not p.exists()]
            if missing:
                _compile(missing, compiler, list(flags), folder)
    return [ca.external(f.name(), str(p)) for f, p in zip(functions, paths, strict=True)]


def is_cached(
    functions: Sequence[ca.Function],
    flags: Sequence[str] = DEFAULT_FLAGS,
    directory: str | os.PathLike[str] | None = None,
) -> bool:
    """True when every Function already has a compiled library in the cache."""
    folder = cache_directory(directory)
    return all(library_path(f, flags, folder).exists() for f in functions)


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive advisory lock on ``path`` (POSIX ``flock``; no lock where unavailable)."""
    try:
        import fcntl
    except ImportError:  # not POSIX: concurrent compiles are wasteful but still correct
        yield
        return
    try:
        handle = open(path, "a")  # noqa: SIM115 (closed below, after the unlock)
    except OSError as error:
        raise SolverError(
            describe(
                "derivatives: jit cache directory",
                "a writable directory",
                f"{path.parent} ({error.strerror})",
                "set FREEFLOAT_CACHE_DIR or Derivatives(cache_dir=...) to a writable folder.",
            )
        ) from None
    with handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)


def _make_directory(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise SolverError(
            describe(
                "derivatives: jit cache directory",
                "a writable directory",
                f"{folder} ({error.strerror})",
                "set FREEFLOAT_CACHE_DIR or Derivatives(cache_dir=...) to a writable folder.",
            )
        ) from None


def _compile(
    jobs: Sequence[tuple[ca.Function, Path]], compiler: str, flags: list[str], folder: Path
) -> None:
    with tempfile.TemporaryDirectory(prefix="freefloat-jit-") as work:
        running = []
        for function, target in jobs:
            name = function.name()
            generator = ca.CodeGenerator(f"{name}.c")
            generator.add(function)
            generator.generate(work + os.sep)
            partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
            command = [compiler, *flags, "-shared", "-fPIC", f"{work}/{name}.c", "-o", str(partial)]
            process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
            running.append((process, partial, target, command))
        failures = []
        for process, partial, target, command in running:
            _, stderr = process.communicate()
            if process.returncode == 0:
                os.replace(partial, target)
            else:
                partial.unlink(missing_ok=True)
                last = (stderr.strip().splitlines() or ["no message"])[-1]
                failures.append(f"{' '.join(command[:2])}...: {last[:200]}")
        if failures:
            raise SolverError(
                describe(
                    "derivatives: jit",
                    "the generated C code to compile",
                    "; ".join(failures),
                    "check the compiler (CC), or use jit=False.",
                )
            )
