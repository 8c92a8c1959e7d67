"""Sweep files: grid and random cases, base overrides, ids, and every mistake as ``file:key``.

No NLP is solved here: each case is only validated (by the config parser, as a config file).
"""

from __future__ import annotations

import math
import re
import tomllib

import pytest

from freefloat import ConfigError
from freefloat.sweep import load_sweep
from freefloat.sweep._keys import flatten, parse_key, set_value
from freefloat.sweep._toml import dumps
from freefloat.sweep.spec import MAX_CASES

from .conftest import SEED

GRID = """
base = "{seed}"
[axes]
"task.qf[0]" = ["pi/6", "pi/3"]
"task.weights.base" = [0, 1, 2]
"""


def test_grid_is_the_cartesian_product_in_axis_order(write_sweep):
    sweep = load_sweep(write_sweep(GRID))
    assert sweep.mode == "grid" and len(sweep.cases) == 6
    assert [c.index for c in sweep.cases] == list(range(6))
    assert [c.values for c in sweep.cases[:3]] == [
        {"task.qf[0]": "pi/6", "task.weights.base": w} for w in (0, 1, 2)
    ]
    # Columns hold the resolved numbers; the other joint target stays the base's.
    first = sweep.cases[0]
    assert first.columns == {"task.qf[0]": pytest.approx(math.pi / 6), "task.weights.base": 0.0}
    assert first.config.task["qf"] == pytest.approx([math.pi / 6, 4 * math.pi / 5])
    assert sweep.cases[5].config.task["weights"] == {"time": 0.7, "effort": 0.1, "base": 2.0}
    assert sweep.columns == ("task.qf[0]", "task.weights.base")
    assert sweep.numeric_columns() == ["task.qf[0]", "task.weights.base"]


def test_case_ids_are_stable_distinct_and_ignore_how_a_value_is_written(write_sweep):
    ids = [c.id for c in load_sweep(write_sweep(GRID)).cases]
    assert len(set(ids)) == 6 and all(re.fullmatch(r"[0-9a-f]{12}", i) for i in ids)
    assert [c.id for c in load_sweep(write_sweep(GRID, "again.toml")).cases] == ids
    # "pi/3" and its value are the same inputs: one case, counted as a duplicate.
    sweep = load_sweep(
        write_sweep('base = "{seed}"\n[axes]\n"task.qf[0]" = ["pi/3", 1.0471975511965976]\n')
    )
    assert len(sweep.cases) == 1 and sweep.duplicates == 1


def test_the_paper_case_has_the_id_of_the_paper_config(write_sweep):
    from freefloat.io.config import load_config
    from freefloat.sweep import case_id

    sweep = load_sweep(write_sweep('base = "{seed}"\n[axes]\n"task.weights.base" = [2.0]\n'))
    assert sweep.cases[0].id == case_id(load_config(SEED))


def test_linspace_ranges_and_whole_vector_axes(write_sweep):
    sweep = load_sweep(
        write_sweep(
            'base = "{seed}"\n[axes]\n'
            '"task.weights.base" = {low = 0, high = "2", num = 5}\n'
            '"task.qf" = [[0.5, 2.0], ["pi/4", "pi/2"]]\n'
        )
    )
    assert len(sweep.cases) == 10
    assert [c.columns["task.weights.base"] for c in sweep.cases[::2]] == [0, 0.5, 1, 1.5, 2]
    assert sweep.columns == ("task.weights.base", "task.qf[0]", "task.qf[1]")
    assert sweep.cases[1].columns["task.qf[1]"] == pytest.approx(math.pi / 2)
    log = load_sweep(
        write_sweep(
            'base = "{seed}"\n[axes]\n"method.tolerance" = {low = 1e-4, high = 1e-2, '
            "num = 3, log = true}\n",
            "log.toml",
        )
    )
    assert [c.config.method.tolerance for c in log.cases] == pytest.approx([1e-4, 1e-3, 1e-2])


def test_random_samples_are_reproducible_and_within_their_ranges(write_sweep):
    text = (
        'base = "{seed}"\nmode = "random"\nsamples = 12\nseed = 7\n[axes]\n'
        '"task.weights.base" = {low = 0.5, high = 3}\n"task.weights.time" = [0.5, 0.7]\n'
        '"method.tolerance" = {low = 1e-5, high = 1e-2, log = true}\n'
    )
    one, two = load_sweep(write_sweep(text)), load_sweep(write_sweep(text, "b.toml"))
    assert [c.id for c in one.cases] == [c.id for c in two.cases]
    assert len(one.cases) == 12 and one.samples == 12 and one.seed == 7
    for case in one.cases:
        assert 0.5 <= case.columns["task.weights.base"] <= 3
        assert case.columns["task.weights.time"] in (0.5, 0.7)
        assert 1e-5 <= case.config.method.tolerance <= 1e-2
    other = load_sweep(write_sweep(text.replace("seed = 7", "seed = 8"), "c.toml"))
    assert [c.id for c in other.cases] != [c.id for c in one.cases]


