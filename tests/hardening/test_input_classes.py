"""Classes of bad input, each tried in many variants: our exception naming the input, or the
correct result, never a raw Python exception or a misleading message.

1. numbers a float cannot hold (integers of 400 digits, ``1e400``) and ``inf`` where only a
   finite number makes sense, in configs and sweep ranges;
2. arrays and tables nested hundreds or thousands of levels deep (RecursionError);
3. byte-order marks and other encodings of config, sweep and base files;
4. multi-megabyte values, which error messages must show as a bounded excerpt;
5. the sweep's TOML writer on arbitrary text (astral characters, control characters);
6. ``--scheduler`` addresses that are not ``tcp://HOST:PORT``;
7. URDF files in latin-1, UTF-16/32, with a byte-order mark;
8. joint, robot and method names holding mathtext specials, drawn into figures;
9. OS errors other than a full disk, and standard output closed early;
10. wrongly typed arguments to the public Python API.
"""

from __future__ import annotations

import errno
import functools
import math
import os
import shutil
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import freefloat as ff
import freefloat.cli
import freefloat.io.atomic
from freefloat import robots
from freefloat._core.errors import (
    ConfigError,
    FreefloatError,
    ModelError,
    ProblemDefinitionError,
    describe,
    excerpt,
)
from freefloat.cli import EXIT_USAGE, main
from freefloat.io.atomic import write_text
from freefloat.io.config import load_config, parse_config
from freefloat.models import planar_chain
from freefloat.planning import EndEffectorTarget, PointToPoint, Weights
from freefloat.sweep._toml import dumps
from freefloat.sweep.runner import run_sweep, scheduler_address
from freefloat.sweep.spec import load_sweep, parse_sweep

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"
BIG = "1" + "0" * 400  # an integer TOML reads and float() cannot convert (OverflowError)
HUGE = "x" * 300_000  # parsed by tomllib in every case: large enough to show, quick to read
MB5 = "x" * 5_000_000


def _config(task: str = "", tail: str = "", q0: str = "[0.1, 0.2]", qf: str = "[0.5, 0.6]") -> str:
    """A seed_two_link config; ``task`` lines go into [task], ``tail`` after it."""
    qf_line = f"qf = {qf}\n" if qf else ""
    return (
        '[robot]\nlibrary = "seed_two_link"\n'
        f"[task]\nq0 = {q0}\n{qf_line}{task}\n[task.weights]\ntime = 1\n{tail}"
    )


def _config_error(text: str, path: str = "c.toml") -> str:
    with pytest.raises(ConfigError) as info:
        parse_config(text, path)
    return str(info.value)


