"""The ``freefloat`` command line, end to end in temporary directories.

Most tests call :func:`freefloat.cli.main` in-process (fast); one runs ``python -m freefloat.cli``
and one the installed console script, to check the real exit codes.
"""

from __future__ import annotations

import contextlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from freefloat import robots
from freefloat.cli import EXIT_INTERRUPTED, EXIT_NOT_SOLVED, EXIT_SOLVED, EXIT_USAGE, main

PROGRESS = re.compile(r"mesh +\d+  intervals")
"""A progress line of the solve driver (one per mesh iteration)."""

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"


@pytest.fixture()
def config(tmp_path) -> Path:
    """The paper's experiment (solves in well under a second), copied next to the test."""
    path = tmp_path / "seed.toml"
    shutil.copyfile(EXAMPLE, path)
    return path


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> tuple[Path, int, str]:
    """``freefloat solve`` once: (results directory, exit code, stdout)."""
    folder = tmp_path_factory.mktemp("cli")
    out = folder / "out"
    import io

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        code = main(["solve", str(EXAMPLE), "--out", str(out), "--no-figures"])
    return out, code, buffer.getvalue()


def _summary(directory: Path) -> dict:
    return json.loads((directory / "summary.json").read_text(encoding="utf-8"))


def test_solve_writes_the_results_directory(solved):
    out, code, stdout = solved
    assert code == EXIT_SOLVED
    names = {p.name for p in out.iterdir()}
    assert {
        "config.toml",
        "summary.json",
        "trajectory.csv",
        "nodes.csv",
        "solution.json",
        "mesh_history.json",
        "report.html",
    } <= names
    assert not any(name.endswith(".tmp") for name in names)
    data = _summary(out)
    assert data["status"] == "solved"
    assert data["method"] == "radau/hp-adaptive"
    assert (out / "config.toml").read_text(encoding="utf-8") == EXAMPLE.read_text(encoding="utf-8")
    # One progress line per mesh iteration, then the summary.
    progress = [line for line in stdout.splitlines() if PROGRESS.match(line)]
    assert len(progress) == data["mesh_iterations"]
    assert "max error" in progress[0] and "ipopt" in progress[0]
    assert f"results         {out}" in stdout


def test_verify_agrees_with_the_solve(solved, capsys):
    out, _, _ = solved
    assert main(["verify", str(out)]) == EXIT_SOLVED
    stdout = capsys.readouterr().out
    assert "agrees with the recorded result" in stdout
    recorded = _summary(out)["max_simulation_error"]
    assert f"(recorded {recorded:.3g})" in stdout


def test_verify_of_a_folder_that_is_not_a_result(tmp_path, capsys):
    assert main(["verify", str(tmp_path)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "expected a freefloat results directory" in err


def test_out_directory_that_is_not_empty_needs_force(solved, config, capsys):
    out, _, _ = solved
    before = _summary(out)
    assert main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "--force" in err and "expected an empty or new directory" in err
    assert _summary(out) == before  # nothing was overwritten


def test_force_overwrites(tmp_path, config, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"status": "failed"}')  # a previous run's results
    (out / "stale.png").write_text("old")
    code = main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet", "--force"])
    assert code == EXIT_SOLVED
    assert _summary(out)["status"] == "solved"
    assert not (out / "stale.png").exists()  # one run per directory: nothing of the old one
    stdout = capsys.readouterr().out
    assert not any(PROGRESS.match(line) for line in stdout.splitlines())  # --quiet
    assert "status          solved" in stdout


def test_method_and_tolerance_options(tmp_path, config):
    out = tmp_path / "gpm"
    code = main(
        [
            "solve",
            str(config),
            "--method",
            "gpm",
            "--tol",
            "1e-4",
            "--out",
            str(out),
            "--no-figures",
            "--quiet",
        ]
    )
    assert code == EXIT_SOLVED
    data = _summary(out)
    assert (data["method"], data["scheme"], data["refiner"]) == ("gpm", "gauss", "p-only")
    assert data["tolerance"] == 1e-4 and data["max_mesh_error"] < 1e-4
    assert data["intervals"] == 1  # GPM: one global interval whose degree is raised
    header = (out / "nodes.csv").read_text(encoding="utf-8").splitlines()
    # Gauss: the state points are the nodes plus both ends, which carry no control.
    assert sum(line.startswith("end,") for line in header) == 2
    assert sum(line.startswith("node,") for line in header) == data["collocation_points"]


def test_default_output_directory_comes_from_the_config(tmp_path, config, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["solve", str(config), "--no-figures", "--quiet"]) == EXIT_SOLVED
    assert (tmp_path / "out" / "seed_two_link" / "summary.json").is_file()


def test_tolerance_not_met_exits_1(tmp_path, config):
    text = config.read_text(encoding="utf-8").replace(
        "[method]\n", "[method]\nmax_mesh_iterations = 1\n"
    )
    config.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    code = main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"])
    assert code == EXIT_NOT_SOLVED
    data = _summary(out)
    assert data["status"] == "tolerance not met"
    assert data["success"] is False
    assert data["mesh_iterations"] == 1
    assert data["max_mesh_error"] > 1e-3
    assert "max_mesh_iterations=1" in data["message"]
    assert (out / "trajectory.csv").is_file()  # the best solution found is still written


def test_config_error_is_one_line_naming_file_and_key(tmp_path, config, capsys):
    config.write_text(config.read_text(encoding="utf-8").replace("qf =", "qff ="), encoding="utf-8")
    out = tmp_path / "out"
    assert main(["solve", str(config), "--out", str(out)]) == EXIT_USAGE
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(f"freefloat: error: {config}:task.qff: unknown key 'qff'.")
    assert "Did you mean 'qf'?" in lines[0]
    assert "Traceback" not in captured.err
    assert not out.exists()  # nothing created before the config was valid


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        (["solve", "{config}", "--method", "hp-rada"], "Did you mean 'hp-radau'?"),
        (["solve", "{config}", "--tol", "2"], "--tol: expected a number in (0, 1)"),
        (["compare", "{config}", "--methods", "hp-radau,gmp"], "Did you mean 'gpm'?"),
        (["compare", "{config}", "--methods", ","], "--methods: expected comma-separated"),
        (["solve", "{missing}"], "no such file"),
    ],
)
def test_usage_errors_exit_2(argv, fragment, config, tmp_path, capsys):
    argv = [a.format(config=config, missing=tmp_path / "missing.toml") for a in argv] + [
        "--out",
        str(tmp_path / "out"),
    ]
    assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "argv",
    [["--bogus"], ["solve"], ["frobnicate"], ["solve", "x.toml", "--tol", "abc"], []],
)
def test_argparse_errors_exit_2(argv, capsys):
    assert main(argv) == EXIT_USAGE
    assert "usage: freefloat" in capsys.readouterr().err


