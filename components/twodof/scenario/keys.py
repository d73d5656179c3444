"""Every key of a scenario file, once: section, name, TOML type, default and meaning.

This is the one definition of what a scenario file may say. The loader
(:mod:`twodof.scenario.loading`) takes its accepted keys and its defaults from these sections, and
the documentation's scenario reference is generated from them, so the two cannot disagree.

The keys of a ``[sources.NAME]`` table are the fields of the source classes of
:mod:`twodof.cosim.signals` (that is what :func:`twodof.cosim.signals.source_from_spec`
accepts); :func:`source_sections` reads names and defaults from those fields and adds the
type and meaning written here, and refuses a field that has no meaning here.

Units are written in brackets: ``[s]``, ``[rad/s]``, ``[1]`` for a fraction.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from dataclasses import dataclass
from typing import Any, Final

from twodof.choices import FMI_VERSIONS
from twodof.cosim.kernel import ENGINES
from twodof.cosim.loop_model import LIMIT_CHECK_TICKS, ORDERS, ROLES
from twodof.cosim.signals import SOURCE_KINDS, Table
from twodof.fmu.builder import BACKENDS, DEFAULT_BACKEND
from twodof.scenario.toml_text import toml_value

__all__ = ["ANALYSIS", "CASES", "CONNECTIONS", "FMUS", "METRICS", "METRIC_KINDS",
           "PLOT", "REQUIRED", "SECTIONS", "SIMULATION", "SOURCE_KIND", "TOP", "Key", "Section",
           "source_sections"]


class _Required:
    """The default of a key that must be given."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: The default of a key that has to be given.
REQUIRED: Final[Any] = _Required()

#: ``[metrics] kind``: which figures a case reports.
METRIC_KINDS: Final = ("step", "tracking", "frequency_response")


def _choices(names: typing.Iterable[str]) -> str:
    return ", ".join(f"``{name}``" for name in names)


@dataclass(frozen=True)
class Key:
    """One key of a scenario table.

    Parameters
    ----------
    name : str
        The key as written in the file.
    type : str
        Its TOML type (``float``, ``string``, ``table``, ``array of strings``, …).
    meaning : str
        What it does, with its unit in brackets (reST inline markup).
    default : object
        The value the loader takes when the key is absent; :data:`REQUIRED` when it must
        be given, ``None`` when an absent key means "none" or a value computed from
        elsewhere (then ``shown`` says which).
    shown : str
        The default as the documentation shows it, when the value alone does not say it.
    """

    name: str
    type: str
    meaning: str
    default: Any = REQUIRED
    shown: str = ""

    @property
    def required(self) -> bool:
        """Whether the key has to be given."""
        return self.default is REQUIRED

    @property
    def shown_default(self) -> str:
        """The default as text: ``required``, the stated text, or the value in TOML."""
        if self.shown:
            return self.shown
        if self.required:
            return "required"
        if self.default is None:
            return "none"
        if isinstance(self.default, dict):
            return "{}" if not self.default else repr(self.default)
        if isinstance(self.default, list | tuple):
            return "[]" if not self.default else repr(list(self.default))
        return toml_value(self.default)


@dataclass(frozen=True)
class Section:
    """The keys of one table of a scenario file.

    Parameters
    ----------
    title : str
        How the file writes the table (``[simulation]``, ``[fmus.NAME]``).
    meaning : str
        What the table is for (reST inline markup).
    keys : tuple of Key
        Its keys, in the order error messages list them.
    """

    title: str
    meaning: str
    keys: tuple[Key, ...]

    @property
    def names(self) -> tuple[str, ...]:
        """The accepted key names, in order."""
        return tuple(key.name for key in self.keys)

    def key(self, name: str) -> Key:
        """Return the key ``name`` (KeyError if the section has none)."""
        for key in self.keys:
            if key.name == name:
                return key
        raise KeyError(f"{self.title} has no key {name!r}")

    def default(self, name: str) -> Any:
        """Return the loader's default of key ``name`` (KeyError if it is required)."""
        key = self.key(name)
        if key.required:
            raise KeyError(f"{self.title} {name} is required: it has no default")
        return key.default


