"""Exact NLP derivatives assembled from per-node derivative Functions.

Every nonlinear constraint and objective term of a collocation NLP, except the few boundary
ones, is a constant linear combination of *node outputs*

    r_j = [f(t_j, x_j, u_j, p) (tf - t0) / s_x, c(t_j, x_j, u_j, p), L(t_j, x_j, u_j, p) (tf - t0)]

(dynamics divided by the state scale, path constraints, integrands), each a function of the
node's own *local variables* ``v_j = [x_j, u_j, t0, tf, p]`` (scaled). So

    dg/dz = A + C blkdiag(dr_j/dv_j) P        (A: constant Jacobian of the linear part)
    d2/dz2 (lam_f f + lam_g' g) = P' blkdiag(d2/dv_j2 (m_j' r_j)) P,   m = C' lam_g + lam_f c_f

with ``C`` the constant coefficients and ``P`` the selection of each node's variables. The
per-node Jacobian and Hessian are small SX Functions built **once per phase** (independent of
the mesh) and mapped over the nodes; a mesh only brings the numeric index arrays that scatter
their nonzeros into the NLP's sparse matrices (one sparse matrix-vector product each).

Why: left to itself CasADi differentiates the mapped MX graph of the whole NLP on every mesh;
its Hessian goes through mapped forward-over-reverse derivatives, measured at about 2x the cost
of a per-node SX Hessian for the 7-joint satellite arm, and the derivative graphs are rebuilt for
every mesh of a refinement (see ``benchmarks/derivatives.py``). The boundary terms (Mayer,
events, linkages) depend on a handful of variables and are left to CasADi.
"""

from __future__ import annotations

import atexit
import contextlib
import contextvars
import dataclasses
import os
import sys
import threading
import time
import warnings
import weakref
from collections.abc import Iterator
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from freefloat._core.checks import check_int
from freefloat._core.errors import ProblemDefinitionError, SolverError, describe
from freefloat.ocp import Phase
from freefloat.transcription import jit as _jit
from freefloat.transcription import quick as _quick
from freefloat.transcription import simd as _simd
from freefloat.transcription.blocks import ConstraintBlock
from freefloat.transcription.layout import PhaseLayout

# The node Functions are built in a module of their own (so that their recipe hashes exactly
# that code); this module stays the place the rest of freefloat imports them from.
from freefloat.transcription.node_builder import COMPILED_CODE as COMPILED_CODE
from freefloat.transcription.node_builder import QUICK_CODE as QUICK_CODE
from freefloat.transcription.node_builder import VIRTUAL_MACHINE as VIRTUAL_MACHINE
from freefloat.transcription.node_builder import NodeFunctions as NodeFunctions
from freefloat.transcription.node_builder import code_digest as code_digest
from freefloat.transcription.node_builder import derivative_size as derivative_size
from freefloat.transcription.node_builder import node_functions as node_functions
from freefloat.transcription.node_cache import cached_compiled, save_pattern

DERIVATIVE_METHODS = ("nodes", "graph")
"""Values of :attr:`Derivatives.method`."""

INTERIM_CODES = ("tinycc", "vm")
"""Values of :attr:`Derivatives.interim`: what evaluates the nodes until the optimized
libraries of ``jit="auto"`` are ready."""

JIT_AUTO_INSTRUCTIONS = 100_000
"""``jit="auto"`` compiles a phase's node Functions from this many SX instructions (Jacobian
plus Hessian) up, or whenever they are already in the cache. Below it the one-off compile is not
repaid: the seed two-link arm's node Functions have 13k instructions and a whole hp solve
takes 0.2 s; the 7-joint satellite arm's have 356k (compile about 45 s, then each node
derivative evaluation 4-14x faster; see ``benchmarks/derivatives.py``)."""

CONCURRENT_COMPILE_CORES = 4
"""``jit="auto"`` compiles beside the solve only where the process may use this many cores.

On fewer it puts the compile off until the solve ends (:func:`start_deferred_compiles`), so the
first solve runs at the virtual machine's speed and the next one starts compiled. Measured on 2
cores (``benchmarks/results/spatial.md``): with the compiler beside it, even at ``nice 19`` and
with one BLAS thread, the UR5 reach's first solve took 46 s against 27 s in the virtual machine
alone, and the 7-DOF reach's 105 s against 71 s."""


AUTO_BATCH = "auto"
"""``Derivatives(batch="auto")``: the widest batch of nodes this machine's vectors hold."""

AUTO_THREADS = "auto"
"""``Derivatives(threads="auto")``: threads chosen by what evaluates the nodes."""

AUTO_THREADS_MAX = 2
"""The most threads ``threads="auto"`` uses (measured only on 2 cores).

In CasADi's virtual machine the node Hessians are most of a mesh's evaluation time: on the
7-DOF satellite reach's first run (no compiled library yet), 2 threads took the solve from
41.6 s to 30.6 s on 2 cores, the same J to every digit. TinyCC's code is several times the
virtual machine's speed but still most of a large arm's iteration: the 14-joint dual-arm
satellite's first run (its deferred compile stopped, alternated twice on 2 cores) took 48.0 and
41.2 s with 2 threads against 49.0 and 77.1 s with 1, its largest mesh 8.9 s against 15.0 and
27.1 s. On the optimized libraries the nodes are a small part of each IPOPT iteration (MUMPS is
most of it): 9.4 s against 9.6 s, so ``"auto"`` keeps 1 there."""

