"""Command-line mistakes, file faults, path sanitising and determinism, end to end.

Complements tests/cli/test_cli.py (exit codes, --force, unknown methods, SIGINT) with the mistakes
it does not try, and with disk faults simulated by monkeypatching the OS calls.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
from pathlib import Path

import pytest

import freefloat.io.atomic
from freefloat._core.errors import ConfigError
from freefloat.cli import EXIT_SOLVED, EXIT_USAGE, main
from freefloat.io.atomic import write_json, write_text

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"


@pytest.fixture()
def config(tmp_path) -> Path:
    path = tmp_path / "seed.toml"
    shutil.copyfile(EXAMPLE, path)
    return path


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--tol", "-1"], "--tol: expected a number in (0, 1), got -1.0"),
        (["--tol", "0"], "--tol: expected a number in (0, 1), got 0.0"),
        (["--tol", "nan"], "--tol: expected a number in (0, 1), got nan"),
        (["--tol", "inf"], "--tol: expected a number in (0, 1), got inf"),
        (["--method", "HP-RADAU"], "--method: unknown value 'HP-RADAU'"),
    ],
)
def test_bad_solve_options_exit_2_naming_the_option(config, tmp_path, capsys, extra, fragment):
    out = tmp_path / "out"
    assert main(["solve", str(config), "--out", str(out), *extra]) == EXIT_USAGE
    line = _one_error_line(capsys)
    assert fragment in line
    assert not out.exists()  # refused before anything was written


def test_compare_with_a_bad_tolerance_exits_2(config, tmp_path, capsys):
    argv = ["compare", str(config), "--methods", "hp-radau", "--tol=-1e-3"]
    assert main([*argv, "--out", str(tmp_path / "out")]) == EXIT_USAGE
    assert "--tol: expected a number in (0, 1)" in _one_error_line(capsys)


def test_a_directory_given_as_config(tmp_path, capsys):
    assert main(["solve", str(tmp_path), "--out", str(tmp_path / "out")]) == EXIT_USAGE
    line = _one_error_line(capsys)
    assert str(tmp_path) in line and "cannot be read" in line


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"\xff\xfe not utf-8", "cannot be read"),
        (b"", "missing section [robot]"),
        (b"[robot\n", "not valid TOML"),
        (b'[robot]\nlibrary = "no_such_robot"\n[task]\nq0 = [0]\nqf = [1]\n', "no_such_robot"),
    ],
)
def test_unreadable_or_empty_config(tmp_path, capsys, content, fragment):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    assert main(["solve", str(path), "--out", str(tmp_path / "out")]) == EXIT_USAGE
    line = _one_error_line(capsys)
    assert fragment in line and "bad.toml" in line


def test_verify_of_a_config_file_instead_of_a_directory(config, capsys):
    assert main(["verify", str(config)]) == EXIT_USAGE
    assert "expected a freefloat results directory" in _one_error_line(capsys)


# -- files ----------------------------------------------------------------------------------------


def _full_disk(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("call", ["replace", "fsync"])
def test_full_disk_gives_config_error_and_no_partial_file(tmp_path, monkeypatch, call):
    target = tmp_path / "summary.json"
    write_json(target, {"old": 1})
    monkeypatch.setattr(freefloat.io.atomic.os, call, _full_disk)
    with pytest.raises(ConfigError, match="No space left on device") as info:
        write_json(target, {"new": 2})
    assert "summary.json" in str(info.value) and "Fix:" in str(info.value)
    assert json.loads(target.read_text()) == {"old": 1}  # the previous version is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json"]  # no *.tmp left


def test_write_error_midway_leaves_no_temporary_file(tmp_path, monkeypatch):
    class Full:
        def __init__(self, handle):
            self.handle = handle

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.handle.close()

        def write(self, text):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    real = os.fdopen
    monkeypatch.setattr(freefloat.io.atomic.os, "fdopen", lambda *a, **k: Full(real(*a, **k)))
    with pytest.raises(ConfigError, match="No space left"):
        write_text(tmp_path / "trajectory.csv", "time\n0.0\n")
    assert list(tmp_path.iterdir()) == []


def test_unwritable_directory_is_a_config_error(tmp_path, monkeypatch):
    def read_only(*args, **kwargs):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))

    monkeypatch.setattr(freefloat.io.atomic.tempfile, "mkstemp", read_only)
    with pytest.raises(ConfigError, match="Permission denied"):
        write_text(tmp_path / "nodes.csv", "x")
    assert list(tmp_path.iterdir()) == []


def test_solve_on_a_full_disk_exits_2_with_one_line_and_no_tmp(
    config, tmp_path, monkeypatch, capsys
):
    """The whole command: the first result file hits ENOSPC; one error line, exit 2."""
    monkeypatch.setattr(freefloat.io.atomic.os, "replace", _full_disk)
    out = tmp_path / "out"
    assert main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "Traceback" not in err and "No space left on device" in err
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


def test_read_only_output_directory(config, tmp_path, capsys):
    if os.geteuid() == 0:
        pytest.skip("root ignores directory permissions (covered by the monkeypatched tests)")
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o500)
    try:
        code = main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"])
    finally:
        out.chmod(0o700)
    assert code == EXIT_USAGE
    assert "Traceback" not in capsys.readouterr().err


# -- names from config values stay inside the output directory ------------------------------------

ESCAPING_ROBOT = """
[robot.planar]
name = "../../escaped/robot"
masses = [40, 4, 3]
inertias = [6.667, 0.333, 0.25]
a = [0.5, 0.5, 0.5]
b = [0.5, 0.5, 0.5]

