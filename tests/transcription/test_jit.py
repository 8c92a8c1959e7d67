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
    assert len(libraries) == 4  # Jacobian, gradient, Hessian, values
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


@pytest.fixture
def beside_the_solve(monkeypatch):
    """jit="auto" compiles beside the solve, as on a machine with enough cores."""
    monkeypatch.setattr(node_derivatives, "CONCURRENT_COMPILE_CORES", 1)


def test_failed_compile_raises_for_true_and_falls_back_for_auto(
    tmp_path, monkeypatch, beside_the_solve
):
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    with pytest.raises(ff.SolverError, match="the generated C code to compile"):
        transcribe(
            problems.get("garg").build(),
            ff.Mesh.uniform(2, 3),
            derivatives=ff.Derivatives(jit=True, cache_dir=tmp_path),
        )
    assert not list(tmp_path.glob("*.so")) and not list(tmp_path.glob("*.tmp"))
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)
    problem = problems.get("garg").build()
    options = ff.Derivatives(jit="auto", interim="vm", cache_dir=tmp_path)
    first = transcribe(problem, ff.Mesh.uniform(2, 3), derivatives=options)
    assert first.nlp.derivative_code == "vm"  # never waits for the compiler
    _wait_for_background(problem, options)
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        fallback = transcribe(problem, ff.Mesh.uniform(2, 3), derivatives=options)
    assert fallback.nlp.hess_lag is not None and fallback.nlp.derivative_code == "vm"


def _wait_for_background(problem, options, limit=120.0):
    import time

    start = time.perf_counter()
    while node_derivatives.compiling(problem.phases[0], options) is not None:
        assert time.perf_counter() - start < limit, "the background compile did not end"
        time.sleep(0.05)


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


def _fake_compiler(tmp_path, seconds: float):
    """A "compiler" that logs its start and end, sleeps, and writes an empty file as output."""
    script = tmp_path / "fake-cc"
    log = tmp_path / "calls.log"
    script.write_text(
        "#!/bin/sh\n"
        f'echo "start $$" >> {log}\n'
        f"sleep {seconds}\n"
        'while [ "$1" != "-o" ]; do shift; done\n'
        ': > "$2"\n'
        f'echo "end $$" >> {log}\n'
    )
    script.chmod(0o755)
    return str(script), log


def _function(name: str) -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function(name, [x], [x**2])


