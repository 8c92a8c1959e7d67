"""Shared plumbing of the trajectory figures and the animation: one look, one way to save.

matplotlib is imported inside the functions only (``import freefloat.plotting`` stays cheap and
never touches matplotlib's global state): figures are :class:`matplotlib.figure.Figure` objects
drawn by the Agg canvas, never ``pyplot`` figures, so nothing leaks between calls or threads.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat._solve import Result
from freefloat.io.atomic import atomic_open
from freefloat.solution import PhaseSolution, Solution
from freefloat.verify.base_motion import phase_of

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ResultLike = Result | Solution | PhaseSolution
"""What the plotting functions accept as "a result": its first (or only) phase is drawn."""

# The tab10 colours, one per joint; methods differ by marker and line style instead, so that
# "joint 1, hp-RPM" and "joint 1, GPM" share a colour and the eye pairs them.
COLORS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
MARKERS = ("o", "s", "^", "D", "v", "P", "X")
LINESTYLES = ("-", "--", "-.", ":")

DPI = 110
FIGSIZE = (8.0, 4.6)


def plain_text(text: object) -> str:
    """``text`` as matplotlib draws it literally: never parsed as mathtext, never hidden.

    Joint, robot and method names are data (a URDF may name a joint ``a$b`` or ``$\\x$``), but
    matplotlib parses any string holding two unescaped ``$`` as mathtext: ``$\\x$`` then fails
    when the figure is drawn (ValueError: Unknown symbol) and ``j_1$, j_2$`` renders a subscript.
    ``\\$`` is a literal dollar sign to matplotlib, so every ``$`` is escaped; the rest of the
    mathtext specials (``_ ^ \\ { }``) mean nothing outside ``$...$``. A legend also skips
    labels that start with ``_``; a zero-width space in front keeps them.
    """
    escaped = str(text).replace("$", r"\$")
    return "\u200b" + escaped if escaped.startswith("_") else escaped


def color(i: int) -> str:
    """Colour of joint (or series) ``i``."""
    return COLORS[i % len(COLORS)]


def method_style(m: int) -> dict[str, Any]:
    """Marker and line style of method ``m`` (0: the main result)."""
    return {"marker": MARKERS[m % len(MARKERS)], "linestyle": LINESTYLES[m % len(LINESTYLES)]}


def default_label(result: object) -> str:
    """Legend label of a result: its transcription scheme (``Radau`` or ``Gauss``)."""
    scheme = getattr(phase_of(result), "scheme", None)
    kind = getattr(scheme, "kind", "")
    return {"radau": "Radau (LGR)", "gauss": "Gauss (LG)"}.get(kind, "solution")


def series(
    result: object, label: str | None, compare: Mapping[str, object] | None
) -> list[tuple[str, Any]]:
    """``[(label, result), ...]``: the main result first, then the ones to compare with."""
    items: list[tuple[str, Any]] = [(label or default_label(result), result)]
    if compare is not None:
        if not isinstance(compare, Mapping):
            raise ProblemDefinitionError(
                describe(
                    "compare",
                    "a mapping {method name: result}",
                    type(compare).__name__,
                    'e.g. compare={"GPM": gpm_result}.',
                )
            )
        items += [(str(name), other) for name, other in compare.items()]
    return items


def new_figure(rows: int = 1, height: float | None = None) -> tuple[Figure, list]:
    """A figure of ``rows`` stacked axes sharing the time axis, with the house style."""
    from matplotlib.figure import Figure

    fig = Figure(
        figsize=(FIGSIZE[0], height or (FIGSIZE[1] if rows == 1 else 2.6 * rows + 0.6)),
        dpi=DPI,
        layout="constrained",
    )
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0].tolist()
    for ax in axes:
        ax.grid(True, which="major", alpha=0.3)
        ax.tick_params(labelsize=9)
    return fig, axes


def save_png(fig: Figure, path: str | os.PathLike) -> Path:
    """Render ``fig`` with the Agg canvas and write it to ``path`` atomically, as PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    target = Path(path)
    with atomic_open(target, "wb") as handle:
        fig.savefig(handle, format="png", dpi=DPI)
    return target


def joint_unit(task: Any, j: int, rate: bool = False) -> str:
    """Unit of joint ``j``'s position (rad or m) or rate (rad/s or m/s)."""
    kind = task.robot.tree.joints[j].kind
    base = "m" if kind == "prismatic" else "rad"
    return f"{base}/s" if rate else base


def common_unit(task: Any, rate: bool = False) -> str:
    """The unit shared by all joints, or ``rad or m`` (``rad/s or m/s``) for a mixed robot."""
    units = {joint_unit(task, j, rate) for j in range(task.n_joints)}
    if len(units) == 1:
        return units.pop()
    return "rad/s or m/s" if rate else "rad or m"
