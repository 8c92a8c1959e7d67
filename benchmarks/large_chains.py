"""Where the time goes for a large free-floating robot: each build phase against joints.

Planar chains of ``n`` links of 3 kg, 0.25 kg m^2, a = b = 0.25 m on the seed robot's base
(``--spatial``: the same chain on a 6-DOF base), rest to rest from q = 0.1 to 0.4 rad in 4 s,
cost effort + base rotation, one fixed mesh of 8 intervals of degree 6 (48 points), node
derivatives in CasADi's virtual machine (no compile to C). Every size runs in a fresh process
(``--worker``) with a time limit, and reports seconds per phase: robot construction, the
robot's dynamics Functions, the problem, the node Jacobian / Hessian (and their SX instruction
count), the rest of the transcription, IPOPT solver creation, ``--max-iter`` IPOPT iterations;
and its peak resident memory. The table and the log-log slopes against ``n`` feed the cost
model of :mod:`freefloat.planning.size`.

Run: ``.venv/bin/python benchmarks/large_chains.py [--sizes 10 20 30 60] [--spatial]``;
prints a Markdown table (nothing is written).
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import time
from typing import Any

PHASES = ("robot", "dynamics", "problem", "node_derivatives", "transcribe", "nlp_build", "ipopt")


def worker(joints: int, planar: bool, max_iter: int) -> dict[str, Any]:
    """Build and solve one chain, timing each phase (run in a fresh process)."""
    from freefloat.mesh import Mesh
    from freefloat.models.constructors import planar_chain
    from freefloat.nlp import NLPSolver
    from freefloat.planning import PointToPoint, Weights
    from freefloat.transcription import Derivatives, Radau, transcribe
    from freefloat.transcription.derivatives import node_functions

    row: dict[str, Any] = {"joints": joints}
    clock = [time.perf_counter()]

    def lap(name: str) -> None:
        now = time.perf_counter()
        row[name] = now - clock[0]
        clock[0] = now

    n = joints
    robot = planar_chain(
        [40.0] + [3.0] * n,
        [6.67] + [0.25] * n,
        [0.5] + [0.25] * n,
        [0.5] + [0.25] * n,
        name=f"chain{n}",
        planar=planar,
    )
    lap("robot")
    _ = robot.functions.joint_accelerations, robot.functions.base_angular_velocity
    lap("dynamics")
    task = PointToPoint(
        robot,
        q0=[0.1] * n,
        qf=[0.4] * n,
        tf=4.0,
        weights=Weights(effort=1.0, base=1.0),
        max_joints=max(n, 1),
    )
    problem = task.problem()
    lap("problem")
    built = node_functions(problem.phases[0])
    row["instructions"] = sum(
        f.n_instructions() for f in (built.jacobian, built.gradient, built.hessian)
    )
    lap("node_derivatives")
    transcription = transcribe(
        problem, (Mesh.uniform(8, 6),), Radau(), derivatives=Derivatives(jit=False)
    )
    lap("transcribe")
    solver = NLPSolver(transcription.nlp, {"max_iter": max_iter})
    solver.build()
    lap("nlp_build")
    result = solver.solve()
    lap("ipopt")
    row["ipopt_iterations"] = result.iterations
    row["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def slope(x: list[float], y: list[float]) -> float:
    """Least-squares slope of log y against log x."""
    lx, ly = [math.log(v) for v in x], [math.log(v) for v in y]
    mx, my = sum(lx) / len(lx), sum(ly) / len(ly)
    return sum((a - mx) * (b - my) for a, b in zip(lx, ly, strict=True)) / sum(
        (a - mx) ** 2 for a in lx
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 20, 30, 60])
    parser.add_argument("--spatial", action="store_true", help="the chain on a 6-DOF base")
    parser.add_argument("--max-iter", type=int, default=3, help="IPOPT iterations per size")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds per size")
    parser.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker is not None:
        print(json.dumps(worker(args.worker, not args.spatial, args.max_iter)))
        return 0
    rows = []
    for joints in args.sizes:
        command = [sys.executable, __file__, "--worker", str(joints), "--max-iter"]
        command += [str(args.max_iter)] + (["--spatial"] if args.spatial else [])
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=args.timeout)
        except subprocess.TimeoutExpired:
            print(f"{joints} joints: over {args.timeout:g} s, stopped", file=sys.stderr)
            continue
        if done.returncode != 0:
            print(f"{joints} joints: failed\n{done.stderr[-2000:]}", file=sys.stderr)
            continue
        rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    header = ["joints", "node instructions", *(f"{p} (s)" for p in PHASES)]
    print("| " + " | ".join([*header, "IPOPT s/it.", "peak RSS (MB)"]) + " |")
    print("|---:" * (len(PHASES) + 4) + "|")
    for r in rows:
        per_iteration = r["ipopt"] / max(1, r["ipopt_iterations"])
        cells = [str(r["joints"]), f"{r['instructions']:,}"]
        cells += [f"{r[p]:.3f}" for p in PHASES]
        cells += [f"{per_iteration:.3f}", f"{r['peak_rss_mb']:.0f}"]
        print("| " + " | ".join(cells) + " |")
    if len(rows) >= 2:
        joints = [float(r["joints"]) for r in rows]
        for key in ("instructions", "node_derivatives", "transcribe", "ipopt", "dynamics"):
            fitted = slope(joints, [r[key] for r in rows])
            print(f"log-log slope of {key} against joints: {fitted:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
