"""The BLAS thread count under MUMPS: set by the command line, a user's setting respected."""

from __future__ import annotations

import subprocess
import sys

import pytest

from freefloat.nlp import threads


def _run(code: str, env: dict[str, str]) -> str:
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    return result.stdout.strip()


@pytest.fixture
def clean_env():
    import os

    env = {k: v for k, v in os.environ.items() if k != threads.ENVIRONMENT}
    return env


def test_limit_sets_casadis_openblas_to_one_thread(clean_env):
    code = (
        "from freefloat.nlp import threads\n"
        "before = threads.linear_algebra_threads()\n"
        "done = threads.limit_linear_algebra_threads(1)\n"
        "print(before, done, threads.linear_algebra_threads())"
    )
    before, done, after = _run(code, clean_env).split()
    if before == "None":
        pytest.skip("this CasADi build has no OpenBLAS of its own")
    assert done == "True" and after == "1"


def test_a_users_environment_variable_wins(clean_env):
    env = dict(clean_env, OPENBLAS_NUM_THREADS="2")
    code = (
        "from freefloat.nlp import threads\n"
        "print(threads.limit_linear_algebra_threads(1), threads.linear_algebra_threads())"
    )
    done, after = _run(code, env).split()
    if after == "None":
        pytest.skip("this CasADi build has no OpenBLAS of its own")
    assert done == "False" and after == "2"


def test_the_command_line_runs_with_one_thread(clean_env):
    code = (
        "import freefloat.cli as cli\n"
        "from freefloat.nlp import threads\n"
        "cli.main(['--version'])\n"
        "print(threads.linear_algebra_threads())"
    )
    out = _run(code, clean_env).splitlines()[-1]
    if out == "None":
        pytest.skip("this CasADi build has no OpenBLAS of its own")
    assert out == "1"
