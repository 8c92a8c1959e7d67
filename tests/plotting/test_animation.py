"""The GIF animation of the robot and its base."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image, ImageChops

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.models import planar_chain
from freefloat.planning import PointToPoint, Weights
from freefloat.plotting import animate
from freefloat.plotting.animation import _Scene
from freefloat.verify import base_motion

MAX_BYTES = 2_000_000


def seed_case(planar: bool):
    robot = planar_chain(
        [40, 4, 3], [6.67, 3.33, 2.5], [0.5] * 3, [0.5] * 3, name="seed", planar=planar
    )
    task = PointToPoint(
        robot,
        q0=[math.pi / 14, math.pi / 19],
        qf=[math.pi / 3, 4 * math.pi / 5],
        weights=Weights(time=0.7, effort=0.1, base=2.0),
        rate_bounds=(-1, 1),
        torque_bounds=([-10, -8], [10, 8]),
    )
    result = ff.solve(task.problem(), ff.Mesh.uniform(4, 10))
    assert result.success
    return task, result


@pytest.fixture(scope="module")
def planar_case():
    return seed_case(planar=True)


def frames_of(path) -> list[Image.Image]:
    with Image.open(path) as gif:
        out = []
        for k in range(gif.n_frames):
            gif.seek(k)
            out.append(gif.convert("RGB"))
        return out


def test_planar_gif(planar_case, tmp_path):
    task, result = planar_case
    path = animate(result, task, tmp_path / "robot.gif", frames=80)
    assert path == tmp_path / "robot.gif"
    data = path.read_bytes()
    assert data[:6] == b"GIF89a"
    assert 20_000 < len(data) <= MAX_BYTES
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 80
        assert gif.size == (480, 480)
        assert gif.info.get("loop") == 0
    frames = frames_of(path)
    # The robot moves: the first and last frames differ, and so do consecutive ones mid-motion.
    assert ImageChops.difference(frames[0], frames[-1]).getbbox() is not None
    assert ImageChops.difference(frames[39], frames[40]).getbbox() is not None
    assert [p.name for p in tmp_path.iterdir()] == ["robot.gif"]  # atomic: no temp file left


def test_spatial_gif_has_two_projections(tmp_path):
    task, result = seed_case(planar=False)
    path = animate(result, task, tmp_path / "robot.gif", frames=12)
    with Image.open(path) as gif:
        assert gif.n_frames == 12
        assert gif.size == (768, 480)  # x-y and x-z side by side


def test_scene_limits_are_square_and_hold_every_frame(planar_case):
    task, result = planar_case
    motion = base_motion(result, task, points=41)
    scene = _Scene.build(task.robot, motion.q, motion.attitude)
    (x0, x1), (y0, y1) = scene.limits((0, 1))
    assert x1 - x0 == pytest.approx(y1 - y0)  # equal scaling on a square axes
    cloud = np.concatenate(
        [scene.bodies.reshape(-1, 2), scene.base_box.reshape(-1, 2), scene.ee.reshape(-1, 2)]
    )
    assert cloud[:, 0].min() > x0 and cloud[:, 0].max() < x1
    assert cloud[:, 1].min() > y0 and cloud[:, 1].max() < y1
    # The base square is centred on the base CoM and turns with the base angle.
    corners = scene.base_box[-1, :4]
    edge = corners[1] - corners[0]
    assert math.atan2(edge[1], edge[0]) == pytest.approx(motion.attitude[-1, 0], abs=1e-9)
    # The end effector is the tip of link 2, 1 m from joint 2.
    np.testing.assert_allclose(np.linalg.norm(scene.ee[:, 0] - scene.bodies[:, 2], axis=1), 1.0)


@pytest.mark.parametrize("frames", [1, 0, 10_000, 2.5, True])
def test_bad_frame_counts(planar_case, tmp_path, frames):
    task, result = planar_case
    with pytest.raises(ProblemDefinitionError, match="frames"):
        animate(result, task, tmp_path / "x.gif", frames=frames)
    assert not (tmp_path / "x.gif").exists()


def test_default_gif_has_a_time_stamp_and_one_palette(planar_case, tmp_path):
    task, result = planar_case
    path = animate(result, task, tmp_path / "robot.gif")
    with Image.open(path) as gif:
        assert gif.n_frames == 60
    frames = frames_of(path)
    # The stamp "t = ... s / ... s" (written by Pillow) changes in the top-left corner.
    corner = (0, 0, 200, 25)
    assert ImageChops.difference(frames[0].crop(corner), frames[-1].crop(corner)).getbbox()
    colours = {c for frame in frames[::15] for _, c in frame.getcolors(maxcolors=4096) or []}
    assert len(colours) <= 64
