"""Capture of a tumbling target end to end: the planar and the spatial example, cold and warm.

What it measures: the whole ``freefloat solve CONFIG --no-figures --out DIR --force`` process
(interpreter start to exit) of the two capture examples (docs/capture.md), each solved as its
config says (ph-adaptive refiner, mesh tolerance 1e-6, the config default ``jit = "auto"``):

* ``planar``: the seed paper's two-link arm capturing a spinning, drifting target,
  ``examples/planar_capture.toml``;
* ``spatial``: the 7-DOF KUKA LBR iiwa 14 on its 500 kg satellite capturing a 250 kg dead
  satellite tumbling at 2.6 deg/s about a non-principal direction,
  ``examples/satellite_iiwa14_capture.toml``;

with two states of the compile cache (``FREEFLOAT_CACHE_DIR``: a folder ``cache-CASE`` under
``--cache-root``, emptied before the case): ``cold`` (empty) and ``warm`` (the same folder again,
after the cold run and after every compile it started has finished: a background compile
outlives its process, so the benchmark waits until no process names the folder and no
``.build-*`` folder is left in it, and reports how long that took).

Each run is a fresh ``python -c`` wrapper (``benchmarks/spatial.py``'s) that starts the solve, so
that ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` is this run's peak: the largest resident set of
any one process of the run that was waited for. Read from the results directory
(``summary.json``, ``mesh_history.json``): status, objective J, mesh iterations (NLPs), IPOPT
iterations (all meshes), final collocation points, the open-loop simulation error, and the
``capture`` section of ``summary.json`` (``capture_report``: the capture errors at the collocated
final state and at the end of the independent re-simulation, both against the target's numeric
motion; base rotation at capture; drift of the chaser's world momentum along the simulation). A
run over ``--timeout`` is stopped (SIGTERM, then SIGKILL) and is a row that says so.

Run: ``.venv/bin/python benchmarks/capture.py`` (both cases, cold and warm; about five minutes on
two shared cores). Options: ``--cases planar spatial``, ``--caches cold warm``, ``--timeout
SECONDS`` per run (default 900), ``--cache-root DIR`` (default ``$FREEFLOAT_CACHE_DIR`` if set,
else a temporary folder; the benchmark's own ``cache-CASE`` folders are made and removed under
it), ``--output PATH`` (default ``benchmarks/results/capture``), ``--render`` (no runs: rewrite
the ``.md`` from the ``.json``). Results:
``benchmarks/results/capture.md`` and ``.json``, written atomically.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import casadi as ca

import freefloat as ff
from freefloat.io.atomic import write_text

ROOT = Path(__file__).resolve().parent.parent
RESULTS = Path(__file__).resolve().parent / "results"
CASES = {
    "planar": ROOT / "examples" / "planar_capture.toml",
    "spatial": ROOT / "examples" / "satellite_iiwa14_capture.toml",
}
CACHES = ("cold", "warm")


def _spatial_helpers():
    """``benchmarks/spatial.py`` (the wrapper, the compile wait, the compiler's version)."""
    spec = importlib.util.spec_from_file_location(
        "_freefloat_bench_spatial", Path(__file__).with_name("spatial.py")
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


SPATIAL = _spatial_helpers()
fmt = SPATIAL.fmt


def read_results(out: Path) -> dict[str, Any]:
    """What the table reports, from a results directory (empty when the run wrote none)."""
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        history = json.loads((out / "mesh_history.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    codes = [row.get("derivative_code", "") for row in history]
    capture = summary.get("capture") or {}
    return {
        "status": summary["status"],
        "message": summary.get("message", ""),
        "objective": summary.get("objective"),
        "mesh_iterations": summary.get("mesh_iterations", len(history)),
        "ipopt_iterations": sum(row["ipopt_iterations"] for row in history),
        "points": summary.get("collocation_points"),
        "max_mesh_error": summary.get("max_mesh_error"),
        "max_simulation_error": summary.get("max_simulation_error"),
        "compile_time": sum(row.get("compile_time", 0.0) for row in history),
        "meshes_vm": codes.count("vm"),
        "meshes_tinycc": codes.count("tinycc"),
        "meshes_compiled": codes.count("compiled"),
        "solve_wall_time": summary.get("solve_wall_time_s"),
        "process_wall_time": summary.get("wall_time_s"),
        "capture": capture or None,
    }


def run_one(case: str, cache_state: str, cache: Path, scratch: Path, timeout: float) -> dict:
    """One whole-process solve of ``case`` with the compile cache ``cache``."""
    out = scratch / f"out-{case}-{cache_state}"
    command = [*SPATIAL.freefloat_command(), "solve", str(CASES[case]), "--no-figures"]
    command += ["--out", str(out), "--force"]
    env = dict(os.environ, FREEFLOAT_CACHE_DIR=str(cache))
    row: dict[str, Any] = {
        "case": case,
        "config": str(CASES[case].relative_to(ROOT)),
        "cache": cache_state,
        "libraries_before": SPATIAL.libraries(cache),
        "load_before": os.getloadavg()[0],
    }
    try:
        done = subprocess.run(
            [sys.executable, "-c", SPATIAL.WRAPPER, json.dumps(command), str(timeout)],
            capture_output=True,
            text=True,
            env=env,
            timeout=timeout + 180,
        )
        measured = json.loads(done.stdout.strip().splitlines()[-1])
    except (subprocess.TimeoutExpired, ValueError, IndexError) as error:
        measured = {"returncode": None, "timed_out": True, "wall": None, "output": str(error)}
    row.update(measured)
    row.update(read_results(out))
    if row["timed_out"]:
        row["status"] = f"timeout (> {timeout:g} s)" + (
            f", {row['status']}" if row.get("status") else ""
        )
    elif "status" not in row:
        row["status"] = f"failed (exit {row['returncode']})"
    row["libraries_after"] = SPATIAL.libraries(cache)
    shutil.rmtree(out, ignore_errors=True)
    return row


def _errors(row: dict[str, Any], where: str) -> dict[str, Any]:
    capture = row.get("capture") or {}
    return capture.get(where) or {}


def markdown(report: dict[str, Any]) -> str:
    lines = [
        "# Capture of a tumbling target end to end: planar and spatial, cold and warm",
        "",
        f"Made by `{report['command']}` ({report['started']} UTC). Every number comes from "
        "this one run on one machine.",
        "",
        f"Machine: {report['machine']}; load average (1/5/15 min) "
        f"{'/'.join(f'{v:.2f}' for v in report['load_before'])} before, "
        f"{'/'.join(f'{v:.2f}' for v in report['load_after'])} after. Python "
        f"{report['python']}, CasADi {report['casadi']}, freefloat {report['freefloat']}, "
        f"compiler: {report['compiler']}. Timeout {report['timeout']:g} s per run.",
        "",
        "Cases: `planar` = `examples/planar_capture.toml` (seed two-link arm), `spatial` = "
        "`examples/satellite_iiwa14_capture.toml` (iiwa 14 on a satellite, tumbling 250 kg "
        'target); each as its config says (ph-adaptive, mesh tolerance 1e-6, `jit = "auto"`). '
        "Cache `cold`: an empty `FREEFLOAT_CACHE_DIR`; `warm`: the same folder after the cold "
        "run and its compiles. wall: the whole `freefloat solve --no-figures` process; CPU: its "
        "user + system time and that of the processes it waited for; NLPs: mesh iterations; "
        "after exit: seconds a background compile ran on after the process ended; peak: the "
        "largest resident set of one process of the run; sim error: the open-loop "
        "simulation's max state error.",
        "",
        "| case | cache | wall s | CPU s | NLPs | IPOPT it. | points | J | capture time s | "
        "sim error | meshes vm/tcc/opt | after exit s | peak MB | status |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---|",
    ]
    for r in report["runs"]:
        capture = r.get("capture") or {}
        lines.append(
            f"| {r['case']} | {r['cache']} | {fmt(r.get('wall'), '.1f')} | "
            f"{fmt(r.get('cpu'), '.1f')} | {fmt(r.get('mesh_iterations'), 'd')} | "
            f"{fmt(r.get('ipopt_iterations'), 'd')} | {fmt(r.get('points'), 'd')} | "
            f"{fmt(r.get('objective'), '.10g')} | {fmt(capture.get('capture_time'), '.6f')} | "
            f"{fmt(r.get('max_simulation_error'), '.1e')} | "
            f"{fmt(r.get('meshes_vm'), 'd')}/{fmt(r.get('meshes_tinycc'), 'd')}/"
            f"{fmt(r.get('meshes_compiled'), 'd')} | "
            f"{fmt(r.get('compile_after_exit'), '.1f')} | {fmt(r.get('peak_mb'), '.0f')} | "
            f"{r['status']} |"
        )
    lines += [
        "",
        "meshes vm/tcc/opt: how many meshes ran their node derivatives in CasADi's virtual "
        "machine, on TinyCC's compile of them (a first run, until the optimized library "
        "exists) or on the optimized library. The planar case made no library "
        '(`jit = "auto"` compiles only '
        "node derivatives of 100,000 instructions or more), so its cold and warm rows are a "
        "repeat: a measure of the noise.",
    ]
    lines += [
        "",
        "## Capture errors (summary.json `capture`)",
        "",
        "Position (m), velocity (m/s), axis angle (rad) and angular velocity (rad/s) of the end "
        "effector against the grapple frame of the target's numeric motion at the capture "
        "time: at the collocated final state (solution) and at the end of the independent "
        "re-simulation (simulation). Base rotation at capture (rad); momentum drift: the "
        "largest change of the chaser's world momentum along the simulation (absolute; "
        "relative to |h| where the momentum is not zero).",
        "",
        "| case | cache | position sol / sim | velocity sol / sim | axis sol / sim | "
        "ang. velocity sol / sim | base rotation | momentum drift (rel.) |",
        "|---|---|---|---|---|---|---:|---|",
    ]
    for r in report["runs"]:
        sol, sim = _errors(r, "solution"), _errors(r, "simulation")
        capture = r.get("capture") or {}
        cells = [
            f"{fmt(sol.get(key), '.1e')} / {fmt(sim.get(key), '.1e')}"
            for key in ("position", "velocity", "axis", "angular_velocity")
        ]
        lines.append(
            f"| {r['case']} | {r['cache']} | {' | '.join(cells)} | "
            f"{fmt(capture.get('base_rotation'), '.3f')} | "
            f"{fmt(capture.get('momentum_drift'), '.1e')} "
            f"({fmt(capture.get('momentum_relative_drift'), '.1e')}) |"
        )
    return "\n".join(lines) + "\n"


def print_row(r: dict[str, Any]) -> None:
    sim = _errors(r, "simulation")
    print(
        f"  {r['case']:7s} {r['cache']:5s} wall {fmt(r.get('wall'), '7.1f')} s"
        f"  NLPs {fmt(r.get('mesh_iterations'), '2d')}  it {fmt(r.get('ipopt_iterations'), '4d')}"
        f"  pts {fmt(r.get('points'), '4d')}  J {fmt(r.get('objective'), '.10g')}"
        f"  sim pos {fmt(sim.get('position'), '.1e')} m"
        f"  peak {fmt(r.get('peak_mb'), '.0f')} MB  {r['status']}",
        flush=True,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--caches", nargs="+", choices=list(CACHES), default=list(CACHES))
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    parser.add_argument(
        "--cache-root",
        default=os.environ.get("FREEFLOAT_CACHE_DIR"),
        help="folder for the benchmark's cache-CASE folders (default $FREEFLOAT_CACHE_DIR, "
        "else a temporary folder)",
    )
    parser.add_argument("--output", default=str(RESULTS / "capture"))
    parser.add_argument(
        "--render",
        action="store_true",
        help="only rewrite OUTPUT.md from OUTPUT.json (no runs)",
    )
    args = parser.parse_args(argv)
    if args.render:
        out = Path(args.output)
        report = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
        write_text(out.with_suffix(".md"), markdown(report))
        return 0
    given = sys.argv[1:] if argv is None else argv
    report: dict[str, Any] = {
        "command": shlex.join(["python", "benchmarks/capture.py", *given]),
        "started": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}",
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "freefloat": ff.__version__,
        "compiler": SPATIAL.compiler_version(),
        "timeout": args.timeout,
        "cases": args.cases,
        "caches": args.caches,
        "load_before": list(os.getloadavg()),
        "runs": [],
    }
    print(f"load average {report['load_before']}, {os.cpu_count()} CPUs", flush=True)
    with tempfile.TemporaryDirectory(prefix="freefloat-capture-") as folder:
        scratch = Path(folder)
        root = Path(args.cache_root) if args.cache_root else scratch
        for case in args.cases:
            cache = root / f"cache-{case}"
            shutil.rmtree(cache, ignore_errors=True)  # this benchmark's own folder
            for cache_state in args.caches:
                row = run_one(case, cache_state, cache, scratch, args.timeout)
                # A background compile outlives the run: the next run starts once it is over.
                finished = SPATIAL.wait_for_compiles(cache, args.timeout, stop=True)
                row["compile_after_exit"] = (
                    finished["waited"] if finished["waited"] >= 0.5 else None
                )
                row["compile_after_exit_stopped"] = finished["stopped"]
                row["libraries_after_wait"] = SPATIAL.libraries(cache)
                report["runs"].append(row)
                print_row(row)
            shutil.rmtree(cache, ignore_errors=True)
    report["load_after"] = list(os.getloadavg())
    out = Path(args.output)
    write_text(out.with_suffix(".json"), json.dumps(report, indent=1, default=str) + "\n")
    text = markdown(report)
    write_text(out.with_suffix(".md"), text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
