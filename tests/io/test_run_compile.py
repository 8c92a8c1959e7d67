"""A config run with ``jit = "auto"`` never waits for the compiler, and says what it does."""

from __future__ import annotations

from pathlib import Path

import freefloat as ff
from freefloat.io.config import load_config
from freefloat.io.run import run_config
from freefloat.transcription import derivatives as node_derivatives

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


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
    assert {row.derivative_code for row in run.result.history} == {"vm"}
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
    assert {row.derivative_code for row in run.result.history} == {"vm"}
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
    seen: list[bool] = []
    original = jit.start_compile

    def start(*args, **kwargs):
        seen.append((out / "summary.json").exists())
        return original(*args, **kwargs)

    monkeypatch.setattr(jit, "start_compile", start)
    code = main(["solve", str(EXAMPLES / "seed_two_link.toml"), "--out", str(out), "--no-figures"])
    assert code == 0
    assert seen == [True]  # started once, after the results were written
    assert "when this run has written its results" in capsys.readouterr().out
