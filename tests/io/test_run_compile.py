"""A config run with ``jit = "auto"`` never waits for the compiler, and says what it does."""

from __future__ import annotations

import os
import time
from pathlib import Path

import freefloat as ff
from freefloat.io.config import load_config
from freefloat.io.run import run_config
from freefloat.transcription import derivatives as node_derivatives

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MEANWHILE = node_derivatives.interim_code(ff.Derivatives())
"""What evaluates the nodes until the compile is ready: TinyCC's code where it is installed."""


def test_a_slow_compile_runs_beside_the_solve_and_is_announced(tmp_path, monkeypatch):
    compiler = tmp_path / "slow-cc"
    compiler.write_text('#!/bin/sh\nsleep 30\nwhile [ "$1" != "-o" ]; do shift; done\n: > "$2"\n')
    compiler.chmod(0o755)
    monkeypatch.setenv("CC", str(compiler))
    monkeypatch.setenv("FREEFLOAT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)  # the seed arm compiles
    monkeypatch.setattr(node_derivatives, "CONCURRENT_COMPILE_CORES", 1)  # cores to spare
    config = load_config(EXAMPLES / "seed_two_link.toml")
    assert config.method.jit == "auto"
    lines: list[str] = []
    run = run_config(config, progress=lines.append)
    assert run.result.status is ff.Status.SOLVED
    assert run.wall_time < 25  # far less than the 30 s compile: the solve did not wait
    assert {row.derivative_code for row in run.result.history} == {MEANWHILE}
    assert any("in the background" in line and "meanwhile" in line for line in lines)
    assert "runs in the background" in lines[-1]


def test_on_a_small_machine_the_compile_starts_after_the_solve(tmp_path, monkeypatch):
    compiler = tmp_path / "slow-cc"
    compiler.write_text('#!/bin/sh\nsleep 30\nwhile [ "$1" != "-o" ]; do shift; done\n: > "$2"\n')
    compiler.chmod(0o755)
    monkeypatch.setenv("CC", str(compiler))
    monkeypatch.setenv("FREEFLOAT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)
    monkeypatch.setattr(node_derivatives, "CONCURRENT_COMPILE_CORES", 10**6)
    lines: list[str] = []
    run = run_config(load_config(EXAMPLES / "seed_two_link.toml"), progress=lines.append)
    assert run.result.status is ff.Status.SOLVED
    assert run.wall_time < 25
    assert {row.derivative_code for row in run.result.history} == {MEANWHILE}
    assert any("after this solve" in line for line in lines)
    assert "runs in the background" in lines[-1]


def test_the_command_line_starts_the_compile_once_its_results_are_written(
    tmp_path, monkeypatch, capsys
):
    from freefloat.cli import main
    from freefloat.transcription import jit

    compiler = tmp_path / "slow-cc"
    compiler.write_text('#!/bin/sh\nsleep 30\nwhile [ "$1" != "-o" ]; do shift; done\n: > "$2"\n')
    compiler.chmod(0o755)
    monkeypatch.setenv("CC", str(compiler))
    monkeypatch.setenv("FREEFLOAT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(node_derivatives, "JIT_AUTO_INSTRUCTIONS", 0)
    monkeypatch.setattr(node_derivatives, "CONCURRENT_COMPILE_CORES", 10**6)
    out = tmp_path / "out"
    # The start is seen in a file: where it can fork, the command line starts the compile from
    # a child process (so that it does not wait for naming the libraries).
    seen = tmp_path / "seen"
    original = jit.start_compile

    def start(*args, **kwargs):
        with seen.open("a") as file:
            file.write(f"{os.getpid()} {(out / 'summary.json').exists()}\n")
        return original(*args, **kwargs)

    monkeypatch.setattr(jit, "start_compile", start)
    forks = node_derivatives._may_fork()
    code = main(["solve", str(EXAMPLES / "seed_two_link.toml"), "--out", str(out), "--no-figures"])
    assert code == 0
    deadline = time.perf_counter() + 30
    while time.perf_counter() < deadline and not seen.exists():
        time.sleep(0.02)
    time.sleep(0.2)  # a second start, if any, would have been written by now
    (line,) = seen.read_text().splitlines()  # started once...
    pid, written = line.split()
    assert written == "True"  # ...after the results were written...
    assert (int(pid) != os.getpid()) is forks  # ...by a child where one can be forked
    assert "when this run has written its results" in capsys.readouterr().out
