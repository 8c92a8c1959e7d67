"""IPOPT's linear solver on scipy-openblas32 instead of CasADi's Core 2 OpenBLAS.

Each test that loads libraries runs in a fresh interpreter: which BLAS a process's IPOPT gets is
fixed by the first solver it creates.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from freefloat._core.toolchain import find_compiler
from freefloat.nlp import native_blas

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux only")

needs_toolchain = pytest.mark.skipif(
    find_compiler() is None or native_blas.shutil.which("nm") is None,
    reason="no C compiler or nm",
)

_SOLVE = """
import ctypes, json, os, sys
import numpy as np
import casadi as ca
from freefloat.nlp.native_blas import SONAME, native_blas_state
from freefloat.nlp.ipopt import NLPSolver
from freefloat.nlp.data import NLP
if sys.argv[1] == "ipopt-first":
    x = ca.SX.sym("x")
    ca.nlpsol("s", "ipopt", {"x": x, "f": x**2}, {"print_time": 0, "ipopt.print_level": 0})
result = {}
exec(sys.argv[2])
state = native_blas_state()
blas = ctypes.CDLL(SONAME, mode=os.RTLD_NOLOAD)
blas.openblas_get_config.restype = ctypes.c_char_p
result.update(active=state.active, reason=state.reason, core=state.core,
              config=blas.openblas_get_config().decode())
print(json.dumps(result))
"""

_ROSENBROCK = """
z = ca.SX.sym("z", 12)
f = sum(100 * (z[i + 1] - z[i] ** 2) ** 2 + (1 - z[i]) ** 2 for i in range(11))
g = ca.vertcat(*[z[i] ** 2 + z[i + 1] ** 2 for i in range(11)])
nlp = NLP(z=z, f=f, g=g, z0=np.zeros(12), lbz=-np.full(12, 2.0), ubz=np.full(12, 2.0),
          lbg=np.zeros(11), ubg=np.full(11, 1.5))
solution = NLPSolver(nlp).solve()
result.update(f=float(solution.f), status=str(solution.status))
"""


def _run(mode: str, code: str, tmp_path, **env: str) -> dict:
    environment = {
        "PATH": os.environ.get("PATH", "/usr/bin:/bin"),
        "HOME": str(tmp_path),
        "FREEFLOAT_CACHE_DIR": str(tmp_path / "cache"),
        **env,
    }
    out = subprocess.run(
        [sys.executable, "-c", _SOLVE, mode, code],
        capture_output=True,
        text=True,
        env=environment,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@needs_toolchain
def test_ipopt_runs_on_the_native_blas_and_reaches_the_same_optimum(tmp_path):
    native = _run("fresh", _ROSENBROCK, tmp_path)
    bundled = _run("fresh", _ROSENBROCK, tmp_path, FREEFLOAT_BLAS="casadi")
    assert native["active"], native["reason"]
    assert "DYNAMIC_ARCH" in native["config"]  # scipy-openblas32's build string
    assert native["reason"].startswith(str(tmp_path / "cache"))
    assert not bundled["active"]
    assert bundled["reason"] == "FREEFLOAT_BLAS=casadi"
    assert "DYNAMIC_ARCH" not in bundled["config"]
    assert native["status"] == bundled["status"]
    assert native["f"] == pytest.approx(bundled["f"], rel=1e-9, abs=1e-12)


@needs_toolchain
def test_a_process_whose_ipopt_already_ran_keeps_its_blas(tmp_path):
    result = _run("ipopt-first", _ROSENBROCK, tmp_path)
    assert not result["active"]
    assert "loaded before" in result["reason"]
    assert "DYNAMIC_ARCH" not in result["config"]


_FORWARDED = """
import ctypes, os
from freefloat.nlp.native_blas import SONAME, use_native_blas
assert use_native_blas().active
blas = ctypes.CDLL(SONAME, mode=os.RTLD_NOLOAD)
rng = np.random.default_rng(0)
a, b = rng.standard_normal((5, 3)), rng.standard_normal((3, 4))
c = np.zeros((5, 4), order="F")
i = lambda v: ctypes.byref(ctypes.c_int(v))
d = lambda v: ctypes.byref(ctypes.c_double(v))
p = lambda m: m.ctypes.data_as(ctypes.c_void_p)
af, bf = np.asfortranarray(a), np.asfortranarray(b)
# Fortran interface, hidden string lengths passed as the compilers do
blas.dgemm_(b"N", b"N", i(5), i(4), i(3), d(1.0), p(af), i(5), p(bf), i(3), d(0.0), p(c), i(5),
            ctypes.c_size_t(1), ctypes.c_size_t(1))
