"""Scale studies: cost against collocation points (a) and against degrees of freedom (b).

**(a) points.**
Fixed meshes (no refinement) of hyper-sensitive (t_f = 10,000, degree 10) and of the 7-DOF
FFSM (``examples/satellite_iiwa14_reach.toml``, degree 6, node derivatives compiled to C), from
50 to 20,000 collocation points.
Every size is solved in a fresh process (``--worker``), which reports its peak resident memory;
IPOPT is capped at ``--max-iter`` iterations because the quantity studied is the time *per*
iteration, not the number of iterations. The log-log slope of IPOPT time per iteration against
points is fitted over the sizes that finished (the issue asks for no worse than linear, slope <= 1).

**(b) degrees of freedom.** Planar chains of 2 to 14 joints on the seed robot's base (links of
3 kg, 0.25 kg m^2, a = b = 0.25 m; rest to rest from q = 0.1 to 0.4 rad in 4 s, cost effort +
base rotation) and the spatial 7-DOF and 14-DOF (dual-arm) satellites of ``examples/``, all on
one fixed mesh of 8 intervals of degree 6: robot build (the CasADi Functions of the dynamics),
problem and NLP build, IPOPT time and time per iteration, each in a fresh process; log-log slopes
against the number of joints.

Run: ``.venv/bin/python benchmarks/scale.py [--quick]``; writes ``benchmarks/results/scale.md``,
``scale.json``, ``scale.png`` (points) and ``scale_dof.png`` (joints); ``--replot`` redraws the
plots from ``scale.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results"
SIZES = {
    "hyper_sensitive_10000": (50, 100, 200, 500, 1000, 2000, 5000, 10000, 20000),
    "iiwa14_reach": (48, 96, 198, 498, 996, 1998, 4998, 9996, 19998),
}
DEGREES = {"hyper_sensitive_10000": 10, "iiwa14_reach": 6}
CHAINS = (2, 3, 4, 6, 8, 10, 12, 14)
JIT_CACHE = HERE / ".cache" / "jit"
"""Compiled node derivatives of the 7-DOF FFSM (shared with ``benchmarks/derivatives.py``)."""


def warm_jit_cache() -> float:
    """Compile the 7-DOF FFSM's node derivatives before timing (seconds; 0 when cached)."""
    import freefloat as ff
    from freefloat.io.build import build_robot, build_task
    from freefloat.io.config import load_config
    from freefloat.transcription.derivatives import evaluated_functions

    config = load_config(ROOT / "examples" / "satellite_iiwa14_reach.toml")
    phase = build_task(config, build_robot(config)).problem().phases[0]
    start = time.perf_counter()
    evaluated_functions(phase, ff.Derivatives(jit=True, cache_dir=JIT_CACHE))
    return time.perf_counter() - start


SPATIAL = {7: "satellite_iiwa14_reach.toml", 14: "dual_arm_satellite.toml"}


