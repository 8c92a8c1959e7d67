"""``freefloat sweep SWEEP.toml``: the command line's sweep sub-command.

The argument parser lives in :mod:`freefloat.cli` with the other sub-commands; this module runs
the parsed arguments. Exit codes as for ``freefloat solve``: 0 when every case solved, 1 when one
did not, 2 for a usage or sweep file error, 130 when interrupted (the finished cases are kept;
run the same command again to go on).
"""

from __future__ import annotations

import sys
from argparse import Namespace

from freefloat._core.errors import ConfigError

EXIT_SOLVED, EXIT_NOT_SOLVED = 0, 1


def run_command(args: Namespace) -> int:
    """Run ``freefloat sweep`` with parsed ``args``; return the exit code."""
    from freefloat.sweep.figures import heatmap_axes, write_heatmaps
    from freefloat.sweep.runner import output_directory, run_sweep, scheduler_address
    from freefloat.sweep.spec import load_sweep

    if args.scheduler is not None:
        # Before the sweep file is read and the output directory made: a typo in the address
        # would otherwise surface only after the connection attempt times out.
        scheduler_address(args.scheduler)
    if args.scheduler and args.workers is not None:
        raise ConfigError(
            "--workers: the cluster at --scheduler has its own workers. "
            "Fix: drop --workers, or drop --scheduler to run locally."
        )
    sweep = load_sweep(args.sweep)
    requested = None
    if args.heatmap not in (None, "auto"):
        requested = [c.strip() for c in args.heatmap.split(",")]
    axes = heatmap_axes(sweep, requested)  # checked before any case runs
    if args.heatmap == "auto" and axes is None:
        raise ConfigError(
            f"--heatmap: {sweep.path} has numeric axis columns {sweep.numeric_columns()}, "
            'not exactly two. Fix: name two, e.g. --heatmap "task.qf[0],task.qf[1]".'
        )
    out = output_directory(sweep, args.out)
    from freefloat.sweep.runner import default_workers

    workers = min(args.workers or default_workers(), max(len(sweep.cases), 1))
    where = (
        f"the cluster at {args.scheduler}"
        if args.scheduler
        else "in process"
        if workers == 1
        else f"a local cluster of {workers} worker processes"
    )
    if not args.quiet:
        extra = f", {sweep.duplicates} duplicate(s) dropped" if sweep.duplicates else ""
        print(f"sweep {sweep.path}: {len(sweep.cases)} cases ({sweep.mode}{extra}), {where}")
    result = run_sweep(
        sweep,
        out,
        workers=args.workers,
        client=args.scheduler,
        figures=True if args.figures else None,
        retry_failed=args.retry_failed,
        limit=args.max_cases,
        force=args.force,
        progress=not args.quiet,
    )
    files = dict(result.files)
    if axes is not None and result.rows:
        files.update(write_heatmaps(result.directory, result.rows, axes, title=sweep.path.name))
    solved = sum(r.get("status") == "solved" for r in result.rows)
    left = len(sweep.cases) - len(result.rows)
    print(
        f"{len(result.rows)}/{len(sweep.cases)} cases: {solved} solved, "
        f"{len(result.rows) - solved} not solved; {len(result.computed)} run now, "
        f"{len(result.skipped)} done before" + (f"; {left} left to run" if left else "")
    )
    for row in result.failed[:10]:
        print(f"  case {row['case']} ({row['status']}): {row.get('error') or ''}"[:200])
    if len(result.failed) > 10:
        print(f"  ... and {len(result.failed) - 10} more (see the error column)")
    for name, path in files.items():
        print(f"{name:15s} {path}")
    sys.stdout.flush()
    return EXIT_SOLVED if result.success else EXIT_NOT_SOLVED


__all__ = ["run_command"]
