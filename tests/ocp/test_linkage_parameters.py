"""Linkages that read the phases' static parameters: ``Linkage(..., parameters=True)`` and
``Linkage.same_parameter``, compiled by the problem and solved against a closed form.

The mistakes they can cause (unknown parameter names, functions of the wrong arity) are in the
list of ``test_definition_errors.py`` with every other declaration mistake.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import freefloat as ff

SCHEMES = [pytest.param(ff.Radau(), id="radau"), pytest.param(ff.Gauss(), id="gauss")]

UNTIED_OBJECTIVE = 0.0
"""Untied, each phase reaches its own target: v_a = 1, v_b = 2, d = 5, J = 0."""
TIED_V, TIED_OBJECTIVE = 1.4, 0.2
"""Tied, v_a = v_b = v gives x(1) = v, x(2) = 2 v and J(v) = (v - 1)^2 + (2 v - 3)^2 + 0:
J' = 10 v - 14 = 0, so v* = 1.4 and J* = 0.16 + 0.04 = 0.2 (d = 5 still)."""


def _problem(*linkages: ff.Linkage, speed_name: str = "v") -> ff.Problem:
    """Two legs of a walk at constant speed, with the position continuous between them.

    Leg ``a`` (t in [0, 1], x(0) = 0, x' = v) is penalised by (x(1) - 1)^2, leg ``b``
    (t in [1, 2], x' = its own speed) by (x(2) - 3)^2 + (d - 5)^2, where ``d`` is a second
    parameter of ``b`` declared first, so a tie must pick the speed by name, not by position.
    The speeds' bounds differ ((0, 10) and (-4, 4)), so the automatic scaling maps them
    differently: a tie of the scaled variables would give another answer. The state is linear
    in time: every mesh is exact.
    """
    a = ff.Phase(
        "a",
        states=[ff.State("x", initial=0.0)],
        parameters=[ff.Parameter("v", bounds=(0.0, 10.0))],
        dynamics=lambda t, x, u, p: p[0],
        mayer=lambda t0, x0, tf, xf, p: (xf[0] - 1.0) ** 2,
        t0=0.0,
        tf=1.0,
    )
    b = ff.Phase(
        "b",
        states=[ff.State("x")],
        parameters=[ff.Parameter("d", bounds=(0.0, 10.0)), ff.Parameter(speed_name, (-4.0, 4.0))],
        dynamics=lambda t, x, u, p: p[1],
        mayer=lambda t0, x0, tf, xf, p: (xf[0] - 3.0) ** 2 + (p[0] - 5.0) ** 2,
        t0=1.0,
        tf=2.0,
    )
    return ff.Problem([a, b], [ff.Linkage.continuity("a", "b", time=False), *linkages])


def _by_hand(tf_a, xf_a, t0_b, x0_b, p_a, p_b):
    return p_b[1] - p_a[0]


def _solved(problem: ff.Problem, scheme) -> ff.Result:
    result = ff.solve(problem, ff.Mesh.uniform(2, 3), scheme=scheme)
    assert result.status is ff.Status.SOLVED, result.message
    return result


@pytest.mark.parametrize("scheme", SCHEMES)
def test_untied_parameters_each_reach_their_own_optimum(scheme):
    result = _solved(_problem(), scheme)
    assert result.objective == pytest.approx(UNTIED_OBJECTIVE, abs=1e-10)
    np.testing.assert_allclose(result.phase("a").parameters, [1.0], atol=1e-6)
    np.testing.assert_allclose(result.phase("b").parameters, [5.0, 2.0], atol=1e-6)


@pytest.mark.parametrize(
    ("tie", "speed_name"),
    [
        pytest.param(ff.Linkage.same_parameter("a", "b", "v"), "v", id="same-parameter"),
        pytest.param(
            ff.Linkage.same_parameter("a", "b", "v", "speed"), "speed", id="renamed-in-after"
        ),
        pytest.param(ff.Linkage("tie", "a", "b", _by_hand, parameters=True), "v", id="by-hand"),
    ],
)
@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_linkage_tying_the_parameters_gives_the_tied_optimum(scheme, tie, speed_name):
    result = _solved(_problem(tie, speed_name=speed_name), scheme)
    assert result.objective == pytest.approx(TIED_OBJECTIVE, abs=1e-9)
    np.testing.assert_allclose(result.phase("a").parameters, [TIED_V], atol=1e-7)
    np.testing.assert_allclose(result.phase("b").parameters, [5.0, TIED_V], atol=1e-7)


def test_same_parameter_is_named_after_both_ends_and_sees_only_the_named_parameters():
    tie = ff.Linkage.same_parameter("a", "b", "v", "speed")
    assert tie.name == "same_parameter_a_v_b_speed"
    assert tie.parameters and tie.parameter_names == (("v",), ("speed",))
    assert tie.bounds == (0.0, 0.0)
    compiled = _problem(tie, speed_name="speed").linkage_functions[-1]
    # Inputs (tf_a, xf_a, t0_b, x0_b, p_a = [v], p_b = [d, speed]): speed - v.
    value = compiled.function(1.0, [0.0], 1.0, [0.0], [1.5], [7.0, 4.0])
    np.testing.assert_allclose(np.asarray(value).ravel(), [2.5])


def test_parameter_names_select_and_order_what_the_function_sees():
    seen = {}

    def record(tf_a, xf_a, t0_b, x0_b, p_a, p_b):
        seen["sizes"] = (p_a.numel(), p_b.numel())
        return ca.vertcat(p_b, p_a)

    names = (("v",), ["v", "d"])
    link = ff.Linkage("pick", "a", "b", record, parameters=True, parameter_names=names)
    assert link.parameter_names == (("v",), ("v", "d"))  # normalised to tuples
    compiled = _problem(link).linkage_functions[-1]
    assert seen["sizes"] == (1, 2)
    value = compiled.function(1.0, [0.0], 1.0, [0.0], [1.5], [7.0, 4.0])
    np.testing.assert_allclose(np.asarray(value).ravel(), [4.0, 7.0, 1.5])


def test_a_linkage_without_parameters_still_gets_four_arguments():
    arguments = []

    def gap(*args):
        arguments.append(len(args))
        return args[3] - args[1]

    ff.Problem(_problem().phases, [ff.Linkage("gap", "a", "b", gap)])
    assert arguments == [4]
