"""Parameter sweeps and Monte Carlo runs of a scenario case, on local cores or a Dask cluster.

A sweep is a list of *runs*; each run is one scenario case with overrides applied
(:func:`twodof.scenario.loading.load_case`, then :func:`twodof.scenario.resolve.resolve_case`) and
gives one
row: the run index, the overrides, the status (``completed``, ``diverged`` or ``failed``),
the error text and every metric of the case. Runs are planned in the client from the
``--vary`` specifications and the seed, so the same seed gives the same runs whatever
executes them, and each run is deterministic, so the table is the same for one process, a
local process pool or a ``dask.distributed`` cluster.

Workers receive the scenario path, the case and the overrides — never FMU instances — and
keep one :class:`~twodof.cosim.pool.InstancePool` per thread: each FMU file is extracted once
per worker and its instances are reset and reused between runs.

Results are appended to ``runs.jsonl`` as each run finishes and the table is rewritten as
``sweep.csv`` and ``sweep.parquet`` (at most once a second, and at the end, also after an
interruption), so an interrupted sweep keeps what it finished; ``resume`` skips those runs.
"""

from __future__ import annotations

import contextlib
import importlib.util
import itertools
import json
import logging
import math
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from twodof.cosim.isolated import die_with_parent
from twodof.errors import ConfigError, ResultWriteError, RunTimeoutError, TwodofError
from twodof.results.safe_files import DirectoryLock, append_block, make_directory, read_jsonl

_log = logging.getLogger("twodof")

__all__ = ["MAX_BATCH", "SweepResult", "Variation", "batches", "parse_vary", "plan_runs",
           "run_batch", "run_one", "run_sweep"]

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_GRID = re.compile(rf"^({_NUMBER}):({_NUMBER}):(\d+)$")
_DIST = re.compile(r"^(uniform|normal)\((.*)\)$")


@dataclass(frozen=True)
class Variation:
    """One varied name: a grid of values, or a distribution to sample.

    Attributes
    ----------
    name : str
        Override name (``plant.m_d``, ``controller.design.beta``, ``sources.d.amplitude``).
    values : tuple, optional
        Grid or list values (for ``kind == "grid"``).
    kind : str
        ``grid``, ``uniform`` or ``normal``.
    params : tuple of float
        ``(lo, hi)`` for uniform; ``(mean, std, lo, hi)`` for normal (bounds may be ±inf).
    """

    name: str
    values: tuple[Any, ...] = ()
    kind: str = "grid"
    params: tuple[float, ...] = ()

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Draw ``n`` values (normal: truncated to its bounds by rejection)."""
        if self.kind == "uniform":
            return rng.uniform(self.params[0], self.params[1], n)
        mean, std, lo, hi = self.params
        out = np.empty(0)
        while out.size < n:
            draw = rng.normal(mean, std, 2 * (n - out.size) + 8)
            out = np.concatenate([out, draw[(draw >= lo) & (draw <= hi)]])
        return out[:n]


def _number(text: str, spec: str, bound: bool = False) -> float | int:
    """Read one number of a ``--vary`` SPEC; ±inf only where it is a bound (normal's)."""
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"not a number: {text!r}", key="--vary", value=spec) from None
    if math.isnan(value) or (math.isinf(value) and not bound):
        raise ConfigError("must not be NaN" if math.isnan(value) else
                          f"{text} is not a finite number", key="--vary", value=spec)
    if re.fullmatch(r"[-+]?\d+", text.strip()):
        return int(text)
    return value


#: Most runs one sweep plans: its table, its run list and its results must fit in memory
#: (a million runs of a few metrics each are some hundred MB), and at ~1 ms a run it is
#: already a quarter of an hour of compute per core.
MAX_RUNS = 1_000_000


