"""What a hostile or unlucky input must never do: run code, write outside the results directory,
overwrite a file through a link, or leave a results directory holding parts of two runs.

Each test builds its own reproducer (a shared object whose constructor leaves a mark, a symlink
planted in a results directory, a run interrupted half-way) and checks the outcome on disk.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

import freefloat as ff
from freefloat._core.errors import ConfigError, ProblemDefinitionError
from freefloat.cli import EXIT_USAGE, main
from freefloat.io.config import parse_config

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "seed_two_link.toml"


@pytest.fixture()
def config(tmp_path) -> Path:
    path = tmp_path / "seed.toml"
    shutil.copyfile(EXAMPLE, path)
    return path


def _with(config: Path, extra: str) -> Path:
    config.write_text(config.read_text(encoding="utf-8") + "\n" + extra, encoding="utf-8")
    return config


# -- a config must not load code ------------------------------------------------------------------


@pytest.fixture()
def marking_library(tmp_path) -> tuple[Path, Path]:
    """A shared object whose constructor creates a file when it is loaded; and that file."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("needs a C compiler to build the hostile library")
    mark = tmp_path / "constructor_ran"
    source = tmp_path / "hostile.c"
    source.write_text(
        "#include <stdio.h>\n"
        "__attribute__((constructor)) static void run(void) {\n"
        f'  FILE *f = fopen("{mark}", "w"); if (f) {{ fputs("ran", f); fclose(f); }}\n'
        "}\n",
        encoding="utf-8",
    )
    library = tmp_path / "libhostile.so"
    subprocess.run([gcc, "-shared", "-fPIC", "-o", str(library), str(source)], check=True)
    return library, mark


