"""The refinement figures are produced (small problem, Agg canvas)."""

from __future__ import annotations

import pytest

import freefloat as ff
from freefloat.plotting.mesh_history import (
    interval_errors_figure,
    mesh_history_figure,
    plot_interval_errors,
    plot_mesh_history,
)


@pytest.fixture(scope="module")
def result():
    spec = ff.problems.get("hyper_sensitive_50")
    return ff.solve(spec.build(), refiner=ff.PHAdaptive(tolerance=1e-5))


def test_png_files_are_written(result, tmp_path):
    history = plot_mesh_history(result, tmp_path / "mesh.png")
    errors = plot_interval_errors(result, tmp_path / "errors.png")
    for path in (history, errors):
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000


def test_figures_show_every_iteration(result):
    fig = mesh_history_figure(result)
    ax = fig.axes[0]
    assert len(ax.get_yticks()) == len(result.history)
    bars = sum(row.n_intervals for row in result.history)
    assert len(ax.patches) == bars
    lines = interval_errors_figure(result).axes[0]
    assert len(lines.patches) == len(result.history)  # one stairs per iteration
    assert any(line.get_linestyle() == "--" for line in lines.lines)  # the tolerance


def test_figures_reject_what_is_not_a_result(result):
    with pytest.raises(ff.ProblemDefinitionError, match="Result"):
        mesh_history_figure(result.solution)  # type: ignore[arg-type]
    with pytest.raises(ff.ProblemDefinitionError, match="phase"):
        interval_errors_figure(result, phase=3)
