"""freefloat beside MAPTOR and pycollo: same problems, same tolerances, same machine, one run.

Each peer is installed by this script into its own virtual environment
(``benchmarks/.venvs/<tool>``, pinned below; not part of the repository), and every run is a
fresh process (interpreter start, imports, build, solve, exit), timed from outside. Runs are
alternated between tools within each repeat, and the table gives the median. The seed robot's
dynamics are exported from freefloat's own CasADi Functions as plain Python
(``benchmarks/peers/export_seed.py``), so every tool integrates the same model.

Run: ``.venv/bin/python benchmarks/peers.py [--repeats 5] [--timeout 150]``; writes
``benchmarks/results/peers.md`` and ``.json`` (atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import casadi as ca

import freefloat as ff
from freefloat.io.atomic import write_json, write_text

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
VENVS = HERE / ".venvs"
RESULTS = HERE / "results"
SEED_MODEL = VENVS / "seed_model.py"
PINS = {"maptor": "maptor==0.2.1", "pycollo": "pycollo==0.1.6"}
SEED_REFERENCE = 4.7271916034
"""freefloat's converged optimum of the seed FFSM (hp-RPM, GPM and ph agree to 10 digits at
1e-8; no published value exists, see docs/problem-library.md)."""
CASES = (
    ("seed_two_link", 1e-3),
    ("seed_two_link", 1e-6),
    ("hyper_sensitive_10000", 1e-6),
    ("free_flying_robot", 1e-6),
    ("brachistochrone", 1e-6),
)
TOOLS = ("freefloat-hp", "freefloat-ph", "freefloat-gpm", "maptor", "pycollo")


def ensure_venv(tool: str) -> tuple[Path | None, str]:
    """The peer's Python, installing its pinned version first if needed; ``(None, why)`` if not."""
    python = VENVS / tool / "bin" / "python"
    pin = PINS[tool]
    if python.exists():
        check = subprocess.run(
            [str(python), "-m", "pip", "show", tool], capture_output=True, text=True
        )
        if f"Version: {pin.split('==')[1]}" in check.stdout:
            return python, pin
    steps = (
        ["python3", "-m", "venv", str(VENVS / tool)],
        [str(python), "-m", "pip", "install", "-q", pin],
    )
    for step in steps:
        done = subprocess.run(step, capture_output=True, text=True)
        if done.returncode != 0:
            return None, f"{' '.join(step)} failed: {done.stderr.strip()[-300:]}"
    return python, pin


def command(tool: str, problem: str, tolerance: float, pythons: dict[str, Path]) -> list[str]:
    """The command line of one run."""
    if tool.startswith("freefloat"):
        method = tool.split("-")[1]
        script = HERE / "peers" / "freefloat_run.py"
        return [sys.executable, str(script), problem, repr(tolerance), method]
    script = HERE / "peers" / f"{tool}_run.py"
    return [str(pythons[tool]), str(script), problem, repr(tolerance), str(SEED_MODEL)]


def run_once(argv: list[str], timeout: float) -> dict[str, Any]:
    """Run one process; its ``RESULT`` line plus the whole-process wall time."""
    start = time.perf_counter()
    try:
        done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"ok": False, "reason": f"timed out after {timeout:g} s", "wall_s": timeout}
    wall = time.perf_counter() - start
    for line in reversed(done.stdout.splitlines()):
        if line.startswith("RESULT "):
            return {"ok": True, "wall_s": wall, **json.loads(line[len("RESULT ") :])}
    tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
    return {
        "ok": False,
        "reason": f"exit {done.returncode}: {' / '.join(tail)[-300:]}",
        "wall_s": wall,
    }


def _repeatable(run: dict[str, Any]) -> bool:
    """Whether a run is worth repeating for its time: it solved and met its tolerance.

    A run that stops at the mesh-iteration cap without meeting the tolerance measures the cap,
    not the tool (freefloat's GPM on the free-flying robot: 30 mesh iterations, 66-74 s each
    time); it is recorded once, like a failure, for every tool alike.
    """
    return bool(run["ok"] and run.get("tolerance_met"))


def reference(problem: str) -> float:
    """J* of a case."""
    return SEED_REFERENCE if problem == "seed_two_link" else ff.problems.get(problem).reference


