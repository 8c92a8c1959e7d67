"""Spatial robots end to end: the first guess and the compile to C, before and after.

What it measures: the whole ``freefloat solve CONFIG --no-figures --out DIR --force`` process
(interpreter start to exit) of three spatial free-floating robots, each a rest-to-rest reach or
manoeuvre solved ph-adaptively to a mesh tolerance of 1e-6 (IPOPT tol 1e-10):

* ``iiwa``: the 7-DOF KUKA LBR iiwa 14 on a 500 kg satellite,
  ``examples/satellite_iiwa14_reach.toml``;
* ``ur5``: the 6-DOF Universal Robots UR5 (the vendor URDF of example-robot-data 4.3.0) on the
  same bus, ``benchmarks/configs/satellite_ur5_reach.toml``;
* ``dual``: two iiwa arms on one satellite (14 joints), ``examples/dual_arm_satellite.toml``;

under these variants, the config's ``[task] guess`` and ``[method] jit`` overridden:

* ``before``: ``guess = "linear"``, ``jit = true``: the path freefloat took until now, a
  blocking compile of the node derivatives to C before the first solve, then a straight-line
  first guess;
* ``after``: ``guess = "linear"``, ``jit = "auto"`` (the defaults): the optimized compile runs
  in the background (on two cores: after the solve) while the solve evaluates the node
  derivatives compiled by TinyCC (:mod:`freefloat.transcription.quick`), and the first mesh
  after the compile has finished uses the optimized code;
* ``vm-interim``: ``after`` with ``[method] interim = "vm"``: CasADi's virtual machine instead
  of TinyCC's code until the optimized compile is ready (freefloat's first runs before TinyCC);
* ``vm``: ``guess = "linear"``, ``jit = false``: CasADi's virtual machine throughout;
* ``min-jerk``: ``guess = "min-jerk"``, ``jit = "auto"``: the guess consistent with the
  dynamics (minimum-jerk joint path, inverse-dynamics torques, attitude from momentum);
* ``check``: ``after`` with ``[method] bounds_between_nodes = "check"`` (the default of
  :func:`freefloat.solve`; the spatial examples set ``"impose"``, so ``after`` imposes the
  bounds between the nodes where a mesh passed them);
* ``casadi-blas``: ``after`` with ``FREEFLOAT_BLAS=casadi``: MUMPS on the OpenBLAS CasADi's
  wheel bundles (built for the Core 2) instead of scipy-openblas32
  (:mod:`freefloat.nlp.native_blas`);
* ``tight-warm``: ``after`` without the configs' ``warm_start_*`` IPOPT options, so that the
  refined meshes are warm-started at freefloat's defaults (1e-9 inside the bounds) instead of
  1e-6;
* ``scalar``: ``after`` with ``[method] batch = 1``: the compiled node derivatives evaluate one
  node a call instead of a batch in the processor's vectors
  (:mod:`freefloat.transcription.simd`; ``after`` takes the widest batch the processor runs);
* ``auto-order``: ``after`` without the configs' ``mumps_pivot_order`` (MUMPS's automatic
  choice of fill-reducing ordering instead of the reaches' approximate minimum degree);

and two states of the compile cache (``FREEFLOAT_CACHE_DIR``, a fresh temporary folder per case
and variant): ``cold`` (empty) and ``warm`` (the same folder again, after the cold run and after
every compile the cold run started has finished: a background compile outlives its process, so
the benchmark waits until no process names the folder and no ``.build-*`` folder is left in it,
and reports how long that took). ``vm`` never compiles; its two rows are a repeat, a measure of
the noise.

Each run is a fresh ``python -c`` wrapper that starts the solve, so that
``getrusage(RUSAGE_CHILDREN).ru_maxrss`` is this run's peak: the largest resident set of any one
process of the run that was waited for (the solve, or a compiler it waited for; a background
compile still running when the solve exits is not counted). Read from the results directory
(``summary.json``, ``mesh_history.json``): status, objective J, mesh iterations (NLPs), IPOPT
iterations (all meshes), final collocation points, the open-loop simulation error, the seconds
a mesh waited for a compile (TinyCC's included) and how many meshes ran their node derivatives
in the virtual machine, on TinyCC's code or on the optimized libraries. A run over
``--timeout`` is stopped (SIGTERM, then SIGKILL) and is a row that says so.

Run: ``.venv/bin/python benchmarks/spatial.py`` (all cases; an hour or more on two cores: the
dual arm's compile alone takes minutes and GBs). Options: ``--cases iiwa ur5 dual``,
``--variants before after vm``, ``--timeout SECONDS`` per run (default 900), ``--quick`` (iiwa
and ur5, warm cache only, for development: the cache is freefloat's own,
``$FREEFLOAT_CACHE_DIR`` or ``~/.cache/freefloat/jit``, filled first if it lacks a case's
libraries). Results: ``benchmarks/results/spatial.md`` and ``.json``, written atomically.

``--formulation``: instead of the above, the two dynamics formulations of ``PointToPoint``
(``task.formulation = "reduced"`` and ``"inverse-dynamics"``) side by side on the iiwa and UR5
cases (or ``--cases``), ``--repeat`` times each, in this one process, in CasADi's virtual
machine (``jit = false``: no compile, so no cache state), alternated per case: solve wall time
(``freefloat.solve``, the transcription of every mesh included, the task's build and first
guess not) and its CPU time, NLPs, IPOPT iterations, final points, J, the open-loop simulation
error of the **forward** dynamics under the interpolated torques (``simulate(solution,
task.simulation_problem())``: the inverse-dynamics phase's own dynamics integrate ``qdd`` as a
control, which would say nothing), the largest RNEA residual at the nodes, and the SX
instruction counts of the per-node Hessian and Jacobian Functions. Results:
``benchmarks/results/spatial_formulation.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import casadi as ca

import freefloat as ff
from freefloat.io.atomic import write_text
from freefloat.sweep._toml import dumps
from freefloat.transcription.simd import native_batch

ROOT = Path(__file__).resolve().parent.parent
RESULTS = Path(__file__).resolve().parent / "results"
CASES = {
    "iiwa": ROOT / "examples" / "satellite_iiwa14_reach.toml",
    "ur5": ROOT / "benchmarks" / "configs" / "satellite_ur5_reach.toml",
    "dual": ROOT / "examples" / "dual_arm_satellite.toml",
}
VARIANTS: dict[str, dict[str, Any]] = {
    "before": {"guess": "linear", "jit": True},
    "after": {"guess": "linear", "jit": "auto"},
    "vm-interim": {"guess": "linear", "jit": "auto", "interim": "vm"},
    "vm": {"guess": "linear", "jit": False},
    "min-jerk": {"guess": "min-jerk", "jit": "auto"},
    "check": {"guess": "linear", "jit": "auto", "bounds_between_nodes": "check"},
    "casadi-blas": {"guess": "linear", "jit": "auto", "env": {"FREEFLOAT_BLAS": "casadi"}},
    "tight-warm": {"guess": "linear", "jit": "auto", "drop_ipopt_prefix": "warm_start_"},
    "scalar": {"guess": "linear", "jit": "auto", "batch": 1},
    "auto-order": {"guess": "linear", "jit": "auto", "drop_ipopt_prefix": "mumps_pivot_order"},
}
COMPARED = tuple(v for v in VARIANTS if v != "after")
"""The variants the ratio table sets against ``after``."""
CACHES = ("cold", "warm")
QUICK_CASES = ("iiwa", "ur5")

# The wrapper: runs one solve as its child, times it, and reports the child's peak memory and
# CPU time (RUSAGE_CHILDREN of a fresh process: this run's only). On timeout: SIGTERM (the
# command line then writes what it has and says "interrupted"), SIGKILL 60 s later.
WRAPPER = r"""
import json, resource, signal, subprocess, sys, time
command, timeout = json.loads(sys.argv[1]), float(sys.argv[2])
start = time.perf_counter()
process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
timed_out = False
try:
    output, _ = process.communicate(timeout=timeout)
