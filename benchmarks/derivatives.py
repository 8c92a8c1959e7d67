"""How the NLP's derivatives are computed, before and after, in the same run.

Three ways to evaluate the exact Jacobian, objective gradient and Hessian of the Lagrangian:

* ``graph``: CasADi differentiates the whole (mapped) NLP graph on every mesh (freefloat before
  this change; the constraint Jacobian already split into its constant linear part);
* ``nodes``: per-node SX derivative Functions built once per phase, mapped and scattered
  (``freefloat.transcription.derivatives``, the default), in CasADi's virtual machine;
* ``nodes+jit``: the same Functions compiled to C with the system compiler (``-O1``), in batches
  of nodes in the processor's vectors (``batch="auto"``, :mod:`freefloat.transcription.simd`),
  or one node a call (``batch=1``), optionally evaluated by 2 threads.

**Part 1, per node.** Seconds per node of the Jacobian and Hessian on a mesh of 8 intervals of
degree 6, read from IPOPT's own timers over a capped solve (``t_wall_nlp_jac_g`` /
``n_call_nlp_jac_g``), for the seed two-link arm, the 7-DOF satellite arm and the 14-DOF dual
arm; and the one-off compile time (into an empty cache) with the SX instruction counts.

**Part 2, end to end.** Whole solves with refinement (the configs of ``examples/``), wall time
from ``freefloat.solve`` including the transcription of every mesh: the seed FFSM at 1e-6
(hp-adaptive, median of 5, alternated) and the 7-DOF reach at 1e-4 (ph-adaptive, once each):
``graph``, ``nodes``, ``nodes+jit`` with a cold cache (compile included) and with the warm
cache, and ``nodes+jit`` with 2 threads.

The 14-joint arm's compile (about 4 minutes of gcc at ``-O1``) is left out of part 1 unless
``--dual-arm-jit``, and the 7-DOF reach with ``graph`` derivatives (2.5 to 4 minutes: its
IPOPT path differs, 725-1406 iterations) out of part 2 unless ``--graph-spatial``; part 1 has
the graph baseline of every robot, per node, in the same run. Both were measured with the
flags (results quoted in ``docs/benchmarks.md``), and ``make bench`` stays under 30 minutes.

Run: ``.venv/bin/python benchmarks/derivatives.py [--quick] [--dual-arm-jit]``; writes
``benchmarks/results/derivatives.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import freefloat as ff
from freefloat.io.atomic import write_json, write_text
from freefloat.io.build import build_robot, build_setup, build_task
from freefloat.io.config import load_config
from freefloat.nlp import NLPSolver
from freefloat.transcription import transcribe
from freefloat.transcription.derivatives import node_functions
from freefloat.transcription.simd import native_batch

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
JIT_CACHE = Path(__file__).resolve().parent / ".cache" / "jit"
"""Emptied, then filled by part 1 (its compile times are cold); ``scale.py`` reuses it."""
E2E_TOLERANCE = {"seed_two_link.toml": 1e-6, "satellite_iiwa14_reach.toml": 1e-4}
ROBOTS = {
    "seed two-link (2 joints)": "seed_two_link.toml",
    "satellite iiwa14 (7 joints)": "satellite_iiwa14_reach.toml",
    "dual-arm satellite (14 joints)": "dual_arm_satellite.toml",
}


def _problem(config_name: str):
    config = load_config(ROOT / "examples" / config_name)
    return config, build_task(config, build_robot(config)).problem()


def per_node(cache: Path, iterations: int, dual_arm_jit: bool) -> list[dict[str, Any]]:
    """Part 1: derivative cost per node, and compile time, for each robot."""
    rows = []
    mesh = ff.Mesh.uniform(8, 6)
    for label, config_name in ROBOTS.items():
        _, problem = _problem(config_name)
        functions = node_functions(problem.phases[0])
        counts = {
            "jacobian": functions.jacobian.n_instructions(),
            "gradient": functions.gradient.n_instructions(),
            "hessian": functions.hessian.n_instructions(),
        }
        variants = {
            "graph": ff.Derivatives(method="graph"),
            "nodes": ff.Derivatives(),
            "nodes+jit": ff.Derivatives(jit=True, cache_dir=cache),
            "nodes+jit, one node a call": ff.Derivatives(jit=True, batch=1, cache_dir=cache),
            "nodes+jit, 2 threads": ff.Derivatives(jit=True, threads=2, cache_dir=cache),
        }
        if "14 joints" in label and not dual_arm_jit:
            variants = {k: v for k, v in variants.items() if "jit" not in k}
        for name, options in variants.items():
            start = time.perf_counter()
            transcription = transcribe(problem, mesh, derivatives=options)
            transcribe_s = time.perf_counter() - start
            solver = NLPSolver(transcription.nlp, {"max_iter": iterations})
            start = time.perf_counter()
            solver.build()
            build_s = time.perf_counter() - start
            result = solver.solve()
            stats = result.stats
            n_nodes = mesh.n_points

            def per_call(key: str, stats: dict = stats) -> float:
                return stats.get(f"t_wall_{key}", 0.0) / max(1, stats.get(f"n_call_{key}", 1))

            rows.append(
                {
                    "robot": label,
                    "variant": name,
                    "instructions": counts,
                    "transcribe_s": transcribe_s,
                    "build_s": build_s,
                    "ipopt_s": result.solve_time,
                    "iterations": result.iterations,
                    "jacobian_ms_per_node": 1e3 * per_call("nlp_jac_g") / n_nodes,
                    "hessian_ms_per_node": 1e3 * per_call("nlp_hess_l") / n_nodes,
                    "gradient_ms_per_node": 1e3 * per_call("nlp_grad_f") / n_nodes,
                }
            )
            print(rows[-1], flush=True)
    return rows


def end_to_end(
    cache_root: Path, repeats: int, quick: bool, graph_spatial: bool
) -> list[dict[str, Any]]:
    """Part 2: whole refinement solves, each variant from the same config."""
    rows = []
    cases = [("seed_two_link.toml", E2E_TOLERANCE["seed_two_link.toml"], repeats)]
    if not quick:
        name = "satellite_iiwa14_reach.toml"
        cases.append((name, E2E_TOLERANCE[name], 1))
    for config_name, tolerance, n in cases:
        config = load_config(ROOT / "examples" / config_name)
        config = config.with_method(None, tolerance)
        setup = build_setup(config)
        cold = cache_root / f"cold-{config_name}"
        variants = {
            "graph": lambda: ff.Derivatives(method="graph"),
            "nodes": lambda: ff.Derivatives(),
            "nodes+jit, cold cache": lambda cold=cold: ff.Derivatives(jit=True, cache_dir=cold),
            "nodes+jit, warm cache": lambda cold=cold: ff.Derivatives(jit=True, cache_dir=cold),
            "nodes+jit, warm, 2 threads": lambda cold=cold: ff.Derivatives(
                jit=True, threads=2, cache_dir=cold
            ),
        }
        if config_name != "seed_two_link.toml" and not graph_spatial:
            del variants["graph"]
        times: dict[str, list[float]] = {v: [] for v in variants}
        last: dict[str, Any] = {}
        for repeat in range(n):
            for name, make in variants.items():
                if name.endswith("cold cache") and repeat:
                    continue  # only the first run compiles
                problem = build_task(config, build_robot(config)).problem()
                result = ff.solve(
                    problem,
                    setup.mesh,
                    scheme=setup.scheme,
                    refiner=setup.refiner,
                    ipopt=setup.ipopt,
                    limits=setup.limits,
                    derivatives=make(),
                )
                times[name].append(result.wall_time)
                last[name] = result
                print(config_name, name, f"{result.wall_time:.2f} s", result.status, flush=True)
        base = statistics.median(times["graph" if "graph" in times else "nodes"])
        for name in variants:
            result = last[name]
            h = result.history[-1]
            rows.append(
                {
                    "config": config_name,
                    "tolerance": tolerance,
                    "variant": name,
                    "runs": len(times[name]),
                    "wall_s": statistics.median(times[name]),
                    "speedup": base / statistics.median(times[name]),
                    "baseline": "graph" if "graph" in times else "nodes",
                    "status": result.status.value,
                    "mesh_iterations": len(result.history),
                    "points": h.n_points,
                    "max_error": h.max_error,
                    "objective": result.objective,
                    "ipopt_s": sum(r.solve_time for r in result.history),
                    "ipopt_iterations": sum(r.ipopt_iterations for r in result.history),
                }
            )
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="seed FFSM only in part 2")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--iterations", type=int, default=20, help="IPOPT cap in part 1")
    parser.add_argument(
        "--dual-arm-jit",
        action="store_true",
        help="also compile the 14-joint node Functions (about 4 minutes of gcc)",
    )
    parser.add_argument(
        "--graph-spatial",
        action="store_true",
        help="also solve the 7-DOF reach with graph derivatives in part 2 (2.5-4 minutes)",
    )
    args = parser.parse_args()
    shutil.rmtree(JIT_CACHE, ignore_errors=True)
    part1 = per_node(JIT_CACHE, args.iterations, args.dual_arm_jit)
    with tempfile.TemporaryDirectory(prefix="freefloat-bench-jit-") as tmp:
        part2 = end_to_end(Path(tmp), args.repeats, args.quick, args.graph_spatial)
    machine = f"{platform.machine()}, Python {platform.python_version()}"
    lines = [
        "# NLP derivatives: graph vs assembled nodes vs compiled nodes",
        "",
        f"Machine: {machine}, shared; every number of a table comes from the same run of "
        f"`benchmarks/derivatives.py{' --dual-arm-jit' if args.dual_arm_jit else ''}"
        f"{' --graph-spatial' if args.graph_spatial else ''}`.",
        "",
        "## Part 1: cost per node (mesh of 8 intervals of degree 6, IPOPT capped at "
        f"{args.iterations} iterations)",
        "",
        "SX instructions of the node Functions: "
        + "; ".join(
            f"{r['robot']}: Jacobian {r['instructions']['jacobian']:,}, gradient "
            f"{r['instructions']['gradient']:,}, Hessian {r['instructions']['hessian']:,}"
            for r in part1
            if r["variant"] == "graph"
        )
        + ".",
        "",
        "| robot | variant | transcribe (s) | IPOPT (s) | it. | Jacobian (ms/node) | "
        "gradient (ms/node) | Hessian (ms/node) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in part1:
        lines.append(
            f"| {r['robot']} | {r['variant']} | {r['transcribe_s']:.2f} | {r['ipopt_s']:.2f} | "
            f"{r['iterations']} | {r['jacobian_ms_per_node']:.4f} | "
            f"{r['gradient_ms_per_node']:.4f} | {r['hessian_ms_per_node']:.4f} |"
        )
    lines += [
        "",
        "The transcribe time of the first `nodes+jit` row of each robot, and of its `one node "
        "a call` row, includes compiling its node Functions into an empty cache (the compiler "
        "runs in parallel, one process per Function; a batch and one node a call are different "
        "libraries); later rows load the libraries. `nodes+jit` evaluates batches of "
        f"{native_batch().width} nodes a call on this machine.",
        "",
        "## Part 2: whole solves with refinement",
        "",
        "| config | tol | variant | runs | wall (s) | speed-up | status | mesh it. | points "
        "| max error | J | IPOPT (s) | IPOPT it. |",
        "|---|---:|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in part2:
        lines.append(
            f"| {r['config']} | {r['tolerance']:g} | {r['variant']} | {r['runs']} | "
            f"{r['wall_s']:.2f} | {r['speedup']:.2f}x vs {r['baseline']} | {r['status']} | "
            f"{r['mesh_iterations']} | {r['points']} | {r['max_error']:.1e} | "
            f"{r['objective']:.8f} | {r['ipopt_s']:.2f} | {r['ipopt_iterations']} |"
        )
    RESULTS.mkdir(exist_ok=True)
    write_text(RESULTS / "derivatives.md", "\n".join(lines) + "\n")
    write_json(RESULTS / "derivatives.json", {"per_node": part1, "end_to_end": part2})
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
