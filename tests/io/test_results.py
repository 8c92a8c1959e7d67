"""The results directory: schema and contents of every data file, reload and re-simulation."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from freefloat._core.errors import ConfigError
from freefloat.io.config import load_config, parse_config
from freefloat.io.results import dense_trajectory, summary, write_data
from freefloat.io.run import run_config
from freefloat.io.rundir import check_target, results_directory
from freefloat.io.verify_dir import load_solution, verify_directory
from freefloat.outputs import write_results

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"

SUMMARY_KEYS = {
    "status",
    "objective",
    "final_time",
    "J1",
    "J2",
    "J3",
    "mesh_iterations",
    "collocation_points",
    "max_mesh_error",
    "max_simulation_error",
    "wall_time_s",
    "method",
    "versions",
    "config",
}


@pytest.fixture(scope="module")
def run():
    """The paper's experiment (tolerance 1e-3 as in the paper), solved once for this module."""
    return run_config(load_config(EXAMPLE))


@pytest.fixture(scope="module")
def directory(run, tmp_path_factory):
    path = tmp_path_factory.mktemp("results") / "seed"
    with results_directory(path, force=False) as staging:
        shutil.copyfile(EXAMPLE, staging / "config.toml")
        write_data(staging, run)
    return path


def _read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    return rows[0], rows[1:]


def test_data_files_are_written_atomically(directory):
    names = sorted(p.name for p in directory.iterdir())
    assert names == [
        "config.toml",
        "mesh_history.json",
        "nodes.csv",
        "run.json",
        "solution.json",
        "summary.json",
        "trajectory.csv",
    ]  # no temporary files left behind


def test_summary_schema(directory, run):
    data = json.loads((directory / "summary.json").read_text(encoding="utf-8"))
    assert set(data) >= SUMMARY_KEYS
    expected = summary(run)
    assert expected["config"]["method"]["max_wall_time"] == math.inf
    expected["config"]["method"]["max_wall_time"] = None  # strict JSON: inf is written as null
    assert data == json.loads(json.dumps(expected, allow_nan=False))
    assert data["status"] == "solved" and data["success"] is True
    assert set(data["versions"]) == {"freefloat", "casadi", "ipopt", "blas", "python"}
    assert "OpenBLAS" in data["versions"]["blas"] or "openblas" in data["versions"]["blas"]
    assert all(isinstance(v, str) and v for v in data["versions"].values())
    assert data["versions"]["ipopt"] != "unknown"
    assert data["method"] == "radau/hp-adaptive"
    assert data["config"]["task"]["weights"] == {"time": 0.7, "effort": 0.1, "base": 2.0}
    assert data["config"]["method"]["tolerance"] == 1e-3
    assert data["mesh_iterations"] == len(run.result.history) >= 2
    assert data["max_mesh_error"] < 1e-3
    assert 0 < data["max_simulation_error"] < 1e-2
    assert data["final_time"] == pytest.approx(run.result.phase().tf, rel=0)
    assert data["J1"] == pytest.approx(data["final_time"], rel=1e-14)
    assert data["wall_time_s"] >= data["solve_wall_time_s"] > 0


def test_objective_is_the_weighted_sum_of_the_cost_terms(directory):
    data = json.loads((directory / "summary.json").read_text(encoding="utf-8"))
    w = data["config"]["task"]["weights"]
    total = w["time"] * data["J1"] + w["effort"] * data["J2"] + w["base"] * data["J3"]
    assert total == pytest.approx(data["objective"], rel=1e-8)
    assert min(data["J1"], data["J2"], data["J3"]) > 0


def test_trajectory_csv_is_a_uniform_grid_of_the_solution(directory, run):
    header, rows = _read_csv(directory / "trajectory.csv")
    # SI units in brackets; the torques named as in nodes.csv and solution.json (tau_*).
    assert header == [
        "time [s]",
        "q_joint1 [rad]",
        "q_joint2 [rad]",
        "qd_joint1 [rad/s]",
        "qd_joint2 [rad/s]",
        "tau_joint1 [N m]",
        "tau_joint2 [N m]",
        "theta0 [rad]",
        "w0_z [rad/s]",
    ]
    table = np.array(rows, dtype=float)
    phase = run.result.phase()
    time = table[:, 0]
    assert time.size == 501
    assert time[0] == phase.t0 and time[-1] == pytest.approx(phase.tf, rel=1e-15)
    np.testing.assert_allclose(np.diff(time), (phase.tf - phase.t0) / 500, rtol=1e-9)
    np.testing.assert_allclose(table[:, 1:5], phase.state(time), rtol=0, atol=1e-14)
    np.testing.assert_allclose(table[:, 5:7], phase.control(time), rtol=0, atol=1e-14)
    assert table[0, 7] == 0.0  # base attitude starts at its initial value
    # The base angle is the integral of its rate (trapezoid on 501 points: O(h^2) ~ 1e-5).
    integral = np.concatenate(
        [[0.0], np.cumsum(np.diff(time) * 0.5 * (table[1:, 8] + table[:-1, 8]))]
    )
    np.testing.assert_allclose(table[:, 7], integral, rtol=0, atol=1e-4)
    assert np.all(np.isfinite(table))


