"""The mesh-history figure says what its colours and axes mean."""

from __future__ import annotations

import math

import pytest

import freefloat as ff
from freefloat.models import planar_chain
from freefloat.planning import PointToPoint, Weights
from freefloat.plotting.mesh_history import interval_errors_figure, mesh_history_figure


@pytest.fixture(scope="module")
def result():
    robot = planar_chain([40, 4, 3], [6.67, 3.33, 2.5], [0.5] * 3, [0.5] * 3, name="seed")
    task = PointToPoint(
        robot,
        q0=[math.pi / 14, math.pi / 19],
        qf=[math.pi / 3, 4 * math.pi / 5],
        weights=Weights(time=0.7, effort=0.1, base=2.0),
        rate_bounds=(-1, 1),
        torque_bounds=([-10, -8], [10, 8]),
    )
    scheme, refiner = ff.get_method("hp-radau", tolerance=1e-3)
    solved = ff.solve(task.problem(), ff.Mesh.uniform(1, 10), scheme=scheme, refiner=refiner)
    assert solved.success and len(solved.history) >= 2
    return solved


def test_the_colour_bar_counts_points_per_interval(result):
    fig = mesh_history_figure(result)
    ax, bar = fig.axes
    assert bar.get_ylabel() == "collocation points per interval"
    assert ax.get_xlabel() == "time t (s)"
    # Each row's totals are its tick label, inside the figure instead of past the bars.
    labels = [t.get_text() for t in ax.get_yticklabels()]
    for row, label in zip(result.history, labels, strict=True):
        assert label == f"{row.iteration}: {row.n_points} pts, {row.n_intervals} int."
    # The colour bar sits right of the axes, inside the figure.
    assert ax.get_position().x1 < bar.get_position().x0 < bar.get_position().x1 < 1.0


def test_interval_errors_axis_is_labelled_without_mathtext(result):
    ax = interval_errors_figure(result).axes[0]
    ticks = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert ticks and all("$" not in t for t in ticks)
    assert ax.get_xlabel() == "time t (s)"
