"""Trajectory figures (the paper's Figs 3-6, torques, base attitude) and the base-motion helpers."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.models import planar_chain
from freefloat.planning import PointToPoint, Weights
from freefloat.plotting import (
    FIGURE_FILES,
    figures,
    plot_angle_errors,
    plot_base_attitude,
    plot_joint_angles,
    plot_joint_rates,
    plot_torques,
)
from freefloat.verify import base_motion, integrate_attitude, simulate

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURE_PIXELS = (880, 506)  # _style.FIGSIZE (8.0 x 4.6 in) at 110 dpi


def seed_robot(planar: bool = True):
    """The seed paper's Table 1 robot, on a planar or on a 6-DOF base."""
    return planar_chain(
        [40, 4, 3], [6.67, 3.33, 2.5], [0.5] * 3, [0.5] * 3, name="seed", planar=planar
    )


def seed_task(robot, **extra) -> PointToPoint:
    """The paper's Table 2 task (weights, rate and torque bounds)."""
    return PointToPoint(
        robot,
        q0=[math.pi / 14, math.pi / 19],
        qf=[math.pi / 3, 4 * math.pi / 5],
        weights=Weights(time=0.7, effort=0.1, base=2.0),
        rate_bounds=(-1, 1),
        torque_bounds=([-10, -8], [10, 8]),
        **extra,
    )


@pytest.fixture(scope="module")
def planar_case():
    task = seed_task(seed_robot())
    result = ff.solve(task.problem(), ff.Mesh.uniform(4, 10))
    gpm = ff.solve(task.problem(), ff.Mesh.uniform(1, 24), scheme=ff.Gauss())
    assert result.success and gpm.success
    return task, result, gpm, simulate(result.solution)


@pytest.fixture(scope="module")
def spatial_case():
    task = seed_task(seed_robot(planar=False))
    result = ff.solve(task.problem(), ff.Mesh.uniform(4, 10))
    assert result.success
    return task, result


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_figures_planar_with_comparison(planar_case, tmp_path):
    task, result, gpm, sim = planar_case
    out = figures(
        result, task, sim, tmp_path / "figs", tolerance=1e-3, label="hp-RPM", compare={"GPM": gpm}
    )
    assert list(out) == list(FIGURE_FILES)
    for key, path in out.items():
        assert path == tmp_path / "figs" / FIGURE_FILES[key]
        assert path.stat().st_size > 10_000, f"{key} looks empty"
        assert png_size(path) == FIGURE_PIXELS
    # Written atomically: nothing but the figures is left in the directory.
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(FIGURE_FILES.values())


def test_figures_spatial_robot(spatial_case, tmp_path):
    # The figures that differ for a 6-DOF base: the attitude (roll, pitch, yaw, angle from the
    # start, by quaternion quadrature) and the states (the quaternion is not among them).
    task, result = spatial_case
    for path in (
        plot_base_attitude(result, task, None, tmp_path / "attitude.png"),
        plot_joint_rates(result, task, tmp_path / "rates.png"),
    ):
        assert png_size(path) == FIGURE_PIXELS


def test_single_figures_accept_solution_and_phase(planar_case, tmp_path):
    task, result, _, _ = planar_case
    a = plot_joint_angles(result.solution, task, tmp_path / "a.png")
    b = plot_torques(result.phase(0), task, tmp_path / "b.png", bounds=(-12.0, 12.0))
    c = plot_angle_errors(result.phase(0), task, None, tmp_path / "c.png")  # simulates itself
    for path in (a, b, c):
        assert png_size(path) == FIGURE_PIXELS


def test_bad_arguments_raise_our_errors(planar_case, tmp_path):
    task, result, _, sim = planar_case
    with pytest.raises(ProblemDefinitionError, match="tolerance"):
        plot_angle_errors(result, task, sim, tmp_path / "x.png", tolerance=-1.0)
    with pytest.raises(ProblemDefinitionError, match="Result, Solution or PhaseSolution"):
        plot_joint_angles("not a result", task, tmp_path / "x.png")
    with pytest.raises(ProblemDefinitionError, match="compare"):
        plot_joint_angles(result, task, tmp_path / "x.png", compare=[result])  # type: ignore[arg-type]
    failed = ff.Result(ff.Status.FAILED, "no luck", None, (), 0.0)
    with pytest.raises(ProblemDefinitionError, match="no solution"):
        plot_joint_angles(failed, task, tmp_path / "x.png")


