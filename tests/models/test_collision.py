"""Collision shapes and distances: exact distances against a scipy oracle, the smooth conservative
distances against their stated bounds, and collision geometry read from vendor URDF files.

The oracle minimises the squared distance between a point of each core (a sphere's centre, a
capsule's segment parametrised by ``s`` in [0, 1], a box by ``u`` in [-1, 1]^3) with L-BFGS-B
from several starts: the problem is convex, so it finds the global minimum, by a route that
shares nothing with the closed forms under test.
"""

from __future__ import annotations

import importlib.metadata
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import minimize

import freefloat.robots as robots
from freefloat._core.errors import ModelError, ProblemDefinitionError
from freefloat.models.collision import (
    Box,
    Capsule,
    CollisionBody,
    Posed,
    Sphere,
    clamp_error_bound,
    clearance_rows,
    exact_distance,
    posed,
    smooth_clamp,
    smooth_relu_squared,
    squared_rows,
)
from freefloat.robots.collision_geometry import (
    MeshApproximationWarning,
    _stl_vertices,
    bounding_capsule,
    bounding_sphere,
    frame_capsules,
    urdf_collision_bodies,
)

MU, MU_BOX, SPACING = 1e-2, 1e-3, 0.05
RNG_SEED = 20261220


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


def _random_shape(kind: str, rng: np.random.Generator):
    if kind == "sphere":
        return Sphere(rng.uniform(0.02, 0.2), rng.uniform(-1, 1, 3))
    if kind == "capsule":
        a = rng.uniform(-1, 1, 3)
        return Capsule(rng.uniform(0.02, 0.2), a, a + rng.uniform(-0.8, 0.8, 3))
    return Box(rng.uniform(0.1, 1.0, 3), rng.uniform(-1, 1, 3), _random_rotation(rng))


def _world(shape, rng: np.random.Generator) -> tuple[Posed, Posed]:
    """The shape posed numerically, and the same pose on CasADi DM (the symbolic path)."""
    rotation, position = _random_rotation(rng), rng.uniform(-0.5, 0.5, 3)
    return posed(shape, rotation, position), posed(shape, ca.DM(rotation), ca.DM(position))


def _parametrise(p: Posed):
    """(dimension, bounds, point(z)) of the core of a numerically posed shape."""
    if p.kind == "point":
        c = np.asarray(p.points[0], dtype=float)
        return 0, [], lambda z: c
    if p.kind == "segment":
        a, b = (np.asarray(v, dtype=float) for v in p.points)
        return 1, [(0.0, 1.0)], lambda z: a + z[0] * (b - a)
    c, rot, half = np.asarray(p.points[0], dtype=float), np.asarray(p.rotation), p.half
    return 3, [(-1.0, 1.0)] * 3, lambda z: c + rot @ (z * half)


def _oracle_core_distance(first: Posed, second: Posed, rng: np.random.Generator) -> float:
    n1, b1, f1 = _parametrise(first)
    n2, b2, f2 = _parametrise(second)
    if n1 + n2 == 0:
        return float(np.linalg.norm(f1(None) - f2(None)))

    def objective(z):
        return float(np.sum((f1(z[:n1]) - f2(z[n1:])) ** 2))

    best = math.inf
    for _ in range(4):
        z0 = np.array([rng.uniform(lo, hi) for lo, hi in b1 + b2])
        found = minimize(
            objective,
            z0,
            method="L-BFGS-B",
            bounds=b1 + b2,
            options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 2000},
        )
        best = min(best, found.fun)
    return math.sqrt(max(best, 0.0))


def _core(p: Posed) -> float:
    return p.radius


KINDS = [
    ("sphere", "sphere"),
    ("capsule", "sphere"),
    ("capsule", "capsule"),
    ("sphere", "box"),
    ("capsule", "box"),
]


