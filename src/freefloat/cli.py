"""The ``freefloat`` command line.

Exit codes: 0 solved to tolerance; 1 solved but not to tolerance, infeasible or failed;
2 a usage or configuration error; 130 interrupted (Ctrl-C), 143 interrupted by SIGTERM (a run
interrupted while solving still writes its results directory, status "interrupted").
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

from freefloat._core.errors import FreefloatError

EXIT_SOLVED, EXIT_NOT_SOLVED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_TERMINATED = 143  # 128 + SIGTERM, what a shell reports for a command that SIGTERM ended


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="freefloat",
        description="Optimal trajectories for free-floating space robots "
        "(hp-adaptive Radau pseudospectral collocation).",
    )
    from freefloat._version import __version__

    parser.add_argument("--version", action="version", version=f"freefloat {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    solve = commands.add_parser("solve", help="solve a config file and write a results directory")
    solve.add_argument("config", help="TOML config file (see examples/)")
    solve.add_argument("--method", help="named method: hp-radau, ph-radau, gpm, p-radau, h-radau")
    solve.add_argument("--tol", type=float, help="mesh tolerance (overrides method.tolerance)")
    solve.add_argument("--out", help="results directory (default: output.directory or out/NAME)")
    solve.add_argument("--force", action="store_true", help="overwrite a non-empty directory")
    solve.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    solve.add_argument("--no-animation", action="store_true", help="skip the GIF animation")
    solve.add_argument("--quiet", action="store_true", help="no progress lines")

    compare = commands.add_parser(
        "compare", help="solve with several methods from the same initial mesh (paper Table 3)"
    )
    compare.add_argument("config", help="TOML config file")
    compare.add_argument(
        "--methods", default="hp-radau,gpm", help="comma-separated named methods (hp-radau,gpm)"
    )
    compare.add_argument("--tol", type=float, help="mesh tolerance for every method")
    compare.add_argument("--out", help="results directory")
    compare.add_argument("--force", action="store_true", help="overwrite a non-empty directory")
    compare.add_argument("--no-figures", action="store_true", help="skip figures and animation")
    compare.add_argument("--quiet", action="store_true", help="no progress lines")

    verify = commands.add_parser("verify", help="re-simulate a results directory")
    verify.add_argument("directory", help="a directory written by `freefloat solve`")

    commands.add_parser("robots", help="list the library robots")

    sweep = commands.add_parser(
        "sweep", help="solve many cases of a base config (grid or random axes) on Dask"
    )
    sweep.add_argument("sweep", help="TOML sweep file (see examples/sweep_*.toml)")
    sweep.add_argument(
        "--scheduler", help="address of a running Dask scheduler (default: a local cluster)"
    )
    sweep.add_argument(
        "--workers", type=int, help="local worker processes (default: CPUs; 1: in process)"
    )
    sweep.add_argument("--out", help="output directory (default: output.directory or out/NAME)")
    sweep.add_argument("--figures", action="store_true", help="PNG figures for every case")
    sweep.add_argument(
        "--heatmap",
        nargs="?",
        const="auto",
        metavar="X,Y",
        help="heat maps over two numeric axes (default: drawn when there are exactly two)",
    )
    sweep.add_argument(
        "--retry-failed", action="store_true", help="solve again the cases that did not solve"
    )
    sweep.add_argument(
        "--max-cases", type=int, metavar="N", help="run at most N unfinished cases (a trial run)"
    )
    sweep.add_argument(
        "--force",
        action="store_true",
        help="run into a directory that holds another sweep (its table and spec are replaced)",
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress line")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    ``--help``, ``--version`` and usage errors return argparse's code (0, 0 and 2) instead of
    raising :class:`SystemExit`, so that in-process callers always get an int.

    When standard output is closed before everything is written (``freefloat robots | head
    -1``), the rest is dropped without a message and the code is 141, what a shell reports for
    a command that SIGPIPE ended (128 + 13), as ``cat`` or ``grep`` would: a pipeline under
    ``set -o pipefail`` sees the same as with those. An OS error (a full disk, a read-only or
    missing folder, a named pipe given for a file) is one line with the reason and the fix that
    matches it, and code 2.
    """
    import os

    from freefloat.nlp.threads import limit_linear_algebra_threads

    # One BLAS thread under MUMPS: faster on collocation NLPs (see freefloat.nlp.threads).
    limit_linear_algebra_threads(1)

    def closed_output() -> int:
        # Point stdout at /dev/null: what is still buffered would otherwise fail again when
        # the interpreter flushes it on exit ("Exception ignored ... BrokenPipeError").
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
        except OSError:
            return 141
        try:
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):  # stdout is no file (captured, replaced)
            pass
        finally:
            os.close(devnull)
        return 141

    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:
        return done.code if isinstance(done.code, int) else EXIT_USAGE if done.code else 0
    except BrokenPipeError:  # --help into a closed pipe
        return closed_output()
    terminated: list[int] = []
    try:
        with _sigterm_as_interrupt(terminated):
            return _dispatch_then_compile(args)
    except KeyboardInterrupt:
        print("interrupted" + (" (SIGTERM)" if terminated else ""), file=sys.stderr)
        return EXIT_TERMINATED if terminated else EXIT_INTERRUPTED
    except FreefloatError as error:
        print(f"freefloat: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return closed_output()
    except OSError as error:  # a copy or figure on a full disk or read-only folder...
        from freefloat._core.errors import shorten
        from freefloat.io.atomic import os_error_fix, os_error_reason

        where = "freefloat" if error.filename is None else shorten(str(error.filename))
        fix = os_error_fix(error)
        print(
            f"freefloat: error: {where}: the operating system refused ({os_error_reason(error)})."
            + (f" Fix: {fix}" if fix else ""),
            file=sys.stderr,
        )
        return EXIT_USAGE


def _dispatch(args) -> int:
    if args.command == "solve":
        return _solve(args)
    if args.command == "compare":
        return _compare(args)
    if args.command == "verify":
        return _verify(args)
    if args.command == "sweep":
        return _sweep(args)
    return _robots()


@contextlib.contextmanager
def _sigterm_as_interrupt(seen: list[int]) -> Iterator[None]:
    """Let SIGTERM unwind the command like Ctrl-C (KeyboardInterrupt), recording it in ``seen``.

    By default SIGTERM ends the process at once: a half-written results directory stays behind
    and the run is lost. As a KeyboardInterrupt, a solve stops with what it has and writes it,
    a write in progress is abandoned cleanly, and the exit code is 143 (128 + 15). Only the main
    thread can own signal handlers.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)
    if previous in (None, signal.SIG_IGN):  # set outside Python, or ignored on purpose
        yield
        return

    def handler(signum, frame) -> None:
        seen.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _output_what(args, config) -> str:
    """How a refusal of the results directory names where it came from."""
    if args.out:
        return "--out"
    if config.output.get("directory"):
        return f"{config.path}:output.directory"
    return "the default results directory"


def _output_dir(args, config, suffix: str = "") -> Path:
    if args.out:
        return Path(args.out)
    if config.output.get("directory"):
        return Path(config.output["directory"])
    return Path("out") / (Path(config.path).stem + suffix)


def _progress(quiet: bool):
    if quiet:
        return None
    from freefloat._solve import _progress_line

    return lambda row: print(_progress_line(row), flush=True)


def _dispatch_then_compile(args) -> int:
    """Run the command, then start the compiles to C that ``jit = "auto"`` put off.

    On a machine with few cores a compile waits for the end of the solve
    (:data:`freefloat.transcription.derivatives.CONCURRENT_COMPILE_CORES`); here it waits until
    the results are written too, so that it slows neither the simulation nor the figures.
    """
    from freefloat.transcription.derivatives import holding_compiles, start_deferred_compiles

    with holding_compiles():
        code = _dispatch(args)
    start_deferred_compiles(detached=True)
    return code


def _solve(args) -> int:
    from freefloat.io.config import load_config
    from freefloat.io.run import run_config
    from freefloat.io.rundir import check_target
    from freefloat.outputs import figure_helper, write_results

    config = load_config(args.config).with_method(args.method, args.tol)
    out = check_target(  # refused before solving
        _output_dir(args, config), force=args.force, what=_output_what(args, config)
    )
    figures = config.output["figures"] and not args.no_figures
    # The figures' child process is forked here: after the imports, which it inherits instead
    # of repeating them, and before the solve starts anything; it imports matplotlib while
    # this process solves (see freefloat.outputs.FigureHelper).
    with figure_helper(figures) as helper:
        run = run_config(config, label=args.method, callback=_progress(args.quiet))
        write_results(
            out,
            run,
            force=args.force,
            figures=figures,
            animation=figures and config.output["animation"] and not args.no_animation,
            helper=helper,
        )
    print(run.result.summary())
    if run.simulation is not None:
        print(f"simulation      max state error {run.simulation.max_error:.3g}")
    print(f"results         {out}")
    return _exit_code([run])


def _compare(args) -> int:
    from freefloat.io.atomic import write_json, write_text
    from freefloat.io.config import METHODS, ConfigError, load_config
    from freefloat.io.run import run_config
    from freefloat.io.rundir import check_target, results_directory, write_manifest
    from freefloat.outputs import write_run

    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    if not names:
        raise ConfigError(
            f"--methods: expected comma-separated method names, got {args.methods!r}. "
            "Fix: e.g. --methods hp-radau,gpm."
        )
    for name in names:
        if name not in METHODS:
            import difflib

            close = difflib.get_close_matches(name, list(METHODS), n=1)
            hint = f" Did you mean '{close[0]}'?" if close else ""
            raise ConfigError(
                f"--methods: unknown method '{name}'.{hint} Expected some of {list(METHODS)}."
            )
    base = load_config(args.config)
    out = check_target(  # refused before solving
        _output_dir(args, base), force=args.force, what=_output_what(args, base)
    )
    runs = {}
    robot = None
    for name in names:
        config = base.with_method(name, args.tol)
        if not args.quiet:
            print(f"== {name} ({config.method.scheme}, {config.method.refiner}) ==", flush=True)
        run = run_config(config, label=name, callback=_progress(args.quiet), robot=robot)
        robot = run.robot
        runs[name] = run
    rows = [_table_row(name, run) for name, run in runs.items()]
    figures = base.output["figures"] and not args.no_figures
    # Every method's sub-directory and the overview are one run of `compare`: written together
    # beside `out` and swapped in as a whole. Each sub-directory has its own manifest, so that
    # `freefloat verify out/NAME` can check it.
    with results_directory(out, force=args.force) as staging:
        write_json(staging / "comparison.json", rows)
        write_text(staging / "comparison.md", _markdown(rows))
        for name, run in runs.items():
            write_run(staging / name, run, figures=figures, animation=False)
            write_manifest(staging / name)
        write_run(
            staging,
            runs[names[0]],
            figures=figures,
            animation=figures and base.output["animation"],
            comparison=runs,
            table=rows,
        )
    print(_markdown(rows))
    print(f"results in {out}")
    return _exit_code(list(runs.values()))


def _exit_code(runs: list) -> int:
    """0 when every run is solved to tolerance; 130 (143) when Ctrl-C (SIGTERM) interrupted one;
    else 1.

    Ctrl-C inside IPOPT does not raise KeyboardInterrupt: IPOPT stops with
    User_Requested_Stop, the driver returns status "interrupted" with the results so far.
    """
    from freefloat._core.status import Status

    interrupted = [r for r in runs if r.result.status is Status.INTERRUPTED]
    if interrupted:
        return 128 + int(interrupted[-1].signal or signal.SIGINT)
    return EXIT_SOLVED if all(r.result.success for r in runs) else EXIT_NOT_SOLVED


def _table_row(name: str, run) -> dict:
    last = run.result.history[-1] if run.result.history else None
    return {
        "method": name,
        "scheme": run.config.method.scheme,
        "refiner": run.config.method.refiner,
        "status": run.result.status.value,
        "time_s": run.result.wall_time,
        "mesh_iterations": len(run.result.history),
        "intervals": sum(len(d) for d in last.degrees) if last else 0,
        "nodes": last.n_points if last else 0,
        "max_mesh_error": last.max_error if last else None,
        "max_simulation_error": run.simulation.max_error if run.simulation else None,
        "objective": run.result.objective,
        "final_time": run.result.phase().tf if run.result.solution else None,
    }


def _markdown(rows: list[dict]) -> str:
    header = (
        "| method | status | time (s) | mesh iterations | intervals | nodes | max mesh error "
        "| max simulation error | J | tf (s) |\n|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| {r['method']} | {r['status']} | {r['time_s']:.3f} | {r['mesh_iterations']} | "
        f"{r['intervals']} | {r['nodes']} | {_g(r['max_mesh_error'])} | "
        f"{_g(r['max_simulation_error'])} | {_g(r['objective'], 10)} | {_g(r['final_time'], 8)} |"
        for r in rows
    ]
    return header + "\n".join(lines) + "\n"


def _g(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def _verify(args) -> int:
    from freefloat.io.verify_dir import verify_directory

    check = verify_directory(args.directory)
    sim = check.simulation
    print(f"re-simulated      {check.directory}" if sim else f"checked           {check.directory}")
    for problem in check.problems:
        print(f"not one run       {problem}")
    if sim is not None:
        print(f"max state error   {sim.max_error:.3g} (recorded {_g(check.recorded_error)})")
        print(f"final state error {abs(sim.final_error).max():.3g}")
    print("agrees with the recorded result" if check.agrees else "DISAGREES with the record")
    return EXIT_SOLVED if check.agrees and sim is not None and sim.success else EXIT_NOT_SOLVED


def _sweep(args) -> int:
    # Imported here, not at the top: it keeps dask out of the other sub-commands' start-up.
    from freefloat.sweep.command import run_command

    return run_command(args)


def _robots() -> int:
    import textwrap

    from freefloat import robots

    # One row per robot (its name first, for `cut` and `awk`), then where its numbers come
    # from, whole: a source cut to one line hid the half that says what was assumed.
    for name in robots.names():
        robot = robots.get(name)
        kind = "planar" if robot.planar else "spatial"
        print(f"{name:24s} {robot.n_joints:2d} joints  {kind}")
        source = robot.source or "(no source given)"
        wrapped = textwrap.wrap(source, width=96, break_on_hyphens=False, break_long_words=False)
        print("\n".join("    " + line for line in wrapped))
    return EXIT_SOLVED


def entry() -> None:
    """The ``freefloat`` program: :func:`main` in a process of its own.

    Settings that belong to a whole process are made here, not in :func:`main`, which tests
    and other programs call in theirs: the C allocator keeps freed memory for reuse
    (:mod:`freefloat.nlp.allocator`).
    """
    from freefloat.nlp.allocator import reuse_freed_memory

    reuse_freed_memory()
    raise SystemExit(main())


if __name__ == "__main__":
    entry()