def test_inline_base_overrides_the_base_file(write_sweep):
    sweep = load_sweep(
        write_sweep(
            '[base]\nfile = "{seed}"\n[base.method]\ntolerance = 1e-4\n'
            '[base.task.weights]\ntime = 1.5\n[axes]\n"task.weights.base" = [0, 1]\n'
        )
    )
    config = sweep.cases[0].config
    assert config.method.tolerance == 1e-4 and config.method.refiner == "hp-adaptive"
    assert config.task["weights"] == {"time": 1.5, "effort": 0.1, "base": 0.0}
    assert sweep.base == SEED


def test_an_inline_base_alone_is_a_complete_config(write_sweep):
    sweep = load_sweep(
        write_sweep(
            '[base.robot]\nlibrary = "seed_two_link"\n[base.task]\nq0 = [0, 0]\nqf = [0.5, 0.5]\n'
            '[axes]\n"task.qf[1]" = [0.5, 1.0]\n'
        )
    )
    assert sweep.base is None and [c.config.task["qf"] for c in sweep.cases] == [
        [0.5, 0.5],
        [0.5, 1.0],
    ]


def test_a_relative_base_and_urdf_are_relative_to_the_file_naming_them(tmp_path, write_sweep):
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "arm.toml").write_text(
        '[robot]\nurdf = "arm.urdf"\n[task]\nq0 = [0]\nqf = [1]\n', encoding="utf-8"
    )
    sweep = load_sweep(write_sweep('base = "configs/arm.toml"\n[axes]\n"task.qf[0]" = [1, 2]\n'))
    assert sweep.cases[0].config.robot == {"urdf": str(tmp_path / "configs" / "arm.urdf")}


def test_the_example_sweep_is_a_5_by_5_grid_of_the_paper_targets():
    from pathlib import Path

    example = Path(__file__).resolve().parents[2] / "examples" / "sweep_seed_targets.toml"
    sweep = load_sweep(example)
    assert len(sweep.cases) == 25 and sweep.numeric_columns() == ["task.qf[0]", "task.qf[1]"]
    paper = [c for c in sweep.cases if c.config.task["qf"] == [math.pi / 3, 4 * math.pi / 5]]
    assert len(paper) == 1