_SINGLE_THREADED: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "freefloat_single_threaded", default=False
)


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """``threads="auto"`` means 1 inside the block: for work that runs beside other work on
    every core, as a sweep's cases do."""
    token = _SINGLE_THREADED.set(True)
    try:
        yield
    finally:
        _SINGLE_THREADED.reset(token)


def node_threads(options: Derivatives, code: str) -> int:
    """Threads that evaluate the nodes when ``code`` (:data:`VIRTUAL_MACHINE`,
    :data:`QUICK_CODE` or :data:`COMPILED_CODE`) does: ``options.threads``, or what
    ``"auto"`` resolves to."""
    if options.threads != AUTO_THREADS:
        return int(options.threads)
    if code == COMPILED_CODE or _SINGLE_THREADED.get():
        return 1
    return max(1, min(AUTO_THREADS_MAX, usable_cores()))


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS says, else the CPU count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def defers_compile() -> bool:
    """Whether ``jit="auto"`` waits for the end of the solve to compile (a small machine)."""
    return usable_cores() < CONCURRENT_COMPILE_CORES


@dataclass(frozen=True)
class Derivatives:
    """How the exact first and second derivatives of the NLP are computed.

    Parameters
    ----------
    method : {"nodes", "graph"}
        ``"nodes"`` (default): per-node SX Jacobian and Hessian Functions, built once per
        phase, mapped over the nodes and scattered into the NLP's sparse matrices. ``"graph"``:
        CasADi differentiates the whole NLP graph on each mesh (slower; kept as the oracle).
    jit : bool or "auto"
        Compile the node Functions to C with the system compiler (``method="nodes"`` only);
        libraries are cached on disk (:mod:`freefloat.transcription.jit`). ``True`` waits for
        the compile. ``"auto"``: when the Functions are large (:data:`JIT_AUTO_INSTRUCTIONS`)
        or already compiled, and never waiting: the solve starts in CasADi's virtual machine
        while the compiler runs in the background, and switches to the compiled code at the
        first mesh after it is ready (the library is cached for the next solve even if this one
        ends first); a failed compile leaves the virtual machine, with a warning. Until then
        the nodes run in ``interim``'s code.
    interim : {"tinycc", "vm"}
        What evaluates the nodes while ``jit="auto"`` has no optimized library yet.
        ``"tinycc"`` (default): the same C compiled by TinyCC in a fraction of a second
        (:mod:`freefloat.transcription.quick`; measured on the 7-joint satellite arm: 0.25 s
        for the node Hessian, then 5.6x faster than the virtual machine, the same numbers),
        where TinyCC is installed (Linux), else the virtual machine; ``"vm"``: CasADi's
        virtual machine.
    threads : int or "auto"
        Threads evaluating the nodes (1: serial). Measured on 2 cores: 1.8x on the 7-joint
        Hessian. Leave 1 in a sweep whose workers already use every core. ``"auto"``: the
        usable cores (at most :data:`AUTO_THREADS_MAX`) while the nodes run in CasADi's
        virtual machine or on TinyCC's code, 1 once they run on the optimized libraries, and
        1 inside :func:`single_threaded` (a sweep's cases); see :func:`node_threads`.
    batch : int or "auto"
        Nodes one call of the compiled code evaluates, side by side in the processor's vector
        registers (:mod:`freefloat.transcription.simd`): 1 (scalar code), 4 (AVX2) or 8
        (AVX-512) where the processor has them. ``"auto"`` (default): the widest this
        machine runs (:func:`freefloat.transcription.simd.native_batch`). The results are the
        scalar code's to the last bit; measured on the 7-joint satellite arm's node Hessian,
        3.3x faster in batches of 4 and 4.6x in batches of 8.
    flags : tuple of str
        Compiler flags (default :data:`freefloat.transcription.jit.DEFAULT_FLAGS`); a batch
        adds its vector instruction set's.
    cache_dir : str or path, optional
        Cache of compiled libraries (default: ``$FREEFLOAT_CACHE_DIR`` or
        ``~/.cache/freefloat/jit``).
    """

    method: str = "nodes"
    jit: bool | str = False
    interim: str = "tinycc"
    threads: int | str = 1
    batch: int | str = AUTO_BATCH
    flags: tuple[str, ...] = _jit.DEFAULT_FLAGS
    cache_dir: str | os.PathLike[str] | None = None

    def __post_init__(self) -> None:
        if self.method not in DERIVATIVE_METHODS:
            raise ProblemDefinitionError(
                describe(
                    "derivatives: method",
                    f"one of {', '.join(map(repr, DERIVATIVE_METHODS))}",
                    repr(self.method),
                    "use 'nodes' (the default) or 'graph'.",
                )
            )
        if not (isinstance(self.jit, bool) or self.jit == "auto"):
            raise ProblemDefinitionError(
                describe("derivatives: jit", "True, False or 'auto'", repr(self.jit), None)
            )
        if self.interim not in INTERIM_CODES:
            raise ProblemDefinitionError(
                describe(
                    "derivatives: interim",
                    f"one of {', '.join(map(repr, INTERIM_CODES))}",
                    repr(self.interim),
                    "use 'tinycc' (the default) or 'vm'.",
                )
            )
        if self.threads != AUTO_THREADS:
            check_int(
                self.threads,
                "derivatives: threads",
                1,
                expected='an int >= 1 or "auto"',
                fix='e.g. threads=2 or threads="auto".',
            )
        _check_batch(self.batch)
        if isinstance(self.flags, str):
            flags: tuple = (self.flags,)
        else:
            try:
                flags = tuple(self.flags)
            except TypeError:  # flags=5: not iterable
                flags = (self.flags,)
        if not all(isinstance(f, str) for f in flags):
            raise ProblemDefinitionError(
                describe("derivatives: flags", "compiler flags as strings", repr(self.flags))
            )
        object.__setattr__(self, "flags", flags)


