"""The complete results directory of a run: data files, figures, animation and report.

This room sits above ``plotting`` and ``io``: the data files and the HTML report are written by
:mod:`freefloat.io`, the figures by :mod:`freefloat.plotting`; this module puts them together.
The command line and sweeps call :func:`write_results`, which writes the whole directory beside
its place and swaps it in (:mod:`freefloat.io.rundir`: one run per directory); :func:`write_run`
writes into a directory being assembled (``freefloat compare`` puts several runs in one).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from freefloat.io.atomic import write_text
from freefloat.io.report import write_report
from freefloat.io.results import write_data
from freefloat.io.run import Run
from freefloat.io.rundir import results_directory


def write_results(
    directory: str | Path,
    run: Run,
    *,
    force: bool = False,
    figures: bool = True,
    animation: bool = True,
    comparison: Mapping[str, Run] | None = None,
    table: list[dict[str, Any]] | None = None,
    what: str = "--out",
) -> dict[str, Path]:
    """Write the results directory of ``run`` as a whole; return the files written, by name.

    The files are written into a staging directory beside ``directory``, which then replaces
    it (:func:`freefloat.io.rundir.results_directory`): a failure or an interruption while
    writing leaves what was there before.

    Parameters
    ----------
    directory : str or Path
        Created if needed; one that holds a previous run's results needs ``force``.
    run : Run
        What :func:`freefloat.io.run.run_config` returned.
    force : bool
        Replace a previous run's results.
    figures, animation : bool
        Draw the PNG figures and the GIF.
    comparison : mapping of str to Run, optional
        Other methods' runs, overlaid on the figures (the paper's Figs 3-6 compare two).
    table : list of dict, optional
        The comparison table, shown in the report.
    what : str
        How error messages name the directory.
    """
    with results_directory(directory, force=force, what=what) as staging:
        files = write_run(
            staging,
            run,
            figures=figures,
            animation=animation,
            comparison=comparison,
            table=table,
        )
    final = Path(directory).resolve()
    return {name: final / path.relative_to(staging) for name, path in files.items()}


def write_run(
    path: Path,
    run: Run,
    *,
    figures: bool = True,
    animation: bool = True,
    comparison: Mapping[str, Run] | None = None,
    table: list[dict[str, Any]] | None = None,
) -> dict[str, Path]:
    """Write the config, data files, figures and report of ``run`` into the directory ``path``.

    ``config.toml`` is the text the run's config was parsed from (not the file as it is now on
    disk, which may have changed since).
    """
    path.mkdir(parents=True, exist_ok=True)
    files = {"config": write_text(path / "config.toml", run.config.text)}
    files.update(write_data(path, run))
    figure_files: dict[str, Path] = {}
    gif: Path | None = None
    if figures and run.result.solution is not None:
        from freefloat.plotting import animate
        from freefloat.plotting import figures as draw_figures
        from freefloat.plotting.mesh_history import plot_mesh_history

        compare: dict[str, Any] | None = None
        if comparison:
            # Pass each method's own simulation along, so it is not simulated again.
            compare = {
                name: other.result if other.simulation is None else (other.result, other.simulation)
                for name, other in comparison.items()
                if other is not run
            }
        figure_files = dict(
            draw_figures(
                run.result,
                run.task,
                run.simulation,
                path,
                tolerance=run.config.method.tolerance,
                compare=compare,
                label=run.method,
            )
        )
        figure_files["mesh_history"] = plot_mesh_history(run.result, path / "mesh_history.png")
        if animation:
            gif = Path(animate(run.result, run.task, path / "animation.gif"))
            files["animation"] = gif
    files.update(figure_files)
    files["report"] = write_report(
        path,
        json.loads((path / "summary.json").read_text(encoding="utf-8")),
        figure_files,
        animation=gif,
        tables={"Comparison of methods": table} if table else None,
        title=f"freefloat: {run.robot.name}, {run.method}",
    )
    return files
