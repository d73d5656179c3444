"""Run a scenario's cases: check them, step them, compute their metrics, write results."""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from twodof.cosim import interrupts
from twodof.cosim.master import Master
from twodof.errors import ConfigError, FMUCallError, ResultWriteError, RunTimeoutError
from twodof.quantities import Quantity, metric_unit, signal_quantities
from twodof.results.metrics import (
    sine_gains,
    step_metrics,
    step_metrics_in_blocks,
    tracking_metrics,
    tracking_metrics_in_blocks,
)
from twodof.results.output_files import OutputDirectory, TimeseriesWriter, json_value, write_results
from twodof.results.run_result import Result, ScenarioResult
from twodof.results.streaming import STREAM_BYTES, StreamedCase
from twodof.scenario.loading import Case, Scenario
from twodof.scenario.resolve import resolve_scenario

__all__ = ["Result", "ScenarioResult", "case_metrics", "check_case", "check_scenario",
           "run_scenario"]


def check_scenario(scenario: Scenario, cases: Sequence[Case] | None = None,
                   streaming: bool = False) -> list[Master]:
    """Check the base loop, then each case, against the FMUs; return one master per case.

    The scenario must be resolved (:func:`twodof.scenario.resolve.resolve_scenario`): a master
    refuses a component whose FMU is not located or whose design is not applied. Errors
    of the base loop are reported without a case name, so a mistake shared by all cases is
    reported once, where it was written. Unless ``streaming`` (results go to a directory,
    where a large case streams), a case whose rows would not fit in memory is refused
    here too.
    """
    if scenario.base not in scenario.cases:
        _master(scenario, scenario.base, streaming)
    return [_master(scenario, case, streaming) for case in (cases or scenario.cases)]


def _master(scenario: Scenario, case: Case, streaming: bool = False) -> Master:
    master: Master = check_case(scenario, case, lambda: Master(case.loop), streaming)
    return master


def check_case(scenario: Scenario, case: Case, check: Callable[[], Any],
               streaming: bool = False) -> Any:
    """Check one case of a scenario: its loop, the size of its record, its signal names.

    Parameters
    ----------
    scenario : Scenario
        The scenario (its file is named in errors, its ``[plot] units`` checked).
    case : Case
        The case, or the scenario's base loop (errors then name no case).
    check : callable
        Checks the loop and returns what checked it: a :class:`Master`, or a
        :class:`~twodof.cosim.checks.CheckedLoop` (a check without the FMUs).
    streaming : bool
        Whether the results go to a directory (a large case streams); else a record that
        would not fit in memory is refused.

    Returns
    -------
    Master or CheckedLoop
        What ``check`` returned.

    Raises
    ------
    ConfigError
        One line naming the file, the case and the key.
    """
    try:
        checked = check()
        if not streaming:
            checked.check_record_fits()
        if case.metrics is not None:
            for role in ("reference", "output", "effort"):
                name = getattr(case.metrics, role)
                if name is not None and name not in checked.record_columns:
                    raise ConfigError(f"not a recorded signal (recorded: "
                                      f"{', '.join(checked.record_columns)})",
                                      key=f"metrics.{role}", value=name)
        _check_plot_units(scenario, checked)
    except ConfigError as exc:  # the loop's keys are the scenario's (Loop.key_prefix)
        prefix = "" if case is scenario.base else f"(case {case.name}) "
        raise exc.in_file(str(scenario.path), prefix) from None
    return checked


def _check_plot_units(scenario: Scenario, master: Any) -> None:
    """Refuse ``[plot] units`` that name no recorded signal or do not convert (before a run)."""
    from twodof.plotting.style import convert

    if not scenario.plot.units:
        return
    quantities = signal_quantities(master)
    for name, unit in scenario.plot.units.items():
        if name not in quantities:
            raise ConfigError(f"not a recorded signal (recorded: "
                              f"{', '.join(master.record_columns)})", key="plot.units",
                              value=name)
        try:
            convert(quantities[name].unit, unit)
        except ValueError as exc:
            raise ConfigError(str(exc), key=f"plot.units.{name}", value=unit) from None


