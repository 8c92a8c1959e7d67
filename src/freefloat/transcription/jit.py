"""C code generation of the per-node derivative Functions, compiled once and cached on disk.

CasADi evaluates an SX Function in its virtual machine, one instruction at a time; the C code
it generates for the same Function, compiled by the system compiler, runs the same arithmetic
without the interpreter. For the 7-joint satellite arm the node Hessian (276k instructions) goes
from 1.17 ms to 0.25 ms per node and the node Jacobian (81k) from 0.34 to 0.024 ms with
``-O1`` (``benchmarks/derivatives.py``), for a one-off compile of about 45 s. The node Functions
do not depend on the mesh nor on the bounds (:mod:`.derivatives`), so a library is compiled
once per robot and cost structure and found again by every later solve, every mesh of a
refinement and every worker of a sweep (the file name is a hash of the Function, or of the
recipe that determines it: :func:`name_by_recipe`). Where the processor has AVX2 or AVX-512, the
node libraries evaluate a batch of nodes per call in its vector registers
(:mod:`freefloat.transcription.simd`; the batch is part of the name): the same numbers, a
further 3-5x on the node Hessian.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca

from freefloat._core.errors import SolverError, describe
from freefloat._core.toolchain import cache_directory, find_compiler

DEFAULT_FLAGS = ("-O1",)
"""Compiler flags. ``-O1``: measured on the 7-joint node Hessian, ``-O0`` compiles in 8 s but
runs 2.7x slower; ``-O2`` takes 8x longer to compile (259 s) for no gain."""


def library_path(
    function: ca.Function, flags: Sequence[str], directory: Path, batch: int = 1
) -> Path:
    """The cache file of ``function`` compiled with ``flags`` (content-addressed), evaluating
    ``batch`` nodes a call (:mod:`freefloat.transcription.simd`)."""
    return directory / f"{function.name()}_{_digest(function, tuple(flags), batch)}.so"


_DIGESTS: dict[tuple[int, tuple[str, ...], int], tuple[ca.Function, str]] = {}
"""Digests already computed, by Function identity (the Function is kept so that its id is not
reused): serializing the 7-joint node Hessian takes 0.8 s, and a solve asks several times."""

_RECIPES: dict[int, tuple[ca.Function, str]] = {}
"""Texts that determine a Function exactly, by identity (:func:`name_by_recipe`)."""

_SERIALIZED: dict[int, tuple[ca.Function, str]] = {}
"""Each Function's serialization, by identity: the digest's input, written again for a
background compile instead of serializing the Function a second time (``Function.save``)."""


def _serialized(function: ca.Function) -> str:
    if id(function) not in _SERIALIZED:
        _SERIALIZED[id(function)] = (function, function.serialize())
    return _SERIALIZED[id(function)][1]


def name_by_recipe(function: ca.Function, recipe: str) -> None:
    """Name ``function``'s library after ``recipe`` instead of after its serialization.

    ``recipe`` must determine the Function exactly: what it was built from (serialized) and a
    digest of the code that built it. Serializing the 7-joint satellite's node Hessian takes
    0.3-0.7 s, in every process, and on a run whose libraries are cached it is the only use of
    that text; the recipe of the node Functions serializes the phase's dynamics instead (5 ms,
    :func:`freefloat.transcription.derivatives.node_functions`).
    """
    _RECIPES[id(function)] = (function, recipe)


def _digest(function: ca.Function, flags: tuple[str, ...], batch: int = 1) -> str:
    key = (id(function), flags, batch)
    if key not in _DIGESTS:
        content = (
            "recipe:" + _RECIPES[id(function)][1]
            if id(function) in _RECIPES
            else _serialized(function)
        )
        _DIGESTS[key] = (function, _content_digest(content, flags, batch))
    return _DIGESTS[key][1]


def _content_digest(content: str, flags: Sequence[str], batch: int = 1) -> str:
    digest = hashlib.sha256()
    # A batch of 1 (scalar code) adds nothing, so that scalar libraries keep their names.
    batched = (f"batch={batch}",) if batch > 1 else ()
    for part in (ca.CasadiMeta.version(), " ".join(flags), *batched, content):
        digest.update(part.encode())
    return digest.hexdigest()[:20]


def recipe_library_path(
    name: str, recipe: str, flags: Sequence[str], directory: Path, batch: int = 1
) -> Path:
    """The cache file a Function called ``name`` and named after ``recipe``
    (:func:`name_by_recipe`) has, found without building the Function."""
    return directory / f"{name}_{_content_digest('recipe:' + recipe, tuple(flags), batch)}.so"


def recipe_file(stem: str, recipe: str, suffix: str, directory: Path) -> Path:
    """A cache file of data that goes with libraries named after ``recipe`` (any flags)."""
    return directory / f"{stem}_{_content_digest('data:' + recipe, ())}{suffix}"


def write_cache_file(path: Path, data: bytes) -> bool:
    """Write ``data`` to ``path`` atomically (a temporary name, then a rename); False when the
    cache folder cannot be written (the file only saves work, so nothing is raised)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, partial = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
        try:
            with os.fdopen(handle, "wb") as out:
                out.write(data)
            os.replace(partial, path)
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(partial)
    except OSError:
        return False
    return True