def test_nodes_csv_rows_are_the_collocation_points(directory, run):
    header, rows = _read_csv(directory / "nodes.csv")
    phase = run.result.phase()
    assert header == [
        "kind",
        "interval",
        "time [s]",
        "q_joint1 [rad]",
        "q_joint2 [rad]",
        "qd_joint1 [rad/s]",
        "qd_joint2 [rad/s]",
        "tau_joint1 [N m]",
        "tau_joint2 [N m]",
    ]
    # The bare names are the problem's (and solution.json's) names of its variables.
    names = [column.split(" [")[0] for column in header[3:]]
    assert names == [*phase.state_names, *phase.control_names]
    solution = json.loads((directory / "solution.json").read_text(encoding="utf-8"))
    assert names == solution["state_names"] + solution["control_names"]
    data = json.loads((directory / "summary.json").read_text(encoding="utf-8"))
    nodes = [r for r in rows if r[0] == "node"]
    ends = [r for r in rows if r[0] == "end"]
    assert len(nodes) == data["collocation_points"] == phase.mesh.n_points
    assert len(ends) == 1  # Radau: the state point at tf carries no control
    assert all(math.isnan(float(v)) for v in ends[0][-2:])
    intervals = [int(r[1]) for r in rows]
    assert intervals == sorted(intervals)
    assert set(intervals) == set(range(phase.mesh.n_intervals))
    for k in range(phase.mesh.n_intervals):
        in_k = sum(1 for r in nodes if int(r[1]) == k)
        assert in_k == phase.mesh.degrees[k]
    np.testing.assert_array_equal([float(r[2]) for r in rows], phase.time)
    np.testing.assert_array_equal(np.array([r[3:7] for r in rows], dtype=float), phase.states)
    np.testing.assert_array_equal(np.array([r[7:] for r in nodes], dtype=float), phase.controls)


def test_mesh_history_has_one_entry_per_iteration(directory, run):
    history = json.loads((directory / "mesh_history.json").read_text(encoding="utf-8"))
    assert len(history) == len(run.result.history)
    assert [row["iteration"] for row in history] == list(range(len(history)))
    for row, original in zip(history, run.result.history, strict=True):
        assert row["n_points"] == original.n_points
        assert row["max_error"] == pytest.approx(original.max_error, rel=1e-15)
        assert row["nlp_status"] == "solved"
        assert len(row["errors"][0]) == len(row["degrees"][0]) == len(row["breakpoints"][0]) - 1
    assert history[0]["degrees"] == [[10]]  # the paper's initial mesh: P = 10, S = 1
    assert history[-1]["max_error"] < 1e-3 <= history[0]["max_error"]


def test_solution_reloads_exactly_and_verify_agrees(directory, run):
    solution, recorded = load_solution(directory)
    original = run.result.phase()
    phase = solution.phase(0)
    np.testing.assert_array_equal(phase.states, original.states)
    np.testing.assert_array_equal(phase.controls, original.controls)
    assert phase.mesh == original.mesh
    assert recorded["max_simulation_error"] == run.simulation.max_error
    check = verify_directory(directory)
    assert check.agrees
    assert check.simulation.success
    assert check.simulation.max_error == pytest.approx(run.simulation.max_error, rel=1e-6)