def parse_vary(text: str) -> Variation:
    """Parse ``NAME=SPEC``.

    SPEC is a grid ``lo:hi:n`` (``n`` points, ends included; integers when ``lo`` and
    ``hi`` are written as integers and the spacing is a whole number), a list ``a,b,c`` (integers
    stay integers, for Integer parameters), ``uniform(lo, hi)`` or ``normal(mean, std)`` /
    ``normal(mean, std, lo, hi)`` (truncated to ``[lo, hi]``).
    """
    name, sep, spec = text.partition("=")
    name, spec = name.strip(), spec.strip().replace(" ", "")
    if not sep or not name or not spec:
        raise ConfigError("must be NAME=SPEC (lo:hi:n, a list a,b,c, uniform(lo,hi) or "
                          "normal(mean,std[,lo,hi]))", key="--vary", value=text)
    grid = _GRID.match(spec)
    if grid:
        lo, hi, n = float(_number(grid[1], text)), float(_number(grid[2], text)), int(grid[3])
        if n < 1 or (n > 1 and not lo < hi):
            raise ConfigError("a grid lo:hi:n needs n >= 1 and lo < hi", key="--vary",
                              value=text)
        if n > MAX_RUNS:
            raise ConfigError(f"a grid of {n} points; a sweep runs at most {MAX_RUNS} "
                              f"(split it, or sample with --samples)", key="--vary",
                              value=text)
        if all(re.fullmatch(r"[-+]?\d+", g) for g in (grid[1], grid[2])) and (
                n == 1 or (int(grid[2]) - int(grid[1])) % (n - 1) == 0):
            # integer ends and an integer spacing: integers (for Integer parameters)
            first, last = int(grid[1]), int(grid[2])
            spacing = 0 if n == 1 else (last - first) // (n - 1)
            return Variation(name, tuple(first + i * spacing for i in range(n)))
        return Variation(name, tuple(float(v) for v in np.linspace(lo, hi, n)))
    dist = _DIST.match(spec)
    if dist:
        args = [float(_number(a, text, bound=i >= 2))
                for i, a in enumerate(a for a in dist[2].split(",") if a)]
        if dist[1] == "uniform":
            if len(args) != 2 or not args[0] < args[1]:
                raise ConfigError("uniform(lo, hi) needs lo < hi", key="--vary", value=text)
            return Variation(name, kind="uniform", params=tuple(args))
        if len(args) == 2:
            args += [-math.inf, math.inf]
        if len(args) != 4 or not args[1] > 0 or not args[2] < args[3]:
            raise ConfigError("normal(mean, std[, lo, hi]) needs std > 0 and lo < hi",
                              key="--vary", value=text)
        return Variation(name, kind="normal", params=tuple(args))
    return Variation(name, tuple(_number(v, text) for v in spec.split(",") if v))


def plan_runs(variations: Sequence[Variation], samples: int | None = None,
              seed: int = 0) -> list[dict[str, Any]]:
    """Plan the runs of a sweep: a full grid, or ``samples`` joint draws.

    All grid/list variations form their Cartesian product (first name slowest). With
    distributions, ``samples`` joint draws are made with ``numpy.random.default_rng(seed)``
    (the variations in the given order); a grid has no meaning inside a random sample, so
    mixing the two is refused.
    """
    if not variations:
        raise ConfigError("give at least one --vary NAME=SPEC", key="--vary")
    names = [v.name for v in variations]
    if len(set(names)) != len(names):
        raise ConfigError("a name is varied twice", key="--vary", value=names)
    random = [v for v in variations if v.kind != "grid"]
    if not random:
        if samples is not None:
            raise ConfigError("--samples is for distributions; a grid runs every point",
                              key="--samples", value=samples)
        total = math.prod(len(v.values) for v in variations)
        if total > MAX_RUNS:
            raise ConfigError(f"the grid has {total} runs "
                              f"({' x '.join(str(len(v.values)) for v in variations)}); a "
                              f"sweep runs at most {MAX_RUNS} (split it, or sample with "
                              f"--samples)", key="--vary", value=names)
        return [dict(zip(names, combo, strict=True))
                for combo in itertools.product(*(v.values for v in variations))]
    if len(random) != len(variations):
        raise ConfigError("mix of grids and distributions: sample all names or grid all",
                          key="--vary", value=names)
    if not samples or samples < 1 or samples > MAX_RUNS:
        raise ConfigError(f"distributions need --samples N (1 <= N <= {MAX_RUNS})",
                          key="--samples", value=samples)
    rng = np.random.default_rng(seed)
    columns = [v.sample(rng, samples) for v in variations]
    return [{n: float(c[i]) for n, c in zip(names, columns, strict=True)}
            for i in range(samples)]


