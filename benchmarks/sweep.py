"""Sweep throughput: 2 Dask workers against 1 on 20 seed-like cases (target: >= 1.7x).

Run with ``.venv/bin/python benchmarks/sweep.py`` (about a minute and a half on two cores).
Not part of the test suite.

The cases are the seed paper's experiment (``examples/seed_two_link.toml``: Table 1 robot,
hp-adaptive Radau, mesh tolerance 1e-3) on a 5 x 4 grid of joint targets ``qf`` around the
paper's (pi/3, 4 pi/5); each solves in ~0.1-0.3 s and writes its results directory (data files,
no figures), as ``freefloat sweep`` does.

Three ways of running the same 20 cases, each into a fresh directory (nothing is skipped):

* ``in process``: ``workers=1`` (what ``freefloat sweep --workers 1`` does: no Dask);
* ``1 worker``: a ``LocalCluster`` with one process worker;
* ``2 workers``: a ``LocalCluster`` with two process workers, one thread each (the default on
  this machine).

The clusters are started once and warmed (a first sweep imports freefloat on each worker and
builds the robot), so the timed runs measure throughput, not start-up; the start-up is timed
separately, and so is one end-to-end run that starts its own cluster (what a user waits for).
The machine is shared: the modes alternate over ``--rounds`` rounds (order rotated each round)
and the table reports the median and the spread, with the load average before and after.
Results: ``benchmarks/results/sweep.md`` and ``.json``, written atomically.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from freefloat.io.atomic import write_text
from freefloat.sweep import parse_sweep, run_sweep
from freefloat.sweep.runner import local_cluster_options

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
SEED = ROOT / "examples" / "seed_two_link.toml"

GRID = """
base = "{seed}"
[axes]
"task.qf[0]" = ["pi/6", "pi/4", "pi/3", "5*pi/12", "pi/2"]
"task.qf[1]" = ["3*pi/5", "7*pi/10", "4*pi/5", "9*pi/10"]
"""
WARM = """
base = "{seed}"
[axes]
"task.qf[0]" = [0.3, 0.4, 0.5, 0.6]
"""


def _burn(n: int) -> float:
    start = time.perf_counter()
    total = 0
    for i in range(n):
        total += i * i
    return time.perf_counter() - start


def ceiling(n: int = 8_000_000) -> float:
    """What two processes get on this machine now: pure-Python work, 2 processes against 1.

    The same work twice in one process, then once in each of two; the ratio is the best a
    two-worker sweep could reach at this moment (2.0 on two idle cores; less when other
    processes use them).
    """
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_burn, [1000, 1000])  # both processes started
        serial = sum(pool.map(_burn, [n]) + pool.map(_burn, [n]))
        start = time.perf_counter()
        pool.map(_burn, [n, n])
        parallel = time.perf_counter() - start
    return serial / parallel


def sweep_of(text: str):
    """A sweep of the paper's config (a file path for messages only; nothing is written)."""
    return parse_sweep(text.replace("{seed}", SEED.as_posix()), ROOT / "benchmarks" / "sweep.toml")


def cluster(n: int):
    """A LocalCluster as ``freefloat sweep`` starts it, its client, and its start-up time."""
    from distributed import Client, LocalCluster

    start = time.perf_counter()
    options = {**local_cluster_options(n), "silence_logs": False}  # silenced once in main
    local = LocalCluster(**options)
    client = Client(local)
    return local, client, time.perf_counter() - start