TOP = Section("Top level", "The base loop: a complete loop of its own, and what every case "
              "starts from.", (
    Key("title", "string", "One line naming the scenario, shown by ``twodof list``.", ""),
    Key("description", "string", "What the scenario (in a case: the case) shows; kept with "
        "the case.", ""),
    Key("simulation", "table", "Time grid, stepping order and run options: see "
        "``[simulation]``."),
    Key("fmus", "table of tables", "One table per FMU instance, named by the component "
        "(``plant``, ``controller``): see ``[fmus.NAME]``; at least one."),
    Key("sources", "table of tables", "Time signals by name (``r``, ``d``): see "
        "``[sources.NAME]``.", {}),
    Key("connections", "array of tables", "Signal connections: see ``[[connections]]``.",
        []),
    Key("record", "array of strings", "Variables to record besides the connected signals, "
        "as ``COMPONENT.VARIABLE``.", []),
    Key("metrics", "table", "Which figures of which signals each case reports: see "
        "``[metrics]``.", None, "none: no metrics"),
    Key("analysis", "table", "A study's loop analysis added to the results: see "
        "``[analysis]``.", None, "none"),
    Key("paper", "table of floats", "The paper's printed value of each metric "
        "(``metric = value``, in the metric's SI unit), written beside the computed one as "
        "``<case>.<metric>.paper``.", {}),
    Key("plot", "table", "Figure options, for the whole scenario (not in a case): see "
        "``[plot]``.", {}),
    Key("cases", "table of tables", "Named variants, each a partial scenario merged over "
        "the base: see ``[cases.NAME]``; without cases the base is the one case, ``base``.",
        {}),
))

SIMULATION = Section("[simulation]", "The time grid ``t_k = start_time + k·step`` and how "
                     "the master steps the FMUs on it.", (
    Key("step", "float", "Base step h [s], > 0; every FMU's period is an integer multiple "
        "of it."),
    Key("stop_time", "float", "End of the run [s], after ``start_time``."),
    Key("start_time", "float", "Start of the run [s]; may be negative (a preview controller "
        "starts early to see the whole reference).", 0.0),
    Key("order", "string or array of strings", f"Stepping order: {_choices(ORDERS)} "
        "(``gauss-seidel``: sources, then components by role — controllers, plants, others "
        "— each seeing what the ones before it produced; ``jacobi``: every FMU from the "
        "previous exchange, one step of delay per connection), or the component names in "
        "the order to step them (Gauss–Seidel, each component once).", ORDERS[0]),
    Key("limits", "table of floats", "Divergence bounds, ``\"COMPONENT.VARIABLE\" = bound`` "
        "(> 0, in the signal's unit): a run whose signal leaves ±bound stops there and is "
        f"reported as ``diverged`` (checked every {LIMIT_CHECK_TICKS} ticks).", {}),
    Key("backend", "string", f"Implementation of the built-in FMUs: {_choices(BACKENDS)} "
        "(``native``: the C99 FMUs; ``python``: the pythonfmu reference); ``--backend`` "
        "overrides it.", DEFAULT_BACKEND),
    Key("engine", "string", f"Who steps the ticks: {_choices(ENGINES)} (``auto``: the "
        "compiled loop where it can be built, else the Python loop).", "auto"),
))

FMUS = Section("[fmus.NAME]", "One FMU instance; ``NAME`` prefixes its signals "
               "(``plant.theta``).", (
    Key("fmu", "string", "A built-in FMU's name (see the FMU reference) or a registered "
        "component's (see how to add a component), "
        "``thirdparty:NAME`` for a pinned third-party FMU, or a path to any ``.fmu`` "
        "(relative to the scenario file)."),
    Key("role", "string", f"{_choices(ROLES)}: the place in the Gauss–Seidel order.",
        "plant"),
    Key("period", "float", "Communication period [s], an integer multiple of "
        "``simulation.step``.", None, "``simulation.step``"),
    Key("design", "string or table", "A named design that computes parameter values: "
        "``\"NAME\"`` or ``{ name = \"NAME\", OPTION = value, … }`` (see the designs "
        "below).", None, "none"),
    Key("parameters", "table", "Parameter and start values by the FMU's variable (or "
        "port) name, set in initialization mode; they win over the design's values.", {}),
    Key("ports", "table of strings", "Port name → the FMU's variable, so that connections "
        "use the loop's names on an FMU whose names differ (``{ theta = \"y\" }``).", {}),
    Key("fmi", "integer", f"FMI version of a built-in FMU: {_choices(map(str, FMI_VERSIONS))} "
        "(``3``: the FMI 3.0 build, whose parameter groups ``P[i]`` are one array; "
        "``parameters`` still name the elements, or give the whole array as a list). FMI "
        "2.0 and 3.0 FMUs run in one loop. A path or a ``thirdparty:`` FMU runs as its "
        "model description says, whatever this key.", None,
        "``run --fmi``, else ``2``"),
))

