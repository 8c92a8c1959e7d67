"""A heat map of one quantity over two parameters (e.g. base disturbance over a target grid).

Drawn with :class:`matplotlib.figure.Figure` and the Agg canvas, imported inside the function,
like the rest of the plotting room. Points on a full grid are drawn as cells with their value
written in; scattered points (random samples) as coloured dots. Missing values (NaN: a case that
failed) are left grey and crossed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.plotting._style import DPI, plain_text, save_png


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges halfway between sorted centres, half a step beyond the ends."""
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate(
        [
            [centres[0] - (middle[0] - centres[0])],
            middle,
            [centres[-1] + (centres[-1] - middle[-1])],
        ]
    )


def plot_heatmap(
    x: Sequence[float],
    y: Sequence[float],
    values: Sequence[float],
    path: str | os.PathLike,
    *,
    xlabel: str = "x",
    ylabel: str = "y",
    label: str = "value",
    title: str | None = None,
    cmap: str = "viridis",
    unit: str | None = None,
    xunit: str | None = None,
    yunit: str | None = None,
) -> Path:
    """Draw ``values`` at the points ``(x, y)`` and write a PNG to ``path`` (atomically).

    Parameters
    ----------
    x, y, values : sequence of float, shape (n,)
        One entry per point; NaN in ``values`` marks a missing result.
    path : str or PathLike
        The PNG file.
    xlabel, ylabel, label : str
        Axis labels and the colour bar's label (drawn literally: ``$`` and ``_`` are not
        mathtext here).
    title : str, optional
    cmap : str
        A matplotlib colormap name.
    unit, xunit, yunit : str, optional
        Units of the values and of the two axes, written after their labels as ``label
        (unit)``; the value unit also follows the largest and smallest value in the title.
        Give them unless the labels carry the units already.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ProblemDefinitionError
        If the sequences differ in length, are empty, or ``x``/``y`` are not finite.
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    xs, ys, vs = (np.asarray(a, dtype=float).ravel() for a in (x, y, values))
    if not (len(xs) == len(ys) == len(vs)) or len(xs) == 0:
        raise ProblemDefinitionError(
            describe(
                "plot_heatmap: x, y, values",
                "three non-empty sequences of one length",
                f"lengths {len(xs)}, {len(ys)}, {len(vs)}",
                "pass one x, y and value per point.",
            )
        )
    if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
        raise ProblemDefinitionError(
            describe("plot_heatmap: x, y", "finite coordinates", "NaN or inf", "drop those points.")
        )

    def with_unit(text: str, of: str | None) -> str:
        return plain_text(text) + (f" ({plain_text(of)})" if of else "")

    fig = Figure(figsize=(6.4, 5.0), dpi=DPI, layout="constrained")
    ax = fig.subplots()
    finite = vs[np.isfinite(vs)]
    low, high = (finite.min(), finite.max()) if finite.size else (0.0, 1.0)
    norm = Normalize(vmin=low, vmax=high if high > low else low + 1.0)
    colours = colormaps[cmap]
    ux, uy = np.unique(xs), np.unique(ys)
    pairs = {(a, b) for a, b in zip(xs, ys, strict=True)}
    if len(pairs) == len(xs) == len(ux) * len(uy):
        grid = np.full((len(uy), len(ux)), np.nan)
        for a, b, v in zip(xs, ys, vs, strict=True):
            grid[np.searchsorted(uy, b), np.searchsorted(ux, a)] = v
        ex, ey = _edges(ux), _edges(uy)
        ax.set_facecolor("#d0d0d0")
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(grid), cmap=colours, norm=norm)
        for i, b in enumerate(uy):
            for j, a in enumerate(ux):
                v = grid[i, j]
                if np.isfinite(v):
                    shade = colours(norm(v))
                    dark = 0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2] < 0.5
                    ax.text(
                        a,
                        b,
                        f"{v:.3g}",
                        ha="center",
                        va="center",
                        fontsize=8,
                        color="white" if dark else "black",
                    )
                else:
                    ax.text(a, b, "×\nfailed", ha="center", va="center", fontsize=8)
        ax.set_xticks(ux, [f"{v:.3g}" for v in ux])
        ax.set_yticks(uy, [f"{v:.3g}" for v in uy])
        ax.set_xlim(ex[0], ex[-1])
        ax.set_ylim(ey[0], ey[-1])
        fig.colorbar(mesh, ax=ax, label=with_unit(label, unit))
    else:
        ok = np.isfinite(vs)
        dots = ax.scatter(xs[ok], ys[ok], c=vs[ok], cmap=colours, norm=norm, s=40)
        if (~ok).any():
            ax.scatter(xs[~ok], ys[~ok], marker="x", color="#606060", s=40, label="failed")
            ax.legend(fontsize=8, loc="best")
        ax.grid(True, alpha=0.3)
        fig.colorbar(dots, ax=ax, label=with_unit(label, unit))
    ax.set_xlabel(with_unit(xlabel, xunit))
    ax.set_ylabel(with_unit(ylabel, yunit))
    span = ""
    if finite.size and unit:
        span = f"values {finite.min():.3g} to {finite.max():.3g} {plain_text(unit)}"
    heading = "\n".join(t for t in (plain_text(title) if title else "", span) if t)
    if heading:
        ax.set_title(heading, fontsize=10)
    return save_png(fig, path)


__all__ = ["plot_heatmap"]
