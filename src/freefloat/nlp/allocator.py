"""The C allocator of a freefloat process kept from handing IPOPT's workspace back to the system.

MUMPS allocates its factorisation workspace (tens of MB for a spatial arm's KKT matrix) at every
IPOPT iteration and frees it after. glibc serves blocks that large with a fresh ``mmap`` and
unmaps them on ``free``, so every factorisation touches new pages, which the kernel faults in
and zeroes. Measured on the 7-DOF satellite reach (6 NLPs, 131 IPOPT iterations, one process):
237,000 minor page faults and 0.63 s of system time with glibc's defaults, 40,000 and 0.18 s
with large blocks taken from the heap and the heap's top kept, for the same peak memory
(204 MB against 209 MB).

Only a process that freefloat's command line owns changes its allocator
(:func:`freefloat.cli.entry`); ``import freefloat`` never does.
"""

from __future__ import annotations

import ctypes
import os
import sys

M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4
"""glibc's ``mallopt`` parameters (``<malloc.h>``)."""

KEPT_HEAP_TOP = 2**31 - 1
"""Free memory at the top of the heap kept for reuse instead of returned (bytes; the largest
value ``mallopt`` takes, 2 GiB)."""

ENVIRONMENT = ("MALLOC_MMAP_MAX_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_", "GLIBC_TUNABLES")
"""A user's own allocator settings win over :func:`reuse_freed_memory`."""


def reuse_freed_memory() -> bool:
    """Serve large blocks from the heap and keep its top, so that freed memory is reused.

    Returns whether the allocator was changed: ``False`` outside glibc (no ``mallopt``) or when
    the user set one of :data:`ENVIRONMENT`.
    """
    if not sys.platform.startswith("linux") or any(os.environ.get(v) for v in ENVIRONMENT):
        return False
    try:
        libc = ctypes.CDLL(None)
    except OSError:
        return False
    mallopt = getattr(libc, "mallopt", None)
    if mallopt is None:
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, KEPT_HEAP_TOP))
