"""Compiled node derivatives: same values as CasADi's virtual machine, cached, clear failures."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat import problems
from freefloat.transcription import derivatives as node_derivatives
from freefloat.transcription import jit, transcribe

needs_compiler = pytest.mark.skipif(jit.find_compiler() is None, reason="no C compiler")


def _values(nlp, seed=0):
    rng = np.random.default_rng(seed)
    z = nlp.z0 + 0.05 * rng.standard_normal(nlp.z0.size)
    lam_g = rng.standard_normal(nlp.n_constraints)
    return [
        np.asarray(ca.densify(nlp.jac_g(z, [])[1])),
        np.asarray(ca.densify(nlp.hess_lag(z, [], 0.5, lam_g))),
        np.asarray(nlp.grad_f(z, [])[1]).ravel(),
    ]


@needs_compiler
def test_compiled_derivatives_equal_the_virtual_machine(tmp_path):
    problem = problems.get("free_flying_robot").build()
    mesh = ff.Mesh.uniform(3, 4)
    vm = transcribe(problem, mesh).nlp
    compiled = transcribe(
        problem, mesh, derivatives=ff.Derivatives(jit=True, cache_dir=tmp_path)
    ).nlp
    libraries = sorted(p.name for p in tmp_path.glob("*.so"))
    assert len(libraries) == 3  # Jacobian, gradient, Hessian
    assert not list(tmp_path.glob("*.tmp"))
    for ours, theirs in zip(_values(compiled), _values(vm), strict=True):
        np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-13)


@needs_compiler
def test_a_second_problem_loads_the_cache_without_compiling(tmp_path, monkeypatch):
    options = ff.Derivatives(jit=True, cache_dir=tmp_path)
    transcribe(problems.get("goddard").build(), ff.Mesh.uniform(2, 3), derivatives=options)
    before = {p: p.stat().st_mtime_ns for p in tmp_path.glob("*.so")}
    # A fresh problem object: new phases, the same functions -> the same libraries.
    monkeypatch.setattr(jit, "find_compiler", lambda: None)
    again = transcribe(problems.get("goddard").build(), ff.Mesh.uniform(5, 4), derivatives=options)
    assert again.nlp.hess_lag is not None
    assert {p: p.stat().st_mtime_ns for p in tmp_path.glob("*.so")} == before


@needs_compiler
def test_solve_with_jit_gives_the_same_answer(tmp_path):
    reference = problems.get("hyper_sensitive_50")
    plain = ff.solve(reference.build(), ff.Mesh.uniform(6, 6))
    compiled = ff.solve(
        reference.build(),
        ff.Mesh.uniform(6, 6),
        derivatives=ff.Derivatives(jit=True, threads=2, cache_dir=tmp_path),
    )
    assert compiled.status is ff.Status.SOLVED
    assert compiled.objective == pytest.approx(plain.objective, rel=1e-10)


def test_auto_leaves_small_functions_to_the_virtual_machine(tmp_path):
    transcribe(
        problems.get("garg").build(),
        ff.Mesh.uniform(2, 3),
        derivatives=ff.Derivatives(jit="auto", cache_dir=tmp_path),
    )
    assert not list(tmp_path.iterdir())


def test_jit_without_a_compiler_names_the_option(tmp_path, monkeypatch):
    monkeypatch.setattr(jit, "find_compiler", lambda: None)
    with pytest.raises(ff.SolverError) as error:
        transcribe(
            problems.get("garg").build(),
            ff.Mesh.uniform(2, 3),
            derivatives=ff.Derivatives(jit=True, cache_dir=tmp_path),
        )
    message = str(error.value)
    assert "derivatives: jit" in message and "C compiler" in message and "jit=False" in message


def test_failed_compile_raises_for_true_and_falls_back_for_auto(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    with pytest.raises(ff.SolverError, match="the generated C code to compile"):
        transcribe(
            problems.get("garg").build(),
            ff.Mesh.uniform(2, 3),
            derivatives=ff.Derivatives(jit=True, cache_dir=tmp_path),
        )
    assert not list(tmp_path.glob("*.so")) and not list(tmp_path.glob("*.tmp"))
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        fallback = transcribe(
            problems.get("garg").build(),
            ff.Mesh.uniform(2, 3),
            derivatives=ff.Derivatives(jit="auto", cache_dir=tmp_path),
        )
    assert fallback.nlp.hess_lag is not None


def test_unwritable_cache_directory_is_named(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setattr(jit, "find_compiler", lambda: "cc")
    with pytest.raises(ff.SolverError, match="jit cache directory"):
        transcribe(
            problems.get("garg").build(),
            ff.Mesh.uniform(2, 3),
            derivatives=ff.Derivatives(jit=True, cache_dir=blocker / "jit"),
        )


def test_cache_directory_resolution(tmp_path, monkeypatch):
    monkeypatch.setenv("FREEFLOAT_CACHE_DIR", str(tmp_path / "env"))
    assert jit.cache_directory() == tmp_path / "env"
    assert jit.cache_directory(tmp_path / "given") == tmp_path / "given"
    monkeypatch.delenv("FREEFLOAT_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit.cache_directory() == tmp_path / "xdg" / "freefloat" / "jit"


def test_concurrent_compiles_of_one_function_run_the_compiler_once(tmp_path, monkeypatch):
    """Sweep workers that need the same library wait for the first compile (a file lock)."""
    import threading
    import time

    calls = []

    def slow_compile(jobs, compiler, flags, folder):
        calls.append(len(jobs))
        time.sleep(0.3)
        for _, target in jobs:
            target.write_bytes(b"")

    monkeypatch.setattr(jit, "_compile", slow_compile)
    monkeypatch.setattr(jit, "find_compiler", lambda: "cc")
    monkeypatch.setattr(jit.ca, "external", lambda name, path: path)
    x = ca.SX.sym("x")
    function = ca.Function("node_hess", [x], [x**2])
    results: list = []
    threads = [
        threading.Thread(
            target=lambda: results.append(jit.compile_functions([function], directory=tmp_path))
        )
        for _ in range(3)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert calls == [1]
    assert len(results) == 3 and len({str(r[0]) for r in results}) == 1