def _check_batch(batch: object) -> None:
    if batch == AUTO_BATCH:
        return
    widths = sorted({1, *_simd.WIDTHS})
    if isinstance(batch, bool) or not isinstance(batch, int) or batch not in widths:
        raise ProblemDefinitionError(
            describe(
                "derivatives: batch",
                f'one of {", ".join(map(str, widths))} or "auto"',
                repr(batch),
                'use batch="auto" (the widest this machine runs) or batch=1 (scalar code).',
            )
        )
    if not _simd.supported(batch):
        feature = _simd.WIDTHS[batch][0].upper()
        raise ProblemDefinitionError(
            describe(
                "derivatives: batch",
                f"a batch this processor runs (batch={batch} needs {feature})",
                f"{batch}, on a processor without {feature}",
                f'use batch="auto" (here {_simd.native_batch().width}) or batch=1.',
            )
        )


def _batch(options: Derivatives) -> _simd.Batch:
    """The batch ``options`` compile for (``"auto"``: this machine's widest)."""
    if options.batch == AUTO_BATCH:
        return _simd.native_batch()
    return _simd.batch_of(int(options.batch))


def _code(options: Derivatives) -> tuple[tuple[str, ...], int]:
    """The compiler flags (the batch's included) and the batch width of ``options``' code."""
    batch = _batch(options)
    return (*options.flags, *batch.flags), batch.width


def _compile_options(options: Derivatives) -> dict:
    """The keyword arguments of :mod:`.jit`'s functions for ``options``."""
    flags, width = _code(options)
    return {"flags": flags, "directory": options.cache_dir, "batch": width}


def _code_key(options: Derivatives) -> tuple:
    """What names a phase's compiled copy: its code and the cache it lives in."""
    return (*_code(options), str(_jit.cache_directory(options.cache_dir)))


def as_derivatives(value: Derivatives | str | None) -> Derivatives:
    """``None`` -> the default, a method name -> ``Derivatives(method=name)``."""
    if value is None:
        return Derivatives()
    if isinstance(value, Derivatives):
        return value
    if isinstance(value, str):
        return Derivatives(method=value)
    raise ProblemDefinitionError(
        describe(
            "derivatives",
            "a freefloat.Derivatives, 'nodes' or 'graph'",
            repr(value),
            "e.g. derivatives=ff.Derivatives(jit='auto').",
        )
    )


@dataclass(frozen=True)
class PhaseScaling:
    """The affine maps from scaled to physical variables of one phase."""

    state_scale: np.ndarray
    state_shift: np.ndarray
    control_scale: np.ndarray
    control_shift: np.ndarray
    parameter_scale: np.ndarray
    parameter_shift: np.ndarray
    time_scale: float
    time_shift: float


def scaling_constants(phase: Phase, scaling: PhaseScaling) -> np.ndarray:
    """The input ``c`` of the node Functions: scales, shifts, time scaling and fixed times."""
    return np.concatenate(
        [
            scaling.state_scale,
            scaling.state_shift,
            scaling.control_scale,
            scaling.control_shift,
            scaling.parameter_scale,
            scaling.parameter_shift,
            [scaling.time_scale, scaling.time_shift, phase.t0[0], phase.tf[0]],
        ]
    ).astype(float)


_COMPILED: weakref.WeakKeyDictionary[Phase, dict[tuple, NodeFunctions]] = (
    weakref.WeakKeyDictionary()
)
# Compiles put off until the solve ends, on a machine with few cores (defers_compile()).
_DEFERRED: dict[tuple[Phase, tuple], tuple[list[ca.Function], Derivatives]] = {}
_HELD = [0]  # depth of holding_compiles() blocks
_PENDING: weakref.WeakKeyDictionary[Phase, dict[tuple, _jit.PendingCompile | None]] = (
    weakref.WeakKeyDictionary()
)
"""Background compiles started by ``jit="auto"`` (None: it failed; the VM it is)."""


