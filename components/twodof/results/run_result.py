"""What a scenario run returns: time series, metrics with units, a figure, files.

>>> import twodof
>>> result = twodof.run("qube_pd_step")                       # doctest: +SKIP
>>> result.metrics                                            # doctest: +SKIP
          case         metric     value unit  paper
0           pd  settling_time  0.171...    s    NaN
...
>>> fig = result.plot()                                       # doctest: +SKIP
>>> result.save("runs/qube_pd_step")                          # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from twodof.quantities import Quantity

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from twodof.scenario.loading import Case, Scenario

__all__ = ["Result", "ScenarioResult"]

#: Entries of :attr:`Result.metric_values` that describe a run rather than measure it.
_STATUS_KEYS = ("status", "error", "divergence")


@dataclass
class Result:
    """The results of running some cases of a scenario.

    Attributes
    ----------
    scenario : Scenario
        The scenario that was run.
    cases : list of Case
        The cases that were selected, in run order.
    frames : dict of str to DataFrame
        Per case: column ``time`` [s] and one column per recorded signal (the rows up to a
        failure for a failed case).
    metric_values : dict
        Flat ``"<case>.<metric>" → value`` (floats, or strings for ``status``, ``error``,
        ``divergence``; ``"<case>.<metric>.paper"`` for printed values).
    quantities : dict of str to dict of str to Quantity
        Per case, each recorded signal's unit and description.
    metric_units : dict of str to str or None
        ``"<case>.<metric>" → unit``.
    analyses : dict
        Per case with an ``[analysis]``: what its kind computed besides metrics
        (:attr:`twodof.studies.plugin.CaseAnalysis.data`).
    analysis_kinds : dict
        ``[analysis] kind`` → the :class:`~twodof.studies.plugin.AnalysisKind` that computed
        them (it draws their figures and writes their tables).
    files : list of Path
        Files written (empty until saved).
    """

    scenario: Scenario
    cases: list[Case]
    frames: dict[str, pd.DataFrame]
    metric_values: dict[str, Any]
    quantities: dict[str, dict[str, Quantity]] = dataclasses.field(default_factory=dict)
    metric_units: dict[str, str | None] = dataclasses.field(default_factory=dict)
    analyses: dict[str, Any] = dataclasses.field(default_factory=dict)
    analysis_kinds: dict[str, Any] = dataclasses.field(default_factory=dict)
    files: list[Path] = dataclasses.field(default_factory=list)

    @property
    def signal_quantities(self) -> dict[str, Quantity]:
        """Every recorded signal of any case (the first case's description wins)."""
        merged: dict[str, Quantity] = {}
        for per_case in self.quantities.values():
            for name, q in per_case.items():
                merged.setdefault(name, q)
        return merged

    @property
    def units(self) -> dict[str, str | None]:
        """Signal name → unit (None where the FMU declares none)."""
        return {name: q.unit for name, q in self.signal_quantities.items()}

    @property
    def status(self) -> dict[str, str]:
        """Case → ``completed``, ``diverged``, ``failed`` or ``timeout``."""
        return {c.name: str(self.metric_values[f"{c.name}.status"]) for c in self.cases
                if f"{c.name}.status" in self.metric_values}

    @property
    def timeseries(self) -> pd.DataFrame:
        """All cases in long format: ``case``, ``time`` [s], then every recorded signal.

        ``DataFrame.attrs["units"]`` maps each column to its unit.
        """
        frames = [frame.assign(case=name) for name, frame in self.frames.items()]
        if not frames:
            return pd.DataFrame(columns=["case", "time"])
        table = pd.concat(frames, ignore_index=True)
        table = table[["case", *[c for c in table.columns if c != "case"]]]
        table.attrs["units"] = {c: u for c, u in self.units.items() if c in table.columns}
        return table

    @property
    def metrics(self) -> pd.DataFrame:
        """Every numeric metric: columns ``case``, ``metric``, ``value``, ``unit``, ``paper``.

        ``paper`` is the value the paper prints where the scenario gives one (else NaN).
        Run descriptions (status, error) are in :attr:`status` instead.
        """
        rows = []
        for case in self.cases:
            prefix = f"{case.name}."
            for key, value in self.metric_values.items():
                if not key.startswith(prefix) or key.endswith(".paper"):
                    continue
                metric = key.removeprefix(prefix)
                if metric in _STATUS_KEYS:
                    continue
                paper = self.metric_values.get(f"{key}.paper")
                rows.append({"case": case.name, "metric": metric,
                             "value": _number(value), "unit": self.metric_units.get(key),
                             "paper": _number(paper)})
        return pd.DataFrame(rows, columns=["case", "metric", "value", "unit", "paper"])

    def metric(self, case: str, name: str) -> float:
        """Return one metric of one case (KeyError naming the metrics it has if absent)."""
        key = f"{case}.{name}"
        if key not in self.metric_values:
            known = sorted({k.split(".", 1)[1] for k in self.metric_values
                            if k.startswith(f"{case}.")})
            raise KeyError(f"no metric {name!r} for case {case!r} (has: {', '.join(known)})")
        return _number(self.metric_values[key])

    def plot(self, cases: Sequence[str] | None = None, *, output: str | None = None,
             reference: str | None = None, effort: str | None = None) -> Figure:
        """Time responses of the cases: output and reference, error, effort, parts.

        Parameters
        ----------
        cases : sequence of str, optional
            Cases to draw (default all that ran).
        output, reference, effort : str, optional
            Signals to draw instead of the scenario's ``[metrics]`` ones.

        Returns
        -------
        matplotlib.figure.Figure
            Axes labelled with each signal's quantity and unit. pyplot does not keep it: in
            a notebook it shows as the cell's value; ``fig.savefig(path)`` writes it.
        """
        from twodof.plotting.figures import step_response_figure

        frames = {name: f for name, f in self.frames.items() if cases is None or name in cases}
        if not frames:
            raise ValueError(f"no results to plot for cases {list(cases or [])} "
                             f"(ran: {', '.join(self.frames)})")
        spec = next((c.metrics for c in self.cases if c.metrics is not None
                     and c.name in frames), None)
        output = output or (spec.output if spec else None)
        reference = reference or (spec.reference if spec else None)
        if output is None or reference is None:
            raise ValueError("the scenario has no [metrics]: name output= and reference=")
        plot = self.scenario.plot
        diverged = {name: _number(self.metric_values.get(f"{name}.diverged_at"))
                    for name in frames
                    if self.metric_values.get(f"{name}.status") == "diverged"}
        return step_response_figure(
            frames, output=output, reference=reference,
            effort=effort or (spec.effort if spec else None),
            title=self.scenario.title or self.scenario.name, time_max=plot.time_max,
            time_min=plot.time_min, components=plot.components, error=plot.error,
            quantities=self.signal_quantities, diverged=diverged,
            display_units=plot.units, error_band=plot.error_band,
            band=spec.band if spec is not None and spec.kind == "step" else None,
            settling={name: (_number(self.metric_values.get(f"{name}.settling_time")),
                             _number(self.metric_values.get(f"{name}.settling_time.paper")))
                      for name in frames})

    def save(self, directory: Path | str, formats: Sequence[str] = ("png",)) -> list[Path]:
        """Write the result files into ``directory`` (replacing a previous run there whole).

        Parameters
        ----------
        directory : Path or str
            Output directory; refused if it is not empty and holds no twodof results.
        formats : sequence of {"png", "svg", "pdf"}
            Figure formats.

        Returns
        -------
        list of Path
            The files written (also stored in :attr:`files`).
        """
        from twodof.results.output_files import OutputDirectory, write_results

        target = OutputDirectory(Path(directory))
        with target as staging:
            written = write_results(self, staging, formats)
        self.files = [target.path / f.relative_to(staging) for f in written]
        return self.files


def _number(value: Any) -> float:
    """Convert a metric value to float: "inf"/"-inf" to infinities, None to NaN."""
    if value is None:
        return float("nan")
    if isinstance(value, str):
        return float(value) if value in ("inf", "-inf") else float("nan")
    return float(value)


#: The name runner users know.
ScenarioResult = Result
