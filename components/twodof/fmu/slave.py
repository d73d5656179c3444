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
    exact values of outputs and locals right after initialization (``self.start_time``
    holds the experiment's start time).

Everything else is done here, once for all FMUs: pythonfmu variables, clipping of actuating
inputs to parameter limits (the applied value is an output), quantization of measured
outputs by a resolution parameter (the exact value is a local), parameter checks, NaN/inf
input checks with a log message naming the input, checks of value references, saving and
restoring *all* internal state (variables and the model's own state, checked whole before
it is taken), and a complete ``modelDescription.xml``: units, ``initial="exact"`` outputs
with start values, ``InitialUnknowns`` and empty output ``dependencies`` (outputs change
only in ``fmi2DoStep``; nothing feeds through).

Timing contract: an FMU samples its inputs at ``t`` inside ``do_step(t, h)``. A discrete
controller computes ``u_k`` from them and holds it on ``[t, t + h)``; a plant integrates
``[t, t + h)`` with the input held (zero-order hold).

Failures under pythonfmu 0.7. Its C wrapper (``PySlaveInstance``) turns *every* Python
exception into ``fmi2Fatal`` and then releases the Python instance (``handle_py_exception``
calls ``cleanPyObject``), so no further call is safe; the only other statuses it returns
are ``fmi2OK`` and, for a ``do_step`` that returns False, ``fmi2Discard``. The slave
therefore tells the two ways it runs apart: created by the wrapper (which passes a
``logger`` argument) it raises only where nothing else is possible (a failing model, bad
parameters at ``fmi2ExitInitializationMode``, which can return nothing but fmi2OK) and
otherwise refuses without raising -- it logs the reason with status ``fmi2Error`` and
changes nothing:

* a step it cannot take (before initialization, a step size that is not > 0 and finite, a
  NaN or infinite input, or one the model refuses with ``ValueError``, such as a
  PreviewController stepped with another period than its ``tau``) returns False:
  ``fmi2Discard``, the model rolled back (the native FMUs say fmi2Error);
* an unknown value reference, one of another type, or a variable that cannot be set: the
  call returns ``fmi2OK`` (pythonfmu cannot return ``fmi2Error`` for it), sets nothing, and
  reads NaN, 0 or False for the bad reference;
* a state that is not one of this FMU (fmi2DeSerializeFMUstate, fmi2SetFMUstate): the same,
  ``fmi2OK`` with the instance unchanged; the refusal is logged by fmi2SetFMUstate (the
  wrapper calls ``_fmu_state_from_bytes`` on the class, which cannot log).

Created in-process (tests, tools) it raises ``ValueError`` instead, as a Python API does.
pythonfmu forwards log messages only when the instance was created with ``loggingOn``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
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
from . import slave_state
from .model_description import model_description
from .slave_state import same, shown
from .unit_definitions import unit_definition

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
_TYPE_NAMES = {Real: "Real", Integer: "Integer", Boolean: "Boolean"}

class _RefusedError(Exception):
    """A request the slave refuses without a change; ``reason`` is the exception to report."""

    def __init__(self, reason: Exception):
        super().__init__(str(reason))
        self.reason = reason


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
        #: [s] the experiment's start time (fmi2SetupExperiment), for initial_values()
        self.start_time = 0.0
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
        # pythonfmu's C wrapper passes its logger (pythonfmu 0.7, PySlaveInstance::initialize);
        # a slave made in-process gets none: it raises where the FMU refuses (module notes)
        self._hosted = "logger" in kwargs

    # -- declaration ---------------------------------------------------------------------

    def _add(self, variable: InterfaceVariable) -> None:
        spec = variable.spec
        if spec.unit:
            try:
                unit_definition(spec.unit)
            except ValueError as exc:
                raise ValueError(f"{type(self).__name__}: {spec.name}: {exc}") from None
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

    # -- fmi2GetXXX / fmi2SetXXX -----------------------------------------------------------

    def _refuse(self, message: str) -> None:
        """Log ``message`` as an fmi2Error; in-process, raise it as a ``ValueError``.

        Under pythonfmu's wrapper nothing is raised: an exception would be fmi2Fatal.
        """
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)
        if not self._hosted:
            raise ValueError(message)

    def _reference_problem(self, function: str, vr: int, kind: type | None,
                           setting: bool) -> str | None:
        """Say why ``vr`` cannot be read (or set) as ``kind`` now; None if it can."""
        n = len(self._vars)
        # pythonfmu passes the unsigned reference as a C int: show it as the host gave it
        shown = vr & 0xFFFFFFFF
        if kind is None:
            return f"{function}: no String variable with value reference {shown}"
        if not 0 <= vr < n:
            return (f"{function}: no variable with value reference {shown} "
                    f"(valid value references: 0 to {n - 1})")
        var = self._vars[vr]
        if var.kind is not kind:
            return (f"{function}: variable {var.spec.name} (value reference {vr}) is "
                    f"{_TYPE_NAMES[var.kind]}, not {_TYPE_NAMES[kind]}")
        if setting:
            if var.causality is Fmi2Causality.parameter:
                if self._initialized:
                    return f"{function}: parameter {var.spec.name} is fixed after initialization"
            elif var.causality is not Fmi2Causality.input:
                return (f"{function}: variable {var.spec.name} is {var.variable.causality} and "
                        f"cannot be set")
        return None

    def _get(self, function: str, kind: type, vrs: Sequence[int],
             convert: Callable[[Value], Value], missing: Value) -> list[Any]:
        values, variables, n = self._values, self._vars, len(self._vars)
        out: list[Any] = []
        problem = None
        for vr in vrs:
            if 0 <= vr < n and variables[vr].kind is kind:
                out.append(convert(values[vr]))
            else:
                out.append(missing)
                problem = problem or self._reference_problem(function, vr, kind, False)
        if problem is not None:
            self._refuse(problem)
        return out

    def _put(self, function: str, kind: type | None, vrs: Sequence[int],
             values: Sequence[Any]) -> None:
        variables, n, fixed = self._vars, len(self._vars), self._initialized
        for vr in vrs:
            var = variables[vr] if 0 <= vr < n else None
            if var is None or var.kind is not kind or not (
                    var.causality is Fmi2Causality.input
                    or (var.causality is Fmi2Causality.parameter and not fixed)):
                self._refuse(self._reference_problem(function, vr, kind, True) or "")
                return  # nothing is set
        convert: Callable[[Any], Value] = (
            bool if kind is Boolean else int if kind is Integer else float)
        stored = self._values
        for vr, value in zip(vrs, values, strict=False):  # pythonfmu zips the two lists too
            stored[vr] = convert(value)

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        """Return the Real variables ``vrs`` (NaN and a logged error for a bad reference)."""
        return self._get("fmi2GetReal", Real, vrs, float, math.nan)

    def get_integer(self, vrs: Sequence[int]) -> list[int]:
        """Return the Integer variables ``vrs`` (0 and a logged error for a bad reference)."""
        return self._get("fmi2GetInteger", Integer, vrs, int, 0)

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        """Return the Boolean variables ``vrs`` (False and a logged error for a bad one)."""
        return self._get("fmi2GetBoolean", Boolean, vrs, bool, False)

    def get_string(self, vrs: Sequence[int]) -> list[str]:
        """Return "" for each of ``vrs``: there are no String variables (a logged error)."""
        if vrs:
            self._refuse(self._reference_problem("fmi2GetString", vrs[0], None, False) or "")
        return ["" for _ in vrs]

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set Real parameters or inputs; a bad reference sets none (a logged error)."""
        self._put("fmi2SetReal", Real, vrs, values)

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set Integer parameters or inputs; a bad reference sets none (a logged error)."""
        self._put("fmi2SetInteger", Integer, vrs, values)

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """Set Boolean parameters or inputs; a bad reference sets none (a logged error)."""
        self._put("fmi2SetBoolean", Boolean, vrs, values)

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        """Set nothing: there are no String variables (a logged error)."""
        if vrs:
            self._put("fmi2SetString", None, vrs[:1], values)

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

    def _logged(self, where: str, exc: BaseException,
                status: Fmi2Status = Fmi2Status.error) -> None:
        """Log ``exc`` before pythonfmu turns it into fmi2Fatal without its text."""
        self.log(f"{self.instance_name}: {where}: {exc}", status)

    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        """Remember the start time: a signal source's first output is its value there."""
        self.start_time = float(start_time)

    def exit_initialization_mode(self) -> None:
        """Check the parameters, build the model and compute derived values."""
        try:
            params, self._resolutions = self._checked_parameters(self._values)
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

    def _checked_parameters(self, values: Sequence[Value]
                            ) -> tuple[dict[str, Value], dict[str, float]]:
        """Check the parameters among ``values``; return them by name, and the resolutions.

        Raises
        ------
        ValueError
            A parameter is not finite or outside its range, limits are inverted, or a
            resolution is negative (the messages of fmi2ExitInitializationMode).
        """
        params: dict[str, Value] = {}
        for p in self.parameters:
            value = values[self._index(p.name)]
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
        resolutions: dict[str, float] = {}
        for o in self.outputs:
            if o.resolution:
                value = float(params[o.resolution])
                resolutions[o.name] = counts_resolution(value) if o.per_revolution else value
                if resolutions[o.name] < 0:
                    raise ValueError(f"parameter {o.resolution} = {value} must be >= 0")
        return params, resolutions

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
        """Sample the inputs, clip actuating ones, advance the model, quantize outputs.

        A step the slave cannot take (a non-finite input among them) changes nothing:
        under pythonfmu it returns False (fmi2Discard) with the reason logged; in-process
        it raises the reason. A failing model raises (pythonfmu: fmi2Fatal).
        """
        where = f"doStep at t = {current_time} s failed"
        try:
            return self._step(current_time, step_size)
        except _RefusedError as refused:
            self._logged(where, refused.reason,
                         Fmi2Status.discard if self._hosted else Fmi2Status.error)
            if self._hosted:
                return False
            raise refused.reason from None
        except Exception as exc:
            self._logged(where, exc)
            raise

    def _step(self, t: float, h: float) -> bool:
        if not self._initialized:
            raise _RefusedError(RuntimeError("fmi2DoStep before initialization"))
        if not (h > 0.0 and math.isfinite(h)):
            raise _RefusedError(ValueError(f"communication step size {h} must be > 0 and finite"))
        applied: dict[str, float] = {}
        held: list[tuple[int, float]] = []
        values = self._values
        for i_in, i_applied, spec in self._input_table:
            value = float(values[i_in])
            if not math.isfinite(value):
                raise _RefusedError(ValueError(f"input {spec.name} = {value} at t = {t} s is "
                                               f"not finite"))
            value = self._clip(spec, value)
            if i_applied is not None:
                held.append((i_applied, value))
            applied[spec.name] = value
        # a model refuses a step it cannot take (e.g. another period than it is designed
        # for) with ValueError; under pythonfmu it is rolled back and the step discarded
        saved = self.model.get_state() if self._hosted else None
        try:
            exact = self.advance(t, h, applied)
        except ValueError as exc:
            if saved is not None:
                self.model.set_state(saved)
            raise _RefusedError(exc) from exc
        for i_applied, value in held:
            values[i_applied] = value
        self._store(exact)
        return True

    # -- FMU state -----------------------------------------------------------------------

    @classmethod
    def _state_header(cls) -> dict[str, Any]:
        """Return the entries that say whose state it is (:func:`slave_state.header`)."""
        table = cls.interface()
        digest = cls.__dict__.get("_digest")
        if digest is None:
            digest = slave_state.interface_digest(table)
            cls._digest = digest  # per class: a subclass may have another table
        return slave_state.header(table, digest, twodof_version)

    def _get_fmu_state(self) -> dict[str, Any]:
        """Return a fresh, JSON-serializable copy of all internal state."""
        return {
            **self._state_header(),
            "values": list(self._values),
            "initialized": self._initialized,
            "resolutions": dict(self._resolutions),
            "model": None if self.model is None else self.model.get_state(),
        }

    @classmethod
    def _form_problem(cls, state: Any) -> str | None:
        """Say what makes ``state`` no state of this FMU by its form alone (None: nothing)."""
        return slave_state.form_problem(cls.interface(), state, cls._state_header())

    def _restored_model(self, state: Mapping[str, Any]) -> tuple[Any, str | None]:
        """Build the model of an initialized state: (model, None), or (None, the problem).

        The parameters pass the checks of fmi2ExitInitializationMode; the resolutions and
        calculated parameters are what they give; the model built from them takes the
        saved model state and gives it back unchanged, every entry finite.
        """
        values = state["values"]
        try:
            params, resolutions = self._checked_parameters(values)
        except ValueError as exc:
            return None, str(exc)
        given = state["resolutions"]
        for name, value in resolutions.items():
            if name not in given or not same(given[name], value):
                return None, (f"resolution of {name} = {shown(given.get(name))}, the parameters "
                              f"give {value}")
        try:
            model = self.create_model(params)
        except Exception as exc:  # a model's own checks (ValueError, ZeroDivisionError, ...)
            return None, str(exc)
        for d in self.derived:
            value, expected = values[self._index(d.name)], getattr(model, d.attribute or d.name)
            if not same(value, expected):
                return None, (f"calculated parameter {d.name} = {value}, the parameters give "
                              f"{expected}")
        problem = slave_state.model_state_problem(model, state["model"], self.modelName)
        return (None, problem) if problem is not None else (model, None)

    def _set_fmu_state(self, state: Any) -> None:
        """Restore a state returned by :meth:`_get_fmu_state` (or its JSON round trip).

        The state is checked whole first (:meth:`_form_problem`, then the parameters and
        the model state as for initialization); one that is not a state of this FMU is
        refused and changes nothing (module notes: fmi2OK under pythonfmu, else ValueError).
        The model is always built anew from the state's parameters.
        """
        attributes = dict(self.__dict__)  # create_model may bind attributes (ArmRobotPlant)
        model = None
        try:
            problem = self._form_problem(state)
            if problem is None:
                if state["initialized"]:
                    model, problem = self._restored_model(state)
                else:
                    problem = slave_state.uninitialized_problem(
                        self.interface().variables(), state)
        except Exception as exc:  # never out of here under pythonfmu: it would be fmi2Fatal
            problem = f"the state cannot be checked: {shown(exc)}"
        if problem is not None:
            self.__dict__.clear()
            self.__dict__.update(attributes)
            self._refuse(f"fmi2SetFMUstate: state refused: {problem}")
            return
        self._values[:] = state["values"]  # in place: the pythonfmu getters hold this list
        self._resolutions = dict(state["resolutions"])
        self._resolve_limits()
        self.model = model
        self._initialized = state["initialized"]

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

    @classmethod
    def _fmu_state_from_bytes(cls, state: bytes) -> dict[str, Any]:
        """Read a serialized state; bytes that are none of this FMU give a refused state.

        pythonfmu calls this on the class and turns an exception into fmi2Fatal: it never
        raises. What it returns is checked again, and a refusal logged, by fmi2SetFMUstate.
        """
        name = cls.interface().name
        where = f"fmi2DeSerializeFMUstate: {len(state)} bytes are not a serialized state of {name}"
        try:
            parsed = json.loads(bytes(state).decode("utf-8"))
        except Exception as exc:  # not UTF-8, not JSON, nested too deep, ...
            return {slave_state.REFUSED: f"{where}: not UTF-8 JSON ({shown(exc)})"}
        try:
            problem = cls._form_problem(parsed)
        except Exception as exc:  # never out of here under pythonfmu: it would be fmi2Fatal
            problem = f"the state cannot be checked: {shown(exc)}"
        if problem is not None:
            return {slave_state.REFUSED: f"{where}: {problem}"}
        return parsed
