"""The command line's allocator setting: freed blocks are reused instead of faulted in again."""

from __future__ import annotations

import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc only")

_FAULTS = """
import ctypes, resource, sys
import freefloat
from freefloat.nlp.allocator import reuse_freed_memory
changed = reuse_freed_memory() if sys.argv[1] == "reuse" else False
libc = ctypes.CDLL(None)
libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, (ctypes.c_size_t,)
libc.free.argtypes = (ctypes.c_void_p,)
size = 48 << 20  # a spatial arm's factorisation workspace
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    block = libc.malloc(size)
    ctypes.memset(block, 1, size)
    libc.free(block)
print(changed, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str, **env: str) -> tuple[str, int]:
    out = subprocess.run(
        [sys.executable, "-c", _FAULTS, mode],
        capture_output=True,
        text=True,
        check=True,
        env={"PATH": "/usr/bin:/bin", **env},
    ).stdout.split()
    return out[0], int(out[1])


def test_reused_memory_is_not_faulted_in_again():
    """Twenty 48 MB blocks allocated, written and freed in turn: after ``import freefloat``
    alone each one is a fresh mapping (12,000 page faults each); reused, only the first is
    faulted in."""
    changed, reused = _faults("reuse")
    assert changed == "True"
    _, imported_only = _faults("import")
    assert imported_only > 150_000
    assert reused < 0.2 * imported_only


def test_the_users_allocator_settings_win():
    changed, faults = _faults("reuse", MALLOC_MMAP_MAX_="65536")
    assert changed == "False"
    assert faults > 150_000


def test_the_program_entry_point_sets_the_allocator_and_runs_main(monkeypatch):
    from freefloat import cli
    from freefloat.nlp import allocator

    calls = []
    monkeypatch.setattr(allocator, "reuse_freed_memory", lambda: calls.append("allocator"))
    monkeypatch.setattr(cli, "main", lambda: calls.append("main") or 0)
    with pytest.raises(SystemExit) as exit_info:
        cli.entry()
    assert exit_info.value.code == 0
    assert calls == ["allocator", "main"]
