"""Scenario files (TOML) → typed loops, with errors that name file, key and value.

A scenario describes one base loop and optional named cases that override parts of it::

    title = "..."                       # one line for `twodof list`
    record = ["plant.omega"]            # extra variables to record (optional)

    [simulation]                        # base step h [s], stop time [s], order
    step = 0.002
    stop_time = 0.5
    order = "gauss-seidel"              # or "jacobi"
    limits = { "controller.u" = 1e3 }   # divergence bounds (optional): stop and report

    [fmus.plant]                        # one table per FMU instance
    fmu = "QubeServo2"                  # built-in name, or a path to any .fmu
    role = "plant"                      # controller | plant | other
    period = 0.002                      # [s], integer multiple of step
    parameters = { encoder_counts = 2048 }
    ports = { theta = "y" }             # port name -> the FMU's variable (optional)

    [sources.r]                         # see twodof.cosim.signals
    kind = "step"
    amplitude = 2.0

    [[connections]]
    from = "r"
    to = "controller.r"
    # scale = 1.0, offset = 0.0           # target = scale * source + offset (optional);
                                          # stating it accepts differing declared units

    [metrics]                           # step-response metrics of one signal
    reference = "r"
    output = "plant.theta"
    effort = "plant.v_applied"

    [cases.pd.fmus.controller.parameters]   # a case: a partial scenario merged in
    Kp = 6.10

Loading only reads and checks: it builds, fetches and computes nothing. A built-in FMU
name and ``thirdparty:NAME`` stay references (:class:`~twodof.cosim.loop_model.FMUReference`),
a ``design`` stays a :class:`~twodof.cosim.loop_model.DesignSpec` beside the explicit
``parameters``; :func:`twodof.scenario.resolve.resolve_scenario` then locates or builds the built-in
FMUs (``<fmu_dir>/<name>.fmu``, ``fmu_dir``: see :func:`twodof.locations.default_fmu_dir`),
fetches the pinned third-party ones into ``<fmu_dir>/thirdparty`` (see
:mod:`twodof.scenario.thirdparty`) and computes the designs. Any other path resolves relative to
the scenario file as it is read.
"""

from __future__ import annotations

import copy
import difflib
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twodof.choices import FMI_VERSIONS
from twodof.cosim.loop_model import Component, Connection, DesignSpec, FMUReference, Loop
from twodof.cosim.signals import Source, source_from_spec
from twodof.errors import ConfigError, did_you_mean
from twodof.fmu.builder import BACKENDS, BUILTIN_FMUS, DEFAULT_BACKEND, fmu_names
from twodof.fmu.registry import ComponentError
from twodof.locations import default_fmu_dir
from twodof.scenario import keys
from twodof.scenario.keys import METRIC_KINDS
from twodof.scenario.thirdparty import THIRDPARTY_PREFIX, pinned_thirdparty
from twodof.scenario.toml_file import read_toml
from twodof.studies.catalog import analysis_kinds, design_names

__all__ = ["Case", "MetricsSpec", "PlotSpec", "Scenario", "default_fmu_dir", "load_case",
           "load_scenario", "override_path"]

# The accepted keys of each table, and their defaults, are those of twodof.scenario.keys
# (from which the documentation's scenario reference is generated, too).
_TOP_KEYS = keys.TOP.names
_SIMULATION_KEYS = keys.SIMULATION.names
_FMU_KEYS = keys.FMUS.names
_CONNECTION_KEYS = keys.CONNECTIONS.names
_METRICS_KEYS = keys.METRICS.names
_ANALYSIS_KEYS = keys.ANALYSIS.names
_CASE_KEYS = keys.CASES.names
_PLOT_KEYS = keys.PLOT.names


