"""Python API mistakes not covered elsewhere: solve arguments, IPOPT options, PointToPoint.

Each gives our exception with a message naming the argument, expected against given, and the fix
(tests/ocp/test_definition_errors.py covers Phase/State/Control/... declarations,
tests/models/test_errors.py the robot API).
"""

from __future__ import annotations

import math

import pytest

import freefloat as ff
from freefloat import robots
from freefloat._core.errors import ConfigError, FreefloatError, ModelError, ProblemDefinitionError
from freefloat.cli import EXIT_USAGE, main
from freefloat.planning import EndEffectorTarget, PointToPoint


@pytest.fixture(scope="module")
def problem() -> ff.Problem:
    return ff.Problem(
        ff.Phase(
            "main",
            states=[ff.State("x", bounds=(-50, 50), initial=1.0, final=1.5)],
            controls=[ff.Control("u", bounds=(-50, 50))],
            dynamics=lambda t, x, u, p: -(x**3) + u,
            lagrange=lambda t, x, u, p: 0.5 * (x**2 + u**2),
            t0=0.0,
            tf=50.0,
        )
    )


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"ipopt": {"no_such_option": 1}}, "ipopt option 'no_such_option': expected an IPOPT"),
        ({"ipopt": {"tol": "abc"}}, "ipopt option 'tol': expected a number (real), got 'abc'"),
        ({"ipopt": ["tol"]}, "ipopt options: expected a mapping"),
        ({"ipopt": {"tol": [1e-8]}}, "ipopt option 'tol': expected a number (real), got [1e-08]"),
        # HSL's ma97 without libhsl crashed the interpreter (segmentation fault); ma27 ended
        # "Invalid_Option" as if the solve had failed.
        ({"ipopt": {"linear_solver": "ma97"}}, "linear_solver='ma97': expected a linear solver"),
        ({"ipopt": {"linear_solver": "ma27"}}, "linear_solver='ma27': expected a linear solver"),
        ({"ipopt": {"linear_solver": "pardiso"}}, "linear_solver='pardiso'"),
        ({"scheme": "radau"}, "scheme: expected freefloat.Radau() or freefloat.Gauss()"),
        ({"limits": ff.Limits(max_points=10**6), "mesh": "mesh"}, "solve: mesh: expected a Mesh"),
    ],
)
def test_solve_argument_mistakes(problem, kwargs, fragment):
    kwargs = dict(kwargs)
    mesh = kwargs.pop("mesh", ff.Mesh.uniform(2, 3))
    with pytest.raises(ProblemDefinitionError) as info:
        ff.solve(problem, mesh, **kwargs)
    assert fragment in str(info.value)
    assert "expected" in str(info.value)


def test_an_hsl_solver_in_a_config_exits_2(tmp_path, capsys):
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"
    config = tmp_path / "hsl.toml"
    config.write_text(
        example.read_text(encoding="utf-8") + '\n[ipopt]\nlinear_solver = "ma97"\n',
        encoding="utf-8",
    )
    assert main(["solve", str(config), "--out", str(tmp_path / "o"), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "linear_solver='ma97'" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("kwargs", "error", "fragment"),
    [
        ({"q0": [0.1], "qf": [0.2, 0.3]}, ProblemDefinitionError, "task: q0: expected 2 values"),
        ({"q0": [math.nan, 0], "qf": [0.2, 0.3]}, ProblemDefinitionError, "task: q0"),
        (
            {"q0": [0, 0], "qf": [0.2, 0.3], "torque_bounds": ([1, 2, 3], [4, 5, 6])},
            ProblemDefinitionError,
            "task: torque_bounds (lower): expected 2 values",
        ),
        # was "guess: time: expected strictly increasing values", about no input of the user
        ({"q0": [0, 0], "qf": [0.2, 0.3], "tf": -1.0}, ProblemDefinitionError, "task: tf"),
        ({"q0": [0, 0], "qf": [0.2, 0.3], "tf": (5.0, 1.0)}, ProblemDefinitionError, "tf"),
        (
            {"q0": [3.0, 0], "qf": [0.2, 0.3], "joint_bounds": (-1, 1)},
            ProblemDefinitionError,
            "q0 of joint 'joint1': expected a value within its bounds",
        ),
        (
            {"q0": [0, 0], "end_effector": EndEffectorTarget("hand", [1, 1])},
            ModelError,
            "frame: expected the name of a body or frame",
        ),
        (
            {"q0": [0, 0], "end_effector": EndEffectorTarget("end_effector", [1, 1, 1, 1])},
            ProblemDefinitionError,
            "end_effector.position: expected 2 coordinates",
        ),
    ],
)
def test_point_to_point_mistakes(kwargs, error, fragment):
    with pytest.raises(error) as info:
        PointToPoint(robots.get("seed_two_link"), **kwargs).problem()
    assert fragment in str(info.value)
    assert isinstance(info.value, FreefloatError)


def test_a_robot_that_is_not_a_robot():
    with pytest.raises(ProblemDefinitionError, match="task: robot: expected a FreeFloatingRobot"):
        PointToPoint("seed_two_link", q0=[0, 0], qf=[1, 1]).problem()  # type: ignore[arg-type]


def test_an_unknown_library_robot_lists_the_known_ones():
    with pytest.raises(ModelError, match=r"robot name: expected one of .*seed_two_link"):
        robots.get("nope")


def test_config_errors_are_value_errors_for_callers_that_catch_those():
    assert issubclass(ConfigError, ValueError) and issubclass(ConfigError, FreefloatError)