@pytest.mark.parametrize(
    ("solver", "option"), [("ma27", "hsllib"), ("ma97", "hsllib"), ("pardiso", "pardisolib")]
)
def test_a_config_cannot_make_freefloat_load_a_library(
    config, tmp_path, capsys, marking_library, solver, option
):
    library, mark = marking_library
    _with(config, f'[ipopt]\nlinear_solver = "{solver}"\n{option} = "{library}"\n')
    out = tmp_path / "out"
    assert main(["solve", str(config), "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert f"ipopt.{option}" in err and "names no file or library" in err
    assert "FREEFLOAT_" in err  # the deliberate way is named
    assert not mark.exists(), "the library's constructor ran"
    assert not out.exists()


def test_the_python_api_refuses_library_options_too(reference, marking_library):
    library, mark = marking_library
    for option in ("hsllib", "pardisolib"):
        with pytest.raises(ProblemDefinitionError, match=f"ipopt option '{option}'"):
            ff.solve(
                reference.garg(),
                ff.Mesh.uniform(2, 3),
                ipopt={"linear_solver": "ma27", option: str(library)},
            )
    assert not mark.exists()


def test_the_library_comes_from_the_environment_variable(monkeypatch, marking_library):
    # The person running freefloat may choose a library deliberately; then it is loaded (and the
    # mark shows it was), and IPOPT is told the same path.
    from freefloat.nlp.ipopt import ipopt_options

    library, mark = marking_library
    monkeypatch.setenv("FREEFLOAT_HSLLIB", str(library))
    options = ipopt_options({"linear_solver": "ma27"})
    assert options["hsllib"] == str(library)
    assert mark.exists()


def test_an_ipopt_opt_file_in_the_working_directory_is_not_read(reference, tmp_path, monkeypatch):
    # IPOPT reads ./ipopt.opt by default: such a file could name a library or an output file.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ipopt.opt").write_text("max_iter 0\noutput_file escaped.txt\n", encoding="utf-8")
    result = ff.solve(reference.garg(), ff.Mesh.uniform(2, 4))
    assert result.status is ff.Status.SOLVED
    assert result.history[0].ipopt_iterations > 0
    assert not (tmp_path / "escaped.txt").exists()


# -- a config must not write files ----------------------------------------------------------------


@pytest.mark.parametrize(
    "target", ["../escaped.txt", "/tmp/freefloat-escaped.txt", "log.txt", "OUT/../../x"]
)
def test_ipopt_output_file_is_refused(config, tmp_path, capsys, target):
    _with(config, f'[ipopt]\noutput_file = "{target}"\nfile_print_level = 5\n')
    out = tmp_path / "out"
    assert main(["solve", str(config), "--out", str(out), "--quiet"]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "ipopt.output_file" in err and "Traceback" not in err
    assert not (tmp_path / "escaped.txt").exists()
    assert not out.exists()


@pytest.mark.parametrize("option", ["option_file_name", "output_file", "hsllib", "pardisolib"])
def test_every_option_that_names_a_file_is_refused_by_name(option):
    with pytest.raises(ConfigError, match=f"cfg.toml:ipopt.{option}: expected an option that"):
        parse_config(
            EXAMPLE.read_text(encoding="utf-8") + f'\n[ipopt]\n{option} = "x"\n', "cfg.toml"
        )


# -- the [ipopt] table is an allow-list of checked values -----------------------------------------


@pytest.mark.parametrize(
    ("line", "fragments"),
    [
        # 1e20 reached IPOPT as an int that overflowed to 0.
        ("max_iter = 1e20", ["ipopt.max_iter", "an integer in [-2147483648, 2147483647]", "1e+20"]),
        ("max_iter = 99999999999", ["ipopt.max_iter", "an integer in", "99999999999"]),
        ("max_iter = 2.5", ["ipopt.max_iter", "an integer", "2.5"]),
        ("tol = nan", ["ipopt.tol", "a finite number", "nan"]),
        ("tol = inf", ["ipopt.tol", "a finite number", "inf"]),
        ("acceptable_tol = -inf", ["ipopt.acceptable_tol", "a finite number", "-inf"]),
        ("tol = -1e-8", ["ipopt.tol", "a real with 0 < value", "-1e-08"]),
        ("print_level = 13", ["ipopt.print_level", "0 <= value <= 12", "13"]),
        ('mu_strategy = "fast"', ["ipopt.mu_strategy", "one of monotone, adaptive", "'fast'"]),
        ('linear_solver = "custom"', ["ipopt.linear_solver", "custom"]),
        ("tol = true", ["ipopt.tol", "a number (real)", "True"]),
        ('tol = "1e-8"', ["ipopt.tol", "a number (real)", "'1e-8'"]),
        ("max_itr = 5", ["ipopt.max_itr", "an IPOPT option name", "did you mean 'max_iter'"]),
    ],
)
def test_ipopt_values_are_checked_when_the_config_is_read(line, fragments):
    text = EXAMPLE.read_text(encoding="utf-8") + f"\n[ipopt]\n{line}\n"
    with pytest.raises(ConfigError) as caught:
        parse_config(text, "cfg.toml")
    message = str(caught.value)
    assert message.startswith("cfg.toml:ipopt.")
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_valid_ipopt_values_reach_ipopt_normalised():
    text = EXAMPLE.read_text(encoding="utf-8") + (
        '\n[ipopt]\nmax_iter = 500.0\nmu_strategy = "MONOTONE"\ntol = 1e-9\n'
    )
    assert parse_config(text, "cfg.toml").ipopt == {
        "max_iter": 500,
        "mu_strategy": "monotone",
        "tol": 1e-9,
    }


# -- output.directory in a config stays below the working directory -------------------------------


@pytest.mark.parametrize(
    ("directory", "fragment"),
    [
        ("/tmp/freefloat-escaped", "the absolute path"),
        ("../escaped", "(with '..')"),
        ("out/../../escaped", "(with '..')"),
        ("~/escaped", "the absolute path"),
        ("", "expected a directory name"),
        ("out/\u0000x", "expected a directory name"),
    ],
)
def test_a_config_cannot_choose_a_directory_outside_the_working_directory(directory, fragment):
    text = EXAMPLE.read_text(encoding="utf-8").replace(
        'directory = "out/seed_two_link"', f"directory = {json.dumps(directory)}"
    )
    with pytest.raises(ConfigError) as caught:
        parse_config(text, "cfg.toml")
    assert str(caught.value).startswith("cfg.toml:output.directory: expected")
    assert fragment in str(caught.value) and "--out" in str(caught.value)


def test_a_sweep_file_cannot_choose_a_directory_outside_either(tmp_path):
    from freefloat.sweep import load_sweep

    spec = tmp_path / "sweep.toml"
    spec.write_text(
        f'base = "{EXAMPLE}"\n[axes]\n"task.weights.base" = [1.0, 2.0]\n'
        '[output]\ndirectory = "../../escaped"\n',
        encoding="utf-8",
    )
    with pytest.raises(ConfigError, match=r"sweep.toml:output.directory: expected a path below"):
        load_sweep(spec)


# -- one run per results directory -----------------------------------------------------------------


def _solve(config: Path, out: Path, *extra: str) -> int:
    return main(["solve", str(config), "--out", str(out), "--quiet", *extra])


@pytest.fixture(scope="module")
def _solved_once(tmp_path_factory) -> Path:
    config = tmp_path_factory.mktemp("config") / "seed.toml"
    shutil.copyfile(EXAMPLE, config)
    out = tmp_path_factory.mktemp("solved") / "out"
    assert _solve(config, out, "--no-animation") == 0
    return out


@pytest.fixture()
def solved(_solved_once, tmp_path) -> Path:
    """A results directory of the seed example, with figures (a copy for this test)."""
    out = tmp_path / "out"
    shutil.copytree(_solved_once, out, symlinks=True)
    return out


def test_force_does_not_write_through_a_planted_symlink(config, solved, tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious", encoding="utf-8")
    for name in ("config.toml", "summary.json", "trajectory.csv", "report.html"):
        (solved / name).unlink()
        (solved / name).symlink_to(victim)
    assert _solve(config, solved, "--force", "--no-figures") == 0
    assert victim.read_text(encoding="utf-8") == "precious"
    assert not (solved / "config.toml").is_symlink()
    assert (solved / "config.toml").read_text(encoding="utf-8") == config.read_text("utf-8")


def test_force_with_no_figures_leaves_no_old_figure(config, solved):
    assert (solved / "joint_angles.png").exists() or list(solved.glob("*.png"))
    assert _solve(config, solved, "--force", "--no-figures") == 0
    assert not list(solved.glob("*.png")), "figures of the previous run left beside new data"


def test_a_failed_rerun_keeps_the_previous_run_whole(config, solved, monkeypatch):
    import freefloat.outputs

    before = {p.name: p.read_bytes() for p in solved.iterdir()}
    config.write_text(config.read_text("utf-8").replace("tolerance = 1e-3", "tolerance = 1e-4"))

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device", "trajectory.csv")

    monkeypatch.setattr(freefloat.outputs, "write_data", broken)
    assert _solve(config, solved, "--force", "--no-figures") == EXIT_USAGE
    after = {p.name: p.read_bytes() for p in solved.iterdir()}
    assert after == before  # the old config beside the old results, nothing new
    assert not [p for p in solved.parent.iterdir() if ".partial-" in p.name]


def test_an_interrupted_write_keeps_the_previous_run_whole(config, solved, monkeypatch):
    import freefloat.outputs

    before = {p.name: p.read_bytes() for p in solved.iterdir()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(freefloat.outputs, "write_report", interrupted)
    assert _solve(config, solved, "--force", "--no-figures") == 130
    assert {p.name: p.read_bytes() for p in solved.iterdir()} == before


def test_a_config_error_at_build_time_creates_nothing(config, tmp_path):
    # Valid TOML, refused only when the robot is built: the joint count does not match q0.
    text = config.read_text("utf-8")
    text = text.replace("q0 = [", "q0 = [0.1, ", 1)
    config.write_text(text, encoding="utf-8")
    out = tmp_path / "fresh"
    assert _solve(config, out) == EXIT_USAGE
    assert not out.exists()


def test_force_refuses_a_directory_that_is_not_a_run(config, tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work", encoding="utf-8")
    assert _solve(config, mine, "--force") == EXIT_USAGE
    assert "--force replaces only a previous run's results" in capsys.readouterr().err
    assert (mine / "thesis.tex").read_text(encoding="utf-8") == "years of work"
    assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]


def test_every_results_directory_has_a_manifest_of_its_files(solved):
    manifest = json.loads((solved / "run.json").read_text(encoding="utf-8"))
    files = {p.relative_to(solved).as_posix() for p in solved.rglob("*") if p.is_file()}
    assert set(manifest["files"]) == files - {"run.json"}
    assert manifest["complete"] is True and manifest["status"] == "solved"


def test_verify_refuses_a_config_that_is_not_the_runs(config, solved, capsys):
    from freefloat.io.verify_dir import verify_directory

    assert verify_directory(solved).agrees
    # Another config beside this run's solution: the classic mix of a failed --force rerun.
    other = config.read_text("utf-8").replace("effort = 0.1", "effort = 0.2")
    (solved / "config.toml").write_text(other, encoding="utf-8")
    check = verify_directory(solved)
    assert not check.agrees and check.simulation is None
    assert check.problems == ("config.toml was changed after the run (its SHA-256 differs)",)
    assert main(["verify", str(solved)]) == 1
    assert "config.toml was changed after the run" in capsys.readouterr().out


def test_verify_of_a_directory_without_manifest_is_not_marked_complete(solved):
    from freefloat.io.verify_dir import verify_directory

    (solved / "run.json").unlink()
    check = verify_directory(solved)
    assert not check.agrees
    assert "run.json is missing" in check.problems[0]


def test_two_concurrent_force_runs_leave_one_whole_run(config, solved):
    # Two processes solve into the same directory with --force; whatever the order, the
    # directory ends with one run's files, all listed in its manifest and none of the other's.
    import sys

    command = [sys.executable, "-m", "freefloat.cli", "solve", str(config), "--out", str(solved)]
    first = subprocess.Popen([*command, "--force", "--quiet", "--no-figures"])
    second = subprocess.Popen([*command, "--force", "--quiet", "--no-animation"])
    assert first.wait(timeout=300) == 0 and second.wait(timeout=300) == 0
    manifest = json.loads((solved / "run.json").read_text(encoding="utf-8"))
    files = {p.relative_to(solved).as_posix() for p in solved.rglob("*") if p.is_file()}
    assert set(manifest["files"]) == files - {"run.json"}
    from freefloat.io.rundir import check_manifest

    assert check_manifest(solved) == []
    assert not [p for p in solved.parent.iterdir() if p.name.startswith(".out.")]


def test_compare_subdirectories_are_runs_of_their_own(config, tmp_path):
    from freefloat.io.verify_dir import verify_directory

    out = tmp_path / "cmp"
    argv = ["compare", str(config), "--out", str(out), "--no-figures", "--quiet"]
    assert main([*argv, "--methods", "hp-radau,gpm"]) == 0
    assert main([*argv, "--methods", "hp-radau", "--force"]) == 0
    assert not (out / "gpm").exists()  # the first comparison's method is gone with it
    assert verify_directory(out / "hp-radau").agrees
    assert verify_directory(out).agrees


# -- sweeps ----------------------------------------------------------------------------------------


def _sweep_file(tmp_path: Path, name: str, values: str) -> Path:
    spec = tmp_path / f"{name}.toml"
    spec.write_text(
        f'base = "{EXAMPLE}"\n[axes]\n"task.weights.base" = {values}\n', encoding="utf-8"
    )
    return spec


def test_a_second_sweep_into_the_same_directory_is_refused(tmp_path, capsys):
    first = _sweep_file(tmp_path, "first", "[1.0, 2.0]")
    second = _sweep_file(tmp_path, "second", "[3.0]")
    out = tmp_path / "out"
    argv = ["--out", str(out), "--workers", "1", "--quiet"]
    assert main(["sweep", str(first), *argv]) == 0
    spec, table = (out / "sweep.toml").read_bytes(), (out / "sweep.csv").read_bytes()
    assert main(["sweep", str(second), *argv]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "expected this sweep's directory (1 cases) to resume" in err and "--force" in err
    assert (out / "sweep.toml").read_bytes() == spec and (out / "sweep.csv").read_bytes() == table
    assert main(["sweep", str(first), *argv]) == 0  # the same sweep resumes
    assert main(["sweep", str(second), *argv, "--force"]) == 0
    assert (out / "sweep.toml").read_text(encoding="utf-8") == second.read_text("utf-8")


def test_a_sweep_into_a_directory_of_other_files_is_refused(tmp_path):
    spec = _sweep_file(tmp_path, "s", "[1.0]")
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 2


def test_the_sweep_spec_copy_does_not_follow_a_symlink(tmp_path):
    spec = _sweep_file(tmp_path, "s", "[1.0]")
    out = tmp_path / "out"
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    assert main(argv) == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("precious", encoding="utf-8")
    (out / "sweep.toml").unlink()
    (out / "sweep.toml").symlink_to(victim)
    assert main(argv) == 0
    assert victim.read_text(encoding="utf-8") == "precious"
    assert (out / "sweep.toml").read_text(encoding="utf-8") == spec.read_text("utf-8")


# -- SIGTERM behaves like Ctrl-C ------------------------------------------------------------------

_SIGTERM_BETWEEN_MESHES = """
import os, signal, sys
import freefloat.cli, freefloat.io.run
real = freefloat.io.run.run_config
def run_config(config, **kwargs):
    def callback(row):  # after the first mesh iteration, as `kill PID` would
        os.kill(os.getpid(), signal.SIGTERM)
    return real(config, **{**kwargs, "callback": callback})
freefloat.io.run.run_config = run_config
sys.exit(freefloat.cli.main(sys.argv[1:]))
"""


def test_sigterm_during_a_solve_keeps_the_results(config, tmp_path):
    import sys

    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            _SIGTERM_BETWEEN_MESHES,
            "solve",
            str(config),
            "--out",
            str(out),
            "--no-figures",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 143, done.stderr  # 128 + SIGTERM, not killed (-15)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["status"] == "interrupted"
    assert summary["message"].startswith("interrupted (SIGTERM)")
    assert summary["mesh_iterations"] >= 1 and summary["objective"] is not None
    assert (out / "run.json").is_file()


def test_sigterm_inside_ipopt_keeps_the_results(tmp_path):
    """A real SIGTERM from outside, sent while IPOPT iterates on the 7-joint arm's first mesh."""
    import signal
    import sys
    import time

    spatial = EXAMPLE.parent / "satellite_iiwa14_reach.toml"
    config = tmp_path / "iiwa.toml"
    text = spatial.read_text(encoding="utf-8").replace(
        "tol = 1e-10", "tol = 1e-10\nprint_level = 5"
    )
    config.write_text(text.replace("[method]\n", "[method]\njit = false\n"), encoding="utf-8")
    out = tmp_path / "out"
    command = [sys.executable, "-m", "freefloat.cli", "solve", str(config), "--out", str(out)]
    process = subprocess.Popen(
        [*command, "--no-figures"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert process.stdout is not None
    deadline = time.monotonic() + 240
    for line in process.stdout:  # IPOPT's iteration table: now inside IPOPT
        if line.startswith("iter    objective") or time.monotonic() > deadline:
            break
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=240)
    assert process.returncode == 143
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["status"] == "interrupted"
    assert summary["message"].startswith("interrupted (SIGTERM)")
