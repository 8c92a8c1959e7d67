"""Config files: the paper's example read exactly, and one test per kind of user mistake.

Every mistake must raise :class:`ConfigError` whose message names ``file:key``, says what was
expected and what was given, and how to fix it (or the nearest valid name).
"""

from __future__ import annotations

import builtins
import math
import os
from pathlib import Path

import pytest

from freefloat._core.errors import ConfigError
from freefloat.io.build import build_robot, build_setup, build_task
from freefloat.io.config import METHODS, Config, load_config, parse_config

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"

BASE = """\
[robot]
library = "seed_two_link"

[task]
q0 = [0.1, 0.2]
qf = [0.5, 0.6]
rate_bounds = [-1, 1]
torque_bounds = [[-10, -8], [10, 8]]
tf = [0.1, 100]

[task.weights]
time = 0.7
effort = 0.1
base = 2.0
"""


def _replace(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new)


def _build(path: Path) -> Config:
    """Everything a solve does before IPOPT runs: read, validate, build robot, task and setup."""
    config = load_config(path)
    build_task(config, build_robot(config))
    build_setup(config)
    return config


# (id, config text, key named after "file:", further fragments of the message)
MISTAKES = [
    (
        "unknown-section",
        BASE + "[solver]\nname = 'ipopt'\n",
        "solver",
        ["unknown key 'solver'", "Allowed here: robot, task, method, ipopt, output"],
    ),
    (
        "unknown-key-close-match",
        _replace("qf =", "qff ="),
        "task.qff",
        ["unknown key 'qff'", "Did you mean 'qf'?"],
    ),
    (
        "unknown-weight-key",
        _replace("effort = 0.1", "efort = 0.1"),
        "task.weights.efort",
        ["Did you mean 'effort'?"],
    ),
    (
        "unknown-refiner",
        BASE + "[method]\nrefiner = 'hp-adaptiv'\n",
        "method.refiner",
        ["unknown value 'hp-adaptiv'", "expected one of", "Did you mean 'hp-adaptive'?"],
    ),
    (
        "unknown-scheme",
        BASE + "[method]\nscheme = 'radu'\n",
        "method.scheme",
        ["unknown value 'radu'", "['gauss', 'radau']", "Did you mean 'radau'?"],
    ),
    (
        "unknown-refiner-option",
        BASE + "[method]\nrefiner = 'hp-adaptive'\n[method.options]\nr_mx = 3\n",
        "method",
        ["r_mx", "did you mean 'r_max'?"],
    ),
    (
        "string-for-bool",
        BASE + "[method]\nwarm_start = 'yes'\n",
        "method.warm_start",
        ["expected true or false", "got 'yes'", "Fix: write true or false (no quotes)"],
    ),
    (
        "list-for-tolerance",
        BASE + "[method]\ntolerance = [1e-3]\n",
        "method.tolerance",
        ["expected a number", "got [0.001]", "Fix:"],
    ),
    (
        "bool-for-number",
        _replace("time = 0.7", "time = true"),
        "task.weights.time",
        ["expected a number", "got True", "Fix:"],
    ),
    (
        "jit-yes",
        BASE + "[method]\njit = 'yes'\n",
        "method.jit",
        ['expected true, false or "auto"', "got 'yes'", 'Fix: e.g. jit = "auto"'],
    ),
    (
        "threads-zero",
        BASE + "[method]\nthreads = 0\n",
        "method.threads",
        ["expected an integer in [1, 256]", "got 0"],
    ),
    (
        "threads-word",
        BASE + "[method]\nthreads = 'many'\n",
        "method.threads",
        ['expected an integer from 1 to 256 or "auto"', "got 'many'", 'threads = "auto"'],
    ),
    (
        "bounds-between-nodes-unknown",
        BASE + "[method]\nbounds_between_nodes = 'always'\n",
        "method.bounds_between_nodes",
        ["'always'", "check", "impose"],
    ),
    (
        "derivatives-unknown",
        BASE + "[method]\nderivatives = 'exact'\n",
        "method.derivatives",
        ["'exact'", "nodes", "graph"],
    ),
    (
        "tolerance-above-one",
        BASE + "[method]\ntolerance = 2\n",
        "method.tolerance",
        ["expected a number in (0, 1)", "got 2", "Fix: e.g. 1e-3"],
    ),
    (
        "tolerance-negative",
        BASE + "[method]\ntolerance = -1e-3\n",
        "method.tolerance",
        ["expected a positive number", "got -0.001"],
    ),
    (
        "float-for-integer",
        BASE + "[method.initial_mesh]\ndegree = 10.5\n",
        "method.initial_mesh.degree",
        ["expected an integer in [1, 400]", "got 10.5"],
    ),
    (
        "missing-robot",
        _replace('[robot]\nlibrary = "seed_two_link"\n', ""),
        "robot",
        ["missing section [robot]", 'Fix: add it (e.g. library = "seed_two_link")'],
    ),
    (
        "missing-task",
        '[robot]\nlibrary = "seed_two_link"\n',
        "task",
        ["missing section [task]", "Fix: add it"],
    ),
    (
        "missing-q0",
        _replace("q0 = [0.1, 0.2]\n", ""),
        "task.q0",
        ["expected the initial joint positions", "got <missing>", "add q0 = [...]"],
    ),
    (
        "missing-target",
        _replace("qf = [0.5, 0.6]\n", ""),
        "task.qf",
        ["a joint target qf or a [task.end_effector] table", "<neither>"],
    ),
    (
        "two-robot-sources",
        _replace('library = "seed_two_link"', 'library = "seed_two_link"\nurdf = "arm.urdf"'),
        "robot",
        ["exactly one of library, urdf or [robot.planar]", "got <library, urdf>", "Fix:"],
    ),
    (
        "q0-wrong-length",
        _replace("q0 = [0.1, 0.2]", "q0 = [0.1, 0.2, 0.3]"),
        "task",
        ["q0: expected 2 values", "joint1", "got shape (3,)", "Fix: give one number per joint"],
    ),
    (
        "bound-lower-above-upper",
        _replace("rate_bounds = [-1, 1]", "rate_bounds = [1, -1]"),
        "task",
        ["rate_bounds of joint 'joint1'", "expected lower <= upper", "(1.0, -1.0)", "swap"],
    ),
    (
        "bound-missing-side",
        _replace("rate_bounds = [-1, 1]", "rate_bounds = {lower = -1}"),
        "task.rate_bounds",
        ["expected both lower and upper", "Fix: give both"],
    ),
    (
        "target-outside-bounds",
        _replace("q0 = [0.1, 0.2]", "q0 = [4.0, 0.2]"),
        "task",
        ["q0 of joint 'joint1'", "within its bounds", "got 4.0", "widen the bounds"],
    ),
    (
        "unknown-robot",
        _replace('"seed_two_link"', '"seed_two_lnk"'),
        "robot.library",
        ["unknown robot 'seed_two_lnk'", "Did you mean 'seed_two_link'?", "freefloat robots"],
    ),
    (
        "unknown-frame",
        _replace("qf = [0.5, 0.6]\n", "")
        + "[task.end_effector]\nframe = 'hand'\nposition = [1.0, 0.5]\n",
        "task",
        ["expected the name of a body or frame", "'end_effector'", "got 'hand'"],
    ),
    (
        "end-effector-position-size",
        _replace("qf = [0.5, 0.6]\n", "")
        + "[task.end_effector]\nframe = 'end_effector'\nposition = [1.0, 0.5, 0.0]\n",
        "task",
        ["end_effector.position: expected 2 coordinates", "got shape (3,)", "give x, y"],
    ),
    (
        "all-weights-zero",
        _replace("time = 0.7\neffort = 0.1\nbase = 2.0\n", ""),
        "task",
        ["at least one positive weight", "got all zero", "Fix:"],
    ),
    (
        "final-time-bounds-reversed",
        _replace("tf = [0.1, 100]", "tf = [100, 0.1]"),
        "task",
        ["tf: expected lower <= upper", "swap"],
    ),
    (
        "ipopt-unknown-option",
        BASE + "[ipopt]\nmax_itr = 10\n",
        "ipopt.max_itr",
        ["expected an IPOPT option name", "'max_itr'", "Fix: did you mean 'max_iter'?"],
    ),
    (
        "ipopt-wrong-value-type",
        BASE + "[ipopt]\nmax_iter = 'many'\n",
        "ipopt.max_iter",
        ["expected a number (integer)", "got 'many'", "Fix:"],
    ),
    (
        "ipopt-table-value",
        BASE + "[ipopt]\nmax_iter = [1]\n",
        "ipopt.max_iter",
        ["expected a number (integer)", "got [1]"],
    ),
    (
        "invalid-toml",
        BASE + "[task\n",
        None,
        ["not valid TOML", "Fix: correct the syntax"],
    ),
    (
        "expression-calls-code",
        _replace("q0 = [0.1, 0.2]", "q0 = [\"__import__('os').system('true')\", 0.2]"),
        "task.q0[0]",
        ["expected an arithmetic expression", "not allowed", "Fix: use numbers"],
    ),
    (
        "expression-attribute",
        _replace("q0 = [0.1, 0.2]", 'q0 = ["().__class__", 0.2]'),
        "task.q0[0]",
        ["'().__class__'", "not allowed"],
    ),
    (
        "expression-huge-power",
        _replace("q0 = [0.1, 0.2]", 'q0 = ["9**9**9", 0.2]'),
        "task.q0[0]",
        ["power too large", "Fix: write the number directly"],
    ),
    (
        "expression-too-long",
        _replace("q0 = [0.1, 0.2]", 'q0 = ["' + "1+" * 499 + '1", 0.2]'),
        "task.q0[0]",
        ["at most 200 characters", "got 999"],
    ),
    (
        "expression-nan",
        _replace("q0 = [0.1, 0.2]", 'q0 = ["inf - inf", 0.2]'),
        "task.q0[0]",
        ["got nan", "Fix:"],
    ),
]


