"""Inputs that would run for minutes or until memory runs out are refused, warned about or
announced up front; option names that collide with keyword arguments are our errors.

* An initial mesh above ``max_points`` (``Mesh.uniform(100000, 400)``: 40 million points) is
  refused before anything is transcribed, in the API and in a config.
* A robot above ``max_joints`` (the cost grows as joints squared: 60 joints measured 5 million
  node instructions, 7.5 s per IPOPT iteration) is refused before anything symbolic is built;
  one expected to be slow gets a warning, and on the command line progress lines.
* ``[method.options] tolerance`` or ``name`` collided with ``get_refiner``'s own arguments and
  raised a bare ``TypeError``.

Every test is fast: the refusals and estimates are checked, no large robot is solved.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import shutil
import tracemalloc
import warnings
from pathlib import Path

import pytest

import freefloat as ff
import freefloat._solve
import freefloat.planning.size as size
from freefloat._core.errors import ConfigError, ProblemDefinitionError
from freefloat.cli import EXIT_USAGE, main
from freefloat.io.build import build_robot, build_setup, build_task
from freefloat.io.config import MethodConfig, load_config, parse_config
from freefloat.io.run import _announce_builds, run_config
from freefloat.models.constructors import planar_chain
from freefloat.planning import PointToPoint
from freefloat.planning.size import MAX_JOINTS, estimate_cost
from freefloat.refinement import REFINERS, get_estimate, get_refiner
from freefloat.robots.urdf import to_urdf
from freefloat.transcription import Derivatives
from freefloat.transcription.derivatives import compiles, node_functions

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"
SEED = EXAMPLE.read_text(encoding="utf-8")


def _chain(n: int, *, planar: bool = True):
    """The chain of ``benchmarks/large_chains.py``: 3 kg links on the seed robot's base."""
    return planar_chain(
        [40.0] + [3.0] * n,
        [6.67] + [0.25] * n,
        [0.5] + [0.25] * n,
        [0.5] + [0.25] * n,
        name=f"chain{n}",
        planar=planar,
    )


