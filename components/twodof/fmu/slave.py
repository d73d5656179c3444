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
from collections.abc import Mapping
from typing import Any, ClassVar
from xml.etree.ElementTree import Element

from pythonfmu import Boolean, Fmi2Slave, Integer, Real
from pythonfmu import __version__ as pythonfmu_version
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

# Relative imports only: the builder embeds this package in each FMU under a unique name.
from .. import __version__ as twodof_version
from ..models.interface import (
    Derived,
    Input,
    Interface,
    InterfaceVariable,
    Local,
    Output,
    Parameter,
    VariableSpec,
)
from ..models.saturation import check_limits, counts_resolution, quantize, saturate
from .model_description import model_description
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

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {"parameter": Fmi2Causality.parameter,
              "calculatedParameter": Fmi2Causality.calculatedParameter,
              "input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "local": Fmi2Causality.local}
_INITIAL = {"exact": Fmi2Initial.exact, "calculated": Fmi2Initial.calculated, None: None}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "discrete": Fmi2Variability.discrete,
                "continuous": Fmi2Variability.continuous}


class _Var:
    """Book-keeping for one registered variable (value reference = list index)."""

    __slots__ = ("causality", "kind", "spec", "variable", "vr")

    def __init__(self, variable: InterfaceVariable):
        self.variable = variable
        self.spec = variable.spec
        self.vr = variable.vr
        self.causality = _CAUSALITY[variable.causality]
        self.kind = _KINDS[variable.type]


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

    #: The component's interface table (beside its model in :mod:`twodof.models`); a slave
    #: that sets it takes its variables, description and default step from it.
    table: ClassVar[Interface | None] = None

    def __init_subclass__(cls, **kwargs: Any):
        super().__init_subclass__(**kwargs)
        table = cls.__dict__.get("table")
        if table is not None:
            if table.name != cls.__name__:
                raise TypeError(f"slave {cls.__name__} is given the table of {table.name}")
            cls.parameters, cls.derived, cls.inputs = table.parameters, table.derived, \
                table.inputs
            cls.outputs, cls.local_variables = table.outputs, table.local_variables
            cls.description, cls.default_step = table.description, table.default_step

    @classmethod
    def interface(cls) -> Interface:
        """Return the component's interface table, as this slave declares it."""
        if cls.table is not None and cls.table.name == cls.__name__:
            return cls.table
        return Interface(cls.__name__, cls.description, cls.parameters, cls.derived,
                         cls.inputs, cls.outputs, cls.local_variables, cls.default_step)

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

    def _add(self, variable: InterfaceVariable) -> None:
        spec = variable.spec
        if spec.unit and spec.unit not in UNITS:
            raise ValueError(f"{type(self).__name__}: unit {spec.unit!r} of {spec.name!r} "
                             f"is not in twodof.fmu.units.UNITS")
        var = _Var(variable)
        self._vars.append(var)
        self._by_name[spec.name] = var
        self._values.append(spec.start)
        index = var.vr
        values = self._values

        def getter() -> Value:
            return values[index]

        setter = None
        if var.causality in (Fmi2Causality.parameter, Fmi2Causality.input):
            def setter(value: Value) -> None:
                self._set(index, value)

        self.register_variable(
            var.kind(
                spec.name,
                causality=var.causality,
                description=spec.description,
                variability=_VARIABILITY[variable.variability],
                initial=_INITIAL[variable.initial],
                getter=getter,
                setter=setter,
            ),
            nested=False,
        )

    def _declare(self) -> None:
        for variable in self.interface().variables():
            self._add(variable)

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
        """Write the complete ``modelDescription.xml`` tree from the interface table."""
        return model_description(
            self.interface(),
            generation_tool=f"twodof {twodof_version} (pythonfmu {pythonfmu_version})",
            log_categories=self.log_categories)

    @staticmethod
    def _fmu_state_to_bytes(state: Mapping[str, Any]) -> bytes:
        return json.dumps(state).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return json.loads(state.decode("utf-8"))
