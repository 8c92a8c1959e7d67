"""Figures and animations of planning results: the only room that imports matplotlib.

matplotlib is imported inside the drawing functions only, with the Agg canvas and
:class:`matplotlib.figure.Figure` objects (no ``pyplot`` state), so importing this room is cheap
and safe on a machine without a display.

* :mod:`~freefloat.plotting.trajectory`: joint angles and rates with the nodes marked, per-node
  errors against a simulation, torques, base attitude (the seed paper's Figs 3-6), and
  :func:`figures` to write them all.
* :mod:`~freefloat.plotting.animation`: :func:`animate`, a GIF of the robot and its base.
* :mod:`~freefloat.plotting.mesh_history`: :func:`plot_mesh_history` (interval boundaries
  and degrees per mesh iteration) and :func:`plot_interval_errors` (estimated error per interval).
* :func:`prepare`: import matplotlib and load its font ahead of drawing (before a fork).

The figures have no layout engine (the margins are measured once, see
:func:`~freefloat.plotting._style.arrange`), no mathtext (unicode symbols instead) and are written
as RGB PNG by Pillow: about a third of the time constrained layout and ``savefig`` took.
"""

from freefloat.plotting._style import prepare
from freefloat.plotting.animation import animate
from freefloat.plotting.mesh_history import plot_interval_errors, plot_mesh_history
from freefloat.plotting.trajectory import (
    FIGURE_FILES,
    figures,
    plot_angle_errors,
    plot_base_attitude,
    plot_joint_angles,
    plot_joint_rates,
    plot_rate_errors,
    plot_torques,
)

__all__ = [
    "FIGURE_FILES",
    "animate",
    "figures",
    "plot_angle_errors",
    "plot_base_attitude",
    "plot_interval_errors",
    "plot_joint_angles",
    "plot_joint_rates",
    "plot_mesh_history",
    "plot_rate_errors",
    "plot_torques",
    "prepare",
]
