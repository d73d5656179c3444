"""Run a scenario's cases and write timeseries, metrics and a plot."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from twodof.analysis import BeltAnalysis, belt_loop_analysis, qube_loop_metrics
from twodof.cosim.master import Master
from twodof.errors import ConfigError, FMUCallError, RunTimeoutError
from twodof.metrics import sine_gains, step_metrics, tracking_metrics
from twodof.plotting import plot_frequency_responses, plot_step_responses
from twodof.scenario import Case, Scenario

__all__ = ["ScenarioResult", "case_metrics", "check_scenario", "run_scenario"]


@dataclass
class ScenarioResult:
    """What a scenario run produced."""

    frames: dict[str, pd.DataFrame]
    metrics: dict[str, float | str | None]
    files: list[Path]
    analyses: dict[str, BeltAnalysis] = dataclasses.field(default_factory=dict)


def check_scenario(scenario: Scenario, cases: Sequence[Case] | None = None) -> list[Master]:
    """Check the base loop, then each case, against the FMUs; return one master per case.

    Errors of the base loop are reported without a case name, so a mistake shared by all
    cases is reported once, where it was written.
    """
    if scenario.base not in scenario.cases:
        _master(scenario, scenario.base)
    return [_master(scenario, case) for case in (cases or scenario.cases)]


def _master(scenario: Scenario, case: Case) -> Master:
    try:
        master = Master(case.loop)
        if case.metrics is not None:
            for role in ("reference", "output", "effort"):
                name = getattr(case.metrics, role)
                if name is not None and name not in master.record_columns:
                    raise ConfigError(f"not a recorded signal (recorded: "
                                      f"{', '.join(master.record_columns)})",
                                      key=f"metrics.{role}", value=name)
    except ConfigError as exc:
        prefix = "" if case is scenario.base else f"(case {case.name}) "
        if exc.key in _SIMULATION_KEYS or (exc.key or "").startswith("limits."):
            exc = ConfigError(exc.reason, key=f"simulation.{exc.key}", value=exc.value)
        raise exc.in_file(str(scenario.path), prefix) from None
    return master


#: Loop keys that a scenario writes under ``[simulation]``.
_SIMULATION_KEYS = ("step", "stop_time", "start_time", "order")


def case_metrics(case: Case, frame: pd.DataFrame, diverged: bool = False) -> dict[str, float]:
    """Metrics of one case's results as its ``[metrics]`` table asks (empty without one).

    ``frequency_response`` gives ``frequency[i]`` [rad/s], ``gain[i]`` [-] and
    ``phase_deg[i]`` [deg] for ``i = 1 … F``. A run that ``diverged`` (stopped at a bound)
    has no steady state to judge: it gets only the whole-run figures ``overall_*`` of the
    tracking metrics (none for the other kinds).
    """
    if case.metrics is None or (diverged and case.metrics.kind != "tracking"):
        return {}
    spec = case.metrics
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


def _json_value(value: float) -> float | str | None:
    """JSON has no infinity: infinite values are written as "inf"/"-inf", NaN as null."""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return None if isinstance(value, float) and math.isnan(value) else value


class _TimeseriesWriter:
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
        path.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(columns=["case", *self.columns]).to_csv(path, index=False)

    def sink(self, case: str, names: Sequence[str]) -> Any:
        """Return a master sink that writes ``case``'s rows (columns ``names``)."""
        def write(times: np.ndarray, rows: np.ndarray) -> None:
            block = pd.DataFrame(rows, columns=list(names))
            block.insert(0, "time", times)
            block = block.reindex(columns=self.columns)
            block.insert(0, "case", case)
            block.to_csv(self.path, mode="a", header=False, index=False,
                         float_format="%.17g")
        return write


def run_scenario(scenario: Scenario, out_dir: Path | None = None,
                 cases: Sequence[str] | None = None,
                 timeout: float | None = None) -> ScenarioResult:
    """Run the selected cases (default all) and, with ``out_dir``, write the results.

    Files written: ``timeseries.csv`` (long format, column ``case``; appended as the runs
    go), ``metrics.json`` (flat ``{"<case>.<metric>": value}``, SI units, NaN as null, with
    ``<case>.status`` = completed, diverged, failed or timeout) and ``<scenario name>.png``.
    If a case fails or exceeds ``timeout`` [s of wall-clock time per case], the cases
    before it and its rows up to its last good communication point are written, its
    status and error recorded, and the error propagates.
    """
    selected = list(scenario.cases)
    if cases:
        known = {c.name: c for c in scenario.cases}
        for name in cases:
            if name not in known:
                raise ConfigError(f"no such case (cases: {', '.join(known)})",
                                  key="--case", value=name, file=str(scenario.path))
        selected = [known[name] for name in cases]
    masters = check_scenario(scenario, selected)  # check everything before running
    writer = (_TimeseriesWriter(Path(out_dir) / "timeseries.csv", masters)
              if out_dir is not None else None)
    frames: dict[str, pd.DataFrame] = {}
    metrics: dict[str, float | None] = {}
    analyses: dict[str, BeltAnalysis] = {}
    files: list[Path] = []
    try:
        for case, master in zip(selected, masters, strict=True):
            sink = writer.sink(case.name, master.record_columns) if writer else None
            try:
                frames[case.name] = master.run(timeout=timeout, sink=sink)
            except (FMUCallError, RunTimeoutError) as exc:
                if exc.results is not None:
                    frames[case.name] = exc.results
                metrics[f"{case.name}.status"] = ("timeout" if isinstance(exc, RunTimeoutError)
                                                  else "failed")
                metrics[f"{case.name}.error"] = str(exc)
                raise
            except KeyboardInterrupt:
                if master.partial_results is not None:
                    frames[case.name] = master.partial_results
                raise
            if master.divergence is not None:
                metrics[f"{case.name}.status"] = "diverged"
                metrics[f"{case.name}.diverged_at"] = master.divergence.time
                metrics[f"{case.name}.divergence"] = str(master.divergence)
            else:
                metrics[f"{case.name}.status"] = "completed"
            computed = case_metrics(case, frames[case.name], diverged=master.divergence
                                    is not None)
            if case.analysis == "qube_loop":
                computed.update(qube_loop_metrics(master))
            elif case.analysis == "belt_loop":
                frequencies = case.metrics.frequencies if case.metrics is not None else ()
                analyses[case.name] = belt_loop_analysis(master, frequencies)
                computed.update(analyses[case.name].metrics)
            for key, value in computed.items():
                metrics[f"{case.name}.{key}"] = _json_value(value)
            for key, value in case.paper.items():
                if key not in computed:
                    raise ConfigError("paper value for a metric this case does not compute "
                                      f"(computed: {', '.join(computed)})",
                                      key=f"cases.{case.name}.paper.{key}", value=value,
                                      file=str(scenario.path))
                metrics[f"{case.name}.{key}.paper"] = _json_value(value)
    finally:
        if out_dir is not None and frames:
            files = _write(scenario, selected, frames, metrics, Path(out_dir), analyses)
    return ScenarioResult(frames, metrics, files, analyses)


