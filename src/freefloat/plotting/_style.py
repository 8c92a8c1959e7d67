"""Shared plumbing of the trajectory figures and the animation: one look, one way to save.

matplotlib is imported inside the functions only (``import freefloat.plotting`` stays cheap and
never touches matplotlib's global state): figures are :class:`matplotlib.figure.Figure` objects
drawn by the Agg canvas, never ``pyplot`` figures, so nothing leaks between calls or threads.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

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
PNG_COMPRESSION = 3
"""zlib level of the PNG files: 3 writes them in half the time of Pillow's default 6, a few
per cent larger (the figures are flat colours and antialiased lines)."""

# Margins of the figures, in inches, for the fonts set here (ticks 9 pt, labels 10 pt, titles
# 10 pt, legend 8 pt). The figures have no layout engine: constrained layout measures every text
# of a figure twice more before it is drawn, which was half of the time to write one. What it
# would adapt to is measured once instead: the legend's height and the width of the y tick
# labels (see :func:`arrange`).
_PAD = 0.08  # between the figure edge and anything in it
_TITLE_LINE = 10 * 1.25 / 72  # one line of a 10 pt title
_TITLE_GAP = 6 / 72  # the axes title's pad
_XAXIS = (3.5 + 3.5 + 9 * 1.1 + 4 + 10 * 1.1) / 72  # ticks, tick labels, label pad, label
_LEGEND_GAP = 0.03


def plain_text(text: object) -> str:
    """``text`` as matplotlib draws it literally: never parsed as mathtext, never hidden.

    Joint, robot and method names are data (a URDF may name a joint ``a$b`` or ``$\\x$``), but
    matplotlib parses any string holding two unescaped ``$`` as mathtext: ``$\\x$`` then fails
    when the figure is drawn (ValueError: Unknown symbol) and ``j_1$, j_2$`` renders a subscript.
    ``\\$`` is a literal dollar sign to matplotlib, so every ``$`` is escaped; the rest of the
    mathtext specials (``_ ^ \\ { }``) mean nothing outside ``$...$``. A legend also skips
    labels that start with ``_``; a zero-width space in front keeps them. Apply it once, to the
    raw name: a name may itself hold ``\\$`` (drawn as written only when its dollar is escaped
    again), so an already escaped text cannot be told from a raw one.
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


def prepare() -> None:
    """Import matplotlib's figure and Agg canvas and load the font, as drawing first would.

    For a process about to fork helpers (:func:`freefloat.outputs.in_two`): they inherit it
    all instead of each doing it again (a third of a second of imports, and the font file).
    """
    from matplotlib import font_manager
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
    from matplotlib.figure import Figure  # noqa: F401

    font_manager.get_font(font_manager.findfont(font_manager.FontProperties()))


