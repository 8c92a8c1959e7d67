"""Batched node code: the scalar code's numbers, node for node, in the processor's vectors."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat import problems
from freefloat._core.errors import ConfigError, ProblemDefinitionError
from freefloat.io.config import parse_config
from freefloat.transcription import derivatives as node_derivatives
from freefloat.transcription import jit, simd, transcribe

NATIVE = simd.native_batch()
needs_batches = pytest.mark.skipif(
    jit.find_compiler() is None or NATIVE.width == 1,
    reason="no C compiler, or a processor without AVX2",
)


def _every_operation() -> ca.Function:
    """An SX Function using each kind of statement CasADi's C generator writes for one."""
    x = ca.SX.sym("x", 4)
    p = ca.SX.sym("p", 2)
    y = ca.vertcat(
        x[0] * x[1] - x[2] / (1 + x[3] ** 2),
        ca.sin(x[0]) + ca.cos(x[1]) * ca.sqrt(1 + x[2] ** 2),
        ca.fmin(x[0], x[1]) + ca.fmax(x[2], p[0]) + ca.fabs(x[3]),
        ca.if_else(x[0] < x[1], x[2], 0.5 * x[3]) + (x[2] <= p[1]) + ca.logic_not(x[3] > 0),
        ca.exp(-(x[0] ** 2)) + ca.log(1 + x[1] ** 2) + ca.atan2(x[2], 1 + x[3] ** 2),
        -3.25 * x[0] + 2 * x[1] + ca.power(1 + x[2] ** 2, 0.3) + ca.tanh(p[0] * x[3]),
    )
    return ca.Function("every_op", [x, p], [y, ca.dot(y, y)])


def _library(function: ca.Function, folder, batch: int) -> ca.Function:
    flags = (*jit.DEFAULT_FLAGS, *simd.batch_of(batch).flags)
    return jit.compile_functions([function], flags=flags, directory=folder, batch=batch)[0]


@needs_batches
def test_batched_code_gives_the_scalar_code_s_numbers_bit_for_bit(tmp_path):
    function = _every_operation()
    scalar = _library(function, tmp_path, 1)
    batched = _library(function, tmp_path, NATIVE.width)
    assert scalar.size2_in(0) == 1 and batched.size2_in(0) == NATIVE.width
    n = 3 * NATIVE.width
    rng = np.random.default_rng(0)
    x, p = rng.standard_normal((4, n)), rng.standard_normal((2, n))
    expected = scalar.map(n)(x, p)
    got = batched.map(n // NATIVE.width)(x, p)
    for ours, theirs in zip(got, expected, strict=True):
        np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs))
    # and the virtual machine's, to rounding (it evaluates the same operations)
    for ours, theirs in zip(got, function.map(n)(x, p), strict=True):
        np.testing.assert_allclose(np.asarray(ours), np.asarray(theirs), rtol=1e-14, atol=1e-14)


def _generated(function: ca.Function, folder) -> str:
    generator = ca.CodeGenerator(f"{function.name()}.c")
    generator.add(function)
    generator.generate(str(folder) + "/")
    return (folder / f"{function.name()}.c").read_text()


def test_the_rewrite_keeps_scalar_code_it_does_not_know(tmp_path):
    """A sparse output, a second function body or an unknown statement: no rewrite (None),
    and the compile then keeps the scalar code."""
    x = ca.SX.sym("x", 3)
    dense = _generated(ca.Function("dense", [x], [ca.sin(x) * x[0]]), tmp_path)
    assert simd.batched_source(dense, 4) is not None
    assert simd.batched_source(dense, 1) is None
    sparse = _generated(ca.Function("sparse", [x], [ca.diag(x)]), tmp_path)
    assert simd.batched_source(sparse, 4) is None
    unknown = dense.replace("=sin(", "=mystery(")
    assert simd.batched_source(unknown, 4) is None
    work = dense.replace("return 0;", "w[0]=a0; return 0;")
    assert simd.batched_source(work, 4) is None


@needs_batches
def test_a_function_the_rewrite_refuses_compiles_as_scalar_code(tmp_path):
    x = ca.SX.sym("x", 3)
    sparse = ca.Function("sparse_out", [x], [ca.diag(ca.sin(x))])
    library = _library(sparse, tmp_path, NATIVE.width)
    assert library.size2_in(0) == 1  # one node a call: the scalar code
    value = np.array([0.1, 0.2, 0.3])
    np.testing.assert_array_equal(np.asarray(library(value)), np.asarray(sparse(value)))


def _derivatives(nlp, seed=0):
    rng = np.random.default_rng(seed)
    z = nlp.z0 + 0.05 * rng.standard_normal(nlp.z0.size)
    lam_g = rng.standard_normal(nlp.n_constraints)
    return [
        np.asarray(ca.densify(nlp.jac_g(z, [])[1])),
        np.asarray(ca.densify(nlp.hess_lag(z, [], 0.5, lam_g))),
        np.asarray(nlp.grad_f(z, [])[1]).ravel(),
        np.asarray(nlp.jac_g(z, [])[0]).ravel(),
    ]