def test_quadrature_attitude_converges_to_the_collocated_state():
    # With max_base_rotation the task carries theta0 in its state: the collocated attitude is an
    # independent reference for the trapezoid rule on w_z (second order: 4x points, ~16x less).
    task = seed_task(seed_robot(), max_base_rotation=math.pi)
    result = ff.solve(task.problem(), ff.Mesh.uniform(4, 10))
    errors = []
    for points in (401, 1601):
        motion = base_motion(result, task, points=points)
        assert motion.source == "state"
        quadrature = integrate_attitude(motion.time, motion.omega, motion.attitude[0])
        errors.append(float(np.abs(quadrature - motion.attitude).max()))
    assert errors[0] < 1e-5
    assert errors[1] < errors[0] / 8


def test_untracked_attitude_matches_tracked_one(planar_case):
    # Same optimum with and without the (inactive) attitude state: the quadrature of the plain
    # task reproduces the other task's collocated base angle.
    task, result, _, _ = planar_case
    tracked_task = seed_task(seed_robot(), max_base_rotation=math.pi)
    tracked = ff.solve(tracked_task.problem(), ff.Mesh.uniform(4, 10))
    plain = base_motion(result, task, points=1601)
    state = base_motion(tracked, tracked_task, points=1601)
    assert plain.source == "quadrature" and state.source == "state"
    assert abs(plain.attitude[-1, 0]) > math.radians(10)  # the base really turns
    np.testing.assert_allclose(plain.attitude[:, 0], state.attitude[:, 0], atol=1e-6)


def test_base_motion_uses_the_simulation(planar_case):
    task, result, _, sim = planar_case
    motion = base_motion(result, task, sim)
    np.testing.assert_array_equal(motion.time, sim.time)
    np.testing.assert_array_equal(motion.q, sim.states[:, : task.n_joints])


def test_spatial_quaternion_quadrature_agrees_with_the_models_kinematics():
    # A tumbling base rate about changing axes; the reference integrates the models room's
    # quaternion ODE (quat_dot = 1/2 quat (x) [w; 0]) with DOP853.
    robot = seed_robot(planar=False)
    t = np.linspace(0.0, 3.0, 1201)
    omega = np.column_stack([0.4 * np.sin(2 * t), 0.3 * np.cos(t), 0.5 + 0.2 * t])
    start = np.array([0.1, -0.2, 0.3, 0.9])
    start /= np.linalg.norm(start)
    ours = integrate_attitude(t, omega, start)

    def rhs(time, quat):
        w = [0.4 * np.sin(2 * time), 0.3 * np.cos(time), 0.5 + 0.2 * time]
        return robot.attitude_derivative(quat, w)

    ref = solve_ivp(rhs, (0, 3), start, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t).y.T
    signs = np.sign(np.sum(ours * ref, axis=1))[:, None]
    assert np.abs(ours * signs - ref).max() < 1e-5
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-12)


def test_spatial_yaw_equals_planar_angle(planar_case, spatial_case):
    # The same robot on a 6-DOF base moves in its plane: its base yaw (quaternion path) is the
    # planar base angle (trapezoid path), roll and pitch stay zero.
    planar_motion = base_motion(planar_case[1], planar_case[0])
    spatial_motion = base_motion(spatial_case[1], spatial_case[0])
    rpy = spatial_motion.roll_pitch_yaw()
    np.testing.assert_allclose(rpy[:, :2], 0.0, atol=1e-9)
    np.testing.assert_allclose(rpy[:, 2], planar_motion.attitude[:, 0], atol=1e-6)
    np.testing.assert_allclose(
        spatial_motion.rotation_angle(), np.abs(planar_motion.attitude[:, 0]), atol=1e-6
    )