except subprocess.TimeoutExpired:
    timed_out = True
    process.send_signal(signal.SIGTERM)
    try:
        output, _ = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        process.kill()
        output, _ = process.communicate()
wall = time.perf_counter() - start
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({
    "returncode": process.returncode, "timed_out": timed_out, "wall": wall,
    "cpu": usage.ru_utime + usage.ru_stime, "peak_mb": usage.ru_maxrss / 1024.0,
    "output": output[-2000:],
}))
"""


def variant_config(source: Path, variant: str) -> dict[str, Any]:
    """The config of ``source`` with the variant's keys set (and a URDF path made absolute)."""
    data = tomllib.loads(source.read_text(encoding="utf-8"))
    keys = VARIANTS[variant]
    data.setdefault("task", {})["guess"] = keys["guess"]
    data.setdefault("method", {})["jit"] = keys["jit"]
    for key in ("bounds_between_nodes", "batch", "interim"):
        if key in keys:
            data["method"][key] = keys[key]
    if "drop_ipopt_prefix" in keys:
        ipopt = data.get("ipopt", {})
        for key in [k for k in ipopt if k.startswith(keys["drop_ipopt_prefix"])]:
            del ipopt[key]
    robot = data.get("robot", {})
    if "urdf" in robot and not Path(robot["urdf"]).is_absolute():
        # The config is written elsewhere; a relative URDF path is relative to its own file.
        robot["urdf"] = str((source.parent / robot["urdf"]).resolve())
    return data