@dataclass(frozen=True)
class MetricsSpec:
    """Which metrics of which signals a case reports.

    ``kind`` is ``step`` (step-response figures, settling band ``band`` [-]), ``tracking``
    (error figures from ``start`` [s] on) or ``frequency_response`` (gain and phase from
    ``reference`` to ``output`` at ``frequencies`` [rad/s], fitted from ``start`` on).
    """

    reference: str
    output: str
    effort: str | None
    band: float = 0.02
    kind: str = "step"
    start: float = 0.0
    frequencies: tuple[float, ...] = ()


@dataclass(frozen=True)
class PlotSpec:
    """Figure options: time axis [s], extra signals, a tracking-error panel, display units.

    ``error_band`` is a printed tolerance of the tracking error as a fraction of the final
    reference [-], drawn on the error panel.
    """

    time_max: float | None = None
    components: tuple[str, ...] = ()
    time_min: float | None = None
    error: bool = False
    units: Mapping[str, str] = field(default_factory=dict)
    error_band: float | None = None


@dataclass(frozen=True)
class Case:
    """One runnable variant of a scenario (runnable once resolved: :attr:`resolved`)."""

    name: str
    description: str
    loop: Loop
    metrics: MetricsSpec | None
    analysis: str | None = None
    paper: Mapping[str, float] = field(default_factory=dict)

    @property
    def resolved(self) -> bool:
        """Whether every component has its FMU file and no design pending."""
        return all(c.resolved for c in self.loop.components)


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario file: its cases, checked; ready to run once resolved.

    :func:`load_scenario` gives it with its FMUs and designs unresolved;
    :func:`twodof.scenario.resolve.resolve_scenario` returns it ready to run (:attr:`resolved`).
    """

    name: str
    title: str
    description: str
    path: Path
    cases: tuple[Case, ...]
    base: Case
    plot: PlotSpec = PlotSpec()
    fmu_dir: Path | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)
    backend: str | None = None
    fmi: int | None = None

    @property
    def resolved(self) -> bool:
        """Whether the base loop and every case are ready to run (FMU files, designs applied)."""
        return self.base.resolved and all(c.resolved for c in self.cases)

    @property
    def case_names(self) -> list[str]:
        """Names of the cases, in file order."""
        return [c.name for c in self.cases]

    def case(self, name: str) -> Case:
        """Return the case ``name`` (ConfigError naming the cases if there is none)."""
        for case in self.cases:
            if case.name == name:
                return case
        raise ConfigError(f"no such case (cases: {', '.join(self.case_names)})",
                          key="case", value=name, file=str(self.path))

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """Reload the scenario with ``overrides`` applied to the base loop and every case.

        Parameters
        ----------
        overrides : mapping
            ``name → value`` as in a sweep's ``--vary``: ``COMPONENT.PARAMETER``
            (``controller.Kp``), ``COMPONENT.design.OPTION`` or a dotted scenario key
            (``simulation.stop_time``); applied after each case's own table, on top of
            the overrides this scenario already has.

        Returns
        -------
        Scenario
            A new scenario, checked like the file and, like any loaded one, not resolved
            (:func:`twodof.scenario.resolve.resolve_scenario`; running it resolves it).
        """
        return load_scenario(self.path, self.fmu_dir, {**self.overrides, **overrides},
                             backend=self.backend, fmi=self.fmi)


def _unknown_keys(table: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> None:
    for key in table:
        if key not in allowed:
            close = difflib.get_close_matches(key, allowed, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else \
                f" (allowed: {', '.join(allowed)})"
            raise ConfigError(f"unknown key{hint}", key=f"{where}{key}")


def _table(value: Any, key: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ConfigError("must be a table", key=key, value=value)
    return value


def _merge(base: dict[str, Any], override: Mapping[str, Any], path: str = "") -> dict[str, Any]:
    """Deep-merge ``override`` into ``base``.

    Tables merge key by key, other values replace, with one exception: a component table
    (``fmus.NAME``) that names a different ``fmu`` replaces the base's ``fmu``, ``design``
    and ``parameters`` whole, because another FMU has other parameters; the component's
    place in the loop (``role``, ``period``) is kept unless the case sets it too.
    """
    merged = copy.deepcopy(base)
    for key, value in override.items():
        replaces_fmu = (path == "fmus." and isinstance(value, Mapping) and "fmu" in value
                        and isinstance(merged.get(key), Mapping)
                        and value["fmu"] != merged[key].get("fmu"))
        if replaces_fmu:
            slot = {k: merged[key][k] for k in ("role", "period") if k in merged[key]}
            merged[key] = {**slot, **copy.deepcopy(value)}
        elif isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = _merge(dict(merged[key]), value, f"{path}{key}.")
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _number(table: Mapping[str, Any], name: str, key: str, default: Any = None) -> Any:
    value = table.get(name, default)
    if value is None:
        raise ConfigError("is required", key=f"{key}{name}")
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
        raise ConfigError("must be a number", key=f"{key}{name}", value=value)
    return float(value)


def _fmu_reference(value: Any, key: str, base_dir: Path, fmu_dir: Path,
                   backend: str = DEFAULT_BACKEND, fmi: int = 2) -> Path | FMUReference:
    """Check an ``fmu`` value: a path (relative to the scenario), else a reference to resolve."""
    if not isinstance(value, str) or not value:
        raise ConfigError("must be a built-in FMU name, thirdparty:NAME or a path to a .fmu "
                          "file", key=key, value=value)
    if value.startswith(THIRDPARTY_PREFIX):
        try:
            pinned_thirdparty(value.removeprefix(THIRDPARTY_PREFIX))
        except KeyError as exc:
            raise ConfigError(exc.args[0], key=key, value=value) from None
        return FMUReference(value, backend, fmu_dir)  # runs as its model description says
    if value.endswith(".fmu") or "/" in value or "\\" in value:
        path = Path(value)
        return path if path.is_absolute() else base_dir / path
    try:
        # a built-in name reads no registration: a broken one only stops what names it
        if value not in BUILTIN_FMUS and value not in fmu_names():
            registered = [name for name in fmu_names() if name not in BUILTIN_FMUS]
            listed = f"built-in: {', '.join(BUILTIN_FMUS)}" + (
                f"; registered: {', '.join(registered)}" if registered else "")
            hint = did_you_mean(value, [*BUILTIN_FMUS, *registered])
            raise ConfigError(f"unknown built-in FMU ({listed}){hint}", key=key, value=value)
    except ComponentError as exc:  # a registered component's files: the reason names them
        raise ConfigError(exc.reason, key=key, value=value) from None
    return FMUReference(value, backend, fmu_dir, fmi)


def _fmi(value: Any, key: str) -> int:
    """Check an FMI version (the ``fmi`` key, ``--fmi``): 2 or 3."""
    if isinstance(value, bool) or value not in FMI_VERSIONS:
        raise ConfigError(f"must be {' or '.join(map(str, FMI_VERSIONS))} (the FMI version of "
                          f"a built-in FMU)", key=key, value=value)
    return int(value)


def _components(data: Mapping[str, Any], base_dir: Path, fmu_dir: Path,
                backend: str = DEFAULT_BACKEND, fmi: int = 2) -> list[Component]:
    fmus = _table(data.get("fmus", {}), "fmus")
    if not fmus:
        raise ConfigError("at least one FMU is required", key="fmus")
    components = []
    for name, spec in fmus.items():
        where = f"fmus.{name}."
        spec = _table(spec, f"fmus.{name}")
        _unknown_keys(spec, _FMU_KEYS, where)
        if "fmu" not in spec:
            raise ConfigError("is required", key=f"{where}fmu")
        period = spec.get("period")
        if period is not None:
            period = _number(spec, "period", where)
        design = _design_spec(spec.get("design"), f"{where}design")
        parameters = _table(spec.get("parameters", {}), f"{where}parameters")
        ports = _table(spec.get("ports", {}), f"{where}ports")
        for port, real in ports.items():
            if not isinstance(real, str):
                raise ConfigError("must name a variable of the FMU", key=f"{where}ports.{port}",
                                  value=real)
        version = _fmi(spec["fmi"], f"{where}fmi") if "fmi" in spec else fmi
        components.append(Component(
            name=name,
            fmu=_fmu_reference(spec["fmu"], f"{where}fmu", base_dir, fmu_dir, backend,
                               version),
            role=spec.get("role", keys.FMUS.default("role")),
            period=period,
            parameters=dict(parameters),
            key=f"fmus.{name}",
            ports=dict(ports),
            design=design,
        ))
    return components


def _design_spec(spec: Any, key: str) -> DesignSpec | None:
    """Check a ``design``: ``"name"`` or ``{ name = "...", option = ... }`` (not computed).

    The name must be a registered design; its options are checked by the design itself,
    when the scenario is resolved (:func:`twodof.scenario.resolve.resolve_scenario`).
    """
    if spec is None:
        return None
    options = dict(_table(spec, key)) if not isinstance(spec, str) else {"name": spec}
    name = options.pop("name", None)
    names = design_names()
    if name not in names:
        hint = did_you_mean(str(name), list(names))
        raise ConfigError(f"unknown design (designs: {', '.join(names)}){hint}",
                          key=f"{key}.name" if not isinstance(spec, str) else key, value=name)
    return DesignSpec(str(name), options, key)


def _sources(data: Mapping[str, Any]) -> dict[str, Source]:
    sources: dict[str, Source] = {}
    for name, spec in _table(data.get("sources", {}), "sources").items():
        spec = _table(spec, f"sources.{name}")
        try:
            sources[name] = source_from_spec(spec)
        except ValueError as exc:
            raise ConfigError(str(exc), key=f"sources.{name}") from None
    return sources


def _connections(data: Mapping[str, Any]) -> list[Connection]:
    raw = data.get("connections", [])
    if not isinstance(raw, list):
        raise ConfigError("must be an array of tables {from, to}", key="connections")
    connections = []
    for i, item in enumerate(raw):
        key = f"connections[{i}]"
        item = _table(item, key)
        _unknown_keys(item, _CONNECTION_KEYS, f"{key}.")
        for end in ("from", "to"):
            if not isinstance(item.get(end), str):
                raise ConfigError("must be a signal name such as 'plant.theta'",
                                  key=f"{key}.{end}", value=item.get(end))
        scale = _number(item, "scale", f"{key}.") if "scale" in item else None
        offset = _number(item, "offset", f"{key}.", keys.CONNECTIONS.default("offset"))
        for name, value in (("scale", scale), ("offset", offset)):
            if value is not None and not math.isfinite(value):
                raise ConfigError("must be finite", key=f"{key}.{name}", value=value)
        connections.append(Connection(item["from"], item["to"], key, scale, offset))
    return connections


def _metrics(data: Mapping[str, Any]) -> MetricsSpec | None:
    if "metrics" not in data:
        return None
    spec = _table(data["metrics"], "metrics")
    _unknown_keys(spec, _METRICS_KEYS, "metrics.")
    kind = spec.get("kind", keys.METRICS.default("kind"))
    if kind not in METRIC_KINDS:
        raise ConfigError(f"unknown metrics kind (kinds: {', '.join(METRIC_KINDS)})",
                          key="metrics.kind", value=kind)
    names: dict[str, str | None] = {"effort": None}
    roles = ("reference", "output") if kind == "frequency_response" else \
        ("reference", "output", "effort")
    for role in roles:
        if not isinstance(spec.get(role), str):
            raise ConfigError("must name a recorded signal", key=f"metrics.{role}",
                              value=spec.get(role))
        names[role] = spec[role]
    frequencies: tuple[float, ...] = ()
    if kind == "frequency_response":
        raw = spec.get("frequencies")
        if not isinstance(raw, list) or not raw or not all(
                isinstance(f, int | float) and not isinstance(f, bool)
                and math.isfinite(f) and f > 0 for f in raw):
            raise ConfigError("must be a list of angular frequencies > 0 [rad/s]",
                              key="metrics.frequencies", value=raw)
        frequencies = tuple(float(f) for f in raw)
    start = _number(spec, "start", "metrics.", keys.METRICS.default("start"))
    if not math.isfinite(start):
        raise ConfigError("must be finite", key="metrics.start", value=start)
    band = _number(spec, "band", "metrics.", keys.METRICS.default("band"))
    if not 0.0 < band < 1.0:
        raise ConfigError("must lie in (0, 1)", key="metrics.band", value=band)
    return MetricsSpec(reference=str(names["reference"]), output=str(names["output"]),
                       effort=names["effort"], band=band, kind=kind, start=start,
                       frequencies=frequencies)


def _analysis(data: Mapping[str, Any]) -> str | None:
    if "analysis" not in data:
        return None
    spec = _table(data["analysis"], "analysis")
    _unknown_keys(spec, _ANALYSIS_KEYS, "analysis.")
    kinds = analysis_kinds()
    if spec.get("kind") not in kinds:
        hint = did_you_mean(str(spec.get("kind")), list(kinds))
        raise ConfigError(f"unknown analysis (analyses the studies add: "
                          f"{', '.join(kinds) or 'none'}){hint}",
                          key="analysis.kind", value=spec.get("kind"))
    return str(spec["kind"])


def _plot(data: Mapping[str, Any]) -> PlotSpec:
    spec = _table(data.get("plot", {}), "plot")
    _unknown_keys(spec, _PLOT_KEYS, "plot.")
    time_max = _number(spec, "time_max", "plot.", math.inf)
    time_min = _number(spec, "time_min", "plot.", -math.inf)
    components = spec.get("components", [])
    if not isinstance(components, list) or not all(isinstance(c, str) for c in components):
        raise ConfigError("must be a list of signal names", key="plot.components",
                          value=components)
    error = spec.get("error", keys.PLOT.default("error"))
    if not isinstance(error, bool):
        raise ConfigError("must be true or false", key="plot.error", value=error)
    units = _table(spec.get("units", keys.PLOT.default("units")), "plot.units")
    for name, unit in units.items():
        if not isinstance(unit, str) or not unit:
            raise ConfigError("must be a unit name such as 'rpm'", key=f"plot.units.{name}",
                              value=unit)
    error_band = None
    if "error_band" in spec:
        error_band = _number(spec, "error_band", "plot.")
        if not 0.0 < error_band < 1.0:
            raise ConfigError("must be a fraction of the final reference between 0 and 1 "
                              "(0.002 for ±0.2 %)", key="plot.error_band", value=error_band)
        if not error:
            raise ConfigError("draws on the tracking-error panel: set plot.error = true too",
                              key="plot.error_band", value=error_band)
    return PlotSpec(None if math.isinf(time_max) else time_max, tuple(components),
                    None if math.isinf(time_min) else time_min, error, dict(units),
                    error_band)


def _paper(data: Mapping[str, Any]) -> dict[str, float]:
    paper = {}
    for metric, value in _table(data.get("paper", {}), "paper").items():
        paper[metric] = _number({metric: value}, metric, "paper.")
    return paper


def _limits(simulation: Mapping[str, Any]) -> dict[str, float]:
    raw = _table(simulation.get("limits", {}), "simulation.limits")
    limits = {}
    for signal, bound in raw.items():
        value = _number(raw, signal, "simulation.limits.")
        if not (math.isfinite(value) and value > 0):
            raise ConfigError("must be a finite bound > 0", key=f"simulation.limits.{signal}",
                              value=bound)
        limits[signal] = value
    return limits


def _backend(simulation: Mapping[str, Any], override: str | None) -> str:
    """Choose a case's backend: the caller's choice, else ``simulation.backend``."""
    if override is not None:
        if override not in BACKENDS:
            raise ConfigError(f"must be one of {', '.join(BACKENDS)}", key="--backend",
                              value=override)
        return override
    chosen = simulation.get("backend", keys.SIMULATION.default("backend"))
    if chosen not in BACKENDS:
        raise ConfigError(f"must be one of {', '.join(BACKENDS)} (native: the C99 FMUs; "
                          f"python: the pythonfmu reference)", key="simulation.backend",
                          value=chosen)
    return str(chosen)


def _order(value: Any) -> Any:
    """``simulation.order``: a name, or a list of components (kept as a tuple)."""
    return tuple(value) if isinstance(value, list) else value


def _engine(simulation: Mapping[str, Any]) -> str:
    """``simulation.engine``: who steps the ticks (compiled loop, Python loop, or auto)."""
    from twodof.cosim.kernel import ENGINES

    chosen = simulation.get("engine", keys.SIMULATION.default("engine"))
    if chosen not in ENGINES:
        hint = did_you_mean(str(chosen), ENGINES)
        raise ConfigError(f"must be one of {', '.join(ENGINES)} (auto: the compiled loop "
                          f"where it can be built){hint}", key="simulation.engine",
                          value=chosen)
    return str(chosen)


def _case(name: str, data: Mapping[str, Any], base_dir: Path, fmu_dir: Path,
          backend: str | None = None, fmi: int | None = None) -> Case:
    simulation = _table(data.get("simulation", {}), "simulation")
    _unknown_keys(simulation, _SIMULATION_KEYS, "simulation.")
    chosen = _backend(simulation, backend)
    record = data.get("record", [])
    if not isinstance(record, list) or not all(isinstance(r, str) for r in record):
        raise ConfigError("must be a list of signal names", key="record", value=record)
    loop = Loop(
        components=_components(data, base_dir, fmu_dir, chosen,
                               2 if fmi is None else _fmi(fmi, "--fmi")),
        connections=_connections(data),
        step=_number(simulation, "step", "simulation."),
        stop_time=_number(simulation, "stop_time", "simulation."),
        sources=_sources(data),
        start_time=_number(simulation, "start_time", "simulation.",
                           keys.SIMULATION.default("start_time")),
        order=_order(simulation.get("order", keys.SIMULATION.default("order"))),
        record=tuple(record),
        limits=_limits(simulation),
        engine=_engine(simulation),
        key_prefix="simulation.",
    )
    return Case(name, str(data.get("description", "")), loop, _metrics(data),
                _analysis(data), _paper(data))


def load_scenario(path: Path | str, fmu_dir: Path | str | None = None,
                  overrides: Mapping[str, Any] | None = None,
                  backend: str | None = None, fmi: int | None = None) -> Scenario:
    """Read and check a scenario file; build, fetch and compute nothing.

    Everything that needs no FMU file is checked here: keys, values, built-in FMU names,
    pinned third-party names and design names. The FMU references and designs are
    resolved by :func:`twodof.scenario.resolve.resolve_scenario` (which running does), and the
    loops checked against the FMUs then (:func:`twodof.scenario.runner.check_scenario`).

    Parameters
    ----------
    path : Path or str
        The ``.toml`` file.
    fmu_dir : Path or str, optional
        Directory of built-in FMUs (default :func:`default_fmu_dir`) the references name;
        nothing is read from it here.
    overrides : mapping, optional
        ``name → value`` (see :func:`override_path`), applied to the base loop and, after
        its own table, to every case.
    backend : {"native", "python"}, optional
        Implementation of the built-in FMUs for every case (default: each case's
        ``simulation.backend``, else :data:`twodof.fmu.builder.DEFAULT_BACKEND`).
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs whose ``[fmus.NAME]`` table has no ``fmi`` key
        (default 2; ``run --fmi``).

    Returns
    -------
    Scenario
        The scenario with one :class:`Case` per ``[cases.*]`` table (or one case ``base``),
        not resolved: built-in and third-party FMUs are
        :class:`~twodof.cosim.loop_model.FMUReference`, designs
        :class:`~twodof.cosim.loop_model.DesignSpec` beside the explicit parameters.

    Raises
    ------
    ConfigError
        One line: ``FILE: KEY = VALUE: reason``.
    """
    path = Path(path)
    given_fmu_dir = Path(fmu_dir) if fmu_dir is not None else None
    fmu_dir = given_fmu_dir if given_fmu_dir is not None else default_fmu_dir()
    overrides = dict(overrides or {})
    shown = str(path)
    data = read_toml(path)
    try:
        _unknown_keys(data, _TOP_KEYS, "")
        cases_table = _table(data.get("cases", {}), "cases")
    except ConfigError as exc:
        raise exc.in_file(shown) from None
    try:
        plot = _plot(data)
    except ConfigError as exc:
        raise exc.in_file(shown) from None
    base = {k: v for k, v in data.items() if k not in ("cases", "plot")}
    try:  # the base is a complete loop of its own; its errors belong to no case
        base_case = _case("base", _overridden(base, overrides), path.parent, fmu_dir,
                          backend, fmi)
    except ConfigError as exc:
        raise exc.in_file(shown) from None
    cases = []
    for name, override in cases_table.items():
        try:
            override = _table(override, f"cases.{name}")
            _unknown_keys(override, _CASE_KEYS, f"cases.{name}.")
            _check_case_components(name, override, base)
            case = _case(name, _overridden(_merge(base, override), overrides), path.parent,
                         fmu_dir, backend, fmi)
        except ConfigError as exc:
            raise exc.in_file(shown, f"(case {name}) ") from None
        cases.append(case)
    return Scenario(
        name=path.stem,
        title=str(data.get("title", "")),
        description=str(data.get("description", "")),
        path=path,
        cases=tuple(cases) or (base_case,),
        base=base_case,
        plot=plot,
        fmu_dir=given_fmu_dir,
        overrides=overrides,
        backend=backend,
        fmi=fmi,
    )


def _check_case_components(name: str, override: Mapping[str, Any],
                           base: Mapping[str, Any]) -> None:
    """Refuse a case that sets something of a component the scenario does not have.

    A case may add a component (a table with its ``fmu``); anything else under an unknown
    name is a typo or a component removed from the base.
    """
    fmus = override.get("fmus", {})
    if not isinstance(fmus, Mapping):
        return
    known = list(base.get("fmus", {})) if isinstance(base.get("fmus"), Mapping) else []
    for component, spec in fmus.items():
        if component not in known and not (isinstance(spec, Mapping) and "fmu" in spec):
            raise ConfigError(f"no component {component!r} in the scenario (components: "
                              f"{', '.join(known)}){did_you_mean(component, known)}; a case "
                              f"that adds a component gives its fmu",
                              key=f"cases.{name}.fmus.{component}")


def _overridden(data: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Return a copy of a case's table with ``overrides`` set (:func:`override_path`)."""
    if not overrides:
        return data
    data = copy.deepcopy(data)
    for name, value in overrides.items():
        _set_path(data, override_path(name, data), value, name)
    return data