def _sweep_error(text: str, path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        parse_sweep(text, path)
    return str(info.value)


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# -- 1. numbers a float cannot hold; inf where a finite number is required -------------------

EE = "[task.end_effector]\nframe = 'end_effector'\n"
PLANAR = (
    "[robot.planar]\nmasses = [{m}, 4, 3]\ninertias = [6.7, 0.3, 0.25]\na = [0.5, 0.5, 0.5]\n"
    "b = [0.5, 0.5, 0.5]\n[task]\nq0 = [0.1, 0.2]\nqf = [0.5, 0.6]\n"
)
NUMBERS = [
    # (id, config text, the key the message must name)
    ("tf-400-digits", _config(f"tf = {BIG}"), "task.tf"),
    ("tf-inf", _config("tf = inf"), "task.tf"),
    ("tf-1e400", _config("tf = 1e400"), "task.tf"),
    ("tf-bounds-inf-inf", _config("tf = [inf, inf]"), "task.tf.lower"),
    ("q0-400-digits", _config(q0=f"[{BIG}, 0]"), "task.q0[0]"),
    ("q0-negative-400-digits", _config(q0=f"[0, -{BIG}]"), "task.q0[1]"),
    ("q0-inf", _config(q0="[inf, 0]"), "task.q0[0]"),
    ("q0-inf-expression", _config(q0='["inf", 0]'), "task.q0[0]"),
    ("q0-overflowing-expression", _config(q0='["1e308*10", 0]'), "task.q0[0]"),
    ("qf-minus-inf", _config(qf="[-inf, 0]"), "task.qf[0]"),
    ("qd0-inf", _config("qd0 = [0, inf]"), "task.qd0[1]"),
    ("qdf-400-digits", _config(f"qdf = [{BIG}, 0]"), "task.qdf[0]"),
    ("t0-minus-inf", _config("t0 = -inf"), "task.t0"),
    ("t0-400-digits", _config(f"t0 = {BIG}"), "task.t0"),
    ("base-attitude-inf", _config("base_attitude0 = [inf]"), "task.base_attitude0[0]"),
    ("final-attitude-inf", _config("base_attitude_final = inf"), "task.base_attitude_final"),
    ("max-base-rotation-inf", _config("max_base_rotation = inf"), "task.max_base_rotation"),
    ("weight-inf", _config(tail="").replace("time = 1", "time = inf"), "task.weights.time"),
    ("weight-400-digits", _config().replace("time = 1", f"time = {BIG}"), "task.weights.time"),
    ("joint-lower-plus-inf", _config("joint_bounds = [inf, inf]"), "task.joint_bounds.lower"),
    (
        "joint-upper-minus-inf",
        _config("joint_bounds = [[-1, -1], [1, -inf]]"),
        "task.joint_bounds.upper[1]",
    ),
    ("rate-bound-400-digits", _config(f"rate_bounds = [-{BIG}, 1]"), "task.rate_bounds.lower"),
    (
        "torque-table-400-digits",
        _config(f"torque_bounds = {{lower = -1, upper = {BIG}}}"),
        "task.torque_bounds.upper",
    ),
    (
        "ee-position-inf",
        _config(qf="", tail=EE + "position = [inf, 0]\n"),
        "task.end_effector.position[0]",
    ),
    (
        "ee-orientation-400-digits",
        _config(tail=EE + f"position = [1, 0]\norientation = {BIG}\n"),
        "task.end_effector.orientation",
    ),
    ("planar-mass-400-digits", PLANAR.format(m=BIG), "robot.planar.masses[0]"),
    ("planar-mass-inf", PLANAR.format(m="inf"), "robot.planar.masses[0]"),
    ("tolerance-400-digits", _config(tail=f"[method]\ntolerance = {BIG}\n"), "method.tolerance"),
    (
        "wall-time-400-digits",
        _config(tail=f"[method]\nmax_wall_time = {BIG}\n"),
        "method.max_wall_time",
    ),
    (
        "option-400-digits",
        _config(tail=f"[method.options]\nr_max = {BIG}\n"),
        "method.options.r_max",
    ),
    (
        "option-table-400-digits",
        _config(tail=f"[method.options]\nestimate = {{name = 'x', n = -{BIG}}}\n"),
        "method.options.estimate.n",
    ),
]


@pytest.mark.parametrize(("text", "key"), [c[1:] for c in NUMBERS], ids=[c[0] for c in NUMBERS])
def test_numbers_out_of_range_are_config_errors_naming_the_key(text, key):
    """Was: OverflowError tracebacks (integers), or inf accepted and reported later as
    "guess: time: expected finite numbers" or "q0 outside its bounds", naming no key."""
    message = _config_error(text)
    assert f"c.toml:{key}" in message and "expected" in message and "Fix:" in message
    assert len(message) < 600  # a 400-digit integer is shown as an excerpt


def test_open_bounds_stay_allowed_but_a_bound_on_the_wrong_side_of_inf_is_named():
    config = parse_config(
        _config(
            "rate_bounds = [-inf, inf]\ntf = [0.1, inf]",
            tail="[method]\nmax_wall_time = inf\n",
        ),
        "c.toml",
    )
    assert config.task["rate_bounds"] == [-math.inf, math.inf]
    assert config.task["tf"] == [0.1, math.inf] and config.method.max_wall_time == math.inf
    # was accepted, then "q0 of joint 'joint1': expected a value within its bounds [inf, -inf]"
    message = _config_error(_config("joint_bounds = [inf, -inf]"))
    assert message.startswith("c.toml:task.joint_bounds.lower: expected a lower bound below +inf")


@pytest.mark.parametrize(
    "axis",
    [
        '{low = 0, high = "inf", num = 3}',
        '{low = "-inf", high = 0, num = 3}',
        "{low = 0, high = 1e400, num = 2}",
        f"{{low = 0, high = {BIG}, num = 2}}",
        '{low = 1, high = "inf", num = 3, log = true}',
    ],
)
def test_a_sweep_range_to_inf_names_the_range(tmp_path, axis):
    """Was: "inf" as an expression accepted, giving NaN or inf grid values; 400 digits an
    OverflowError."""
    text = f'base = "{EXAMPLE.as_posix()}"\n[axes]\n"task.qf[0]" = {axis}\n'
    message = _sweep_error(text, tmp_path / "s.toml")
    assert 'axes."task.qf[0]".' in message and "expected a finite number" in message


def test_a_random_sweep_range_to_inf_names_the_range(tmp_path):
    text = (
        f'base = "{EXAMPLE.as_posix()}"\nmode = "random"\nsamples = 2\n'
        '[axes]\n"task.qf[0]" = {low = "-inf", high = "inf"}\n'
    )
    assert 'axes."task.qf[0]".low' in _sweep_error(text, tmp_path / "s.toml")


# -- 2. nesting deeper than the readers (or tomllib) can follow ------------------------------


def _deep_inline(depth: int) -> str:
    return "{b = " * depth + "1" + "}" * depth


CONFIG_NESTING = [
    ("q0-1000-arrays", _config(q0="[" * 1000 + "]" * 1000), "c.toml"),
    ("q0-1200-dotted", _config(q0="{" + "a." * 1200 + "b = 1}"), "c.toml:task.q0.a"),
    (
        "planar-masses-1200-dotted",
        PLANAR.replace("masses = [{m}, 4, 3]", "masses" + ".a" * 1200 + " = 1"),
        "c.toml:robot.planar.masses.a",
    ),
    (
        "options-1000-inline",
        _config(tail=f"[method.options]\na = {_deep_inline(1000)}\n"),
        "c.toml",
    ),
    (
        "options-60-inline",
        _config(tail=f"[method.options]\na = {_deep_inline(60)}\n"),
        "options.a.b",
    ),
    (
        "options-1200-dotted",
        _config(tail="[method.options]\n" + "a." * 1200 + "b = 1\n"),
        "c.toml:method.options.a.a",
    ),
    ("tf-1200-dotted", _config("tf.lower" + ".a" * 1200 + " = 1"), "c.toml:task.tf.lower.a"),
    ("table-header-1200-deep", _config(tail="[" + "a." * 1200 + "b]\n"), "c.toml:a.a"),
    ("integer-5000-digits", _config("tf = " + "1" * 5000), "c.toml"),
    ("hex-5000-digits", _config("tf = 0x" + "f" * 5000), "c.toml"),
]


@pytest.mark.parametrize(
    ("text", "where"), [c[1:] for c in CONFIG_NESTING], ids=[c[0] for c in CONFIG_NESTING]
)
def test_deep_nesting_in_a_config_is_a_config_error(text, where):
    """Was: RecursionError (tomllib, or our readers on dotted keys), ValueError from tomllib
    for an integer of more than 4300 digits, or a RecursionError building the message."""
    message = _config_error(text)
    assert message.startswith(where) or where in message
    assert len(message) < 600


BASE = f'base = "{EXAMPLE.as_posix()}"\n'
SWEEP_NESTING = [
    (
        "axis-1000-arrays",
        BASE + '[axes]\n"task.qf[0]" = [' + "[" * 1000 + "]" * 1000 + "]\n",
        "s.toml",
    ),
    (
        "axis-60-arrays",
        BASE + '[axes]\n"task.qf[0]" = [' + "[" * 60 + "]" * 60 + "]\n",
        '"task.qf[0]"',
    ),
    ("axis-1000-inline", BASE + f'[axes]\n"task.qf[0]" = [{_deep_inline(1000)}]\n', "s.toml"),
    ("axis-range-dotted", BASE + '[axes]\n"task.qf[0]".low' + ".a" * 1200 + " = 1\n", "low.a.a"),
    (
        "base-1200-dotted",
        f'[base]\nfile = "{EXAMPLE.as_posix()}"\n[base.task]\n'
        + "a." * 1200
        + 'b = 1\n[axes]\n"x.y" = [1]\n',
        "base.task.a.a",
    ),
]


@pytest.mark.parametrize(
    ("text", "where"), [c[1:] for c in SWEEP_NESTING], ids=[c[0] for c in SWEEP_NESTING]
)
def test_deep_nesting_in_a_sweep_is_a_config_error(tmp_path, text, where):
    """Was: RecursionError in tomllib, in the sweep's deep copies and TOML writer."""
    message = _sweep_error(text, tmp_path / "s.toml")
    assert where in message and len(message) < 600


def test_deep_nesting_in_a_sweeps_base_file_names_the_base_file(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text(EXAMPLE.read_text(encoding="utf-8") + "[ipopt]\n" + "a." * 1200 + "b = 1\n")
    text = f'base = "{base.as_posix()}"\n[axes]\n"task.qf[0]" = [1]\n'
    message = _sweep_error(text, tmp_path / "s.toml")
    assert message.startswith(f"{base}:ipopt.a.a") and "levels of nested" in message


# -- 3. byte-order marks and other encodings of config and sweep files -----------------------


def test_a_config_with_a_utf8_byte_order_mark_is_read(tmp_path):
    """Was: "not valid TOML (Invalid statement (at line 1, column 1))"."""
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + EXAMPLE.read_bytes())
    assert load_config(path).task == load_config(EXAMPLE).task
    assert parse_config("\ufeff" + EXAMPLE.read_text(encoding="utf-8"), "x.toml").robot


def test_a_sweep_and_its_base_file_with_byte_order_marks_are_read(tmp_path):
    base = tmp_path / "base.toml"
    base.write_bytes(b"\xef\xbb\xbf" + EXAMPLE.read_bytes())
    sweep = tmp_path / "sweep.toml"
    sweep.write_bytes(b'\xef\xbb\xbfbase = "base.toml"\n[axes]\n"task.qf[0]" = [1, 2]\n')
    assert len(load_sweep(sweep).cases) == 2


@pytest.mark.parametrize(
    ("encoding", "fragment"),
    [("utf-16", "UTF-16 byte-order mark"), ("utf-32", "UTF-32 byte-order mark")],
)
def test_a_utf16_or_utf32_config_says_so(tmp_path, encoding, fragment):
    path = tmp_path / "wide.toml"
    path.write_bytes(EXAMPLE.read_text(encoding="utf-8").encode(encoding))
    with pytest.raises(ConfigError, match="cannot be read") as info:
        load_config(path)
    assert fragment in str(info.value) and "save the file as UTF-8" in str(info.value)


def test_a_latin1_config_names_the_line_of_the_bad_byte(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes(b'[robot]\nlibrary = "seed_two_link"\n# caf\xe9\n')
    with pytest.raises(ConfigError, match=r"byte 0xe9 at line 3, column 6"):
        load_config(path)


# -- 4. multi-megabyte values are shown as an excerpt ------------------------------------------

LIST = "[" + "1, " * 20_000 + "]"  # 60 kB: long enough, and quick for tomllib
HUGE_CONFIGS = [
    ("library-5MB", _config().replace('"seed_two_link"', f'"{HUGE}"'), "robot.library"),
    ("library-list", _config().replace('"seed_two_link"', LIST), "robot.library"),
    ("unknown-key-5MB", _config(f"{HUGE} = 1"), "unknown key"),
    ("q0-table-of-a-list", _config(q0=f"{{a = {LIST}}}"), "task.q0"),
    ("scheme-5MB", _config(tail=f'[method]\nscheme = "{HUGE}"\n'), "method.scheme"),
    ("refiner-5MB", _config(tail=f'[method]\nrefiner = "{HUGE}"\n'), "method.refiner"),
    ("type-5MB", _config(f'type = "{HUGE}"'), "task.type"),
    ("bounds-table", _config(f"joint_bounds = {{lower = {LIST}}}"), "task.joint_bounds"),
    ("ee-without-frame", _config(tail=f"[task.end_effector]\nposition = {LIST}\n"), "frame"),
    ("urdf-5MB-list", _config().replace('library = "seed_two_link"', f"urdf = {LIST}"), "urdf"),
]


@pytest.mark.parametrize(
    ("text", "fragment"), [c[1:] for c in HUGE_CONFIGS], ids=[c[0] for c in HUGE_CONFIGS]
)
def test_huge_config_values_are_shown_as_an_excerpt(text, fragment):
    """Was: the whole value in the message (5 MB on one stderr line)."""
    message = _config_error(text)
    assert fragment in message and len(message) < 1200
    assert "characters)" in message


HUGE_SWEEPS = [
    ("mode-5MB", f'mode = "{HUGE}"\n[axes]\n"task.qf[0]" = [1]\n', "mode"),
    ("axis-key-5MB", f'[axes]\n"{HUGE}" = [1]\n', "axes."),
    ("axis-value-5MB", f'[axes]\n"robot.library" = ["{HUGE}"]\n', "robot.library"),
    ("axis-list-of-a-table", f'[axes]\n"task.qf[0]" = {{low = {LIST}}}\n', "low"),
    ("repeated-5MB", f'[axes]\n"task.type" = ["{HUGE}", "{HUGE}"]\n', "distinct"),
    ("samples-list", f'mode = "random"\nsamples = {LIST}\n[axes]\n"x.y" = [1]\n', "samples"),
]


@pytest.mark.parametrize(
    ("text", "fragment"), [c[1:] for c in HUGE_SWEEPS], ids=[c[0] for c in HUGE_SWEEPS]
)
def test_huge_sweep_values_are_shown_as_an_excerpt(tmp_path, text, fragment):
    message = _sweep_error(f'base = "{EXAMPLE.as_posix()}"\n' + text, tmp_path / "s.toml")
    assert fragment in message and len(message) < 1200 and "characters)" in message


def _deep_list(depth: int) -> list:
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


class _BrokenRepr:
    def __repr__(self) -> str:
        raise RuntimeError("no repr")


@pytest.mark.parametrize(
    "given",
    [MB5, list(range(200_000)), 10**5000, [10**5000], _deep_list(100_000), _BrokenRepr()],
    ids=["5MB-string", "long-list", "5000-digit-int", "list-of-it", "deep-list", "broken-repr"],
)
def test_describe_bounds_what_it_shows_and_never_raises(given):
    """Was: the whole value, or ValueError (int digits), RecursionError, RuntimeError."""
    message = describe("x", "a number", given, "e.g. 1.")
    assert message.startswith("x: expected a number, got ") and len(message) < 400
    assert len(excerpt(given)) < 300


def test_api_messages_are_bounded_too():
    for call in (
        lambda: robots.get(MB5),
        lambda: robots.from_urdf("x" * 100_000),
        lambda: ff.State(MB5 + "-"),
        lambda: PointToPoint(
            robots.get("seed_two_link"), q0=list(range(100_000)), qf=[0, 0]
        ).phase(),
    ):
        with pytest.raises(FreefloatError) as info:
            call()
        assert len(str(info.value)) < 1200


# -- 5. the sweep's TOML writer ---------------------------------------------------------------

ANY_TEXT = st.text(max_size=30)  # the default alphabet: every code point but surrogates


@settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
    database=None,
)
@given(
    st.dictionaries(
        ANY_TEXT,
        st.recursive(
            st.one_of(ANY_TEXT, st.integers(), st.booleans()),
            lambda inner: (
                st.lists(inner, max_size=3) | st.dictionaries(ANY_TEXT, inner, max_size=3)
            ),
            max_leaves=8,
        ),
        max_size=4,
    )
)
def test_toml_writer_round_trips_any_text(data):
    """Was: astral characters written as JSON surrogate pairs (\\ud83d\\ude00), which TOML
    refuses, and a key ending in a newline written bare."""
    assert tomllib.loads(dumps(data)) == data


@pytest.mark.parametrize(
    "text", ["\U0001f600", "arm \U0001f916 v2", "\U00010000", "\U0010ffff", "a\n", "k\n\U0001f600"]
)
def test_toml_writer_round_trips_astral_and_control_characters(text):
    data = {text: text, "t": {text: [text, {text: text}]}}
    assert tomllib.loads(dumps(data)) == data


def test_a_lone_surrogate_is_a_type_error_the_sweep_reports():
    with pytest.raises(TypeError, match="lone surrogate"):
        dumps({"name": "\ud800"})


def test_a_sweep_over_a_robot_named_with_an_emoji_builds(tmp_path):
    """The case's TOML is parsed again by the config reader: it failed as invalid TOML."""
    text = (
        "[base.robot.planar]\nmasses = [40, 4, 3]\ninertias = [6.7, 0.3, 0.25]\n"
        'a = [0.5, 0.5, 0.5]\nb = [0.5, 0.5, 0.5]\nname = "arm \U0001f600"\n'
        "[base.task]\nq0 = [0.1, 0.2]\nqf = [0.5, 0.6]\n[base.task.weights]\ntime = 1\n"
        '[axes]\n"robot.planar.name" = ["\U0001f916", "bras \u00e9"]\n'
    )
    sweep = parse_sweep(text, tmp_path / "s.toml")
    assert [c.config.robot["planar"]["name"] for c in sweep.cases] == ["\U0001f916", "bras \u00e9"]
    assert "\U0001f916" in sweep.cases[0].toml


# -- 6. --scheduler addresses ----------------------------------------------------------------

BAD_ADDRESSES = [
    "http://host:8786",
    "https://host:8786",
    "tcp://host:99999",
    "tcp://host:0",
    "tcp://host:abc",
    "tcp://host:" + "9" * 5000,
    "ucx://host:8786",
    "tls://host:8786",
    "inproc://x",
    "",
    "   ",
    "tcp://:8786",
    "tcp://host",
    "tcp://host:8786/",
    "tcp://a b:8786",
    "localhost:8786x",
]


@pytest.mark.parametrize("address", BAD_ADDRESSES)
def test_a_bad_scheduler_address_is_refused_before_connecting(address):
    """Was: a 30 s connection timeout (bad port, no host), a bare ValueError (abc), a TypeError
    (ucx without UCX), an AssertionError after 10 s (localhost:8786x)."""
    with pytest.raises(ConfigError) as info:
        scheduler_address(address)
    message = str(info.value)
    assert message.startswith("--scheduler: expected") and "tcp://" in message
    assert len(message) < 600


@pytest.mark.parametrize(
    ("address", "normal"),
    [
        ("tcp://127.0.0.1:8786", "tcp://127.0.0.1:8786"),
        ("scheduler.local:8786", "tcp://scheduler.local:8786"),
        ("tcp://[::1]:8786", "tcp://[::1]:8786"),
        (" tcp://h-1:1 ", "tcp://h-1:1"),
    ],
)
def test_good_scheduler_addresses_are_kept(address, normal):
    assert scheduler_address(address) == normal


@pytest.mark.parametrize("address", ["http://localhost:8786", "tcp://localhost:99999", ""])
def test_the_sweep_command_refuses_a_bad_scheduler_at_once(tmp_path, capsys, address):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{EXAMPLE.as_posix()}"\n[axes]\n"task.qf[0]" = [1]\n')
    out = tmp_path / "out"
    argv = ["sweep", str(sweep), "--scheduler", address, "--out", str(out), "--quiet"]
    assert main(argv) == EXIT_USAGE
    assert _one_error_line(capsys).startswith("freefloat: error: --scheduler: expected")
    assert not out.exists()  # refused before the output directory was made


def test_a_client_that_is_no_client_is_refused(tmp_path):
    sweep = parse_sweep(
        f'base = "{EXAMPLE.as_posix()}"\n[axes]\n"task.qf[0]" = [1]\n', tmp_path / "s.toml"
    )
    with pytest.raises(ConfigError, match="run_sweep: client: expected a scheduler address"):
        run_sweep(sweep, tmp_path / "out", client=5, progress=False)  # was AttributeError


# -- 7. URDF encodings ------------------------------------------------------------------------

SEED_URDF = robots.urdf_path("seed_two_link").read_text(encoding="utf-8")
ACCENTED = SEED_URDF.replace('name="joint1"', 'name="j\u00e9"', 1).split("?>", 1)[-1]


def _declared(encoding: str) -> str:
    return f'<?xml version="1.0" encoding="{encoding}"?>' + ACCENTED


@pytest.mark.parametrize(
    "data",
    [
        _declared("ISO-8859-1").encode("latin-1"),
        _declared("latin-1").encode("latin-1"),
        _declared("windows-1252").encode("cp1252"),
        b"\xef\xbb\xbf" + _declared("UTF-8").encode("utf-8"),
        _declared("UTF-16").encode("utf-16"),
        _declared("UTF-16").encode("utf-16-le"),  # no byte-order mark: "<?" in UTF-16
        _declared("UTF-16").encode("utf-16-be"),
        ACCENTED.encode("utf-32"),
    ],
    ids=["iso-8859-1", "latin-1", "cp1252", "utf8-bom", "utf16-bom", "utf16le", "utf16be", "utf32"],
)
def test_urdf_files_are_decoded_as_they_declare(tmp_path, data):
    """Was: UnicodeDecodeError tracebacks (latin-1, UTF-16, UTF-32)."""
    path = tmp_path / "arm.urdf"
    path.write_bytes(data)
    assert robots.from_urdf(path).joint_names[0] == "j\u00e9"
    assert robots.from_urdf_string(data).joint_names[0] == "j\u00e9"


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        (ACCENTED.encode("latin-1"), "expected UTF-8 text or a declared encoding, got byte 0xe9"),
        (_declared("UTF-8").encode("latin-1"), "expected UTF-8 text (as its XML declaration"),
        (_declared("no-such-codec").encode(), "encoding='no-such-codec'"),
        (_declared("ascii").encode("latin-1"), "expected ascii text"),
    ],
    ids=["latin1-undeclared", "latin1-declared-utf8", "unknown-codec", "latin1-declared-ascii"],
)
def test_urdf_bytes_not_in_their_encoding_name_the_file(tmp_path, data, fragment):
    path = tmp_path / "arm.urdf"
    path.write_bytes(data)
    with pytest.raises(ModelError) as info:
        robots.from_urdf(path)
    assert str(info.value).startswith(str(path)) and fragment in str(info.value)