def evaluated_functions(phase: Phase, options: Derivatives) -> NodeFunctions:
    """The node Functions a solve evaluates: compiled copies when ``options.jit`` says so.

    ``jit=True`` waits for the compile (the time is the mesh's ``compile_time``).
    ``jit="auto"`` never waits: a phase whose libraries are not cached yet is evaluated in
    CasADi's virtual machine while the compiler runs in the background, and the first mesh
    transcribed after the compile has finished uses the compiled code (measured on the 6-joint
    vendor arm: a blocking compile made the first solve 80x slower than the virtual machine).
    """
    if options.jit is False:
        return node_functions(phase)
    key = _code_key(options)
    compiled = _COMPILED.setdefault(phase, {})
    if key in compiled:
        return compiled[key]
    found = cached_compiled(phase, *_code(options), options.cache_dir)
    if found is not None:
        compiled[key] = found
        return found
    functions = node_functions(phase)
    triple = functions.compiled_set
    if options.jit == "auto":
        return _in_the_background(phase, functions, triple, key, options)
    # For the next process: with the libraries, this finds them without building the graphs.
    save_pattern(phase, functions, options.cache_dir)
    begin = time.perf_counter()
    compiled[key] = functions.with_compiled(
        _jit.compile_functions(triple, **_compile_options(options))
    )
    # The wait belongs to this mesh only; later meshes find the cached copy.
    return dataclasses.replace(compiled[key], compile_time=time.perf_counter() - begin)


def _in_the_background(
    phase: Phase,
    functions: NodeFunctions,
    triple: list[ca.Function],
    key: tuple,
    options: Derivatives,
) -> NodeFunctions:
    """``jit="auto"``: the compiled Functions when ready, else the VM (starting the compile)."""
    pending = _PENDING.setdefault(phase, {})
    cached = _jit.is_cached(triple, **_compile_options(options))
    if key not in pending:
        size = derivative_size(functions)
        if size < JIT_AUTO_INSTRUCTIONS and not cached:
            return functions
        save_pattern(phase, functions, options.cache_dir)
        if not cached and defers_compile():
            if not _DEFERRED:
                # Whoever forgets to start it (an interrupted solve, a held caller that raised):
                # the compile still starts when the process ends.
                atexit.register(start_deferred_compiles)
            _DEFERRED[(phase, key)] = (triple, options)
            return _meanwhile(phase, functions, options)
        try:
            pending[key] = _jit.start_compile(triple, **_compile_options(options))
        except SolverError as error:
            return _fall_back(pending, key, _meanwhile(phase, functions, options), error)
    job = pending[key]
    if job is None or not (cached or job.done()):
        return _meanwhile(phase, functions, options)
    try:
        loaded = job.load()
    except SolverError as error:
        return _fall_back(pending, key, _meanwhile(phase, functions, options), error)
    compiled = _COMPILED.setdefault(phase, {})
    compiled[key] = functions.with_compiled(loaded)
    return compiled[key]


_INTERIM: weakref.WeakKeyDictionary[Phase, dict[str, NodeFunctions | None]] = (
    weakref.WeakKeyDictionary()
)
"""Each phase's TinyCC copies, by cache folder (None: TinyCC failed; the VM it is)."""


def interim_code(options: Derivatives) -> str:
    """What evaluates the nodes while ``jit="auto"`` waits for a compile (:attr:`Derivatives.
    interim`): :data:`QUICK_CODE` where TinyCC is installed and asked for, else
    :data:`VIRTUAL_MACHINE`."""
    if options.interim == QUICK_CODE and _quick.quick_compiler() is not None:
        return QUICK_CODE
    return VIRTUAL_MACHINE


def _meanwhile(phase: Phase, functions: NodeFunctions, options: Derivatives) -> NodeFunctions:
    """What evaluates ``phase``'s nodes until its optimized libraries are ready: TinyCC's code
    (``options.interim``, where installed), else ``functions`` (the virtual machine).

    The first call compiles (a fraction of a second; the mesh's ``compile_time``); a failed
    TinyCC compile warns once and leaves the virtual machine.
    """
    if interim_code(options) != QUICK_CODE:
        return functions
    folder = str(_jit.cache_directory(options.cache_dir))
    interim = _INTERIM.setdefault(phase, {})
    if folder in interim:
        return interim[folder] or functions
    begin = time.perf_counter()
    try:
        loaded = _quick.compile_quick(functions.compiled_set, options.cache_dir)
    except (SolverError, OSError) as error:
        interim[folder] = None
        warnings.warn(
            f"jit='auto': CasADi's virtual machine until the compile is ready; {error}",
            RuntimeWarning,
            stacklevel=3,
        )
        return functions
    quick = interim[folder] = functions.with_compiled(loaded, QUICK_CODE)
    # The wait belongs to this mesh only; later meshes find the loaded copy.
    return dataclasses.replace(quick, compile_time=time.perf_counter() - begin)


@contextlib.contextmanager
def holding_compiles() -> Iterator[None]:
    """Within the block, a solve leaves the compiles ``jit="auto"`` put off to its caller.

    The command line holds them while it solves, simulates and writes its results, then starts
    them (:func:`start_deferred_compiles`): a compiler started at the end of the solve ran beside
    the simulation and the figures and slowed them. Without a hold, ``solve`` starts them as it
    returns.
    """
    _HELD[0] += 1
    try:
        yield
    finally:
        _HELD[0] -= 1


