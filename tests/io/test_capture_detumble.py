"""Capture, then detumble, from a config file: ``[task.detumble]`` on a capture task.

The example ``examples/planar_capture_detumble.toml`` is solved once (about 5 s on the shared
2-core machine) and checked against quantities its own constraints do not give: the total
momentum of chaser and target rebuilt along the independent simulation of **each** phase (the
target from its numeric motion before capture), the grasp wrench along the detumble's
simulation, and the target's pose at capture from ``TargetBody.state_at``.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np
import pytest

import freefloat as ff
from freefloat._core.errors import ConfigError
from freefloat.io.build import build_robot, build_task, problem_of
from freefloat.io.config import load_config, parse_config
from freefloat.planning import Capture, CaptureAndDetumble
from freefloat.planning.detumble import detumble_report

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "planar_capture_detumble.toml"
TEXT = EXAMPLE.read_text(encoding="utf-8")


def _build(text: str):
    config = parse_config(text, "capture.toml")
    return config, build_task(config, build_robot(config))


# -- the config ---------------------------------------------------------------------------------


def test_detumble_table_round_trip():
    config, task = _build(TEXT)
    assert config.task["detumble"] == {
        "duration": [0.5, 30.0],
        "max_grasp_force": 0.2,
        "max_grasp_torque": 0.05,
        "weights": {"time": 1.0, "effort": 0.1},
    }
    assert isinstance(task, Capture)
    plan = task.detumble
    assert isinstance(plan, CaptureAndDetumble) and plan.capture is task
    assert plan.duration == (0.5, 30.0) and plan.duration_bounds == (0.5, 30.0)
    assert (plan.max_grasp_force, plan.max_grasp_torque) == (0.2, 0.05)
    assert (plan.weights.time, plan.weights.effort) == (1.0, 0.1)
    assert plan.torque_bounds is None  # the capture's
    problem = problem_of(task)
    assert [p.name for p in problem.phases] == ["capture", "detumble"]
    names = [c.name for c in problem.phases[1].path_constraints]
    assert names == ["grasp_force", "grasp_torque"]
    # summary.json records the resolved table; the text re-read gives the same task.
    resolved = json.loads(json.dumps(config.resolved()))
    assert resolved["task"]["detumble"] == config.task["detumble"]
    assert parse_config(config.text, "again.toml").task == config.task


def test_fixed_duration_and_detumble_torque_bounds():
    text = TEXT.replace("duration = [0.5, 30]", "duration = 2.5").replace(
        "# torque_bounds: the", "torque_bounds = [[-5, -4], [5, 4]]\n# the"
    )
    _, task = _build(text)
    plan = task.detumble
    assert plan.duration == 2.5 and plan.duration_bounds == (2.5, 2.5)
    bounds = [c.bounds for c in plan.phase().controls]
    assert bounds == [(-5.0, 5.0), (-4.0, 4.0)]
    assert [c.bounds for c in task.phase().controls] == [(-10.0, 10.0), (-8.0, 8.0)]


def test_a_capture_without_detumble_is_one_phase():
    start, end = TEXT.index("[task.detumble]"), TEXT.index("[target]")
    _, task = _build(TEXT[:start] + TEXT[end:])
    assert task.detumble is None
    assert [p.name for p in problem_of(task).phases] == ["capture"]


@pytest.mark.parametrize(
    ("old", "new", "key", "fragments"),
    [
        (
            "max_grasp_force = 0.2",
            "max_grasp_forse = 0.2",
            "task.detumble.max_grasp_forse",
            ["unknown key", "Did you mean 'max_grasp_force'?"],
        ),
        (
            "effort = 0.1                        # int tau^T tau over the detumble",
            "efort = 0.1",
            "task.detumble.weights.efort",
            ["unknown key", "Did you mean 'effort'?"],
        ),
        (
            "max_grasp_torque = 0.05",
            "max_grasp_torque = -0.05",
            "task.detumble.max_grasp_torque",
            ["expected a positive number", "got -0.05"],
        ),
        (
            "duration = [0.5, 30]",
            "duration = [3, 1]",
            "task.detumble.duration",
            ["0 < lo <= hi", "got (3.0, 1.0)"],
        ),
        (
            "duration = [0.5, 30]",
            'duration = "long"',
            "task.detumble.duration",
            ["'long'"],
        ),
        (
            "time = 1.0                          # detumble duration",
            "time = 0",
            "task.detumble.weights",
            ["a positive time or effort weight", "Fix:"],
        ),
        (
            'kind = "capture"',
            'kind = "capture-detumble"',
            "task.kind",
            ["[task.detumble]", 'kind = "capture"', "Fix:"],
        ),
    ],
)
def test_mistakes_name_file_and_key(old, new, key, fragments):
    text = TEXT.replace(old, new, 1)
    assert text != TEXT
    if key == "task.detumble.weights":
        text = text.replace(
            "effort = 0.1                        # int tau^T tau over the detumble", "effort = 0"
        )
    with pytest.raises(ConfigError) as caught:
        _build(text)
    message = str(caught.value)
    assert message.startswith(f"capture.toml:{key}:"), message
    for fragment in fragments:
        assert fragment in message, message


def test_detumble_on_a_point_to_point_task_is_refused():
    text = """
