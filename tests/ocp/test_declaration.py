"""Valid declarations: what a phase builds from them (defaults, guesses, Functions, linkages)."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

import freefloat as ff
from freefloat.ocp import automatic_scale, variable_scales


def _phase(**overrides) -> ff.Phase:
    options: dict = {
        "states": [
            ff.State("x", bounds=(-5.0, 5.0), initial=1.0, final=3.0),
            ff.State("v", bounds=(-2.0, 4.0)),
        ],
        "controls": [ff.Control("u", bounds=(-1.0, 3.0)), ff.Control("w")],
        "dynamics": lambda t, x, u, p: [x[1], u[0] + u[1]],
        "t0": 0.0,
        "tf": 2.0,
    }
    options.update(overrides)
    return ff.Phase("main", **options)


def test_numpy_scalars_are_accepted_as_bounds_scales_and_guesses():
    state = ff.State(
        "x", bounds=(np.int64(0), np.float32(2)), initial=np.int64(1), scale=np.int64(2)
    )
    assert state.bounds == (0.0, 2.0)
    assert state.initial == (1.0, 1.0)
    assert state.scale == 2.0
    parameter = ff.Parameter("k", bounds=(0, 1), guess=np.float32(0.25))
    assert parameter.guess == 0.25
    assert type(parameter.guess) is float


def test_variables_are_frozen():
    state = ff.State("x")
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.bounds = (0.0, 1.0)  # type: ignore[misc]


def test_boundary_values_are_intersected_with_bounds():
    state = ff.State("x", bounds=(0.0, 1.0), initial=(-10.0, 0.5))
    assert state.initial_interval == (0.0, 0.5)
    assert state.final_interval == (0.0, 1.0)
    assert ff.State("x", bounds=(0.0, 1.0), final=0.25).final_interval == (0.25, 0.25)


def test_default_guess_is_linear_between_boundary_values_and_mid_bounds():
    phase = _phase()
    g = phase.guess
    np.testing.assert_array_equal(g.time, [0.0, 2.0])
    # x: from its initial to its final value; v: free ends, middle of its bounds.
    np.testing.assert_array_equal(g.states, [[1.0, 1.0], [3.0, 1.0]])
    # u: middle of its bounds; w: unbounded, zero.
    np.testing.assert_array_equal(g.controls, [[1.0, 0.0], [1.0, 0.0]])
    assert g.parameters is not None and g.parameters.shape == (0,)


def test_default_guess_of_free_times_is_the_middle_of_their_bounds():
    phase = _phase(t0=(0.0, 1.0), tf=(2.0, 6.0))
    np.testing.assert_array_equal(phase.guess.time, [0.5, 4.0])
    assert phase.free_t0 and phase.free_tf
    assert not _phase().free_tf


@pytest.mark.parametrize(
    ("t0", "tf", "expected"),
    [
        ((0.0, 10.0), (1.0, 2.0), (0.0, 1.5)),  # midpoints 5 and 1.5 cross
        ((0.0, 10.0), 2.0, (0.0, 2.0)),
        (1.0, (0.0, 4.0), (1.0, 2.0)),  # midpoint of tf (2) is after t0: kept
        ((0.0, 3.0), (0.0, 3.0), (0.0, 1.5)),  # identical ranges
    ],
)
def test_default_guess_of_overlapping_time_ranges_is_valid(t0, tf, expected):
    phase = _phase(t0=t0, tf=tf)
    np.testing.assert_allclose(phase.guess.time, expected)


def test_parameter_guess_defaults():
    phase = _phase(
        parameters=[ff.Parameter("a", bounds=(2.0, 4.0)), ff.Parameter("b", guess=-1.5)],
        dynamics=lambda t, x, u, p: [x[1] * p[0], u[0] + p[1]],
    )
    np.testing.assert_array_equal(phase.guess.parameters, [3.0, -1.5])


def test_functions_have_the_declared_sizes_and_names():
    phase = _phase(
        path_constraints=[
            ff.PathConstraint("speed", lambda t, x, u, p: ca.vertcat(x[1], u[0]), bounds=(-1, 1)),
            ff.PathConstraint("energy", lambda t, x, u, p: x[1] ** 2, bounds=(0.0, 9.0)),
        ],
        boundary_constraints=[
            ff.BoundaryConstraint("meet", lambda t0, x0, tf, xf, p: xf[1] - x0[1])
        ],
        lagrange={"effort": lambda t, x, u, p: u[0] ** 2, "time": lambda t, x, u, p: 1.0},
        mayer=lambda t0, x0, tf, xf, p: tf - t0,
    )
    f = phase.functions
    assert f is phase.functions  # built once
    assert f.continuous.size_out(0) == (2, 1)
    assert f.continuous.size_out(1) == (3, 1)
    assert f.continuous.size_out(2) == (2, 1)
    assert f.path_names == ("speed[0]", "speed[1]", "energy")
    np.testing.assert_array_equal(f.path_bounds[0], [-1.0, -1.0, 0.0])
    np.testing.assert_array_equal(f.path_bounds[1], [1.0, 1.0, 9.0])
    assert f.event_names == ("meet",)
    np.testing.assert_array_equal(f.event_bounds, [[0.0], [0.0]])
    assert f.integral_names == ("effort", "time")
    xdot, path, integrands = f.continuous(0.5, [1.0, 2.0], [3.0, 4.0], [])
    np.testing.assert_allclose(np.asarray(xdot).ravel(), [2.0, 7.0])
    np.testing.assert_allclose(np.asarray(path).ravel(), [2.0, 3.0, 4.0])
    np.testing.assert_allclose(np.asarray(integrands).ravel(), [9.0, 1.0])
    mayer, events = f.boundary(1.0, [0.0, 1.0], 4.0, [0.0, 5.0], [])
    assert float(mayer) == 3.0
    assert float(events) == 4.0


def test_dynamics_may_return_a_list_an_array_or_a_vector():
    for dynamics in (
        lambda t, x, u, p: [x[1], u[0]],
        lambda t, x, u, p: np.array([x[1], u[0]]),
        lambda t, x, u, p: ca.vertcat(x[1], u[0]),
        lambda t, x, u, p: ca.horzcat(x[1], u[0]),
    ):
        xdot = _phase(dynamics=dynamics).functions.continuous(0.0, [1.0, 2.0], [3.0, 0.0], [])[0]
        np.testing.assert_allclose(np.asarray(xdot).ravel(), [2.0, 3.0])


def test_infinite_constants_are_not_mistaken_for_math_on_symbols():
    # Only NaN constants betray math.* on a symbol; an inf inside fmin is legitimate.
    phase = _phase(
        path_constraints=[
            ff.PathConstraint("cap", lambda t, x, u, p: ca.fmin(x[0], math.inf), bounds=(-9, 9))
        ]
    )
    assert phase.functions.path_names == ("cap",)


def test_continuity_linkage_sizes():
    a = _phase()
    b = ff.Phase(
        "coast",
        states=[ff.State("x"), ff.State("v")],
        dynamics=lambda t, x, u, p: [x[1], 0.0],
        t0=2.0,
        tf=3.0,
    )
    with_time = ff.Problem([a, b], [ff.Linkage.continuity("main", "coast")])
    without = ff.Problem([a, b], [ff.Linkage.continuity("main", "coast", time=False)])
    assert with_time.linkage_functions[0].function.size_out(0) == (3, 1)
    assert without.linkage_functions[0].function.size_out(0) == (2, 1)
    # Every compiled linkage also takes both phases' parameter vectors (empty here).
    value = with_time.linkage_functions[0].function(2.0, [1.0, 2.0], 2.5, [1.5, 2.0], [], [])
    np.testing.assert_allclose(np.asarray(value).ravel(), [0.5, 0.5, 0.0])
    assert with_time.phase_index("coast") == 1
    with pytest.raises(ff.ProblemDefinitionError, match="one of \\['main', 'coast'\\]"):
        with_time.phase_index("burn")


def test_automatic_scaling_maps_finite_bounds_onto_half_unit_interval():
    assert automatic_scale((2.0, 6.0)) == (4.0, 4.0)
    assert automatic_scale((-math.inf, 1.0)) == (1.0, 0.0)
    states = [ff.State("a", bounds=(0.0, 10.0)), ff.State("b", bounds=(-1, 1), scale=5.0)]
    scales, shifts = variable_scales(states)
    np.testing.assert_array_equal(scales, [10.0, 5.0])
    np.testing.assert_array_equal(shifts, [5.0, 0.0])
    scales, shifts = variable_scales(states, automatic=False)
    np.testing.assert_array_equal(scales, [1.0, 5.0])
    np.testing.assert_array_equal(shifts, [0.0, 0.0])


def test_phases_and_problems_are_immutable_once_built():
    from dataclasses import FrozenInstanceError

    phase = ff.Phase(
        "main",
        states=[ff.State("x", initial=0.0, final=1.0)],
        controls=[ff.Control("u")],
        dynamics=lambda t, x, u, p: u,
        lagrange=lambda t, x, u, p: u**2,
        t0=0.0,
        tf=1.0,
    )
    problem = ff.Problem(phase)
    with pytest.raises(FrozenInstanceError, match=r"Phase.tf: a Phase is validated when it is"):
        phase.tf = (0, -5)  # type: ignore[misc]
    with pytest.raises(FrozenInstanceError, match=r"Problem\.phases"):
        problem.phases = ()  # type: ignore[misc]
    with pytest.raises(FrozenInstanceError):
        del phase.dynamics
    assert phase.tf == (1.0, 1.0)


def test_a_linkage_needing_equal_state_counts_says_so_by_a_flag_not_its_name():
    def one(tf_a, xf_a, t0_b, x0_b):
        return x0_b[0] - xf_a[0]

    def phase(name, n):
        return ff.Phase(
            name,
            states=[ff.State(f"x{i}") for i in range(n)],
            controls=[ff.Control("u")],
            dynamics=lambda t, x, u, p: x * 0 + u,
            t0=0.0,
            tf=1.0,
        )

    # A user's own linkage whose name happens to start with "continuity_" maps one state only:
    # phases with different state counts are fine.
    custom = ff.Linkage("continuity_first", "a", "b", one)
    assert not custom.same_states
    ff.Problem([phase("a", 2), phase("b", 1)], [custom])
    assert ff.Linkage.continuity("a", "b").same_states
    with pytest.raises(ff.ProblemDefinitionError, match="the same number of states"):
        ff.Problem([phase("a", 2), phase("b", 1)], [ff.Linkage.continuity("a", "b")])


def test_omitted_bounds_mean_equality_for_every_constraint_kind():
    # One rule for the three kinds: no bounds, function == 0 (path constraints used to default
    # to function <= 0).
    path = ff.PathConstraint("on_line", lambda t, x, u, p: x[0] - x[1])
    event = ff.BoundaryConstraint("meet", lambda t0, x0, tf, xf, p: xf[1] - x0[1])
    link = ff.Linkage("gap", "main", "coast", lambda tf_a, xf_a, t0_b, x0_b: x0_b - xf_a)
    assert path.bounds == event.bounds == link.bounds == (0.0, 0.0)
    phase = _phase(path_constraints=[path], boundary_constraints=[event])
    np.testing.assert_array_equal(phase.functions.path_bounds, [[0.0], [0.0]])
    np.testing.assert_array_equal(phase.functions.event_bounds, [[0.0], [0.0]])


def test_a_path_constraint_without_bounds_is_an_equality_in_the_nlp():
    from freefloat.transcription import transcribe

    phase = _phase(path_constraints=[ff.PathConstraint("on_line", lambda t, x, u, p: u[0])])
    transcription = transcribe(ff.Problem(phase), ff.Mesh.uniform(2, 3))
    rows = transcription.layout.phases[0].path
    assert rows.stop - rows.start == transcription.discretisations[0].node_s.size
    np.testing.assert_array_equal(transcription.nlp.lbg[rows], 0.0)
    np.testing.assert_array_equal(transcription.nlp.ubg[rows], 0.0)