def timed(sweep, folder: Path, **options) -> dict[str, Any]:
    """One timed sweep into a fresh folder: wall and client CPU time, per-case numbers."""
    start = time.perf_counter()
    cpu = time.process_time()
    result = run_sweep(sweep, folder, progress=False, **options)
    wall = time.perf_counter() - start
    assert result.success and len(result.computed) == len(sweep.cases), "every case must run"
    return {
        "wall_s": wall,
        "client_cpu_s": time.process_time() - cpu,
        "objectives": [r["objective"] for r in result.rows],
        "case_wall_s": statistics.mean(r["wall_time_s"] for r in result.rows),
        "workers_used": len({r["worker"] for r in result.rows}),
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="timed runs per mode (default 5)")
    parser.add_argument("--out", type=Path, default=RESULTS / "sweep", help="results (no suffix)")
    args = parser.parse_args(argv)

    # Three clusters open and close in one process; their nested log silencing restores the
    # INFO level in between, so silence distributed here once (the numbers are the output).
    logging.getLogger("distributed").setLevel(logging.ERROR)
    grid, warm = sweep_of(GRID), sweep_of(WARM)
    n_cases = len(grid.cases)
    load_before = os.getloadavg()
    ceiling_before = ceiling()
    one, client1, start1 = cluster(1)
    two, client2, start2 = cluster(2)
    modes = {
        "in process": {"workers": 1},
        "1 worker": {"client": client1},
        "2 workers": {"client": client2},
    }
    runs: dict[str, list[dict[str, Any]]] = {m: [] for m in modes}
    with tempfile.TemporaryDirectory(prefix="freefloat-bench-sweep-") as tmp:
        root = Path(tmp)
        for mode, options in modes.items():  # warm: imports on every worker, robot built
            run_sweep(warm, root / f"warm-{len(runs[mode])}-{mode}", progress=False, **options)
        names = list(modes)
        for r in range(args.rounds):
            order = names[r % len(names) :] + names[: r % len(names)]
            for mode in order:
                folder = root / f"round{r}-{mode.replace(' ', '-')}"
                runs[mode].append(timed(grid, folder, **modes[mode]))
                runs[mode][-1]["load_average"] = os.getloadavg()[0]
                print(f"round {r + 1}  {mode:10s}  {runs[mode][-1]['wall_s']:6.2f} s", flush=True)
        client1.close()
        one.close()
        client2.close()
        two.close()
        # What a user waits for: `freefloat sweep` starting (and closing) its own cluster.
        end_to_end = {
            "in process": timed(grid, root / "e2e-1", workers=1)["wall_s"],
            "2 workers (own cluster)": timed(grid, root / "e2e-2", workers=2)["wall_s"],
        }
    load_after = os.getloadavg()
    ceiling_after = ceiling()

    reference = runs["in process"][0]["objectives"]
    agreement = max(
        abs(a - b)
        for mode in runs
        for run in runs[mode]
        for a, b in zip(run["objectives"], reference, strict=True)
    )
    summary = {}
    for mode, items in runs.items():
        walls = [i["wall_s"] for i in items]
        summary[mode] = {
            "median_wall_s": statistics.median(walls),
            "min_wall_s": min(walls),
            "max_wall_s": max(walls),
            "cases_per_s": n_cases / statistics.median(walls),
            "mean_case_wall_s": statistics.median(i["case_wall_s"] for i in items),
            "client_cpu_s": statistics.median(i["client_cpu_s"] for i in items),
            "workers_used": max(i["workers_used"] for i in items),
        }
    ratio_cluster = summary["1 worker"]["median_wall_s"] / summary["2 workers"]["median_wall_s"]
    ratio_inproc = summary["in process"]["median_wall_s"] / summary["2 workers"]["median_wall_s"]
    per_round = [
        runs["1 worker"][r]["wall_s"] / runs["2 workers"][r]["wall_s"] for r in range(args.rounds)
    ]
    report = {
        "cases": n_cases,
        "rounds": args.rounds,
        "machine": {
            "cpus": len(os.sched_getaffinity(0)),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "load_average_before": load_before,
            "load_average_after": load_after,
            "two_process_ceiling_before": ceiling_before,
            "two_process_ceiling_after": ceiling_after,
        },
        "cluster_start_s": {"1 worker": start1, "2 workers": start2},
        "modes": summary,
        "throughput_ratio_2_vs_1_worker": ratio_cluster,
        "throughput_ratio_2_workers_vs_in_process": ratio_inproc,
        "ratio_2_vs_1_worker_per_round": per_round,
        "end_to_end_wall_s": end_to_end,
        "max_objective_difference": agreement,
        "target_ratio": 1.7,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_text(args.out.with_suffix(".json"), json.dumps(report, indent=1) + "\n")
    write_text(args.out.with_suffix(".md"), markdown(report) + "\n")
    print(markdown(report))
    return report


def markdown(report: dict[str, Any]) -> str:
    m = report["machine"]
    lines = [
        "# Sweep throughput: 2 Dask workers against 1",
        "",
        f"{report['cases']} seed-like cases (the paper's experiment on a 5 x 4 grid of joint "
        "targets, hp-adaptive Radau, tolerance 1e-3, data files written, no figures); "
        f"median of {report['rounds']} alternating rounds on warm clusters. Machine: "
        f"{m['cpus']} CPUs, {m['platform']}, Python {m['python']}; load average "
        f"{m['load_average_before'][0]:.2f} before, {m['load_average_after'][0]:.2f} after "
        "(the machine is shared). What two processes could get at the time (pure-Python "
        "work, 2 processes against 1): "
        f"{m['two_process_ceiling_before']:.2f}x before, {m['two_process_ceiling_after']:.2f}x "
        "after.",
        "",
        "| mode | median wall (s) | min-max (s) | cases/s | mean case wall (s) | client CPU (s) "
        "| workers used |",
        "|---|---|---|---|---|---|---|",
    ]
    for mode, s in report["modes"].items():
        lines.append(
            f"| {mode} | {s['median_wall_s']:.2f} | {s['min_wall_s']:.2f}-{s['max_wall_s']:.2f} "
            f"| {s['cases_per_s']:.2f} | {s['mean_case_wall_s']:.3f} | {s['client_cpu_s']:.2f} "
            f"| {s['workers_used']} |"
        )
    per_round = ", ".join(f"{r:.2f}" for r in report["ratio_2_vs_1_worker_per_round"])
    e2e = report["end_to_end_wall_s"]
    lines += [
        "",
        f"**Throughput, 2 workers / 1 worker: {report['throughput_ratio_2_vs_1_worker']:.2f}x** "
        f"(per round: {per_round}; target >= {report['target_ratio']}x). "
        f"2 workers / in process: {report['throughput_ratio_2_workers_vs_in_process']:.2f}x.",
        "",
        f"Cluster start-up (not in the times above): 1 worker "
        f"{report['cluster_start_s']['1 worker']:.2f} s, 2 workers "
        f"{report['cluster_start_s']['2 workers']:.2f} s, plus the first case on each worker "
        "(importing freefloat, building the robot). End to end, as `freefloat sweep` runs "
        "(one run each, after the rounds, so under the 'after' conditions): in "
        f"process {e2e['in process']:.2f} s, 2 workers starting their own cluster "
        f"{e2e['2 workers (own cluster)']:.2f} s.",
        "",
        f"Every mode gives the same objectives (largest difference "
        f"{report['max_objective_difference']:.1e}). 'mean case wall' is the solve + simulation "
        "time of one case as its worker measured it: when it grows with two workers, the two "
        "cores are shared with other load.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