def compile_processes(cache: Path) -> list[int]:
    """Ids of the processes whose command line names ``cache``: the compiles of its libraries.

    Each compile is ``/bin/sh -c "cc ... CACHE/.build-*/NAME.c -o CACHE/..."`` with the compiler
    below it, in a session of its own (it outlives the solve that started it).
    """
    needle = str(cache).encode()
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle in (entry / "cmdline").read_bytes():
                found.append(int(entry.name))
        except OSError:  # gone, or not ours to read
            continue
    return found


def wait_for_compiles(cache: Path, limit: float, *, stop: bool) -> dict[str, Any]:
    """Wait until no compile of ``cache`` runs: no process names it, no ``.build-*`` is left.

    Past ``limit`` seconds, with ``stop``, the compiles are stopped by their ids (only for this
    benchmark's own temporary folder, never for a shared cache) and the result says so.
    """
    start = time.perf_counter()
    while True:
        running = compile_processes(cache)
        building = list(cache.glob(".build-*")) if cache.exists() else []
        waited = time.perf_counter() - start
        if not running and not building:
            return {"waited": waited, "stopped": False, "gave_up": False}
        if waited > limit:
            for pid in running if stop else []:
                with contextlib.suppress(OSError):  # over already
                    os.kill(pid, signal.SIGKILL)
            return {"waited": waited, "stopped": stop, "gave_up": True}
        time.sleep(0.5)


def libraries(cache: Path) -> int:
    """Optimized compiled libraries in the cache (TinyCC's ``*_tinycc_*`` not counted)."""
    if not cache.exists():
        return 0
    return sum("_tinycc_" not in path.name for path in cache.glob("*.so"))