def case_metrics(case: Case, frame: Any, diverged: bool = False) -> dict[str, float]:
    """Metrics of one case's results as its ``[metrics]`` table asks (empty without one).

    ``frame`` is the case's DataFrame, or for a streamed case the mapping of its time and
    metric signals to :class:`~twodof.results.streaming.FileColumn` (step and tracking metrics are
    then computed block by block; a frequency response reads its columns into memory).

    ``frequency_response`` gives ``frequency[i]`` [rad/s], ``gain[i]`` [-] and
    ``phase_deg[i]`` [deg] for ``i = 1 … F``. A run that ``diverged`` (stopped at a bound)
    has no steady state to judge: it gets only the whole-run figures ``overall_*`` of the
    tracking metrics (none for the other kinds).
    """
    if case.metrics is None or (diverged and case.metrics.kind != "tracking"):
        return {}
    spec = case.metrics
    if not isinstance(frame, pd.DataFrame):  # streamed: columns in files, read in blocks
        columns = (frame["time"], frame[spec.output], frame[spec.reference],
                   frame[str(spec.effort)])
        if diverged:
            whole = tracking_metrics_in_blocks(*columns, start=float(columns[0][0]))
            return {k: v for k, v in whole.items() if k.startswith("overall_")}
        if spec.kind == "step":
            return step_metrics_in_blocks(*columns, band=spec.band).as_dict()
        if spec.kind == "tracking":
            return tracking_metrics_in_blocks(*columns, start=spec.start)
        # a frequency response (a few periods of sines): its columns fit in memory
        frame = pd.DataFrame({name: column[:] for name, column in frame.items()})
    t = frame["time"].to_numpy()
    if diverged:
        whole = tracking_metrics(t, frame[spec.output].to_numpy(),
                                 frame[spec.reference].to_numpy(),
                                 frame[str(spec.effort)].to_numpy(), start=float(t[0]))
        return {k: v for k, v in whole.items() if k.startswith("overall_")}
    y = frame[spec.output].to_numpy()
    r = frame[spec.reference].to_numpy()
    if spec.kind == "frequency_response":
        gain, phase = sine_gains(t, y, r, spec.frequencies, start=spec.start)
        result: dict[str, float] = {}
        for i, (w, g, p) in enumerate(zip(spec.frequencies, gain, phase, strict=True), 1):
            result.update({f"frequency[{i}]": w, f"gain[{i}]": float(g),
                           f"phase_deg[{i}]": float(np.degrees(p))})
        return result
    u = frame[str(spec.effort)].to_numpy()
    if spec.kind == "tracking":
        return tracking_metrics(t, y, r, u, start=spec.start)
    return step_metrics(t, y, r, u, band=spec.band).as_dict()


def select_cases(scenario: Scenario, cases: Sequence[str] | None = None) -> list[Case]:
    """Return the cases named (default all) in that order; ConfigError for an unknown one."""
    if not cases:
        return list(scenario.cases)
    known = {c.name: c for c in scenario.cases}
    for name in cases:
        if name not in known:
            raise ConfigError(f"no such case (cases: {', '.join(known)})",
                              key="--case", value=name, file=str(scenario.path))
    return [known[name] for name in cases]


class _Progress:
    """A progress bar over the steps of all selected cases (stderr), or nothing."""

    def __init__(self, masters: Sequence[Master], enabled: bool | None, title: str):
        if enabled is None:  # default: only where a person watches a terminal
            enabled = sys.stderr.isatty()
        self.bar: Any = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=sum(m.n_ticks + 1 for m in masters), unit="step",
                            unit_scale=True, desc=title, file=sys.stderr, leave=False,
                            dynamic_ncols=True)

    def sink(self, inner: Callable[[np.ndarray, np.ndarray], None] | None, case: str
             ) -> Callable[[np.ndarray, np.ndarray], None] | None:
        """``inner`` (may be None), also advancing the bar by each block's rows."""
        if self.bar is None:
            return inner
        bar = self.bar

        def sink(times: np.ndarray, rows: np.ndarray) -> None:
            if inner is not None:
                inner(times, rows)
            bar.set_postfix_str(case, refresh=False)
            bar.update(len(times))
        return sink

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _case_metrics_with_analysis(case: Case, frame: Any, master: Master,
                                result: Result) -> dict[str, float]:
    """Compute the case's metrics and its ``[analysis]`` (its data and kind into ``result``)."""
    computed = case_metrics(case, frame, diverged=master.divergence is not None)
    if case.analysis is not None:  # the study's analysis kind (twodof.studies.plugin)
        from twodof.studies.catalog import analysis_kinds

        kind = analysis_kinds()[case.analysis]
        outcome = _analysis(case.analysis, kind, master, case)
        computed.update(outcome.metrics)
        result.analyses[case.name] = outcome.data
        result.analysis_kinds[case.analysis] = kind
    return computed


