"""The figures' helper process that ``freefloat solve`` forks before it solves.

:class:`freefloat.outputs.FigureHelper`: forked before the solve, it imports matplotlib
meanwhile, is handed the run's drawing and draws it. Whatever happens to it, the results
directory must be the one drawn in the one process: the same files, the same bytes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from freefloat import outputs
from freefloat.io.config import load_config
from freefloat.io.run import run_config
from freefloat.io.verify_dir import verify_directory

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"
FIGURES = {
    "joint_angles",
    "joint_rates",
    "angle_errors",
    "rate_errors",
    "torques",
    "base_attitude",
    "mesh_history",
}

pytestmark = pytest.mark.skipif(sys.platform != "linux", reason="the helper forks on Linux only")


@pytest.fixture(scope="module")
def run():
    """The paper's experiment, solved once for this module."""
    return run_config(load_config(EXAMPLE))


@pytest.fixture(scope="module")
def drawn_here(run, tmp_path_factory) -> tuple[dict[str, Path], Path | None]:
    """The figures and the GIF drawn in this process, what every helper path must match."""
    path = tmp_path_factory.mktemp("here")
    return outputs._drawing(path, run, None, animation=True)()


def _images(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in directory.iterdir() if p.suffix in (".png", ".gif")}


def _no_child_left(pid: int) -> bool:
    """Whether ``pid`` is gone and reaped (no zombie)."""
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        return True
    return False


def _fails(self) -> None:
    raise AssertionError("drawn in the parent, not by the helper")


def test_the_helper_draws_what_this_process_draws(run, drawn_here, tmp_path, monkeypatch):
    helper = outputs.FigureHelper()
    pid = helper.pid
    assert pid is not None
    # Forked already: from here on a drawing in this process fails, so what comes back was
    # drawn by the child.
    monkeypatch.setattr(outputs._Drawing, "__call__", _fails)
    with helper:
        assert helper.hand(outputs._drawing(tmp_path, run, None, animation=True))
        files, gif = helper.result(time.monotonic() + 120)
    assert _no_child_left(pid)
    here, here_gif = drawn_here
    assert set(files) == FIGURES
    assert list(files) == list(here)  # the same names, in the same order
    assert all(path == tmp_path / f"{name}.png" for name, path in files.items())
    assert gif == tmp_path / "animation.gif" and here_gif is not None
    assert _images(tmp_path) == _images(here_gif.parent)  # byte for byte
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_a_helper_that_died_leaves_a_complete_directory(run, drawn_here, tmp_path, monkeypatch):
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "auto")
    helper = outputs.FigureHelper()
    pid = helper.pid
    assert pid is not None
    os.kill(pid, signal.SIGKILL)  # dies before it is handed anything (killed, out of memory)
    files = outputs.write_results(tmp_path / "out", run, helper=helper)
    assert _no_child_left(pid)
    _, here_gif = drawn_here
    assert here_gif is not None
    assert _images(tmp_path / "out") == _images(here_gif.parent)  # drawn here instead
    assert {"animation", "report", *FIGURES} <= set(files)
    assert verify_directory(tmp_path / "out").agrees


def test_a_stuck_helper_is_stopped_and_its_work_done_here(run, drawn_here, tmp_path):
    helper = outputs.FigureHelper()
    pid = helper.pid
    assert pid is not None
    os.kill(pid, signal.SIGSTOP)  # never answers
    with helper:
        assert helper.hand(outputs._drawing(tmp_path, run, None, animation=True))
        start = time.monotonic()
        files, gif = helper.result(time.monotonic() + 1.0)
    assert time.monotonic() - start < 60  # gave up at the deadline, then drew here
    assert _no_child_left(pid)
    _, here_gif = drawn_here
    assert here_gif is not None and gif is not None
    assert set(files) == FIGURES
    assert _images(tmp_path) == _images(here_gif.parent)


def test_the_helper_and_this_process_write_the_same_directory(run, tmp_path, monkeypatch):
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "off")
    alone = outputs.write_results(tmp_path / "alone", run)
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "auto")
    helper = outputs.FigureHelper()
    pid = helper.pid
    assert pid is not None
    helped = outputs.write_results(tmp_path / "helped", run, helper=helper)
    assert _no_child_left(pid)
    assert {name: path.name for name, path in helped.items()} == {
        name: path.name for name, path in alone.items()
    }
    names = sorted(p.name for p in (tmp_path / "alone").iterdir())
    assert sorted(p.name for p in (tmp_path / "helped").iterdir()) == names
    assert _images(tmp_path / "helped") == _images(tmp_path / "alone")
    report = (tmp_path / "helped" / "report.html").read_text(encoding="utf-8")
    assert report.count("data:image/png;base64,") >= len(FIGURES)
    assert verify_directory(tmp_path / "helped").agrees


