"""The README is true as written, in order.

Every Python snippet of ``README.md`` runs on its own; every ``freefloat`` line of its
command-line block runs, in order, in one working directory where the Makefile's ``demo`` target
has already written its results; its ``make`` lines name targets the Makefile has; and it links
nothing outside the repository.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
MAKEFILE = ROOT / "Makefile"

FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)
"""A fenced code block: (language, body)."""

SHELL = {"sh", "bash", "console", "shell"}
SNIPPET_TIMEOUT = 120
COMMAND_TIMEOUT = 180


def _blocks(language: set[str]) -> list[str]:
    text = README.read_text(encoding="utf-8")
    return [body for lang, body in FENCE.findall(text) if lang in language]


def _shell_lines() -> list[list[str]]:
    """Every command of the README's shell blocks, split as a shell would (comments dropped)."""
    lines = []
    for block in _blocks(SHELL):
        for line in block.splitlines():
            words = shlex.split(line.removeprefix("$ "), comments=True)
            if words:
                lines.append(words)
    return lines


def _freefloat() -> list[str]:
    """The command line of the installed ``freefloat``, the one of the running interpreter."""
    script = Path(sys.executable).parent / "freefloat"
    if script.exists():
        return [str(script)]
    return [sys.executable, "-m", "freefloat.cli"]


def _run(words: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        words, cwd=cwd, capture_output=True, text=True, timeout=COMMAND_TIMEOUT, check=False
    )


def _demo_commands() -> list[list[str]]:
    """The ``freefloat`` lines of the Makefile's ``demo`` recipe, ``$(BIN)/`` stripped."""
    recipe, inside = [], False
    for line in MAKEFILE.read_text(encoding="utf-8").splitlines():
        if re.match(r"^demo\s*:", line):
            inside = True
        elif inside and line.startswith("\t"):
            recipe.append(shlex.split(line.strip()))
        elif inside:
            break
    return [words for words in recipe if words and words[0].endswith("/freefloat")]


def test_readme_has_python_snippets_and_a_command_line_block():
    assert len(_blocks({"python"})) >= 2
    assert any(words[0].endswith("freefloat") for words in _shell_lines())


@pytest.mark.parametrize("index", range(len(_blocks({"python"}))))
def test_python_snippet_runs_on_its_own(index, tmp_path):
    code = _blocks({"python"})[index]
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=SNIPPET_TIMEOUT,
        check=False,
    )
    assert done.returncode == 0, f"README snippet {index} failed:\n{code}\n{done.stderr}"


def test_make_lines_name_makefile_targets():
    targets = set(re.findall(r"^([\w-]+)\s*:", MAKEFILE.read_text(encoding="utf-8"), re.M))
    makes = [words for words in _shell_lines() if words[0] == "make"]
    assert makes, "the README's set-up block runs `make demo`"
    for words in makes:
        assert words[1] in targets, f"`{shlex.join(words)}`: no such Makefile target"
    text = README.read_text(encoding="utf-8")
    for target in re.findall(r"`make (\w[\w-]*)`", text):
        assert target in targets, f"`make {target}`: no such Makefile target"


@pytest.mark.slow
def test_command_line_block_runs_in_order_after_the_demo(tmp_path):
    """``make demo``, then the README's ``freefloat`` lines, top to bottom, in one directory.

    The demo runs without figures (it only has to leave its results directory behind); the
    README's lines run as written, with the ``freefloat`` of this interpreter.
    """
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    demo = _demo_commands()
    assert demo, "the Makefile's demo target runs freefloat"
    for words in demo:
        done = _run([*_freefloat(), *words[1:], "--no-figures"], tmp_path)
        assert done.returncode == 0, f"demo `{shlex.join(words)}`:\n{done.stdout}\n{done.stderr}"
    assert (tmp_path / "out" / "seed_two_link" / "summary.json").is_file()

    commands = [words for words in _shell_lines() if words[0].endswith("freefloat")]
    assert len(commands) >= 5
    for words in commands:
        assert words[0] == ".venv/bin/freefloat", "the README runs the project's .venv"
        done = _run([*_freefloat(), *words[1:]], tmp_path)
        assert done.returncode == 0, f"`{shlex.join(words)}`:\n{done.stdout}\n{done.stderr}"

    # "A results directory holds `summary.json`, ..., `animation.gif` and an offline
    # `report.html`": the one the README's solve wrote does.
    text = README.read_text(encoding="utf-8")
    paragraph = text[text.index("A results directory holds") :].split("\n\n")[0]
    named = re.findall(r"`([\w.]+\.\w+)`", paragraph)
    assert "report.html" in named
    out = tmp_path / "out" / "seed"
    for name in named:
        assert (out / name).is_file(), f"{out} has no {name}"


def test_readme_links_stay_inside_the_repository():
    text = README.read_text(encoding="utf-8")
    assert not re.findall(r"https?://\S+", text)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        path = target.split("#")[0]
        assert not re.match(r"^[a-z][a-z0-9+.-]*:", path), f"link outside the repository: {target}"
        assert (ROOT / path).exists(), f"README links to {target}, which is not in the repository"
