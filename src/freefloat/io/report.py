"""``report.html``: one self-contained page that shows a planning result offline.

Everything the page needs is inside the file: the figures and the animation are embedded as
base64 ``data:`` URIs, the style sheet is inline, and there is no JavaScript, no font, no external
link. A Content-Security-Policy ``<meta>`` forbids scripts and any load that is not a ``data:``
image, so the page stays inert even if a config value were to smuggle markup in; every string from
the summary, the config or the tables is also HTML-escaped.

This module does not import matplotlib: it receives the paths of figures drawn elsewhere
(:mod:`freefloat.plotting`).
"""

from __future__ import annotations

import base64
import html
import json
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from freefloat._core.errors import ProblemDefinitionError, describe
from freefloat.io.atomic import write_text

REPORT_NAME = "report.html"
MARKER = "freefloat-report"
"""Value of the page's ``<meta name="generator">`` (tests and tools recognise a report by it)."""

# The summary rows shown first, in this order: key -> (label, unit).
SUMMARY_ROWS: dict[str, tuple[str, str]] = {
    "status": ("Status", ""),
    "message": ("Message", ""),
    "method": ("Method", ""),
    "robot": ("Robot", ""),
    "objective": ("Objective J = αJ1 + βJ2 + γJ3", ""),
    "J1": ("J1 = tf − t0 (time)", "s"),
    "J2": ("J2 = ∫ τᵀτ dt (effort)", "N² m² s"),
    "J3": ("J3 = ∫ ω0ᵀω0 dt (base disturbance)", "rad²/s"),
    "final_time": ("Final time tf", "s"),
    "base_rotation": ("Base rotation at tf", "rad"),
    "mesh_iterations": ("Mesh iterations", ""),
    "collocation_points": ("Collocation points", ""),
    "intervals": ("Mesh intervals", ""),
    "tolerance": ("Mesh tolerance", ""),
    "max_mesh_error": ("Max mesh error (estimate)", ""),
    "max_simulation_error": ("Max simulation error (DOP853)", ""),
    "max_relative_simulation_error": ("Max relative simulation error", ""),
    "max_between_node_violation": ("Worst constraint excess between nodes (relative)", ""),
    "between_nodes": ("Between the nodes", ""),
    "max_between_node_violation_simulation": (
        "Worst constraint excess along the simulation (relative)",
        "",
    ),
    "between_nodes_simulation": ("Along the simulation", ""),
    "wall_time_s": ("Wall time", "s"),
    "solve_wall_time_s": ("Solve wall time", "s"),
    "scheme": ("Scheme", ""),
    "refiner": ("Refiner", ""),
    "versions": ("Versions", ""),
}

# Captions of the figures freefloat writes; other names get their name as caption.
CAPTIONS: dict[str, str] = {
    "joint_angles": "Joint angles; markers at the collocation points (cf. the paper's Fig. 3).",
    "joint_rates": "Joint rates; markers at the collocation points (cf. the paper's Fig. 4).",
    "angle_errors": (
        "Joint angle error at each collocation point against an independent DOP853 simulation "
        "under the interpolated control (cf. the paper's Fig. 5)."
    ),
    "rate_errors": (
        "Joint rate error at each collocation point against the same simulation "
        "(cf. the paper's Fig. 6)."
    ),
    "torques": (
        "Joint torques τ: control polynomial of each mesh interval, node values, and the "
        "bounds that lie near the data (the others are named in the title)."
    ),
    "base_attitude": (
        "Base attitude disturbed by the arm motion, in rad (spatial: roll, pitch, yaw, the "
        "extrinsic x-y-z Euler angles, and the rotation angle from the start)."
    ),
    "mesh_history": (
        "Mesh refinement history: one row per mesh iteration, each interval coloured by its "
        "number of collocation points."
    ),
    "capture_distance": (
        "Capture: distance from the end effector to the grapple point (m, log scale) along the "
        "independent simulation, against the target's numeric motion; the capture instant "
        "dashed."
    ),
    "capture_speed": (
        "Capture: speed of the end effector relative to the grapple point, |v_ee − v_g| "
        "(m/s, log scale); zero at capture is an impact-free grasp."
    ),
    "capture_momentum": (
        "Capture: the chaser's world momentum p (kg m/s) and L about its CoM (kg m²/s) along the "
        "simulation, and its drift from the task's momentum (log scale): conservation."
    ),
    "capture_clearance": (
        "Capture: clearance of the kept-out frames from the target, their distance to its CoM "
        "less the keep-out radius (m); positive is clear."
    ),
    "detumble_grasp_wrench": (
        "Detumble: the force |F| (N) and the torque about the target's CoM (N m) the end "
        "effector applies to the held target, at the collocation nodes and along the "
        "independent simulation of the detumble phase, with their limits."
    ),
}