def override_path(name: str, data: Mapping[str, Any]) -> list[str]:
    """Where an override ``name`` goes in a scenario table.

    ``COMPONENT.PARAMETER`` (``plant.m_d``) is ``fmus.COMPONENT.parameters.PARAMETER``;
    ``COMPONENT.design.OPTION`` is ``fmus.COMPONENT.design.OPTION``; a name that starts with
    a top-level key (``sources.d.amplitude``, ``simulation.stop_time``) is taken literally.
    """
    parts = name.split(".")
    if len(parts) < 2 or not all(parts):
        raise ConfigError("must be COMPONENT.PARAMETER or a dotted scenario key", key=name)
    if parts[0] in _TOP_KEYS:
        return parts
    if parts[0] not in _table(data.get("fmus", {}), "fmus"):
        known = list(_table(data.get("fmus", {}), "fmus"))
        hint = did_you_mean(parts[0], known + list(_TOP_KEYS))
        raise ConfigError(f"no component {parts[0]!r} (components: {', '.join(known)}){hint}",
                          key=name)
    if len(parts) >= 3 and parts[1] == "design":
        return ["fmus", parts[0], "design", *parts[2:]]
    if len(parts) != 2:
        raise ConfigError("a component parameter is COMPONENT.PARAMETER", key=name)
    return ["fmus", parts[0], "parameters", parts[1]]


