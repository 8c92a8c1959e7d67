"""The capture examples as config files (docs/capture.md, examples/*capture.toml).

The spatial example (``satellite_iiwa14_capture.toml``) is built, not solved (its solve takes
1 to 3.5 minutes on two shared cores: ``benchmarks/capture.py``): its target must tumble and be
within the arm's reach at the guessed capture time. The planar example is solved through
``run_config`` and its capture checked from the ``capture`` section of the summary
``freefloat solve`` writes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import freefloat as ff
from freefloat.io.build import build_robot, build_task
from freefloat.io.config import load_config
from freefloat.planning import Capture

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SPATIAL = EXAMPLES / "satellite_iiwa14_capture.toml"
PLANAR = EXAMPLES / "planar_capture.toml"
# iiwa 14 R820: A2 to A4 0.42 m, A4 to A6 0.40 m, A6 to the flange 0.126 m (robots/library.py)
SHOULDER_TO_FLANGE = 0.42 + 0.40 + 0.126


@pytest.mark.slow
def test_spatial_example_builds_with_a_tumbling_target_within_reach():
    config = load_config(SPATIAL)
    robot = build_robot(config)
    task = build_task(config, robot)
    assert isinstance(task, Capture)
    assert robot.name == "satellite_iiwa14" and task.frame == "flange"
    assert task.tf == (2.0, 10.0) and task.target_states == 7  # the target's [quat, w] states
    assert set(task.bound_sources.values()) == {"task"}  # the iiwa's limits, written out

    # A real tumble: distinct principal moments, 2-3 deg/s about no principal axis.
    target = task.target
    inertia = np.asarray(target.inertia, dtype=float)
    moments = np.linalg.eigvalsh(inertia if inertia.ndim == 2 else np.diag(inertia))
    assert np.min(np.diff(moments)) > 5.0  # kg m^2
    w = np.asarray(target.angular_velocity, dtype=float)
    assert 2.0 <= math.degrees(np.linalg.norm(w)) <= 3.0
    cosines = np.abs(w) / np.linalg.norm(w)  # body frame = principal frame (diagonal inertia)
    assert np.max(cosines) < math.cos(math.radians(20.0))
    start, later = target.state_at(0.0), target.state_at(6.0)
    assert np.linalg.norm(later.angular_velocity_body - start.angular_velocity_body) > 1e-3

    # Within reach at the guessed capture time (the middle of the tf bounds, 6 s): the
    # grapple point is nearer the shoulder (joint 2) than the arm is long (0.87 of it: the
    # placing motion ends with the arm well stretched), and the guess's damped least-squares
    # configuration puts the flange on it to a few cm.
    guess = task.problem().phases[0].guess
    t_guess = float(np.asarray(guess.time)[-1])
    assert t_guess == pytest.approx(6.0)
    x = np.asarray(guess.states)[-1]
    n, k = task.n_joints, robot.attitude_dim
    q, attitude = x[:n], x[2 * n : 2 * n + k]
    f = robot.functions
    base = f.base_position(q, attitude, np.zeros(3))  # zero momentum: the CoM stays put
    shoulder = np.asarray(f.frame_position("link2")(q, base, attitude)).ravel()
    grapple = task.grapple_at(t_guess)
    assert np.linalg.norm(grapple["position"] - shoulder) < 0.95 * SHOULDER_TO_FLANGE
    ee = task.end_effector_at(x, t_guess)
    assert np.linalg.norm(ee["position"] - grapple["position"]) < 0.05
    assert ee["axis"] @ grapple["axis"] > 0.9


@pytest.mark.slow
def test_planar_example_solves_and_meets_the_capture_from_its_summary():
    from freefloat.io.results import summary
    from freefloat.io.run import run_config

    run = run_config(load_config(PLANAR))
    assert run.result.status is ff.Status.SOLVED, run.result.message
    data = summary(run)
    capture = data["capture"]
    assert capture["capture_time"] == pytest.approx(6.01468, abs=1e-4)
    assert data["objective"] == pytest.approx(4.3112991, rel=1e-6)
    sol, sim = capture["solution"], capture["simulation"]
    # Equality constraints at the collocated state (no [task.tolerances]).
    assert sol["position"] <= 1e-9 and sol["velocity"] <= 1e-9
    assert sol["axis"] <= 1e-9 and sol["angular_velocity"] <= 1e-9
    # The independent re-simulation, against the target's numeric motion.
    assert sim["position"] <= 1e-6 and sim["velocity"] <= 1e-6
    assert sim["axis"] <= 1e-6 and sim["angular_velocity"] <= 1e-6
    assert capture["momentum_relative_drift"] <= 1e-10


def test_the_summary_gives_the_keep_out_clearance(tmp_path):
    from freefloat.io.config import parse_config
    from freefloat.io.results import summary
    from freefloat.io.run import run_config

    path = Path(__file__).parents[2] / "examples" / "planar_capture.toml"
    text = path.read_text().replace("[task]\n", "[task]\nkeep_out = 0.2\n", 1)
    run = run_config(parse_config(text, tmp_path / "keep_out.toml"))
    assert run.result.success, run.result.message
    clearance = summary(run)["capture"]["clearance"]
    frames, values = run.task.clearance_along(run.simulation.time, run.simulation.states)
    assert clearance["min_clearance"] == pytest.approx(float(values.min()))
    assert clearance["frame"] in frames and clearance["keep_out"] == 0.2
    assert clearance["min_clearance"] >= -1e-6  # the keep-out constraint holds along the motion