def test_concurrent_compiles_of_one_function_run_the_compiler_once(tmp_path, monkeypatch):
    """Sweep workers that need the same library wait for the first compile (its lock)."""
    import threading

    compiler, log = _fake_compiler(tmp_path, 0.5)
    monkeypatch.setenv("CC", compiler)
    monkeypatch.setattr(jit.ca, "external", lambda name, path: path)
    function = _function("node_hess")
    cache = tmp_path / "cache"
    results: list = []
    threads = [
        threading.Thread(
            target=lambda: results.append(jit.compile_functions([function], directory=cache))
        )
        for _ in range(3)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert log.read_text().count("start") == 1
    assert len(results) == 3 and len({str(r[0]) for r in results}) == 1


def test_each_library_has_its_own_lock(tmp_path, monkeypatch):
    """Two solves needing different Functions compile them at the same time, not in turn."""
    compiler, log = _fake_compiler(tmp_path, 0.5)
    monkeypatch.setenv("CC", compiler)
    monkeypatch.setattr(jit.ca, "external", lambda name, path: path)
    cache = tmp_path / "cache"
    first = jit.start_compile([_function("node_jac")], directory=cache)
    second = jit.start_compile([_function("node_hess")], directory=cache)
    assert not first.done() and not second.done()  # both compilers run now
    first.wait()
    second.wait()
    events = log.read_text().split()[::2]
    assert events == ["start", "start", "end", "end"]


def test_a_background_compile_returns_at_once_and_outlives_its_process(tmp_path):
    """start_compile does not wait; the library lands in the cache after the process exits."""
    import os
    import subprocess
    import sys
    import time

    compiler, _ = _fake_compiler(tmp_path, 1.0)
    cache = tmp_path / "cache"
    start = f"jit.start_compile([ca.Function('node_hess', [x], [x**2])], directory={str(cache)!r})"
    code = (
        "import time, casadi as ca\n"
        "from freefloat.transcription import jit\n"
        "x = ca.SX.sym('x')\n"
        "t = time.perf_counter()\n"
        f"job = {start}\n"
        "print(time.perf_counter() - t, job.done())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        env={**os.environ, "CC": compiler},
        capture_output=True,
        text=True,
        check=True,
    )
    seconds, done = out.stdout.split()
    assert float(seconds) < 0.8 and done == "False"
    assert not list(cache.glob("*.so"))  # the process has exited; the compiler still runs
    deadline = time.perf_counter() + 30
    # The shell renames the library into place, then removes its build folder: wait for both.
    while time.perf_counter() < deadline and (
        not list(cache.glob("*.so")) or list(cache.glob(".build-*"))
    ):
        time.sleep(0.05)
    assert len(list(cache.glob("*.so"))) == 1
    assert not list(cache.glob("*.tmp")) and not list(cache.glob(".build-*"))


@needs_compiler
def test_auto_solves_in_the_virtual_machine_until_the_compile_is_ready(
    tmp_path, monkeypatch, beside_the_solve
):
    """jit="auto" starts in the VM, switches to compiled code at the first mesh after the
    compile, and the mesh history says which code each mesh used; the answer is the same."""
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)
    problem = problems.get("garg").build()
    options = ff.Derivatives(jit="auto", interim="vm", cache_dir=tmp_path)
    first = transcribe(problem, ff.Mesh.uniform(2, 3), derivatives=options)
    assert first.nlp.derivative_code == "vm" and first.nlp.compile_time == 0.0
    _wait_for_background(problem, options)
    second = transcribe(problem, ff.Mesh.uniform(2, 3), derivatives=options)
    assert second.nlp.derivative_code == "compiled"
    for ours, theirs in zip(_values(second.nlp), _values(first.nlp), strict=True):
        np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-13)
    result = ff.solve(problem, ff.Mesh.uniform(2, 3), derivatives=options)
    assert {row.derivative_code for row in result.history} == {"compiled"}
    assert all(row.as_dict()["derivative_code"] == "compiled" for row in result.history)


@needs_compiler
def test_on_a_small_machine_auto_compiles_after_the_solve(tmp_path, monkeypatch):
    """With fewer cores than CONCURRENT_COMPILE_CORES nothing compiles while the solve runs
    (it would slow it); the compile starts when the solve ends and the next solve uses it."""
    monkeypatch.setattr(node_derivatives, "CONCURRENT_COMPILE_CORES", 10**6)
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)
    problem = problems.get("garg").build()
    options = ff.Derivatives(jit="auto", interim="vm", cache_dir=tmp_path)
    started = []
    original = jit.start_compile
    monkeypatch.setattr(
        jit, "start_compile", lambda *a, **k: started.append(1) or original(*a, **k)
    )

    def during(row):  # every mesh of the first solve: no compile started yet
        assert not started and node_derivatives.compiling(problem.phases[0], options) is None

    first = ff.solve(
        problem,
        ff.Mesh.uniform(2, 3),
        refiner="ph-adaptive",
        derivatives=options,
        callback=during,
    )
    assert {row.derivative_code for row in first.history} == {"vm"}
    assert started == [1]  # started once, when the solve ended
    _wait_for_background(problem, options)
    second = ff.solve(problem, ff.Mesh.uniform(2, 3), derivatives=options)
    assert {row.derivative_code for row in second.history} == {"compiled"}
    assert abs(second.objective - first.history[0].objective) < 1e-9 * (1 + abs(second.objective))