def _set_path(data: dict[str, Any], path: list[str], value: Any, name: str) -> None:
    node = data
    for key in path[:-1]:
        child = node.get(key)
        if child is None:
            child = node[key] = {}
        if isinstance(child, str) and key == "design":  # design = "name" form
            child = node[key] = {"name": child}
        if not isinstance(child, dict):
            raise ConfigError("cannot set a key inside a value that is not a table", key=name)
        node = child
    node[path[-1]] = value


def load_case(path: Path | str, case: str | None = None,
              overrides: Mapping[str, Any] | None = None,
              fmu_dir: Path | str | None = None, backend: str | None = None,
              fmi: int | None = None) -> Case:
    """One case of a scenario with ``overrides`` applied (the unit of work of a sweep).

    Parameters
    ----------
    path : Path or str
        The scenario file.
    case : str, optional
        A case name; ``None`` takes the only case or the base loop.
    overrides : mapping, optional
        ``name → value`` (see :func:`override_path`), applied after the case's own table.
    fmu_dir : Path or str, optional
        Directory of built-in FMUs.
    backend : {"native", "python"}, optional
        Implementation of the built-in FMUs (see :func:`load_scenario`).
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs without an ``fmi`` key (see :func:`load_scenario`).

    Returns
    -------
    Case
        The case, its loop checked like any scenario's; not resolved
        (:func:`twodof.scenario.resolve.resolve_case`).

    Notes
    -----
    The whole file is checked (every case) once per process and file version; later calls
    for the same file read only this case with its overrides, so a sweep's runs pay for
    their own case and nothing else.
    """
    path = Path(path)
    stat = path.stat() if path.is_file() else None
    key = (str(path), str(path.resolve()), stat.st_mtime_ns if stat else 0,
           stat.st_size if stat else 0, case, None if fmu_dir is None else str(fmu_dir), backend,
           fmi)
    case, merged = _case_table(*key)
    try:
        table = _overridden(merged, overrides) if overrides else copy.deepcopy(merged)
        return _case(case, table, path.parent,
                     Path(fmu_dir) if fmu_dir is not None else default_fmu_dir(), backend, fmi)
    except ConfigError as exc:
        raise exc.in_file(str(path), f"(case {case}) ") from None


@functools.lru_cache(maxsize=64)
def _case_table(given: str, resolved: str, mtime_ns: int, size: int, case: str | None,
                fmu_dir: str | None, backend: str | None,
                fmi: int | None = None) -> tuple[str, dict[str, Any]]:
    """Check the whole scenario file once; return the case's name and merged table.

    Keyed by the path as given (for messages) and as resolved, with the file's mtime and
    size, so an edited file is checked again.
    """
    path = Path(given)
    scenario = load_scenario(path, fmu_dir, backend=backend, fmi=fmi)  # the whole file, once
    data = read_toml(path)
    cases = dict(data.get("cases", {}))
    base = {k: v for k, v in data.items() if k not in ("cases", "plot")}
    if case is None:
        if len(scenario.cases) > 1:
            raise ConfigError(f"choose a case (cases: {', '.join(c.name for c in scenario.cases)})",
                              key="--case", file=str(path))
        case = scenario.cases[0].name
    if case != "base" or cases:
        if case not in cases:
            raise ConfigError(f"no such case (cases: {', '.join(cases)})", key="--case",
                              value=case, file=str(path))
        merged = _merge(base, cases[case])
    else:
        merged = copy.deepcopy(base)
    return case, merged
