"""Re-simulate a results directory written by ``freefloat solve`` (``freefloat verify DIR``)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from freefloat._core.errors import ConfigError, FreefloatError
from freefloat._core.status import Status
from freefloat.io.build import build_robot, build_task, simulation_problem
from freefloat.io.config import load_config
from freefloat.io.rundir import check_manifest
from freefloat.mesh import Mesh
from freefloat.nlp import NLPResult
from freefloat.solution import Solution, build_solution
from freefloat.transcription import Gauss, PhaseValues, Radau, transcribe
from freefloat.verify import Simulation, simulate


@dataclass(frozen=True)
class Verification:
    """Result of re-simulating a results directory.

    Attributes
    ----------
    directory : Path
    simulation : Simulation or None
        None when the files do not belong to one run (nothing was simulated).
    recorded_error : float or None
        ``max_simulation_error`` of summary.json.
    agrees : bool
        The files are those of one complete run (:data:`~freefloat.io.rundir.MANIFEST`) and
        the new simulation error matches the recorded one.
    problems : tuple of str
        Why the files are not one run's (a file changed, missing or unlisted).
    """

    directory: Path
    simulation: Simulation | None
    recorded_error: float | None
    agrees: bool
    problems: tuple[str, ...] = ()


_RUN_FILES = ("config.toml", "solution.json", "summary.json")


def load_solution(directory: str | Path) -> tuple[Solution, dict]:
    """Rebuild the solution saved in ``directory`` (its config.toml and solution.json).

    Returns the solution and the recorded ``summary.json``; :func:`load_run` also gives the
    rebuilt task.

    Raises
    ------
    ConfigError
        If a file is missing, unreadable or inconsistent (values of the wrong type, sizes that do
        not match the mesh or the config's problem); the message names the file and the key.
    """
    solution, summary, _ = load_run(directory)
    return solution, summary


def load_run(directory: str | Path) -> tuple[Solution, dict, Any]:
    """:func:`load_solution`, and the task rebuilt from the run's config (its
    ``simulation_problem`` is what the simulation integrates)."""
    path = _results_directory(directory)
    config = load_config(path / "config.toml")
    data = _json_object(path / "solution.json")
    summary = _json_object(path / "summary.json")
    recorded = summary.get("config", {})
    recorded = recorded.get("robot", {}) if isinstance(recorded, dict) else {}
    robot = _with_recorded_urdfs(config.robot, recorded)
    if robot is not None:
        config = dataclasses.replace(config, robot=robot)
    task = build_task(config, build_robot(config))
    problem = task.problem()
    saved = _SavedPhase(path / "solution.json", data)
    mesh = saved.mesh()
    scheme = saved.scheme()
    try:
        transcription = transcribe(problem, mesh, scheme)
    except FreefloatError as error:
        raise ConfigError(f"{path}/solution.json: its mesh cannot be used ({error}).") from None
    layout = transcription.layout
    phase = layout.phases[0]
    values = saved.values(
        states=(phase.n_state_points, phase.n_states),
        controls=(phase.n_nodes, phase.n_controls),
        parameters=(phase.n_parameters,),
    )
    z = layout.pack([values])
    nlp = NLPResult(
        z=z,
        f=float("nan"),
        g=np.zeros(layout.n_constraints),
        lam_z=np.zeros(layout.n_variables),
        lam_g=np.zeros(layout.n_constraints),
        status=Status.SOLVED,
        message="loaded from " + str(path),
        iterations=0,
        solve_time=0.0,
        stats={},
    )
    return build_solution(transcription, nlp), summary, task


def _results_directory(directory: str | Path) -> Path:
    """``directory`` if it holds the files of a run; else a ConfigError saying what is missing."""
    path = Path(directory)
    if not path.is_dir():
        raise ConfigError(
            f"{path}: expected a freefloat results directory, got "
            + ("a file" if path.exists() else "nothing there")
            + ". Fix: pass the --out directory of `freefloat solve`."
        )
    for name in _RUN_FILES:
        if not (path / name).is_file():
            raise ConfigError(
                f"{path}: expected a freefloat results directory with {name}, which is missing. "
                "Fix: pass the --out directory of `freefloat solve`."
            )
    return path


def _json_object(file: Path) -> dict[str, Any]:
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise ConfigError(f"{file}: unreadable ({str(error)[:200]}).") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{file}: expected a JSON object, got {type(data).__name__}.")
    return data


def _urdf_paths(robot: Any) -> list[Any]:
    """The URDF paths of a ``[robot]`` section: ``urdf``, then each arm's, in order."""
    if not isinstance(robot, dict):
        return []
    paths = [robot["urdf"]] if "urdf" in robot else []
    arms = robot.get("arms")
    if isinstance(arms, list):
        paths += [arm.get("urdf") if isinstance(arm, dict) else None for arm in arms]
    return paths