def read_results(out: Path) -> dict[str, Any]:
    """What the table reports, from a results directory (empty when the run wrote none)."""
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        history = json.loads((out / "mesh_history.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    codes = [row.get("derivative_code", "") for row in history]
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
        "first_mesh_time": (
            history[0]["build_time"] + history[0]["solve_time"] if history else None
        ),
        "solve_wall_time": summary.get("solve_wall_time_s"),
        "process_wall_time": summary.get("wall_time_s"),
    }


def run_one(
    case: str, variant: str, cache_state: str, cache: Path, scratch: Path, timeout: float
) -> dict[str, Any]:
    """One whole-process solve of ``case`` under ``variant`` with the compile cache ``cache``."""
    tag = f"{case}-{variant}-{cache_state}"
    config = scratch / f"{tag}.toml"
    config.write_text(dumps(variant_config(CASES[case], variant)), encoding="utf-8")
    out = scratch / f"out-{tag}"
    command = [*freefloat_command(), "solve", str(config), "--no-figures"]
    command += ["--out", str(out), "--force"]
    env = dict(os.environ, FREEFLOAT_CACHE_DIR=str(cache))
    env.pop("FREEFLOAT_BLAS", None)  # the variant's choice, not the caller's
    env.update(VARIANTS[variant].get("env", {}))
    row: dict[str, Any] = {
        "case": case,
        "variant": variant,
        "cache": cache_state,
        "guess": VARIANTS[variant]["guess"],
        "jit": VARIANTS[variant]["jit"],
        "libraries_before": libraries(cache),
        "load_before": os.getloadavg()[0],
    }
    try:
        done = subprocess.run(
            [sys.executable, "-c", WRAPPER, json.dumps(command), str(timeout)],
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
    row["libraries_after"] = libraries(cache)
    shutil.rmtree(out, ignore_errors=True)
    return row


def byte_compile(source: Path) -> bool:
    """Byte-compile the modules under ``source`` (a checkout's ``src``) before the timed runs.

    A wheel installs its modules compiled; an editable install compiles them on first import and
    writes them, except where ``PYTHONDONTWRITEBYTECODE`` is set, and then every process
    compiles freefloat's modules again (about 0.25 s of each command here). Returns whether
    ``compileall`` succeeded.
    """
    done = subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(source)], capture_output=True, check=False
    )
    return done.returncode == 0


def freefloat_command() -> list[str]:
    """The ``freefloat`` command of this interpreter's environment."""
    script = Path(sys.executable).with_name("freefloat")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "from freefloat.cli import entry; entry()"]


def fill_cache(case: str) -> dict[str, Any]:
    """``--quick``: compile ``case``'s node derivatives into freefloat's own cache if missing."""
    from freefloat.io.build import build_robot, build_task
    from freefloat.io.config import parse_config
    from freefloat.transcription import jit
    from freefloat.transcription.derivatives import node_functions

    begin = time.perf_counter()
    data = variant_config(CASES[case], "after")
    config = parse_config(dumps(data), str(CASES[case]))
    task = build_task(config, build_robot(config))
    functions = node_functions(task.problem().phases[0])
    triple = functions.compiled_set
    was_cached = jit.is_cached(triple)
    jit.compile_functions(triple)
    return {
        "directory": str(jit.cache_directory()),
        "was_cached": was_cached,
        "seconds": time.perf_counter() - begin,
    }


def fmt(value: Any, spec: str, missing: str = "-") -> str:
    return missing if value is None else format(value, spec)


