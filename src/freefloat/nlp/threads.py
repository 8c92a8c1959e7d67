"""The thread count of the BLAS under IPOPT's linear solver.

That BLAS is scipy-openblas32 where :mod:`freefloat.nlp.native_blas` could load it, else
CasADi's bundled OpenBLAS; both are OpenBLAS, set through the same ``openblas_set_num_threads``.

MUMPS factors the KKT matrices of a collocation NLP as many small dense fronts; there, more BLAS
threads add synchronisation without parallel work. Measured on the UR5 reach of
``benchmarks/spatial.py`` (2 cores, ``benchmarks/results/spatial_ur5_1thread.md``): with one
thread the virtual-machine solve took 27.0 s against 40.7 s with OpenBLAS's default, and IPOPT
needed 124 iterations against 146 for the same optimum (the factorisations differ in rounding).
On the 14-joint dual-arm satellite, whose dense fronts are larger, two threads against one,
alternated in one process on a quiet machine: 49.9 and 31.1 s against 39.1 and 32.4 s, no
difference beyond the machine's noise; on scipy-openblas32, alternated the same way, IPOPT
took 56.2 and 60.0 s on two threads against 54.0 and 52.1 s on one.

OpenBLAS reads ``OPENBLAS_NUM_THREADS`` once, when the library loads, which may be before any
command line code runs; so the count is set through ``openblas_set_num_threads`` of the library
IPOPT's plugin loads (or will load).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
from pathlib import Path

ENVIRONMENT = "OPENBLAS_NUM_THREADS"
"""A user's own setting of this variable wins over :func:`limit_linear_algebra_threads`."""


def _library() -> ctypes.CDLL | None:
    """The OpenBLAS IPOPT's plugin uses (or will use) in this process."""
    import casadi

    from freefloat.nlp.native_blas import SONAME, use_native_blas

    # First, so that the count is set on the BLAS that will run (and the bundled library,
    # loaded below, does not take the soname the native one needs).
    use_native_blas()
    with contextlib.suppress(OSError):
        loaded = ctypes.CDLL(SONAME, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        if hasattr(loaded, "openblas_set_num_threads"):
            return loaded
    folder = Path(casadi.__file__).parent
    for path in sorted(folder.glob("libcasadi-tp-openblas.so*")):
        try:
            library = ctypes.CDLL(str(path))
        except OSError:
            continue
        if hasattr(library, "openblas_set_num_threads"):
            return library
    return None


def linear_algebra_threads() -> int | None:
    """Threads the BLAS under MUMPS uses now; ``None`` where CasADi has no OpenBLAS of its own."""
    library = _library()
    if library is None or not hasattr(library, "openblas_get_num_threads"):
        return None
    return int(library.openblas_get_num_threads())


def limit_linear_algebra_threads(threads: int = 1) -> bool:
    """Run the BLAS under MUMPS on ``threads`` threads, unless ``OPENBLAS_NUM_THREADS`` is set.

    Returns whether the count was set. A CasADi build linked against another BLAS is left as
    it is (``False``).
    """
    if os.environ.get(ENVIRONMENT):
        return False
    library = _library()
    if library is None:
        return False
    library.openblas_set_num_threads(int(threads))
    return True
