"""Progress inside a long NLP: a line every few seconds with IPOPT's iteration count."""

from __future__ import annotations

import freefloat as ff
import freefloat._solve as driver
from freefloat import problems
from freefloat.nlp import NLPSolver
from freefloat.transcription import transcribe


def test_verbose_solve_reports_ipopt_iterations_while_it_runs(capsys, monkeypatch):
    monkeypatch.setattr(driver, "PROGRESS_EVERY", 0.0)  # every iteration, for the test
    result = ff.solve(problems.get("garg").build(), ff.Mesh.uniform(2, 3), verbose=True)
    lines = capsys.readouterr().out.splitlines()
    inside = [line for line in lines if "ipopt iteration" in line]
    iterations = result.history[0].ipopt_iterations
    assert len(inside) == iterations + 1  # IPOPT reports iteration 0 too
    assert inside[-1].split()[:4] == ["mesh", "0", "ipopt", "iteration"]
    assert int(inside[-1].split()[4]) == iterations
    assert "objective" in inside[-1]


def test_quiet_solve_prints_nothing(capsys):
    ff.solve(problems.get("garg").build(), ff.Mesh.uniform(2, 3))
    assert capsys.readouterr().out == ""


def test_the_callback_counts_the_iterations_of_each_solve():
    nlp = transcribe(problems.get("garg").build(), ff.Mesh.uniform(2, 3)).nlp
    seen: list[int] = []
    solver = NLPSolver(nlp, progress=lambda k, f: seen.append(k))
    first = solver.solve()
    assert seen == list(range(first.iterations + 1))
    seen.clear()
    again = solver.solve()  # the count starts again at 0
    assert seen == list(range(again.iterations + 1))


def test_an_interrupt_inside_the_progress_callback_stops_ipopt():
    """A Ctrl-C or SIGTERM that lands in the per-iteration callback must not be swallowed."""
    import pytest

    nlp = transcribe(problems.get("garg").build(), ff.Mesh.uniform(2, 3)).nlp
    seen: list[int] = []

    def interrupt_at_two(k: int, f: float) -> None:
        seen.append(k)
        if k == 2 and len(seen) == 3:  # in the first solve only
            raise KeyboardInterrupt

    solver = NLPSolver(nlp, progress=interrupt_at_two)
    with pytest.raises(KeyboardInterrupt):
        solver.solve()
    assert seen == [0, 1, 2]  # IPOPT stopped at once
    assert solver.solve().status is ff.Status.SOLVED  # and the solver is usable again
    assert seen[3] == 0


def test_an_interrupted_verbose_solve_ends_with_what_it_has(monkeypatch):
    monkeypatch.setattr(driver, "PROGRESS_EVERY", 0.0)
    calls = {"n": 0}
    original = driver._NLPProgress.__call__

    def interrupt_on_the_second_mesh(self, iteration, objective):
        original(self, iteration, objective)
        if self.mesh_iteration == 1:
            calls["n"] += 1
            raise KeyboardInterrupt

    monkeypatch.setattr(driver._NLPProgress, "__call__", interrupt_on_the_second_mesh)
    result = ff.solve(
        problems.get("hyper_sensitive_50").build(),
        ff.Mesh.uniform(4, 4),
        refiner="ph-adaptive",
        verbose=True,
    )
    assert calls["n"] == 1  # IPOPT stopped at the first callback of mesh 1
    assert result.status is ff.Status.INTERRUPTED
    assert len(result.history) == 1 and result.solution is not None