def _format(value: float | str | None) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return "∞" if value == "inf" else value
    return f"{value:.6g}"


def _paper_table(scenario: Scenario, selected: list[Case],
                 metrics: dict[str, float | str | None]) -> str:
    """Markdown table: settling time, overshoot and every metric with a printed value."""
    lines = [f"# {scenario.title or scenario.name}", "",
             "| case | metric | computed | paper |", "|---|---|---|---|"]
    for case in selected:
        step = case.metrics is not None and case.metrics.kind == "step"
        keys = [*(["settling_time", "overshoot"] if step else []),
                *[k for k in case.paper if not (step and k in ("settling_time", "overshoot"))]]
        for key in keys:
            computed = metrics.get(f"{case.name}.{key}")
            printed = metrics.get(f"{case.name}.{key}.paper", "—")
            lines.append(f"| {case.name} | {key} | {_format(computed)} | {_format(printed)} |")
    return "\n".join(lines) + "\n"


def _write_frequency_responses(scenario: Scenario, analyses: dict[str, BeltAnalysis],
                               metrics: dict[str, float | None], out_dir: Path) -> list[Path]:
    """``frequency_response.csv`` (long format) and a Fig. 11-like plot of the analyses."""
    rows = []
    for case, a in analyses.items():
        rows.append(pd.DataFrame({"case": case, "structure": a.structure,
                                  "frequency": a.frequency, "abs_T": np.abs(a.T),
                                  "abs_S": np.abs(a.S), "abs_Omega": np.abs(a.Omega),
                                  "inverse_abs_Wu": a.inverse_Wu}))
    csv = out_dir / "frequency_response.csv"
    pd.concat(rows, ignore_index=True).to_csv(csv, index=False, float_format="%.17g")
    first = next(iter(analyses.values()))
    markers = {}
    for case in analyses:
        w = [metrics.get(f"{case}.frequency[{i}]") for i in range(1, 64)]
        gains = [metrics.get(f"{case}.gain[{i}]") for i in range(1, 64)]
        points = [(f, g) for f, g in zip(w, gains, strict=True) if f is not None]
        if points:
            markers[f"{case} (co-simulated)"] = (np.array([p[0] for p in points]),
                                                 np.array([p[1] for p in points]))
    png = plot_frequency_responses(
        first.frequency,
        {"tracking |T|": {c: a.T for c, a in analyses.items()},
         "disturbance |S|": {c: a.S for c, a in analyses.items()},
         "robust stability |Omega|": {c: a.Omega for c, a in analyses.items()}},
        title=scenario.title or scenario.name, path=out_dir / f"{scenario.name}_frequency.png",
        bounds={"robust stability |Omega|": ("1/|Wu|", first.inverse_Wu)},
        markers={"tracking |T|": markers})
    return [csv, png]


def _write(scenario: Scenario, selected: list[Case], frames: dict[str, pd.DataFrame],
           metrics: dict[str, float | None], out_dir: Path,
           analyses: dict[str, BeltAnalysis] | None = None) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "timeseries.csv", out_dir / "metrics.json"]
    files[1].write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    if any(c.paper for c in selected):
        files.append(out_dir / "table.md")
        files[-1].write_text(_paper_table(scenario, selected, metrics))
    if analyses:
        files += _write_frequency_responses(scenario, analyses, metrics, out_dir)
    spec = next((c.metrics for c in selected if c.metrics is not None), None)
    if spec is not None:
        files.append(plot_step_responses(
            frames, output=spec.output, reference=spec.reference, effort=spec.effort,
            title=scenario.title or scenario.name, path=out_dir / f"{scenario.name}.png",
            time_max=scenario.plot.time_max, time_min=scenario.plot.time_min,
            components=scenario.plot.components, error=scenario.plot.error))
    return files