def markdown(report: dict[str, Any]) -> str:
    lines = [
        "# Spatial robots end to end: first guess and compile to C, before and after",
        "",
        f"Made by `{report['command']}` ({report['started']} UTC). Every number comes from "
        "this one run on one machine, and every ratio below is between rows of this run.",
        "",
        f"Machine: {report['machine']}; load average (1/5/15 min) "
        f"{'/'.join(f'{v:.2f}' for v in report['load_before'])} before, "
        f"{'/'.join(f'{v:.2f}' for v in report['load_after'])} after. Python "
        f"{report['python']}, CasADi {report['casadi']}, freefloat {report['freefloat']}, "
        f"compiler: {report['compiler']}; compiled node code in batches of "
        f"{report.get('node_batch', 1)} nodes. Timeout {report['timeout']:g} s per run."
        + (
            " freefloat's modules byte-compiled before the runs, as an installed package ships "
            "them."
            if report.get("byte_compiled")
            else ""
        ),
        "",
        'Variants: `before` = `guess = "linear"`, `jit = true` (blocking compile, then '
        'solve); `after` = `guess = "linear"`, `jit = "auto"`, the defaults (optimized compile '
        "in the background, on 2 cores after the solve; the solve evaluates TinyCC's code "
        'meanwhile); `vm-interim` = `after` with `interim = "vm"` (CasADi\'s virtual machine '
        'meanwhile); `vm` = `guess = "linear"`, `jit = false`; `min-jerk` = '
        '`guess = "min-jerk"`, `jit = "auto"`; `check` = `after` '
        'with `bounds_between_nodes = "check"` (the examples set `"impose"`); `casadi-blas` = '
        "`after` with `FREEFLOAT_BLAS=casadi` (MUMPS on CasADi's bundled OpenBLAS instead of "
        "scipy-openblas32); `tight-warm` = `after` without the configs' `warm_start_*` IPOPT "
        "options (refined meshes warm-started 1e-9 inside the bounds instead of 1e-6); "
        "`scalar` = `after` with `[method] batch = 1` (compiled node derivatives one node a "
        "call; `after` evaluates batches of nodes in the processor's vectors); `auto-order` = "
        "`after` without the configs' `mumps_pivot_order` (MUMPS's automatic ordering instead "
        "of approximate minimum degree). "
        "Cache `cold`: an empty `FREEFLOAT_CACHE_DIR`; `warm`: the same folder "
        "after the cold run and its compiles. "
        + (
            "`--quick`: warm only, freefloat's own cache (filled first where it lacked a "
            "case's libraries). "
            if report["quick"]
            else ""
        )
        + "wall: the whole `freefloat solve` process; CPU: its user + system time and that of "
        "the processes it waited for; compile: seconds the meshes waited for a compile (TinyCC's "
        "included); meshes vm/tcc/opt: meshes in the virtual machine, on TinyCC's code, on the "
        "optimized libraries; "
        "after exit: seconds a background compile ran on after the process ended; peak: the "
        "largest resident set of one process of the run; sim error: the open-loop "
        "simulation's max state error.",
        "",
        "| case | variant | cache | wall s | CPU s | NLPs | IPOPT it. | points | J | "
        "sim error | compile s | meshes vm/tcc/opt | after exit s | peak MB | status |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---|",
    ]
    for r in report["runs"]:
        lines.append(
            f"| {r['case']} | {r['variant']} | {r['cache']} | {fmt(r.get('wall'), '.1f')} | "
            f"{fmt(r.get('cpu'), '.1f')} | {fmt(r.get('mesh_iterations'), 'd')} | "
            f"{fmt(r.get('ipopt_iterations'), 'd')} | {fmt(r.get('points'), 'd')} | "
            f"{fmt(r.get('objective'), '.10g')} | {fmt(r.get('max_simulation_error'), '.1e')} | "
            f"{fmt(r.get('compile_time'), '.1f')} | "
            f"{fmt(r.get('meshes_vm'), 'd')}/{fmt(r.get('meshes_tinycc', 0), 'd')}/"
            f"{fmt(r.get('meshes_compiled'), 'd')} | "
            f"{fmt(r.get('compile_after_exit'), '.1f')} | {fmt(r.get('peak_mb'), '.0f')} | "
            f"{r['status']} |"
        )
    ratios = ratio_rows(report["runs"])
    run_variants = {r["variant"] for r in report["runs"]}
    compared = [v for v in COMPARED if v in run_variants]
    if ratios:
        lines += [
            "",
            "## Ratios (within this run)",
            "",
            "Wall time of a variant over `after`'s, same case and cache; |J - J(after)| / "
            "|J(after)|: the variants should reach the same optimum; a large value is a "
            "different local optimum.",
            "",
            "| case | cache | "
            + " | ".join(f"{v} / after" for v in compared)
            + " | max \\|J - J(after)\\| / \\|J(after)\\| |",
            "|---|---|" + "---:|" * (len(compared) + 1),
        ]
        for r in ratios:
            lines.append(
                f"| {r['case']} | {r['cache']} | "
                + " | ".join(fmt(r[v], ".2f") for v in compared)
                + f" | {fmt(r['objective_spread'], '.1e')} |"
            )
    if report.get("fills"):
        lines += [
            "",
            "Cache fills (`--quick`): "
            + "; ".join(
                f"{case}: {'already cached' if f['was_cached'] else 'compiled'} in "
                f"{f['seconds']:.1f} s ({f['directory']})"
                for case, f in report["fills"].items()
            )
            + ".",
        ]
    return "\n".join(lines) + "\n"