CONNECTIONS = Section("[[connections]]", "One signal from a source or an output to an input: "
                      "the target receives ``scale · source + offset``.", (
    Key("from", "string", "A source name (``r``) or ``COMPONENT.OUTPUT``."),
    Key("to", "string", "``COMPONENT.INPUT``, driven by this connection only."),
    Key("scale", "float", "Factor [target unit / source unit], finite. Absent: derived "
        "from the declared units (1 when they are equal); stated, it must agree with "
        "convertible units and it states the conversion between other ones.", None,
        "from the units"),
    Key("offset", "float", "Added after scaling, in the target's unit, finite (a datum "
        "shift or sensor offset).", 0.0),
))

METRICS = Section("[metrics]", "Which figures each case reports, from which recorded "
                  "signals.", (
    Key("kind", "string", f"{_choices(METRIC_KINDS)}: step-response figures (settling, "
        "rise, overshoot, errors, IAE, peak effort), tracking-error figures from ``start`` "
        "on, or gain and phase from ``reference`` to ``output``.", METRIC_KINDS[0]),
    Key("reference", "string", "The reference signal (a source name or "
        "``COMPONENT.VARIABLE``)."),
    Key("output", "string", "The controlled signal."),
    Key("effort", "string", "The control effort, for ``peak_effort``; required for "
        "``step`` and ``tracking``, not read by ``frequency_response``.", None,
        "required (step, tracking)"),
    Key("band", "float", "Settling band [1], a fraction of the step in (0, 1).", 0.02),
    Key("start", "float", "Time [s] from which ``tracking`` and ``frequency_response`` "
        "figures are computed (after a transient).", 0.0),
    Key("frequencies", "array of floats", "Angular frequencies [rad/s], each > 0, at which "
        "``frequency_response`` fits gain and phase (least squares, from ``start`` on).",
        None, "required (frequency_response)"),
))

ANALYSIS = Section("[analysis]", "A study's loop analysis, computed with the run and "
                   "written with its results.", (
    Key("kind", "string", "An analysis kind a study adds (the ``analyses`` of its "
        "``Study``; the list below names them): it reads the case's FMUs and the "
        "parameters they ran with, adds its figures to the case's metrics, and writes its "
        "tables and plots."),
))

PLOT = Section("[plot]", "Figure options of the scenario (top level only).", (
    Key("time_min", "float", "Left end of the time axis [s].", None, "start of the run"),
    Key("time_max", "float", "Right end of the time axis [s].", None, "end of the run"),
    Key("components", "array of strings", "Signals drawn in a third panel.", []),
    Key("error", "boolean", "Add a panel with the tracking error ``reference − output``.",
        False),
    Key("error_band", "float", "A tolerance the paper states for the tracking error, as a "
        "fraction of the final reference (0.002: ±0.2 %), drawn as a band on the error "
        "panel (needs ``error = true``).", None, "none"),
    Key("units", "table of strings", "Signal → the unit to draw it in: a display unit that "
        "converts from the signal's own (``rpm`` from ``rad/s``, ``deg`` from ``rad``, "
        "``mrad``, ``ms``, ``mA``, ``mV``), so that a figure reads in the paper's units; or, "
        "for a signal whose FMU declares no unit, the unit it is in. The reference and the "
        "tracking error follow the output.", {}),
))

#: Top-level keys a case may not set: the cases themselves and the scenario's figure.
_NOT_IN_CASES = ("cases", "plot")

CASES = Section("[cases.NAME]", "One named case: any top-level key but "
                f"{_choices(_NOT_IN_CASES)}, merged over the base table by table (a case "
                "that names another ``fmu`` for a component replaces its ``fmu``, "
                "``design`` and ``parameters`` and keeps its ``role`` and ``period``).",
                tuple(dataclasses.replace(key, default=None, shown="the base's")
                      for key in TOP.keys if key.name not in _NOT_IN_CASES))

#: Every fixed section, in the order of the reference page.
SECTIONS: Final = (TOP, SIMULATION, FMUS, CONNECTIONS, METRICS, ANALYSIS, PLOT, CASES)

#: The key every ``[sources.NAME]`` table has; the others depend on it (:func:`source_sections`).
SOURCE_KIND = Key("kind", "string", f"The signal's shape: {_choices(SOURCE_KINDS)}; the other "
                  "keys are those of that kind.")

