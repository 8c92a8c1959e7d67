"""The spatial examples on an older checkout of freefloat: the path a speed-up is measured from.

What it measures: the whole ``freefloat solve CONFIG --no-figures --out DIR --force`` process of
the 7-DOF satellite reach and the dual-arm satellite, run by another checkout of this
repository (``--checkout``, with its own ``.venv`` made by its ``make install``) on that
checkout's own example configs, cold (an empty ``FREEFLOAT_CACHE_DIR``) then warm (the same
folder again): wall time, CPU time (the process and those it waited for), peak resident set,
mesh iterations (NLPs), IPOPT iterations, final points, J, status and the open-loop simulation
error as the command line prints it. Each run is a fresh wrapper process, as in
``benchmarks/spatial.py``, so that its peak and CPU time are its own.

It pins "before" by the commit rather than by a flag: the older code, its configs and its
defaults as they were. Run it beside ``benchmarks/spatial.py`` in one shell script so that both
see the same hour of the machine::

    git worktree add /tmp/freefloat-before COMMIT && make -C /tmp/freefloat-before install
    .venv/bin/python benchmarks/spatial_baseline.py --checkout /tmp/freefloat-before
    .venv/bin/python benchmarks/spatial.py --cases iiwa ur5 dual --variants after vm

Results: ``benchmarks/results/spatial_baseline.md`` and ``.json``, written atomically;
``--table-only`` rewrites the table from the ``.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from freefloat.io.atomic import write_text
from spatial import byte_compile

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
CASES = {
    "iiwa": "examples/satellite_iiwa14_reach.toml",
    "dual": "examples/dual_arm_satellite.toml",
}

WRAPPER = """
import json, resource, subprocess, sys, time
start = time.perf_counter()
process = subprocess.run(sys.argv[1:], capture_output=True, text=True)
wall = time.perf_counter() - start
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"returncode": process.returncode, "wall": wall,
                  "cpu": usage.ru_utime + usage.ru_stime, "peak_mb": usage.ru_maxrss / 1024.0,
                  "output": (process.stdout + process.stderr)[-3000:]}))
