"""Mesh-refinement benchmark: every library problem x the adaptive refiners, and the targets.

Run with ``.venv/bin/python benchmarks/refinement.py`` (about ten minutes on two cores; ``--quick``
runs one repeat and skips the studies). Not part of the test suite. Sections:

1. **table**: every library problem with :class:`~freefloat.HPAdaptive` and
   :class:`~freefloat.PHAdaptive` at mesh tolerance 1e-6 (defaults otherwise, default initial
   mesh, cold start from the problem's guess, IPOPT tol 1e-8): status, mesh iterations, final
   points, ``|J - J*| / |J*|``, total time, IPOPT time on the final mesh, the loop-overhead
   ratio (total / final-mesh IPOPT time), and where the time goes (transcription, IPOPT solver
   creation, IPOPT, estimation).
2. **targets**: whole-process times (``python -c`` in a subprocess: interpreter start, ``import
   freefloat``, solve, exit) of hyper-sensitive (t_f = 10,000, tolerance 1e-7, default refiner)
   and the free-flying robot (tolerance 1e-6, default refiner), and of ``import freefloat`` /
   ``import casadi`` alone.
3. **warm**: warm start ``False`` / ``"primal"`` / ``"primal-dual"`` with both refiners: IPOPT
   iterations and time, summed over the library.
4. **rmax**: :class:`~freefloat.HPAdaptive` with ``r_max`` from 1.5 to 20 over the library.
5. **profile**: how many CasADi Functions and IPOPT solvers are created per mesh iteration (the
   mesh-independent ones must be built once per problem).

Times are medians of ``--repeats`` runs (wall clock; CPU time of the process next to it, which
other load on the machine disturbs less). Results: ``benchmarks/results/refinement.md`` and
``.json``, written atomically.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

import freefloat as ff
from freefloat.io.atomic import write_text
from freefloat.problems import all_problems, get
from freefloat.refinement import DEFAULT_REFINER, get_refiner

RESULTS = Path(__file__).resolve().parent / "results"
TOLERANCE = 1e-6
ACCURACY = {"smooth": 1e-6, "bang-bang": 1e-5, "singular": 1e-5, "state-constrained": 1e-5}
LIMITS = ff.Limits(max_mesh_iterations=30, max_points=20_000, max_wall_time=120.0)
R_MAX = (1.5, 2.0, 3.0, 5.0, 10.0, 20.0)
REFINER_LABELS = {"hp-adaptive": "HPAdaptive", "ph-adaptive": "PHAdaptive"}


def solve_case(name: str, refiner: str, **options: Any) -> dict[str, Any]:
    """One adaptive solve of a library problem; what the table reports."""
    spec = get(name)
    problem = spec.build()
    warm = options.pop("warm_start", True)
    ref = get_refiner(refiner, tolerance=options.pop("tolerance", TOLERANCE), **options)
    cpu = time.process_time()
    result = ff.solve(problem, refiner=ref, limits=LIMITS, warm_start=warm)
    cpu = time.process_time() - cpu
    rows = result.history
    last = rows[-1]
    final_ipopt = last.solve_time
    return {
        "problem": name,
        "kind": spec.kind,
        "refiner": refiner,
        "status": result.status.value,
        "message": result.message,
        "mesh_iterations": len(rows),
        "points": last.n_points,
        "intervals": last.n_intervals,
        "rel_error": spec.relative_error(result.objective),
        "accurate": spec.relative_error(result.objective) <= ACCURACY[spec.kind],
        "total_time": result.wall_time,
        "cpu_time": cpu,
        "final_ipopt_time": final_ipopt,
        "final_mesh_time": last.total_time,
        "overhead_ratio": result.wall_time / final_ipopt if final_ipopt > 0 else float("inf"),
        "ipopt_iterations": sum(r.ipopt_iterations for r in rows),
        "transcribe_time": sum(r.transcribe_time for r in rows),
        "creation_time": sum(r.build_time - r.transcribe_time for r in rows),
        "ipopt_time": sum(r.solve_time for r in rows),
        "estimate_time": sum(r.estimate_time for r in rows),
    }


def median_case(name: str, refiner: str, repeats: int, **options: Any) -> dict[str, Any]:
    """Median times over ``repeats`` solves (the mesh sequence is deterministic)."""
    runs = [solve_case(name, refiner, **dict(options)) for _ in range(repeats)]
    out = dict(runs[0])
    for key in (
        "total_time",
        "cpu_time",
        "final_ipopt_time",
        "final_mesh_time",
        "transcribe_time",
        "creation_time",
        "ipopt_time",
        "estimate_time",
    ):
        out[key] = statistics.median(r[key] for r in runs)
    out["overhead_ratio"] = out["total_time"] / out["final_ipopt_time"]
    out["repeats"] = repeats
    return out


def section_table(repeats: int) -> list[dict[str, Any]]:
    rows = []
    for spec in all_problems():
        for refiner in REFINER_LABELS:
            row = median_case(spec.name, refiner, repeats)
            rows.append(row)
            print(
                f"  {spec.name:24s} {REFINER_LABELS[refiner]:10s} {row['status']:18s} "
                f"it {row['mesh_iterations']:2d} pts {row['points']:5d} "
                f"rel {row['rel_error']:.1e} t {row['total_time']:6.2f} s "
                f"ratio {row['overhead_ratio']:7.1f}",
                flush=True,
            )
    return rows


TARGET_SCRIPT = """
import json, sys, time
start = time.perf_counter()
import freefloat as ff
from freefloat.refinement import get_refiner
imported = time.perf_counter()
spec = ff.problems.get({name!r})
result = ff.solve(spec.build(), refiner=get_refiner("default", tolerance={tolerance!r}))
print(json.dumps({{
    "status": result.status.value, "iterations": len(result.history),
    "points": result.history[-1].n_points, "rel_error": spec.relative_error(result.objective),
    "import_time": imported - start, "solve_time": result.wall_time,
}}))
"""


def whole_process(code: str, repeats: int) -> dict[str, Any]:
    """Median wall and CPU time of ``python -c code`` (start to exit), and its last JSON line."""
    walls, cpus, payload = [], [], {}
    for _ in range(repeats):
        before = os.times()
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        )
        walls.append(time.perf_counter() - start)
        after = os.times()
        cpus.append(
            (after.children_user - before.children_user)
            + (after.children_system - before.children_system)
        )
        lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
        if lines:
            payload = json.loads(lines[-1])
    return {
        "wall": statistics.median(walls),
        "wall_min": min(walls),
        "cpu": statistics.median(cpus),
        "runs": repeats,
        **payload,
    }


def section_targets(repeats: int) -> dict[str, Any]:
    out = {
        "python": whole_process("pass", repeats),
        "import casadi": whole_process("import casadi", repeats),
        "import freefloat": whole_process("import freefloat", repeats),
        "hyper_sensitive_10000": whole_process(
            TARGET_SCRIPT.format(name="hyper_sensitive_10000", tolerance=1e-7), repeats
        ),
        "free_flying_robot": whole_process(
            TARGET_SCRIPT.format(name="free_flying_robot", tolerance=1e-6), repeats
        ),
    }
    for key, value in out.items():
        print(
            f"  {key:24s} wall {value['wall']:.3f} s (min {value['wall_min']:.3f}) "
            f"cpu {value['cpu']:.3f} s {value.get('iterations', '')} {value.get('points', '')}"
        )
    return out


def section_warm(repeats: int) -> list[dict[str, Any]]:
    rows = []
    for refiner in REFINER_LABELS:
        for mode in (False, "primal", "primal-dual"):
            cases = [
                median_case(spec.name, refiner, repeats, warm_start=mode) for spec in all_problems()
            ]
            row = {
                "refiner": refiner,
                "warm_start": str(mode),
                "solved": sum(c["status"] == "solved" for c in cases),
                "ipopt_iterations": sum(c["ipopt_iterations"] for c in cases),
                "ipopt_time": sum(c["ipopt_time"] for c in cases),
                "total_time": sum(c["total_time"] for c in cases),
                "mesh_iterations": sum(c["mesh_iterations"] for c in cases),
                "per_problem": {
                    c["problem"]: (c["ipopt_iterations"], c["mesh_iterations"]) for c in cases
                },
            }
            rows.append(row)
            print(
                f"  {refiner:12s} {row['warm_start']:12s} solved {row['solved']:2d} "
                f"ipopt it {row['ipopt_iterations']:5d} ipopt {row['ipopt_time']:6.2f} s "
                f"total {row['total_time']:6.2f} s",
                flush=True,
            )
    return rows


def section_rmax() -> list[dict[str, Any]]:
    rows = []
    for r_max in R_MAX:
        cases = [solve_case(spec.name, "hp-adaptive", r_max=r_max) for spec in all_problems()]
        row = {
            "r_max": r_max,
            "solved": sum(c["status"] == "solved" for c in cases),
            "accurate": sum(c["accurate"] for c in cases),
            "mesh_iterations": sum(c["mesh_iterations"] for c in cases),
            "points": sum(c["points"] for c in cases),
            "total_time": sum(c["total_time"] for c in cases),
            "per_problem": {
                c["problem"]: (c["status"], c["mesh_iterations"], c["points"]) for c in cases
            },
        }
        rows.append(row)
        print(
            f"  r_max {r_max:5.1f} solved {row['solved']:2d} accurate {row['accurate']:2d} "
            f"mesh it {row['mesh_iterations']:4d} points {row['points']:6d} "
            f"time {row['total_time']:6.2f} s",
            flush=True,
        )
    return rows


def section_profile() -> list[dict[str, Any]]:
    """CasADi objects created per mesh iteration, from a profile of the loop."""
    rows = []
    for name, tolerance in (("hyper_sensitive_10000", 1e-7), ("free_flying_robot", 1e-6)):
        problem = get(name).build()
        problem.phases[0].functions  # noqa: B018  (built when the phase was declared)
        profile = cProfile.Profile()
        profile.enable()
        result = ff.solve(problem, refiner=get_refiner("default", tolerance=tolerance))
        profile.disable()
        stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
        counts: dict[str, int] = {"nlpsol": 0, "Function.map": 0, "Phase.functions built": 0}
        for (filename, _, function), (calls, *_rest) in stats.items():
            where = f"{Path(filename).name}:{function}"
            for label, key in (
                ("nlpsol", "casadi.py:nlpsol"),
                ("Function.map", "casadi.py:map"),
                ("Phase.functions built", "phase.py:functions"),
            ):
                if where == key:
                    counts[label] = counts.get(label, 0) + calls
        total = result.wall_time
        rows.append(
            {
                "problem": name,
                "mesh_iterations": len(result.history),
                "counts": counts,
                "share_transcribe": sum(r.transcribe_time for r in result.history) / total,
                "share_creation": sum(r.build_time - r.transcribe_time for r in result.history)
                / total,
                "share_ipopt": sum(r.solve_time for r in result.history) / total,
                "share_estimate": sum(r.estimate_time for r in result.history) / total,
            }
        )
        print(f"  {name}: {rows[-1]}", flush=True)
    return rows


def markdown(report: dict[str, Any]) -> str:
    lines = [
        "# Mesh refinement benchmark",
        "",
        f"Machine: {report['machine']}. Python {report['python']}, CasADi {report['casadi']}, "
        f"IPOPT with MUMPS. Mesh tolerance {TOLERANCE:g} (hyper-sensitive target: 1e-7), IPOPT "
        "tol 1e-8, default initial mesh (10 intervals of 4 points), cold start from the guess, "
        f"default options of each refiner. Times: median of {report['repeats']} runs, seconds.",
        "",
    ]
    if report.get("table"):
        lines += [
            "## Every library problem",
            "",
            "ratio = total time / IPOPT time on the final mesh (the loop-overhead "
            "target is <= 2). Shares: transcription / IPOPT solver creation / IPOPT / "
            "estimation, in % of the total.",
            "",
            "| problem | kind | refiner | status | mesh it. | points | \\|J-J*\\|/\\|J*\\| | "
            "total | final-mesh IPOPT | ratio | IPOPT it. | shares % |",
            "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
        ]
        for r in report["table"]:
            total = r["total_time"]
            shares = "/".join(
                f"{100 * r[k] / total:.0f}"
                for k in ("transcribe_time", "creation_time", "ipopt_time", "estimate_time")
            )
            ok = "" if r["accurate"] else " (!)"
            lines.append(
                f"| {r['problem']} | {r['kind']} | {REFINER_LABELS[r['refiner']]} | "
                f"{r['status']} | {r['mesh_iterations']} | {r['points']} | "
                f"{r['rel_error']:.1e}{ok} | {total:.3f} | {r['final_ipopt_time']:.4f} | "
                f"{r['overhead_ratio']:.1f} | {r['ipopt_iterations']} | {shares} |"
            )
        lines += ["", "(!) marks an objective error above the bound for its kind.", ""]
    if report.get("targets"):
        t = report["targets"]
        hs, ffr = t["hyper_sensitive_10000"], t["free_flying_robot"]
        lines += [
            "## Targets (whole process: interpreter start to exit)",
            "",
            "| case | wall (median) | wall (min) | CPU | mesh it. | points | "
            "\\|J-J*\\|/\\|J*\\| | target |",
            "|---|---:|---:|---:|---:|---:|---:|---|",
            f"| `python -c pass` | {t['python']['wall']:.3f} | {t['python']['wall_min']:.3f} | "
            f"{t['python']['cpu']:.3f} | | | | |",
            f"| `import casadi` | {t['import casadi']['wall']:.3f} | "
            f"{t['import casadi']['wall_min']:.3f} | {t['import casadi']['cpu']:.3f} | | | | |",
            f"| `import freefloat` | {t['import freefloat']['wall']:.3f} | "
            f"{t['import freefloat']['wall_min']:.3f} | {t['import freefloat']['cpu']:.3f} | "
            "| | | |",
            f"| hyper-sensitive 10,000, 1e-7, {DEFAULT_REFINER} | {hs['wall']:.3f} | "
            f"{hs['wall_min']:.3f} | {hs['cpu']:.3f} | {hs['iterations']} | {hs['points']} | "
            f"{hs['rel_error']:.1e} | <= 8 it., <= 150 pts, <= 1.0 s |",
            f"| free-flying robot, 1e-6, {DEFAULT_REFINER} | {ffr['wall']:.3f} | "
            f"{ffr['wall_min']:.3f} | {ffr['cpu']:.3f} | {ffr['iterations']} | "
            f"{ffr['points']} | {ffr['rel_error']:.1e} | <= 12 it., <= 3 s |",
            "",
        ]
    if report.get("warm"):
        lines += [
            "## Warm start (summed over the library)",
            "",
            "| refiner | warm start | solved | IPOPT iterations | IPOPT time | total time | "
            "mesh it. |",
            "|---|---|---:|---:|---:|---:|---:|",
        ]
        for r in report["warm"]:
            lines.append(
                f"| {REFINER_LABELS[r['refiner']]} | {r['warm_start']} | {r['solved']} | "
                f"{r['ipopt_iterations']} | {r['ipopt_time']:.2f} | {r['total_time']:.2f} | "
                f"{r['mesh_iterations']} |"
            )
        lines.append("")
    if report.get("rmax"):
        lines += [
            "## HPAdaptive: sensitivity to r_max (summed over the library)",
            "",
            "| r_max | solved | accurate | mesh it. | final points | time |",
            "|---:|---:|---:|---:|---:|---:|",
        ]
        for r in report["rmax"]:
            lines.append(
                f"| {r['r_max']:g} | {r['solved']} | {r['accurate']} | {r['mesh_iterations']} "
                f"| {r['points']} | {r['total_time']:.2f} |"
            )
        lines += ["", "Per problem (status, mesh iterations, points):", ""]
        names = list(report["rmax"][0]["per_problem"])
        lines.append(
            "| problem | " + " | ".join(f"r_max {r['r_max']:g}" for r in report["rmax"]) + " |"
        )
        lines.append("|---|" + "---|" * len(report["rmax"]))
        for name in names:
            cells = []
            for r in report["rmax"]:
                status, it, pts = r["per_problem"][name]
                mark = "" if status == "solved" else "*"
                cells.append(f"{it}/{pts}{mark}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines += ["", "(* tolerance not met within the limits)", ""]
    if report.get("profile"):
        lines += ["## What is built per mesh iteration", ""]
        for r in report["profile"]:
            lines.append(
                f"* {r['problem']}: {r['mesh_iterations']} mesh iterations; calls: "
                + ", ".join(f"{k} {v}" for k, v in sorted(r["counts"].items()))
                + f"; time shares: transcription {100 * r['share_transcribe']:.0f}%, solver "
                f"creation {100 * r['share_creation']:.0f}%, IPOPT {100 * r['share_ipopt']:.0f}%, "
                f"estimation {100 * r['share_estimate']:.0f}%"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--process-repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="one repeat, no studies")
    parser.add_argument(
        "--sections",
        default="table,targets,warm,rmax,profile",
        help="comma-separated subset of table,targets,warm,rmax,profile",
    )
    parser.add_argument("--output", default=str(RESULTS / "refinement"))
    # --sections profile (say) re-runs one section and keeps the others from the last JSON.
    args = parser.parse_args(argv)
    repeats = 1 if args.quick else args.repeats
    sections = {"table", "targets"} if args.quick else set(args.sections.split(","))
    report: dict[str, Any] = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}",
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "freefloat": ff.__version__,
        "numpy": np.__version__,
        "repeats": repeats,
        "tolerance": TOLERANCE,
    }
    steps = [
        ("table", lambda: section_table(repeats)),
        ("targets", lambda: section_targets(1 if args.quick else args.process_repeats)),
        ("warm", lambda: section_warm(1)),
        ("rmax", section_rmax),
        ("profile", section_profile),
    ]
    out = Path(args.output)
    previous = out.with_suffix(".json")
    if previous.exists() and not args.quick:
        # Sections not run this time keep their last results (each records its own runs).
        old = json.loads(previous.read_text(encoding="utf-8"))
        report.update({k: v for k, v in old.items() if k in {n for n, _ in steps} - sections})
    for name, run in steps:
        if name in sections:
            print(f"[{name}]", flush=True)
            report[name] = run()
    write_text(out.with_suffix(".json"), json.dumps(report, indent=1, default=str) + "\n")
    text = markdown(report)
    write_text(out.with_suffix(".md"), text + "\n")
    print(text)


if __name__ == "__main__":
    main()
