"""Many plans at once: sweeps of a base config over axes of config keys, run on Dask.

A sweep file names a base config and axes (grid or random samples); every case gets its own
results directory and a row in one table (``sweep.csv``, ``sweep.parquet``). Cases run on a
local Dask cluster of process workers by default, in process with ``workers=1``, or on any
running Dask cluster given its scheduler address. See ``docs/sweeps.md``.

* :mod:`~freefloat.sweep.spec`: the sweep file -> :class:`Sweep` and its :class:`Case` list;
* :mod:`~freefloat.sweep.worker`: :func:`run_case`, what a worker does for one case;
* :mod:`~freefloat.sweep.runner`: :func:`run_sweep`, submission, gathering, resume;
* :mod:`~freefloat.sweep.table`: the table files;
* :mod:`~freefloat.sweep.figures`: heat maps over two numeric axes.

Example
-------
>>> from freefloat.sweep import load_sweep, run_sweep          # doctest: +SKIP
>>> result = run_sweep(load_sweep("examples/sweep_seed_targets.toml"), "out/x")  # doctest: +SKIP
>>> result.rows[0]["base_rotation"]                             # doctest: +SKIP
"""

from freefloat.sweep.figures import heatmap_axes, write_heatmaps
from freefloat.sweep.runner import SweepResult, default_workers, output_directory, run_sweep
from freefloat.sweep.spec import Axis, Case, Sweep, case_id, load_sweep, parse_sweep
from freefloat.sweep.table import write_table
from freefloat.sweep.worker import RESULT_COLUMNS, run_case, worker_stats

__all__ = [
    "RESULT_COLUMNS",
    "Axis",
    "Case",
    "Sweep",
    "SweepResult",
    "case_id",
    "default_workers",
    "heatmap_axes",
    "load_sweep",
    "output_directory",
    "parse_sweep",
    "run_case",
    "run_sweep",
    "worker_stats",
    "write_heatmaps",
    "write_table",
]