def _with_recorded_urdfs(robot: dict[str, Any], recorded: Any) -> dict[str, Any] | None:
    """``robot`` with the URDF paths resolved when the run was solved, when its own are gone.

    A relative URDF path in the copied config.toml points next to the results directory, not
    next to the original config. Only the paths change: the bus, the mounts, the prefixes and
    every other key of the section stay as written (replacing the section would verify another
    robot). ``None`` when there is nothing to replace.
    """
    ours, theirs = _urdf_paths(robot), _urdf_paths(recorded)
    if (
        not ours
        or len(ours) != len(theirs)
        or all(isinstance(p, str) and Path(p).is_file() for p in ours)
        or not all(isinstance(p, str) and Path(p).is_file() for p in theirs)
    ):
        return None
    out = dict(robot)
    if "urdf" in out:
        out["urdf"], theirs = theirs[0], theirs[1:]
    if isinstance(out.get("arms"), list):
        out["arms"] = [{**arm, "urdf": path} for arm, path in zip(out["arms"], theirs, strict=True)]
    return out


class _SavedPhase:
    """Typed reading of solution.json, each mistake named ``file:key``."""

    def __init__(self, file: Path, data: dict[str, Any]) -> None:
        self.file = file
        self.data = data

    def fail(self, key: str, expected: str, given: object) -> ConfigError:
        text = repr(given)
        shown = text if len(text) <= 120 else f"{text[:120]}... ({len(text)} characters)"
        return ConfigError(
            f"{self.file}:{key}: expected {expected}, got {shown}. "
            "Fix: solve again; this file was damaged or edited by hand."
        )

    def get(self, key: str) -> Any:
        if key not in self.data:
            raise self.fail(key, "a value", "<missing>")
        return self.data[key]

    def number(self, key: str) -> float:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
            raise self.fail(key, "a finite number", value)
        return float(value)

    def array(self, key: str, shape: tuple[int, ...]) -> np.ndarray:
        value = self.get(key)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise self.fail(key, f"numbers of shape {shape}", value) from None
        if array.size == 0 and 0 in shape:
            array = array.reshape(shape)
        if array.shape != shape:
            raise self.fail(key, f"an array of shape {shape}", f"shape {array.shape}")
        if not np.all(np.isfinite(array)):
            raise self.fail(key, "finite numbers", "NaN or infinity")
        return array

    def mesh(self) -> Mesh:
        breakpoints, degrees = self.get("breakpoints"), self.get("degrees")
        if not isinstance(breakpoints, list) or not all(
            isinstance(b, int | float) and not isinstance(b, bool) for b in breakpoints
        ):
            raise self.fail("breakpoints", "a list of numbers", breakpoints)
        if not isinstance(degrees, list) or not all(
            isinstance(d, int) and not isinstance(d, bool) for d in degrees
        ):
            raise self.fail("degrees", "a list of integers", degrees)
        try:
            return Mesh(tuple(float(b) for b in breakpoints), tuple(degrees))
        except FreefloatError as error:
            raise ConfigError(f"{self.file}: its mesh is invalid ({error}).") from None

    def scheme(self) -> Radau | Gauss:
        name = self.get("scheme")
        if name not in ("radau", "gauss"):
            raise self.fail("scheme", "'radau' or 'gauss'", name)
        return Gauss() if name == "gauss" else Radau()

    def values(
        self, *, states: tuple[int, int], controls: tuple[int, int], parameters: tuple[int]
    ) -> PhaseValues:
        """The saved values, checked against the shapes the mesh and the problem give."""
        t0, tf = self.number("t0"), self.number("tf")
        if not tf > t0:
            raise self.fail("tf", f"a final time after t0 = {t0:g}", tf)
        return PhaseValues(
            t0=t0,
            tf=tf,
            states=self.array("states", states),
            controls=self.array("controls", controls),
            parameters=self.array("parameters", parameters),
        )


def verify_directory(directory: str | Path, *, rtol: float = 0.05) -> Verification:
    """Check that the files are one run's, simulate the saved solution again, compare errors.

    The files are first checked against the run's manifest (:func:`~freefloat.io.rundir.
    check_manifest`): a config.toml, solution.json or summary.json changed after the run, or
    from another run, makes ``agrees`` False and nothing is simulated. ``agrees`` is True when
    the new maximum error matches the recorded one within ``rtol`` (relative) or both are below
    1e-9.
    """
    path = _results_directory(directory)
    problems = tuple(check_manifest(path, _RUN_FILES))
    if problems:
        summary = _json_object(path / "summary.json")
        return Verification(path, None, _recorded(summary), False, problems)
    solution, summary, task = load_run(path)
    sim = simulate(solution, simulation_problem(task))
    recorded = _recorded(summary)
    if recorded is None:
        agrees = False
    else:
        agrees = (
            abs(sim.max_error - recorded) <= rtol * max(abs(recorded), 1e-9)
            or max(sim.max_error, recorded) < 1e-9
        )
    return Verification(path, sim, recorded, bool(agrees))


def _recorded(summary: dict[str, Any]) -> float | None:
    value = summary.get("max_simulation_error")
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)