MISTAKES = [
    # (sweep file text, expected message pattern)
    ('base = "{seed}"\naxis = {}\n', r"sweep\.toml:axis: unknown key 'axis'\. Did you mean 'axes'"),
    ('[axes]\n"task.qf[0]" = [1]\n', r"sweep\.toml:base: expected a base config"),
    ('base = "nope.toml"\n[axes]\n"task.qf[0]" = [1]\n', r"sweep\.toml:base: .*nope\.toml"),
    ('base = 3\n[axes]\n"task.qf[0]" = [1]\n', r"sweep\.toml:base: expected a path or a table"),
    ('[base]\nfile = 3\n[axes]\n"task.qf[0]" = [1]\n', r"sweep\.toml:base\.file: expected a path"),
    ('base = "{seed}"\n', r"sweep\.toml:axes: expected an \[axes\] table"),
    ('base = "{seed}"\n[axes]\n', r"sweep\.toml:axes: expected an \[axes\] table"),
    (
        'base = "{seed}"\n[axes]\n"task.qff" = [1]\n',
        r'sweep\.toml:axes\."task\.qff"\[0\]: task\.qff: unknown key \'qff\'\. '
        r"Did you mean 'qf'\?",
    ),
    (
        'base = "{seed}"\n[axes]\n"task.weights.bse" = [1]\n',
        r'sweep\.toml:axes\."task\.weights\.bse"\[0\]: task\.weights\.bse: unknown key.*'
        r"Did you mean 'base'",
    ),
    (
        'base = "{seed}"\n[axes]\n"tsk.qf" = [1]\n',
        r'sweep\.toml:axes\."tsk\.qf": expected a dotted config key .*did you mean \'task\.qf\'',
    ),
    ('base = "{seed}"\n[axes]\n"task..qf" = [1]\n', r'sweep\.toml:axes\."task\.\.qf": expected'),
    (
        'base = "{seed}"\n[axes]\n"output.figures" = [true]\n',
        r'sweep\.toml:axes\."output\.figures": expected a dotted config key in robot, task',
    ),
    (
        'base = "{seed}"\n[axes]\n"task.qf[1]" = [1, "pi/"]\n',
        r'sweep\.toml:axes\."task\.qf\[1\]"\[1\]: task\.qf\[1\]',
    ),
    (
        'base = "{seed}"\n[axes]\n"task.qf[2]" = [1]\n',
        r'sweep\.toml:axes\."task\.qf\[2\]": cannot set it in the base config: \'task\.qf\[2\]\' '
        r"is not an entry of the base config's list \(length 2\)",
    ),
    (
        'base = "{seed}"\n[axes]\n"task.qd[0]" = [1]\n',
        r"sweep\.toml:axes\.\"task\.qd\[0\]\": cannot set it.*'task\.qd' is not in the base",
    ),
    ('base = "{seed}"\n[axes]\n"task.tf" = []\n', r'axes\."task\.tf": expected a non-empty list'),
    ('base = "{seed}"\n[axes]\n"task.tf" = 3\n', r'axes\."task\.tf": expected a list of values'),
    (
        'base = "{seed}"\n[axes]\n"task.weights.base" = [1, 2, 1]\n',
        r'axes\."task\.weights\.base": expected distinct values.*repeated 1',
    ),
    (
        'base = "{seed}"\n[axes]\n"task.weights.base" = {low = 0, high = 1}\n',
        r'axes\."task\.weights\.base"\.num: expected the number of grid values',
    ),
    (
        'base = "{seed}"\n[axes]\n"task.weights.base" = {low = 0, hi = 1, num = 2}\n',
        r"axes\.\"task\.weights\.base\"\.hi: unknown key 'hi'\. Did you mean 'high'",
    ),
    (
        'base = "{seed}"\n[axes]\n"task.weights.base" = {low = 2, high = 1, num = 2}\n',
        r'axes\."task\.weights\.base": expected low <= high',
    ),
    (
        'base = "{seed}"\n[axes]\n"task.weights.base" = {low = "x", high = 1, num = 2}\n',
        r'sweep\.toml:axes\."task\.weights\.base"\.low',
    ),
    (
        'base = "{seed}"\n[axes]\n"method.tolerance" = {low = 0, high = 1, num = 2, log = true}\n',
        r'axes\."method\.tolerance"\.low: expected a positive number with log = true',
    ),
    (
        'base = "{seed}"\nmode = "grd"\n[axes]\n"task.tf" = [1]\n',
        r"sweep\.toml:mode: unknown value 'grd'.*Did you mean 'grid'",
    ),
    (
        'base = "{seed}"\nsamples = 3\n[axes]\n"task.tf" = [1]\n',
        r'sweep\.toml:samples: only for mode = "random"',
    ),
    (
        'base = "{seed}"\nmode = "random"\n[axes]\n"task.tf" = [1]\n',
        r"sweep\.toml:samples: expected the number of random cases.*got <missing>",
    ),
    (
        'base = "{seed}"\nmode = "random"\nsamples = 2\nseed = -1\n[axes]\n"task.tf" = [1]\n',
        r"sweep\.toml:seed: expected a non-negative integer",
    ),
    (
        'base = "{seed}"\nmode = "random"\nsamples = 2\n[axes]\n'
        '"task.weights.base" = {low = 0, high = 1, num = 3}\n',
        r"axes\.\"task\.weights\.base\"\.num: unknown key 'num'",
    ),
    (
        'base = "{seed}"\n[axes]\n"task.tf" = [1]\n[output]\nfigure = true\n',
        r"sweep\.toml:output\.figure: unknown key 'figure'\. Did you mean 'figures'",
    ),
    (
        'base = "{seed}"\n[axes]\n"task.tf" = [1]\n[output]\nfigures = "yes"\n',
        r"sweep\.toml:output\.figures: expected true or false",
    ),
    (
        '[base]\nfile = "{seed}"\n[base.output]\nfigures = true\n[axes]\n"task.tf" = [1]\n',
        r"sweep\.toml:base\.output: a sweep's output is its own \[output\] table",
    ),
    (
        '[base]\nfile = "{seed}"\n[base.method]\ntolerance = 2\n[axes]\n"task.tf" = [1]\n',
        r"sweep\.toml:base\.method\.tolerance: expected a number in \(0, 1\)",
    ),
    (
        'base = "{seed}"\n[axes]\n"method.refiner" = ["hp-adaptive", "hp-adaptiv"]\n',
        r'sweep\.toml:axes\."method\.refiner"\[1\]: method\.refiner: unknown value '
        r"'hp-adaptiv'.*Did you mean 'hp-adaptive'",
    ),
    (
        'base = "{seed}"\n[axes]\n"task.tf" = [1]\n"task.q0" = ["a"]\n',
        r'sweep\.toml:axes\."task\.q0"\[0\]: task\.q0',
    ),
    ("not toml [", r"sweep\.toml: not valid TOML"),
]


