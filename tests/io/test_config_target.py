"""Config files: the ``[target]`` table (a tumbling body) and ``task.momentum`` /
``task.initial_base_twist``.

Every mistake must raise :class:`ConfigError` whose message names ``file:key``, says what was
expected and what was given, and how to fix it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from freefloat._core.errors import ConfigError
from freefloat.io.build import build_robot, build_task
from freefloat.io.config import parse_config
from freefloat.models import TargetBody

BASE = """\
[robot]
library = "seed_two_link"

[task]
q0 = [0.1, 0.2]
qf = [0.5, 0.6]
tf = [0.1, 100]

[task.weights]
time = 0.7
effort = 0.1
base = 2.0
"""

TARGET = """
[target]
mass = 800
inertia = [[120, 0, 0], [0, 150, 0], [0, 0, 90]]
position = [2.0, 0.5, 0.0]
attitude = [0, 0, "sin(pi/8)", "cos(pi/8)"]
velocity = [0.01, 0, 0]
angular_velocity = [0.02, -0.05, 0.1]
grapple_point = [0.4, 0, 0.9]
grasp_axis = [0, 0, 1]
"""


def test_target_table_becomes_a_target_body(tmp_path):
    config = parse_config(BASE + TARGET, tmp_path / "cfg.toml")
    target = config.target
    assert isinstance(target, TargetBody)
    assert target.mass == 800.0
    np.testing.assert_array_equal(target.inertia, np.diag([120.0, 150.0, 90.0]))
    np.testing.assert_allclose(
        target.attitude, [0, 0, math.sin(math.pi / 8), math.cos(math.pi / 8)]
    )
    np.testing.assert_array_equal(target.angular_velocity, [0.02, -0.05, 0.1])
    resolved = config.resolved()
    assert resolved["target"]["inertia"] == [[120.0, 0.0, 0.0], [0.0, 150.0, 0.0], [0.0, 0.0, 90.0]]
    assert resolved["target"]["grasp_axis"] == [0.0, 0.0, 1.0]
    # Principal moments and defaults: a minimal table.
    minimal = parse_config(
        BASE + "[target]\nmass = 5\ninertia = [1, 2, 2.5]\n", tmp_path / "c.toml"
    )
    assert minimal.target is not None
    np.testing.assert_array_equal(minimal.target.attitude, [0, 0, 0, 1])
    assert parse_config(BASE, tmp_path / "cfg.toml").target is None


TARGET_MISTAKES = [
    ("not-a-table", "target = 3\n" + BASE, "target", ["expected a table"]),
    (
        "unknown-key",
        BASE + "[target]\nmass = 5\ninertia = [1, 2, 2.5]\nangular_velocty = [0, 0, 1]\n",
        "target.angular_velocty",
        ["unknown key 'angular_velocty'", "Did you mean 'angular_velocity'?"],
    ),
    (
        "missing-mass",
        BASE + "[target]\ninertia = [1, 2, 2.5]\n",
        "target.mass",
        ["expected the target's mass (kg)", "Fix: add mass = 800"],
    ),
    (
        "missing-inertia",
        BASE + "[target]\nmass = 5\n",
        "target.inertia",
        ["expected its inertia about the CoM", "Fix: add inertia ="],
    ),
    (
        "negative-mass",
        BASE + "[target]\nmass = -5\ninertia = [1, 2, 2.5]\n",
        "target.mass",
        ["expected a finite mass > 0 (kg), got -5.0"],
    ),
    (
        "indefinite-inertia",
        BASE + "[target]\nmass = 5\ninertia = [1, -2, 2.5]\n",
        "target.inertia",
        ["expected a positive definite inertia", "principal moments [-2.0"],
    ),
    (
        "unsymmetric-inertia",
        BASE + "[target]\nmass = 5\ninertia = [[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]\n",
        "target.inertia",
        ["expected a symmetric matrix", "Fix: make I[i][j] equal I[j][i]"],
    ),
    (
        "impossible-moments",
        BASE + "[target]\nmass = 5\ninertia = [1, 1, 3]\n",
        "target.inertia",
        ["I_1 + I_2 >= I_3"],
    ),
    (
        "attitude-not-unit",
        BASE + "[target]\nmass = 5\ninertia = [1, 2, 2.5]\nattitude = [0, 0, 1, 1]\n",
        "target.attitude",
        ["expected a unit quaternion [e_x, e_y, e_z, n]", "Fix: normalise it."],
    ),
    (
        "grasp-axis-shape",
        BASE + "[target]\nmass = 5\ninertia = [1, 2, 2.5]\ngrasp_axis = [0, 1]\n",
        "target.grasp_axis",
        ["expected 3 numbers (a unit vector, body frame), got shape (2,)"],
    ),
    (
        "velocity-not-a-number",
        BASE + "[target]\nmass = 5\ninertia = [1, 2, 2.5]\nvelocity = [0, 'x', 0]\n",
        "target.velocity[1]",
        ["expected an arithmetic expression"],
    ),
    (
        "momentum-length",
        BASE.replace("tf = ", "momentum = [1, 2]\ntf = "),
        "task.momentum",
        ["expected 3 numbers (planar robot) or 6 (spatial robot)", "got [1, 2]"],
    ),
    (
        "momentum-and-twist",
        BASE.replace("tf = ", "momentum = [0, 0, 1]\ninitial_base_twist = [0, 0, 1]\ntf = "),
        "task.momentum",
        ["at most one of momentum and initial_base_twist", "Fix: remove one"],
    ),
    (
        "twist-not-a-list",
        BASE.replace("tf = ", "initial_base_twist = 0.1\ntf = "),
        "task.initial_base_twist",
        ["expected 3 numbers (planar robot) or 6"],
    ),
]


@pytest.mark.parametrize(
    ("text", "key", "fragments"),
    [case[1:] for case in TARGET_MISTAKES],
    ids=[case[0] for case in TARGET_MISTAKES],
)
def test_mistake_names_file_and_key(tmp_path, text, key, fragments):
    path = tmp_path / "cfg.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as caught:
        parse_config(text, path)
    message = str(caught.value)
    assert message.startswith(f"{path}:{key}: "), message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    assert message.count(str(path)) == 1, message


def test_momentum_keys_are_read_as_numbers(tmp_path):
    text = BASE.replace("tf = ", 'momentum = [0, 0, "2*pi"]\ntf = ')
    config = parse_config(text, tmp_path / "cfg.toml")
    assert config.task["momentum"] == [0.0, 0.0, 2 * math.pi]


def test_momentum_reaches_the_task(tmp_path):
    text = BASE.replace("tf = ", "momentum = [0, 0, 2.0]\ntf = ")
    config = parse_config(text, tmp_path / "cfg.toml")
    task = build_task(config, build_robot(config))
    np.testing.assert_array_equal(task.world_momentum, [0.0, 0.0, 2.0])
