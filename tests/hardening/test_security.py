"""What a hostile or unlucky input must never do: run code, write outside the results directory,
overwrite a file through a link, or leave a results directory holding parts of two runs.

Each test builds its own reproducer (a shared object whose constructor leaves a mark, a symlink
planted in a results directory, a run interrupted half-way) and checks the outcome on disk.
"""

from __future__ import annotations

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
                ipopt={"linear_solver": "ma27", option: library},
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
