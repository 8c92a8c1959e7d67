"""Run a sweep: every case once, on a Dask cluster (local by default) or in process.

Execution is Dask's: one task per case (:func:`freefloat.sweep.worker.run_case`), submitted to a
:class:`distributed.Client` and gathered with :func:`distributed.as_completed`. There is no
scheduler or queue of our own. Three ways to get a client:

* default: a :class:`distributed.LocalCluster` of ``workers`` processes with one thread each
  (a CasADi/IPOPT solve holds the GIL and is not thread-safe across one Function's buffers);
* ``workers=1``: no cluster, the cases run one after the other in this process;
* ``client``: an address (``tcp://host:8786``) of a running cluster, or a ``Client``.

Fault tolerance comes from where results live. A worker writes each finished case into its
directory (``cases/<id>/``, ``case.json`` last) and returns the row; the client records the row
in the table as it arrives. A worker that dies loses only the case it was solving: Dask
re-runs that task on another worker (up to ``distributed.scheduler.allowed-failures`` times, 3
by default), after which the case is recorded as an error and the sweep goes on. A case that
raises or does not solve is a row with its status and message, never an exception here.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import time
import uuid
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from freefloat._core.errors import ConfigError, describe, excerpt
from freefloat.io.atomic import write_json
from freefloat.io.rundir import copy_file
from freefloat.sweep.progress import Progress, default_stream
from freefloat.sweep.spec import Case, Sweep
from freefloat.sweep.table import TableWriter
from freefloat.sweep.worker import ERROR, RESULT_COLUMNS, read_marker, run_case

CASES_DIR = "cases"
"""Sub-directory of the sweep's output holding one results directory per case id."""

Task = Callable[[dict[str, Any]], dict[str, Any]]


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did.

    Attributes
    ----------
    directory : Path
        The sweep's output directory.
    rows : list of dict
        One row per case known so far, in sweep order (see :mod:`freefloat.sweep.table`).
    computed : list of str
        Ids of the cases solved by this run.
    skipped : list of str
        Ids of the cases an earlier run had finished (read from their ``case.json``).
    files : dict
        ``csv`` and ``parquet`` table paths.
    elapsed : float
        Wall time of this run, s.
    total : int
        Cases in the sweep (more than ``rows`` after a run with ``limit``).
    """

    directory: Path
    rows: list[dict[str, Any]]
    computed: list[str]
    skipped: list[str]
    files: dict[str, Path]
    elapsed: float
    total: int

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Rows whose status is not ``solved``."""
        return [r for r in self.rows if r.get("status") != "solved"]

    @property
    def success(self) -> bool:
        """True when every case of the sweep is in the table and solved."""
        return len(self.rows) == self.total and not self.failed


def default_workers() -> int:
    """CPUs this process may use (the default number of local workers)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def output_directory(sweep: Sweep, directory: str | Path | None = None) -> Path:
    """``directory``, else the sweep's ``[output] directory``, else ``out/<sweep name>``."""
    if directory is not None:
        return Path(directory)
    if sweep.output.get("directory"):
        return Path(sweep.output["directory"])
    return Path("out") / sweep.path.stem