def _pairs(kinds: tuple[str, str], count: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        a, b = _random_shape(kinds[0], rng), _random_shape(kinds[1], rng)
        (pa, sa), (pb, sb) = _world(a, rng), _world(b, rng)
        out.append((pa, sa, pb, sb))
    return out, rng


def _rows(sa: Posed, sb: Posed) -> np.ndarray:
    rows = squared_rows(sa, sb, mu=MU, mu_box=MU_BOX, spacing=SPACING)
    return np.array([float(ca.DM(r)) for r in rows])


def _bound(pa: Posed, pb: Posed, core: float) -> float:
    """The stated bound on exact^2 - min(rows) for the pair (docs/collision.md)."""
    kinds = sorted([pa.kind, pb.kind], key=["point", "segment", "box"].index)
    segs = [p for p in (pa, pb) if p.kind == "segment"]
    if kinds == ["point", "point"]:
        return 0.0
    if kinds == ["point", "segment"]:
        return segs[0].length ** 2 * clamp_error_bound(MU)
    if kinds == ["segment", "segment"]:
        long, short = sorted(segs, key=lambda s: -s.length)
        count = max(2, math.ceil(long.length / SPACING) + 1)
        h = long.length / (count - 1)
        return short.length**2 * clamp_error_bound(MU) + h**2 / 4
    if kinds == ["point", "box"]:
        return math.sqrt(3) * MU_BOX * core
    count = max(2, math.ceil(segs[0].length / SPACING) + 1)
    h = segs[0].length / (count - 1)
    return math.sqrt(3) * MU_BOX * core + h**2 / 4


@pytest.mark.parametrize("kinds", KINDS, ids=["-".join(k) for k in KINDS])
def test_exact_and_smooth_distances_against_the_oracle(kinds):
    pairs, rng = _pairs(kinds, 40, RNG_SEED + len(kinds[0]) * 7 + len(kinds[1]))
    worst_exact, worst_excess, separated = 0.0, 0.0, 0
    for pa, sa, pb, sb in pairs:
        oracle = _oracle_core_distance(pa, pb, rng)
        exact = exact_distance(pa, pb) + pa.radius + pb.radius  # core distance
        if oracle > 1e-6:  # overlapping boxes: exact gives the (negative) depth, not compared
            assert abs(exact - oracle) <= 1e-6, (kinds, exact, oracle)
            worst_exact = max(worst_exact, abs(exact - oracle))
        rows = _rows(sa, sb)
        if oracle > 1e-3:
            separated += 1
            smooth = rows.min()
            # conservative: never above the exact squared distance (1e-12: rounding)
            assert smooth <= oracle**2 + 1e-12, (kinds, smooth, oracle**2)
            excess = oracle**2 - smooth
            assert excess <= _bound(pa, pb, oracle) + 1e-12, (kinds, excess, _bound(pa, pb, oracle))
            worst_excess = max(worst_excess, excess)
    assert separated >= 10
    print(f"{kinds}: |exact - oracle| <= {worst_exact:.2e} m, d^2 - smooth <= {worst_excess:.2e}")


def test_smooth_clamp_bounds():
    t = np.linspace(-30, 30, 600001)
    for mu in (1e-1, 1e-2, 1e-3):
        smooth = np.asarray(ca.DM(smooth_clamp(ca.DM(t), mu))).ravel()
        clamp = np.clip(t, 0, 1)
        assert np.all((smooth > 0) & (smooth < 1))
        assert np.abs(smooth - clamp).max() <= mu / 2
        assert np.all(np.diff(smooth) >= -1e-14)  # increasing, up to rounding
        excess = (smooth - t) ** 2 - (clamp - t) ** 2
        assert excess.max() <= clamp_error_bound(mu)
        assert excess.max() >= 0.25 * mu**2 * 0.99  # the bound is within a factor 3 of sharp


def test_smooth_relu_squared_is_c2_and_below():
    x = ca.SX.sym("x")
    mu = 1e-3
    f = smooth_relu_squared(x, mu)
    fun = ca.Function("f", [x], [f, ca.jacobian(f, x), ca.hessian(f, x)[0]])
    grid = np.concatenate([np.linspace(-0.01, 0.01, 20001), np.linspace(0.01, 2, 2000)])
    value, first, second = (np.asarray(v).ravel() for v in fun.map(grid.size)(grid[None, :]))
    relu = np.maximum(grid, 0)
    assert np.all(value <= relu**2 + 1e-18)
    assert np.all(relu**2 - value <= mu * relu + 1e-15)
    # continuous first and second derivatives: no jump between neighbouring samples
    assert np.abs(np.diff(first[:20001])).max() < 1e-5
    assert np.abs(np.diff(second[:20001])).max() < 2 * 1e-6 / mu + 1e-9


def test_symbolic_rows_match_on_sx_and_mx():
    rng = np.random.default_rng(3)
    cap, box = _random_shape("capsule", rng), _random_shape("box", rng)
    rotation, position = _random_rotation(rng), rng.uniform(-1, 1, 3)
    values = {}
    for kind in (ca.SX, ca.MX):
        r, p = kind.sym("R", 3, 3), kind.sym("p", 3)
        rows = clearance_rows(posed(cap, r, p), posed(box, ca.DM.eye(3), ca.DM.zeros(3)), 0.05)
        fun = ca.Function("rows", [r, p], [rows, ca.jacobian(rows, p)])
        values[kind] = [np.asarray(v) for v in fun(rotation, position)]
        assert np.all(np.isfinite(values[kind][1]))
    for a, b in zip(values[ca.SX], values[ca.MX], strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-14)


def test_clearance_rows_read_as_distance_near_the_boundary():
    a = Sphere(0.1)
    for gap in (0.049, 0.05, 0.051):
        b = Sphere(0.2, (0.3 + gap, 0, 0))
        row = float(
            ca.DM(
                clearance_rows(
                    posed(a, np.eye(3), np.zeros(3)), posed(b, np.eye(3), np.zeros(3)), 0.05
                )
            )
        )
        assert row == pytest.approx(gap - 0.05, abs=1e-5)
        if gap != 0.05:
            assert (row >= 0) == (gap > 0.05)


@pytest.mark.parametrize(
    ("build", "fragment"),
    [
        (lambda: Sphere(-0.1), "Sphere radius: expected a finite radius >= 0 in m, got -0.1"),
        (lambda: Sphere(0.1, (0, 0)), "Sphere center: expected three finite coordinates"),
        (lambda: Capsule(math.nan), "Capsule radius: expected a finite radius >= 0"),
        (lambda: Capsule(0.1, end=(1, 2)), "Capsule end: expected three finite coordinates"),
        (lambda: Box((1, 0, 1)), "Box size: expected three positive extents"),
        (lambda: Box((1, 1, 1), rotation=np.ones((3, 3))), "Box rotation: expected a 3x3 rotation"),
        (lambda: CollisionBody("", Sphere(0.1)), "CollisionBody name: expected a non-empty"),
        (lambda: CollisionBody("a", 0.1), "collision body 'a': shape: expected a Sphere"),
        (
            lambda: CollisionBody("a", Sphere(0.1), frame="link", motion=lambda t, x: x),
            "collision body 'a': motion: expected no motion for a body attached to the robot",
        ),
    ],
)
def test_shape_errors_name_the_parameter_and_the_fix(build, fragment):
    with pytest.raises(ProblemDefinitionError, match=r"Fix|expected") as error:
        build()
    assert fragment in str(error.value)


def test_two_boxes_are_refused():
    box = posed(Box((1, 1, 1)), np.eye(3), np.zeros(3))
    with pytest.raises(ProblemDefinitionError, match="at most one box"):
        squared_rows(box, box)


# -- link geometry from URDF files ----------------------------------------------------------------


def _corpus() -> Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    folder = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return folder if folder.is_dir() else None


CORPUS = _corpus()
needs_corpus = pytest.mark.skipif(CORPUS is None, reason="example-robot-data is not installed")


@needs_corpus
def test_panda_collision_primitives():
    assert CORPUS is not None
    path = CORPUS / "panda_description/urdf/panda_collision.urdf"
    robot = robots.from_urdf(path)
    bodies = urdf_collision_bodies(robot, path)
    assert len(bodies) == 39
    assert {b.frame for b in bodies} <= set(robot.frame_names)
    # panda_link1: cylinder (length 0.283 at z = -0.1915) between two spheres at its ends
    link1 = [b for b in bodies if b.frame == "panda_link1"]
    capsule = next(b.shape for b in link1 if isinstance(b.shape, Capsule))
    ends = sorted(float(p[2]) for p in (capsule.start, capsule.end))
    assert ends == pytest.approx([-0.333, -0.05])
    centres = sorted(float(b.shape.center[2]) for b in link1 if isinstance(b.shape, Sphere))
    assert centres == pytest.approx([-0.333, -0.05])
    # the capsule contains its cylinder: points on the cylinder's rim are within the radius
    rng = np.random.default_rng(0)
    axis = capsule.end - capsule.start
    normal = np.cross(axis, [1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    for s in rng.uniform(0, 1, 50):
        angle = rng.uniform(0, 2 * np.pi)
        other = np.cross(axis / np.linalg.norm(axis), normal)
        rim = (
            capsule.start
            + s * axis
            + capsule.radius * (math.cos(angle) * normal + math.sin(angle) * other)
        )
        point = posed(Sphere(0.0, rim), np.eye(3), np.zeros(3))
        assert exact_distance(point, posed(capsule, np.eye(3), np.zeros(3))) <= 1e-12


@needs_corpus
def test_ur5_meshes_become_bounding_capsules_that_hold_every_vertex():
    assert CORPUS is not None
    path = CORPUS / "ur_description/urdf/ur5_robot.urdf"
    bus = robots.Bus(500.0, (1.2, 1.2, 1.5))
    robot = robots.mount(bus, [robots.Arm(path, position=(0.0, 0.0, 0.75), prefix="ur_")])
    bodies = urdf_collision_bodies(robot, path, prefix="ur_")
    assert {b.frame for b in bodies} >= {"ur_upper_arm_link", "ur_forearm_link"}
    q = np.array([0.3, -0.8, 1.2, -0.4, 0.6, 0.2])
    spheres = urdf_collision_bodies(robot, path, prefix="ur_", mesh="sphere")
    meshes = {
        link.get("name"): link.find("collision/geometry/mesh")
        .get("filename")
        .split("robots/", 1)[1]
        for link in ET.parse(path).getroot().iter("link")
        if link.find("collision/geometry/mesh") is not None
    }
    for body, sphere_body in zip(bodies, spheres, strict=True):
        if not isinstance(body.shape, Capsule):
            continue
        stl = CORPUS / meshes[body.frame.removeprefix("ur_")]
        vertices = _stl_vertices(stl)
        assert vertices is not None
        rotation = robot.frame_orientation(q, body.frame)
        origin = robot.frame_position(q, body.frame)
        world = posed(body.shape, rotation, origin)
        ball = posed(sphere_body.shape, rotation, origin)
        for v in vertices[:: max(1, len(vertices) // 200)]:
            point = posed(Sphere(0.0, rotation @ v + origin), np.eye(3), np.zeros(3))
            assert exact_distance(point, world) <= 1e-9
            assert exact_distance(point, ball) <= 1e-9


def test_bounding_shapes_hold_their_points_and_are_tight():
    rng = np.random.default_rng(5)
    points = rng.normal(size=(400, 3)) * [0.3, 0.05, 0.04] + [1.0, 2.0, 3.0]
    capsule, sphere = bounding_capsule(points), bounding_sphere(points)
    for shape in (capsule, sphere):
        core = posed(shape, np.eye(3), np.zeros(3))
        gaps = [exact_distance(posed(Sphere(0.0, p), np.eye(3), np.zeros(3)), core) for p in points]
        assert max(gaps) <= 1e-9
        assert max(gaps) >= -0.05 * max(shape.radius, 0.1)  # some point is near the surface
    assert capsule.radius < sphere.radius


def test_frame_capsules_of_the_seed_robot():
    robot = robots.seed_two_link()
    bodies = {b.name: b for b in frame_capsules(robot, radius=0.05)}
    assert set(bodies) == {"link1", "link2"}
    np.testing.assert_allclose(bodies["link1"].shape.end, [1.0, 0.0, 0.0])  # to joint 2
    np.testing.assert_allclose(bodies["link2"].shape.end, [1.0, 0.0, 0.0])  # to the end effector
    estimated = {b.name: b.radius for b in frame_capsules(robot)}
    assert all(0 < r <= 0.2 for r in estimated.values())


def test_urdf_errors(tmp_path):
    robot = robots.seed_two_link()
    text = (robots.DATA / "seed_two_link.urdf").read_text() if hasattr(robots, "DATA") else None
    if text is None:
        text = robots.to_urdf(robot)
    with_collision = text.replace(
        "</link>",
        '<collision><geometry><sphere radius="0.1"/></geometry></collision></link>',
        1,
    )
    good = tmp_path / "arm.urdf"
    good.write_text(with_collision)
    assert len(urdf_collision_bodies(robot, good)) == 1
    with pytest.raises(ModelError, match="pass the prefix"):
        urdf_collision_bodies(robot, good, prefix="left_")
    bad = tmp_path / "bad.urdf"
    bad.write_text(with_collision.replace('radius="0.1"', 'radius="-1"'))
    with pytest.raises(ModelError, match="radius: expected a positive number"):
        urdf_collision_bodies(robot, bad)
    doctype = tmp_path / "doctype.urdf"
    doctype.write_text('<!DOCTYPE r [<!ENTITY e "x">]>' + with_collision.split("?>", 1)[-1])
    with pytest.raises(ModelError, match="DOCTYPE"):
        urdf_collision_bodies(robot, doctype)
    missing = tmp_path / "mesh.urdf"
    missing.write_text(
        with_collision.replace('<sphere radius="0.1"/>', '<mesh filename="package://x/none.stl"/>')
    )
    with pytest.warns(MeshApproximationWarning, match="left out"):
        assert urdf_collision_bodies(robot, missing) == []
    with pytest.raises(ModelError, match="mesh: expected one of"):
        urdf_collision_bodies(robot, good, mesh="hull")