_MIME = (
    (b"\x89PNG\r\n\x1a\n", "image/png"),
    (b"GIF87a", "image/gif"),
    (b"GIF89a", "image/gif"),
    (b"\xff\xd8\xff", "image/jpeg"),
)

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0;
       color: #1d2330; background: #f6f7f9; line-height: 1.4; }
main { max-width: 1000px; margin: 0 auto; padding: 1.5rem 1rem 3rem; }
h1 { font-size: 1.5rem; margin: 0 0 0.3rem; }
h2 { font-size: 1.15rem; margin: 2rem 0 0.6rem; border-bottom: 1px solid #d8dbe2; }
.status { display: inline-block; padding: 0.1rem 0.6rem; border-radius: 0.8rem;
          font-weight: 600; font-size: 0.9rem; }
.ok { background: #d8f0dc; color: #17612a; }
.bad { background: #f8dcdc; color: #8a1c1c; }
table { border-collapse: collapse; background: #fff; margin: 0.4rem 0 1rem; font-size: 0.9rem; }
caption { text-align: left; font-weight: 600; padding: 0.3rem 0; }
th, td { border: 1px solid #d8dbe2; padding: 0.25rem 0.6rem; text-align: left;
         vertical-align: top; }
th { background: #eef0f4; font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 0 0 1.5rem; background: #fff; padding: 0.6rem; border: 1px solid #d8dbe2; }
figure img { max-width: 100%; height: auto; display: block; margin: 0 auto; }
figcaption { font-size: 0.9rem; color: #4a5263; margin-top: 0.4rem; }
pre { background: #fff; border: 1px solid #d8dbe2; padding: 0.6rem; overflow-x: auto;
      font-size: 0.8rem; }
footer { font-size: 0.8rem; color: #6b7385; margin-top: 2rem; }
"""

# No scripts, no external anything: only inline style and data: images may load.
_CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"


def write_report(
    directory: str | os.PathLike,
    summary: Mapping[str, Any],
    figures: Mapping[str, str | os.PathLike],
    *,
    animation: str | os.PathLike | None = None,
    tables: Mapping[str, Sequence[Mapping[str, Any]]] | None = None,
    title: str,
) -> Path:
    """Write ``report.html`` into ``directory`` (atomically) and return its path.

    Parameters
    ----------
    directory : path-like
        Where the report goes (created if missing).
    summary : mapping
        The ``summary.json`` dictionary: status, objective, J1 J2 J3, final time, mesh iterations,
        points, errors, wall time, method, ``versions`` (a mapping) and ``config`` (shown as
        JSON). Known keys (:data:`SUMMARY_ROWS`) come first, with labels and units; any other
        key follows under its own name.
    figures : mapping of str to path
        Figure name -> image file (PNG, GIF or JPEG), embedded in this order. Names in
        :data:`CAPTIONS` get a caption, others their name.
    animation : path-like, optional
        The robot animation (GIF), embedded after the figures.
    tables : mapping of str to list of dict, optional
        Caption -> rows (e.g. the comparison of methods: method, time, mesh iterations, nodes,
        max error). Columns are the union of the rows' keys, in order of appearance.
    title : str
        Page title and heading.

    Returns
    -------
    Path
        ``directory / "report.html"``.

    Raises
    ------
    FileNotFoundError
        If a figure or the animation file does not exist.
    ProblemDefinitionError
        If a file is not a PNG, GIF or JPEG image, or an argument has the wrong type.
    """
    if not isinstance(title, str):
        raise ProblemDefinitionError(describe("write_report: title", "a string", title))
    if not isinstance(summary, Mapping):
        raise ProblemDefinitionError(
            describe("write_report: summary", "a mapping (the summary.json dictionary)", summary)
        )
    folder = Path(directory)
    parts = [_header(title, summary), _summary_section(summary)]
    if tables:
        parts.append(_tables_section(tables))
    if figures:
        parts.append("<h2>Figures</h2>")
        for name, path in figures.items():
            caption = CAPTIONS.get(str(name), str(name).replace("_", " ").capitalize())
            parts.append(_figure(path, caption, str(name)))
    if animation is not None:
        parts.append("<h2>Animation</h2>")
        caption = (
            "The robot and its base; the inertial origin (+) is the system centre of mass, "
            "which stays fixed."
        )
        parts.append(_figure(animation, caption, "animation"))
    if isinstance(summary.get("config"), Mapping):
        text = json.dumps(summary["config"], indent=2, sort_keys=False, default=str)
        parts.append(
            "<h2>Configuration</h2>\n<details><summary>Resolved configuration (JSON)</summary>"
            f"\n<pre>{_esc(text)}</pre></details>"
        )
    parts.append(_footer(summary))
    page = "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en">',
            "<head>",
            '<meta charset="utf-8">',
            f'<meta http-equiv="Content-Security-Policy" content="{_CSP}">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f'<meta name="generator" content="{MARKER}">',
            f"<title>{_esc(title)}</title>",
            f"<style>{_CSS}</style>",
            "</head>",
            f'<body>\n<main id="{MARKER}">',
            *parts,
            "</main>\n</body>\n</html>\n",
        ]
    )
    return write_text(folder / REPORT_NAME, page)


# -- sections ------------------------------------------------------------------------------------


def _header(title: str, summary: Mapping[str, Any]) -> str:
    status = summary.get("status")
    success = summary.get("success")
    ok = bool(success) if success is not None else str(status).lower() == "solved"
    badge = (
        f'<span class="status {"ok" if ok else "bad"}">{_esc(status)}</span>'
        if status is not None
        else ""
    )
    return f"<h1>{_esc(title)}</h1>\n<p>{badge}</p>"


def _summary_section(summary: Mapping[str, Any]) -> str:
    rows = []
    skip = {"config", "success", "between_nodes_detail"}
    keys = [k for k in SUMMARY_ROWS if k in summary]
    keys += [k for k in summary if k not in SUMMARY_ROWS and k not in skip]
    for key in keys:
        label, unit = SUMMARY_ROWS.get(key, (str(key).replace("_", " "), ""))
        value = summary[key]
        if key == "base_rotation" and _is_number(value):
            cell = f"{_format(value)} rad ({math.degrees(float(value)):.4g}°)"
            rows.append(_row(label, _esc(cell), numeric=True))
            continue
        numeric = _is_number(value)
        text = _format(value) + (f" {unit}" if unit and numeric else "")
        rows.append(_row(label, _esc(text), numeric=numeric))
    return "<h2>Summary</h2>\n<table>\n" + "\n".join(rows) + "\n</table>"


def _row(label: str, cell_html: str, numeric: bool) -> str:
    cls = ' class="num"' if numeric else ""
    return f'<tr><th scope="row">{_esc(label)}</th><td{cls}>{cell_html}</td></tr>'


def _tables_section(tables: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    if not isinstance(tables, Mapping):
        raise ProblemDefinitionError(
            describe(
                "write_report: tables",
                "a mapping {caption: list of row dicts}",
                type(tables).__name__,
            )
        )
    out = ["<h2>Tables</h2>"]
    for caption, rows in tables.items():
        columns: list[str] = []
        for row in rows:
            if not isinstance(row, Mapping):
                raise ProblemDefinitionError(
                    describe(f"write_report: tables[{caption!r}]", "rows that are dicts", row)
                )
            columns += [str(k) for k in row if str(k) not in columns]
        head = "".join(f'<th scope="col">{_esc(c)}</th>' for c in columns)
        body = []
        for row in rows:
            values = {str(k): v for k, v in row.items()}
            cells = []
            for c in columns:
                value = values.get(c)
                cls = ' class="num"' if _is_number(value) else ""
                cells.append(f"<td{cls}>{_esc(_format(value))}</td>")
            body.append("<tr>" + "".join(cells) + "</tr>")
        out.append(
            f"<table>\n<caption>{_esc(caption)}</caption>\n<thead><tr>{head}</tr></thead>\n"
            "<tbody>\n" + "\n".join(body) + "\n</tbody>\n</table>"
        )
    return "\n".join(out)


def _figure(path: str | os.PathLike, caption: str, name: str) -> str:
    file = Path(path)
    if not file.is_file():
        raise FileNotFoundError(f"write_report: {name}: no such image file: {file}")
    data = file.read_bytes()
    mime = next((m for magic, m in _MIME if data.startswith(magic)), None)
    if mime is None:
        raise ProblemDefinitionError(
            describe(
                f"write_report: {name}",
                "a PNG, GIF or JPEG image",
                f"{file.name} ({data[:8]!r}...)",
                "pass the files freefloat.plotting writes.",
            )
        )
    encoded = base64.b64encode(data).decode("ascii")
    return (
        f'<figure id="{_esc(name)}">\n<img src="data:{mime};base64,{encoded}" '
        f'alt="{_esc(caption)}">\n<figcaption>{_esc(caption)} <small>({_esc(file.name)})'
        "</small></figcaption>\n</figure>"
    )


def _footer(summary: Mapping[str, Any]) -> str:
    versions = summary.get("versions")
    version = versions.get("freefloat") if isinstance(versions, Mapping) else None
    made = f"freefloat {version}" if version else "freefloat"
    return f"<footer>Written by {_esc(made)}. Self-contained: works offline.</footer>"


# -- formatting ----------------------------------------------------------------------------------


def _is_number(value: Any) -> bool:
    # numbers.Real also covers numpy scalars (np.float64, np.int64).
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _format(value: Any) -> str:
    """Plain text of a value (escape it afterwards)."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        number = float(value)
        return f"{number:.6g}" if math.isfinite(number) else str(number)
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {_format(v)}" for k, v in value.items())
    if isinstance(value, list | tuple):
        return ", ".join(_format(v) for v in value)
    return str(value)


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)