"""


def commit_of(checkout: Path) -> str:
    """The checkout's commit (short hash and subject), or "unknown"."""
    try:
        return subprocess.run(
            ["git", "-C", str(checkout), "log", "-1", "--format=%h %s"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_case(checkout: Path, case: str, cache: Path, state: str, timeout: float) -> dict[str, Any]:
    """One whole-process solve of ``case`` by the checkout's own command line."""
    out = Path(tempfile.mkdtemp(prefix=f"freefloat-baseline-{case}-{state}-"))
    command = [sys.executable, "-c", WRAPPER, str(checkout / ".venv" / "bin" / "freefloat")]
    command += ["solve", CASES[case], "--no-figures", "--out", str(out), "--force"]
    row: dict[str, Any] = {"case": case, "cache": state, "load_before": os.getloadavg()[0]}
    env = dict(os.environ, FREEFLOAT_CACHE_DIR=str(cache))
    try:
        finished = subprocess.run(
            command, cwd=checkout, env=env, capture_output=True, text=True, timeout=timeout
        )
        row.update(json.loads(finished.stdout.strip().splitlines()[-1]))
    except subprocess.TimeoutExpired:
        row.update(status="timed out", wall=timeout)
        return row
    summary_file, history_file = out / "summary.json", out / "mesh_history.json"
    if not (summary_file.exists() and history_file.exists()):
        row["status"] = f"failed (exit {row.get('returncode')})"
        return row
    summary = json.loads(summary_file.read_text(encoding="utf-8"))
    history = json.loads(history_file.read_text(encoding="utf-8"))
    simulation = re.search(r"simulation\s+max state error\s+(\S+)", row.get("output", ""))
    row.update(
        status=summary.get("status"),
        objective=summary.get("objective"),
        mesh_iterations=len(history),
        ipopt_iterations=sum(int(m.get("ipopt_iterations", 0)) for m in history),
        points=history[-1].get("n_points") if history else None,
        max_simulation_error=float(simulation.group(1)) if simulation else None,
    )
    return row


def table(report: dict[str, Any]) -> str:
    """The Markdown of a report."""
    lines = [
        "# The spatial examples on an older checkout: the path the speed-up is measured from",
        "",
        f"Made by `python benchmarks/spatial_baseline.py --checkout CHECKOUT --cases "
        f"{' '.join(report['cases'])}` ({report['started']}), checkout at commit "
        f"`{report['commit']}`: that commit's code, example configs and defaults, each run "
        "a whole `freefloat solve CONFIG --no-figures` process. Machine: "
        f"{report['machine']}; load average (1 min) {report['load_before']:.2f} before, "
        f"{report['load_after']:.2f} after."
        + (
            " The checkout's modules byte-compiled before the runs, as an installed package "
            "ships them."
            if report.get("byte_compiled")
            else ""
        ),
        "",
        *([report["note"], ""] if report.get("note") else []),
        'Cache `cold`: an empty `FREEFLOAT_CACHE_DIR` (at that commit `jit = "auto"` compiled '
        "the node derivatives before the first solve); `warm`: the same folder again. CPU: the "
        "process's user + system time and that of the processes it waited for; peak: the "
        "largest resident set of one process of the run.",
        "",
        "| case | cache | wall s | CPU s | NLPs | IPOPT it. | points | J | sim error "
        "| peak MB | status |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for row in report["runs"]:
        objective = row.get("objective")
        simulation = row.get("max_simulation_error")
        lines.append(
            f"| {row['case']} | {row['cache']} | {row.get('wall', float('nan')):.1f} "
            f"| {row.get('cpu', float('nan')):.1f} | {row.get('mesh_iterations', '-')} "
            f"| {row.get('ipopt_iterations', '-')} | {row.get('points', '-')} "
            f"| {'-' if objective is None else f'{objective:.10g}'} "
            f"| {'-' if simulation is None else f'{simulation:.1e}'} "
            f"| {row.get('peak_mb', float('nan')):.0f} | {row.get('status')} |"
        )
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--checkout", type=Path, help="the older checkout, with its .venv")
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--timeout", type=float, default=1500.0, help="seconds per run")
    parser.add_argument("--output", default=str(RESULTS / "spatial_baseline"))
    parser.add_argument("--table-only", action="store_true", help="rewrite the .md from .json")
    args = parser.parse_args()
    out = Path(args.output)
    if args.table_only:
        report = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
        write_text(out.with_suffix(".md"), table(report))
        return 0
    if args.checkout is None or not (args.checkout / ".venv" / "bin" / "freefloat").exists():
        parser.error("--checkout: a checkout of freefloat with its .venv (make install there)")
    checkout = args.checkout.resolve()
    report: dict[str, Any] = {
        "started": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "commit": commit_of(checkout),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}",
        "cases": args.cases,
        "load_before": os.getloadavg()[0],
        "byte_compiled": byte_compile(checkout / "src"),
        "runs": [],
    }
    for case in args.cases:
        cache = Path(tempfile.mkdtemp(prefix=f"freefloat-baseline-cache-{case}-"))
        for state in ("cold", "warm"):
            row = run_case(checkout, case, cache, state, args.timeout)
            report["runs"].append(row)
            print(
                f"  {case:5s} {state:5s} wall {row.get('wall', 0):7.1f} s  "
                f"NLPs {row.get('mesh_iterations')}  it {row.get('ipopt_iterations')}  "
                f"J {row.get('objective')}  {row.get('status')}",
                flush=True,
            )
    report["load_after"] = os.getloadavg()[0]
    write_text(out.with_suffix(".json"), json.dumps(report, indent=1, default=str) + "\n")
    write_text(out.with_suffix(".md"), table(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