def test_verify_disagrees_with_a_tampered_record(directory, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(directory, copy)
    data = json.loads((copy / "summary.json").read_text(encoding="utf-8"))
    data["max_simulation_error"] *= 10
    (copy / "summary.json").write_text(json.dumps(data), encoding="utf-8")
    assert not verify_directory(copy).agrees


def test_load_solution_of_a_directory_that_is_not_a_result(tmp_path):
    with pytest.raises(ConfigError, match="expected a freefloat results directory with"):
        load_solution(tmp_path)


def test_check_target(tmp_path):
    new = check_target(tmp_path / "a" / "b", force=False)
    assert not new.exists()  # checked, nothing created
    new.mkdir(parents=True)
    (new / "summary.json").write_text("{}")
    with pytest.raises(ConfigError, match=r"--out .*: expected an empty or new directory.*--force"):
        check_target(new, force=False)
    assert check_target(new, force=True) == new
    (new / "summary.json").unlink()
    (new / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match=r"expected a freefloat results directory.*notes.txt"):
        check_target(new, force=True)  # --force replaces results only, never other files
    file = tmp_path / "file"
    file.write_text("x")
    with pytest.raises(ConfigError, match="expected a directory, got a file"):
        check_target(file, force=True)


def test_write_results_without_figures_adds_the_report(run, tmp_path):
    files = write_results(tmp_path / "out", run, figures=False, animation=False)
    assert {"summary", "trajectory", "nodes", "solution", "mesh_history", "report"} <= set(files)
    assert not any(p.suffix in (".png", ".gif") for p in (tmp_path / "out").iterdir())
    html = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    assert "seed_two_link" in html
    with pytest.raises(ConfigError, match="--force"):
        write_results(tmp_path / "out", run, figures=False)


def test_dense_trajectory_points(run):
    traj = dense_trajectory(run, points=11)
    assert traj is not None
    assert traj["time"].shape == (11,)
    assert traj["q"].shape == traj["qd"].shape == traj["u"].shape == (11, 2)
    assert traj["attitude"].shape == traj["omega"].shape == (11, 1)


def test_write_results_with_figures_and_animation(run, tmp_path):
    files = write_results(tmp_path / "out", run, figures=True, animation=True)
    pngs = sorted(p.name for p in (tmp_path / "out").glob("*.png"))
    assert "mesh_history.png" in pngs and len(pngs) >= 5
    assert (tmp_path / "out" / "animation.gif").stat().st_size > 0
    html = (tmp_path / "out" / "report.html").read_text(encoding="utf-8")
    for name, path in files.items():
        if path.suffix == ".png":
            assert path.stat().st_size > 1000, name
    assert html.count("data:image/png;base64,") >= len(pngs)


@pytest.mark.parametrize("scheme", ["radau", "gauss"])
def test_nodes_csv_intervals_on_a_multi_interval_mesh(tmp_path, scheme):
    """Each node's interval is the one it is collocated in, also on breakpoints (Radau's
    first node of an interval sits on one and used to be given to the interval before)."""
    text = EXAMPLE.read_text(encoding="utf-8").replace('scheme = "radau"', f'scheme = "{scheme}"')
    text = text.replace("intervals = 1 ", "intervals = 3 ").replace("degree = 10 ", "degree = 5 ")
    config = parse_config(text + "\n", tmp_path / "cfg.toml")
    assert (config.method.intervals, config.method.degree) == (3, 5)
    config = config.with_method("p-radau" if scheme == "radau" else "gpm")
    run = run_config(config)
    write_data(tmp_path, run)
    _, rows = _read_csv(tmp_path / "nodes.csv")
    phase = run.result.phase()
    disc = phase.discretisation
    nodes = [r for r in rows if r[0] == "node"]
    assert [int(r[1]) for r in nodes] == [int(k) for k in disc.node_interval]
    assert [sum(int(r[1]) == k for r in nodes) for k in range(3)] == list(phase.mesh.degrees)
    ends = [int(r[1]) for r in rows if r[0] == "end"]
    # Radau: only tf is not a node; Gauss: every interval's start and tf.
    assert ends == ([2] if scheme == "radau" else [0, 1, 2, 2])


def test_units_of_prismatic_joints_and_of_the_quaternion():
    from types import SimpleNamespace

    from freefloat.io.results import joint_units, state_units
    from freefloat.models import Body, FreeFloatingRobot, Joint

    inertia = np.eye(3)
    bodies = [Body(name, 1.0, np.zeros(3), 0.1 * inertia) for name in ("a", "b")]
    robot = FreeFloatingRobot.from_parts(
        [Body("base", 10.0, np.zeros(3), inertia), *bodies],
        [Joint("turn", "revolute", "base", "a"), Joint("slide", "prismatic", "a", "b")],
    )
    run = SimpleNamespace(robot=robot)
    assert joint_units(run) == (["rad", "m"], ["rad/s", "m/s"], ["N m", "N"])
    names = ["q_turn", "q_slide", "qd_turn", "qd_slide", "e0_x", "e0_y", "e0_z", "n0"]
    assert state_units(run, names) == ["rad", "m", "rad/s", "m/s", "-", "-", "-", "-"]
    assert state_units(run, [*names[:4], "theta0"])[-1] == "rad"
    # A capture task carries its target's attitude quaternion and body rates after the base's.
    target = ["target_e_x", "target_e_y", "target_e_z", "target_n", "target_w_x", "target_w_z"]
    units = state_units(run, [*names, *target])[len(names) :]
    assert units == ["-", "-", "-", "-", "rad/s", "rad/s"]


# -- the drawing split in two processes (freefloat.outputs.in_two) -------------------------------


def test_in_two_runs_the_second_half_in_a_child(monkeypatch):
    import os

    from freefloat import outputs

    monkeypatch.setattr(outputs, "can_fork", lambda: True)
    parent = os.getpid()
    mine, theirs = outputs.in_two(os.getpid, lambda: {"pid": os.getpid(), "path": Path("x")})
    assert mine == parent
    assert theirs["pid"] != parent and theirs["path"] == Path("x")  # pickled back


def test_in_two_redoes_here_what_the_child_failed(monkeypatch):
    import os

    from freefloat import outputs

    monkeypatch.setattr(outputs, "can_fork", lambda: True)
    parent = os.getpid()

    def there() -> str:
        if os.getpid() != parent:
            raise OSError(28, "No space left on device")  # in the child only
        return "drawn here"

    assert outputs.in_two(lambda: 1, there) == (1, "drawn here")


def test_in_two_stops_the_child_when_this_half_fails(monkeypatch, tmp_path):
    import time

    from freefloat import outputs

    monkeypatch.setattr(outputs, "can_fork", lambda: True)

    def here() -> None:
        raise KeyboardInterrupt  # Ctrl-C while drawing

    def there() -> None:
        time.sleep(20)
        (tmp_path / "late").write_text("the child ran on", encoding="utf-8")

    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        outputs.in_two(here, there)
    assert time.perf_counter() - start < 10
    assert not (tmp_path / "late").exists()


def test_can_fork_follows_the_switch_and_never_forks_from_a_thread(monkeypatch):
    import threading

    from freefloat import outputs

    monkeypatch.delenv("FREEFLOAT_FIGURE_HELPER", raising=False)
    assert not outputs.can_fork()  # off unless asked for: it did not pay on 2 shared cores
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "off")
    assert not outputs.can_fork()
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "on")
    seen = []
    worker = threading.Thread(target=lambda: seen.append(outputs.can_fork()))
    worker.start()
    worker.join()
    assert seen == [False]