# -- one run, in whatever process executes it ---------------------------------------------

_LOCAL = threading.local()


def _pool() -> Any:
    from twodof.cosim.pool import InstancePool

    if getattr(_LOCAL, "pool", None) is None:
        _LOCAL.pool = InstancePool()
    return _LOCAL.pool


def run_one(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one sweep task and return its row; never raises for a failing run.

    ``task`` holds ``run`` (index), ``scenario`` (path), ``case``, ``overrides`` and
    ``fmu_dir`` (and optionally ``timeout`` [s], ``backend``, ``fmi``, ``engine`` and ``isolate``:
    run in a child process, :func:`twodof.cosim.isolated.run_isolated`). The row has
    ``run``, the overrides, ``status`` (completed, diverged, failed or timeout), ``error``
    and the metrics.
    """
    from twodof.cosim.master import Master
    from twodof.scenario.loading import load_case
    from twodof.scenario.resolve import resolve_case
    from twodof.scenario.runner import case_metrics

    row: dict[str, Any] = {"run": int(task["run"]), **task["overrides"],
                           "status": "completed", "error": ""}
    try:
        case = resolve_case(load_case(task["scenario"], task["case"], task["overrides"],
                                      task["fmu_dir"], task.get("backend"), task.get("fmi")),
                            task["scenario"])
        if task.get("isolate"):
            from twodof.cosim.isolated import run_isolated

            master = Master(case.loop, engine=task.get("engine"))
            frame = run_isolated(master, timeout=task.get("timeout"))
        else:
            master = Master(case.loop, _pool(), engine=task.get("engine"))
            frame = master.run(timeout=task.get("timeout"))
        diverged = master.divergence is not None
        if diverged:
            row["status"], row["error"] = "diverged", str(master.divergence)
        row.update(case_metrics(case, frame, diverged=diverged))
    except RunTimeoutError as exc:
        row["status"], row["error"] = "timeout", str(exc)
    except (TwodofError, ValueError, OSError, RuntimeError) as exc:
        row["status"], row["error"] = "failed", " ".join(str(exc).split())
    return row


def run_batch(tasks: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Run several sweep tasks in this process (:func:`run_one` each), in order."""
    return [run_one(task) for task in tasks]


#: Most runs in one batch: a batch is the unit a worker process or a Dask worker receives.
MAX_BATCH = 64


def batches(tasks: Sequence[dict[str, Any]], workers: int) -> list[list[dict[str, Any]]]:
    """Split ``tasks`` into consecutive batches for ``workers`` workers.

    About eight batches per worker (so the last ones balance the load), at most
    :data:`MAX_BATCH` runs each: a batch of a few dozen millisecond runs lasts far longer
    than the ~5-10 ms a task's round trip costs in a process pool or Dask.
    """
    size = max(1, min(MAX_BATCH, len(tasks) // max(1, workers * 8)))
    return [list(tasks[i:i + size]) for i in range(0, len(tasks), size)]


# -- executors -----------------------------------------------------------------------------

def _single(tasks: list[dict[str, Any]], workers: int, scheduler: str | None
            ) -> Iterable[dict[str, Any]]:
    for task in tasks:
        yield run_one(task)


def _processes(tasks: list[dict[str, Any]], workers: int, scheduler: str | None
               ) -> Iterable[dict[str, Any]]:
    # spawn: a fresh interpreter per worker (pythonfmu embeds Python; forking a process
    # that already loaded FMUs would share their state)
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                             initializer=_init_worker, initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(run_batch, batch) for batch in batches(tasks, workers)]
        try:
            for future in as_completed(futures):
                yield from future.result()
        except KeyboardInterrupt:
            # Ctrl-C: the workers ignore it (no tracebacks from them); stop them now rather
            # than wait for their batches, and keep the rows already logged
            for process in list(getattr(pool, "_processes", {}).values()):
                process.kill()
            raise
        finally:
            for future in futures:
                future.cancel()


def _init_worker(parent: int) -> None:
    """Set up a sweep worker: it dies with the sweep and leaves Ctrl-C to the sweep."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


#: Seconds to wait for a dask scheduler to answer.
CONNECT_TIMEOUT = 10.0


def _dask(tasks: list[dict[str, Any]], workers: int, scheduler: str | None
          ) -> Iterable[dict[str, Any]]:
    from distributed import Client
    from distributed import as_completed as dask_completed
    from distributed.comm.addressing import parse_address, parse_host_port

    try:  # a malformed address is told apart from an unreachable one (and a half-made
        # client is not left to fail again, noisily, when it is collected)
        scheme, location = parse_address(str(scheduler))
        if scheme in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as exc:
        raise ConfigError(f"not a scheduler address: {exc}", key="--scheduler",
                          value=scheduler) from None
    try:
        client = Client(scheduler, set_as_default=False, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ConfigError(f"cannot reach the dask scheduler: {' '.join(str(exc).split())}",
                          key="--scheduler", value=scheduler) from None
    with client:
        cores = sum(client.nthreads().values()) or workers
        futures = client.map(run_batch, batches(tasks, cores), pure=False)
        try:
            for future in dask_completed(futures, loop=client.loop):
                yield from future.result()
        finally:
            client.cancel(futures)


# -- the sweep -------------------------------------------------------------------------------

@dataclass
class SweepResult:
    """A finished (or interrupted) sweep: the table and where it was written."""

    table: pd.DataFrame
    files: list[Path]
    skipped: int
    failed: int
    units: dict[str, str | None] = field(default_factory=dict)


def _read_done(path: Path) -> dict[int, dict[str, Any]]:
    """Read the runs already in a sweep's log; a torn last line (a killed sweep) is dropped."""
    rows, torn = read_jsonl(path)
    if torn:
        _log.warning("%s: dropped a torn last line (its run is done again)", path)
    done: dict[int, dict[str, Any]] = {}
    for number, row in enumerate(rows, 1):
        if not isinstance(row.get("run"), int):
            raise ConfigError(f"line {number} has no run number", file=str(path))
        done[row["run"]] = row
    return done


def _table(rows: Iterable[dict[str, Any]], names: Sequence[str]) -> pd.DataFrame:
    table = pd.DataFrame(sorted(rows, key=lambda r: r["run"]))
    if table.empty:
        return pd.DataFrame(columns=["run", *names, "status", "error"])
    first = ["run", *names, "status", "error"]
    return table[first + sorted(c for c in table.columns if c not in first)]


def _write_table(table: pd.DataFrame, out_dir: Path,
                 units: Callable[[str], str | None]) -> list[Path]:
    """``sweep.csv`` and ``units.json`` (column → unit), and ``sweep.parquet`` with pyarrow.

    Each file is written under a temporary name and renamed, so a reader never sees half
    a table. The parquet fields carry their unit in their metadata.
    """
    csv, parquet = out_dir / "sweep.csv", out_dir / "sweep.parquet"
    column_units = {c: units(c) for c in table.columns}
    table.to_csv(csv.with_suffix(".csv.tmp"), index=False, float_format="%.17g")
    csv.with_suffix(".csv.tmp").replace(csv)
    units_file = out_dir / "units.json"
    units_file.with_suffix(".json.tmp").write_text(json.dumps(column_units, indent=2) + "\n")
    units_file.with_suffix(".json.tmp").replace(units_file)
    files = [csv, units_file]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # the parquet extra is not installed: CSV only
        return files
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    fields = [f.with_metadata({"unit": column_units.get(f.name) or ""}) for f in arrow.schema]
    arrow = arrow.cast(pa.schema(fields, metadata=arrow.schema.metadata))
    pq.write_table(arrow, parquet.with_suffix(".parquet.tmp"))
    parquet.with_suffix(".parquet.tmp").replace(parquet)
    return [*files, parquet]


def _column_units(case: Any, names: Sequence[str]) -> Callable[[str], str | None]:
    """Map each sweep-table column to its unit: parameters from the FMUs, metrics declared."""
    from twodof.cosim.master import Master
    from twodof.quantities import metric_unit, signal_quantities

    master = Master(case.loop)  # checks only: reads the model descriptions
    quantities = signal_quantities(master)
    roles: dict[str, str | None] = {}
    if case.metrics is not None:
        for role in ("output", "reference", "effort"):
            name = getattr(case.metrics, role)
            roles[role] = quantities[name].unit if name in quantities else None
    varied: dict[str, str | None] = {}
    for name in names:
        comp, _, var = name.partition(".")
        desc = master.descriptions.get(comp)
        info = desc.variables.get(master.real_name(comp, var)) if desc is not None else None
        varied[name] = info.unit if info is not None else None

    def unit(column: str) -> str | None:
        if column in varied:
            return varied[column]
        if column in ("run", "status", "error"):
            return None
        return metric_unit(column, roles)
    return unit


def run_sweep(scenario: Path | str, variations: Sequence[Variation], *,
              case: str | None = None, samples: int | None = None, seed: int = 0,
              workers: int | None = None, scheduler: str | None = None,
              out_dir: Path | str | None = None, resume: bool = False,
              fmu_dir: Path | str | None = None, progress: bool = True,
              backend: str | None = None, fmi: int | None = None,
              engine: str | None = None, executor: str | None = None,
              timeout: float | None = None,
              isolate: bool = False,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> SweepResult:
    """Run a sweep and write its table.

    The base case and every planned run are checked first; then, holding ``out_dir``'s
    lock, the runs not done yet are handed to the executor and each finished row is
    logged (:class:`_Rows`); the table is written at the end, also after an interruption.

    Parameters
    ----------
    scenario : Path or str
        Scenario file.
    variations : sequence of Variation
        What to vary (:func:`parse_vary`).
    case : str, optional
        The case to vary (required when the scenario has several).
    samples, seed : int
        Monte Carlo draws and the seed of their generator.
    workers : int, optional
        Local worker processes (default: the machine's cores; 1 runs in this process).
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler; then Dask runs the tasks.
    out_dir : Path or str, optional
        Where ``runs.jsonl``, ``sweep.csv`` and ``sweep.parquet`` go (required to resume).
    resume : bool
        Skip the runs already in ``out_dir/runs.jsonl`` (their planned overrides must match).
    fmu_dir : Path or str, optional
        Directory of built-in FMUs.
    progress : bool
        Show a progress bar (runs done, failures, ETA) on stderr.
    backend : {"native", "python"}, optional
        Implementation of the built-in FMUs (default: the scenario's).
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs whose table has no ``fmi`` key (default 2).
    engine : {"auto", "compiled", "python"}, optional
        Who steps the ticks (default: the scenario's ``simulation.engine``); same results.
    executor : {"single", "processes", "dask"}, optional
        Force an executor (default: dask with a scheduler, else processes, single for 1).
    timeout : float, optional
        Wall-clock limit per run [s]; a run over it is stopped and recorded as
        ``timeout`` (checked between communication points, unless ``isolate``).
    isolate : bool
        Run each run in a child process of its worker
        (:func:`twodof.cosim.isolated.run_isolated`): the timeout then also stops an FMU
        call that never returns, and an FMU that crashes fails only its run. It costs a
        fresh interpreter per run (see ``benchmarks/bench_isolate.py``).
    on_row : callable, optional
        Called with each finished row (in completion order).

    Returns
    -------
    SweepResult
        The table (sorted by run), the files written, how many runs were skipped on resume
        and how many failed or diverged.
    """
    from twodof.scenario.loading import default_fmu_dir, load_case
    from twodof.scenario.resolve import resolve_case

    scenario = Path(scenario).resolve()
    fmu = str(Path(fmu_dir if fmu_dir is not None else default_fmu_dir()).resolve())
    # the base case must be valid first, and resolved once here: its FMUs built or fetched
    # and its designs computed before any worker needs them
    base = resolve_case(load_case(scenario, case, {}, fmu, backend, fmi), scenario)
    if engine is not None:
        _check_engine(base, engine)
    planned = plan_runs(variations, samples, seed)
    _check_planned(planned, resolve_case(load_case(scenario, case, planned[0], fmu, backend,
                                                   fmi), scenario))
    names = [v.name for v in variations]
    out = _out_directory(out_dir, resume)
    # one sweep at a time into one directory (the lock goes with the process)
    with DirectoryLock(out, "--out") if out is not None else contextlib.nullcontext():
        done = _start_log(out, resume, planned, names)
        tasks = [{"run": i, "scenario": str(scenario), "case": case, "overrides": o,
                  "fmu_dir": fmu, "timeout": timeout, "backend": backend, "fmi": fmi,
                  "engine": engine, "isolate": isolate}
                 for i, o in enumerate(planned)
                 if i not in done]
        workers = workers or os.cpu_count() or 1
        kind = _executor_kind(executor, scheduler, workers)
        units = _column_units(base, names)
        run = _EXECUTORS[kind]
        bar = _progress_bar(len(planned), len(done), scenario.stem) if progress else None
        rows = _Rows(out, names, units, done)
        try:
            for row in run(tasks, workers, scheduler):
                rows.add(row)
                if on_row is not None:
                    on_row(row)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(failed=rows.failed)
        finally:
            if bar is not None:
                bar.close()
            table = rows.finish(failing=sys.exc_info()[1])
        return SweepResult(table, rows.files, len(done), rows.failed,
                           {c: units(c) for c in table.columns})


def _check_engine(base: Any, engine: str) -> None:
    """Check the base case's loop with ``engine``: a bad engine fails here, once."""
    from twodof.cosim.master import Master

    Master(base.loop, engine=engine)  # checks only


def _out_directory(out_dir: Path | str | None, resume: bool) -> Path | None:
    """Return the sweep's output directory, made if missing (None: the sweep writes nothing).

    Raises
    ------
    ConfigError
        ``resume`` without a directory, or a directory that cannot be made.
    """
    out = Path(out_dir) if out_dir is not None else None
    if resume and out is None:
        raise ConfigError("--resume needs --out (the directory of the interrupted sweep)",
                          key="--resume")
    if out is not None:
        make_directory(out, "--out")
    return out


def _start_log(out: Path | None, resume: bool, planned: Sequence[Mapping[str, Any]],
               names: Sequence[str]) -> dict[int, dict[str, Any]]:
    """Start the sweep's ``runs.jsonl`` in ``out``: resume it, or remove a previous sweep's.

    Returns
    -------
    dict of int to dict
        Run index → its row, for the runs a resumed sweep has done (else empty).

    Raises
    ------
    ConfigError
        A resumed log whose runs were planned otherwise (other ``--vary``, ``--samples`` or
        ``--seed``: their overrides differ from ``planned``), or a log line without a run.
    """
    if out is None:
        return {}
    log = out / "runs.jsonl"
    if not resume:
        if log.exists():
            log.unlink()
        return {}
    done = _read_done(log)
    for index, row in done.items():
        if index >= len(planned) or any(
                not _same(row.get(n), planned[index][n]) for n in names):
            raise ConfigError("the sweep in this directory was planned "
                              "differently (other --vary, --samples or --seed)",
                              key="--resume", value=str(out))
    return done


#: The executors by name: each runs tasks and yields their rows as they finish.
_EXECUTORS: dict[str, Callable[[list[dict[str, Any]], int, str | None],
                               Iterable[dict[str, Any]]]] = {
    "single": _single, "processes": _processes, "dask": _dask}


def _executor_kind(executor: str | None, scheduler: str | None, workers: int) -> str:
    """Choose the executor: the one forced, else dask with a scheduler, single for 1 worker.

    Raises
    ------
    ConfigError
        Dask is chosen but ``dask.distributed`` is not installed.
    """
    kind = executor or ("dask" if scheduler else "single" if workers == 1 else "processes")
    if kind == "dask" and importlib.util.find_spec("distributed") is None:
        raise ConfigError("needs dask.distributed: pip install 'twodof[cluster]'",
                          key="--scheduler", value=scheduler)
    return kind


def _progress_bar(total: int, initial: int, name: str) -> Any:
    """Return a tqdm bar on stderr for ``total`` runs, ``initial`` of them done already."""
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", desc=name, dynamic_ncols=True)


class _Rows:
    """The rows of a sweep as its runs finish, logged and tabulated on the way.

    With an output directory, each row is appended to ``runs.jsonl`` at once and the table
    rewritten at most once a second, so an interrupted sweep keeps what it finished.

    Parameters
    ----------
    out : Path or None
        The output directory (None: rows are kept in memory only).
    names : sequence of str
        The varied names, the table's first columns after ``run``.
    units : callable
        Column → its unit (:func:`_column_units`).
    done : mapping of int to dict
        Rows of a resumed sweep's runs, by run index.
    """

    def __init__(self, out: Path | None, names: Sequence[str],
                 units: Callable[[str], str | None],
                 done: Mapping[int, dict[str, Any]]) -> None:
        self.out = out
        self.names = list(names)
        self.units = units
        self.rows = dict(done)
        #: Runs that did not complete (failed, diverged or timed out), resumed ones included.
        self.failed = sum(r["status"] != "completed" for r in done.values())
        #: The table's files, once :meth:`finish` wrote them.
        self.files: list[Path] = []
        self._last_write = time.monotonic()

    def add(self, row: dict[str, Any]) -> None:
        """Keep a finished run's row: log it and rewrite the table if a second has passed."""
        self.rows[row["run"]] = row
        self.failed += row["status"] != "completed"
        if self.out is not None:
            append_block(self.out / "runs.jsonl",
                         json.dumps(row, default=_json_default) + "\n")
            if time.monotonic() - self._last_write > 1.0:
                _write_table(_table(self.rows.values(), self.names), self.out, self.units)
                self._last_write = time.monotonic()

    def finish(self, failing: BaseException | None) -> pd.DataFrame:
        """Return the table sorted by run, and write it where the rows are logged.

        Parameters
        ----------
        failing : BaseException or None
            What stops the sweep, if anything: then an unwritable table is left to
            ``runs.jsonl`` (which has the rows) rather than raised over it.

        Raises
        ------
        ResultWriteError
            The table cannot be written (a full or read-only disk) and nothing else failed.
        """
        table = _table(self.rows.values(), self.names)
        if self.out is not None and self.rows:
            try:
                self.files = _write_table(table, self.out, self.units)
            except OSError as exc:
                if failing is None:
                    raise (exc if isinstance(exc, ResultWriteError) else
                           ResultWriteError(self.out, exc.strerror or str(exc))) from None
        return table


def _check_planned(planned: Sequence[Mapping[str, Any]], first: Any) -> None:
    """Check the planned runs before any runs: every varied FMU value, not only run 0's.

    The first run's case is checked whole (names, kinds, connections). Then each varied
    FMU parameter's extreme values, and one value of each Python type, are checked as the
    loop would check them (32-bit integers, declared ranges, types), so that a grid
    reaching out of range is refused in one line rather than run as failing rows.
    """
    from twodof.cosim.master import Master

    try:
        master = Master(first.loop)  # checks only: reads the model descriptions
    except ConfigError as exc:  # a varied name is wrong: say so as --vary
        for name in planned[0]:
            component, _, variable = name.partition(".")
            if exc.key == f"fmus.{component}.parameters.{variable}":
                raise ConfigError(exc.reason, key=f"--vary {name}",
                                  value=planned[0][name]) from None
        raise
    for name in planned[0]:
        component, _, variable = name.partition(".")
        if component not in master.descriptions:
            continue  # a dotted scenario key (sources.r.amplitude, simulation.step)
        values = [run[name] for run in planned]
        numbers = [v for v in values if isinstance(v, int | float) and not isinstance(v, bool)]
        probes: dict[Any, Any] = {type(v): v for v in values}
        if numbers:
            probes.update({"min": min(numbers), "max": max(numbers)})
        for value in probes.values():
            master.check_parameter(component, variable, value, key=f"--vary {name}")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return a is not None and b is not None and math.isclose(float(a), float(b),
                                                                rel_tol=1e-12, abs_tol=0)
    return a == b


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serializable: {value!r}")