def compile_deferred(phase: Phase, options: Derivatives) -> bool:
    """Whether a compile of ``phase``'s node Functions waits for the end of the run."""
    key = _code_key(options)
    return (phase, key) in _DEFERRED


def start_deferred_compiles(*, detached: bool = False) -> None:
    """Start the compiles ``jit="auto"`` put off while a solve ran (see
    :data:`CONCURRENT_COMPILE_CORES`); they run on after the process ends and fill the cache.
    Does nothing inside :func:`holding_compiles`.

    ``detached``, for a process about to exit (the command line, after its results are
    written): a forked child serializes the Functions for the background C generation and
    starts the compiles, so that the process does not wait for it (serializing the UR5 reach's
    node Functions takes 0.6 s, after its solve). Where a fork is not safe (another thread, not
    Linux), as without it.
    """
    if _HELD[0] or not _DEFERRED:
        return
    if detached and _may_fork():
        if os.fork() != 0:
            _DEFERRED.clear()
            return
        try:  # the child: start the compiles (their own sessions outlive it), then leave
            _start_deferred()
        finally:
            os._exit(0)
    _start_deferred()


def _may_fork() -> bool:
    """On Linux, from the main thread of a process with no other Python thread (a thread
    holding a lock at the fork would leave the child waiting for it forever)."""
    return (
        sys.platform == "linux"
        and threading.current_thread() is threading.main_thread()
        and threading.active_count() == 1
    )


def _start_deferred() -> None:
    while _DEFERRED:
        (phase, key), (triple, options) = _DEFERRED.popitem()
        pending = _PENDING.setdefault(phase, {})
        if key in pending:
            continue
        try:
            pending[key] = _jit.start_compile(triple, **_compile_options(options))
        except SolverError as error:
            pending[key] = None
            warnings.warn(
                f"jit='auto': the compile after the solve did not start; {error}",
                RuntimeWarning,
                stacklevel=2,
            )


def _fall_back(
    pending: dict, key: tuple, functions: NodeFunctions, error: SolverError
) -> NodeFunctions:
    pending[key] = None
    instead = _CODE_NAMES.get(functions.code, functions.code)
    warnings.warn(f"jit='auto': using {instead}; {error}", RuntimeWarning, stacklevel=4)
    return functions


_CODE_NAMES = {
    VIRTUAL_MACHINE: "CasADi's virtual machine",
    QUICK_CODE: "TinyCC's unoptimized code",
}


def compiling(phase: Phase, options: Derivatives) -> _jit.PendingCompile | None:
    """The background compile ``jit="auto"`` runs for ``phase``, while it runs (else None)."""
    key = _code_key(options)
    job = _PENDING.get(phase, {}).get(key)
    return job if job is not None and not job.done() else None


def compiles(phase: Phase, options: Derivatives) -> bool:
    """True when :func:`evaluated_functions` would run the C compiler for ``phase``.

    The rule of :func:`evaluated_functions`: ``jit`` asks for compiled Functions (``True``, or
    ``"auto"`` from :data:`JIT_AUTO_INSTRUCTIONS`) and no library is cached yet. A caller that
    reports progress says so before a compile, which takes minutes for a large robot (300 s and
    1.6 GB of compiler memory for a 10-joint planar chain's 148k instructions, on 2 cores).
    Builds (and caches) the node Functions.
    """
    if options.method != "nodes" or options.jit is False:
        return False
    key = _code_key(options)
    if key in _COMPILED.get(phase, {}) or key in _PENDING.get(phase, {}):
        return False
    if compiled_in_cache(phase, options):
        return False
    functions = node_functions(phase)
    triple = functions.compiled_set
    if _jit.is_cached(triple, **_compile_options(options)):
        return False
    return options.jit is True or derivative_size(functions) >= JIT_AUTO_INSTRUCTIONS


def compiled_in_cache(phase: Phase, options: Derivatives) -> bool:
    """True when ``phase``'s compiled node Functions load from the cache without building the
    SX graphs (:func:`freefloat.transcription.node_cache.cached_compiled`); they are then what
    :func:`evaluated_functions` returns."""
    if options.method != "nodes" or options.jit is False:
        return False
    key = _code_key(options)
    compiled = _COMPILED.setdefault(phase, {})
    if key not in compiled:
        found = cached_compiled(phase, *_code(options), options.cache_dir)
        if found is None:
            return False
        compiled[key] = found
    return compiled[key].code == COMPILED_CODE


@dataclass
class PhaseNodes:
    """What one phase on one mesh contributes to the assembled derivatives.

    Attributes
    ----------
    functions : NodeFunctions
        The Functions to evaluate (possibly compiled copies).
    constants : ndarray
        The input ``c`` (:func:`scaling_constants`).
    node_s : ndarray
        Normalised time of each node.
    local_index : ndarray of int, shape (n_nodes, n_local)
        Index in ``z`` of each node's local variables; -1 for a fixed ``t0`` / ``tf``.
    coefficients : scipy.sparse matrix, shape (n_constraints, n_nodes * n_outputs)
        ``g_nonlinear = coefficients @ vec(r)`` for the rows made of node outputs.
    objective : ndarray, shape (n_nodes * n_outputs,)
        The objective's coefficients of ``vec(r)``.
    """

    functions: NodeFunctions
    constants: np.ndarray
    node_s: np.ndarray
    local_index: np.ndarray
    coefficients: sp.csc_matrix
    objective: np.ndarray


