"""IPOPT's linear algebra on an OpenBLAS built for this processor.

MUMPS, IPOPT's linear solver, spends its factorization time in the level-3 BLAS (``dgemm``,
``dtrsm``, ``dsyrk``) on the dense fronts of the KKT matrix, and a collocation NLP of a spatial
arm has large ones: the states, controls and multipliers of one interval couple densely. The
OpenBLAS that CasADi's wheels bundle (``libcasadi-tp-openblas``) is built for one processor
only, the Core 2 (SSE3 kernels, no AVX), so on any processor of the last decade it leaves most
of the arithmetic unit idle. ``scipy-openblas32``, the OpenBLAS SciPy builds on, carries the
kernels of every x86-64 generation and picks the one of the processor it runs on
(``DYNAMIC_ARCH``); its entry points are the same, with the prefix ``scipy_``.

CasADi opens its plugins with ``RTLD_DEEPBIND``, so a BLAS loaded before them (or through
``LD_PRELOAD``) does not reach MUMPS: each plugin's own dependencies come first. What does reach
it is the dynamic linker's rule that a library already loaded under the soname a plugin asks
for is the one it gets. :func:`use_native_blas` therefore compiles, once per CasADi and
scipy-openblas32 version and cached next to the compiled derivatives, a small library with the
soname ``libcasadi-tp-openblas.so.0`` whose every BLAS and LAPACK entry point is one jump to the
same routine of scipy-openblas32, and loads it before the first IPOPT solver exists. Where that
is not possible (not x86-64 Linux, no C compiler or ``nm``, no scipy-openblas32, CasADi's own
OpenBLAS already loaded, a plugin needing an entry point the other library lacks) nothing
changes and the reason is kept in :class:`NativeBlas`.

Set ``FREEFLOAT_BLAS=casadi`` to keep CasADi's bundled OpenBLAS.
"""

from __future__ import annotations

import ctypes
import hashlib
import mmap
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

from freefloat._core.errors import describe
from freefloat._core.toolchain import cache_directory, find_compiler

ENVIRONMENT = "FREEFLOAT_BLAS"
"""``casadi`` keeps CasADi's bundled OpenBLAS; unset or ``native`` uses scipy-openblas32."""

SONAME = "libcasadi-tp-openblas.so.0"
"""The soname under which CasADi's plugins ask for their BLAS."""

PREFIX = "scipy_"
"""The prefix of scipy-openblas32's entry points (``scipy_dgemm_``)."""

_OPENBLAS_CONTROL = (
    "openblas_get_config",
    "openblas_get_corename",
    "openblas_get_num_threads",
    "openblas_get_parallel",
    "openblas_set_num_threads",
)
"""OpenBLAS's own functions, forwarded too, so that thread counts set by name reach the BLAS
that runs (:mod:`freefloat.nlp.threads`)."""


@dataclass(frozen=True)
class NativeBlas:
    """Which BLAS IPOPT's linear solver uses in this process.

    Attributes
    ----------
    active : bool
        Whether the forwarding library is loaded (MUMPS runs on scipy-openblas32).
    reason : str
        Why not, where ``active`` is false; the library's path where it is true.
    core : str or None
        The kernel family the BLAS in use picked (``"SkylakeX"``, ``"Haswell"``, ``"CORE2"``),
        where it can say.
    """

    active: bool
    reason: str
    core: str | None = None


_STATE: NativeBlas | None = None
_HANDLES: list[ctypes.CDLL] = []
"""The loaded libraries, kept so that they stay loaded for the life of the process."""


def use_native_blas(cache_dir: str | os.PathLike[str] | None = None) -> NativeBlas:
    """Give IPOPT's linear solver scipy-openblas32 in place of CasADi's Core 2 OpenBLAS.

    Call before the first IPOPT solver of the process is created (:mod:`freefloat.nlp.ipopt`
    does); later calls return the first one's result. Never raises: where the library cannot
    be built or loaded, CasADi's own OpenBLAS stays and :attr:`NativeBlas.reason` says why.
    """
    global _STATE
    if _STATE is None:
        _STATE = _activate(cache_dir)
    return _STATE


def native_blas_state() -> NativeBlas | None:
    """The result of :func:`use_native_blas` in this process, ``None`` before its first call."""
    return _STATE


