"""The time to a full results directory: figures and GIF against the data files alone.

What it measures: the whole ``freefloat solve CONFIG --out DIR --force --quiet`` process
(interpreter start to exit) on the seed problem (``examples/seed_two_link.toml``, a solve of
about 0.1 s), in three variants:

* ``no-figures``: ``--no-figures``: config, data files, manifest and report, no PNG, no GIF;
* ``no-animation``: ``--no-animation``: the seven PNG figures too;
* ``full``: the default, figures and ``animation.gif``, drawn by a forked child process where
  the platform allows: the current code forks it at the start of ``freefloat solve``, before
  the solve, so that it imports matplotlib while the parent solves
  (``freefloat.outputs.FigureHelper``); earlier code forked it after the solve, before the data
  files were written, and code before that drew in the one process;
* ``full-serial``: the same with ``FREEFLOAT_FIGURE_HELPER=off``: everything in the one process;
* ``full-helper``: the same with ``FREEFLOAT_FIGURE_HELPER=on``: the drawing split in two
  processes side by side (half of it in a further child);

and, as the floor under every row, ``start-up``: ``freefloat --version`` (interpreter and
argparse, no solve). Each variant runs ``--repeats`` times (default 7); within a repeat the
variants are alternated, so a change of machine load (the machine may be shared) falls on all
of them alike. The table gives the median and the range (min-max) of the wall time, the median
CPU time (user + system, from ``RUSAGE_CHILDREN``), the solve's own wall time as the process
recorded it (``summary.json``: ``solve_wall_time_s``), the size of the results directory and
of the GIF; the ratios are of medians within this run.

``--before SRC``: each variant also runs with the freefloat package of ``SRC`` (a copy of an
earlier ``src/``, put first on ``PYTHONPATH``), alternated with the current code within each
repeat: before and after measured in one run on one machine.

``--after SRC``: time that copy as ``after`` instead of this checkout's ``src/`` (a copy holds
still while others edit the checkout during the run).

Run: ``.venv/bin/python benchmarks/outputs.py [--repeats 7] [--before /path/to/old/src]``;
writes ``benchmarks/results/outputs.md`` and ``.json`` (atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import freefloat as ff
from freefloat.io.atomic import write_text

ROOT = Path(__file__).resolve().parent.parent
RESULTS = Path(__file__).resolve().parent / "results"
CONFIG = ROOT / "examples" / "seed_two_link.toml"
VARIANTS: dict[str, list[str]] = {
    "start-up": ["--version"],
    "no-figures": ["solve", "{config}", "--out", "{out}", "--force", "--quiet", "--no-figures"],
    "no-animation": ["solve", "{config}", "--out", "{out}", "--force", "--quiet", "--no-animation"],
    "full": ["solve", "{config}", "--out", "{out}", "--force", "--quiet"],
    "full-serial": ["solve", "{config}", "--out", "{out}", "--force", "--quiet"],
    "full-helper": ["solve", "{config}", "--out", "{out}", "--force", "--quiet"],
}
# Environment of a variant: ``full`` is the default (no switch set); ``full-serial`` draws
# everything in the one process; ``full-helper`` splits the drawing in two processes
# (freefloat.outputs.in_two).
ENVIRONMENT = {
    "full-serial": {"FREEFLOAT_FIGURE_HELPER": "off"},
    "full-helper": {"FREEFLOAT_FIGURE_HELPER": "on"},
}
# The entry point the installed ``freefloat`` script runs, as a ``-c`` program so that the
# ``before`` code (on PYTHONPATH) and the current code start the same way.
ENTRY = "import sys; from freefloat.cli import main; sys.exit(main())"


def run_once(
    variant: str, code: str, source: Path, config: Path, scratch: Path, timeout: float
) -> dict[str, Any]:
    """One whole process of ``variant`` with the freefloat package of ``source``."""
    out = scratch / f"out-{code}-{variant}"
    args = [a.format(config=config, out=out) for a in VARIANTS[variant]]
    env = dict(os.environ, PYTHONPATH=str(source))
    env.pop("FREEFLOAT_FIGURE_HELPER", None)  # the default, unless the variant sets it
    env.update(ENVIRONMENT.get(variant, {}))
    env.pop("MPLBACKEND", None)  # as in a user's shell: no backend chosen for matplotlib
    row: dict[str, Any] = {"variant": variant, "code": code, "load": os.getloadavg()[0]}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    try:
        done = subprocess.run(
            [sys.executable, "-c", ENTRY, *args],
            capture_output=True,
            text=True,
            env=env,
            timeout=timeout,
        )
        row["returncode"] = done.returncode
        if done.returncode != 0:  # kept for the report; a run that worked printed nothing
            row["output"] = (done.stdout + done.stderr)[-1000:]
    except subprocess.TimeoutExpired:
        row["returncode"] = None
        row["output"] = f"timeout (> {timeout:g} s)"
    row["wall"] = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    row["cpu"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if out.is_dir():
        files = [p for p in out.rglob("*") if p.is_file()]
        row["files"] = len(files)
        row["bytes"] = sum(p.stat().st_size for p in files)
        gif = out / "animation.gif"
        row["gif_bytes"] = gif.stat().st_size if gif.is_file() else None
        row["pngs"] = sum(1 for p in files if p.suffix == ".png")
        try:
            summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
            row["solve_wall"] = summary.get("solve_wall_time_s")
            row["status"] = summary.get("status")
        except (OSError, ValueError):
            pass
        shutil.rmtree(out, ignore_errors=True)
    return row


def aggregate(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Median and range per (code, variant), in the order first seen."""
    rows = []
    for code, variant in dict.fromkeys((r["code"], r["variant"]) for r in runs):
        mine = [r for r in runs if r["code"] == code and r["variant"] == variant]
        ok = [r for r in mine if r["returncode"] == 0]
        walls = [r["wall"] for r in ok]

        def median(key: str, rows: list[dict[str, Any]] = ok) -> float | None:
            values = [r[key] for r in rows if r.get(key) is not None]
            return statistics.median(values) if values else None

        rows.append(
            {
                "code": code,
                "variant": variant,
                "runs": len(mine),
                "failed": len(mine) - len(ok),
                "wall": statistics.median(walls) if walls else None,
                "wall_min": min(walls) if walls else None,
                "wall_max": max(walls) if walls else None,
                "cpu": median("cpu"),
                "solve_wall": median("solve_wall"),
                "bytes": median("bytes"),
                "gif_bytes": median("gif_bytes"),
                "pngs": median("pngs"),
                "load": median("load", mine),
            }
        )
    return rows