@pytest.mark.parametrize(("text", "pattern"), MISTAKES, ids=[str(i) for i in range(len(MISTAKES))])
def test_every_mistake_names_the_sweep_file_and_key(write_sweep, text, pattern):
    with pytest.raises(ConfigError, match=pattern):
        load_sweep(write_sweep(text))


def test_a_mistake_in_the_base_file_names_the_base_file(tmp_path, write_sweep):
    broken = tmp_path / "broken.toml"
    broken.write_text(SEED.read_text().replace("[task.weights]", "[task.weight]"))
    with pytest.raises(ConfigError, match=r"broken\.toml:task\.weight: unknown key 'weight'"):
        load_sweep(write_sweep('base = "broken.toml"\n[axes]\n"task.tf" = [5]\n'))
    (tmp_path / "bad.toml").write_text("[robot\n")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        load_sweep(write_sweep('base = "bad.toml"\n[axes]\n"task.tf" = [5]\n'))


def test_too_many_cases_are_refused_before_any_is_built(write_sweep):
    n = math.isqrt(MAX_CASES) + 1
    values = ", ".join(str(i) for i in range(n))
    text = f'base = "{{seed}}"\n[axes]\n"task.tf" = [{values}]\n"ipopt.max_iter" = [{values}]\n'
    with pytest.raises(ConfigError, match=r"sweep\.toml:axes: expected at most 100000 cases"):
        load_sweep(write_sweep(text))


def test_missing_sweep_file():
    with pytest.raises(ConfigError, match=r"nowhere\.toml: no such file"):
        load_sweep("nowhere.toml")


# -- helpers ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "data",
    [
        {"a": 1, "b": -2.5e-12, "c": "pi/3", "d": True, "e": [1, [2.0, "x"]], "f": math.inf},
        {"robot": {"planar": {"masses": [1.0, 2.0], "name": 'quote " and \\ and é\n'}}},
        {"t": {"weights": {"base": 0.0}, "qf": [1, 2]}, "ipopt": {"max_iter": 5}},
        {"k": [{"x": 1, "y": [1, 2]}], "dotted.key": 1, "empty": {}},
    ],
)
def test_toml_writer_round_trips(data):
    assert tomllib.loads(dumps(data)) == data


def test_toml_writer_refuses_none():
    with pytest.raises(TypeError, match="TOML cannot hold NoneType"):
        dumps({"a": None})


def test_keys_parse_set_and_flatten():
    assert parse_key("task.qf[0]") is not None and parse_key("task.qf[x]") is None
    steps = parse_key("a.b[1].c")
    assert steps is not None
    data = {"a": {"b": [{}, {"c": 1}]}}
    assert set_value(data, steps, 5) is None and data == {"a": {"b": [{}, {"c": 5}]}}
    steps = parse_key("a.new.leaf")
    assert steps is not None and set_value(data, steps, 1) is None
    assert data["a"]["new"] == {"leaf": 1}
    assert flatten("x", [[1, 2], {"y": 3}]) == {"x[0][0]": 1, "x[0][1]": 2, "x[1].y": 3}


def test_relative_arm_urdfs_are_relative_to_the_file_naming_them(tmp_path, write_sweep):
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "arms.toml").write_text(
        "[robot.bus]\nmass = 500.0\nsize = [1.0, 1.0, 1.0]\n"
        '[[robot.arms]]\nurdf = "left.urdf"\n[[robot.arms]]\nurdf = "../right.urdf"\n'
        "[task]\nq0 = [0]\nqf = [1]\n",
        encoding="utf-8",
    )
    sweep = load_sweep(write_sweep('base = "configs/arms.toml"\n[axes]\n"task.qf[0]" = [1, 2]\n'))
    arms = sweep.cases[0].config.robot["arms"]
    assert [a["urdf"] for a in arms] == [
        str(tmp_path / "configs" / "left.urdf"),
        str(tmp_path / "configs" / ".." / "right.urdf"),
    ]