@needs_compiler
def test_jit_true_reports_its_compile_time_on_the_first_mesh(tmp_path):
    options = ff.Derivatives(jit=True, cache_dir=tmp_path)
    result = ff.solve(
        problems.get("garg").build(),
        ff.Mesh.uniform(2, 3),
        refiner="ph-adaptive",
        derivatives=options,
    )
    first, *rest = result.history
    assert 0 < first.compile_time <= first.build_time
    assert all(row.compile_time == 0.0 for row in rest)
    assert {row.derivative_code for row in result.history} == {"compiled"}


def test_a_background_compile_runs_at_the_lowest_priority(tmp_path, monkeypatch):
    """Beside a solve the compiler must not take its core; a compile the solve waits for may."""
    import shutil

    if shutil.which("nice") is None:
        pytest.skip("no nice command")
    script = tmp_path / "cc-niceness"
    log = tmp_path / "niceness.log"
    script.write_text(
        f'#!/bin/sh\nnice >> {log}\nwhile [ "$1" != "-o" ]; do shift; done\n: > "$2"\n'
    )
    script.chmod(0o755)
    monkeypatch.setenv("CC", str(script))
    monkeypatch.setattr(jit.ca, "external", lambda name, path: path)
    jit.start_compile([_function("node_jac")], directory=tmp_path / "a").wait()
    jit.compile_functions([_function("node_hess")], directory=tmp_path / "b")
    assert log.read_text().split() == ["19", "0"]