def dof_worker(kind: str, joints: int, max_iter: int) -> dict[str, Any]:
    """Build and solve one robot of the DOF study on the fixed mesh (8 intervals of degree 6)."""
    start = time.perf_counter()
    import freefloat as ff
    from freefloat.models.constructors import planar_chain
    from freefloat.planning import PointToPoint, Weights

    imported = time.perf_counter()
    if kind == "planar":
        robot = planar_chain(
            [40.0] + [3.0] * joints,
            [6.67] + [0.25] * joints,
            [0.5] + [0.25] * joints,
            [0.5] + [0.25] * joints,
            name=f"chain{joints}",
        )
        _ = robot.functions.joint_accelerations  # build the dynamics now, to time it alone
        robot_built = time.perf_counter()
        task = PointToPoint(
            robot,
            q0=[0.1] * joints,
            qf=[0.4] * joints,
            qd0=[0.0] * joints,
            qdf=[0.0] * joints,
            tf=4.0,
            weights=Weights(time=0.0, effort=1.0, base=1.0),
        )
    else:
        from freefloat.io.build import build_robot, build_task
        from freefloat.io.config import load_config

        config = load_config(ROOT / "examples" / SPATIAL[joints])
        robot = build_robot(config)
        _ = robot.functions.joint_accelerations
        robot_built = time.perf_counter()
        task = build_task(config, robot)
    problem = task.problem()
    built = time.perf_counter()
    result = ff.solve(problem, ff.Mesh.uniform(8, 6), ipopt={"max_iter": max_iter})
    row = result.history[-1]
    return {
        "kind": kind,
        "joints": joints,
        "variables": int(row.n_variables),
        "status": result.status.value,
        "import_s": imported - start,
        "robot_build_s": robot_built - imported,
        "problem_build_s": built - robot_built,
        "nlp_build_s": row.build_time,
        "ipopt_s": row.solve_time,
        "ipopt_iterations": row.ipopt_iterations,
        "ipopt_per_iteration_s": row.solve_time / max(1, row.ipopt_iterations),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def run_worker(argv: list[str], timeout: float) -> dict[str, Any] | str:
    """One worker process: its RESULT, or why there is none."""
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return f"timeout ({timeout:g} s)"
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
    if not lines:
        return "error: " + ((done.stderr.strip().splitlines() or ["no output"])[-1])
    return json.loads(lines[-1][len("RESULT ") :])


def dof_study(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Part (b): one process per robot."""
    rows: list[dict[str, Any]] = []
    cases = [("planar", n) for n in CHAINS] + [("spatial", n) for n in SPATIAL]
    for kind, joints in cases:
        argv = [sys.executable, __file__, "--dof-worker", kind, str(joints)]
        out = run_worker([*argv, "--max-iter", str(args.max_iter)], args.timeout)
        rows.append(
            out if isinstance(out, dict) else {"kind": kind, "joints": joints, "status": out}
        )
        print(rows[-1], flush=True)
    return rows


def dof_lines(rows: list[dict[str, Any]]) -> list[str]:
    """Markdown of part (b)."""
    lines = [
        "",
        "## (b) Build and solve time against degrees of freedom",
        "",
        "Fixed mesh of 8 intervals of degree 6 (48 points); one fresh process per robot.",
        "",
        "| robot | joints | variables | robot build (s) | problem build (s) | NLP build (s) "
        "| IPOPT (s) | IPOPT it. | s/it. | status |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        if "ipopt_s" not in r:
            lines.append(f"| {r['kind']} | {r['joints']} | | | | | | | | {r['status']} |")
            continue
        lines.append(
            f"| {r['kind']} | {r['joints']} | {r['variables']} | {r['robot_build_s']:.2f} | "
            f"{r['problem_build_s']:.2f} | {r['nlp_build_s']:.2f} | {r['ipopt_s']:.2f} | "
            f"{r['ipopt_iterations']} | {r['ipopt_per_iteration_s']:.4f} | {r['status']} |"
        )
    planar = [r for r in rows if r.get("kind") == "planar" and "ipopt_s" in r]
    n = [r["joints"] for r in planar]
    lines += [
        "",
        "Log-log slopes against joints, planar chains: robot build "
        f"{slope(n, [r['robot_build_s'] for r in planar]):.2f}, NLP build "
        f"{slope(n, [r['nlp_build_s'] for r in planar]):.2f}, IPOPT time per iteration "
        f"{slope(n, [r['ipopt_per_iteration_s'] for r in planar]):.2f}.",
    ]
    return lines


def worker(name: str, points: int, max_iter: int) -> dict[str, Any]:
    """Solve ``name`` once on a fixed uniform mesh of about ``points`` collocation points."""
    start = time.perf_counter()
    import freefloat as ff

    imported = time.perf_counter()
    degree = DEGREES[name]
    mesh = ff.Mesh.uniform(max(1, points // degree), degree)
    if name == "iiwa14_reach":
        from freefloat.io.build import build_robot, build_task
        from freefloat.io.config import load_config

        config = load_config(ROOT / "examples" / "satellite_iiwa14_reach.toml")
        problem = build_task(config, build_robot(config)).problem()
    else:
        problem = ff.problems.get(name).build()
    built = time.perf_counter()
    derivatives = ff.Derivatives(jit=True, cache_dir=JIT_CACHE) if name == "iiwa14_reach" else None
    result = ff.solve(problem, mesh, ipopt={"max_iter": max_iter}, derivatives=derivatives)
    solved = time.perf_counter()
    row = result.history[-1]
    iterations = max(1, row.ipopt_iterations)
    return {
        "problem": name,
        "points": int(row.n_points),
        "variables": int(row.n_variables),
        "constraints": int(row.n_constraints),
        "status": result.status.value,
        "import_s": imported - start,
        "problem_build_s": built - imported,
        "nlp_build_s": row.build_time,
        "ipopt_s": row.solve_time,
        "ipopt_iterations": row.ipopt_iterations,
        "ipopt_per_iteration_s": row.solve_time / iterations,
        "solve_total_s": solved - built,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def slope(x: list[float], y: list[float]) -> float:
    """Least-squares slope of ``log y`` against ``log x`` (nan with fewer than 3 points)."""
    if len(x) < 3:
        return float("nan")
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def main() -> int:
    """Run every size in a subprocess, fit the slopes, write table, JSON and plot."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--worker", nargs=2, metavar=("PROBLEM", "POINTS"))
    parser.add_argument("--max-iter", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per size")
    parser.add_argument("--quick", action="store_true", help="sizes up to 2,000 points")
    parser.add_argument("--dof-worker", nargs=2, metavar=("KIND", "JOINTS"))
    parser.add_argument("--part", choices=("points", "dof", "all"), default="all")
    parser.add_argument("--replot", action="store_true", help="redraw the plots from scale.json")
    parser.add_argument("--warm-jit", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.warm_jit:
        print(f"{warm_jit_cache():.3f}")
        return 0
    if args.replot:
        saved = json.loads((RESULTS / "scale.json").read_text(encoding="utf-8"))
        plot(saved["rows"])
        plot_dof(saved["dof_rows"])
        return 0
    if args.worker:
        print("RESULT " + json.dumps(worker(args.worker[0], int(args.worker[1]), args.max_iter)))
        return 0
    if args.dof_worker:
        kind, joints = args.dof_worker[0], int(args.dof_worker[1])
        print("RESULT " + json.dumps(dof_worker(kind, joints, args.max_iter)))
        return 0
    from freefloat.io.atomic import write_json, write_text

    load_before = os.getloadavg()
    # In its own process: a worker's ru_maxrss starts from its parent's resident size (fork),
    # so the parent must stay small for the memory column to mean anything.
    compile_s = 0.0
    if args.part != "dof":
        warm = subprocess.run(
            [sys.executable, __file__, "--warm-jit"], capture_output=True, text=True, cwd=ROOT
        )
        compile_s = float(warm.stdout.split()[-1]) if warm.returncode == 0 else float("nan")
    previous = json.loads((RESULTS / "scale.json").read_text()) if args.part != "all" else {}
    rows: list[dict[str, Any]] = []
    if args.part == "dof":
        rows = previous.get("rows", [])
        compile_s = previous.get("meta", {}).get("jit_compile_s", 0.0)
    for name, sizes in SIZES.items() if args.part != "dof" else ():
        for points in sizes:
            if args.quick and points > 2000:
                continue
            argv = [sys.executable, __file__, "--worker", name, str(points)]
            argv += ["--max-iter", str(args.max_iter)]
            try:
                done = subprocess.run(
                    argv, capture_output=True, text=True, timeout=args.timeout, cwd=ROOT
                )
            except subprocess.TimeoutExpired:
                rows.append({"problem": name, "points": points, "status": "timeout"})
                print(name, points, "timeout", flush=True)
                break  # larger sizes would time out too
            lines = [ln for ln in done.stdout.splitlines() if ln.startswith("RESULT ")]
            if not lines:
                tail = done.stderr.strip().splitlines()[-1:] or ["no output"]
                rows.append({"problem": name, "points": points, "status": f"error: {tail[0]}"})
                print(name, points, rows[-1]["status"], flush=True)
                break
            rows.append(json.loads(lines[-1][len("RESULT ") :]))
            print(
                {
                    k: rows[-1][k]
                    for k in (
                        "problem",
                        "points",
                        "nlp_build_s",
                        "ipopt_per_iteration_s",
                        "peak_rss_mb",
                    )
                },
                flush=True,
            )
    fits = {}
    for name in SIZES:
        ok = [r for r in rows if r["problem"] == name and "ipopt_s" in r]
        pts = [r["points"] for r in ok]
        fits[name] = {
            "ipopt_per_iteration": slope(pts, [r["ipopt_per_iteration_s"] for r in ok]),
            "nlp_build": slope(pts, [r["nlp_build_s"] for r in ok]),
            "peak_rss": slope(pts, [r["peak_rss_mb"] for r in ok]),
        }
    meta = {
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}",
        "load_before": list(load_before),
        "load_after": list(os.getloadavg()),
        "max_iter": args.max_iter,
        "jit_compile_s": compile_s,
    }
    # A partial run keeps the other part's rows from the last scale.json.
    dof_rows = dof_study(args) if args.part != "points" else previous.get("dof_rows", [])
    meta["load_after"] = list(os.getloadavg())
    payload = {"meta": meta, "rows": rows, "slopes": fits, "dof_rows": dof_rows}
    write_json(RESULTS / "scale.json", payload)
    lines = [
        "# Scale: fixed meshes, 50 to 20,000 collocation points",
        "",
        f"Machine: {meta['machine']}; shared (load average {load_before[0]:.2f} before, "
        f"{meta['load_after'][0]:.2f} after). One fresh process per size; IPOPT capped at "
        f"{args.max_iter} iterations (time per iteration is the measure). Hyper-sensitive: "
        "uniform intervals of degree 10; 7-DOF FFSM (iiwa14 reach): degree 6, node derivatives "
        f"compiled to C (`Derivatives(jit=True)`; compiled once before timing: {compile_s:.1f} s, "
        "0 when already cached). Peak RSS is the worker's maximum resident memory.",
        "",
        "| problem | points | variables | NLP build (s) | IPOPT it. | IPOPT s/it. | peak RSS (MB) "
        "| status |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        if "ipopt_s" not in r:
            lines.append(f"| {r['problem']} | {r['points']} | | | | | | {r['status']} |")
            continue
        lines.append(
            f"| {r['problem']} | {r['points']} | {r['variables']} | {r['nlp_build_s']:.2f} | "
            f"{r['ipopt_iterations']} | {r['ipopt_per_iteration_s']:.4f} | "
            f"{r['peak_rss_mb']:.0f} | {r['status']} |"
        )
    lines += ["", "Log-log slopes against points (1 = linear):", ""]
    for name, fit in fits.items():
        lines.append(
            f"* {name}: IPOPT time per iteration {fit['ipopt_per_iteration']:.2f}, NLP build "
            f"{fit['nlp_build']:.2f}, peak memory {fit['peak_rss']:.2f}"
        )
    lines += dof_lines(dof_rows)
    write_text(RESULTS / "scale.md", "\n".join(lines) + "\n")
    plot(rows)
    if dof_rows:
        plot_dof(dof_rows)
    return 0


def plot(rows: list[dict[str, Any]]) -> None:
    """``results/scale.png``: build time, IPOPT time per iteration and memory, log-log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    keys = (
        ("nlp_build_s", "NLP build (s)"),
        ("ipopt_per_iteration_s", "IPOPT s / iteration"),
        ("peak_rss_mb", "peak RSS (MB)"),
    )
    for ax, (key, label) in zip(axes, keys, strict=True):
        for name in SIZES:
            ok = [r for r in rows if r["problem"] == name and key in r]
            ax.loglog([r["points"] for r in ok], [r[key] for r in ok], "o-", label=name)
        ax.set_xlabel("collocation points")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(RESULTS / "scale.png", dpi=120)
    plt.close(fig)


def plot_dof(rows: list[dict[str, Any]]) -> None:
    """``results/scale_dof.png``: robot build, NLP build and IPOPT time per iteration vs joints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    keys = (
        ("robot_build_s", "robot build (s)"),
        ("nlp_build_s", "NLP build (s)"),
        ("ipopt_per_iteration_s", "IPOPT s / iteration"),
    )
    for ax, (key, label) in zip(axes, keys, strict=True):
        for kind, marker in (("planar", "o-"), ("spatial", "s")):
            ok = [r for r in rows if r.get("kind") == kind and key in r]
            ax.loglog([r["joints"] for r in ok], [r[key] for r in ok], marker, label=kind)
        ax.set_xlabel("joints")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    fig.suptitle("48 collocation points (8 intervals of degree 6)")
    fig.tight_layout()
    fig.savefig(RESULTS / "scale_dof.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