def compile_functions(
    functions: Sequence[ca.Function],
    *,
    flags: Sequence[str] = DEFAULT_FLAGS,
    directory: str | os.PathLike[str] | None = None,
    batch: int = 1,
) -> list[ca.Function]:
    """Compiled copies of ``functions``: loaded from the cache, else compiled, waiting for it.

    The compilers run in parallel, one process per missing library (:func:`start_compile`);
    a library that another process is compiling already is waited for, not compiled twice
    (gcc needs 3-4 GB for the 14-joint Hessian).

    Raises
    ------
    SolverError
        When no C compiler is found or compiling fails (with the compiler's last message).
    """
    pending = start_compile(
        functions, flags=flags, directory=directory, background=False, batch=batch
    )
    return pending.wait()


def is_cached(
    functions: Sequence[ca.Function],
    flags: Sequence[str] = DEFAULT_FLAGS,
    directory: str | os.PathLike[str] | None = None,
    batch: int = 1,
) -> bool:
    """True when every Function already has a compiled library in the cache."""
    folder = cache_directory(directory)
    return all(library_path(f, flags, folder, batch).exists() for f in functions)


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


@dataclass
class _Job:
    """One library being compiled: by a shell of ours, or by another process."""

    function: ca.Function
    target: Path
    log: Path
    process: subprocess.Popen | None = None
    """Our compile; None when another process holds the library's lock."""


@dataclass
class PendingCompile:
    """Compiles of a set of Functions running in the background (see :func:`start_compile`).

    The compile of each library is a shell of its own, in a session of its own: it holds the
    library's lock, writes under a temporary name and renames into place, so it finishes and
    fills the cache even when the process that started it ends first (or is interrupted);
    the next solve then finds the library.
    """

    functions: tuple[ca.Function, ...]
    paths: tuple[Path, ...]
    jobs: tuple[_Job, ...]
    started: float = field(default_factory=time.perf_counter)
    batch: int = 1
    """Nodes a call the libraries evaluate (:mod:`freefloat.transcription.simd`)."""

    def done(self) -> bool:
        """True when no compile of these libraries is running any more (ours or another's)."""
        return all(_finished(job) for job in self.jobs)

    def elapsed(self) -> float:
        """Seconds since the compiles started."""
        return time.perf_counter() - self.started

    def wait(self) -> list[ca.Function]:
        """Block until every library is compiled, then :meth:`load` them."""
        for job in self.jobs:
            if job.process is not None:
                job.process.wait()
            else:
                with _library_lock(job.target, blocking=True):
                    pass  # the other process's compile is over when its lock is free
        return self.load()

    def load(self) -> list[ca.Function]:
        """The compiled Functions (call when :meth:`done`).

        Raises
        ------
        SolverError
            When a library is missing: its compile failed (the compiler's last message).
        """
        failures = [_failure(job) for job in self.jobs if not job.target.exists()]
        if failures:
            raise SolverError(
                describe(
                    "derivatives: jit",
                    "the generated C code to compile",
                    "; ".join(failures),
                    "check the compiler (CC), or use batch=1 ([method] batch = 1: scalar code "
                    "without vector instructions), or jit=False."
                    if self.batch > 1
                    else "check the compiler (CC), or use jit=False.",
                )
            )
        pairs = zip(self.functions, self.paths, strict=True)
        return [ca.external(f.name(), str(p)) for f, p in pairs]


