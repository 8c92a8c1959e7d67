"""Heat maps of a finished sweep: base attitude disturbance and J3 over two numeric axes.

The mission-design question behind a grid of targets is "where does the base turn least": the
figures show ``|base_rotation|`` (the base's rotation angle at tf, rad) and ``J3`` (the
integrated base disturbance term of the paper's cost) per case. They are drawn by the plotting
room (:func:`freefloat.plotting.heatmap.plot_heatmap`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from freefloat._core.errors import ConfigError
from freefloat.sweep.spec import Sweep

HEATMAPS = {
    "base_rotation": ("heatmap_base_rotation.png", "|base rotation at tf| (rad)", abs),
    "J3": ("heatmap_J3.png", "J3 (base disturbance term)", lambda v: v),
}
"""Quantity -> (file name, colour bar label, transform)."""


def heatmap_axes(sweep: Sweep, axes: Sequence[str] | None = None) -> tuple[str, str] | None:
    """The two columns to draw against: ``axes`` checked, or the sweep's two numeric axes.

    Returns None when ``axes`` is not given and the sweep does not have exactly two numeric
    columns that vary.

    Raises
    ------
    ConfigError
        If ``axes`` is not two numeric axis columns of the sweep.
    """
    numeric = sweep.numeric_columns()
    if axes is None:
        return (numeric[0], numeric[1]) if len(numeric) == 2 else None
    chosen = list(axes)
    if len(chosen) != 2 or any(c not in numeric for c in chosen) or chosen[0] == chosen[1]:
        raise ConfigError(
            f"--heatmap: expected two different numeric axis columns of {sweep.path} "
            f"(one of {numeric or 'none'}), got {','.join(chosen)!r}. "
            'Fix: e.g. --heatmap "task.qf[0],task.qf[1]".'
        )
    return chosen[0], chosen[1]


def write_heatmaps(
    directory: str | Path, rows: Sequence[Mapping[str, Any]], axes: tuple[str, str], title: str = ""
) -> dict[str, Path]:
    """Draw one heat map per quantity of :data:`HEATMAPS`; return the files by quantity."""
    from freefloat.plotting.heatmap import plot_heatmap

    x_column, y_column = axes
    files = {}
    for quantity, (name, label, transform) in HEATMAPS.items():
        values = [
            transform(r[quantity])
            if r.get("status") == "solved" and isinstance(r.get(quantity), int | float)
            else math.nan
            for r in rows
        ]
        files[quantity] = plot_heatmap(
            [float(r[x_column]) for r in rows],
            [float(r[y_column]) for r in rows],
            values,
            Path(directory) / name,
            # Column and file names are data, not mathtext (a sweep file may be "a$b$.toml"):
            # plot_heatmap draws its texts literally.
            xlabel=x_column,
            ylabel=y_column,
            label=label,
            title=title or None,
        )
    return files


__all__ = ["HEATMAPS", "heatmap_axes", "write_heatmaps"]
