"""Constraints between the nodes: what the admissible control costs and buys on the library.

Run with ``.venv/bin/python benchmarks/between_nodes.py`` (``make bench``). Not part of the test
suite. For every library problem and both adaptive refiners (ph-adaptive, the default, and the
paper's hp-adaptive rule with freefloat's estimate) at mesh tolerance 1e-6, it solves twice in the
same process: with the estimate's control admissible (projected onto its bounds, the default) and
with the raw control polynomial (``admissible=False``). Each row gives the status, mesh
iterations, final points, ``|J - J*| / |J*|``, the worst constraint excess between the nodes
(20 samples per interval, relative to ``1 + |bound|``), the raw control polynomial's overshoot
and the wall time. Results: ``benchmarks/results/between_nodes.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import casadi as ca

import freefloat as ff
from freefloat.problems import all_problems

RESULTS = Path(__file__).resolve().parent / "results"
TOLERANCE = 1e-6


def _run(spec, refiner_class, admissible: bool) -> dict[str, Any]:
    refiner = refiner_class(tolerance=TOLERANCE)
    refiner = dataclasses.replace(
        refiner, estimate=dataclasses.replace(refiner.estimate, admissible=admissible)
    )
    start = time.perf_counter()
    result = ff.solve(spec.build(), refiner=refiner)
    wall = time.perf_counter() - start
    check = result.between_nodes
    overshoot = check.control_overshoot if check is not None else None
    worst = check.worst if check is not None else None
    return {
        "problem": spec.name,
        "kind": spec.kind,
        "refiner": refiner_class.name,
        "admissible": admissible,
        "status": result.status.value,
        "mesh_iterations": len(result.history),
        "points": result.history[-1].n_points,
        "ipopt_iterations": sum(h.ipopt_iterations for h in result.history),
        "relative_j_error": spec.relative_error(result.objective),
        "between_nodes": check.max_violation if check is not None else None,
        "between_nodes_where": worst.constraint if worst is not None else "",
        "control_overshoot": overshoot.scaled if overshoot is not None else 0.0,
        "wall_time": wall,
    }


def _markdown(rows: list[dict[str, Any]]) -> str:
    lines = [
        "# Constraints between the nodes: admissible against raw control",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}. "
        f"Python {sys.version.split()[0]}, CasADi {ca.__version__}. Mesh tolerance {TOLERANCE:g}, "
        "default initial mesh and options; both variants in the same process, one after the "
        "other. `excess`: the worst state-bound or path-constraint excess between the nodes "
        "(20 samples per interval, relative to 1 + |bound|); `overshoot`: the raw control "
        "polynomial beyond its bounds (projected away when admissible).",
        "",
        "| problem | refiner | control | status | mesh it. | points | IPOPT it. "
        "| \\|J-J*\\|/\\|J*\\| | excess | overshoot | time s |",
        "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['problem']} | {r['refiner']} | {'admissible' if r['admissible'] else 'raw'} "
            f"| {r['status']} | {r['mesh_iterations']} | {r['points']} | {r['ipopt_iterations']} "
            f"| {r['relative_j_error']:.1e} | {r['between_nodes']:.1e} "
            f"| {r['control_overshoot']:.1e} | {r['wall_time']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", nargs="*", help="library names (default: all)")
    args = parser.parse_args(argv)
    specs = [s for s in all_problems() if not args.problems or s.name in args.problems]
    rows = []
    for spec in specs:
        for refiner_class in (ff.PHAdaptive, ff.HPAdaptive):
            for admissible in (False, True):
                row = _run(spec, refiner_class, admissible)
                rows.append(row)
                print(
                    f"{row['problem']:26s} {row['refiner']:12s} admissible={admissible!s:5s} "
                    f"{row['status']:18s} it={row['mesh_iterations']:2d} "
                    f"dJ={row['relative_j_error']:.1e} excess={row['between_nodes']:.1e} "
                    f"{row['wall_time']:.2f} s",
                    flush=True,
                )
    RESULTS.mkdir(exist_ok=True)
    for name, text in (
        ("between_nodes.json", json.dumps(rows, indent=2)),
        ("between_nodes.md", _markdown(rows)),
    ):
        target = RESULTS / name
        temporary = target.with_suffix(target.suffix + ".tmp")
        temporary.write_text(text)
        temporary.replace(target)
    print(f"wrote {RESULTS / 'between_nodes.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