def start_compile(
    functions: Sequence[ca.Function],
    *,
    flags: Sequence[str] = DEFAULT_FLAGS,
    directory: str | os.PathLike[str] | None = None,
    background: bool = True,
    batch: int = 1,
) -> PendingCompile:
    """Start compiling every library of ``functions`` the cache lacks; return at once.

    Each library has its own lock (``.NAME.lock`` in the cache): a library another process is
    compiling is not compiled again, and two solves needing different Functions compile them at
    the same time. C code generation runs here (seconds); the compiler in the background, at
    the lowest CPU priority when ``background`` (``nice -n 19``): on a 2-core machine a compiler
    at normal priority took a core from the solve it runs beside (the UR5 reach: 57 s against
    37 s in the virtual machine alone).

    ``batch`` > 1: each library evaluates that many nodes a call, its C rewritten by
    :func:`freefloat.transcription.simd.batched_source` (``flags`` then carry the vector
    instruction set's, :attr:`freefloat.transcription.simd.Batch.flags`); a Function whose C the
    rewrite does not know is compiled as scalar code (its library's input sizes say which).

    Raises
    ------
    SolverError
        When no C compiler is found or the cache directory is not writable.
    """
    folder = cache_directory(directory)
    functions = tuple(functions)
    paths = tuple(library_path(f, flags, folder, batch) for f in functions)
    missing = [(f, p) for f, p in zip(functions, paths, strict=True) if not p.exists()]
    jobs: list[_Job] = []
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
        for function, target in missing:
            jobs.append(_start_job(function, target, compiler, list(flags), background, batch))
    return PendingCompile(functions, paths, tuple(jobs), batch=batch)