@needs_compiler
def test_a_detached_deferred_compile_leaves_the_exiting_process_nothing_to_do(tmp_path):
    """The command line's ``start_deferred_compiles(detached=True)``: a forked child names the
    libraries and starts their compiles; the process itself keeps no deferred work, and the
    libraries still land in the cache."""
    import subprocess
    import sys
    import time

    cache = tmp_path / "cache"
    code = (
        "import os, freefloat as ff\n"
        "from freefloat import problems\n"
        "from freefloat.transcription import derivatives as d\n"
        "d.CONCURRENT_COMPILE_CORES = 10**6\n"
        "d.JIT_AUTO_INSTRUCTIONS = 0\n"
        f"options = ff.Derivatives(jit='auto', interim='vm', cache_dir={str(cache)!r})\n"
        "with d.holding_compiles():\n"
        "    ff.solve(problems.get('garg').build(), ff.Mesh.uniform(2, 3), derivatives=options)\n"
        "print(len(d._DEFERRED), end=' ')\n"
        "d.start_deferred_compiles(detached=True)\n"
        "print(len(d._DEFERRED), os.getpid())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    before, after, _ = out.stdout.split()
    assert (before, after) == ("1", "0")  # put off during the solve, handed to the child
    deadline = time.perf_counter() + 120
    while time.perf_counter() < deadline and (
        len(list(cache.glob("*.so"))) < 4 or list(cache.glob(".build-*"))
    ):
        time.sleep(0.05)
    assert len(list(cache.glob("*.so"))) == 4  # values, Jacobian, Hessian, gradient


def _double_integrator(gain: float = 1.0, free_tf: bool = False) -> ff.Phase:
    return ff.Phase(
        "di",
        states=[ff.State("x", initial=0.0, final=1.0), ff.State("v", initial=0.0, final=0.0)],
        controls=[ff.Control("u", bounds=(-10, 10))],
        dynamics=lambda t, x, u, p: ca.vertcat(x[1], gain * u[0]),
        lagrange=lambda t, x, u, p: u[0] ** 2,
        t0=0.0,
        tf=(0.5, 2.0) if free_tf else 1.0,
    )


def _library_names(phase: ff.Phase) -> list[str]:
    functions = node_derivatives.node_functions(phase)
    folder = jit.cache_directory("unused")
    return [
        jit.library_path(getattr(functions, role), jit.DEFAULT_FLAGS, folder).name
        for role in ("jacobian", "gradient", "hessian", "values")
    ]


def test_node_libraries_are_named_after_their_recipe_without_serializing_them():
    """The node Functions' library names come from what builds them (the phase's dynamics, its
    sizes and free times): the same for a phase built again, different when any of those
    differs, and found without serializing the (large) node Functions."""
    names = _library_names(_double_integrator())
    assert len(set(names)) == 4
    assert _library_names(_double_integrator()) == names
    assert set(_library_names(_double_integrator(gain=2.0))).isdisjoint(names)
    assert set(_library_names(_double_integrator(free_tf=True))).isdisjoint(names)
    hessian = node_derivatives.node_functions(_double_integrator(gain=3.0)).hessian
    jit.library_path(hessian, jit.DEFAULT_FLAGS, jit.cache_directory("unused"))
    assert id(hessian) not in jit._SERIALIZED


def test_the_recipe_of_the_node_code_ignores_its_documentation():
    """Editing a docstring or comment of the module that builds the node Functions keeps the
    libraries' names (no recompile); editing its code does not."""
    from freefloat.transcription.derivatives import code_digest

    code = 'def f(x):\n    """Twice x."""\n    return 2 * x\n\nLIMIT = 3\n"""The limit."""\n'
    documented = (
        '"""A module."""\n\n\ndef f(x):\n    """Twice x, said otherwise\n    on two lines."""\n'
        "    # why: a comment\n    return 2 * x\n\n\nLIMIT = 3\n"
    )
    assert code_digest(code) == code_digest(documented)
    assert code_digest(code) != code_digest(code.replace("2 * x", "3 * x"))
    assert code_digest(code) != code_digest(code.replace("LIMIT = 3", "LIMIT = 4"))


@needs_compiler
def test_cached_libraries_load_without_building_the_node_graphs(tmp_path, monkeypatch):
    """A process that finds a phase's libraries and pattern file cached evaluates the compiled
    code without building the SX node Functions, and gets the same derivatives."""
    from freefloat.transcription import node_builder

    options = ff.Derivatives(jit=True, cache_dir=tmp_path)
    mesh = ff.Mesh.uniform(3, 4)
    first = transcribe(problems.get("free_flying_robot").build(), mesh, derivatives=options)
    assert len(list(tmp_path.glob("*_node_pattern_*.npz"))) == 1

    def no_build(phase):
        raise AssertionError("the node Functions were built although their libraries are cached")

    monkeypatch.setattr(node_builder, "_build_node_functions", no_build)
    problem = problems.get("free_flying_robot").build()  # new phases: nothing cached in memory
    assert node_derivatives.compiled_in_cache(problem.phases[0], options)
    again = transcribe(problem, mesh, derivatives=options)
    for ours, theirs in zip(_values(again.nlp), _values(first.nlp), strict=True):
        np.testing.assert_array_equal(ours, theirs)


@needs_compiler
def test_a_pattern_file_that_does_not_fit_its_libraries_is_ignored(tmp_path):
    options = ff.Derivatives(jit=True, cache_dir=tmp_path)
    mesh = ff.Mesh.uniform(2, 3)
    reference = transcribe(problems.get("goddard").build(), mesh, derivatives=options)
    (pattern,) = tmp_path.glob("*_node_pattern_*.npz")
    with np.load(pattern) as data:
        fields = dict(data)
    fields["hessian_rows"] = fields["hessian_rows"][:-1]  # one nonzero short
    fields["hessian_cols"] = fields["hessian_cols"][:-1]
    np.savez(pattern, **fields)
    problem = problems.get("goddard").build()
    assert not node_derivatives.compiled_in_cache(problem.phases[0], options)
    again = transcribe(problem, mesh, derivatives=options)  # builds the graphs instead
    for ours, theirs in zip(_values(again.nlp), _values(reference.nlp), strict=True):
        np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-13)