_IN_INPUT_UNITS = "in the units of the connected input"
_LEAD = ("Preview time [s]: the source outputs ``r(t + lead)``; negative delays the "
         "signal.")

#: Meaning of each field of each source kind, by ``(kind, field)``.
_SOURCE_MEANINGS: Final[dict[tuple[str, str], str]] = {
    ("step", "amplitude"): f"Height of the step, {_IN_INPUT_UNITS}.",
    ("step", "time"): "Switching time [s]; at ``t = time`` the output is already the final "
                      "value.",
    ("step", "initial"): f"Value before the step, {_IN_INPUT_UNITS}.",
    ("step", "lead"): _LEAD,
    ("s_curve", "amplitude"): f"Size of the minimum-jerk move, {_IN_INPUT_UNITS}.",
    ("s_curve", "duration"): "Duration of the move [s], > 0.",
    ("s_curve", "time"): "Start of the move [s].",
    ("s_curve", "initial"): f"Value before the move, {_IN_INPUT_UNITS}.",
    ("s_curve", "lead"): _LEAD,
    ("sines", "amplitudes"): f"Amplitude of each sine, {_IN_INPUT_UNITS}.",
    ("sines", "frequencies"): "Frequency of each sine [Hz], ≥ 0; as many as amplitudes.",
    ("sines", "phases"): "Phase of each sine at ``t = time`` [rad]; as many as amplitudes.",
    ("sines", "offset"): f"Constant added at all times, {_IN_INPUT_UNITS}.",
    ("sines", "time"): "Start of the sines [s]; before it the output is ``offset``.",
    ("sines", "fade_in"): "Duration [s] of a raised-cosine fade-in after ``time``, ≥ 0 "
                          "(0: none).",
    ("sines", "lead"): _LEAD,
    ("table", "times"): "Breakpoint times [s], strictly increasing.",
    ("table", "values"): f"Values at the breakpoints, {_IN_INPUT_UNITS}; as many as times.",
    ("table", "interpolation"): f"Between breakpoints: {_choices(Table.INTERPOLATIONS)} "
                                "(straight lines, or the previous value held).",
    ("table", "lead"): _LEAD,
    ("constant", "value"): f"The constant, {_IN_INPUT_UNITS}.",
    ("constant", "lead"): "Accepted for uniformity [s]; no effect on a constant.",
}

#: How the documentation shows a source default that the field's value does not say.
_SOURCE_SHOWN: Final[dict[tuple[str, str], str]] = {("sines", "phases"): "all 0"}


def _toml_type(annotation: str) -> str:
    """Return the TOML type of a source field from its annotation (TypeError if unknown)."""
    if annotation == "float":
        return "float"
    if annotation.startswith("tuple[float, ...]"):
        return "array of floats"
    if annotation.startswith("Literal["):
        return "string"
    raise TypeError(f"no TOML type for a source field annotated {annotation!r}")


@functools.cache
def source_sections() -> tuple[Section, ...]:
    """Return the keys of ``[sources.NAME]`` for each source kind, besides ``kind``.

    Names, order and defaults are the source class's fields; type and meaning come from
    this module.

    Returns
    -------
    tuple of Section
        One section per kind of :data:`twodof.cosim.signals.SOURCE_KINDS`, titled
        ``kind = "<kind>"``.

    Raises
    ------
    LookupError
        If a field has no meaning here, or a meaning here names no field.
    TypeError
        If a field's annotation has no TOML type here.
    """
    sections = []
    seen = set()
    for kind, cls in SOURCE_KINDS.items():
        keys = []
        for field in dataclasses.fields(cls):  # type: ignore[arg-type]
            where = (kind, field.name)
            seen.add(where)
            if where not in _SOURCE_MEANINGS:
                raise LookupError(f"source kind {kind!r}: field {field.name!r} has no meaning "
                                  f"in twodof.scenario.keys")
            default = REQUIRED if field.default is dataclasses.MISSING else field.default
            keys.append(Key(field.name, _toml_type(str(field.type)), _SOURCE_MEANINGS[where],
                            default, _SOURCE_SHOWN.get(where, "")))
        sections.append(Section(f'kind = "{kind}"', (cls.__doc__ or "").split("\n")[0],
                                tuple(keys)))
    stale = sorted(set(_SOURCE_MEANINGS) - seen)
    if stale:
        raise LookupError(f"twodof.scenario.keys gives meanings of source fields that do not "
                          f"exist: {stale}")
    return tuple(sections)