def test_importing_plotting_does_not_import_matplotlib():
    code = "import sys, freefloat.plotting; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# -- what the figures say: scales, units, conventions, names -------------------------------------


@pytest.fixture()
def drawn(monkeypatch):
    """The figures the plotting functions write, kept by file name (still written too)."""
    from freefloat.plotting import _style, mesh_history, trajectory

    figures_by_name = {}
    save = _style.save_png

    def keep(fig, path):
        figures_by_name[Path(path).name] = fig
        return save(fig, path)

    for module in (trajectory, mesh_history):
        monkeypatch.setattr(module, "save_png", keep)
    monkeypatch.setattr(_style, "_recycle", lambda fig: None)  # keep them as drawn
    return figures_by_name


def _texts(fig) -> list:
    from matplotlib.text import Text

    return [t for t in fig.findobj(Text) if t.get_text()]


def test_torque_axis_fits_the_data_and_names_the_far_bounds(planar_case, tmp_path, drawn):
    # A real arm's limits (hundreds of N m) drawn on torques of a few N m flatten the curves:
    # far bounds are left out of the axis and named in the title, with the nearest one.
    task, result, _, _ = planar_case
    plot_torques(result, task, tmp_path / "t.png", bounds=([-320.0, -176.0], [320.0, 176.0]))
    ax = drawn["t.png"].axes[0]
    u = result.phase(0).controls
    low, high = ax.get_ylim()
    span = float(u.max() - u.min())
    assert low > u.min() - 0.3 * span and high < u.max() + 0.3 * span
    horizontal = [line for line in ax.get_lines() if line.get_label() == "bounds"]
    assert horizontal == []
    title = ax.get_title()
    assert "4 bounds beyond the data not drawn" in title
    assert title.endswith("nearest: \u2212176 N m (joint2, lower)")
    assert ax.get_ylabel() == "joint torque \u03c4 (N m)"


def test_bounds_near_the_data_are_drawn(planar_case, tmp_path, drawn):
    # The seed's rate bound of 1 rad/s is 25 % above the largest rate: drawn, the lower one
    # (-1, as far again below zero) is not.
    task, result, _, _ = planar_case
    plot_joint_rates(result, task, tmp_path / "r.png")
    ax = drawn["r.png"].axes[0]
    drawn_bounds = {
        round(float(line.get_ydata()[0]), 9)
        for line in ax.get_lines()
        if line.get_linestyle() == "--" and np.allclose(line.get_xdata(), [0, 1])
    }
    assert drawn_bounds == {1.0}
    assert "bounds beyond the data not drawn; nearest: \u22121 rad/s" in ax.get_title()


def test_attitude_is_in_radians_with_its_convention(planar_case, spatial_case, tmp_path, drawn):
    task, result, _, sim = planar_case
    plot_base_attitude(result, task, sim, tmp_path / "planar.png")
    ax = drawn["planar.png"].axes[0]
    assert ax.get_ylabel() == "base attitude (rad)"
    motion = base_motion(result, task, sim)
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), motion.attitude[:, 0])
    assert "about z" in ax.get_title()
    spatial_task, spatial_result = spatial_case
    plot_base_attitude(spatial_result, spatial_task, None, tmp_path / "spatial.png")
    title = drawn["spatial.png"].axes[0].get_title()
    assert "extrinsic x-y-z" in title and "Rz(yaw) Ry(pitch) Rx(roll)" in title
    labels = [line.get_label() for line in drawn["spatial.png"].axes[0].get_lines()]
    assert labels[:3] == ["roll (x)", "pitch (y)", "yaw (z)"]


def _renamed(robot, joint_names, name):
    """``robot`` with its joints renamed (names a URDF may well use)."""
    import dataclasses

    from freefloat.models import FreeFloatingRobot

    tree = robot.tree
    renamed = {j.name: new for j, new in zip(tree.joints, joint_names, strict=True)}
    joints = [dataclasses.replace(j, name=renamed[j.name]) for j in tree.joints]
    return FreeFloatingRobot.from_parts(
        tree.bodies,
        joints,
        tree.frames,
        planar=robot.planar,
        name=name,
        end_effectors=robot.end_effectors,
    )