@pytest.mark.parametrize("command", [[], ["solve"], ["compare"], ["verify"], ["robots"]])
def test_help_on_every_command(command, capsys):
    assert main([*command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: freefloat" + (f" {command[0]}" if command else ""))


def test_robots_lists_the_library(capsys):
    assert main(["robots"]) == EXIT_SOLVED
    lines = capsys.readouterr().out.splitlines()
    rows = [line for line in lines if not line.startswith(" ")]
    assert [line.split()[0] for line in rows] == list(robots.names())
    seed = next(line for line in rows if line.startswith("seed_two_link "))
    assert " 2 joints" in seed and "planar" in seed


def test_robots_prints_every_source_whole(capsys):
    # The sources say what was assumed (the iiwa's satellite bus) at their end: never cut.
    assert main(["robots"]) == EXIT_SOLVED
    text = capsys.readouterr().out
    for name in robots.names():
        source = robots.get(name).source
        start = text.index(name + " ")
        following = text[start:].split("\n", 1)[1]
        indented = []
        for line in following.splitlines():
            if not line.startswith("    "):
                break
            indented.append(line.strip())
        assert " ".join(indented) == " ".join(source.split()), name
    assert all(len(line) <= 100 for line in text.splitlines())


def test_compare_writes_one_row_per_method(tmp_path, config, capsys):
    out = tmp_path / "cmp"
    code = main(
        ["compare", str(config), "--methods", "hp-radau,gpm", "--out", str(out), "--no-figures"]
    )
    assert code == EXIT_SOLVED
    stdout = capsys.readouterr().out
    assert "== hp-radau (radau, hp-adaptive) ==" in stdout and "== gpm (gauss, p-only) ==" in stdout
    rows = json.loads((out / "comparison.json").read_text(encoding="utf-8"))
    assert [r["method"] for r in rows] == ["hp-radau", "gpm"]
    assert [(r["scheme"], r["refiner"]) for r in rows] == [
        ("radau", "hp-adaptive"),
        ("gauss", "p-only"),
    ]
    for row in rows:
        assert row["status"] == "solved"
        assert row["max_mesh_error"] < 1e-3
        sub = _summary(out / row["method"])
        assert sub["objective"] == row["objective"]
        assert sub["collocation_points"] == row["nodes"]
        assert sub["mesh_iterations"] == row["mesh_iterations"]
    # Both methods find the same optimum (at the paper's tolerance 1e-3: to about 1e-5).
    assert rows[0]["objective"] == pytest.approx(rows[1]["objective"], rel=1e-4)
    table = (out / "comparison.md").read_text(encoding="utf-8").splitlines()
    assert table[0].startswith("| method | status | time (s) | mesh iterations |")
    assert len(table) == 2 + len(rows)
    assert table[2].startswith("| hp-radau | solved |") and table[3].startswith("| gpm | solved |")
    assert _summary(out)["method"] == "hp-radau"
    assert "Comparison of methods" in (out / "report.html").read_text(encoding="utf-8")
    assert main(["verify", str(out / "gpm")]) == EXIT_SOLVED


def test_interrupt_exits_130(config, tmp_path, monkeypatch, capsys):
    import freefloat.io.run

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(freefloat.io.run, "run_config", interrupted)
    code = main(["solve", str(config), "--out", str(tmp_path / "out"), "--no-figures"])
    assert code == EXIT_INTERRUPTED
    assert capsys.readouterr().err.strip() == "interrupted"


def test_python_dash_m_exit_codes(tmp_path, config):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "freefloat.cli", "solve", str(config), "--out", str(out)]
    done = subprocess.run(
        [*command, "--no-figures", "--quiet"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == EXIT_SOLVED, done.stderr
    assert _summary(out)["status"] == "solved"
    again = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert again.returncode == EXIT_USAGE
    assert again.stderr.startswith("freefloat: error: --out") and "Traceback" not in again.stderr


def test_console_script(tmp_path):
    script = Path(sys.executable).parent / "freefloat"
    if not script.exists():
        pytest.skip(f"console script not installed next to {sys.executable}")
    done = subprocess.run([str(script), "robots"], capture_output=True, text=True, timeout=120)
    assert done.returncode == EXIT_SOLVED
    assert "seed_two_link" in done.stdout
    bad = subprocess.run(
        [str(script), "verify", str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert bad.returncode == EXIT_USAGE


def test_verify_a_robot_from_a_relative_urdf_path(tmp_path, monkeypatch, capsys):
    """The config copied into the results directory no longer sits next to its URDF."""
    folder = tmp_path / "configs"
    folder.mkdir()
    shutil.copyfile(robots.urdf_path("seed_two_link"), folder / "seed.urdf")
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text.replace('library = "seed_two_link"', 'urdf = "seed.urdf"')
    (folder / "seed.toml").write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code = main(["solve", "configs/seed.toml", "--out", "results", "--no-figures", "--quiet"])
    assert code == EXIT_SOLVED
    assert _summary(tmp_path / "results")["config"]["robot"]["urdf"] == str(folder / "seed.urdf")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    capsys.readouterr()
    assert main(["verify", str(tmp_path / "results")]) == EXIT_SOLVED
    assert "agrees with the recorded result" in capsys.readouterr().out


def test_infeasible_problem_exits_1(tmp_path, config):
    """1 s is far too short with |tau| <= 0.01 N m: IPOPT reports infeasibility."""
    text = config.read_text(encoding="utf-8")
    text = text.replace("tf = [0.1, 100]", "tf = 1.0")
    text = text.replace("torque_bounds = [[-10, -8], [10, 8]]", "torque_bounds = [-0.01, 0.01]")
    config.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    assert main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"]) == 1
    data = _summary(out)
    assert data["status"] == "infeasible" and data["success"] is False
    assert data["max_simulation_error"] is None and data["J1"] is None  # not verified
    assert (out / "report.html").is_file()


def test_ctrl_c_inside_ipopt_exits_130_and_keeps_its_results(config, tmp_path, monkeypatch):
    """CasADi catches the KeyboardInterrupt of a Ctrl-C inside IPOPT, which then stops with
    NonIpopt_Exception_Thrown ("failed"); the run must still say "interrupted" and exit 130.

    Measured with a real SIGINT sent to ``freefloat solve`` during IPOPT iterations: exit 1 and
    status "failed" before io/run.py watched for the signal, 130 and "interrupted" after.
    """
    import dataclasses
    import signal

    import freefloat.io.run
    from freefloat._core.status import Status

    real = freefloat.io.run.solve

    def like_casadi(*args, **kwargs):
        result = real(*args, **kwargs)
        # The user presses Ctrl-C inside IPOPT, and CasADi turns it into an IPOPT failure.
        with contextlib.suppress(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        return dataclasses.replace(
            result, status=Status.FAILED, message="NLP on mesh iteration 0: NonIpopt_Exception"
        )

    monkeypatch.setattr(freefloat.io.run, "solve", like_casadi)
    # A shell starts background jobs with SIGINT ignored, and a run respects an ignored SIGINT:
    # give this test Python's own handler whatever launched the suite.
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        out = tmp_path / "out"
        code = main(["solve", str(config), "--out", str(out), "--no-figures", "--quiet"])
        handler_after = signal.getsignal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert code == EXIT_INTERRUPTED
    data = _summary(out)
    assert data["status"] == "interrupted"
    assert data["message"].startswith("interrupted (Ctrl-C): NLP on mesh iteration 0")
    assert handler_after is signal.default_int_handler  # handler restored


def test_an_unknown_frame_gets_a_did_you_mean(tmp_path, capsys):
    text = EXAMPLE.read_text(encoding="utf-8").replace('qf = ["pi/3", "4*pi/5"]\n', "")
    text += '\n[task.end_effector]\nframe = "end_efector"\nposition = [1.0, 0.5]\n'
    path = tmp_path / "typo.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["solve", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == EXIT_USAGE
    error = capsys.readouterr().err
    assert "got 'end_efector'" in error and "Did you mean 'end_effector'?" in error
    assert error.count("\n") == 1  # one line, no traceback
    assert not (tmp_path / "out").exists()