@pytest.mark.parametrize(
    ("text", "key", "fragments"),
    [case[1:] for case in MISTAKES],
    ids=[case[0] for case in MISTAKES],
)
def test_mistake_is_a_config_error_naming_file_and_key(tmp_path, text, key, fragments):
    path = tmp_path / "cfg.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError) as caught:
        _build(path)
    message = str(caught.value)
    where = f"{path}:{key}: " if key is not None else f"{path}: "
    assert message.startswith(where), message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    # Our messages never nest another "file:key" inside themselves.
    assert message.count(str(path)) == 1, message


def test_at_least_twelve_distinct_mistakes_are_covered():
    assert len({case[0] for case in MISTAKES}) >= 12


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(ConfigError, match=r"no such file\. Fix: check the path") as caught:
        load_config(missing)
    assert str(caught.value).startswith(f"{missing}:")


def test_file_that_is_not_utf8(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes(b"[robot]\nlibrary = '\xe9'\n")
    with pytest.raises(ConfigError, match="cannot be read"):
        load_config(path)


def test_expressions_in_a_config_execute_nothing(tmp_path, monkeypatch):
    """Code in a config is refused, and neither eval, exec nor os.system is ever called."""
    calls: list[str] = []

    def forbidden(name):
        def record(*args, **kwargs):
            calls.append(name)
            raise AssertionError(f"{name} called")

        return record

    monkeypatch.setattr(builtins, "eval", forbidden("eval"))
    monkeypatch.setattr(builtins, "exec", forbidden("exec"))
    monkeypatch.setattr(os, "system", forbidden("os.system"))
    marker = tmp_path / "pwned"
    attacks = [
        f"__import__('os').system('touch {marker}')",
        "().__class__.__bases__[0].__subclasses__()",
        "open('/etc/passwd').read()",
        "[x for x in (1,)]",
        "lambda: 1",
        "9**9**9",
        "1" * 1000,
    ]
    for attack in attacks:
        text = _replace("q0 = [0.1, 0.2]", "q0 = [" + _toml_string(attack) + ", 0.2]")
        with pytest.raises(ConfigError, match=r"task\.q0\[0\]"):
            parse_config(text, tmp_path / "cfg.toml")
    assert calls == []
    assert not marker.exists()


def _toml_string(text: str) -> str:
    """A TOML literal string (no escapes) holding ``text``."""
    assert "'" not in text or '"' not in text
    return f'"{text}"' if '"' not in text else f"'{text}'"


# -- valid configs -----------------------------------------------------------------------------


def test_seed_example_states_the_papers_experiment():
    """examples/seed_two_link.toml: Table 2, the torque limits, alpha beta gamma, P, S, eps."""
    config = load_config(EXAMPLE)
    task = config.task
    assert config.robot == {"library": "seed_two_link"}
    assert task["q0"] == [math.pi / 14, math.pi / 19]
    assert task["qf"] == [math.pi / 3, 4 * math.pi / 5]
    assert task["qd0"] == task["qdf"] == [0.0, 0.0]
    assert task["joint_bounds"] == [[-math.pi, -math.pi], [math.pi, math.pi]]
    assert task["rate_bounds"] == [-1.0, 1.0]
    assert task["torque_bounds"] == [[-10.0, -8.0], [10.0, 8.0]]
    assert task["weights"] == {"time": 0.7, "effort": 0.1, "base": 2.0}
    method = config.method
    assert (method.scheme, method.refiner, method.tolerance) == ("radau", "hp-adaptive", 1e-3)
    assert (method.intervals, method.degree) == (1, 10)


def test_defaults_and_resolved_config_are_plain_data(tmp_path):
    config = parse_config(BASE, tmp_path / "cfg.toml")
    assert config.method.scheme == "radau"
    assert config.ipopt == {}
    assert config.output == {"directory": None, "figures": True, "animation": True}
    resolved = config.resolved()
    assert set(resolved) == {"file", "robot", "task", "method", "ipopt", "output"}
    assert resolved["method"]["initial_mesh"] == {"intervals": 1, "degree": 10}
    assert "intervals" not in resolved["method"]


def test_bounds_as_table_and_scalar_or_per_joint_values(tmp_path):
    text = _replace(
        "rate_bounds = [-1, 1]", 'rate_bounds = {lower = "-pi/4", upper = [0.5, "pi/4"]}'
    )
    config = parse_config(text, tmp_path / "cfg.toml")
    assert config.task["rate_bounds"] == [-math.pi / 4, [0.5, math.pi / 4]]
    task = build_task(config, build_robot(config))
    phase = task.phase()
    assert phase.states[2].bounds == (-math.pi / 4, 0.5)
    assert phase.states[3].bounds == (-math.pi / 4, math.pi / 4)


def test_fixed_final_time_and_planar_robot_table(tmp_path):
    text = _replace('library = "seed_two_link"', "").replace("tf = [0.1, 100]", "tf = 8")
    text = text.replace(
        "[robot]\n",
        "[robot.planar]\nmasses = [40, 4, 3]\ninertias = [6.67, 3.33, 2.5]\n"
        "a = [0.5, 0.5, 0.5]\nb = [0.5, 0.5, 0.5]\nname = 'mine'\n",
    )
    config = parse_config(text, tmp_path / "cfg.toml")
    robot = build_robot(config)
    assert robot.name == "mine" and robot.planar and robot.n_joints == 2
    assert config.task["tf"] == 8.0
    phase = build_task(config, robot).phase()
    assert phase.tf == (8.0, 8.0)


def test_relative_urdf_path_is_relative_to_the_config_file(tmp_path):
    folder = tmp_path / "configs"
    folder.mkdir()
    text = _replace('library = "seed_two_link"', 'urdf = "robots/arm.urdf"')
    config = parse_config(text, folder / "cfg.toml")
    assert config.robot == {"urdf": str(folder / "robots" / "arm.urdf")}


@pytest.mark.parametrize("name", sorted(METHODS))
def test_with_method_applies_scheme_and_refiner(tmp_path, name):
    config = parse_config(BASE, tmp_path / "cfg.toml").with_method(name, 1e-5)
    assert config.method.scheme == METHODS[name]["scheme"]
    assert config.method.refiner == METHODS[name]["refiner"]
    assert config.method.tolerance == 1e-5
    build_setup(config)  # every named method is buildable


def test_with_method_errors(tmp_path):
    config = parse_config(BASE, tmp_path / "cfg.toml")
    with pytest.raises(ConfigError, match=r"--method: unknown value 'hp-rada'.*'hp-radau'"):
        config.with_method("hp-rada")
    for bad in (0.0, 1.5, math.nan):
        with pytest.raises(ConfigError, match=r"--tol: expected a number in \(0, 1\)"):
            config.with_method(tolerance=bad)


def test_refiner_options_keep_integers_and_tables(tmp_path):
    """``max_degree = 12`` reaches the refiner as an int; an estimate may be a table."""
    text = BASE + (
        "[method]\nrefiner = 'hp-adaptive'\n[method.options]\nmax_degree = 12\nr_max = 2.5\n"
        "[method.options.estimate]\nname = 'integration-error'\nextra_points = 2\n"
    )
    config = parse_config(text, tmp_path / "cfg.toml")
    options = config.method.options
    assert options["max_degree"] == 12 and isinstance(options["max_degree"], int)
    assert options["estimate"] == {"name": "integration-error", "extra_points": 2}
    refiner = build_setup(config).refiner
    assert (refiner.max_degree, refiner.r_max) == (12, 2.5)  # type: ignore[attr-defined]
    assert type(refiner.estimate).__name__ == "IntegrationError"  # type: ignore[attr-defined]
    assert refiner.estimate.extra_points == 2  # type: ignore[attr-defined]


def test_with_method_keeps_only_the_options_the_new_refiner_has(tmp_path):
    """``freefloat compare`` runs every method from one config: r_max means nothing to p-only."""
    text = BASE + (
        "[method]\nrefiner = 'hp-adaptive'\n[method.options]\nr_max = 2.0\nmax_degree = 14\n"
    )
    config = parse_config(text, tmp_path / "cfg.toml")
    assert config.with_method("hp-radau").method.options == {"r_max": 2.0, "max_degree": 14}
    gpm = config.with_method("gpm")
    assert gpm.method.options == {"max_degree": 14}
    assert build_setup(gpm).refiner.max_degree == 14  # type: ignore[attr-defined]
    assert build_setup(config.with_method("ph-radau")).refiner.max_degree == 14  # type: ignore[attr-defined]


def test_derivative_keys_reach_the_solver(tmp_path):
    import freefloat as ff
    from freefloat.io.build import build_setup

    path = tmp_path / "c.toml"
    path.write_text(BASE + "[method]\nderivatives = 'graph'\njit = false\nthreads = 2\n")
    setup = build_setup(load_config(path))
    assert setup.derivatives == ff.Derivatives(method="graph", jit=False, threads=2)
    path.write_text(BASE)
    assert build_setup(load_config(path)).derivatives == ff.Derivatives(jit="auto", threads="auto")


def test_bounds_between_nodes_reach_the_setup(tmp_path):
    from freefloat.io.build import build_setup

    path = tmp_path / "c.toml"
    path.write_text(BASE)
    assert build_setup(load_config(path)).bounds_between_nodes == "check"
    path.write_text(BASE + "[method]\nbounds_between_nodes = 'impose'\n")
    assert build_setup(load_config(path)).bounds_between_nodes == "impose"


@pytest.mark.parametrize(
    ("value", "fragments"),
    [
        ("'min_jerk'", ["unknown value 'min_jerk'", "['linear', 'min-jerk']", "'min-jerk'?"]),
        ("'lin'", ["unknown value 'lin'", "Did you mean 'linear'?"]),
        ("3", ["expected a string", "got 3"]),
        ("true", ["expected a string", "got True"]),
    ],
)
def test_task_guess_mistakes(tmp_path, value, fragments):
    path = tmp_path / "cfg.toml"
    path.write_text(_replace("tf = [0.1, 100]", f"tf = [0.1, 100]\nguess = {value}"))
    with pytest.raises(ConfigError) as caught:
        _build(path)
    message = str(caught.value)
    assert message.startswith(f"{path}:task.guess: "), message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


@pytest.mark.parametrize("kind", ["min-jerk", "linear"])
def test_task_guess_reaches_the_task(tmp_path, kind):
    path = tmp_path / "cfg.toml"
    path.write_text(_replace("tf = [0.1, 100]", f"tf = [0.1, 100]\nguess = '{kind}'"))
    config = load_config(path)
    assert config.task["guess"] == kind
    assert build_task(config, build_robot(config)).guess == kind
    path.write_text(BASE)
    default = load_config(path)
    assert "guess" not in default.task
    assert build_task(default, build_robot(default)).guess == "linear"
