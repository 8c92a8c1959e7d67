"""Collision avoidance on the paper's planar two-link robot: a sphere across the optimal path.

The unconstrained optimum (the paper's task, J = 4.72719) sweeps link 2 through the obstacle;
with the collision path constraints the solution keeps the margin at its nodes, between them
(the solver's own between-node check) and along the independent DOP853 simulation, measured by
the exact (not smoothed) distance.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import time
import warnings

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat._core.errors import ProblemDefinitionError
from freefloat.models.collision import Box, Capsule, CollisionBody, Sphere, exact_distance, posed
from freefloat.ocp import Problem
from freefloat.planning import PointToPoint, Weights
from freefloat.planning.collision import (
    CollisionWarning,
    collision_constraints,
    min_distance_along,
)
from freefloat.verify import simulate

PI = math.pi
MARGIN = 0.05
LINKS = [
    CollisionBody("link1", Capsule(0.05, (0, 0, 0), (1, 0, 0)), frame="link1"),
    CollisionBody("link2", Capsule(0.05, (0, 0, 0), (1, 0, 0)), frame="link2"),
]
ROCK = CollisionBody("rock", Sphere(0.1, (1.55, 0.95, 0.0)))
PAIRS = [("link1", "rock"), ("link2", "rock")]


@pytest.fixture(scope="module")
def robot():
    return ff.robots.get("seed_two_link")


def _task(robot) -> PointToPoint:
    # max_base_rotation = pi puts the base angle in the state (the obstacle is in the world)
    # without constraining the paper's optimum (its base turns far less).
    return PointToPoint(
        robot,
        q0=[PI / 14, PI / 19],
        qf=[PI / 3, 4 * PI / 5],
        rate_bounds=(-1.0, 1.0),
        torque_bounds=([-10.0, -8.0], [10.0, 8.0]),
        weights=Weights(time=0.7, effort=0.1, base=2.0),
        max_base_rotation=PI,
    )


def _solve(problem: Problem):
    start = time.perf_counter()
    result = ff.solve(problem, ff.Mesh.uniform(1, 10), refiner=ff.PHAdaptive(tolerance=1e-6))
    assert result.status is ff.Status.SOLVED, result.message
    return result, time.perf_counter() - start


@pytest.fixture(scope="module")
def solved(robot):
    task = _task(robot)
    free, free_seconds = _solve(task.problem())
    bodies = [*LINKS, ROCK]
    constraints = collision_constraints(
        robot, bodies, MARGIN, q0=task.q0, pairs=PAIRS, tracks_attitude=task.tracks_attitude
    )
    around = dataclasses.replace(task, path_constraints=constraints)
    assert {c.name for c in constraints} <= {c.name for c in around.phase().path_constraints}
    kept, kept_seconds = _solve(around.problem())
    return {"free": free, "kept": kept, "bodies": bodies, "seconds": (free_seconds, kept_seconds)}


def _between_nodes(result, bodies, samples: int = 50):
    """Exact distance on the state interpolant, ``samples`` points per mesh interval."""
    phase = result.solution.phase(0)
    edges = phase.t0 + (phase.tf - phase.t0) * np.asarray(phase.mesh.breakpoints)
    times = np.concatenate([np.linspace(a, b, samples) for a, b in itertools.pairwise(edges)])
    return times, phase.state(times)


def test_the_unconstrained_optimum_crosses_the_obstacle(robot, solved):
    free = solved["free"]
    assert free.objective == pytest.approx(4.7271916, abs=1e-6)  # the paper's optimum
    sim = simulate(free.solution)
    along = min_distance_along(robot, solved["bodies"], sim.time, sim.states, pairs=PAIRS)
    assert along.distance < 0  # link 2 passes through the rock
    assert along.pair == ("link2", "rock")


def test_the_constrained_solution_keeps_the_margin(robot, solved):
    kept, bodies = solved["kept"], solved["bodies"]
    phase = kept.solution.phase(0)
    nodes = min_distance_along(robot, bodies, phase.time, phase.states, pairs=PAIRS)
    times, states = _between_nodes(kept, bodies)
    between = min_distance_along(robot, bodies, times, states, pairs=PAIRS, t0=phase.t0)
    sim = simulate(kept.solution)
    along = min_distance_along(robot, bodies, sim.time, sim.states, pairs=PAIRS)
    assert nodes.distance >= MARGIN - 1e-7
    assert kept.between_nodes is not None and kept.between_nodes.holds(1e-6)
    assert between.distance >= MARGIN - 1e-6
    assert along.distance >= MARGIN - 1e-6
    assert along.distance <= MARGIN + 5e-3  # the constraint is active: it goes round closely
    assert kept.objective > solved["free"].objective
    free_s, kept_s = solved["seconds"]
    print(
        f"\nfree J={solved['free'].objective:.7f} ({free_s:.2f} s), "
        f"constrained J={kept.objective:.7f} ({kept_s:.2f} s, {len(kept.history)} meshes); "
        f"min distance: nodes {nodes.distance:.7f}, between {between.distance:.7f}, "
        f"simulation {along.distance:.7f} m ({along.pair} at t={along.time:.3f} s); "
        f"sim max error {sim.max_error:.2e}"
    )


def test_default_pairs_skip_adjacent_and_touching_bodies(robot):
    bus = CollisionBody("bus", Box((1.0, 1.0, 0.2)), frame="base")
    bodies = [bus, *LINKS]
    with pytest.warns(CollisionWarning, match=r"bus-link1 \(-0\.05 m\)"):
        constraints = collision_constraints(robot, bodies, MARGIN, q0=[0.3, 0.4])
    # link1-link2 are adjacent (joint 2), bus-link1 touch at q0: only bus-link2 is left
    assert [c.name for c in constraints] == ["collision_bus_link2"]


def test_constraint_rows_are_conservative_distances(robot):
    bus = CollisionBody("bus", Box((1.0, 1.0, 0.2)), frame="base")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CollisionWarning)
        (constraint,) = collision_constraints(robot, [bus, *LINKS], MARGIN, q0=[0.3, 0.4])
    rng = np.random.default_rng(1)
    for q in rng.uniform(-PI, PI, (30, 2)):
        x = ca.DM(np.concatenate([q, np.zeros(2)]))
        rows = np.asarray(constraint.function(0.0, x, ca.DM(), ca.DM())).ravel()
        # exact distance in the base frame
        rotation = robot.frame_orientation(q, "link2")
        angle = float(rotation[0])
        r3 = np.array(
            [
                [math.cos(angle), -math.sin(angle), 0],
                [math.sin(angle), math.cos(angle), 0],
                [0, 0, 1],
            ]
        )
        origin = np.append(robot.frame_position(q, "link2"), 0.0)
        exact = exact_distance(
            posed(LINKS[1].shape, r3, origin), posed(bus.shape, np.eye(3), np.zeros(3))
        )
        # a row is (d_c^2 - D^2) / (2 D), D = radii + margin: back to the conservative distance
        reach = LINKS[1].radius + MARGIN
        conservative = math.sqrt(max(2 * reach * rows.min() + reach**2, 0.0)) - LINKS[1].radius
        if exact > 0.01:
            core = exact + LINKS[1].radius  # segment to box
            stated = math.sqrt(3) * 1e-3 * core + 0.05**2 / 4  # mu_box, spacing: defaults
            assert conservative <= exact + 1e-12
            assert (conservative + LINKS[1].radius) ** 2 >= core**2 - stated
            assert (rows.min() >= 0) <= (exact >= MARGIN)  # rows >= 0 implies the margin


def test_a_target_configuration_inside_the_bus_is_refused(robot):
    bus = CollisionBody("bus", Box((0.8, 0.8, 0.8)), frame="base")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CollisionWarning)
        with pytest.raises(ProblemDefinitionError, match=r"\('bus', 'link2'\) at qf.*infeasible"):
            collision_constraints(
                robot, [bus, *LINKS], MARGIN, q0=[PI / 14, PI / 19], qf=[PI / 3, 4 * PI / 5]
            )


def test_world_bodies_need_the_base_attitude(robot):
    task = PointToPoint(robot, q0=[0.1, 0.2], qf=[0.3, 0.4])  # state [q, qd] only
    constraints = collision_constraints(robot, [*LINKS, ROCK], MARGIN, q0=task.q0, pairs=PAIRS)
    with pytest.raises(ProblemDefinitionError, match="base attitude in its state"):
        dataclasses.replace(task, path_constraints=constraints).phase()


def test_given_pairs_that_start_too_close_are_refused(robot):
    near = CollisionBody("near", Sphere(0.1, (1.2, 0.3, 0.0)))
    with pytest.raises(ProblemDefinitionError, match=r"pairs: \('link1', 'near'\)"):
        collision_constraints(
            robot,
            [*LINKS, near],
            MARGIN,
            q0=[PI / 14, PI / 19],
            pairs=[("link1", "near")],
            tracks_attitude=True,
        )
    with pytest.raises(ProblemDefinitionError, match="names of the collision bodies"):
        collision_constraints(robot, LINKS, MARGIN, q0=[0, 0], pairs=[("link1", "moon")])
    with pytest.raises(ProblemDefinitionError, match="frame: expected a frame of robot"):
        collision_constraints(
            robot, [CollisionBody("x", Sphere(0.1), frame="link9")], MARGIN, q0=[0, 0]
        )


def test_a_moving_target_follows_its_motion(robot):
    velocity = np.array([0.1, -0.05, 0.0])
    target = CollisionBody("target", Sphere(0.2, (3.0, 1.0, 0.0)), motion=lambda t, x: velocity * t)
    bodies = [*LINKS, target]
    q = np.array([0.2, 0.3])
    states = np.array([[*q, 0.0, 0.0, 0.0]] * 3)
    times = np.array([0.0, 5.0, 10.0])
    along = min_distance_along(robot, bodies, times, states, pairs=[("link2", "target")])
    tip = robot.frame_position(q, "end_effector", robot.base_position(q, [0.0]), [0.0])
    expected = [
        np.linalg.norm(np.append(tip, 0.0) - (np.array([3.0, 1.0, 0.0]) + velocity * t)) - 0.25
        for t in times
    ]
    # the closest point of link 2 to a target ahead of it is its tip
    assert along.distance == pytest.approx(min(expected), abs=1e-9)
    assert along.time == times[int(np.argmin(expected))]


@pytest.mark.slow
def test_spatial_robot_keeps_the_margin_from_the_rock():
    """The same task on a 6-DOF base (quaternion state), the rock only (about 15 s)."""
    robot = ff.robots.seed_two_link(planar=False)
    task = _task(robot)
    constraints = collision_constraints(
        robot, [*LINKS, ROCK], MARGIN, q0=task.q0, pairs=PAIRS, tracks_attitude=True
    )
    result, _ = _solve(dataclasses.replace(task, path_constraints=constraints).problem())
    sim = simulate(result.solution)
    along = min_distance_along(robot, [*LINKS, ROCK], sim.time, sim.states, pairs=PAIRS)
    assert along.distance >= MARGIN - 1e-6
    assert along.distance <= MARGIN + 5e-3  # the rock is in the way: the margin is active


@pytest.mark.slow
@pytest.mark.skipif(
    not os.environ.get("FREEFLOAT_LONG_TESTS"),
    reason="about 4 minutes on 2 cores (some 1300 IPOPT iterations with the bus box); "
    "FREEFLOAT_LONG_TESTS=1 runs it",
)
def test_spatial_robot_keeps_the_margin_from_the_bus_and_the_rock():
    """The same task on a 6-DOF base (quaternion state), with the bus as a box: default pairs."""
    robot = ff.robots.seed_two_link(planar=False)
    task = _task(robot)
    bus = CollisionBody("bus", Box((0.6, 0.6, 0.6)), frame="base")
    bodies = [*LINKS, bus, ROCK]
    constraints = collision_constraints(
        robot, bodies, MARGIN, q0=task.q0, qf=task.qf, tracks_attitude=task.tracks_attitude
    )
    assert {c.name for c in constraints} == {
        "collision_link1_bus",
        "collision_link1_rock",
        "collision_link2_bus",
        "collision_link2_rock",
        "collision_bus_rock",
    }
    result, seconds = _solve(dataclasses.replace(task, path_constraints=constraints).problem())
    sim = simulate(result.solution)
    along = min_distance_along(robot, bodies, sim.time, sim.states)
    assert along.distance >= MARGIN - 1e-6
    assert along.per_pair[("link2", "rock")] <= MARGIN + 5e-3
    print(f"\nspatial: J={result.objective:.7f} in {seconds:.1f} s, min {along.distance:.7f} m")