def blas_description() -> str:
    """The BLAS under MUMPS in this process, in words, for a results file's provenance."""
    state = _STATE
    if state is None:
        return "not chosen yet (no IPOPT solver created)"
    if state.active:
        from importlib.metadata import version

        return f"scipy-openblas32 {version('scipy-openblas32')} ({state.core} kernels)"
    return f"CasADi's bundled OpenBLAS ({state.reason})"


def _activate(cache_dir: str | os.PathLike[str] | None) -> NativeBlas:
    choice = os.environ.get(ENVIRONMENT, "").strip().lower()
    if choice == "casadi":
        return NativeBlas(False, f"{ENVIRONMENT}=casadi")
    if choice not in ("", "native"):
        reason = describe(
            f"environment variable {ENVIRONMENT}",
            '"native" (the default) or "casadi"',
            repr(os.environ[ENVIRONMENT]),
            f"unset it, or set {ENVIRONMENT}=casadi to keep CasADi's bundled OpenBLAS; "
            "CasADi's is kept for now.",
        )
        warnings.warn(reason, stacklevel=3)
        return NativeBlas(False, reason)
    if not sys.platform.startswith("linux") or platform.machine() != "x86_64":
        # The forwarding stubs are x86-64 jumps, the soname rule the dynamic linker's.
        return NativeBlas(
            False, f"only on x86-64 Linux (this is {sys.platform}, {platform.machine()})"
        )
    bundled = _bundled_openblas()
    if bundled is None:
        return NativeBlas(False, f"CasADi has no {SONAME} of its own")
    if _is_loaded(SONAME):
        return NativeBlas(False, f"{SONAME} was loaded before (an IPOPT solver already ran)")
    try:
        import scipy_openblas32
    except ImportError:
        return NativeBlas(False, "scipy-openblas32 is not installed")
    native = Path(scipy_openblas32.get_lib_dir()) / scipy_openblas32.get_library(fullname=True)
    try:
        library = _forwarding_library(bundled, native, cache_dir)
    except _Unavailable as reason:
        return NativeBlas(False, str(reason))
    try:
        handle = ctypes.CDLL(str(library))
    except OSError as error:
        return NativeBlas(False, f"{library} does not load: {error}")
    _HANDLES.append(handle)
    return NativeBlas(True, str(library), _core(handle))


class _Unavailable(Exception):
    """The forwarding library cannot be built here; the message says why."""


def _bundled_openblas() -> Path | None:
    import casadi

    path = Path(casadi.__file__).parent / SONAME
    return path if path.exists() else None