# -- 8. names with mathtext specials in figures -----------------------------------------------

NAMES = [("$\\frac$", "_j$x^2$"), ("a$b", "\\$back$_$")]


@functools.cache
def _named_case(first: str, second: str):
    """A solved seed_two_link task whose joints are called ``first`` and ``second``."""
    text = SEED_URDF.replace('name="joint1"', f"name={quoteattr(first)}").replace(
        'name="joint2"', f"name={quoteattr(second)}"
    )
    robot = robots.from_urdf_string(text, name=f"{first} robot")
    task = PointToPoint(
        robot,
        q0=[0.1, 0.1],
        qf=[0.5, 0.6],
        weights=Weights(time=1.0, effort=0.1),
        tf=2.0,
        torque_bounds=(-10, 10),
    )
    result = ff.solve(
        task.problem(), ff.Mesh.uniform(2, 4), limits=ff.Limits(max_mesh_iterations=1)
    )
    return task, result


@pytest.mark.parametrize("names", NAMES, ids=["frac-underscore", "dollars"])
def test_figures_draw_joint_and_method_names_literally(tmp_path, names):
    """Was: ValueError (ParseFatalException: Unknown symbol) when the figure was drawn."""
    from matplotlib.figure import Figure

    from freefloat.plotting import plot_joint_angles, plot_torques, trajectory

    task, result = _named_case(*names)
    compare = {"A$": result, "$\\x$": result, "$$": result}
    legends: list[list[str]] = []
    original = trajectory.save_png

    def keep(fig: Figure, path):
        # Read the legend when the figure is written: the next figure reuses the object.
        legends.append([t.get_text() for legend in fig.legends for t in legend.get_texts()])
        return original(fig, path)

    with pytest.MonkeyPatch.context() as patch, warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # e.g. a glyph missing from the font
        patch.setattr(trajectory, "save_png", keep)
        plot_joint_angles(result, task, tmp_path / "q.png", compare=compare, label="m$")
        plot_torques(result, task, tmp_path / "tau.png")
    assert (tmp_path / "q.png").stat().st_size > 1000 and (tmp_path / "tau.png").exists()
    legend = legends[0]
    # Every series is in the legend (one starting with "_" was dropped), each name as written.
    assert len(legend) == 2 * (1 + len(compare)) + 1
    for name in task.robot.joint_names:
        assert any(text.replace("\\$", "$").lstrip("\u200b").startswith(name) for text in legend), (
            name,
            legend,
        )