[robot]
library = "seed_two_link"
[task]
q0 = [0.1, 0.2]
qf = [0.5, 0.6]
[task.detumble]
duration = 1.0
"""
    with pytest.raises(ConfigError, match=r"t\.toml:task\.detumble: expected .*capture task"):
        parse_config(text, "t.toml")


# -- the example, solved ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run():
    from freefloat.io.run import run_config

    done = run_config(load_config(EXAMPLE))
    assert done.result.status is ff.Status.SOLVED, done.result.message
    return done


def test_example_solves_to_its_tolerance_and_simulates_both_phases(run):
    result = run.result
    assert result.history[-1].max_error <= 1e-6
    assert len(result.solution.phases) == 2
    sim = run.simulation
    assert sim.success and sim.detumble is not None and sim.detumble.success
    # Each phase simulated on its own, from its collocated initial state.
    capture, detumble = result.solution.phase(0), result.solution.phase(1)
    np.testing.assert_allclose(sim.states[0], capture.states[0], rtol=0, atol=0)
    np.testing.assert_allclose(sim.detumble.states[0], detumble.states[0], rtol=0, atol=0)
    assert sim.time[-1] == pytest.approx(capture.tf) and sim.detumble.time[0] == detumble.t0
    assert np.max(np.abs(sim.detumble.final_error)) <= 1e-6
    print(
        f"\ncapture-detumble example: solved in {result.wall_time:.2f} s, "
        f"{len(result.history)} mesh iteration(s), J = {result.objective:.8g}, capture at "
        f"{capture.tf:.6g} s, at rest at {detumble.tf:.6g} s"
    )


def test_momentum_is_conserved_through_both_phases_in_simulation(run):
    plan = run.task.detumble
    report = detumble_report(plan, run.result, run.simulation, run.simulation.detumble)
    start = np.asarray(report.momentum_start)
    # Chaser plus target at t0 is the stack's momentum computed in closed form from the task.
    np.testing.assert_allclose(start, plan.stack_momentum, rtol=1e-13, atol=1e-13)
    for name in ("momentum_before_capture", "momentum_after_capture", "momentum_end"):
        h = np.asarray(getattr(report, name))
        assert np.linalg.norm(h - start) / np.linalg.norm(start) <= 1e-9, name
    assert report.momentum_relative_drift <= 1e-9
    # The base is not actuated: the stack keeps turning with its angular momentum.
    assert report.final_base_rate > 0.01
    print(
        f"\nmomentum through both phases: relative drift {report.momentum_relative_drift:.2g} "
        f"(after capture {report.momentum_after_capture}, start {report.momentum_start})"
    )


def test_the_wrench_limits_hold_at_the_solution(run):
    plan = run.task.detumble
    report = detumble_report(plan, run.result, run.simulation, run.simulation.detumble)
    # IPOPT's constraint tolerance (1e-8 on |F|^2 <= F_max^2) is the only slack.
    assert report.max_grasp_force_solution <= 0.2 * (1 + 1e-6)
    assert report.max_grasp_torque_solution <= 0.05 * (1 + 1e-6)
    # Both bounds are active in this example: the detumble is as fast as the grasp allows.
    assert report.max_grasp_force_solution >= 0.2 * (1 - 1e-6)
    assert report.max_grasp_torque_solution >= 0.05 * (1 - 1e-6)
    # Between the nodes, along the simulation, within the mesh tolerance of the limits.
    assert report.max_grasp_force_simulation <= 0.2 * (1 + 1e-5)
    assert report.max_grasp_torque_simulation <= 0.05 * (1 + 1e-4)
    # The stack at rest.
    assert max(abs(v) for v in report.final_joint_rates_solution) <= 1e-9
    assert max(abs(v) for v in report.final_joint_rates_simulation) <= 1e-9


def test_the_held_target_starts_where_the_free_target_is_at_capture(run):
    plan, task = run.task.detumble, run.task
    detumble = run.result.solution.phase(1)
    centre, angle, grapple = plan.target_pose_along([detumble.t0], detumble.states[:1])
    free = task.target.state_at(detumble.t0)
    np.testing.assert_allclose(centre[0], free.position[:2], atol=1e-9)
    np.testing.assert_allclose(grapple[0], free.grapple_position[:2], atol=1e-9)
    turned = 2 * math.atan2(free.attitude[2], free.attitude[3])
    assert math.remainder(angle[0] - turned, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_summary_figure_and_report(run, tmp_path):
    from freefloat.io.report import CAPTIONS, write_report
    from freefloat.io.results import write_data
    from freefloat.plotting.capture import capture_figures

    write_data(tmp_path, run)
    summary = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    section = summary["capture"]["detumble"]
    assert section["duration"] == pytest.approx(section["end_time"] - section["capture_time"])
    wrench = section["grasp_wrench"]
    assert (wrench["force_limit"], wrench["torque_limit"]) == (0.2, 0.05)
    assert wrench["max_force_solution"] <= 0.2 * (1 + 1e-6)
    for key in ("max_torque_solution", "max_force_simulation", "max_torque_simulation"):
        assert wrench[key] > 0
    momentum = section["momentum"]
    assert set(momentum) == {
        "start",
        "before_capture",
        "after_capture",
        "end",
        "drift",
        "relative_drift",
    }
    assert momentum["relative_drift"] <= 1e-9
    assert len(section["final_joint_rates_simulation"]) == 2
    for key in ("base_rotation", "max_base_rate", "final_base_rate", "max_simulation_error"):
        assert math.isfinite(section[key])
    assert summary["config"]["task"]["detumble"]["max_grasp_force"] == 0.2
    figures = capture_figures(run.task, run.simulation, tmp_path)
    assert figures["detumble_grasp_wrench"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "detumble_grasp_wrench" in CAPTIONS
    page = write_report(tmp_path, summary, figures, title="t").read_text(encoding="utf-8")
    assert html.escape(CAPTIONS["detumble_grasp_wrench"]) in page
    assert "detumble_grasp_wrench.png" in page


def test_animation_holds_the_target_at_the_end_effector(run, tmp_path, monkeypatch):
    from PIL import Image

    from freefloat.plotting import animation

    seen = {}
    build = animation._Scene.build

    def spy(*args, **kwargs):
        seen["scene"] = build(*args, **kwargs)
        return seen["scene"]

    monkeypatch.setattr(animation._Scene, "build", staticmethod(spy))
    path = animation.animate(run.result, run.task, tmp_path / "animation.gif", frames=60)
    with Image.open(path) as gif:
        assert gif.n_frames == 60
    scene = seen["scene"]
    capture, detumble = run.result.solution.phase(0), run.result.solution.phase(1)
    held = int(scene.held.sum())
    # The frames shared in proportion to the phases' lengths (here 2.0 s of 8.0 s: 15 frames).
    first = round(60 * (capture.tf - capture.t0) / (detumble.tf - capture.t0))
    assert held == 60 - first == 15 and not scene.held[0] and scene.held[-1]
    # The last frame: the target where the stack's frame puts it, in the drawing frame (the
    # chaser's CoM before capture), the grapple point on the end effector.
    plan, task = run.task.detumble, run.task
    centre, _, grapple = plan.target_pose_along([detumble.tf], detumble.states[-1:])
    drift = (detumble.tf - capture.t0) * task.com_velocity
    np.testing.assert_allclose(scene.target.centre[-1], centre[0] - drift, atol=1e-12)
    np.testing.assert_allclose(scene.target.grapple[-1], grapple[0] - drift, atol=1e-12)
    np.testing.assert_allclose(scene.target.grapple[-1], scene.ee[-1, 0], atol=1e-9)
    # Before capture the target is the free one (numeric motion), at capture on the end effector.
    last = int(np.argmax(scene.held)) - 1
    np.testing.assert_allclose(scene.target.grapple[last], scene.ee[last, 0], atol=1e-6)


def test_the_detumble_phase_has_its_own_data_files(run, tmp_path):
    import csv

    from freefloat.io.results import write_data

    files = write_data(tmp_path, run)
    assert {"trajectory_detumble", "nodes_detumble"} <= set(files)
    detumble = run.result.solution.phase(1)
    with (tmp_path / "trajectory_detumble.csv").open(encoding="utf-8") as handle:
        rows = list(csv.reader(handle))
    header, first, last = rows[0], rows[1], rows[-1]
    assert header[:3] == ["time [s]", "q_joint1 [rad]", "q_joint2 [rad]"]
    assert header[-2:] == ["tau_joint1 [N m]", "tau_joint2 [N m]"]
    assert float(first[0]) == pytest.approx(detumble.t0, abs=1e-12)
    assert float(last[0]) == pytest.approx(detumble.tf, abs=1e-12)
    # Its first row is the phase's initial state; its last one is at rest.
    n_states = len(detumble.state_names)
    assert np.allclose([float(v) for v in first[1 : 1 + n_states]], detumble.states[0], atol=1e-12)
    assert np.allclose([float(v) for v in last[3:5]], 0.0, atol=1e-9)
    with (tmp_path / "nodes_detumble.csv").open(encoding="utf-8") as handle:
        nodes = list(csv.reader(handle))
    assert nodes[0][:3] == ["kind", "interval", "time [s]"]
    assert len(nodes) - 1 == len(detumble.time)
    saved = json.loads((tmp_path / "solution.json").read_text(encoding="utf-8"))
    assert [p["phase"] for p in saved["phases"]] == ["capture", "detumble"]
    assert saved["phase"] == "capture"  # the first phase stays at the top level
    assert saved["phases"][1]["states"] == detumble.states.tolist()


# -- a spatial capture, then detumble (config only; solved in tests/planning) -------------------

SPATIAL = EXAMPLE.parents[1] / "benchmarks" / "configs" / "satellite_iiwa14_capture_detumble.toml"


def test_spatial_example_builds_a_full_orientation_capture_and_detumble():
    config = load_config(SPATIAL)
    assert config.task["orientation"] == "full"
    assert config.task["roll_axis"] == [1.0, 0.0, 0.0]
    np.testing.assert_allclose(
        config.task["grasp_roll_axis"], [math.cos(2.2529), math.sin(2.2529), 0.0], atol=1e-15
    )
    task = build_task(config, build_robot(config))
    assert isinstance(task, Capture) and task.orientation == "full"
    relative = task.grasp_rotation
    assert relative is not None
    np.testing.assert_allclose(relative @ [0.0, 0.0, 1.0], task.target.grasp_axis, atol=1e-15)
    np.testing.assert_allclose(
        relative @ [1.0, 0.0, 0.0], [math.cos(2.2529), math.sin(2.2529), 0.0], atol=1e-15
    )
    plan = task.detumble
    assert isinstance(plan, CaptureAndDetumble) and plan.spatial
    problem = problem_of(task)
    capture, detumble = problem.phases
    assert [c.name for c in capture.boundary_constraints][-2:] == [
        "capture_roll",
        "capture_roll_sign",
    ]
    # The detumble carries q, qd and the base quaternion; the capture also the target's 7.
    assert len(capture.states) == 2 * 7 + 4 + 7 and len(detumble.states) == 2 * 7 + 4
    assert detumble.state_names == capture.state_names[: 2 * 7 + 4]
    assert plan.stack_momentum.shape == (6,)


@pytest.mark.parametrize(
    ("old", "new", "key", "fragments"),
    [
        (
            '\norientation = "full"',
            '\norientation = "roll"',
            "task.orientation",
            ["'roll'", "full"],
        ),
        (
            "\nroll_axis = [1, 0, 0]",
            "\nroll_axis = [0, 0, 1]",
            "task: roll_axis",
            ["normal to [0.0, 0.0, 1.0]", "Fix:"],
        ),
        (
            '\norientation = "full"',
            '\norientation = "axis"',
            "task: roll_axis",
            ['orientation = "full"', "Fix:"],
        ),
    ],
)
def test_spatial_orientation_mistakes_name_file_and_key(old, new, key, fragments):
    text = SPATIAL.read_text(encoding="utf-8")
    changed = text.replace(old, new, 1)
    assert changed != text
    with pytest.raises(ConfigError) as caught:
        config = parse_config(changed, "spatial.toml")
        build_task(config, build_robot(config))
    message = str(caught.value)
    # The parser names file:task.<key>; the task's own checks file:task: <key> (as every
    # capture task's message).
    assert message.startswith(f"spatial.toml:{key}:"), message
    for fragment in fragments:
        assert fragment in message, message