def ratio_rows(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Wall-time ratios and objective spread against ``after``, per case and cache state."""
    by_key = {(r["case"], r["variant"], r["cache"]): r for r in runs}
    rows = []
    for case, cache in dict.fromkeys((r["case"], r["cache"]) for r in runs):
        after = by_key.get((case, "after", cache))
        if after is None or not after.get("wall") or after.get("timed_out"):
            continue
        row: dict[str, Any] = {"case": case, "cache": cache, "objective_spread": None}
        spreads = []
        for variant in COMPARED:
            row[variant] = None
            other = by_key.get((case, variant, cache))
            if other is None:
                continue
            if other.get("wall") and not other.get("timed_out"):
                row[variant] = other["wall"] / after["wall"]
            if other.get("objective") is not None and after.get("objective") is not None:
                spreads.append(abs(other["objective"] - after["objective"]))
        if spreads and after["objective"]:
            row["objective_spread"] = max(spreads) / abs(after["objective"])
        rows.append(row)
    return rows


def compiler_version() -> str:
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            try:
                done = subprocess.run(
                    [candidate, "--version"], capture_output=True, text=True, timeout=30
                )
            except (OSError, subprocess.TimeoutExpired):
                continue
            first = done.stdout.strip().splitlines()
            return first[0] if first else candidate
    return "none found"


def print_row(r: dict[str, Any]) -> None:
    print(
        f"  {r['case']:5s} {r['variant']:7s} {r['cache']:5s} wall {fmt(r.get('wall'), '7.1f')} s"
        f"  NLPs {fmt(r.get('mesh_iterations'), '2d')}  it {fmt(r.get('ipopt_iterations'), '4d')}"
        f"  pts {fmt(r.get('points'), '4d')}  J {fmt(r.get('objective'), '.10g')}"
        f"  compile {fmt(r.get('compile_time'), '.1f')} s"
        f"  vm/tcc/opt {fmt(r.get('meshes_vm'), 'd')}/{fmt(r.get('meshes_tinycc', 0), 'd')}/"
        f"{fmt(r.get('meshes_compiled'), 'd')}"
        f"  peak {fmt(r.get('peak_mb'), '.0f')} MB  {r['status']}",
        flush=True,
    )


FORMULATIONS = ("reduced", "inverse-dynamics")


def formulation_row(case: str, formulation: str) -> dict[str, Any]:
    """One in-process solve of ``case`` under ``formulation``, jit off (``--formulation``)."""
    import numpy as np

    from freefloat.io.build import build_robot, build_setup, build_task
    from freefloat.io.config import load_config
    from freefloat.transcription.derivatives import node_functions
    from freefloat.verify import simulate

    data = variant_config(CASES[case], "vm")
    data["task"]["formulation"] = formulation
    with tempfile.TemporaryDirectory(prefix="freefloat-formulation-") as folder:
        path = Path(folder) / "config.toml"
        path.write_text(dumps(data), encoding="utf-8")
        config = load_config(path)
    robot = build_robot(config)
    task = build_task(config, robot)
    setup = build_setup(config)
    problem = task.problem()
    functions = node_functions(problem.phases[0])
    start, cpu_start = time.perf_counter(), time.process_time()
    result = ff.solve(
        problem,
        setup.mesh,
        scheme=setup.scheme,
        refiner=setup.refiner,
        ipopt=setup.ipopt,
        limits=setup.limits,
        warm_start=setup.warm_start,
        derivatives=setup.derivatives,
    )
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    row: dict[str, Any] = {
        "case": case,
        "formulation": formulation,
        "wall": wall,
        "cpu": cpu,
        "ipopt_seconds": sum(h.solve_time for h in result.history),
        "status": result.status.value,
        "objective": result.objective,
        "nlps": len(result.history),
        "ipopt_iterations": sum(h.ipopt_iterations for h in result.history),
        "points": result.history[-1].n_points if result.history else None,
        "max_errors": [h.max_error for h in result.history],
        "between_nodes": [h.between_nodes for h in result.history],
        "hessian_instructions": functions.hessian.n_instructions(),
        "jacobian_instructions": functions.jacobian.n_instructions(),
    }
    if result.solution is not None:
        simulation = simulate(result.solution, task.simulation_problem())
        row["sim_error"] = simulation.max_error
        if formulation == "inverse-dynamics":
            phase = result.solution.phase(0)
            x = phase.states[phase.discretisation.node_state_points]
            n, k = robot.n_joints, robot.twist_dim
            u = phase.controls
            rnea = robot.functions.inverse_dynamics.map(u.shape[0])
            forces = np.asarray(
                rnea(
                    x[:, :n].T,
                    x[:, n : 2 * n].T,
                    u[:, n : 2 * n].T,
                    u[:, 2 * n : 2 * n + k].T,
                    u[:, 2 * n + k :].T,
                )
            ).T
            forces[:, k:] -= u[:, :n]
            row["rnea_residual"] = float(np.max(np.abs(forces)))
    return row


def formulation_markdown(report: dict[str, Any]) -> str:
    lines = [
        "# Spatial robots: reduced against inverse-dynamics formulation",
        "",
        f"Made by `{report['command']}` ({report['started']} UTC). Every number comes from this "
        "one run, one process, on one machine; the two formulations alternate per case. The "
        "machine is shared (see the load average): compare CPU s rather than wall s.",
        "",
        f"Machine: {report['machine']}; load average (1/5/15 min) "
        + "/".join(f"{v:.2f}" for v in report["load_before"])
        + " before, "
        + "/".join(f"{v:.2f}" for v in report["load_after"])
        + f" after. Python {report['python']}, CasADi {report['casadi']}, "
        f"freefloat {report['freefloat']}. `jit = false` (CasADi's virtual machine), "
        "each case's config otherwise as it is (ph-adaptive, tolerance 1e-6, IPOPT tol 1e-10, "
        '`guess = "linear"`).',
        "",
        "wall: `freefloat.solve` (all meshes, transcription included); CPU: this process's "
        "user + system time over the same span (less sensitive to the other load on the "
        "machine); IPOPT s: the meshes' IPOPT wall time; sim error: max state "
        "error of the forward dynamics integrated under the interpolated torques (DOP853); "
        "RNEA residual: max |RNEA(q, qd, qdd, V0, A0) - [0; tau]| at the nodes; Hessian / "
        "Jacobian instr.: SX instructions of the per-node derivative Functions.",
        "",
        "| case | formulation | wall s | CPU s | IPOPT s | NLPs | IPOPT it. | points | J | "
        "sim error | RNEA residual | Hessian instr. | Jacobian instr. | status |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in report["runs"]:
        lines.append(
            f"| {r['case']} | {r['formulation']} | {fmt(r.get('wall'), '.1f')} | "
            f"{fmt(r.get('cpu'), '.1f')} | {fmt(r.get('ipopt_seconds'), '.1f')} | "
            f"{fmt(r.get('nlps'), 'd')} | {fmt(r.get('ipopt_iterations'), 'd')} | "
            f"{fmt(r.get('points'), 'd')} | {fmt(r.get('objective'), '.10g')} | "
            f"{fmt(r.get('sim_error'), '.1e')} | {fmt(r.get('rnea_residual'), '.1e')} | "
            f"{fmt(r.get('hessian_instructions'), ',')} | "
            f"{fmt(r.get('jacobian_instructions'), ',')} | {r.get('status', '-')} |"
        )
    return "\n".join(lines) + "\n"


def formulation_main(args: argparse.Namespace, given: list[str]) -> int:
    """``--formulation``: both formulations per case, in this process, jit off."""
    cases = args.cases or list(QUICK_CASES)
    report: dict[str, Any] = {
        "command": shlex.join(["python", "benchmarks/spatial.py", *given]),
        "started": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}",
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "freefloat": ff.__version__,
        "load_before": list(os.getloadavg()),
        "runs": [],
    }
    for case in cases:
        for formulation in FORMULATIONS * args.repeat:  # alternated: r, id, r, id, ...
            row = formulation_row(case, formulation)
            report["runs"].append(row)
            print(json.dumps(row, default=str), flush=True)
    report["load_after"] = list(os.getloadavg())
    out = Path(
        args.output if args.output != str(RESULTS / "spatial") else RESULTS / "spatial_formulation"
    )
    write_text(out.with_suffix(".json"), json.dumps(report, indent=1, default=str) + "\n")
    text = formulation_markdown(report)
    write_text(out.with_suffix(".md"), text)
    print(text)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=None)
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    parser.add_argument(
        "--quick", action="store_true", help="iiwa and ur5, warm cache only (development)"
    )
    parser.add_argument("--output", default=str(RESULTS / "spatial"))
    parser.add_argument(
        "--formulation",
        action="store_true",
        help="compare the reduced and inverse-dynamics formulations in-process (jit off)",
    )
    parser.add_argument(
        "--repeat", type=int, default=1, help="--formulation: runs of each formulation per case"
    )
    args = parser.parse_args(argv)
    if args.formulation:
        return formulation_main(args, sys.argv[1:] if argv is None else argv)
    cases = args.cases or (list(QUICK_CASES) if args.quick else list(CASES))
    if args.quick:
        cases = [c for c in cases if c in QUICK_CASES] or list(QUICK_CASES)
    caches = ("warm",) if args.quick else CACHES
    given = sys.argv[1:] if argv is None else argv
    report: dict[str, Any] = {
        "command": shlex.join(["python", "benchmarks/spatial.py", *given]),
        "started": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}",
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "freefloat": ff.__version__,
        "compiler": compiler_version(),
        "node_batch": native_batch().width,
        "timeout": args.timeout,
        "quick": args.quick,
        "cases": cases,
        "variants": args.variants,
        "load_before": list(os.getloadavg()),
        "byte_compiled": byte_compile(Path(ff.__file__).resolve().parent),
        "runs": [],
        "fills": {},
    }
    print(f"load average {report['load_before']}, {os.cpu_count()} CPUs", flush=True)
    with tempfile.TemporaryDirectory(prefix="freefloat-spatial-") as folder:
        scratch = Path(folder)
        for case in cases:
            if args.quick:
                report["fills"][case] = fill_cache(case)
                print(f"  {case}: cache {report['fills'][case]}", flush=True)
            for variant in args.variants:
                if args.quick:
                    from freefloat.transcription import jit

                    cache = jit.cache_directory()
                else:
                    cache = scratch / f"cache-{case}-{variant}"
                for cache_state in caches:
                    row = run_one(case, variant, cache_state, cache, scratch, args.timeout)
                    # A background compile outlives the run: the next run starts once it is
                    # over (the warm run then finds the library; a cold one is not slowed).
                    finished = wait_for_compiles(cache, args.timeout, stop=not args.quick)
                    row["compile_after_exit"] = (
                        finished["waited"] if finished["waited"] >= 0.5 else None
                    )
                    row["compile_after_exit_stopped"] = finished["stopped"]
                    row["compile_after_exit_gave_up"] = finished["gave_up"]
                    row["libraries_after_wait"] = libraries(cache)
                    report["runs"].append(row)
                    print_row(row)
                if not args.quick:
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