def _analysis_inputs(master: Master, case: Case) -> str:
    """Spell what an analysis reads as canonical JSON: its cache key (AnalysisKind.cache)."""
    components = [{"name": c.name, "role": c.role,
                   "fmu": master.descriptions[c.name].model_identifier,
                   "parameters": master.parameter_values(c.name),
                   "stride": master.strides[c.name]} for c in master.loop.components]
    metrics = dataclasses.asdict(case.metrics) if case.metrics is not None else None
    return json.dumps({"step": master.step, "components": components, "metrics": metrics},
                      sort_keys=True, allow_nan=True, default=repr)


def _analysis(kind_name: str, kind: Any, master: Master, case: Case) -> Any:
    """Run the case's analysis, or read its result back from the disk cache."""
    import inspect

    from twodof.design import cache

    if not kind.cache:
        return kind.analyse(master, case)
    name, key = f"analysis.{kind_name}", _analysis_inputs(master, case)
    source = Path(inspect.getfile(kind.analyse)).resolve().parent
    kept = cache.load_object(name, key, source)
    if kept is not None:
        return kept
    outcome = kind.analyse(master, case)
    cache.store_object(name, key, outcome, source)
    return outcome


def _metric_units(case: Case, computed: dict[str, Any], quantities: dict[str, Quantity],
                  diverged: bool) -> dict[str, str | None]:
    """``"<case>.<metric>" → unit`` of a case's metrics."""
    roles: dict[str, str | None] = {}
    if case.metrics is not None:
        for role in ("output", "reference", "effort"):
            name = getattr(case.metrics, role)
            roles[role] = quantities[name].unit if name in quantities else None
    units = {f"{case.name}.{key}": metric_unit(key, roles) for key in computed}
    if diverged:
        units[f"{case.name}.diverged_at"] = "s"
    return units


def run_scenario(scenario: Scenario, out_dir: Path | str | None = None,
                 cases: Sequence[str] | None = None,
                 timeout: float | None = None, progress: bool | None = False,
                 formats: Sequence[str] = ("png",),
                 stream_bytes: int = STREAM_BYTES, isolate: bool = False) -> Result:
    """Run the selected cases (default all) and, with ``out_dir``, write the results.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (:func:`twodof.scenario.loading.load_scenario`), resolved here first
        (:func:`twodof.scenario.resolve.resolve_scenario`: FMUs located or built, designs
        computed) unless it is already.
    out_dir : Path or str, optional
        Output directory (see :mod:`twodof.results.output_files` for the files); a previous run
        there is
        replaced whole, a non-empty directory of other files is refused.
    cases : sequence of str, optional
        Case names (default all).
    timeout : float, optional
        Wall-clock limit per case [s].
    progress : bool or None
        Progress bar on stderr; None: only when stderr is a terminal.
    formats : sequence of {"png", "svg", "pdf"}
        Figure formats.
    stream_bytes : int
        With ``out_dir``, a case whose rows would take more memory than this is streamed
        (:mod:`twodof.results.streaming`): its rows go to the files block by block, its metrics
        are computed from disk, and its frame in the result keeps every k-th row (at most
        :data:`~twodof.results.streaming.PLOT_ROWS`; ``frame.attrs["thinned"] = k``).
    isolate : bool
        Run each case in a child process (:mod:`twodof.cosim.isolated`): a ``timeout``
        then also stops an FMU call that never returns, and an FMU that crashes takes
        only its case down. Costs a Python start-up per case; same results.

    Returns
    -------
    Result
        Frames, metrics with units, analyses, and the files written.

    Raises
    ------
    ConfigError
        The scenario cannot be resolved, or a check refuses it, before anything runs.
    FMUCallError, RunTimeoutError
        A case failed or exceeded ``timeout``: the cases before it and its rows up to its
        last good communication point are kept (and written), its status and error
        recorded, and the error propagates with ``results`` set.
    """
    scenario = resolve_scenario(scenario)  # the one place a run resolves (a no-op if done)
    with interrupts.deferred():  # Ctrl-C stops between steps, never inside a write
        return _run_scenario(scenario, out_dir, cases, timeout, progress, formats,
                             stream_bytes, isolate)