def new_figure(rows: int = 1, height: float | None = None) -> tuple[Figure, list]:
    """A figure of ``rows`` stacked axes sharing the time axis, with the house style.

    The figure has an Agg canvas and no layout engine: place its axes with :func:`arrange`
    once everything is drawn on them. A one-axes figure of the standard size is the last one
    :func:`save_png` wrote on this thread, emptied, when there is one (see :func:`_recycle`).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if rows == 1 and height is None:
        spare = getattr(_SPARE, "figure", None)
        _SPARE.figure = None
        if spare is not None:
            return spare, [spare.axes[0]]
    fig = Figure(
        figsize=(FIGSIZE[0], height or (FIGSIZE[1] if rows == 1 else 2.6 * rows + 0.6)), dpi=DPI
    )
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0].tolist()
    for ax in axes:
        ax.grid(True, which="major", alpha=0.3)
        ax.tick_params(labelsize=9)
    fig._freefloat_standard = rows == 1 and height is None  # type: ignore[attr-defined]
    return fig, axes


# The figure save_png last wrote, per thread, for new_figure to draw the next one on: a new
# axes makes its ticks (a dozen artists each) again, a fifth of the time of a figure.
_SPARE = threading.local()


def _recycle(fig: Figure) -> None:
    """Empty a written standard figure and keep it for :func:`new_figure`.

    Everything a trajectory figure adds is taken off again: its artists, legends, titles,
    labels, scale and limits; the axes, their ticks and the house style stay. A figure with
    another axes (a colour bar) is not kept.
    """
    if not getattr(fig, "_freefloat_standard", False) or len(fig.axes) != 1:
        return
    (ax,) = fig.axes
    for below in list(fig.legends):
        below.remove()
    for text in list(fig.texts):
        text.remove()
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    for artist in [*ax.lines, *ax.collections, *ax.patches, *ax.texts, *ax.images]:
        artist.remove()
    for where in ("left", "center", "right"):
        ax.set_title("", loc=where)
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.set_xscale("linear")
    ax.set_yscale("linear")
    ax.relim()
    ax.set_autoscale_on(True)
    ax.autoscale_view()
    _SPARE.figure = fig


def arrange(fig: Figure, axes: list, *, legend: bool = True, right: float = 0.0) -> None:
    """Place ``axes`` (stacked, sharing x) in ``fig``, with the legend of the first below them.

    The legend gathers the labelled artists of every axes, in rows of four, centred under the
    axes. The left margin fits the widest y tick labels and label (measured), the top one the
    first axes' title (its lines counted), the bottom one the x axis (fixed: one line of tick
    labels and a label) and the legend (measured).
    ``right`` reserves that many inches on the right (a colour bar, see :func:`colorbar`).
    """
    width, height = fig.get_size_inches()
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]
    bottom = _PAD + _XAXIS
    if legend:
        handles, labels = [], []
        for ax in axes:
            h, lab = ax.get_legend_handles_labels()
            handles += h
            labels += lab
        if labels:
            box = fig.legend(
                handles,
                labels,
                loc="lower center",
                bbox_to_anchor=(0.5, _PAD / height),
                ncols=min(4, len(labels)),
                fontsize=8,
                borderaxespad=0.0,
            )
            bottom += box.get_window_extent(renderer).height / fig.dpi + _LEGEND_GAP
    title = axes[0].get_title()
    lines = title.count("\n") + 1 if title else 0
    top = _PAD + lines * _TITLE_LINE + (_TITLE_GAP if lines else 0.0)
    fig.subplots_adjust(
        left=(_PAD + max(_y_inset(ax, renderer) for ax in axes)) / width,
        right=1 - (_PAD + right + 0.12) / width,
        bottom=bottom / height,
        top=1 - top / height,
        hspace=0.12,
    )


def _y_inset(ax: Any, renderer: Any) -> float:
    """Inches from the left edge of ``ax`` to where its y tick labels and label end.

    From the labels the locator and formatter give for the current limits, measured with the
    renderer (whose text sizes the draw then reuses), instead of ``get_tightbbox``, which makes
    and lays out every tick once more before the draw does.
    """
    from matplotlib.font_manager import FontProperties

    axis = ax.yaxis
    params = axis.get_tick_params()
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * (high - low)
    locations = [v for v in axis.get_major_locator()() if low - slack <= v <= high + slack]
    labels = axis.get_major_formatter().format_ticks(locations)
    font = FontProperties(size=params.get("labelsize", 9))
    widest = max(
        (renderer.get_text_width_height_descent(t, font, ismath=False)[0] for t in labels if t),
        default=0.0,
    )
    points = params.get("length", 3.5) + params.get("pad", 3.5) + widest * 72 / renderer.dpi
    if axis.label.get_text():
        points += axis.labelpad + axis.label.get_size() * 1.2
    return points / 72


def colorbar(fig: Figure, ax: Any, mappable: Any, label: str) -> Any:
    """A colour bar right of ``ax``, in the space :func:`arrange` reserved with ``right=1.0``."""
    width = fig.get_size_inches()[0]
    box = ax.get_position()
    cax = fig.add_axes((box.x1 + 0.25 / width, box.y0, 0.15 / width, box.height))
    bar = fig.colorbar(mappable, cax=cax, label=label)
    cax.tick_params(labelsize=9)
    return bar


_SUPERSCRIPT = str.maketrans(
    "-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079"
)


def power_of_ten(value: float, _position: object = None) -> str:
    """``1e-05`` as ``10⁻⁵``, ``2e-05`` as ``2×10⁻⁵``: a log axis's tick label in plain text."""
    if not (math.isfinite(value) and value > 0):
        return ""
    exponent = math.floor(math.log10(value) + 1e-9)
    mantissa = round(value / 10.0**exponent, 6)
    power = "10" + str(exponent).translate(_SUPERSCRIPT)
    return power if mantissa == 1 else f"{mantissa:g}\u00d7{power}"


def log_y(ax: Any) -> None:
    """Make ``ax``'s y axis logarithmic, labelled in plain text, after its data are drawn.

    matplotlib's own log labels are mathtext (``$10^{-5}$``): the first one builds the mathtext
    parser, a tenth of a second, and its minor ticks are dozens of tick objects more. Here the
    major ticks are the decades (and 2 and 5 times them when the data span less than two),
    with unicode superscripts, and there are no minor ticks.
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    ax.set_yscale("log")
    low, high = ax.get_ylim()
    decades = math.log10(high / low) if 0 < low < high else 0.0
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0,) if decades >= 2 else (1, 2, 5)))
    ax.yaxis.set_major_formatter(FuncFormatter(power_of_ten))
    ax.yaxis.set_minor_locator(NullLocator())


def save_png(fig: Figure, path: str | os.PathLike) -> Path:
    """Render ``fig`` with the Agg canvas and write it to ``path`` atomically, as PNG.

    Drawn once and written as RGB by Pillow (:data:`PNG_COMPRESSION`): ``savefig`` would
    draw a figure with a layout engine twice and write RGBA at zlib level 6, a third of the
    time to draw.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    pixels = np.asarray(canvas.buffer_rgba())
    image = Image.frombuffer("RGBA", canvas.get_width_height(), pixels, "raw", "RGBA", 0, 1)
    target = Path(path)
    with atomic_open(target, "wb") as handle:
        image.convert("RGB").save(
            handle, format="PNG", compress_level=PNG_COMPRESSION, dpi=(fig.dpi, fig.dpi)
        )
    _recycle(fig)
    return target


def joint_unit(task: Any, j: int, rate: bool = False) -> str:
    """Unit of joint ``j``'s position (rad or m) or rate (rad/s or m/s)."""
    kind = task.robot.joints[j].kind
    base = "m" if kind == "prismatic" else "rad"
    return f"{base}/s" if rate else base


def common_unit(task: Any, rate: bool = False) -> str:
    """The unit shared by all joints, or ``rad or m`` (``rad/s or m/s``) for a mixed robot."""
    units = {joint_unit(task, j, rate) for j in range(task.n_joints)}
    if len(units) == 1:
        return units.pop()
    return "rad/s or m/s" if rate else "rad or m"
