"""Result files of a scenario run, and the output directory they are written to.

An output directory is never a mix of two runs: a run writes into a fresh staging
directory beside it (``.NAME.partial-PID``) and, when it ends — completed, failed or
interrupted —, the staging directory replaces the old one whole. A directory that is not
empty and holds no twodof results is refused, so ``--out ~`` cannot delete anything.

Files: ``timeseries.csv`` (long format: a ``case`` column, ``time`` [s] and one column per
recorded signal, plain names in the header; the units stand in ``metrics.json``),
``metrics.json`` (flat ``"<case>.<metric>": value``, plus one entry ``"units"`` holding
``{"signals": {name: unit}, "metrics": {"<case>.<metric>": unit}}``), ``timeseries.parquet``
when pyarrow is installed (each field's metadata carries ``unit`` and ``description``),
``table.md`` for cases with paper values, and the figures.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from twodof.errors import ConfigError, ResultWriteError
from twodof.results.safe_files import (
    DirectoryLock,
    append_block,
    directory_problem,
    make_directory,
    write_text,
)

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from twodof.cosim.master import Master
    from twodof.results.run_result import Result

__all__ = ["MARKER", "OutputDirectory", "TimeseriesWriter", "analysis_figures", "json_value",
           "write_results"]

#: Written into every output directory; a directory holding it may be replaced whole.
MARKER = ".twodof-run"


class OutputDirectory:
    """Context manager: a staging directory that replaces ``path`` whole on exit.

    Parameters
    ----------
    path : Path
        The output directory the user asked for.

    Raises
    ------
    ConfigError
        ``path`` is a file, or a non-empty directory without twodof results.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        if self.path.is_file():
            raise ConfigError("is a file, not an output directory", key="--out",
                              value=str(self.path))
        problem = directory_problem(self.path)  # a part of it a file, a link loop
        if problem is not None:
            raise ConfigError(f"cannot create the output directory: {problem}", key="--out",
                              value=str(self.path))
        if self.path.is_dir() and any(self.path.iterdir()) and not (
                (self.path / MARKER).exists() or (self.path / "metrics.json").exists()):
            raise ConfigError("is not empty and holds no twodof results; choose another "
                              "directory (a previous run's directory is replaced whole)",
                              key="--out", value=str(self.path))
        self.staging = self.path.parent / f".{self.path.name}.partial-{os.getpid()}"
        self.lock = DirectoryLock(self.path, "--out")

    def __enter__(self) -> Path:
        make_directory(self.path.parent, "--out")
        self.lock.acquire()  # one run at a time into one directory
        try:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging.mkdir(parents=True)
            (self.staging / MARKER).write_text("results of `twodof run`; this directory is "
                                               "replaced whole by the next run into it\n")
        except OSError as exc:
            self.lock.release()
            raise ConfigError(f"cannot create the output directory: {exc.strerror or exc}",
                              key="--out", value=str(self.path)) from None
        return self.staging

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.commit()

    def commit(self) -> None:
        """Replace ``path`` by the staging directory (the old one is removed); unlock.

        Raises
        ------
        ResultWriteError
            The directory could not be replaced (the results stay in the staging folder,
            which the message names).
        """
        try:
            if not self.staging.is_dir():
                return
            old = self.path.parent / f".{self.path.name}.old-{os.getpid()}"
            try:
                if self.path.exists():
                    self.path.rename(old)
                self.staging.rename(self.path)
            except OSError as exc:
                raise ResultWriteError(self.path, f"{exc.strerror or exc}; the results are in "
                                                  f"{self.staging}") from None
            shutil.rmtree(old, ignore_errors=True)
        finally:
            self.lock.release()


def json_value(value: Any) -> Any:
    """JSON has no infinity: infinite values are written as "inf"/"-inf", NaN as null."""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return None if isinstance(value, float) and math.isnan(value) else value


