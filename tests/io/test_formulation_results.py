"""An inverse-dynamics run writes a whole results directory, and verify re-simulates its physics."""

from __future__ import annotations

import csv

from freefloat.io.config import parse_config
from freefloat.io.run import run_config
from freefloat.io.verify_dir import verify_directory
from freefloat.outputs import write_results

CONFIG = """
[robot]
library = "seed_two_link"
[task]
q0 = ["pi/14", "pi/19"]
qf = ["pi/3", "4*pi/5"]
rate_bounds = [-1, 1]
torque_bounds = [[-10, -8], [10, 8]]
formulation = "inverse-dynamics"
[task.weights]
time = 0.7
effort = 0.1
base = 2.0
[method]
tolerance = 1e-6
"""


def test_an_inverse_dynamics_run_writes_and_verifies(tmp_path):
    run = run_config(parse_config(CONFIG, tmp_path / "id.toml"))
    assert run.result.success, run.result.message
    assert run.simulation is not None and run.simulation.max_error < 1e-6  # the physics
    write_results(tmp_path / "out", run, figures=False, animation=False)
    with open(tmp_path / "out" / "nodes.csv") as handle:
        header = next(csv.reader(handle))
    assert "qdd_joint1 [rad/s^2]" in header
    assert "V0_wz [rad/s]" in header and "A0_x [m/s^2]" in header
    with open(tmp_path / "out" / "trajectory.csv") as handle:
        header = next(csv.reader(handle))
    assert [h for h in header if h.startswith("tau_")] == ["tau_joint1 [N m]", "tau_joint2 [N m]"]
    assert not any(h.startswith("qdd_") for h in header)
    verification = verify_directory(tmp_path / "out")
    assert verification.agrees