def main() -> int:
    """Install the peers, run every case, write the results."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=150.0, help="seconds per run")
    parser.add_argument("--tools", nargs="*", default=list(TOOLS))
    parser.add_argument("--table-only", action="store_true", help="rewrite peers.md from .json")
    args = parser.parse_args()
    if args.table_only:
        saved = json.loads((RESULTS / "peers.json").read_text(encoding="utf-8"))
        render_table(saved["meta"], saved["rows"])
        return 0
    VENVS.mkdir(parents=True, exist_ok=True)
    export = subprocess.run(
        [sys.executable, str(HERE / "peers" / "export_seed.py"), str(SEED_MODEL)]
    )
    if export.returncode != 0:
        raise SystemExit("benchmarks/peers.py: exporting the seed model failed")
    pythons: dict[str, Path] = {}
    versions = {"freefloat": getattr(ff, "__version__", "checkout"), "casadi": ca.__version__}
    unavailable: dict[str, str] = {}
    for tool in (t for t in args.tools if t in PINS):
        python, note = ensure_venv(tool)
        if python is None:
            unavailable[tool] = note
        else:
            pythons[tool] = python
            versions[tool] = note
    tools = [t for t in args.tools if t.startswith("freefloat") or t in pythons]
    load_before = os.getloadavg()
    rows = []
    for problem, tolerance in CASES:
        runs: dict[str, list[dict[str, Any]]] = {t: [] for t in tools}
        for repeat in range(args.repeats):
            order = tools[repeat % len(tools) :] + tools[: repeat % len(tools)]  # alternate
            for tool in order:
                if runs[tool] and not _repeatable(runs[tool][-1]):
                    continue  # a failure, a timeout or a missed tolerance: recorded once
                out = run_once(command(tool, problem, tolerance, pythons), args.timeout)
                out["load"] = os.getloadavg()[0]
                runs[tool].append(out)
                print(
                    problem,
                    tolerance,
                    tool,
                    {k: out.get(k) for k in ("wall_s", "objective", "reason")},
                    flush=True,
                )
        for tool in tools:
            good = [r for r in runs[tool] if r["ok"]]
            row: dict[str, Any] = {
                "problem": problem,
                "tolerance": tolerance,
                "tool": tool,
                "runs": len(runs[tool]),
            }
            if not good:
                row.update(ok=False, reason=runs[tool][-1]["reason"])
            else:
                last = good[-1]
                walls = [r["wall_s"] for r in good]
                row.update(
                    ok=True,
                    wall_median_s=statistics.median(walls),
                    wall_min_s=min(walls),
                    mesh_iterations=last.get("mesh_iterations"),
                    points=last.get("points"),
                    intervals=last.get("intervals"),
                    objective=last["objective"],
                    rel_error=abs(last["objective"] - reference(problem)) / abs(reference(problem)),
                    tolerance_met=bool(last.get("tolerance_met")),
                    message=last.get("message"),
                    timing={
                        k: statistics.median(r[k] for r in good if k in r)
                        for k in last
                        if k.endswith("_s") and k != "wall_s" and isinstance(last[k], float)
                    },
                    ipopt_iterations=last.get("ipopt_iterations"),
                    reason=None if len(good) == len(runs[tool]) else runs[tool][-1].get("reason"),
                )
            rows.append(row)
    write_results(rows, versions, unavailable, load_before, os.getloadavg(), args)
    return 0


def write_results(rows, versions, unavailable, load_before, load_after, args) -> None:
    """``results/peers.json`` and the table in ``results/peers.md``."""
    machine = (
        f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}, "
        f"Python {platform.python_version()}"
    )
    meta = {
        "machine": machine,
        "versions": versions,
        "unavailable": unavailable,
        "load_before": list(load_before),
        "load_after": list(load_after),
        "repeats": args.repeats,
        "timeout_s": args.timeout,
    }
    write_json(RESULTS / "peers.json", {"meta": meta, "rows": rows})
    render_table(meta, rows)


def render_table(meta: dict[str, Any], rows: list[dict[str, Any]]) -> None:
    """``results/peers.md`` from the data of ``peers.json``."""
    machine, versions = meta["machine"], meta["versions"]
    load_before, load_after = meta["load_before"], meta["load_after"]
    repeats, timeout = meta["repeats"], meta["timeout_s"]
    maptor = {(r["problem"], r["tolerance"]): r for r in rows if r["tool"] == "maptor" and r["ok"]}
    lines = [
        "# freefloat beside MAPTOR and pycollo",
        "",
        f"Machine: {machine}; shared and noisy (load average {load_before[0]:.2f} before, "
        f"{load_after[0]:.2f} after; per-run load in peers.json). Versions: "
        + ", ".join(f"{k} {v}" for k, v in versions.items())
        + f". Whole-process wall time (fresh interpreter per run), median of {repeats} runs "
        "alternated between tools (a run that fails or misses its tolerance is recorded once); "
        "IPOPT tol 1e-8 everywhere; per-run timeout "
        f"{timeout:g} s. Reference J*: library values (docs/problem-library.md); "
        "the seed FFSM: "
        f"freefloat's converged {SEED_REFERENCE} (no published value).",
        "",
        "| problem | tol | tool | wall median (s) | min (s) | vs MAPTOR | mesh it. | points "
        "| \\|J-J*\\|/\\|J*\\| | tol met | note |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for r in rows:
        if not r["ok"]:
            lines.append(
                f"| {r['problem']} | {r['tolerance']:g} | {r['tool']} | - | - | - | - | - | - "
                f"| no | {r['reason']} |"
            )
            continue
        m = maptor.get((r["problem"], r["tolerance"]))
        ratio = f"{r['wall_median_s'] / m['wall_median_s']:.2f}x" if m else "-"
        note = r.get("reason") or ""
        if not note and r.get("runs", repeats) < repeats:
            note = f"{r['runs']} run: tolerance not met, not repeated"
        lines.append(
            f"| {r['problem']} | {r['tolerance']:g} | {r['tool']} | {r['wall_median_s']:.2f} | "
            f"{r['wall_min_s']:.2f} | {ratio} | {r['mesh_iterations']} | {r['points']} | "
            f"{r['rel_error']:.1e} | {'yes' if r['tolerance_met'] else 'no'} "
            f"| {note} |"
        )
    for tool, reason in meta["unavailable"].items():
        lines.append(f"\n{tool} could not be installed: {reason}")
    write_text(RESULTS / "peers.md", "\n".join(lines) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