class TimeseriesWriter:
    """``timeseries.csv`` in long format, appended block by block while the cases run.

    The header is the union of every selected case's columns, so a run that fails or is
    stopped late keeps every row written before (a long run is not lost to a late
    failure, nor to a crash of the process).
    """

    def __init__(self, path: Path, masters: Sequence[Master]):
        self.path = path
        self.columns = ["time"]
        for master in masters:
            self.columns += [c for c in master.record_columns if c not in self.columns]
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ResultWriteError(path.parent, exc.strerror or str(exc)) from None
        write_text(path, ",".join(_csv_field(c) for c in ["case", *self.columns]) + "\n")

    def sink(self, case: str, names: Sequence[str]
             ) -> Callable[[np.ndarray, np.ndarray], None]:
        """Return a master sink that writes ``case``'s rows (columns ``names``).

        Each number is written as Python's ``repr`` of the double, the shortest text that
        reads back as the same double (so the file holds the results exactly), NaN as an
        empty field; about 2.5x faster than pandas' ``to_csv`` with ``%.17g``.
        """
        where = [self.columns.index(n) for n in names]
        width = len(self.columns)
        prefix = _csv_field(case) + ","

        def write(times: np.ndarray, rows: np.ndarray) -> None:
            block = np.full((len(times), width), np.nan)
            block[:, 0] = times
            block[:, where] = rows
            text = "".join(prefix + ",".join(map(repr, row)) + "\n" for row in block.tolist())
            append_block(self.path, text.replace("nan", ""))  # whole block or nothing
        return write


def _csv_field(text: str) -> str:
    """``text`` as one CSV field (quoted when it holds a comma, quote or line break)."""
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _format(value: float | str | None) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return "∞" if value == "inf" else value
    return f"{value:.6g}"


def _paper_table(result: Result) -> str:
    """Markdown table: settling time, overshoot and every metric with a printed value."""
    scenario, metrics = result.scenario, result.metric_values
    lines = [f"# {scenario.title or scenario.name}", "",
             "| case | metric | computed | paper | unit |", "|---|---|---|---|---|"]
    for case in result.cases:
        step = case.metrics is not None and case.metrics.kind == "step"
        keys = [*(["settling_time", "overshoot"] if step else []),
                *[k for k in case.paper if not (step and k in ("settling_time", "overshoot"))]]
        for key in keys:
            computed = json_value(metrics.get(f"{case.name}.{key}"))
            printed = json_value(metrics.get(f"{case.name}.{key}.paper", "—"))
            unit = result.metric_units.get(f"{case.name}.{key}") or ""
            lines.append(f"| {case.name} | {key} | {_format(computed)} | {_format(printed)} "
                         f"| {unit} |")
    return "\n".join(lines) + "\n"


def _analyses_by_kind(result: Result) -> dict[str, dict[str, Any]]:
    """``[analysis] kind`` → case → its data, for the cases of ``result`` that have one."""
    by_kind: dict[str, dict[str, Any]] = {}
    for case in result.cases:
        if case.analysis is not None and case.name in result.analyses:
            by_kind.setdefault(case.analysis, {})[case.name] = result.analyses[case.name]
    return by_kind


def analysis_figures(result: Result) -> list[tuple[str, str, Figure]]:
    """Draw the figures of the analysis kinds of a result's cases (``[analysis]``).

    Returns
    -------
    list of (str, str, Figure)
        File-name suffix, caption and figure (:data:`twodof.studies.plugin.AnalysisFigure`).
    """
    kinds = result.analysis_kinds
    figures: list[tuple[str, str, Figure]] = []
    for kind, data in _analyses_by_kind(result).items():
        if kinds[kind].figures is not None:
            figures += kinds[kind].figures(result, data)
    return figures


def _write_analyses(result: Result, out_dir: Path, formats: Sequence[str]) -> list[Path]:
    """Write the tables (CSV) and figures of the result's analyses (:func:`analysis_figures`)."""
    from twodof.plotting.figures import save_figure

    kinds = result.analysis_kinds
    files = []
    for kind, data in _analyses_by_kind(result).items():
        tables = kinds[kind].tables
        for name, table in (tables(result, data) if tables is not None else {}).items():
            table.to_csv(out_dir / name, index=False, float_format="%.17g")
            files.append(out_dir / name)
    for suffix, _, fig in analysis_figures(result):
        files += [save_figure(fig, out_dir / f"{result.scenario.name}_{suffix}.{fmt}")
                  for fmt in formats]
    return files