def _start_job(
    function: ca.Function,
    target: Path,
    compiler: str,
    flags: list[str],
    background: bool,
    batch: int = 1,
) -> _Job:
    log = target.with_name(f".{target.name}.log")
    lock = _open_lock(target)
    if not _try_lock(lock):
        lock.close()
        return _Job(function, target, log)  # another process compiles it
    with lock:
        if target.exists():  # compiled by another process while this one looked
            return _Job(function, target, log)
        work = Path(tempfile.mkdtemp(prefix=f".build-{target.stem}-", dir=target.parent))
        name = function.name()
        nice = ["nice", "-n", "19"] if background and shutil.which("nice") else []
        if background:
            # C generation takes seconds to tens of seconds for a spatial arm's Hessian: in the
            # background process too, from the Function serialized for the digest.
            (work / f"{name}.casadi").write_text(_serialized(function), encoding="utf-8")
            generate = shlex.join(
                [*nice, sys.executable, "-c", _GENERATE, str(work), name, str(batch), _SIMD]
            )
            generate += " && "
        else:
            generator = ca.CodeGenerator(f"{name}.c")
            generator.add(function)
            generator.generate(str(work) + os.sep)
            if batch > 1:
                _batch_source(work / f"{name}.c", batch)
            generate = ""
        partial = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        compile_command = [
            *nice,
            compiler,
            *flags,
            "-shared",
            "-fPIC",
            str(work / f"{name}.c"),
            "-o",
            str(partial),
        ]
        script = (
            f"{{ {generate}{shlex.join(compile_command)}; }} 2> {shlex.quote(str(log))} "
            f"&& mv -f {shlex.quote(str(partial))} {shlex.quote(str(target))}; "
            f"status=$?; rm -rf {shlex.quote(str(work))} {shlex.quote(str(partial))}; exit $status"
        )
        # The shell inherits the lock's descriptor: the lock is held until the compile ends,
        # whatever happens to this process; its own session keeps a Ctrl-C meant for the
        # solve from killing a compile that will serve the next one.
        process = subprocess.Popen(
            ["/bin/sh", "-c", script],
            pass_fds=(lock.fileno(),),
            start_new_session=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    _RUNNING.append(process)
    return _Job(function, target, log, process)


_SIMD = str(Path(__file__).with_name("simd.py"))
"""The batch rewrite's module, which the background process loads by its path (it imports
nothing of freefloat, whose import would cost that process half a second)."""

_GENERATE = (
    "import os, sys; import casadi as ca; "
    "work, name, batch, simd = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]; "
    "g = ca.CodeGenerator(name + '.c'); "
    "source = open(os.path.join(work, name + '.casadi'), encoding='utf-8').read(); "
    "g.add(ca.Function.deserialize(source)); "
    "g.generate(work + os.sep); "
    "import importlib.util as u; "
    "spec = u.spec_from_file_location('freefloat_simd', simd); m = u.module_from_spec(spec); "
    "sys.modules['freefloat_simd'] = m; spec.loader.exec_module(m); "
    "m.rewrite_file(os.path.join(work, name + '.c'), batch) if batch > 1 else None"
)
"""The background process's C generation: ``python -c _GENERATE WORK NAME BATCH SIMD``."""


def _batch_source(path: Path, batch: int) -> None:
    """Rewrite the generated C at ``path`` to evaluate ``batch`` nodes a call, where it can."""
    from freefloat.transcription.simd import rewrite_file

    rewrite_file(str(path), batch)


_RUNNING: list[subprocess.Popen] = []
"""Every compile this process started: kept referenced so that one still running when its
last user is gone is not reaped (and warned about) by the garbage collector."""


def _finished(job: _Job) -> bool:
    if job.process is not None:
        return job.process.poll() is not None
    if job.target.exists():
        return True
    lock = _open_lock(job.target)
    with lock:
        free = _try_lock(lock)  # the other compile is over (failed) when its lock is free
    return free


def _failure(job: _Job) -> str:
    try:
        lines = job.log.read_text(errors="replace").strip().splitlines()
    except OSError:
        lines = []
    last = lines[-1] if lines else "no message"
    return f"{job.function.name()}: {last[:200]}"


def _open_lock(target: Path):
    path = target.with_name(f".{target.name}.lock")
    try:
        return open(path, "a")
    except OSError as error:
        raise SolverError(
            describe(
                "derivatives: jit cache directory",
                "a writable directory",
                f"{path.parent} ({error.strerror})",
                "set FREEFLOAT_CACHE_DIR or Derivatives(cache_dir=...) to a writable folder.",
            )
        ) from None


def _try_lock(handle) -> bool:
    """Take the exclusive lock of ``handle`` without waiting; True when taken."""
    try:
        import fcntl
    except ImportError:  # not POSIX: concurrent compiles are wasteful but still correct
        return True
    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


@contextlib.contextmanager
def _library_lock(target: Path, *, blocking: bool) -> Iterator[None]:
    """The lock of one library, held for the block (POSIX ``flock``)."""
    with _open_lock(target) as handle:
        try:
            import fcntl
        except ImportError:
            yield
            return
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX if blocking else fcntl.LOCK_EX | fcntl.LOCK_NB)
        try:
            yield
        finally:
            fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