def test_the_animation_title_and_heatmaps_draw_names_literally(tmp_path):
    from freefloat.plotting import animate
    from freefloat.sweep.figures import write_heatmaps

    task, result = _named_case(*NAMES[0])
    assert animate(result, task, tmp_path / "a.gif", frames=2).stat().st_size > 0
    rows = [
        {"status": "solved", "objective": 1.0 + i, "a$b": float(i % 2), "$\\c$": float(i // 2)}
        for i in range(4)
    ]
    files = write_heatmaps(tmp_path, rows, ("a$b", "$\\c$"), title="$\\sweep$.toml")
    assert files and all(p.stat().st_size > 0 for p in files.values())


# -- 9. OS errors other than a full disk; standard output closed early -----------------------


@pytest.mark.parametrize(
    ("code", "fix"),
    [
        (errno.EACCES, "choose a writable --out directory"),
        (errno.EPERM, "choose a writable --out directory"),
        (errno.EROFS, "writable file system"),
        (errno.EISDIR, "a directory is in the way"),
        (errno.ENAMETOOLONG, "shorter path"),
        (errno.EIO, None),
        (errno.ENXIO, None),
    ],
)
def test_a_write_error_gets_the_fix_of_its_cause(tmp_path, monkeypatch, code, fix):
    """Was: "Fix: free disk space, or choose a writable --out directory" for every errno."""

    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(freefloat.io.atomic.os, "replace", fail)
    with pytest.raises(ConfigError) as info:
        write_text(tmp_path / "x.csv", "x")
    message = str(info.value)
    assert os.strerror(code) in message
    if fix is None:
        assert "Fix:" not in message and "disk space" not in message
    else:
        assert "Fix:" in message and fix in message
        assert code == errno.ENOSPC or "disk space" not in message


@pytest.mark.parametrize(
    ("error", "fragments"),
    [
        (
            shutil.SameFileError("'/r/config.toml' and '/r/config.toml' are the same file"),
            ["are the same file", "other than the folder of the input file"],
        ),
        (
            shutil.SpecialFileError("`/tmp/p.toml` is a named pipe"),
            ["is a named pipe", "give a regular file"],
        ),
        (
            PermissionError(errno.EACCES, "Permission denied", "/ro/summary.json"),
            ["/ro/summary.json", "Permission denied", "writable --out"],
        ),
        (OSError(errno.EIO, "Input/output error", "/dev/x"), ["/dev/x", "Input/output error"]),
        (
            OSError(errno.ENAMETOOLONG, "File name too long", "y" * 100_000),
            ["File name too long", "characters)"],
        ),
    ],
    ids=["same-file", "named-pipe", "permission", "io-error", "long-name"],
)
def test_the_command_line_gives_the_fix_of_the_os_error(monkeypatch, capsys, error, fragments):
    def fail():
        raise error

    monkeypatch.setattr(freefloat.cli, "_robots", fail)
    assert main(["robots"]) == EXIT_USAGE
    line = _one_error_line(capsys)
    assert all(f in line for f in fragments) and "disk space" not in line
    assert len(line) < 600


def test_stdout_closed_early_exits_141_without_a_message(monkeypatch, capsys):
    class Closed:
        def write(self, text):
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(errno.EPIPE, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", Closed())
    assert main(["robots"]) == 141
    assert capsys.readouterr().err == ""


def test_freefloat_robots_into_a_closed_pipe_is_quiet():
    """``freefloat robots | head -1``: was "Fix: free disk space" and exit 2."""
    reader, writer = os.pipe()
    os.close(reader)  # nobody reads: the first write gets EPIPE
    try:
        done = subprocess.run(
            [sys.executable, "-m", "freefloat.cli", "robots"],
            stdout=writer,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
        )
    finally:
        os.close(writer)
    assert done.returncode == 141 and done.stderr == ""


# -- 10. wrongly typed arguments to the public Python API -------------------------------------

SEED = robots.get("seed_two_link")
SPATIAL = robots.get("satellite_iiwa14")


def _task(**kwargs):
    base = {"q0": [0.0, 0.0], "qf": [0.5, 0.5]}
    return PointToPoint(SEED, **{**base, **kwargs}).phase()


@functools.cache
def _solution():
    problem = ff.Problem(
        ff.Phase(
            "p",
            states=[ff.State("x", bounds=(-2, 2), initial=0, final=1)],
            controls=[ff.Control("u", bounds=(-5, 5))],
            dynamics=lambda t, x, u, p: u,
            lagrange=lambda t, x, u, p: u**2,
            t0=0.0,
            tf=1.0,
        )
    )
    return ff.solve(problem, ff.Mesh.uniform(2, 3)).solution


API_MISTAKES = [
    # (id, call, error class, fragment naming the argument)
    ("fractions-string", lambda: ff.Mesh.from_fractions("ab", 3), ProblemDefinitionError, "widths"),
    (
        "fractions-ragged",
        lambda: ff.Mesh.from_fractions([[1], [1, 2]], 3),
        ProblemDefinitionError,
        "widths",
    ),
    ("uniform-string", lambda: ff.Mesh.uniform("3", 4), ProblemDefinitionError, "n_intervals"),
    ("r-max-400-digits", lambda: ff.HPAdaptive(r_max=10**400), ProblemDefinitionError, "r_max"),
    ("derivative-flags-int", lambda: ff.Derivatives(flags=5), ProblemDefinitionError, "flags"),
    (
        "radau-string-flag",
        lambda: ff.Radau(control_continuity="no"),
        ProblemDefinitionError,
        "control_continuity",
    ),
    ("robots-get-list", lambda: robots.get(["seed_two_link"]), ModelError, "robot name"),
    ("robots-get-dict", lambda: robots.get({}), ModelError, "robot name"),
    ("robots-get-int", lambda: robots.get(5), ModelError, "robot name"),
    ("urdf-path-list", lambda: robots.urdf_path([1]), ModelError, "robot name"),
    ("from-urdf-int", lambda: robots.from_urdf(5), ModelError, "URDF path"),
    ("from-urdf-none", lambda: robots.from_urdf(None), ModelError, "URDF path"),
    ("from-urdf-nul", lambda: robots.from_urdf("a\0b.urdf"), ModelError, "URDF path"),
    ("from-urdf-string-int", lambda: robots.from_urdf_string(5), ModelError, "URDF"),
    ("chain-none", lambda: planar_chain(None, [1, 1], [1, 1], [1, 1]), ModelError, "masses"),
    ("chain-int", lambda: planar_chain(-1, [1, 1], [1, 1], [1, 1]), ModelError, "masses"),
    (
        "chain-string-entry",
        lambda: planar_chain([1, 1], [1, "a"], [1, 1], [1, 1]),
        ModelError,
        "inertias",
    ),
    (
        "chain-none-entry",
        lambda: planar_chain([1, 1], [1, 1], [None, 1], [1, 1]),
        ModelError,
        "planar_chain: a",
    ),
    (
        "chain-name-int",
        lambda: planar_chain([1, 1], [1, 1], [1, 1], [1, 1], name=5),
        ModelError,
        "robot name",
    ),
    (
        "end-effectors-int",
        lambda: type(SEED)(SEED.tree, end_effectors=5),
        ModelError,
        "end_effectors",
    ),
    ("p2p-tf-string", lambda: _task(tf="a"), ProblemDefinitionError, "task: tf"),
    ("p2p-tf-one", lambda: _task(tf=(1,)), ProblemDefinitionError, "task: tf"),
    ("p2p-tf-three", lambda: _task(tf=(1, 2, 3)), ProblemDefinitionError, "task: tf"),
    ("p2p-tf-none", lambda: _task(tf=None), ProblemDefinitionError, "task: tf"),
    ("p2p-tf-nan", lambda: _task(tf=(1, math.nan)), ProblemDefinitionError, "task: tf"),
    ("p2p-t0-string", lambda: _task(t0="a"), ProblemDefinitionError, "task: t0"),
    ("p2p-t0-inf", lambda: _task(t0=math.inf), ProblemDefinitionError, "task: t0"),
    ("p2p-q0-none", lambda: _task(q0=None), ProblemDefinitionError, "task: q0"),
    ("p2p-q0-matrix", lambda: _task(q0=[[1, 2]], qf=3), ProblemDefinitionError, "task: q0"),
    ("p2p-ee-int", lambda: _task(end_effector=5), ProblemDefinitionError, "task: end_effector"),
    (
        "p2p-ee-string",
        lambda: _task(end_effector="end_effector"),
        ProblemDefinitionError,
        "task: end_effector",
    ),
    (
        "p2p-rotation-string",
        lambda: _task(max_base_rotation="a"),
        ProblemDefinitionError,
        "max_base_rotation",
    ),
    (
        "p2p-attitude-string",
        lambda: _task(base_attitude0="ab"),
        ProblemDefinitionError,
        "base_attitude0",
    ),
    (
        "p2p-attitude-three",
        lambda: _task(base_attitude0=[1, 2, 3]),
        ProblemDefinitionError,
        "base_attitude0",
    ),
    (
        "p2p-final-attitude-string",
        lambda: _task(base_attitude_final="ab"),
        ProblemDefinitionError,
        "base_attitude_final",
    ),
    (
        "p2p-torque-none",
        lambda: _task(torque_bounds=(None, None)),
        ProblemDefinitionError,
        "torque_bounds (lower)",
    ),
    ("p2p-bounds-int", lambda: _task(joint_bounds=5), ProblemDefinitionError, "joint_bounds"),
    (
        "p2p-weights-dict",
        lambda: _task(weights={"time": 1}),
        ProblemDefinitionError,
        "task: weights",
    ),
    (
        "ee-position-string",
        lambda: _task(qf=None, end_effector=EndEffectorTarget("end_effector", "ab")),
        ProblemDefinitionError,
        "end_effector.position",
    ),
    (
        "ee-position-nan",
        lambda: _task(qf=None, end_effector=EndEffectorTarget("end_effector", [math.nan, 1])),
        ProblemDefinitionError,
        "end_effector.position",
    ),
    (
        "ee-orientation-string",
        lambda: _task(end_effector=EndEffectorTarget("end_effector", [1, 1], "ab")),
        ProblemDefinitionError,
        "end_effector.orientation",
    ),
    (
        "ee-orientation-matrix-planar",
        lambda: _task(end_effector=EndEffectorTarget("end_effector", [1, 1], [[1, 2]])),
        ProblemDefinitionError,
        "end_effector.orientation",
    ),
    (
        "ee-orientation-string-spatial",
        lambda: PointToPoint(
            SPATIAL,
            q0=[0.0] * 7,
            end_effector=EndEffectorTarget(SPATIAL.frame_names[-1], [1, 1, 1], "ab"),
        ).phase(),
        ProblemDefinitionError,
        "end_effector.orientation",
    ),
    ("ee-frame-int", lambda: _task(end_effector=EndEffectorTarget(5, [1, 1])), ModelError, "frame"),
    ("robot-q-short", lambda: SEED.mass_matrix([1]), ModelError, "q"),
    ("robot-q-string", lambda: SEED.mass_matrix("ab"), ModelError, "q"),
    ("robot-twist-dict", lambda: SEED.momentum([0, 0], [0, 0], {}), ModelError, "base_twist"),
    ("robot-frame-int", lambda: SEED.frame_position([0, 0], 5), ModelError, "frame"),
    ("state-bounds-string", lambda: ff.State("x", bounds="ab"), ProblemDefinitionError, "bounds"),
    ("state-name-int", lambda: ff.State(5), ProblemDefinitionError, "state name"),
    (
        "phase-states-string",
        lambda: ff.Phase("p", states="x", controls=[], dynamics=lambda *a: 0, t0=0, tf=1),
        ProblemDefinitionError,
        "states",
    ),
    (
        "solve-mesh-list",
        lambda: ff.solve(_solution().transcription.problem, [1, 2]),
        ProblemDefinitionError,
        "mesh",
    ),
    (
        "phase-name-unknown",
        lambda: _solution().phase("nope"),
        ProblemDefinitionError,
        "solution: phase",
    ),
    ("phase-index-out", lambda: _solution().phase(10), ProblemDefinitionError, "solution: phase"),
    (
        "phase-index-float",
        lambda: _solution().phase(1.5),
        ProblemDefinitionError,
        "solution: phase",
    ),
    (
        "phase-index-none",
        lambda: _solution().phase(None),
        ProblemDefinitionError,
        "solution: phase",
    ),
    (
        "state-at-string",
        lambda: _solution().phase(0).state("a"),
        ProblemDefinitionError,
        "phase 'p': t",
    ),
    (
        "state-at-ragged",
        lambda: _solution().phase(0).state([[1, 2], [3]]),
        ProblemDefinitionError,
        "phase 'p': t",
    ),
    (
        "control-dict",
        lambda: _solution().phase(0).control({}),
        ProblemDefinitionError,
        "phase 'p': t",
    ),
    (
        "costate-object",
        lambda: _solution().phase(0).costate(object()),
        ProblemDefinitionError,
        "phase 'p': t",
    ),
    (
        "state-at-s-string",
        lambda: _solution().phase(0).state_at("a"),
        ProblemDefinitionError,
        "phase 'p': s",
    ),
    (
        "control-at-s-list",
        lambda: _solution().phase(0).control_at([1, "a"]),
        ProblemDefinitionError,
        "phase 'p': s",
    ),
]


def test_wrongly_typed_api_arguments_raise_our_error_naming_them():
    """Every row of the table raises its error class with a message naming the argument.

    Was (for most rows): IndexError, TypeError, AttributeError, KeyError or a bare ValueError
    from inside freefloat or numpy; or silently accepted (torque_bounds=(None, None) as zero
    torques, a planar attitude [1, 2, 3] cut to its first entry, control_continuity="no" as
    True). The rows that already raised our error stay in the table as guards.
    """
    wrong = []
    for name, call, error, fragment in API_MISTAKES:
        try:
            call()
        except error as raised:
            if fragment not in str(raised) or "expected" not in str(raised):
                wrong.append(f"{name}: message {str(raised)[:200]!r}")
        except Exception as raised:
            wrong.append(f"{name}: {type(raised).__name__}: {str(raised)[:200]}")
        else:
            wrong.append(f"{name}: accepted")
    assert not wrong, "\n".join(wrong)


def test_numpy_scalars_and_sequences_are_still_accepted():
    phase = _task(tf=np.int64(5), t0=np.float64(0.0), max_base_rotation=np.float32(1.0))
    assert phase.tf == (5.0, 5.0)
    assert _task(tf=[0.5, np.float64(20.0)]).tf == (0.5, 20.0)
    assert ff.Radau(control_continuity=np.bool_(True)).control_continuity
    assert _solution().phase(np.int64(0)).name == "p"
    assert type(SEED)(SEED.tree, end_effectors="end_effector").end_effectors == ("end_effector",)