spd = np.asfortranarray(a.T @ a + np.eye(3))
info = ctypes.c_int(-1)
blas.dpotrf_(b"L", i(3), p(spd), i(3), ctypes.byref(info), ctypes.c_size_t(1))
result.update(gemm=np.abs(c - a @ b).max(), info=info.value,
              chol=np.abs(np.tril(spd) - np.linalg.cholesky(a.T @ a + np.eye(3))).max())
"""


@needs_toolchain
def test_forwarded_routines_compute_what_numpy_computes(tmp_path):
    """dgemm (level 3 BLAS) and dpotrf (LAPACK, a character argument) through the forwarding
    library's entry points, against numpy."""
    result = _run("fresh", _FORWARDED, tmp_path)
    assert result["gemm"] < 1e-13
    assert result["info"] == 0
    assert result["chol"] < 1e-13


@needs_toolchain
def test_every_routine_casadis_libraries_import_is_forwarded():
    bundled = native_blas._bundled_openblas()
    assert bundled is not None
    import scipy_openblas32

    native = native_blas.Path(scipy_openblas32.get_lib_dir()) / scipy_openblas32.get_library(
        fullname=True
    )
    names = set(native_blas._forwarded_names(bundled, native))
    # What MUMPS and IPOPT call on a KKT factorization, among them
    assert {"dgemm_", "dtrsm_", "dsyrk_", "dgemv_", "dpotrf_", "dsyev_"} <= names
    assert "openblas_set_num_threads" in names
    assert not any(name.startswith("blas_") for name in names)  # OpenBLAS internals stay out


def test_a_routine_the_native_blas_lacks_keeps_the_bundled_one(monkeypatch, tmp_path):
    bundled, native, consumer = tmp_path / "bundled.so", tmp_path / "native.so", tmp_path / "p.so"
    listing = {
        (bundled, True): {"dgemm_", "dexotic_"},
        (native, True): {"scipy_dgemm_"},
        (consumer, False): {"dgemm_", "dexotic_", "malloc"},
    }
    monkeypatch.setattr(
        native_blas, "_symbol_tables", lambda requests: [listing[request] for request in requests]
    )
    monkeypatch.setattr(native_blas, "_consumers", lambda path: [consumer])
    with pytest.raises(native_blas._Unavailable, match=r"p\.so needs dexotic_"):
        native_blas._forwarded_names(bundled, native)


def test_without_a_compiler_nothing_changes_and_the_reason_is_kept(monkeypatch, tmp_path):
    bundled = native_blas._bundled_openblas()
    if bundled is None:
        pytest.skip("CasADi without its own OpenBLAS")
    monkeypatch.setattr(native_blas, "find_compiler", lambda: None)
    with pytest.raises(native_blas._Unavailable, match="no C compiler"):
        native_blas._forwarding_library(bundled, bundled, tmp_path)
    assert not list(tmp_path.iterdir())


def test_the_forwarding_source_jumps_to_the_prefixed_routine():
    source = native_blas._source(["dgemm_"])
    assert "dgemm_:" in source
    assert "jmp scipy_dgemm_@PLT" in source


def test_state_is_none_until_asked(monkeypatch):
    monkeypatch.setattr(native_blas, "_STATE", None)
    assert native_blas.native_blas_state() is None
    monkeypatch.setenv("FREEFLOAT_BLAS", "casadi")
    state = native_blas.use_native_blas()
    assert state == native_blas.NativeBlas(False, "FREEFLOAT_BLAS=casadi")
    assert native_blas.native_blas_state() is state


_THREADS = """
from freefloat.nlp.threads import limit_linear_algebra_threads, linear_algebra_threads
assert limit_linear_algebra_threads(1)
result.update(threads=linear_algebra_threads())
"""


@needs_toolchain
def test_the_programs_thread_count_reaches_the_native_blas(tmp_path):
    """The command line's one BLAS thread is set on the library MUMPS gets, which the thread
    setting itself makes the native one when it comes first."""
    result = _run("fresh", _THREADS, tmp_path)  # OPENBLAS_NUM_THREADS unset there
    assert result["active"], result["reason"]
    assert "DYNAMIC_ARCH" in result["config"]
    assert result["threads"] == 1


def test_another_machine_keeps_the_bundled_blas(monkeypatch):
    monkeypatch.setattr(native_blas.platform, "machine", lambda: "aarch64")
    monkeypatch.delenv("FREEFLOAT_BLAS", raising=False)
    state = native_blas._activate(None)
    assert not state.active
    assert "only on x86-64 Linux" in state.reason


def test_a_misspelt_choice_keeps_casadis_blas_and_says_so(monkeypatch):
    monkeypatch.setenv("FREEFLOAT_BLAS", "casdi")
    with pytest.warns(UserWarning, match="FREEFLOAT_BLAS") as caught:
        state = native_blas._activate(None)
    assert not state.active
    message = str(caught[0].message)
    assert "'casdi'" in message and '"native"' in message and "casadi" in message