def run_sweep(
    sweep: Sweep,
    directory: str | Path | None = None,
    *,
    workers: int | None = None,
    client: Any = None,
    figures: bool | None = None,
    retry_failed: bool = False,
    limit: int | None = None,
    force: bool = False,
    progress: bool | TextIO | None = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    task: Task = run_case,
    connect_timeout: float = 30.0,
) -> SweepResult:
    """Run the cases of ``sweep`` that are not finished yet; write their directories and the table.

    Parameters
    ----------
    sweep : Sweep
        From :func:`freefloat.sweep.load_sweep`.
    directory : str or Path, optional
        Output directory (see :func:`output_directory`); created if needed. Running again into
        the same directory skips finished cases.
    workers : int, optional
        Local worker processes (default: the CPUs available, at most one per case to run).
        ``1`` runs in this process without Dask. Ignored with ``client``.
    client : str or distributed.Client, optional
        A running Dask cluster: its scheduler address or a client (left open).
    figures : bool, optional
        PNG figures in each case directory (default: the sweep's ``[output] figures``, false).
    retry_failed : bool
        Solve again the finished cases whose status is not ``solved``.
    limit : int, optional
        Run at most this many of the unfinished cases (a trial run; re-run for the rest).
    force : bool
        Run into a directory that holds another sweep (or other files): this sweep's spec and
        table replace the ones there; finished case directories of identical cases are reused.
    progress : bool or file
        Print the progress line (to standard error, or to the given stream).
    on_row : callable, optional
        Called with each row as it arrives (in this process).
    task : callable
        The function run per case, :func:`~freefloat.sweep.worker.run_case`; tests wrap it.
    connect_timeout : float
        Seconds to wait for the scheduler at a ``client`` address.

    Returns
    -------
    SweepResult

    Raises
    ------
    ConfigError
        For an invalid ``workers``/``limit``, an unusable directory or an unreachable scheduler.
    KeyboardInterrupt
        After writing the table of the cases finished so far (their directories are complete).
    """
    started = time.monotonic()
    if workers is not None and (isinstance(workers, bool) or not int(workers) == workers >= 1):
        raise ConfigError(f"--workers: expected an integer >= 1, got {workers!r}. Fix: e.g. 2.")
    if limit is not None and (isinstance(limit, bool) or not int(limit) == limit >= 0):
        raise ConfigError(f"--max-cases: expected an integer >= 0, got {limit!r}. Fix: e.g. 5.")
    if isinstance(client, str):
        scheduler_address(client)  # refused before the output directory is created
    out = _prepare(output_directory(sweep, directory), sweep, force)
    draw = sweep.output.get("figures", False) if figures is None else figures
    table = TableWriter(out, sweep.columns)
    skipped: list[str] = []
    pending: list[Case] = []
    for case in sweep.cases:
        row = read_marker(out / CASES_DIR / case.id, case.id)
        if row is not None and not (retry_failed and row.get("status") != "solved"):
            table.add(_aligned(row, case, sweep.columns))
            skipped.append(case.id)
        else:
            pending.append(case)
    if limit is not None:
        pending = pending[: int(limit)]
    payloads = [_payload(case, out, draw, retry_failed) for case in pending]
    table.flush()
    stream = (default_stream() if progress is True else progress) if progress else None
    meter = Progress(len(skipped) + len(payloads), len(skipped), stream)
    computed: list[str] = []
    try:
        if payloads:
            meter.start_line()
            with _executor(payloads, workers, client, task, connect_timeout) as results:
                for payload, row in results:
                    table.add(row)
                    if not row.pop("reused", False):
                        computed.append(payload["id"])
                    meter.update(failed=row.get("status") != "solved")
                    if on_row is not None:
                        on_row(row)
    finally:
        files = table.flush()
        meter.close()
    return SweepResult(
        directory=out,
        rows=sorted(table.rows.values(), key=lambda r: r["index"]),
        computed=computed,
        skipped=skipped,
        files=files,
        elapsed=time.monotonic() - started,
        total=len(sweep.cases),
    )


def _prepare(out: Path, sweep: Sweep, force: bool = False) -> Path:
    """Create the output directory with a copy of the sweep file and its list of cases.

    A directory holds one sweep: running the same sweep again (the same cases) resumes it;
    another sweep, or a directory with other files, is refused unless ``force``, so that the
    first sweep's spec and table are not silently replaced.
    """
    out = out.absolute()  # workers may run elsewhere (another cwd, another machine)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: expected a directory, got a file. Fix: choose another.")
    if not force:
        _check_same_sweep(out, sweep)
    try:
        (out / CASES_DIR).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"--out {out}: cannot create it ({error.strerror}).") from None
    copy = out / "sweep.toml"
    if sweep.path.is_file() and not (copy.exists() and copy.samefile(sweep.path)):
        copy_file(sweep.path, out, "sweep.toml")  # a fresh file: never through a planted link
    from freefloat.io.results import versions

    write_json(
        out / "sweep.json",
        {
            "file": str(sweep.path),
            "base": None if sweep.base is None else str(sweep.base),
            "mode": sweep.mode,
            "samples": sweep.samples,
            "seed": sweep.seed,
            "axes": [a.key for a in sweep.axes],
            "columns": list(sweep.columns),
            "cases": [
                {"case": c.id, "index": c.index, "values": c.values, "columns": c.columns}
                for c in sweep.cases
            ],
            "duplicates": sweep.duplicates,
            "versions": versions(),
        },
    )
    return out


def _check_same_sweep(out: Path, sweep: Sweep) -> None:
    """Refuse to run ``sweep`` into a directory that holds another sweep or other files."""
    import json

    try:
        entries = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
    except OSError as error:
        raise ConfigError(f"--out {out}: cannot be read ({error.strerror}).") from None
    if not entries:
        return
    fix = "Fix: choose another --out, or pass --force to make this sweep the directory's sweep"
    try:
        recorded = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
        cases = [c["case"] for c in recorded["cases"]]
        columns = list(recorded["columns"])
    except FileNotFoundError:
        shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
        raise ConfigError(
            f"--out {out}: expected an empty directory or one of this sweep's, got a directory "
            f"with other files ({shown}). {fix} (nothing there is deleted)."
        ) from None
    except (OSError, ValueError, KeyError, TypeError):
        raise ConfigError(
            f"--out {out}: its sweep.json is unreadable, so it cannot be told whether it holds "
            f"this sweep. {fix} (its table and spec are replaced)."
        ) from None
    if cases == [c.id for c in sweep.cases] and columns == list(sweep.columns):
        return
    common = len(set(cases) & {c.id for c in sweep.cases})
    raise ConfigError(
        f"--out {out}: expected this sweep's directory ({len(sweep.cases)} cases) to resume, got "
        f"another sweep's ({recorded.get('file')!r}, {len(cases)} cases, {common} in common). "
        f"{fix} (its table and spec are replaced; finished cases in common are reused)."
    )


