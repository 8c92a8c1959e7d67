"""Heat maps carry the units of their values and axes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from freefloat.plotting import heatmap


@pytest.fixture()
def drawn(monkeypatch):
    figures = []
    save = heatmap.save_png

    def keep(fig, path):
        figures.append(fig)
        return save(fig, path)

    monkeypatch.setattr(heatmap, "save_png", keep)
    return figures


def test_units_follow_the_labels(tmp_path, drawn):
    x, y = np.meshgrid([0.5, 1.0, 1.5], [0.2, 0.4])
    values = [0.1, 0.2, 0.3, 0.4, math.nan, 0.6]
    heatmap.plot_heatmap(
        x.ravel(),
        y.ravel(),
        values,
        tmp_path / "h.png",
        xlabel="task.qf[0]",
        ylabel="task.qf[1]",
        label="|base rotation at tf|",
        title="sweep_$1$",
        unit="rad",
        xunit="rad",
        yunit="rad",
    )
    (fig,) = drawn
    ax, bar = fig.axes
    assert ax.get_xlabel() == "task.qf[0] (rad)" and ax.get_ylabel() == "task.qf[1] (rad)"
    assert bar.get_ylabel() == "|base rotation at tf| (rad)"
    assert ax.get_title() == "sweep_\\$1\\$\nvalues 0.1 to 0.6 rad"  # literal, not mathtext


def test_without_units_the_labels_are_as_given(tmp_path, drawn):
    heatmap.plot_heatmap([1.0, 2.0], [1.0, 3.0], [1.0, 2.0], tmp_path / "s.png", label="J3")
    (fig,) = drawn
    assert fig.axes[0].get_xlabel() == "x" and fig.axes[1].get_ylabel() == "J3"
    assert fig.axes[0].get_title() == ""