[task]
q0 = [0.2, 0.1]
qf = [0.4, 0.3]
qd0 = [0, 0]
qdf = [0, 0]
tf = 2.0
torque_bounds = [-10, 10]

[task.weights]
effort = 1.0

[method]
refiner = "p-only"
tolerance = 0.5
max_mesh_iterations = 1

[method.initial_mesh]
degree = 6
"""


def test_a_robot_name_with_dot_dot_writes_only_inside_out(tmp_path, capsys):
    root = tmp_path / "sandbox"
    work = root / "a" / "b"
    work.mkdir(parents=True)
    config = work / "escape.toml"
    config.write_text(ESCAPING_ROBOT, encoding="utf-8")
    out = work / "out"
    before = set(root.rglob("*"))
    code = main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"])
    capsys.readouterr()
    assert code in (0, 1)
    created = set(root.rglob("*")) - before
    assert created and all(out in p.parents or p == out for p in created), created
    assert not (root / "escaped").exists() and not (work.parent / "escaped").exists()
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["robot"] == "../../escaped/robot"  # kept as data, never used as a path


# -- determinism ----------------------------------------------------------------------------------


def _without_times(value):
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if "time" not in k}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def test_the_same_config_gives_identical_result_files(config, tmp_path, capsys):
    outs = [tmp_path / "one", tmp_path / "two"]
    for out in outs:
        assert main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"]) == (
            EXIT_SOLVED
        )
    capsys.readouterr()
    for name in ("trajectory.csv", "nodes.csv", "solution.json"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    summaries = [json.loads((o / "summary.json").read_text(encoding="utf-8")) for o in outs]
    a, b = (_without_times(s) for s in summaries)
    assert a == b
    assert a["status"] == "solved" and a["objective"] is not None
    histories = [json.loads((o / "mesh_history.json").read_text(encoding="utf-8")) for o in outs]
    assert _without_times(histories[0]) == _without_times(histories[1])


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_atomic_files_get_the_permissions_open_would_give(tmp_path, mask):
    """mkstemp makes files 0600; a results directory must stay readable as the umask allows."""
    import os
    import stat

    previous = os.umask(mask)
    try:
        path = write_text(tmp_path / "summary.json", "{}")
    finally:
        os.umask(previous)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
