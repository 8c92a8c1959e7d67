"""The evidence figures and the animation of a capture run (examples/planar_capture.toml)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from freefloat._core.errors import ProblemDefinitionError
from freefloat.io.config import load_config
from freefloat.io.run import run_config
from freefloat.models import TargetBody
from freefloat.outputs import write_results
from freefloat.planning.capture import capture_report
from freefloat.plotting import animate
from freefloat.plotting import animation as animation_module
from freefloat.plotting.capture import (
    CAPTURE_FIGURE_FILES,
    capture_evidence,
    capture_figures,
    plot_capture_clearance,
)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def capture_run():
    run = run_config(load_config(EXAMPLES / "planar_capture.toml"))
    assert run.result.success and run.simulation is not None and run.simulation.success
    return run


@pytest.fixture()
def drawn(monkeypatch):
    """The figures the capture module writes, kept by file name (still written too)."""
    from freefloat.plotting import _style
    from freefloat.plotting import capture as module

    kept = {}
    save = _style.save_png

    def keep(fig, path):
        kept[Path(path).name] = fig
        return save(fig, path)

    monkeypatch.setattr(module, "save_png", keep)
    monkeypatch.setattr(_style, "_recycle", lambda fig: None)  # keep them as drawn
    return kept


def _line(fig, gid):
    lines = [line for ax in fig.axes for line in ax.lines if line.get_gid() == gid]
    assert len(lines) == 1, gid
    return lines[0]


def _valid_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG
    with Image.open(path) as image:
        image.verify()
    with Image.open(path) as image:
        assert image.format == "PNG" and image.size[0] > 400 and image.size[1] > 300


def test_capture_figures_are_written_and_plot_the_evidence(capture_run, tmp_path, drawn):
    task, sim = capture_run.task, capture_run.simulation
    files = capture_figures(task, sim, tmp_path)
    # No keep_out in the example: no clearance figure.
    assert list(files) == ["capture_distance", "capture_speed", "capture_momentum"]
    for key, path in files.items():
        assert path == tmp_path / CAPTURE_FIGURE_FILES[key]
        _valid_png(path)

    ev = capture_evidence(task, sim)
    report = capture_report(task, capture_run.result, sim)
    np.testing.assert_array_equal(ev.time, sim.time)
    assert ev.capture_time == pytest.approx(report.capture_time, abs=1e-12)

    # Distance and relative speed: what is drawn is the evidence, and it meets at capture.
    distance = _line(drawn["capture_distance.png"], "capture_distance")
    np.testing.assert_array_equal(distance.get_xdata(), ev.time)
    np.testing.assert_allclose(distance.get_ydata(), ev.distance, rtol=0, atol=0)
    assert drawn["capture_distance.png"].axes[0].get_yscale() == "log"
    assert ev.distance[-1] <= 1e-6
    assert ev.distance[-1] == pytest.approx(report.simulation.position, abs=1e-11)
    assert ev.distance[0] > 0.1  # it starts away from the target
    speed = _line(drawn["capture_speed.png"], "capture_speed")
    np.testing.assert_allclose(speed.get_ydata(), ev.relative_speed, rtol=0, atol=0)
    assert ev.relative_speed[-1] <= 1e-6
    assert ev.relative_speed[-1] == pytest.approx(report.simulation.velocity, abs=1e-11)
    # The capture instant is marked on the time axis.
    marks = [
        line
        for line in drawn["capture_distance.png"].axes[0].lines
        if (line.get_label() or "").startswith("capture, t_f")
    ]
    assert marks and float(marks[0].get_xdata()[0]) == pytest.approx(ev.capture_time)

    # Against the task's own one-time API, mid-motion (grapple_at integrates to t alone).
    k = ev.time.size // 2
    t = float(ev.time[k])
    ee, grapple = task.end_effector_at(sim.states[k], t), task.grapple_at(t)
    assert ev.distance[k] == pytest.approx(
        np.linalg.norm(ee["position"] - grapple["position"]), abs=1e-10
    )
    assert ev.relative_speed[k] == pytest.approx(
        np.linalg.norm(ee["velocity"] - grapple["velocity"]), abs=1e-10
    )

    # Momentum: the components drawn are conserved and equal the task's momentum.
    fig = drawn["capture_momentum.png"]
    for i, name in enumerate(ev.momentum_names):
        line = _line(fig, f"capture_momentum_{name}")
        np.testing.assert_allclose(line.get_ydata(), ev.momentum[:, i], rtol=0, atol=0)
    assert ev.momentum_names == ("p_x", "p_y", "L_z")
    np.testing.assert_allclose(ev.momentum_reference, [0.2, -0.1, 0.3])
    assert ev.momentum_relative_drift <= 1e-9
    assert ev.momentum_drift == pytest.approx(report.momentum_drift, rel=1e-12, abs=1e-18)
    assert fig.axes[1].get_yscale() == "log"


def test_clearance_figure_for_a_keep_out_task(capture_run, tmp_path, drawn):
    sim = capture_run.simulation
    task = dataclasses.replace(capture_run.task, keep_out=0.2, keep_out_frames=["link1", "link2"])
    files = capture_figures(task, sim, tmp_path)
    assert list(files) == list(CAPTURE_FIGURE_FILES)
    _valid_png(files["capture_clearance"])
    ev = capture_evidence(task, sim)
    assert ev.keep_out == 0.2 and ev.keep_out_frames == ("link1", "link2")
    assert ev.clearance is not None and ev.clearance.shape == (ev.time.size, 2)
    fig = drawn["capture_clearance.png"]
    for i, name in enumerate(ev.keep_out_frames):
        line = _line(fig, f"capture_clearance_{name}")
        np.testing.assert_allclose(line.get_ydata(), ev.clearance[:, i], rtol=0, atol=0)
    # Independently, through the robot's numeric API, at a few times.
    robot, n = task.robot, task.n_joints
    target = task.target
    for k in (0, ev.time.size // 3, ev.time.size - 1):
        t, x = float(ev.time[k]), sim.states[k]
        q, theta = x[:n], x[2 * n : 2 * n + 1]
        base = robot.base_position(q, theta, task.com_velocity * (t - task.t0))
        centre = target.state_at(t).position[:2]
        for i, name in enumerate(ev.keep_out_frames):
            where = np.ravel(robot.frame_position(q, name, base, theta))[:2]
            assert ev.clearance[k, i] == pytest.approx(
                np.linalg.norm(where - centre) - 0.2, abs=1e-12
            )


def test_clearance_figure_needs_keep_out(capture_run, tmp_path):
    with pytest.raises(ProblemDefinitionError, match="keep_out"):
        plot_capture_clearance(capture_run.task, capture_run.simulation, tmp_path / "c.png")
    with pytest.raises(ProblemDefinitionError, match="simulation"):
        capture_evidence(capture_run.task, None)
    assert not (tmp_path / "c.png").exists()


def test_the_animation_draws_the_target(capture_run, tmp_path, monkeypatch):
    drawers = []

    class Recording(animation_module._ViewArtists):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            drawers.append(self)

    monkeypatch.setattr(animation_module, "_ViewArtists", Recording)
    task, result = capture_run.task, capture_run.result
    path = animate(result, task, tmp_path / "capture.gif", frames=12)
    (view,) = drawers  # planar: one projection
    gids = {a.get_gid() for a in [*view.ax.patches, *view.ax.lines]}
    assert {animation_module.TARGET_GID, "capture_grapple", "capture_grasp_axis"} <= gids
    body = next(p for p in view.ax.patches if p.get_gid() == animation_module.TARGET_GID)
    assert body in view.moving  # drawn in every frame
    scene = view.scene
    assert scene.target is not None
    # At capture (the last frame) the end effector is on the grapple point, in the scene's frame.
    np.testing.assert_allclose(scene.ee[-1, 0], scene.target.grapple[-1], atol=1e-6)
    assert np.linalg.norm(scene.ee[0, 0] - scene.target.grapple[0]) > 0.1
    # The body drawn is the box of the target's inertia, shrunk to the grapple point (0.3 m).
    np.testing.assert_allclose(
        np.linalg.norm(scene.target.box[0, 1] - scene.target.box[0, 0]), 0.6, rtol=1e-12
    )
    # And it is in the pixels: the target's fill colour in the first frame.
    with Image.open(path) as gif:
        assert gif.n_frames == 12
        frame = np.asarray(gif.convert("RGB"), dtype=int)
    fill = np.array([0xF2, 0xDC, 0xB8])
    assert np.sum(np.abs(frame - fill).sum(axis=2) <= 12) > 500


def test_target_box_from_inertia():
    from freefloat.plotting.animation import _target_box

    # Uniform box 1.2 x 0.8 x 0.4 m of 30 kg: I_x = m (b^2 + c^2) / 12, ...
    m, a, b, c = 30.0, 1.2, 0.8, 0.4
    inertia = [m * (b**2 + c**2) / 12, m * (a**2 + c**2) / 12, m * (a**2 + b**2) / 12]
    far = TargetBody(mass=m, inertia=inertia, grapple_point=[-1.0, 0.0, 0.0])
    half, axes = _target_box(far)  # grapple point outside the box: the box as it is
    np.testing.assert_allclose(half, [a / 2, b / 2, c / 2], rtol=1e-12)
    np.testing.assert_array_equal(axes, np.eye(3))
    near = TargetBody(mass=m, inertia=inertia, grapple_point=[-0.3, 0.0, 0.0])
    half, _ = _target_box(near)  # inside: shrunk until it is on the surface
    np.testing.assert_allclose(half, 0.5 * np.array([a, b, c]) * 0.3 / 0.6, rtol=1e-12)
    turned = math.pi / 6
    c6, s6 = math.cos(turned), math.sin(turned)
    rotation = np.array([[c6, -s6, 0.0], [s6, c6, 0.0], [0.0, 0.0, 1.0]])
    tilted = TargetBody(mass=m, inertia=rotation @ np.diag(inertia) @ rotation.T)
    half, axes = _target_box(tilted)  # along the principal axes
    order = np.argsort(-half)
    np.testing.assert_allclose(half[order], [a / 2, b / 2, c / 2], rtol=1e-9)
    np.testing.assert_allclose(abs(axes[:, order[0]] @ rotation[:, 0]), 1.0, rtol=1e-9)


def test_results_directory_of_a_capture_has_the_capture_figures(capture_run, tmp_path):
    files = write_results(tmp_path / "capture", capture_run, animation=False)
    for key in ("capture_distance", "capture_speed", "capture_momentum"):
        assert key in files and files[key].name == CAPTURE_FIGURE_FILES[key]
        _valid_png(files[key])
    assert "capture_clearance" not in files
    html = files["report"].read_text(encoding="utf-8")
    assert "Capture: distance from the end effector to the grapple point" in html


def test_a_point_to_point_run_writes_no_capture_figures(tmp_path):
    run = run_config(load_config(EXAMPLES / "seed_two_link.toml"))
    files = write_results(tmp_path / "seed", run, animation=False)
    assert "joint_angles" in files
    assert not [key for key in files if key.startswith("capture")]
    assert not list((tmp_path / "seed").glob("capture_*"))


def test_spatial_evidence_matches_the_task_api_point_by_point(tmp_path):
    # The spatial layout (quaternion attitude, the target's seven states after it) on a few
    # made-up chaser states: the vectorised evidence against Capture's one-state API.
    from types import SimpleNamespace

    from freefloat.models import planar_chain
    from freefloat.planning import Capture

    robot = planar_chain([40, 4, 3], [6.67, 3.33, 2.5], [0.5] * 3, [0.5] * 3, planar=False)
    target = TargetBody(
        mass=20.0,
        inertia=[2.0, 2.5, 3.0],
        position=[1.2, 0.8, 0.3],
        velocity=[-0.02, 0.01, 0.0],
        angular_velocity=[0.05, 0.02, 0.1],
        grapple_point=[-0.3, 0.0, 0.1],
    )
    task = Capture(robot, target, q0=[0.2, 0.3], tf=(1.0, 5.0), keep_out=0.4)
    time = np.linspace(0.0, 2.0, 5)
    rng = np.random.default_rng(3)
    angle = 0.1 * time
    quat = np.column_stack([0 * time, 0 * time, np.sin(angle / 2), np.cos(angle / 2)])
    states = np.hstack([rng.normal(size=(5, 4)), quat, np.zeros((5, 7))])
    sim = SimpleNamespace(time=time, states=states, success=True)
    ev = capture_evidence(task, sim)
    assert ev.momentum.shape == (5, 6) and ev.momentum_names[3:] == ("L_x", "L_y", "L_z")
    assert ev.momentum_drift <= 1e-12  # zero momentum through the twist map
    assert ev.clearance is not None and ev.clearance.shape == (5, len(ev.keep_out_frames))
    for k, t in enumerate(time):
        ee, grapple = task.end_effector_at(states[k], t), task.grapple_at(t)
        assert ev.distance[k] == pytest.approx(
            np.linalg.norm(ee["position"] - grapple["position"]), abs=1e-10
        )
        assert ev.relative_speed[k] == pytest.approx(
            np.linalg.norm(ee["velocity"] - grapple["velocity"]), abs=1e-10
        )
    files = capture_figures(task, sim, tmp_path)
    assert list(files) == list(CAPTURE_FIGURE_FILES)
    for path in files.values():
        _valid_png(path)
