"""Every user mistake in a problem declaration raises ProblemDefinitionError, naming where it is,
what was expected and what was given (freefloat.ocp)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable

import casadi as ca
import pytest

import freefloat as ff
from freefloat import ProblemDefinitionError


def _pattern(*fragments: str) -> str:
    """A regex matching the fragments in this order, anywhere in the message."""
    return "(?s)" + ".*".join(re.escape(f) for f in fragments)


def _phase(name: str = "main", **overrides) -> ff.Phase:
    """A valid one-state phase; ``overrides`` replace its arguments."""
    options: dict = {
        "states": [ff.State("x", bounds=(-5.0, 5.0), initial=0.0)],
        "controls": [ff.Control("u", bounds=(-1.0, 1.0))],
        "dynamics": lambda t, x, u, p: u[0],
        "lagrange": lambda t, x, u, p: u[0] ** 2,
        "t0": 0.0,
        "tf": 1.0,
    }
    options.update(overrides)
    return ff.Phase(name, **options)


def _two_phases(**b_overrides) -> list[ff.Phase]:
    b = {"t0": 1.0, "tf": 2.0, "states": [ff.State("x")]}
    b.update(b_overrides)
    return [_phase("a"), _phase("b", **b)]


def _phases_with_parameters() -> list[ff.Phase]:
    """Phases ``a`` (parameter ``k``) and ``b`` (parameters ``m``, ``k``)."""
    a = _phase("a", parameters=[ff.Parameter("k", bounds=(0.0, 1.0))])
    b = _phase(
        "b", t0=1.0, tf=2.0, parameters=[ff.Parameter("m"), ff.Parameter("k", bounds=(0.0, 1.0))]
    )
    return [a, b]


def _guess(**kw) -> ff.Guess:
    return ff.Guess(**{"time": [0.0, 1.0], "states": [[0.0], [1.0]], **kw})


MISTAKES: list = [
    # -- variables ------------------------------------------------------------------------------
    pytest.param(
        lambda: ff.State("x", bounds=(2.0, 1.0)),
        ("state 'x': bounds", "expected lower <= upper", "lower=2.0 > upper=1.0", "Fix:"),
        id="state-lower-above-upper",
    ),
    pytest.param(
        lambda: ff.State("x", bounds=(0.0, 1.0), initial=3.0),
        ("state 'x': initial", "within the state bounds [0.0, 1.0]", "got 3.0"),
        id="initial-outside-bounds",
    ),
    pytest.param(
        lambda: ff.State("x", bounds=(0.0, 1.0), final=(2.0, 3.0)),
        ("state 'x': final", "within the state bounds [0.0, 1.0]", "got (2.0, 3.0)"),
        id="final-range-outside-bounds",
    ),
    pytest.param(
        lambda: ff.State("x", bounds=(math.nan, 1.0)),
        ("state 'x': bounds", "numbers, not NaN", "got (nan, 1.0)"),
        id="nan-bound",
    ),
    pytest.param(
        lambda: ff.State("x", initial=math.nan),
        ("state 'x': initial", "not NaN", "got nan"),
        id="nan-initial",
    ),
    pytest.param(
        lambda: ff.Control("u", bounds=(math.inf, math.inf)),
        ("control 'u': bounds", "a lower bound below +inf", "got (inf, inf)"),
        id="infinite-lower-bound",
    ),
    pytest.param(
        lambda: ff.State("x", final=-math.inf),
        ("state 'x': final", "an upper bound above -inf", "got -inf"),
        id="fixed-value-minus-inf",
    ),
    pytest.param(
        lambda: ff.State("x", bounds=(0.0, 1.0, 2.0)),
        ("state 'x': bounds", "a pair of numbers (lower, upper)", "got (0.0, 1.0, 2.0)"),
        id="bounds-three-numbers",
    ),
    pytest.param(
        lambda: ff.Control("u", bounds="ab"),
        ("control 'u': bounds", "a pair of numbers", "got 'ab'"),
        id="bounds-text",
    ),
    pytest.param(
        lambda: ff.State("1x"),
        ("state name", "a Python identifier", "got '1x'"),
        id="state-name-not-identifier",
    ),
    pytest.param(
        lambda: ff.State("x", scale=-1.0),
        ("state 'x': scale", "a finite positive number", "got -1.0"),
        id="negative-scale",
    ),
    pytest.param(
        lambda: ff.Control("u", scale="2"),
        ("control 'u': scale", "a finite positive number", "got '2'"),
        id="scale-text",
    ),
    pytest.param(
        lambda: ff.Control("u", shift=math.inf),
        ("control 'u': shift", "a finite number", "got inf"),
        id="infinite-shift",
    ),
    pytest.param(
        lambda: ff.Parameter("k", bounds=(0.0, 1.0), guess=2.0),
        ("parameter 'k': guess", "a value within [0.0, 1.0]", "got 2.0"),
        id="parameter-guess-outside-bounds",
    ),
    pytest.param(
        lambda: ff.Parameter("k", guess=math.nan),
        ("parameter 'k': guess", "a finite number", "got nan"),
        id="parameter-guess-nan",
    ),
    # -- phase structure ------------------------------------------------------------------------
    pytest.param(
        lambda: _phase(
            states=[ff.State("x"), ff.State("x")], dynamics=lambda t, x, u, p: [u[0], u[0]]
        ),
        ("phase 'main': state 'x'", "a name not used before", "a duplicate of a state"),
        id="duplicate-state-names",
    ),
    pytest.param(
        lambda: _phase(controls=[ff.Control("x")]),
        ("phase 'main': control 'x'", "a name not used before", "a duplicate of a state"),
        id="control-named-like-a-state",
    ),
    pytest.param(
        lambda: _phase("my phase"),
        ("phase name", "a Python identifier", "got 'my phase'"),
        id="phase-name-not-identifier",
    ),
    pytest.param(
        lambda: _phase(states=[]),
        ("phase 'main': states", "at least one State", "got none"),
        id="no-states",
    ),
    pytest.param(
        lambda: _phase(states=["x"]),
        ("phase 'main': states", "State objects", "got a str ('x')"),
        id="state-as-string",
    ),
    pytest.param(
        lambda: _phase(t0=1.0, tf=0.5),
        ("phase 'main': tf", "greater than the lower bound of t0 (1.0)", "got (0.5, 0.5)"),
        id="tf-before-t0",
    ),
    pytest.param(
        lambda: _phase(tf=(0.5, math.inf)),
        ("phase 'main': guess", "free tf, whose bounds (0.5, inf) are not both finite", "no guess"),
        id="free-tf-unbounded-without-guess",
    ),
    # -- dynamics -------------------------------------------------------------------------------
    pytest.param(
        lambda: _phase(dynamics=lambda t, x, u, p: ca.vertcat(u, u)),
        ("phase 'main': dynamics", "1 derivatives (one per state: x)", "got 2 values"),
        id="dynamics-wrong-size",
    ),
    pytest.param(
        lambda: _phase(dynamics=lambda t, x, u, p: math.sin(x[0]) + u[0]),
        (
            "phase 'main': dynamics",
            "an expression of the CasADi arguments",
            "NaN constant",
            "ca.sin",
        ),
        id="dynamics-math-sin",
    ),
    pytest.param(
        lambda: _phase(dynamics=lambda t, x, u, p: u[0] if x[0] > 0 else -u[0]),
        ("phase 'main': dynamics", "accepts CasADi symbols", "truth value", "ca.if_else"),
        id="dynamics-python-if",
    ),
    pytest.param(
        lambda: _phase(dynamics=lambda t, x, u, p: x[1]),
        ("phase 'main': dynamics", "accepts CasADi symbols", "out of bounds"),
        id="dynamics-index-error",
    ),
    pytest.param(
        lambda: _phase(dynamics=lambda t, x, u, p: None),
        ("phase 'main': dynamics", "a CasADi expression, a number, or a list", "got NoneType"),
        id="dynamics-returns-none",
    ),
    pytest.param(
        lambda: _phase(dynamics=lambda t, x, u, p: ca.log(x[0]) + u[0]),
        ("phase 'main': dynamics 'x' at guess time t=0", "a finite value", "got -inf"),
        id="dynamics-log-zero-at-guess",
    ),
    pytest.param(
        lambda: _phase(
            states=[ff.State("x", initial=1.0, final=1.0)],
            dynamics=lambda t, x, u, p: 1 / (x[0] - 1),
        ),
        ("phase 'main': dynamics 'x' at guess time t=0", "a finite value", "got inf"),
        id="dynamics-pole-at-guess",
    ),
    # -- costs and constraints ----------------------------------------------------------------
    pytest.param(
        lambda: _phase(lagrange=lambda t, x, u, p: ca.vertcat(u, u)),
        ("phase 'main': lagrange 'lagrange'", "a scalar expression", "got 2 values"),
        id="lagrange-vector",
    ),
    pytest.param(
        lambda: _phase(lagrange={"effort": 3}),
        ("phase 'main': lagrange 'effort'", "a callable L(t, x, u, p)", "got 3"),
        id="lagrange-entry-not-callable",
    ),
    pytest.param(
        lambda: _phase(mayer=3.0),
        ("phase 'main': mayer", "a callable M(t0, x0, tf, xf, p)", "got 3.0"),
        id="mayer-not-callable",
    ),
    pytest.param(
        lambda: _phase(mayer=lambda t0, x0, tf, xf, p: ca.vertcat(xf, tf)),
        ("phase 'main': mayer", "a scalar expression", "got 2 values"),
        id="mayer-vector",
    ),
    pytest.param(
        lambda: ff.PathConstraint("c", lambda t, x, u, p: x[0], bounds=(1.0, 0.0)),
        ("path constraint 'c': bounds", "lower <= upper", "lower=1.0 > upper=0.0"),
        id="path-bounds-reversed",
    ),
    pytest.param(
        lambda: ff.PathConstraint("c", "x <= 1"),
        ("path constraint 'c': function", "a callable (t, x, u, p)", "got 'x <= 1'"),
        id="path-not-callable",
    ),
    pytest.param(
        lambda: _phase(
            path_constraints=[ff.PathConstraint("c", lambda t, x, u, p: ca.sqrt(x[0] - 1))]
        ),
        ("phase 'main': path constraint 'c' at guess time t=0", "a finite value", "got nan"),
        id="path-nan-at-guess",
    ),
    pytest.param(
        lambda: _phase(
            boundary_constraints=[
                ff.BoundaryConstraint("b", lambda t0, x0, tf, xf, p: math.exp(xf[0]))
            ]
        ),
        ("phase 'main': boundary constraint 'b'", "NaN constant", "math.sin"),
        id="event-math-exp",
    ),
    # -- guesses --------------------------------------------------------------------------------
    pytest.param(
        lambda: _phase(guess=_guess(states=[[0.0, 0.0], [1.0, 1.0]])),
        ("phase 'main': guess: states", "1 columns (x)", "got 2 columns"),
        id="guess-wrong-columns",
    ),
    pytest.param(
        lambda: ff.Guess([0.0, 1.0], [[0.0], [1.0], [2.0]]),
        ("guess: states", "shape (2, n): one row per guess time", "got shape (3, 1)"),
        id="guess-wrong-rows",
    ),
    pytest.param(
        lambda: ff.Guess([1.0, 0.0], [[0.0], [1.0]]),
        ("guess: time", "strictly increasing", "got [1.0, 0.0]"),
        id="guess-time-decreasing",
    ),
    pytest.param(
        lambda: ff.Guess([0.0, 1.0], [[0.0], [math.nan]]),
        ("guess: states", "finite numbers", "nan"),
        id="guess-nan",
    ),
    pytest.param(
        lambda: _phase(guess=_guess(controls=[[0.0, 0.0], [0.0, 0.0]])),
        ("phase 'main': guess: controls", "1 columns (u)", "got 2 columns"),
        id="guess-controls-wrong-columns",
    ),
    pytest.param(
        lambda: _phase(guess=_guess(time=[0.0, 2.0])),
        ("phase 'main': guess: time", "tf within (1.0, 1.0)", "got 2.0"),
        id="guess-ends-after-fixed-tf",
    ),
    pytest.param(
        lambda: _phase(guess=_guess(parameters=[1.0])),
        ("phase 'main': guess: parameters", "0 values", "got shape (1,)"),
        id="guess-too-many-parameters",
    ),
    pytest.param(
        lambda: _phase(guess={"time": [0, 1]}),
        ("phase 'main': guess", "a freefloat.Guess", "got dict"),
        id="guess-as-dict",
    ),
    # -- problems and linkages ----------------------------------------------------------------
    pytest.param(
        lambda: ff.Problem([_phase(), _phase()]),
        ("problem: phases", "distinct names", "duplicate names ['main']"),
        id="duplicate-phase-names",
    ),
    pytest.param(
        lambda: ff.Problem(
            _two_phases(), [ff.Linkage.continuity("a", "b"), ff.Linkage.continuity("a", "b")]
        ),
        ("problem: linkages", "distinct names", "duplicate names ['continuity_a_b']"),
        id="duplicate-linkage-names",
    ),
    pytest.param(
        lambda: ff.Problem(_two_phases(), [ff.Linkage.continuity("a", "nowhere")]),
        ("linkage 'continuity_a_nowhere'", "a phase name among ['a', 'b']", "got nowhere"),
        id="linkage-unknown-phase",
    ),
    pytest.param(
        lambda: ff.Problem(
            _two_phases(
                states=[ff.State("x"), ff.State("y")], dynamics=lambda t, x, u, p: [u[0], u[0]]
            ),
            [ff.Linkage.continuity("a", "b")],
        ),
        ("linkage 'continuity_a_b'", "same number of states ('a' has 1)", "'b' with 2"),
        id="continuity-different-state-counts",
    ),
    pytest.param(
        lambda: ff.Problem(
            _two_phases(), [ff.Linkage("gap", "a", "b", lambda tf, xf, t0, x0: math.cos(tf))]
        ),
        ("linkage 'gap'", "NaN constant"),
        id="linkage-math-cos",
    ),
    pytest.param(
        lambda: ff.Problem(
            _phases_with_parameters(), [ff.Linkage.same_parameter("a", "b", "k", "kk")]
        ),
        (
            "linkage 'same_parameter_a_k_b_kk': parameter 'kk' of phase 'b'",
            "a parameter of that phase, one of ['m', 'k']",
            "got kk",
            "check the spelling",
        ),
        id="same-parameter-unknown-name-after",
    ),
    pytest.param(
        lambda: ff.Problem(_two_phases(), [ff.Linkage.same_parameter("a", "b", "k")]),
        (
            "linkage 'same_parameter_a_k_b_k': parameter 'k' of phase 'a'",
            "which declares none",
            "got k",
            "parameters=[...]",
        ),
        id="same-parameter-phase-without-parameters",
    ),
    pytest.param(
        lambda: ff.Linkage("tie", "a", "b", lambda tf, xf, t0, x0: xf[0] - x0[0], parameters=True),
        (
            "linkage 'tie': function",
            "a function of 6 arguments (tf_a, xf_a, t0_b, x0_b, p_a, p_b)",
            "got a function with signature (tf, xf, t0, x0)",
            "parameters=True and six arguments",
        ),
        id="linkage-parameters-four-arguments",
    ),
    pytest.param(
        lambda: ff.Linkage("tie", "a", "b", lambda tf, xf, t0, x0, pa, pb: pb - pa),
        (
            "linkage 'tie': function",
            "a function of 4 arguments (tf_a, xf_a, t0_b, x0_b)",
            "got a function with signature (tf, xf, t0, x0, pa, pb)",
        ),
        id="linkage-six-arguments-without-parameters",
    ),
    pytest.param(
        lambda: ff.Linkage(
            "tie", "a", "b", lambda tf, xf, t0, x0: x0 - xf, parameter_names=(["k"], ["k"])
        ),
        ("linkage 'tie': parameter_names", "expected parameters=True", "got parameters=False"),
        id="linkage-parameter-names-without-parameters",
    ),
    pytest.param(
        lambda: ff.Linkage(
            "tie",
            "a",
            "b",
            lambda tf, xf, t0, x0, pa, pb: pb - pa,
            parameters=True,
            parameter_names=("k", "k"),
        ),
        ("linkage 'tie': parameter_names", "a pair (names in before, names in after)"),
        id="linkage-parameter-names-not-lists",
    ),
    pytest.param(
        lambda: ff.Linkage("tie", "a", "b", lambda tf, xf, t0, x0: x0 - xf, parameters=1),
        ("linkage 'tie': parameters", "True or False", "got 1"),
        id="linkage-parameters-not-bool",
    ),
    pytest.param(
        lambda: ff.Problem([]),
        ("problem: phases", "at least one Phase", "got none"),
        id="no-phases",
    ),
]


@pytest.mark.parametrize(("declare", "fragments"), MISTAKES)
def test_mistake_is_reported(declare: Callable[[], object], fragments: tuple[str, ...]):
    with pytest.raises(ProblemDefinitionError, match=_pattern(*fragments)):
        declare()


def test_there_are_many_distinct_mistakes():
    # The issue asks for at least 15 distinct mistakes; keep the list from shrinking silently.
    assert len({p.id for p in MISTAKES}) == len(MISTAKES) >= 40


def test_errors_are_value_errors_and_freefloat_errors():
    with pytest.raises(ValueError):
        ff.State("x", bounds=(2.0, 1.0))
    with pytest.raises(ff.FreefloatError):
        ff.State("x", bounds=(2.0, 1.0))