def phase_nodes(
    layout: PhaseLayout,
    functions: NodeFunctions,
    constants: np.ndarray,
    column_weights: np.ndarray,
    n_path: int,
    n_constraints: int,
) -> PhaseNodes:
    """One phase's part of the assembled derivatives, from its layout and its blocks.

    ``column_weights`` are the nodes' quadrature weights on normalised time, ``n_path`` the
    path-constraint outputs per node (the integrands follow them).
    """
    nx, nu = layout.n_states, layout.n_controls
    n_nodes, n_out = layout.n_nodes, functions.n_outputs
    index = np.full((n_nodes, functions.n_local), -1, dtype=np.int64)
    index[:, :nx] = layout.states.start + layout.node_state_points[:, None] * nx + np.arange(nx)
    node_u = np.arange(n_nodes)[:, None] * nu
    index[:, nx : nx + nu] = layout.controls.start + node_u + np.arange(nu)
    if layout.t0 is not None:
        index[:, nx + nu] = layout.t0
    if layout.tf is not None:
        index[:, nx + nu + 1] = layout.tf
    index[:, nx + nu + 2 :] = layout.parameters.start + np.arange(layout.n_parameters)
    coefficients = node_coefficients(layout.blocks, n_constraints, n_nodes * n_out)
    objective = np.zeros((n_nodes, n_out))
    objective[:, nx + n_path :] = column_weights[:, None]
    return PhaseNodes(functions, constants, layout.node_s, index, coefficients, objective.ravel())


def node_coefficients(
    blocks: tuple[ConstraintBlock, ...], n_constraints: int, n_columns: int
) -> sp.csc_matrix:
    """``C`` with ``g_nonlinear = C vec(r)`` on the rows of the blocks made of node outputs."""
    rows, cols, vals = [], [], []
    for block in blocks:
        if block.node_terms is not None:
            rows.append(block.rows.start + block.node_terms.rows)
            cols.append(block.node_terms.columns)
            vals.append(block.node_terms.values)
    return sp.csc_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_constraints, n_columns),
    )


