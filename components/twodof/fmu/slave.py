"""The one slave base class of every twodof FMU.

A slave script declares its variables as tuples of :class:`Parameter`, :class:`Derived`,
:class:`Input`, :class:`Output` and :class:`Local` and implements three hooks:

``create_model(p)``
    build the pure model object (from :mod:`twodof.models`) from the validated parameter
    values ``p`` at ``fmi2ExitInitializationMode``;
``advance(t, h, u)``
    advance the model over ``[t, t + h)`` with the applied (already clipped) inputs ``u``
    and return the exact values of outputs and locals at ``t + h``;
``initial_values()`` (optional)
    exact values of outputs and locals right after initialization.

Everything else is done here, once for all FMUs: pythonfmu variables, clipping of actuating
inputs to parameter limits (the applied value is an output), quantization of measured
outputs by a resolution parameter (the exact value is a local), parameter checks, NaN/inf
input checks with a log message naming the input, saving and restoring *all* internal state
(variables and the model's own state), and a complete ``modelDescription.xml``: units,
``initial="exact"`` outputs with start values, ``InitialUnknowns`` and empty output
``dependencies`` (outputs change only in ``fmi2DoStep``; nothing feeds through).

Timing contract: an FMU samples its inputs at ``t`` inside ``do_step(t, h)``. A discrete
controller computes ``u_k`` from them and holds it on ``[t, t + h)``; a plant integrates
``[t, t + h)`` with the input held (zero-order hold).
"""

from __future__ import annotations

import json
import math
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement, tostring

from pythonfmu import Boolean, Fmi2Slave, Integer, Real
from pythonfmu import __version__ as pythonfmu_version
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

# Relative imports only: the builder embeds this package in each FMU under a unique name.
from .. import __version__ as twodof_version
from ..models.saturation import check_limits, counts_resolution, quantize, saturate
from .units import UNITS

__all__ = [
    "Derived",
    "Input",
    "Local",
    "Output",
    "Parameter",
    "TwodofSlave",
    "VariableSpec",
]

Value = float | int | bool


@dataclass(frozen=True)
class VariableSpec:
    """Common fields of a declared variable.

    Parameters
    ----------
    name : str
        FMI variable name (structured names such as ``K.num[1]`` are allowed).
    unit : str
        Unit name from :data:`twodof.fmu.units.UNITS`; ``"1"`` for dimensionless, ``""``
        for a signal of any unit (no unit declared: a pass-through block).
    description : str
        One line shown by FMI tools.
    start : float, int or bool
        Start value; its Python type fixes the FMI type (bool → Boolean, int → Integer,
        float → Real).
    """

    name: str
    unit: str = "1"
    description: str = ""
    start: Value = 0.0


@dataclass(frozen=True)
class Parameter(VariableSpec):
    """A fixed parameter, settable until ``fmi2ExitInitializationMode``.

    ``minimum`` / ``maximum`` are the declared range, written as ``min``/``max`` and
    enforced at initialization. Real parameters must be finite unless ``allow_infinite``.
    """

    minimum: float | None = None
    maximum: float | None = None
    allow_infinite: bool = False


@dataclass(frozen=True)
class Derived(VariableSpec):
    """A calculated parameter, computed from ``depends_on`` parameters at initialization.

    Its value is read from the model object attribute ``attribute`` (default: ``name``).
    """

    depends_on: tuple[str, ...] = ()
    attribute: str | None = None


@dataclass(frozen=True)
class Input(VariableSpec):
    """An input. With ``limits = (lower_param, upper_param)`` it is an actuating input.

    An actuating input is clipped to the two parameters before it reaches the model, and
    the value actually applied over the last step is reported by the output ``applied``.
    """

    limits: tuple[str, str] | None = None
    applied: str | None = None
    applied_description: str = ""


@dataclass(frozen=True)
class Output(VariableSpec):
    """An output, held between communication points.

    With ``resolution`` naming a parameter, the output is quantized by it (``0`` switches
    quantization off) and the exact value is the local ``exact`` (default ``<name>_exact``).
    With ``per_revolution`` the parameter holds counts per revolution rather than a step.
    ``discrete`` marks outputs that change only at sample instants (controller outputs).
    """

    resolution: str | None = None
    per_revolution: bool = False
    exact: str | None = None
    discrete: bool = False


@dataclass(frozen=True)
class Local(VariableSpec):
    """An internal quantity that tools may read (never set)."""


def _fmi_type(value: Value) -> type:
    if isinstance(value, bool):
        return Boolean
    if isinstance(value, int):
        return Integer
    return Real


def _xml_number(value: Value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value)) if math.isfinite(value) else ("INF" if value > 0 else "-INF")