def _payload(case: Case, out: Path, figures: bool, rerun: bool) -> dict[str, Any]:
    return {
        "id": case.id,
        "index": case.index,
        "toml": case.toml,
        "path": str(case.config.path),
        "columns": case.columns,
        "directory": str(out / CASES_DIR / case.id),
        "figures": bool(figures),
        "rerun": bool(rerun),
    }


def _aligned(row: dict[str, Any], case: Case, columns: Sequence[str]) -> dict[str, Any]:
    """A recorded row with this sweep's index and axis columns (another sweep may share it)."""
    out = {"case": case.id, "index": case.index, **case.columns}
    out.update({k: row.get(k) for k in RESULT_COLUMNS})
    return {k: out.get(k) for k in ["case", "index", *columns, *RESULT_COLUMNS]}


def task_failed_row(payload: dict[str, Any], error: BaseException) -> dict[str, Any]:
    """The row of a case whose task raised instead of returning a row.

    :func:`~freefloat.sweep.worker.run_case` records a case's own errors itself; this is for the
    rest: a worker that died too often (``KilledWorker``), a cancelled task, a worker without
    freefloat installed, or a custom ``task`` that raised.
    """
    row: dict[str, Any] = {"case": payload["id"], "index": payload["index"], **payload["columns"]}
    row.update(dict.fromkeys(RESULT_COLUMNS))
    row.update(status=ERROR, error=f"task failed: {type(error).__name__}: {error}")
    return row


def _in_process(
    payloads: list[dict[str, Any]], task: Task
) -> Generator[tuple[dict[str, Any], dict[str, Any]], None, None]:
    for payload in payloads:
        try:
            row = task(payload)
        except Exception as error:  # as on a cluster: recorded, and the sweep goes on
            row = task_failed_row(payload, error)
        yield payload, row


@contextlib.contextmanager
def _executor(
    payloads: list[dict[str, Any]],
    workers: int | None,
    client: Any,
    task: Task,
    connect_timeout: float,
) -> Iterator[Generator[tuple[dict[str, Any], dict[str, Any]], None, None]]:
    """(payload, row) pairs as cases finish, from the chosen way of running them.

    On leaving (also by an exception or Ctrl-C) the pairs' generator is closed, which cancels
    the cases a cluster still has, before a local cluster is shut down.
    """
    with contextlib.ExitStack() as stack:
        n = min(workers or default_workers(), len(payloads))
        if client is not None:
            connected = stack.enter_context(_connected(client, connect_timeout))
            results = _on_dask(connected, payloads, task)
        elif n <= 1:
            results = _in_process(payloads, task)
        else:
            from distributed import Client, LocalCluster

            cluster = stack.enter_context(LocalCluster(**local_cluster_options(n)))
            results = _on_dask(stack.enter_context(Client(cluster)), payloads, task)
        try:
            yield results
        finally:
            results.close()


def local_cluster_options(n_workers: int) -> dict[str, Any]:
    """Keyword arguments of the ``LocalCluster`` a sweep starts: ``n_workers`` processes, one
    thread each.

    No dashboard (it needs bokeh); the scheduler's HTTP server (health and metrics routes,
    which it starts even so) on a free port of localhost, not on 8787, which another cluster
    on the machine may hold; quiet logs: a killed worker is reported by its row, not by the
    nanny's warnings on the terminal.
    """
    return {
        "n_workers": n_workers,
        "threads_per_worker": 1,
        "processes": True,
        "dashboard_address": "127.0.0.1:0",
        "scheduler_kwargs": {"dashboard": False},
        "silence_logs": logging.ERROR,
    }


_ADDRESS = re.compile(
    r"(?:tcp://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9._-]*[A-Za-z0-9])?):(\d{1,5})"
)


