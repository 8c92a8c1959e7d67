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