def _is_loaded(name: str) -> bool:
    try:
        ctypes.CDLL(name, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
    except OSError:
        return False
    return True


def _core(handle: ctypes.CDLL) -> str | None:
    function = getattr(handle, "openblas_get_corename", None)
    if function is None:
        return None
    function.restype = ctypes.c_char_p
    value = function()
    return value.decode() if value else None


def _symbol_tables(requests: list[tuple[Path, bool]]) -> list[set[str]]:
    """The dynamic function symbols each ``(path, defined)`` defines (or, ``defined=False``,
    imports), the ``nm`` processes side by side (one after the other they took a second of a
    first run: CasADi's libraries are large)."""
    nm = shutil.which("nm")
    if nm is None:
        raise _Unavailable("no nm (binutils) on the PATH to read the libraries' symbols")
    processes = []
    try:
        for path, defined in requests:
            flag = "--defined-only" if defined else "--undefined-only"
            processes.append(
                subprocess.Popen(
                    [nm, "-D", flag, str(path)],
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                )
            )
        listings = [process.communicate() for process in processes]
    except OSError as error:
        raise _Unavailable(f"nm cannot run: {error}") from None
    finally:
        for process in processes:
            if process.poll() is None:
                process.kill()
                process.wait()
    tables = []
    for (path, defined), process, (listing, errors) in zip(
        requests, processes, listings, strict=True
    ):
        if process.returncode != 0:
            raise _Unavailable(f"nm cannot read {path}: {errors.strip()[-200:]}")
        names = set()
        for line in listing.splitlines():
            fields = line.split()
            if defined and len(fields) == 3 and fields[1] in ("T", "W", "i"):
                names.add(fields[2].split("@")[0])
            elif not defined and len(fields) == 2 and fields[0] in ("U", "w"):
                names.add(fields[1].split("@")[0])
        tables.append(names)
    return tables


def _forwarded_names(bundled: Path, native: Path) -> list[str]:
    """The entry points to forward: every BLAS/LAPACK routine (Fortran names, ``cblas_``,
    ``LAPACKE_``) and OpenBLAS control function both libraries have.

    Refuses (:class:`_Unavailable`) when a CasADi library that loads the bundled OpenBLAS
    imports a routine the forwarding library would not have.
    """
    consumers = _consumers(bundled)
    native_names, wanted, *imports = _symbol_tables(
        [(native, True), (bundled, True), *((consumer, False) for consumer in consumers)]
    )
    offered = {name[len(PREFIX) :] for name in native_names if name.startswith(PREFIX)}

    def public(name: str) -> bool:
        return (
            name.endswith("_")
            or name.startswith(("cblas_", "LAPACKE_"))
            or name in _OPENBLAS_CONTROL
        )

    names = sorted(name for name in wanted & offered if public(name))
    provided = set(names)
    for consumer, imported in zip(consumers, imports, strict=True):
        missing = (imported & wanted) - provided
        if missing:
            raise _Unavailable(
                f"{consumer.name} needs {', '.join(sorted(missing)[:5])} from {SONAME}, "
                "which scipy-openblas32 does not provide"
            )
    return names


def _consumers(bundled: Path) -> list[Path]:
    """CasADi's libraries that load the bundled OpenBLAS (its soname in their dynamic strings)."""
    found: dict[tuple[str, int], Path] = {}
    for path in sorted(bundled.parent.glob("*.so*")):
        stem = path.name.split(".so")[0]
        if path.is_symlink() or stem == bundled.name.split(".so")[0]:
            continue
        try:
            # The wheels hold libipopt.so, .so.3 and .so.3.14.19 as three equal copies.
            key = (stem, path.stat().st_size)
            if key not in found and _mentions(path, SONAME.encode()):
                found[key] = path
        except OSError:
            continue
    return list(found.values())


def _mentions(path: Path, text: bytes) -> bool:
    """Whether the file ``path`` contains ``text`` (mapped, not read: CasADi's libraries are
    tens of MB)."""
    with open(path, "rb") as file:
        if os.fstat(file.fileno()).st_size == 0:
            return False
        with mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as mapped:
            return mapped.find(text) >= 0


def _source(names: list[str]) -> str:
    stubs = "".join(
        f'__asm__(".globl {name}\\n.type {name},@function\\n'
        f'{name}:\\n\\tjmp {PREFIX}{name}@PLT\\n");\n'
        for name in names
    )
    return (
        "/* Every entry point jumps to scipy-openblas32's routine of the same name: the"
        " arguments, Fortran's hidden string lengths included, pass through untouched. */\n" + stubs
    )


def _forwarding_library(
    bundled: Path, native: Path, cache_dir: str | os.PathLike[str] | None
) -> Path:
    """The forwarding library's path, built into the cache on first use."""
    from importlib.metadata import version

    # A new CasADi may import routines this build does not forward: its own library.
    recipe = "\n".join(
        [
            "freefloat native BLAS 1",
            version("casadi"),
            version("scipy-openblas32"),
            str(bundled.resolve()),
            str(bundled.stat().st_mtime_ns),
            str(native.resolve()),
            str(native.stat().st_mtime_ns),
        ]
    )
    folder = cache_directory(cache_dir)
    target = folder / f"native_blas_{hashlib.sha256(recipe.encode()).hexdigest()[:20]}.so"
    if target.exists():
        return target
    compiler = find_compiler()
    if compiler is None:
        raise _Unavailable("no C compiler on the PATH ($CC, cc, gcc or clang)")
    names = _forwarded_names(bundled, native)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-native-blas-") as work:
            source = Path(work) / "native_blas.c"
            source.write_text(_source(names))
            built = Path(work) / "native_blas.so"
            command = [
                compiler,
                "-shared",
                "-fPIC",
                "-o",
                str(built),
                str(source),
                f"-Wl,-soname,{SONAME}",
                str(native),
                f"-Wl,-rpath,{native.parent}",
            ]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                raise _Unavailable(f"the compiler failed: {result.stderr.strip()[-300:]}")
            os.replace(built, target)  # atomic: a concurrent build writes the same bytes
    except OSError as error:
        raise _Unavailable(f"cannot write {folder}: {error.strerror}") from None
    return target