def test_user_names_never_break_the_figure_text(tmp_path, drawn):
    # Joint, robot and method names are data: "$\x$" is a mathtext error, "a_1$, b_2$" a
    # subscript, "_x" a label the legend hides. All of them must be drawn as written.
    from freefloat.plotting import animate
    from freefloat.plotting.mesh_history import plot_mesh_history

    names = ["$\\x$", "_j$2"]
    task = seed_task(_renamed(seed_robot(), names, "arm_$1$"))
    result = ff.solve(task.problem(), ff.Mesh.uniform(2, 8))
    assert result.success
    out = figures(result, task, None, tmp_path, tolerance=1e-3, label="my_$method$")
    plot_mesh_history(result, tmp_path / "mesh_history.png")
    animate(result, task, tmp_path / "robot.gif", frames=4)
    assert set(out) == set(FIGURE_FILES)
    for name, fig in drawn.items():
        for text in _texts(fig):
            assert not text._preprocess_math(text.get_text())[1], (name, text.get_text())
    legend = drawn["joint_angles.png"].legends[0]
    shown = [text._preprocess_math(t.get_text())[0] for t in legend.get_texts()]
    assert shown[:2] == ["$\\x$", "\u200b_j$2"]  # literal, and kept (zero-width space first)


def test_no_figure_uses_mathtext(planar_case, tmp_path, drawn):
    # Unicode symbols (q\u0307, \u03c4, \u03b8\u2080, 10\u207b\u2075) instead of $...$: the
    # mathtext parser costs a tenth of a second to build.
    task, result, gpm, sim = planar_case
    figures(result, task, sim, tmp_path, tolerance=1e-3, compare={"GPM": gpm})
    for name, fig in drawn.items():
        for text in _texts(fig):
            assert not text._preprocess_math(text.get_text())[1], (name, text.get_text())
    errors = drawn["angle_errors.png"].axes[0]
    ticks = [t.get_text() for t in errors.get_yticklabels() if t.get_text()]
    assert ticks and all(t.startswith("10") or "\u00d710" in t for t in ticks)


def test_power_of_ten_labels():
    from freefloat.plotting._style import power_of_ten

    assert power_of_ten(1e-5) == "10\u207b\u2075"
    assert power_of_ten(1.0) == "10\u2070"
    assert power_of_ten(2e-12) == "2\u00d710\u207b\u00b9\u00b2"
    assert power_of_ten(500.0) == "5\u00d710\u00b2"
    assert power_of_ten(0.0) == "" and power_of_ten(float("nan")) == ""


def test_figures_draws_the_figures_asked_for(planar_case, tmp_path):
    task, result, _, sim = planar_case
    out = figures(result, task, sim, tmp_path, names=["torques", "joint_angles"])
    assert list(out) == ["joint_angles", "torques"]  # in the order of FIGURE_FILES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["joint_angles.png", "torques.png"]
    for bad in (["torque"], "torques"):
        with pytest.raises(ProblemDefinitionError, match="figures: names"):
            figures(result, task, sim, tmp_path, names=bad)


def test_a_recycled_figure_draws_the_same_pixels(planar_case, tmp_path):
    # save_png keeps the figure it wrote for the next one (its axes and ticks are a fifth of
    # the time): what it draws next must not show that it was used before.
    from freefloat.plotting import _style

    task, result, gpm, sim = planar_case
    names = ["angle_errors", "joint_rates", "torques", "base_attitude", "joint_angles"]

    def draw(folder: Path, *, fresh: bool) -> dict[str, bytes]:
        out = {}
        for name in names:
            if fresh:
                _style._SPARE.figure = None
            path = figures(result, task, sim, folder, 1e-3, names=[name], compare={"GPM": gpm})
            out[name] = path[name].read_bytes()
        return out

    assert draw(tmp_path / "recycled", fresh=False) == draw(tmp_path / "fresh", fresh=True)