@needs_batches
def test_nlp_derivatives_from_batches_equal_the_scalar_code_s(tmp_path):
    """A node count that is not a multiple of the batch (the last batch is filled up): the
    NLP's Jacobian, Hessian, gradient and constraints are the scalar compiled code's."""
    problem = problems.get("free_flying_robot").build()
    mesh = ff.Mesh.uniform(3, 3)  # 9 collocation nodes
    assert 9 % NATIVE.width
    scalar = transcribe(
        problem, mesh, derivatives=ff.Derivatives(jit=True, batch=1, cache_dir=tmp_path)
    ).nlp
    batched = transcribe(
        problem,
        mesh,
        derivatives=ff.Derivatives(jit=True, batch=NATIVE.width, cache_dir=tmp_path),
    ).nlp
    vm = transcribe(problem, mesh).nlp
    for ours, theirs in zip(_derivatives(batched), _derivatives(scalar), strict=True):
        np.testing.assert_array_equal(ours, theirs)
    for ours, theirs in zip(_derivatives(batched), _derivatives(vm), strict=True):
        np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-13)
    names = {p.name for p in tmp_path.glob("*.so")}
    assert len(names) == 8  # four scalar libraries and four batched ones, named apart


def test_a_batch_the_processor_cannot_run_is_refused_by_name(monkeypatch):
    with pytest.raises(ProblemDefinitionError, match="derivatives: batch"):
        ff.Derivatives(batch=3)
    with pytest.raises(ProblemDefinitionError, match="derivatives: batch"):
        ff.Derivatives(batch=True)
    monkeypatch.setattr(simd, "supported", lambda width: width == 1)
    with pytest.raises(ProblemDefinitionError, match="AVX512F"):
        ff.Derivatives(batch=8)
    assert ff.Derivatives(batch=1).batch == 1


def test_auto_takes_the_widest_batch_of_the_processor(monkeypatch):
    monkeypatch.setattr(simd.platform, "machine", lambda: "x86_64")
    monkeypatch.delenv("FREEFLOAT_NODE_BATCH", raising=False)
    monkeypatch.setattr(simd, "cpu_features", lambda: frozenset({"sse2", "avx2", "avx512f"}))
    assert simd.native_batch() == simd.Batch(8, ("-mavx512f", "-ffp-contract=off"))
    monkeypatch.setattr(simd, "cpu_features", lambda: frozenset({"sse2", "avx2"}))
    assert simd.native_batch().width == 4
    monkeypatch.setattr(simd, "cpu_features", lambda: frozenset({"sse2"}))
    assert simd.native_batch() == simd.SCALAR
    monkeypatch.setattr(simd.platform, "machine", lambda: "aarch64")
    monkeypatch.setattr(simd, "cpu_features", lambda: frozenset({"avx2"}))
    assert simd.native_batch() == simd.SCALAR
    monkeypatch.setattr(simd.platform, "machine", lambda: "x86_64")
    monkeypatch.setenv("FREEFLOAT_NODE_BATCH", "4")
    assert simd.native_batch().width == 4  # an override the processor runs
    monkeypatch.setenv("FREEFLOAT_NODE_BATCH", "8")
    assert simd.native_batch().width == 4  # not this one: no AVX-512


def test_the_code_key_names_the_batch(monkeypatch):
    """Scalar libraries keep the names they had; a batch is part of a library's name."""
    function = _every_operation()
    folder = jit.cache_directory("unused")
    scalar = jit.library_path(function, jit.DEFAULT_FLAGS, folder)
    assert jit.library_path(function, jit.DEFAULT_FLAGS, folder, 1) == scalar
    assert jit.library_path(function, jit.DEFAULT_FLAGS, folder, 4) != scalar
    flags, width = node_derivatives._code(ff.Derivatives(batch=1))
    assert (flags, width) == (jit.DEFAULT_FLAGS, 1)


def test_config_batch_key():
    text = '[robot]\nlibrary = "seed_two_link"\n[task]\nq0 = [0, 0]\nqf = [1, 1]\n'
    text += "[method]\nbatch = {}\n"
    assert parse_config(text.format("1")).method.batch == 1
    assert parse_config(text.format('"auto"')).method.batch == "auto"
    with pytest.raises(ConfigError, match=r"method\.batch"):
        parse_config(text.format("3"))


@needs_batches
def test_a_failed_batched_compile_names_the_scalar_fallback(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    options = ff.Derivatives(jit=True, batch=NATIVE.width, cache_dir=tmp_path)
    with pytest.raises(ff.SolverError, match=r"batch=1") as raised:
        transcribe(problems.get("garg").build(), ff.Mesh.uniform(2, 3), derivatives=options)
    assert "jit=False" in str(raised.value)
    scalar = ff.Derivatives(jit=True, batch=1, cache_dir=tmp_path)
    with pytest.raises(ff.SolverError) as raised:
        transcribe(problems.get("garg").build(), ff.Mesh.uniform(2, 3), derivatives=scalar)
    assert "batch=1" not in str(raised.value)