class _Var:
    """Book-keeping for one registered variable (value reference = list index)."""

    __slots__ = ("causality", "depends", "discrete", "initial", "kind", "spec", "vr")

    def __init__(
        self,
        spec: VariableSpec,
        vr: int,
        causality: Fmi2Causality,
        initial: Fmi2Initial | None,
        discrete: bool = False,
        depends: tuple[str, ...] = (),
    ):
        self.spec = spec
        self.vr = vr
        self.causality = causality
        self.initial = initial
        self.discrete = discrete
        self.depends = depends
        self.kind = _fmi_type(spec.start)

    @property
    def variability(self) -> Fmi2Variability:
        if self.causality in (Fmi2Causality.parameter, Fmi2Causality.calculatedParameter):
            return Fmi2Variability.fixed
        if self.discrete or self.kind is not Real:
            return Fmi2Variability.discrete
        return Fmi2Variability.continuous


class TwodofSlave(Fmi2Slave):
    """Base class of all twodof FMUs: declarative variables, saturation, quantization.

    Subclasses set the class attributes ``parameters``, ``derived``, ``inputs``,
    ``outputs`` and ``local_variables`` (tuples of specs), optionally ``description`` and
    ``default_step`` [s], and implement :meth:`create_model` and :meth:`advance`.
    """

    parameters: ClassVar[tuple[Parameter, ...]] = ()
    derived: ClassVar[tuple[Derived, ...]] = ()
    inputs: ClassVar[tuple[Input, ...]] = ()
    outputs: ClassVar[tuple[Output, ...]] = ()
    local_variables: ClassVar[tuple[Local, ...]] = ()
    description: str = ""  # not a ClassVar: __init__ copies it onto the instance
    default_step: ClassVar[float | None] = None

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self.author = "twodof developers"
        self.license = "MIT"
        self.version = twodof_version
        self.modelName = type(self).__name__
        self.description = type(self).description  # Fmi2Slave resets it to None
        self.model: Any = None
        self._initialized = False
        self._vars: list[_Var] = []
        self._by_name: dict[str, _Var] = {}
        self._values: list[Value] = []
        self._declare()
        self._quantizers = [
            (self._index(o.name), self._index(o.exact or f"{o.name}_exact"), o)
            for o in self.outputs
            if o.resolution
        ]
        self._resolutions: dict[str, float] = {}
        self._limits: dict[str, tuple[float, float]] = {}  # fixed at initialization
        self._input_table = [
            (self._index(i.name), self._index(i.applied) if i.applied else None, i)
            for i in self.inputs
        ]

    # -- declaration ---------------------------------------------------------------------

    def _add(self, spec: VariableSpec, causality: Fmi2Causality, **kw: Any) -> None:
        if spec.name in self._by_name:
            raise ValueError(f"{type(self).__name__}: variable {spec.name!r} declared twice")
        if spec.unit and spec.unit not in UNITS:
            raise ValueError(f"{type(self).__name__}: unit {spec.unit!r} of {spec.name!r} "
                             f"is not in twodof.fmu.units.UNITS")
        initial = kw.pop("initial", None)
        var = _Var(spec, len(self._vars), causality, initial, **kw)
        self._vars.append(var)
        self._by_name[spec.name] = var
        self._values.append(spec.start)
        index = var.vr
        values = self._values

        def getter() -> Value:
            return values[index]

        setter = None
        if causality in (Fmi2Causality.parameter, Fmi2Causality.input):
            def setter(value: Value) -> None:
                self._set(index, value)

        self.register_variable(
            var.kind(
                spec.name,
                causality=causality,
                description=spec.description,
                variability=var.variability,
                initial=initial,
                getter=getter,
                setter=setter,
            ),
            nested=False,
        )

    def _declare(self) -> None:
        exact = Fmi2Initial.exact
        for p in self.parameters:
            self._add(p, Fmi2Causality.parameter, initial=exact)
        for d in self.derived:
            self._add(d, Fmi2Causality.calculatedParameter,
                      initial=Fmi2Initial.calculated, depends=d.depends_on)
        for i in self.inputs:
            self._add(i, Fmi2Causality.input)
        for o in self.outputs:
            self._add(o, Fmi2Causality.output, initial=exact, discrete=o.discrete)
        for i in self.inputs:
            if i.applied:
                spec: VariableSpec = Output(i.applied, i.unit, i.applied_description
                                            or f"{i.name} as applied after saturation",
                                            i.start)
                self._add(spec, Fmi2Causality.output, initial=exact)
        for o in self.outputs:
            if o.resolution:
                spec = Local(o.exact or f"{o.name}_exact", o.unit,
                             f"{o.name} before quantization", o.start)
                self._add(spec, Fmi2Causality.local, initial=exact)
        for loc in self.local_variables:
            self._add(loc, Fmi2Causality.local, initial=exact)

    def _index(self, name: str) -> int:
        return self._by_name[name].vr

    def _set(self, index: int, value: Value) -> None:
        var = self._vars[index]
        if var.causality is Fmi2Causality.parameter and self._initialized:
            raise ValueError(f"parameter {var.spec.name} is fixed after initialization")
        kind = var.kind
        self._values[index] = bool(value) if kind is Boolean else (
            int(value) if kind is Integer else float(value))

    # -- hooks for subclasses ------------------------------------------------------------

    def create_model(self, p: Mapping[str, Value]) -> Any:
        """Build the model object from validated parameter values ``p`` (name → value)."""
        raise NotImplementedError

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> Mapping[str, float]:
        """Advance the model over ``[t, t + h)``; return exact outputs/locals at ``t + h``.

        ``u`` maps every input name to its value sampled at ``t``, after clipping for
        actuating inputs.
        """
        raise NotImplementedError

    def initial_values(self) -> Mapping[str, float]:
        """Exact outputs and locals right after initialization (default: start values)."""
        return {}

    # -- FMI life cycle ------------------------------------------------------------------

    def _logged(self, where: str, exc: BaseException) -> None:
        """Log ``exc`` before pythonfmu turns it into fmi2Fatal without its text."""
        self.log(f"{self.instance_name}: {where}: {exc}", Fmi2Status.error)

    def exit_initialization_mode(self) -> None:
        """Check the parameters, build the model and compute derived values."""
        try:
            params = self._checked_parameters()
            self._resolve_limits()
            self.model = self.create_model(params)
            for d in self.derived:
                self._values[self._index(d.name)] = getattr(self.model, d.attribute or d.name)
            self._store(self.initial_values())
            for i_in, i_applied, spec in self._input_table:
                if i_applied is not None:
                    self._values[i_applied] = self._clip(spec, float(self._values[i_in]))
            self._initialized = True
        except Exception as exc:
            self._logged("initialization failed", exc)
            raise

    def _checked_parameters(self) -> dict[str, Value]:
        params: dict[str, Value] = {}
        for p in self.parameters:
            value = self._values[self._index(p.name)]
            if isinstance(value, float) and (
                math.isnan(value) or (math.isinf(value) and not p.allow_infinite)
            ):
                raise ValueError(f"parameter {p.name} = {value} is not finite")
            lo = -math.inf if p.minimum is None else p.minimum
            hi = math.inf if p.maximum is None else p.maximum
            if not lo <= value <= hi:
                raise ValueError(f"parameter {p.name} = {value} is outside its range [{lo}, {hi}]")
            params[p.name] = value
        for i in self.inputs:
            if i.limits:
                check_limits(float(params[i.limits[0]]), float(params[i.limits[1]]), i.name)
        for o in self.outputs:
            if o.resolution:
                value = float(params[o.resolution])
                self._resolutions[o.name] = (
                    counts_resolution(value) if o.per_revolution else value
                )
                if self._resolutions[o.name] < 0:
                    raise ValueError(f"parameter {o.resolution} = {value} must be >= 0")
        return params

    def _resolve_limits(self) -> None:
        """Read the limit parameters once: they are fixed after initialization."""
        self._limits = {
            i.name: (float(self._values[self._index(i.limits[0])]),
                     float(self._values[self._index(i.limits[1])]))
            for i in self.inputs if i.limits
        }

    def _clip(self, spec: Input, value: float) -> float:
        limits = self._limits.get(spec.name)
        return value if limits is None else saturate(value, *limits)

    def _store(self, exact: Mapping[str, float]) -> None:
        values = self._values
        for name, value in exact.items():
            values[self._by_name[name].vr] = value
        for i_out, i_exact, spec in self._quantizers:
            if spec.name in exact:
                values[i_exact] = exact[spec.name]
                values[i_out] = quantize(exact[spec.name], self._resolutions[spec.name])

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Sample the inputs, clip actuating ones, advance the model, quantize outputs."""
        try:
            if not self._initialized:
                raise RuntimeError("fmi2DoStep before initialization")
            if not (step_size > 0.0 and math.isfinite(step_size)):
                raise ValueError(f"communication step size {step_size} must be > 0 and finite")
            applied: dict[str, float] = {}
            values = self._values
            for i_in, i_applied, spec in self._input_table:
                value = float(values[i_in])
                if not math.isfinite(value):
                    raise ValueError(f"input {spec.name} = {value} at t = {current_time} s "
                                     f"is not finite")
                value = self._clip(spec, value)
                if i_applied is not None:
                    values[i_applied] = value
                applied[spec.name] = value
            self._store(self.advance(current_time, step_size, applied))
            return True
        except Exception as exc:
            self._logged(f"doStep at t = {current_time} s failed", exc)
            raise

    # -- FMU state -----------------------------------------------------------------------

    def _get_fmu_state(self) -> dict[str, Any]:
        """Return a fresh, JSON-serializable copy of all internal state."""
        return {
            "values": list(self._values),
            "initialized": self._initialized,
            "resolutions": dict(self._resolutions),
            "model": None if self.model is None else self.model.get_state(),
        }

    def _set_fmu_state(self, state: Mapping[str, Any]) -> None:
        """Restore a state returned by :meth:`_get_fmu_state` (or its JSON round trip)."""
        self._values[:] = state["values"]
        self._resolutions = dict(state["resolutions"])
        self._resolve_limits()
        if state["model"] is not None:
            if self.model is None:
                self.model = self.create_model(
                    {p.name: self._values[self._index(p.name)] for p in self.parameters}
                )
            self.model.set_state(state["model"])
        else:
            self.model = None
        self._initialized = bool(state["initialized"])

    # -- model description ---------------------------------------------------------------

    def to_xml(self, model_options: Mapping[str, Any] | None = None) -> Element:
        """Write the complete ``modelDescription.xml`` tree.

        The GUID is a UUID-5 of the description itself; :mod:`twodof.fmu.builder` replaces
        it by one over the whole FMU content. No generation date is written, so the same
        sources give the same file.
        """
        root = Element("fmiModelDescription", {
            "fmiVersion": "2.0",
            "modelName": self.modelName,
            "guid": "",
            "description": self.description,
            "author": self.author,
            "version": self.version,
            "license": self.license,
            "generationTool": f"twodof {twodof_version} (pythonfmu {pythonfmu_version})",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        })
        options = {
            "modelIdentifier": self.modelName,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
        }
        SubElement(root, "CoSimulation", options)
        self._write_units(root)
        categories = SubElement(root, "LogCategories")
        for name, text in self.log_categories.items():
            SubElement(categories, "Category", {"name": name, "description": text})
        if self.default_step is not None:
            SubElement(root, "DefaultExperiment",
                       {"startTime": "0.0", "stepSize": repr(self.default_step)})
        variables = SubElement(root, "ModelVariables")
        for var in self._vars:
            variables.append(self._variable_xml(var))
        self._write_structure(root)
        root.set("guid", "{" + str(uuid.uuid5(uuid.NAMESPACE_URL,
                                              tostring(root, "unicode"))) + "}")
        return root

    def _write_units(self, root: Element) -> None:
        used = sorted({v.spec.unit for v in self._vars if v.kind is Real and v.spec.unit})
        node = SubElement(root, "UnitDefinitions")
        for name in used:
            unit = SubElement(node, "Unit", {"name": name})
            SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[name].base.items()})
            for display, factor in UNITS[name].display:
                SubElement(unit, "DisplayUnit", {"name": display, "factor": repr(factor)})

    def _variable_xml(self, var: _Var) -> Element:
        spec = var.spec
        attrs = {
            "name": spec.name,
            "valueReference": str(var.vr),
            "description": spec.description,
            "causality": var.causality.name,
            "variability": var.variability.name,
        }
        if var.initial is not None:
            attrs["initial"] = var.initial.name
        node = Element("ScalarVariable", attrs)
        fmi_type = var.kind
        type_attrs: dict[str, str] = {}
        if fmi_type is Real and spec.unit:
            type_attrs["unit"] = spec.unit
        if isinstance(spec, Parameter):
            if spec.minimum is not None:
                type_attrs["min"] = _xml_number(spec.minimum)
            if spec.maximum is not None:
                type_attrs["max"] = _xml_number(spec.maximum)
        if var.initial is not Fmi2Initial.calculated:
            type_attrs["start"] = _xml_number(spec.start)
        SubElement(node, fmi_type.__name__, type_attrs)
        return node

    def _write_structure(self, root: Element) -> None:
        structure = SubElement(root, "ModelStructure")
        outputs = [v for v in self._vars if v.causality is Fmi2Causality.output]
        if outputs:
            node = SubElement(structure, "Outputs")
            for v in outputs:
                SubElement(node, "Unknown", {"index": str(v.vr + 1), "dependencies": ""})
        initial = [v for v in self._vars if v.initial is Fmi2Initial.calculated]
        # The schema wants at least one Unknown in InitialUnknowns: omit it when empty
        # (all outputs are initial="exact", so only calculated parameters belong here).
        if initial:
            node = SubElement(structure, "InitialUnknowns")
            for v in initial:
                deps = " ".join(str(self._by_name[d].vr + 1) for d in v.depends)
                SubElement(node, "Unknown", {"index": str(v.vr + 1), "dependencies": deps})

    @staticmethod
    def _fmu_state_to_bytes(state: Mapping[str, Any]) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return json.loads(state.decode("utf-8"))