def _run_scenario(scenario: Scenario, out_dir: Path | str | None,
                  cases: Sequence[str] | None, timeout: float | None,
                  progress: bool | None, formats: Sequence[str], stream_bytes: int,
                  isolate: bool) -> Result:
    """:func:`run_scenario` with SIGINT deferred."""
    selected = select_cases(scenario, cases)
    # check everything before running
    masters = check_scenario(scenario, selected, streaming=out_dir is not None)
    result = Result(scenario, selected, {}, {})
    for case, master in zip(selected, masters, strict=True):
        result.quantities[case.name] = signal_quantities(master)
    target = OutputDirectory(Path(out_dir)) if out_dir is not None else None
    staging = target.__enter__() if target is not None else None
    bar = _Progress(masters, progress, scenario.name)
    streamed: list[str] = []
    try:
        writer = TimeseriesWriter(staging / "timeseries.csv", masters) if staging else None
        for case, master in zip(selected, masters, strict=True):
            sink = writer.sink(case.name, master.record_columns) if writer else None
            stream = None
            if staging is not None and master.record_bytes() > stream_bytes:
                stream = StreamedCase(case.name, master.record_columns, _metric_signals(case),
                                      master.n_ticks + 1, staging)
                sink = _both(sink, stream.sink)
                streamed.append(case.name)
            try:
                _run_case(result, case, master, timeout, bar.sink(sink, case.name), stream,
                          isolate)
            finally:
                if stream is not None:
                    stream.close()
    finally:
        bar.close()
        if target is not None and staging is not None:
            failing = sys.exc_info()[1]
            try:
                if result.frames:
                    written = write_results(result, staging, formats, timeseries_written=True,
                                            parquet_from_csv=bool(streamed))
                    result.files = [target.path / f.relative_to(staging) for f in written]
            except OSError as exc:
                # a full or read-only disk: keep what is written; a second failure of the
                # same disk must not hide the first error
                if failing is None:
                    raise (exc if isinstance(exc, ResultWriteError)
                           else ResultWriteError(staging, exc.strerror or str(exc))) from None
            finally:
                target.commit()
    return result


def _metric_signals(case: Case) -> list[str]:
    """Return the recorded signals a case's metrics read (output, reference, effort)."""
    if case.metrics is None:
        return []
    names = [case.metrics.output, case.metrics.reference, case.metrics.effort]
    return list(dict.fromkeys(str(n) for n in names if n is not None))


def _both(first: Callable[[np.ndarray, np.ndarray], None] | None,
          second: Callable[[np.ndarray, np.ndarray], None]
          ) -> Callable[[np.ndarray, np.ndarray], None]:
    if first is None:
        return second

    def sink(times: np.ndarray, rows: np.ndarray) -> None:
        first(times, rows)
        second(times, rows)
    return sink


def _run_case(result: Result, case: Case, master: Master, timeout: float | None,
              sink: Callable[[np.ndarray, np.ndarray], None] | None,
              stream: StreamedCase | None = None, isolate: bool = False) -> None:
    """Run one case into ``result``: its frame, status, metrics and their units."""
    metrics = result.metric_values
    run: Callable[..., Any] = master.run
    if isolate:
        from twodof.cosim.isolated import run_isolated

        def run(**options: Any) -> Any:
            return run_isolated(master, **options)
    try:
        if stream is None:
            result.frames[case.name] = run(timeout=timeout, sink=sink)
        else:
            run(timeout=timeout, sink=sink, keep=False)
            result.frames[case.name] = stream.frame()
    except (FMUCallError, RunTimeoutError) as exc:
        if stream is not None:
            result.frames[case.name] = stream.frame()
        elif exc.results is not None:
            result.frames[case.name] = exc.results
        metrics[f"{case.name}.status"] = ("timeout" if isinstance(exc, RunTimeoutError)
                                          else "failed")
        metrics[f"{case.name}.error"] = str(exc)
        raise
    except KeyboardInterrupt:
        if stream is not None:
            result.frames[case.name] = stream.frame()
        elif master.partial_results is not None:
            result.frames[case.name] = master.partial_results
        metrics[f"{case.name}.status"] = "interrupted"
        raise
    if master.divergence is not None:
        metrics[f"{case.name}.status"] = "diverged"
        metrics[f"{case.name}.diverged_at"] = master.divergence.time
        metrics[f"{case.name}.divergence"] = str(master.divergence)
    else:
        metrics[f"{case.name}.status"] = "completed"
    source: Any = result.frames[case.name] if stream is None else stream.columns()
    computed = _case_metrics_with_analysis(case, source, master, result)
    for key, value in computed.items():
        metrics[f"{case.name}.{key}"] = json_value(value)
    result.metric_units.update(_metric_units(case, computed, result.quantities[case.name],
                                             master.divergence is not None))
    for key, value in case.paper.items():
        if key not in computed:
            raise ConfigError("paper value for a metric this case does not compute "
                              f"(computed: {', '.join(computed)})",
                              key=f"cases.{case.name}.paper.{key}", value=value,
                              file=str(result.scenario.path))
        metrics[f"{case.name}.{key}.paper"] = json_value(value)
