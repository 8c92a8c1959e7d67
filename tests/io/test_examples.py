"""Every example config in examples/ loads, validates and builds its task. Only the vendor arm
is solved here (about 10 s, slow tier): the other spatial examples take minutes; their solves
are recorded in docs/ and benchmarks/."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import freefloat as ff
from freefloat.io.build import build_robot, build_setup, build_task
from freefloat.io.config import load_config

EXAMPLES = sorted(
    p
    for p in (Path(__file__).parents[2] / "examples").glob("*.toml")
    if not p.name.startswith("sweep")
)


def test_there_are_examples():
    names = {p.name for p in EXAMPLES}
    assert {"seed_two_link.toml", "satellite_iiwa14_reach.toml", "dual_arm_satellite.toml"} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_builds(path: Path):
    config = load_config(path)
    task = build_task(config, build_robot(config))
    setup = build_setup(config)
    phase = task.problem().phases[0]
    assert phase.n_states >= 2 * task.n_joints
    assert setup.refiner.tolerance == config.method.tolerance


def test_seed_example_states_the_paper():
    """examples/seed_two_link.toml is the paper's experiment (seed-spec section 6)."""
    import math

    config = load_config(Path(__file__).parents[2] / "examples" / "seed_two_link.toml")
    task = config.task
    assert task["q0"] == pytest.approx([math.pi / 14, math.pi / 19])
    assert task["qf"] == pytest.approx([math.pi / 3, 4 * math.pi / 5])
    assert task["weights"] == {"time": 0.7, "effort": 0.1, "base": 2.0}
    assert task["torque_bounds"] == [[-10.0, -8.0], [10.0, 8.0]]
    assert task["rate_bounds"] == [-1.0, 1.0]
    assert (config.method.intervals, config.method.degree) == (1, 10)
    assert config.method.tolerance == 1e-3
    assert config.robot == {"library": "seed_two_link"}


@pytest.mark.slow
def test_the_vendor_arm_example_keeps_its_urdf_limits():
    """The UR5 example states no bounds: the URDF's limits hold at the nodes, for the torques,
    and along the independent simulation of the optimal control (positions and rates)."""
    from freefloat.io.run import run_config

    config = load_config(Path(__file__).parents[2] / "examples" / "satellite_ur5_reach.toml")
    run = run_config(config)  # to 1e-6, about 10 s
    assert run.result.status is ff.Status.SOLVED
    limits = run.robot.joint_limits
    assert run.task.bound_sources == dict.fromkeys(
        ("joint_bounds", "rate_bounds", "torque_bounds"), "urdf"
    )
    n = run.robot.n_joints
    phase = run.result.phase()
    lo, hi = limits.position
    # wrist_3 rides its upper limit 2 pi at the end: at the nodes within IPOPT's bound
    # relaxation, along the simulation within the mesh tolerance's order (its error: 2.6e-6).
    for states, slack in ((phase.states, 1e-6), (run.simulation.states, 1e-5)):
        assert np.all(states[:, :n] >= lo - slack) and np.all(states[:, :n] <= hi + slack)
        assert np.all(np.abs(states[:, n : 2 * n]) <= limits.velocity + slack)
    assert np.max(phase.states[:, n - 1]) > hi[n - 1] - 1e-3  # the limit is reached
    assert np.all(np.abs(phase.controls) <= limits.effort + 1e-6)
    # Between the nodes (20 samples per interval), every bound within the mesh tolerance.
    between = run.result.between_nodes
    assert between is not None and between.samples >= 20
    assert between.max_violation <= config.method.tolerance


def test_the_seed_example_holds_its_bounds_between_the_nodes():
    from freefloat.io.run import run_config

    config = load_config(Path(__file__).parents[2] / "examples" / "seed_two_link.toml")
    run = run_config(config)
    assert run.result.status is ff.Status.SOLVED
    between = run.result.between_nodes
    assert between is not None and between.samples >= 20
    assert between.max_violation <= config.method.tolerance