def _write(tmp_path: Path, text: str, name: str = "cfg.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# -- the initial mesh against max_points ---------------------------------------------------------


def test_uniform_mesh_of_absurd_size_is_cheap_to_describe():
    """``Mesh.uniform(100000, 400)`` holds 100,001 breakpoints, not 40 million points."""
    tracemalloc.start()
    try:
        mesh = ff.Mesh.uniform(100_000, 400)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert mesh.n_points == 40_000_000
    assert peak < 50e6, peak


def test_an_initial_mesh_above_max_points_is_refused_before_transcription(monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("transcribed a mesh above max_points")

    monkeypatch.setattr(freefloat._solve, "transcribe", never)
    problem = ff.problems.get("hyper_sensitive_50").build()
    with pytest.raises(ProblemDefinitionError) as caught:
        ff.solve(problem, ff.Mesh.uniform(100_000, 400), limits=ff.Limits(max_points=10**6))
    message = str(caught.value)
    assert message.startswith("solve: mesh: expected at most limits.max_points = 1000000")
    assert "got 40000000 (100000 intervals x 400 points)" in message
    assert "Fix:" in message and "Limits(max_points=" in message
    with pytest.raises(ProblemDefinitionError, match=r"limits\.max_points = 20000"):
        ff.solve(problem, ff.Mesh.uniform(100_000, 400), refiner="hp-adaptive")


def test_the_points_of_every_phase_count_against_max_points():
    def phase(name: str) -> ff.Phase:
        return ff.Phase(
            name,
            states=[ff.State("x", bounds=(-2, 2), initial=0.0)],
            controls=[ff.Control("u", bounds=(-1, 1))],
            dynamics=lambda t, x, u, p: u,
            lagrange=lambda t, x, u, p: u**2,
            t0=0.0,
            tf=1.0,
        )

    problem = ff.Problem([phase("a"), phase("b")])
    meshes = [ff.Mesh.uniform(3, 4), ff.Mesh.from_fractions([1, 1], [5, 7])]  # 12 + 12
    with pytest.raises(ProblemDefinitionError) as caught:
        ff.solve(problem, meshes, limits=ff.Limits(max_points=23))
    assert "got 24 (3 intervals x 4 points; 2 intervals x 5-7 points)" in str(caught.value)


def test_an_initial_mesh_at_max_points_is_solved():
    problem = ff.problems.get("hyper_sensitive_50").build()
    result = ff.solve(problem, ff.Mesh.uniform(5, 4), limits=ff.Limits(max_points=20))
    assert result.history[0].n_points == 20


def test_a_config_initial_mesh_above_max_points_names_the_key(tmp_path):
    path = _write(tmp_path, SEED.replace("intervals = 1 ", "intervals = 100000 ", 1))
    path.write_text(
        path.read_text(encoding="utf-8").replace("degree = 10 ", "degree = 400 ", 1),
        encoding="utf-8",
    )
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:method.initial_mesh: expected at most method.max_points")
    assert "= 5000 collocation points" in message  # MethodConfig's default
    assert "got <100000 x 400 = 40000000 points>" in message and "Fix:" in message


def test_the_config_limit_is_the_solve_limit(tmp_path):
    """A config mesh of exactly max_points passes both checks; one point more fails the first."""
    text = SEED.replace("tolerance = 1e-3", "tolerance = 1e-3\nmax_points = 40", 1)
    text = text.replace("intervals = 1 ", "intervals = 10 ", 1)
    text = text.replace("degree = 10 ", "degree = 4 ", 1)
    config = parse_config(text, tmp_path / "ok.toml")
    setup = build_setup(config)
    assert setup.limits.max_points == config.method.max_points == setup.mesh.n_points == 40
    freefloat._solve._check_initial_size((setup.mesh,), setup.limits)  # accepted: no error
    with pytest.raises(ConfigError, match=r"method\.initial_mesh: expected at most .* = 39"):
        parse_config(text.replace("max_points = 40", "max_points = 39"), tmp_path / "no.toml")
    with pytest.raises(ProblemDefinitionError, match=r"limits\.max_points = 39"):
        freefloat._solve._check_initial_size((setup.mesh,), ff.Limits(max_points=39))


def test_the_command_line_refuses_a_huge_initial_mesh_in_one_line(tmp_path):
    text = SEED.replace("intervals = 1 ", "intervals = 100000 ", 1)
    path = _write(tmp_path, text.replace("degree = 10 ", "degree = 400 ", 1))
    out = tmp_path / "out"
    code, _, err = _cli(["solve", str(path), "--out", str(out), "--quiet"])
    assert code == EXIT_USAGE
    assert _one_line_error(err).startswith(f"freefloat: error: {path}:method.initial_mesh:")
    assert not out.exists()


# -- large robots ---------------------------------------------------------------------------------


def test_a_robot_above_max_joints_is_refused_before_anything_symbolic():
    robot = _chain(1000)
    with pytest.raises(ProblemDefinitionError) as caught:
        PointToPoint(robot, q0=[0.1] * 1000, qf=[0.2] * 1000)
    message = str(caught.value)
    assert message.startswith(f"task: robot: expected at most max_joints = {MAX_JOINTS} joints")
    assert "got robot 'chain1000' with 1000 joints on a planar base" in message
    assert "about 1.4e9 node instructions" in message and "210 GB" in message
    assert "Fix:" in message and "max_joints=1000" in message
    assert "functions" not in robot.__dict__  # no CasADi Function was built


def test_max_joints_is_overridable_and_checked():
    with pytest.warns(UserWarning, match="robot 'chain61' has 61 joints on a planar base"):
        task = PointToPoint(_chain(61), q0=[0.1] * 61, qf=[0.2] * 61, max_joints=61)
    assert task.max_joints == 61
    bad_limits: tuple[object, ...] = (0, True, "60", 1.5)
    for bad in bad_limits:
        with pytest.raises(ProblemDefinitionError, match="task: max_joints: expected an int >= 1"):
            PointToPoint(ff.robots.seed_two_link(), q0=[0, 0], qf=[1, 1], max_joints=bad)  # type: ignore[arg-type]


def test_the_warning_threshold_follows_the_estimate():
    """Planar chains warn from 27 joints, spatial bases from 12: 1 s per IPOPT iteration."""

    def warned(n: int, planar: bool) -> bool:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            PointToPoint(_chain(n, planar=planar), q0=[0.1] * n, qf=[0.2] * n)
        return any(issubclass(w.category, UserWarning) for w in caught)

    assert not warned(26, True) and warned(27, True)
    assert not warned(11, False) and warned(12, False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the shipped two-link and 7-joint examples stay quiet
        for name in ("seed_two_link", "satellite_iiwa14_reach"):
            config = load_config(EXAMPLE.with_name(f"{name}.toml"))
            build_task(config, build_robot(config))


def test_the_estimate_matches_the_measured_instruction_count():
    """The n^2 fit against a real count (6 joints, 0.1 s to build) and the recorded ones."""
    n = 6
    task = PointToPoint(_chain(n), q0=[0.1] * n, qf=[0.4] * n, weights=ff.planning.Weights(1, 1))
    built = node_functions(task.problem().phases[0])
    measured = sum(f.n_instructions() for f in (built.jacobian, built.gradient, built.hessian))
    assert estimate_cost(n, planar=True).instructions == pytest.approx(measured, rel=0.15)
    # benchmarks/large_chains.py, recorded in freefloat.planning.size
    for joints, recorded in ((10, 148_548), (30, 1_265_308), (60, 4_987_948)):
        assert estimate_cost(joints, planar=True).instructions == pytest.approx(recorded, rel=0.1)


def _planar_config(n: int, extra: str = "") -> str:
    values = {"masses": [40.0] + [3.0] * n, "inertias": [6.67] + [0.25] * n}
    values |= {"a": [0.5] + [0.25] * n, "b": [0.5] + [0.25] * n}
    lines = ["[robot.planar]"] + [f"{k} = {v}" for k, v in values.items()]
    lines += ["[task]", f"q0 = {[0.1] * n}", f"qf = {[0.2] * n}", extra, "[task.weights]"]
    return "\n".join([*lines, "effort = 1.0"]) + "\n"


def test_a_planar_config_of_1000_links_exits_2_in_one_line(tmp_path):
    path = _write(tmp_path, _planar_config(1000))
    code, _, err = _cli(["solve", str(path), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == EXIT_USAGE
    line = _one_line_error(err)
    assert line.startswith(f"freefloat: error: {path}:task: robot: expected at most max_joints")
    assert "1000 joints" in line and "[task] max_joints = 1000" in line


def test_a_urdf_of_100_links_is_refused(tmp_path):
    (tmp_path / "snake.urdf").write_text(to_urdf(_chain(100)), encoding="utf-8")
    path = _write(tmp_path, SEED.replace('library = "seed_two_link"', 'urdf = "snake.urdf"'))
    config = load_config(path)
    with pytest.raises(ConfigError, match=r"task: robot: expected at most max_joints = 60"):
        build_task(config, build_robot(config))


def test_task_max_joints_in_a_config(tmp_path, monkeypatch):
    # Only what reaches PointToPoint: building 70 joints' dynamics is not the point here.
    monkeypatch.setattr(PointToPoint, "phase", lambda self: None)
    config = parse_config(_planar_config(70, "max_joints = 70"), tmp_path / "big.toml")
    with pytest.warns(UserWarning, match="70 joints"):
        task = build_task(config, build_robot(config))
    assert task.max_joints == 70
    with pytest.raises(ConfigError, match=r"big.toml:task.max_joints: expected an integer"):
        parse_config(_planar_config(2, "max_joints = 0"), tmp_path / "big.toml")


def test_progress_lines_before_a_long_build(tmp_path, monkeypatch):
    """With the threshold at zero, the seed robot counts as slow: its lines come first."""
    monkeypatch.setattr(size, "WARN_ITERATION_SECONDS", 0.0)
    lines: list[str] = []
    with pytest.warns(UserWarning, match="seed_two_link"):
        run = run_config(load_config(EXAMPLE), progress=lines.append)
    assert run.result.success
    assert lines[0].startswith("building the node derivatives (2 joints): expect about")
    assert "per IPOPT iteration on 10 collocation points" in lines[0]  # the config's first mesh
    assert lines[1].startswith("node derivatives built: ") and " instructions in " in lines[1]


def test_the_command_line_prints_the_progress_lines_unless_quiet(tmp_path, monkeypatch):
    monkeypatch.setattr(size, "WARN_ITERATION_SECONDS", 0.0)
    config = tmp_path / "seed.toml"
    shutil.copyfile(EXAMPLE, config)
    argv = ["solve", str(config), "--no-figures", "--out"]
    with pytest.warns(UserWarning):
        code, stdout, _ = _cli([*argv, str(tmp_path / "a")])
    assert code == 0 and "building the node derivatives (2 joints)" in stdout
    with pytest.warns(UserWarning):
        code, stdout, _ = _cli([*argv, str(tmp_path / "b"), "--quiet"])
    assert code == 0 and "node derivatives" not in stdout


def test_a_compile_to_c_is_announced(tmp_path, monkeypatch):
    monkeypatch.setenv("FREEFLOAT_CACHE_DIR", str(tmp_path / "cache"))
    config = parse_config(SEED, tmp_path / "seed.toml")
    method = MethodConfig(**{**config.method.__dict__, "jit": True})
    jit = dataclasses.replace(config, method=method)
    robot = build_robot(jit)
    problem = build_task(jit, robot).problem()
    phase = problem.phases[0]
    assert not compiles(phase, Derivatives(jit=False))
    assert not compiles(phase, Derivatives(jit="auto"))  # 13k instructions: below the threshold
    assert compiles(phase, Derivatives(jit=True))  # nothing in the empty cache
    lines: list[str] = []
    _announce_builds(problem, robot, build_setup(jit), lines.append)
    assert len(lines) == 1 and lines[0].startswith("compiling the node derivatives to C (")
    lines.clear()
    _announce_builds(problem, robot, build_setup(config), lines.append)  # jit "auto": small
    assert lines == []


# -- option names that collide with keyword arguments ---------------------------------------------


@pytest.mark.parametrize(
    ("key", "value", "fragment"),
    [
        ("tolerance", "1e-4", "tolerance = ... under [method]"),
        ("name", '"hp-adaptive"', "refiner = ... under [method]"),
        ("name", "1", "refiner = ... under [method]"),
    ],
)
def test_option_names_that_collide_are_config_errors(tmp_path, key, value, fragment):
    path = _write(tmp_path, SEED + f"\n[method.options]\n{key} = {value}\n")
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:method.options.{key}: expected a refiner option")
    assert fragment in message
    code, _, err = _cli(["solve", str(path), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == EXIT_USAGE
    assert _one_line_error(err).startswith(f"freefloat: error: {path}:method.options.{key}:")


def test_a_method_config_built_in_python_with_a_tolerance_option(tmp_path):
    config = parse_config(SEED, tmp_path / "seed.toml")
    method = MethodConfig(**{**config.method.__dict__, "options": {"tolerance": 1e-4}})
    with pytest.raises(ConfigError, match=r"seed.toml:method.options.tolerance: expected"):
        build_setup(dataclasses.replace(config, method=method))


@pytest.mark.parametrize("refiner", sorted(REFINERS))
def test_an_option_called_name_is_our_error_in_the_api(refiner):
    with pytest.raises(ProblemDefinitionError, match=r"option: expected one of .* got name"):
        get_refiner(refiner, **{"name": 1})


def test_an_estimate_option_called_name_is_our_error():
    with pytest.raises(ProblemDefinitionError, match=r"option: expected one of .* got name"):
        get_estimate("midpoint-residual", **{"name": "x"})