def ratios(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per code: each variant's median wall time over ``no-figures``'s and ``start-up``'s."""
    by = {(r["code"], r["variant"]): r for r in rows}
    out = []
    for code in dict.fromkeys(r["code"] for r in rows):
        base = by.get((code, "no-figures"), {}).get("wall")
        for variant in ("no-animation", "full", "full-serial", "full-helper"):
            wall = by.get((code, variant), {}).get("wall")
            if base and wall:
                out.append(
                    {
                        "code": code,
                        "variant": variant,
                        "over_no_figures": wall / base,
                        "extra_s": wall - base,
                    }
                )
    return out


def fmt(value: Any, spec: str, missing: str = "-") -> str:
    return missing if value is None else format(value, spec)


def markdown(report: dict[str, Any]) -> str:
    loads = "/".join(f"{v:.2f}" for v in report["load_before"])
    loads_after = "/".join(f"{v:.2f}" for v in report["load_after"])
    lines = [
        "# The time to a full results directory",
        "",
        f"Made by `{report['command']}` ({report['started']} UTC). Every number comes from this "
        "one run on one machine; the variants (and the codes, with `--before`) were alternated "
        "within each repeat.",
        "",
        f"Machine: {report['machine']}; load average (1/5/15 min) {loads} before, "
        f"{loads_after} after (the machine is shared: a load near the CPU count means another "
        f"process competed for the cores). Python {report['python']}, freefloat "
        f"{report['freefloat']}, matplotlib {report['matplotlib']}, Pillow {report['pillow']}. "
        f"Config: `{report['config']}`; {report['repeats']} repeats.",
        "",
        *(
            [
                f"Codes: `before` = the freefloat package of `{report['before']}` (a copy of "
                "`src/` taken before the change measured), `after` = "
                + (
                    f"that of `{report['after']}` (a copy of `src/` with the change)."
                    if report.get("after")
                    else "this checkout's `src/`."
                ),
                "",
            ]
            if report["before"]
            else []
        ),
        "Variants: `start-up` = `freefloat --version`; `no-figures` = `freefloat solve CONFIG "
        "--out DIR --force --quiet --no-figures` (data files and report); `no-animation` = the "
        "same with `--no-animation` instead (the PNG figures too); `full` = neither flag, "
        "the default (figures and `animation.gif`; the current code draws them in a child "
        "process forked at the start of `freefloat solve`, before the solve, which imports "
        "matplotlib while the parent solves; earlier code forked it after the solve, before the "
        "data files, and code before that drew in the one "
        "process); `full-serial` = `full` with `FREEFLOAT_FIGURE_HELPER=off` (all in the one "
        "process); `full-helper` = `full` with `FREEFLOAT_FIGURE_HELPER=on` (the drawing split "
        "in two processes side by side). "
        "wall: the whole "
        "process, median and range over the repeats; CPU: its user + system time (median); "
        "solve: the solve's own wall time, from `summary.json`; size: the results directory; "
        "load: the 1-minute load average when the runs started (median).",
        "",
        "| code | variant | wall s (median) | wall s (min-max) | CPU s | solve s | PNGs | "
        "GIF kB | size kB | load | failed |",
        "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in report["rows"]:
        lines.append(
            f"| {r['code']} | {r['variant']} | {fmt(r['wall'], '.2f')} | "
            f"{fmt(r['wall_min'], '.2f')}-{fmt(r['wall_max'], '.2f')} | {fmt(r['cpu'], '.2f')} | "
            f"{fmt(r['solve_wall'], '.3f')} | {fmt(r['pngs'], '.0f')} | "
            f"{fmt(None if r['gif_bytes'] is None else r['gif_bytes'] / 1e3, '.0f')} | "
            f"{fmt(None if r['bytes'] is None else r['bytes'] / 1e3, '.0f')} | "
            f"{fmt(r['load'], '.2f')} | {r['failed']}/{r['runs']} |"
        )
    lines += [
        "",
        "## Ratios (within this run)",
        "",
        "Median wall time of a variant over that of `no-figures` with the same code, and the "
        "seconds the figures (and GIF) add.",
        "",
        "| code | variant | wall / no-figures wall | extra s |",
        "|---|---|---:|---:|",
    ]
    for r in report["ratios"]:
        lines.append(
            f"| {r['code']} | {r['variant']} | {r['over_no_figures']:.2f} | {r['extra_s']:.2f} |"
        )
    by = {(r["code"], r["variant"]): r for r in report["rows"]}
    if report["before"]:
        lines += [
            "",
            "Current code over `before`, median wall time per variant: "
            + "; ".join(
                f"{variant} {by[('after', variant)]['wall'] / by[('before', variant)]['wall']:.2f}"
                for variant in VARIANTS
                if by.get(("after", variant), {}).get("wall")
                and by.get(("before", variant), {}).get("wall")
            )
            + ".",
        ]
    failures = [r for r in report["runs"] if r["returncode"] != 0]
    if failures:
        lines += ["", "Failed runs (the last line each printed):", ""]
        for r in failures[:5]:
            printed = (r.get("output") or "").strip().splitlines()
            last = printed[-1] if printed else ""
            lines.append(f"* {r['code']} {r['variant']}: exit {r['returncode']}: `{last}`")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--config", default=str(CONFIG))
    parser.add_argument(
        "--before", help="a copy of an earlier src/ to time in the same run, alternated"
    )
    parser.add_argument(
        "--after",
        default=str(ROOT / "src"),
        help="the src/ timed as `after` (default: this checkout's; a copy holds still while "
        "others edit the checkout)",
    )
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per process")
    parser.add_argument("--output", default=str(RESULTS / "outputs"))
    args = parser.parse_args(argv)
    import matplotlib
    import PIL

    after = Path(args.after).resolve()
    codes = {"current": after}
    if args.before:
        codes = {"before": Path(args.before).resolve(), "after": after}
    given = sys.argv[1:] if argv is None else argv
    config = Path(args.config).resolve()
    report: dict[str, Any] = {
        "command": shlex.join(["python", "benchmarks/outputs.py", *given]),
        "started": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}",
        "python": platform.python_version(),
        "freefloat": ff.__version__,
        "matplotlib": matplotlib.__version__,
        "pillow": PIL.__version__,
        "config": str(config.relative_to(ROOT)) if config.is_relative_to(ROOT) else str(config),
        "repeats": args.repeats,
        "before": args.before,
        "after": None if after == (ROOT / "src").resolve() else args.after,
        "load_before": list(os.getloadavg()),
        "runs": [],
    }
    print(f"load average {report['load_before']}, {os.cpu_count()} CPUs", flush=True)
    with tempfile.TemporaryDirectory(prefix="freefloat-outputs-") as folder:
        scratch = Path(folder)
        # One warm-up of each code: the first process after an edit writes the bytecode caches.
        for code, source in codes.items():
            run_once("full", code, source, config, scratch, args.timeout)
        for repeat in range(args.repeats):
            for variant in args.variants:
                for code, source in codes.items():
                    row = run_once(variant, code, source, config, scratch, args.timeout)
                    row["repeat"] = repeat
                    report["runs"].append(row)
                    print(
                        f"  {repeat} {code:6s} {variant:12s} wall {row['wall']:6.2f} s  "
                        f"CPU {row['cpu']:6.2f} s  load {row['load']:.2f}  "
                        f"exit {row['returncode']}",
                        flush=True,
                    )
    report["load_after"] = list(os.getloadavg())
    report["rows"] = aggregate(report["runs"])
    report["ratios"] = ratios(report["rows"])
    out = Path(args.output)
    write_text(out.with_suffix(".json"), json.dumps(report, indent=1, default=str) + "\n")
    text = markdown(report)
    write_text(out.with_suffix(".md"), text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