SAME_FILES = r"""
import hashlib, json, sys
from pathlib import Path
import os
from freefloat.io.config import load_config
from freefloat.io.run import run_config
from freefloat.outputs import can_fork, write_results
run = run_config(load_config(sys.argv[1]))
os.environ["FREEFLOAT_FIGURE_HELPER"] = sys.argv[3]
two_cpus = sys.platform == "linux" and len(os.sched_getaffinity(0)) >= 2
assert can_fork() == (sys.argv[3] == "on" and two_cpus)
files = write_results(Path(sys.argv[2]), run)
print(json.dumps({k: hashlib.sha256(p.read_bytes()).hexdigest() for k, p in files.items()
                  if p.suffix in (".png", ".gif")}))
"""


def test_the_helper_process_draws_the_same_files(tmp_path):
    # A fresh interpreter (one thread, as on the command line), once with the helper and once
    # without: the same figures and GIF, byte for byte, and a results directory that verifies.
    import subprocess
    import sys

    hashes = {}
    for switch in ("on", "off"):
        done = subprocess.run(
            [sys.executable, "-c", SAME_FILES, str(EXAMPLE), str(tmp_path / switch), switch],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert done.returncode == 0, done.stderr[-2000:]
        hashes[switch] = json.loads(done.stdout.strip().splitlines()[-1])
    assert hashes["on"] == hashes["off"]
    assert {"animation", "mesh_history", "torques", "base_attitude"} <= set(hashes["on"])
    assert verify_directory(tmp_path / "on").agrees


def test_a_helper_that_never_answers_is_given_up():
    import os
    import time

    from freefloat.outputs import _read_until_closed

    read, write = os.pipe()
    try:
        os.write(write, b"partial")
        assert _read_until_closed(read, time.monotonic() + 0.2) is None  # writer still open
        os.close(write)
        write = -1
        assert _read_until_closed(read, time.monotonic() + 5) == b""  # the rest, then closed
    finally:
        os.close(read)
        if write >= 0:
            os.close(write)