def test_a_drawing_that_does_not_pickle_is_drawn_without_the_helper(
    run, drawn_here, tmp_path, monkeypatch
):
    import dataclasses

    def unpicklable(self):
        return dataclasses.replace(self, label=lambda: "a task of a kind pickle refuses")

    monkeypatch.setattr(outputs._Drawing, "portable", unpicklable)
    helper = outputs.FigureHelper()
    pid = helper.pid
    assert pid is not None
    assert not helper.hand(outputs._drawing(tmp_path / "x", run, None, animation=True))
    assert helper.pid is None and _no_child_left(pid)  # stopped at once
    files = outputs.write_results(tmp_path / "out", run, helper=helper)
    _, here_gif = drawn_here
    assert here_gif is not None
    assert _images(tmp_path / "out") == _images(here_gif.parent)
    assert {"animation", "report", *FIGURES} <= set(files)


def test_ctrl_c_while_the_helper_draws_leaves_nothing(run, tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt  # Ctrl-C while this process writes the data files

    helper = outputs.FigureHelper()
    pid = helper.pid
    assert pid is not None
    monkeypatch.setattr(outputs, "write_data", interrupted)
    with pytest.raises(KeyboardInterrupt):
        outputs.write_results(tmp_path / "out", run, helper=helper)
    assert _no_child_left(pid)  # stopped before the staging directory was removed
    time.sleep(0.5)
    assert list(tmp_path.iterdir()) == []  # no results, no staging, no late file of the child


def test_the_switch_and_threads_turn_the_helper_off(monkeypatch):
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "off")
    with outputs.figure_helper(True) as helper:
        assert helper is None
    monkeypatch.setenv("FREEFLOAT_FIGURE_HELPER", "auto")
    with outputs.figure_helper(False) as helper:
        assert helper is None
    seen = []

    def in_a_thread() -> None:
        with outputs.figure_helper(True) as helper:
            seen.append(helper)

    worker = threading.Thread(target=in_a_thread)
    worker.start()
    worker.join()
    assert seen == [None]  # never forks from a process with another thread


def test_an_unused_helper_is_stopped_and_reaped():
    with outputs.figure_helper(True) as helper:
        if helper is None:
            pytest.skip("this process cannot fork (another thread)")
        pid = helper.pid
        assert pid is not None
    assert helper.pid is None and _no_child_left(pid)


SOLVE = r"""
import json, sys
from freefloat import outputs
from freefloat.cli import main

handed = []
hand = outputs.FigureHelper.hand

def recording(self, drawing):
    handed.append(hand(self, drawing))
    return handed[-1]

outputs.FigureHelper.hand = recording
code = main(sys.argv[1:])
print(json.dumps({"code": code, "handed": handed}))
"""


def _solve(out: Path, switch: str, *flags: str) -> list[bool]:
    env = dict(os.environ, FREEFLOAT_FIGURE_HELPER=switch)
    done = subprocess.run(
        [sys.executable, "-c", SOLVE, "solve", str(EXAMPLE), "--out", str(out), "--quiet", *flags],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    last = json.loads(done.stdout.strip().splitlines()[-1])
    assert last["code"] == 0
    return last["handed"]


def test_solve_draws_the_same_files_with_and_without_the_helper(tmp_path):
    # A fresh interpreter, as on the command line: the helper forked before the solve draws
    # the figures; with the switch off, the one process does.
    assert _solve(tmp_path / "helped", "auto") == [True]
    assert _solve(tmp_path / "alone", "off") == []
    names = sorted(p.name for p in (tmp_path / "alone").iterdir())
    assert sorted(p.name for p in (tmp_path / "helped").iterdir()) == names
    assert {"animation.gif", *(f"{name}.png" for name in FIGURES)} <= set(names)
    assert _images(tmp_path / "helped") == _images(tmp_path / "alone")
    assert verify_directory(tmp_path / "helped").agrees


def test_solve_without_figures_forks_no_helper(tmp_path):
    assert _solve(tmp_path / "out", "auto", "--no-figures") == []
    assert not _images(tmp_path / "out")


def test_a_config_without_figures_stops_the_helper_at_once(tmp_path, capsys):
    from freefloat.cli import main

    config = tmp_path / "seed.toml"
    text = EXAMPLE.read_text(encoding="utf-8")
    config.write_text(text.replace("[output]\n", "[output]\nfigures = false\n"), encoding="utf-8")
    assert load_config(config).output["figures"] is False
    assert main(["solve", str(config), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert not _images(tmp_path / "out")
    with pytest.raises(ChildProcessError):
        os.waitpid(-1, os.WNOHANG)  # no child of this process left, running or zombie