def _write_parquet(result: Result, path: Path) -> Path | None:
    """``timeseries.parquet`` with unit and description in each field's metadata."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    frame = result.timeseries
    table = pa.Table.from_pandas(frame, preserve_index=False)
    quantities = result.signal_quantities
    fields = []
    for field in table.schema:
        q = quantities.get(field.name)
        meta = {} if q is None else {"unit": q.unit or "", "description": q.description}
        fields.append(field.with_metadata(meta) if meta else field)
    table = table.cast(pa.schema(fields, metadata=table.schema.metadata))
    pq.write_table(table, path)
    return path


def _parquet_from_csv(csv: Path, path: Path, quantities: dict[str, Any]) -> Path | None:
    """``timeseries.parquet`` converted from ``timeseries.csv`` in blocks (bounded memory).

    The same columns and field metadata as :func:`_write_parquet`; empty CSV fields (NaN)
    become NaN, not null.
    """
    try:
        import pyarrow as pa
        import pyarrow.compute as pc
        import pyarrow.csv as pv
        import pyarrow.parquet as pq
    except ImportError:
        return None
    with csv.open(encoding="utf-8") as fh:
        header = fh.readline().rstrip("\n").split(",")
    types = {name: (pa.string() if name == "case" else pa.float64()) for name in header}
    # one thread, 4 MiB blocks: no read-ahead, so memory stays at a few blocks
    reader = pv.open_csv(csv, convert_options=pv.ConvertOptions(column_types=types),
                         read_options=pv.ReadOptions(block_size=1 << 22, use_threads=False))
    fields = []
    for name in header:
        q = quantities.get(name)
        field = pa.field(name, types[name])
        fields.append(field.with_metadata({"unit": q.unit or "", "description": q.description})
                      if q is not None else field)
    schema = pa.schema(fields)
    with pq.ParquetWriter(path, schema) as out:
        for batch in reader:
            arrays = [batch.column(i) if types[name] == pa.string()
                      else pc.fill_null(batch.column(i), float("nan"))
                      for i, name in enumerate(header)]
            out.write_batch(pa.RecordBatch.from_arrays(arrays, schema=schema))
    return path


def write_results(result: Result, out_dir: Path, formats: Sequence[str] = ("png",),
                  timeseries_written: bool = False, parquet_from_csv: bool = False
                  ) -> list[Path]:
    """Write a result's files into ``out_dir`` (which must exist); return their paths.

    Parameters
    ----------
    result : Result
        What the run produced.
    out_dir : Path
        Target directory.
    formats : sequence of {"png", "svg", "pdf"}
        Formats of the figures.
    timeseries_written : bool
        ``timeseries.csv`` was already written incrementally during the run.
    parquet_from_csv : bool
        Build ``timeseries.parquet`` from that CSV block by block (a streamed case's rows
        are in the file, not in memory) instead of from the frames.
    """
    from twodof.plotting.figures import save_figure

    files = [out_dir / "timeseries.csv", out_dir / "metrics.json"]
    if not timeseries_written:
        result.timeseries.to_csv(files[0], index=False, float_format="%.17g")
    content: dict[str, Any] = {k: json_value(v) for k, v in result.metric_values.items()}
    content["units"] = {"signals": result.units, "metrics": result.metric_units}
    files[1].write_text(json.dumps(content, indent=2, sort_keys=True) + "\n")
    if parquet_from_csv:
        parquet = _parquet_from_csv(files[0], out_dir / "timeseries.parquet",
                                    result.signal_quantities)
    else:
        parquet = _write_parquet(result, out_dir / "timeseries.parquet") if result.frames \
            else None
    if parquet is not None:
        files.append(parquet)
    if any(c.paper for c in result.cases):
        files.append(out_dir / "table.md")
        files[-1].write_text(_paper_table(result))
    if result.analyses:
        files += _write_analyses(result, out_dir, formats)
    if result.frames and any(c.metrics is not None for c in result.cases):
        fig = result.plot()
        files += [save_figure(fig, out_dir / f"{result.scenario.name}.{fmt}")
                  for fmt in formats]
    return files