def assemble(
    z: ca.MX,
    g_linear: ca.MX,
    phases: list[PhaseNodes],
    linear_jacobian: ca.DM,
    f_rest: ca.MX,
    g_rest: ca.MX | None,
    threads: int = 1,
) -> tuple[ca.MX, ca.MX, ca.Function, ca.Function, ca.Function]:
    """``f``, ``g``, ``grad_f``, ``jac_g`` and ``hess_lag`` (nlpsol's), assembled from the nodes.

    The objective and the constraints are rebuilt from the node outputs (the ``values``
    Function) rather than from the blocks' own expressions: the same numbers, but evaluated by
    the node Functions, compiled when the derivatives are.

    Parameters
    ----------
    z : casadi.MX
        The NLP's decision symbol.
    g_linear : casadi.MX
        The rows of ``g`` linear in ``z`` (zero elsewhere).
    phases : list of PhaseNodes
    linear_jacobian : casadi.DM
        Constant Jacobian of the linear part of ``g``.
    f_rest : casadi.MX
        The objective terms not made of node outputs (Mayer terms).
    g_rest : casadi.MX, optional
        The constraint rows not made of node outputs (events, linkages), zero elsewhere.
    threads : int
        Threads evaluating the nodes (CasADi's ``map`` with ``"thread"``); 1: serial.
    """
    n_z = int(z.numel())
    n_g = int(linear_jacobian.size1())
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_g)
    nodes = _evaluated_nodes(z, phases, lam_f, lam_g, threads)
    jacobian = _jacobian(nodes, linear_jacobian, n_z)
    if g_rest is not None:
        jacobian = jacobian + ca.jacobian(g_rest, z)
    hessian = _hessian(nodes, n_z)
    rest = lam_f * f_rest + (ca.dot(lam_g, g_rest) if g_rest is not None else 0)
    if ca.depends_on(rest, z):
        hessian = hessian + ca.triu(ca.hessian(rest, z)[0])
    gradient = ca.gradient(f_rest, z) if ca.depends_on(f_rest, z) else ca.MX.zeros(n_z, 1)
    if nodes.gradient:
        target = np.concatenate(nodes.gradient_index)
        keep = target >= 0
        gather = sp.csc_matrix(
            (np.ones(int(keep.sum())), (target[keep], np.flatnonzero(keep))),
            shape=(n_z, target.size),
        )
        gradient = gradient + ca.mtimes(_dm_sparse(gather), ca.vertcat(*nodes.gradient))

    f = f_rest + sum(nodes.objective, ca.MX(0))
    g = g_linear + sum(nodes.constraints, ca.MX.zeros(n_g, 1))
    if g_rest is not None:
        g = g + g_rest
    p = ca.MX.sym("p", 0, 1)
    grad_f = ca.Function(
        "nlp_grad_f", [z, p], [f, ca.densify(gradient)], ["x", "p"], ["f", "grad_f_x"]
    )
    jac_g = ca.Function("nlp_jac_g", [z, p], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function(
        "nlp_hess_l",
        [z, p, lam_f, lam_g],
        [hessian],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return f, g, grad_f, jac_g, hess_lag


@dataclass
class _EvaluatedNodes:
    """The mapped node Functions of every phase, and where their nonzeros go."""

    jacobian: list[ca.MX]
    hessian: list[ca.MX]
    gradient: list[ca.MX]
    objective: list[ca.MX]  # each phase's objective terms from its node outputs
    constraints: list[ca.MX]  # each phase's node-output rows of g, zero elsewhere
    gradient_index: list[np.ndarray]
    jacobian_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    hessian_parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    n_jacobian: int
    n_hessian: int


def _evaluated_nodes(
    z: ca.MX, phases: list[PhaseNodes], lam_f: ca.MX, lam_g: ca.MX, threads: int
) -> _EvaluatedNodes:
    """Each phase's node Functions mapped over its nodes, on the NLP's variables."""
    n_z = int(z.numel())
    z_padded = ca.vertcat(z, ca.MX.zeros(1, 1))  # index n_z: the placeholder of fixed times
    out = _EvaluatedNodes([], [], [], [], [], [], [], [], 0, 0)
    for ph in phases:
        fn, n_nodes = ph.functions, ph.node_s.size
        index = np.where(ph.local_index < 0, n_z, ph.local_index)
        local = ca.reshape(z_padded[index.ravel().tolist()], fn.n_local, n_nodes)
        s = ca.DM(ph.node_s).T
        c = ca.DM(ph.constants)
        out.jacobian.append(_at_nodes(fn.jacobian, n_nodes, threads, local, s, c))
        r = _at_nodes(fn.values, n_nodes, threads, local, s, c)
        out.objective.append(ca.dot(ca.DM(ph.objective), r))
        out.constraints.append(ca.mtimes(_dm_sparse(ph.coefficients), r))
        multipliers = ca.mtimes(ca.DM(_dm_sparse(ph.coefficients.T)), lam_g) + lam_f * ca.DM(
            ph.objective
        )
        m = ca.reshape(multipliers, fn.n_outputs, n_nodes)
        out.hessian.append(_at_nodes(fn.hessian, n_nodes, threads, local, s, c, m))
        if np.any(ph.objective):
            weights = ca.DM(ph.objective.reshape(n_nodes, fn.n_outputs).T)
            out.gradient.append(_at_nodes(fn.gradient, n_nodes, threads, local, s, c, weights))
            out.gradient_index.append(ph.local_index.ravel())
        out.jacobian_parts.append(_jacobian_triplets(ph, out.n_jacobian))
        out.hessian_parts.append(_hessian_triplets(ph, out.n_hessian))
        out.n_jacobian += n_nodes * fn.jacobian_rows.size
        out.n_hessian += n_nodes * fn.hessian_rows.size
    return out


def _jacobian(nodes: _EvaluatedNodes, linear_jacobian: ca.DM, n_z: int) -> ca.MX:
    """``A + C blkdiag(dr_j/dv_j) P``: the constant part plus the scattered node nonzeros."""
    n_g = int(linear_jacobian.size1())
    parts = nodes.jacobian_parts
    a = sp.csc_matrix(_scipy_sparse(linear_jacobian))
    a_coo = a.tocoo()
    rows = np.concatenate([a_coo.row] + [p[0] for p in parts]).astype(np.int64)
    cols = np.concatenate([a_coo.col] + [p[1] for p in parts]).astype(np.int64)
    n_a = a_coo.nnz
    sparsity, position = _csc_positions(rows, cols, n_g, n_z)
    constant = np.bincount(position[:n_a], weights=a_coo.data, minlength=sparsity.nnz())
    coefficient = np.concatenate([p[2] for p in parts]) if parts else np.zeros(0)
    source = np.concatenate([p[3] for p in parts]) if parts else np.zeros(0, np.int64)
    scatter = sp.csc_matrix(
        (coefficient, (position[n_a:], source)), shape=(sparsity.nnz(), nodes.n_jacobian)
    )
    values = ca.mtimes(_dm_sparse(scatter), ca.vertcat(*nodes.jacobian)) + ca.DM(constant)
    return ca.sparsity_cast(values, sparsity)


def _hessian(nodes: _EvaluatedNodes, n_z: int) -> ca.MX:
    """``P' blkdiag(d2/dv_j2 (m_j' r_j)) P``, upper triangle, from the scattered nodes."""
    parts = nodes.hessian_parts
    h_rows = np.concatenate([p[0] for p in parts]).astype(np.int64)
    h_cols = np.concatenate([p[1] for p in parts]).astype(np.int64)
    h_source_index = np.concatenate([p[2] for p in parts]).astype(np.int64)
    h_sparsity, h_position = _csc_positions(h_rows, h_cols, n_z, n_z)
    h_scatter = sp.csc_matrix(
        (np.ones(h_position.size), (h_position, h_source_index)),
        shape=(h_sparsity.nnz(), nodes.n_hessian),
    )
    h_values = ca.mtimes(_dm_sparse(h_scatter), ca.vertcat(*nodes.hessian))
    return ca.sparsity_cast(h_values, h_sparsity)


def _at_nodes(
    function: ca.Function,
    n_nodes: int,
    threads: int,
    local: ca.MX,
    s: ca.DM,
    c: ca.DM,
    *per_node: ca.MX | ca.DM,
) -> ca.MX:
    """``vec`` of ``function``'s output at every node: ``local``, ``s`` and ``per_node`` have
    one column per node, ``c`` is the same for all.

    A compiled Function that evaluates a batch of nodes a call (:mod:`.simd`; its input
    columns say how many) is mapped over groups of that many: the last group is filled up
    with copies of the last node, whose outputs are dropped.
    """
    batch = function.size2_in(0)
    if batch == 1:
        return ca.vec(_map(function, n_nodes, threads)(local, s, c, *per_node))
    groups = -(-n_nodes // batch)
    extra = groups * batch - n_nodes

    def filled(columns):
        return ca.horzcat(columns, ca.repmat(columns[:, -1], 1, extra)) if extra else columns

    inputs = [filled(local), filled(s), ca.repmat(c, 1, batch), *map(filled, per_node)]
    values = ca.vec(_map(function, groups, threads)(*inputs))
    return values[: n_nodes * function.size1_out(0)] if extra else values


def _map(function: ca.Function, n: int, threads: int) -> ca.Function:
    """``function`` over ``n`` nodes; constant inputs (``c``) are broadcast by CasADi's map."""
    if threads > 1 and n > 1:
        return function.map(n, "thread", min(threads, n))
    return function.map(n)


def _jacobian_triplets(
    ph: PhaseNodes, source_offset: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(row, column, coefficient, source) of every node-Jacobian contribution to ``dg/dz``."""
    fn, n_nodes = ph.functions, ph.node_s.size
    nnz = fn.jacobian_rows.size
    node = np.repeat(np.arange(n_nodes), nnz)
    k = np.tile(np.arange(nnz), n_nodes)
    column_of_c = node * fn.n_outputs + fn.jacobian_rows[k]
    z_col = ph.local_index[node, fn.jacobian_cols[k]]
    keep = z_col >= 0
    column_of_c, z_col, source = column_of_c[keep], z_col[keep], (node * nnz + k)[keep]
    c = ph.coefficients
    counts = np.diff(c.indptr)[column_of_c]
    repeat = np.repeat(np.arange(column_of_c.size), counts)
    first = np.repeat(c.indptr[column_of_c] - np.cumsum(counts) + counts, counts)
    entries = first + np.arange(repeat.size)
    return (
        c.indices[entries].astype(np.int64),
        z_col[repeat],
        c.data[entries],
        source[repeat] + source_offset,
    )


def _hessian_triplets(
    ph: PhaseNodes, source_offset: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row <= column, source) of every node-Hessian contribution to the upper triangle."""
    fn, n_nodes = ph.functions, ph.node_s.size
    nnz = fn.hessian_rows.size
    node = np.repeat(np.arange(n_nodes), nnz)
    k = np.tile(np.arange(nnz), n_nodes)
    a = ph.local_index[node, fn.hessian_rows[k]]
    b = ph.local_index[node, fn.hessian_cols[k]]
    keep = (a >= 0) & (b >= 0)
    a, b, source = a[keep], b[keep], (node * nnz + k)[keep]
    return np.minimum(a, b), np.maximum(a, b), source + source_offset


def _csc_positions(
    rows: np.ndarray, cols: np.ndarray, n_rows: int, n_cols: int
) -> tuple[ca.Sparsity, np.ndarray]:
    """The sparsity made of ``(rows, cols)`` and each pair's position among its nonzeros."""
    key = cols * n_rows + rows
    unique, position = np.unique(key, return_inverse=True)
    u_cols, u_rows = unique // n_rows, unique % n_rows
    colind = np.searchsorted(u_cols, np.arange(n_cols + 1))
    sparsity = ca.Sparsity(n_rows, n_cols, colind.tolist(), u_rows.tolist())
    return sparsity, position.ravel()


def _scipy_sparse(matrix: ca.DM) -> sp.csc_matrix:
    sparsity = matrix.sparsity()
    return sp.csc_matrix(
        (
            np.asarray(matrix.nonzeros(), dtype=float),
            np.asarray(sparsity.row(), dtype=np.int64),
            np.asarray(sparsity.colind(), dtype=np.int64),
        ),
        shape=(matrix.size1(), matrix.size2()),
    )


def _dm_sparse(matrix: sp.spmatrix | sp.sparray) -> ca.DM:
    m = sp.csc_matrix(matrix)
    m.sum_duplicates()
    m.sort_indices()
    sparsity = ca.Sparsity(
        int(m.shape[0]),  # type: ignore[index]
        int(m.shape[1]),  # type: ignore[index]
        np.asarray(m.indptr).tolist(),
        np.asarray(m.indices).tolist(),
    )
    return ca.DM(sparsity, np.asarray(m.data, dtype=float).tolist())