def scheduler_address(address: object) -> str:
    """``address`` as ``tcp://HOST:PORT``, checked before any connection is tried.

    Dask answers a wrong address late or obscurely: ``tcp://host:99999`` and ``tcp://:8786``
    time out after ``connect_timeout``, ``tcp://host:abc`` raises a bare ValueError,
    ``ucx://`` a TypeError without UCX installed, ``http://`` names Dask's schemes. A sweep
    talks to a plain ``dask scheduler``, which listens on TCP; a ``tls://`` cluster needs a
    security configuration, so connect a :class:`distributed.Client` to it yourself and pass
    that client.

    Raises
    ------
    ConfigError
        Naming ``--scheduler`` for anything but ``[tcp://]HOST:PORT`` with a port in 1..65535.
    """
    expected = "a Dask scheduler address tcp://HOST:PORT (PORT in 1..65535)"
    fix = "give the address `dask scheduler` prints, e.g. tcp://127.0.0.1:8786."
    if not isinstance(address, str):
        raise ConfigError(describe("--scheduler", expected, address, fix))
    match = _ADDRESS.fullmatch(address.strip())
    if match is None:
        scheme = address.split("://", 1)[0] if "://" in address else None
        if scheme is not None and scheme != "tcp":
            fix = (
                f"a sweep connects over tcp:// only, not {scheme}://; for a TLS or UCX cluster "
                "pass a connected distributed.Client to run_sweep(client=...)."
            )
        raise ConfigError(describe("--scheduler", expected, excerpt(address), fix))
    host, port = match.group(1), int(match.group(2))
    if not 1 <= port <= 65535:
        raise ConfigError(
            describe("--scheduler", expected, excerpt(address), f"{port} is no TCP port.")
        )
    return f"tcp://{host}:{port}"


@contextlib.contextmanager
def _connected(client: Any, timeout: float) -> Iterator[Any]:
    if not isinstance(client, str):
        if not (
            callable(getattr(client, "run", None)) and callable(getattr(client, "submit", None))
        ):
            raise ConfigError(
                describe(
                    "run_sweep: client",
                    "a scheduler address (tcp://host:8786) or a distributed.Client",
                    type(client).__name__,
                    "pass the address as a string, or distributed.Client(address).",
                )
            )
        check_workers(client)
        yield client  # the caller's client: left open
        return
    address = scheduler_address(client)
    from distributed import Client

    try:
        connected = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as error:
        raise ConfigError(
            f"--scheduler {client}: cannot connect ({error}). Fix: start one with "
            "`dask scheduler` and workers with `dask worker ADDRESS --nthreads 1`, and give "
            "its address (tcp://host:8786)."
        ) from None
    with connected:
        check_workers(connected)
        yield connected


def check_workers(client: Any) -> dict[str, str | None]:
    """The freefloat version on each worker of ``client``; refuse workers without freefloat.

    A worker that cannot import freefloat cannot even unpickle a case's task (Dask logs the
    error on the worker; the case never finishes), so this asks each worker first, with a probe
    that Dask ships by value. A different version only warns: its numbers may differ.

    Raises
    ------
    ConfigError
        If a worker cannot import freefloat.
    """
    import warnings

    from freefloat._version import __version__

    def probe() -> str | None:  # a local function: pickled by value, runs without freefloat
        try:
            from freefloat._version import __version__ as there
        except ImportError:
            return None
        return there

    found: dict[str, str | None] = client.run(probe)
    missing = sorted(w for w, v in found.items() if v is None)
    if missing:
        raise ConfigError(
            f"--scheduler: workers {missing} cannot import freefloat. Fix: install it on every "
            f'worker (pip install "freefloat[sweep]", version {__version__} as here) and '
            "restart them."
        )
    other = sorted({v for v in found.values() if v != __version__ and v is not None})
    if other:
        warnings.warn(
            f"workers run freefloat {other}, this process {__version__}: results may differ "
            "from a local run.",
            stacklevel=2,
        )
    return found


def _on_dask(
    client: Any, payloads: list[dict[str, Any]], task: Task
) -> Generator[tuple[dict[str, Any], dict[str, Any]], None, None]:
    from asyncio import CancelledError

    from distributed import as_completed

    token = uuid.uuid4().hex[:8]  # keys unique per run: two runs may share one cluster
    futures = {
        client.submit(task, p, key=f"freefloat-case-{p['id']}-{token}", pure=False): p
        for p in payloads
    }
    try:
        for future in as_completed(futures):
            payload = futures[future]
            try:
                row = future.result()
            except (Exception, CancelledError) as error:
                row = task_failed_row(payload, error)
            future.release()  # the row is here: let the worker forget it
            yield payload, row
    finally:
        left = [f for f in futures if not f.done()]
        if left:
            client.cancel(left)


__all__ = [
    "CASES_DIR",
    "SweepResult",
    "check_workers",
    "default_workers",
    "local_cluster_options",
    "output_directory",
    "run_sweep",
    "scheduler_address",
    "task_failed_row",
]
