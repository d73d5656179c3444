"""The version-neutral core of every twodof pythonfmu slave: one logic, two FMI bindings.

:class:`SlaveCore` holds everything a twodof slave does that does not depend on the FMI
version: its variables from the interface table (values stored by value reference),
clipping of actuating inputs to parameter limits, quantization of measured outputs,
parameter checks at initialization, NaN/inf input checks, checks of value references,
refusals that change nothing, and saving, checking and restoring the whole FMU state.

A binding adds the FMI calls of one version on its pythonfmu base class:

* :class:`twodof.fmu.slave.TwodofSlave` -- FMI 2.0 on ``pythonfmu.Fmi2Slave``;
* :class:`twodof.fmu.slave3.TwodofSlave3` -- FMI 3.0 on ``pythonfmu3.Fmi3Slave``.

It sets three class attributes: ``_fmi_names`` (the FMI function names its messages use),
``_type_names`` (FMI 2.0 base type → its type name) and ``_statuses`` (``"warning"``,
``"discard"``, ``"error"`` → its status enum), calls :meth:`_do_step` from ``do_step`` and
may register each variable with its base class in :meth:`_register`.

A slave script subclasses a binding and implements the hooks ``create_model``, ``advance``
and optionally ``initial_values`` (see :mod:`twodof.fmu.slave`). Nothing here imports
pythonfmu or pythonfmu3; part of the FMU run time: relative imports only.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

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
)
from ..models.saturation import check_limits, counts_resolution, quantize, saturate
from . import slave_state
from .slave_state import same, shown
from .unit_definitions import unit_definition

__all__ = ["SlaveCore", "Value"]

Value = float | int | bool

_CONVERT: dict[str, Callable[[Any], Value]] = {"Real": float, "Integer": int, "Boolean": bool}


class _RefusedError(Exception):
    """A request the slave refuses without a change; ``reason`` is the exception to report."""

    def __init__(self, reason: Exception):
        super().__init__(str(reason))
        self.reason = reason


class _Var:
    """Book-keeping for one variable (value reference = list index); ``type`` is FMI 2.0's."""

    __slots__ = ("causality", "spec", "type", "variable", "vr")

    def __init__(self, variable: InterfaceVariable):
        self.variable = variable
        self.spec = variable.spec
        self.vr = variable.vr
        self.causality = variable.causality
        self.type = variable.type


class SlaveCore:
    """The logic of a twodof slave, on no FMI version (module notes).

    Subclasses set the class attributes ``parameters``, ``derived``, ``inputs``,
    ``outputs`` and ``local_variables`` (tuples of specs), optionally ``description`` and
    ``default_step`` [s], or ``table``, and implement :meth:`create_model` and
    :meth:`advance`.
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

    #: Set by the binding (module notes): FMI function names, type names and statuses.
    _fmi_names: ClassVar[Mapping[str, str]] = {}
    _type_names: ClassVar[Mapping[str, str]] = {}
    _statuses: ClassVar[Mapping[str, Any]] = {}
    #: the digest of the class's own table, set on the class by _state_header
    _digest: ClassVar[str]

    # the binding's pythonfmu base class sets this in its __init__ and defines log()
    instance_name: str
    if TYPE_CHECKING:
        def log(self, msg: str, status: Any = ..., category: str | None = None,
                debug: bool = False) -> None:
            """Queue a log message (the pythonfmu base class of the binding defines it)."""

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
        self.description = type(self).description  # pythonfmu resets it to None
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
        # both pythonfmu wrappers pass their logger (PySlaveInstance::initialize); a slave
        # made in-process gets none: it raises where the FMU refuses (twodof.fmu.slave)
        self._hosted = "logger" in kwargs

    # -- declaration ---------------------------------------------------------------------

    def _register(self, var: _Var, getter: Callable[[], Value],
                  setter: Callable[[Value], None] | None) -> None:
        """Declare ``var`` to the binding's base class (default: nothing to declare)."""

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
        if var.causality in ("parameter", "input"):
            def setter(value: Value) -> None:
                self._set(index, value)

        self._register(var, getter, setter)

    def _declare(self) -> None:
        for variable in self.interface().variables():
            self._add(variable)

    def _index(self, name: str) -> int:
        return self._by_name[name].vr

    def _set(self, index: int, value: Value) -> None:
        var = self._vars[index]
        if not self._settable(var):
            raise ValueError(f"parameter {var.spec.name} is fixed after initialization")
        self._commit("set", [(index, _CONVERT[var.type](value))])

    # -- getting and setting values --------------------------------------------------------

    def _refuse(self, message: str) -> None:
        """Log ``message`` with the error status; in-process, raise it as a ``ValueError``.

        Under a pythonfmu wrapper nothing is raised: an exception would be Fatal.
        """
        self.log(f"{self.instance_name}: {message}", self._statuses["error"])
        if not self._hosted:
            raise ValueError(message)

    def _settable(self, var: _Var) -> bool:
        """Whether ``var`` may be set now (input; parameter before initialization; tunable)."""
        return var.causality == "input" or (var.causality == "parameter" and (
            not self._initialized or var.variable.variability == "tunable"))

    def _commit(self, function: str, pairs: Sequence[tuple[int, Value]]) -> None:
        """Store checked ``(value reference, value)`` pairs of a set.

        Once initialized, a set with a (tunable) parameter among them is checked first as
        ExitInitializationMode checks parameters (finite, in range), then the model is told
        (:meth:`retune`); if either fails, nothing is set and the reason is refused
        (:meth:`_refuse`, naming ``function``).
        """
        stored = self._values
        if not (self._initialized and any(self._vars[vr].causality == "parameter"
                                          for vr, _ in pairs)):
            for vr, value in pairs:
                stored[vr] = value
            return
        before = list(stored)
        for vr, value in pairs:
            stored[vr] = value
        try:
            params, _ = self._checked_parameters(stored)
        except ValueError as exc:
            stored[:] = before  # in place: the pythonfmu getters hold this list
            self._refuse(f"{function}: nothing is set: {exc}")
            return
        try:
            self.retune(params)
        except Exception as exc:  # never out of here under pythonfmu: it would be Fatal
            stored[:] = before
            self._refuse(f"{function}: retune failed, nothing is set: {exc}")

    def _reference_problem(self, function: str, vr: int, kind: str | None,
                           setting: bool) -> str | None:
        """Say why ``vr`` cannot be read (or set) as ``kind`` now; None if it can.

        ``kind`` is an FMI 2.0 base type (None: String, which no twodof FMU has); the
        message names it as the binding does (``_type_names``).
        """
        n = len(self._vars)
        # pythonfmu passes the unsigned reference as a C int: show it as the host gave it
        shown_vr = vr & 0xFFFFFFFF
        names = self._type_names
        if kind is None:
            return f"{function}: no String variable with value reference {shown_vr}"
        if not 0 <= vr < n:
            return (f"{function}: no variable with value reference {shown_vr} "
                    f"(valid value references: 0 to {n - 1})")
        var = self._vars[vr]
        if var.type != kind:
            return (f"{function}: variable {var.spec.name} (value reference {vr}) is "
                    f"{names[var.type]}, not {names[kind]}")
        if setting:
            if var.causality == "parameter":
                if not self._settable(var):
                    return f"{function}: parameter {var.spec.name} is fixed after initialization"
            elif var.causality != "input":
                return (f"{function}: variable {var.spec.name} is {var.variable.causality} and "
                        f"cannot be set")
        return None

    def _get(self, function: str, kind: str, vrs: Sequence[int],
             convert: Callable[[Value], Value], missing: Value) -> list[Any]:
        values, variables, n = self._values, self._vars, len(self._vars)
        out: list[Any] = []
        problem = None
        for vr in vrs:
            if 0 <= vr < n and variables[vr].type == kind:
                out.append(convert(values[vr]))
            else:
                out.append(missing)
                problem = problem or self._reference_problem(function, vr, kind, False)
        if problem is not None:
            self._refuse(problem)
        return out

    def _put(self, function: str, kind: str | None, vrs: Sequence[int],
             values: Sequence[Any]) -> None:
        variables, n = self._vars, len(self._vars)
        for vr in vrs:
            var = variables[vr] if 0 <= vr < n else None
            if var is None or var.type != kind or not self._settable(var):
                self._refuse(self._reference_problem(function, vr, kind, True) or "")
                return  # nothing is set
        assert kind is not None  # None never passes the checks above
        convert = _CONVERT[kind]
        # pythonfmu zips the two lists too
        self._commit(function, [(vr, convert(value))
                                for vr, value in zip(vrs, values, strict=False)])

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

    def retune(self, p: Mapping[str, Value]) -> None:
        """Take new values of tunable parameters, set between steps (all values ``p``, checked).

        Default: the model's ``retune(p)``; a model without one cannot be retuned
        (``ValueError``: the set is refused). It must raise before it changes anything, and
        leave a model whose :meth:`create_model` from ``p`` would take its state (the FMU
        state check).
        """
        hook = getattr(self.model, "retune", None)
        if hook is None:
            raise ValueError(f"the model of {type(self).__name__} cannot be retuned")
        hook(p)

    # -- FMI life cycle ------------------------------------------------------------------

    def _logged(self, where: str, exc: BaseException, status: str = "error") -> None:
        """Log ``exc`` before pythonfmu turns it into a Fatal status without its text."""
        self.log(f"{self.instance_name}: {where}: {exc}", self._statuses[status])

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
            resolution is negative (the messages of ExitInitializationMode).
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

    def _do_step(self, current_time: float, step_size: float, refused: str) -> bool:
        """Sample the inputs, clip actuating ones, advance the model, quantize outputs.

        A step the slave cannot take (a non-finite input among them) changes nothing:
        hosted, it returns False with the reason logged with the status ``refused``
        (``"discard"`` or ``"error"``, the binding says which it reports); in-process it
        raises the reason. A failing model raises (pythonfmu: Fatal).
        """
        where = f"doStep at t = {current_time} s failed"
        try:
            return self._step(current_time, step_size)
        except _RefusedError as refusal:
            self._logged(where, refusal.reason, refused if self._hosted else "error")
            if self._hosted:
                return False
            raise refusal.reason from None
        except Exception as exc:
            self._logged(where, exc)
            raise

    def _step(self, t: float, h: float) -> bool:
        if not self._initialized:
            raise _RefusedError(RuntimeError(f"{self._fmi_names['DoStep']} before "
                                             f"initialization"))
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
        # for) with ValueError; under pythonfmu it is rolled back and the step refused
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

        The parameters pass the checks of ExitInitializationMode; the resolutions and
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

    def _set_fmu_state(self, state: Any) -> bool:
        """Restore a state returned by :meth:`_get_fmu_state` (or its JSON round trip).

        The state is checked whole first (:meth:`_form_problem`, then the parameters and
        the model state as for initialization); one that is not a state of this FMU is
        refused and changes nothing (OK status under pythonfmu, else ValueError). The
        model is always built anew from the state's parameters. Returns whether it was
        restored (the pythonfmu wrappers ignore it).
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
        except Exception as exc:  # never out of here under pythonfmu: it would be Fatal
            problem = f"the state cannot be checked: {shown(exc)}"
        if problem is not None:
            self.__dict__.clear()
            self.__dict__.update(attributes)
            self._refuse(f"{self._fmi_names['SetFMUState']}: state refused: {problem}")
            return False
        self._values[:] = state["values"]  # in place: the pythonfmu getters hold this list
        self._resolutions = dict(state["resolutions"])
        self._resolve_limits()
        self.model = model
        self._initialized = state["initialized"]
        return True

    @staticmethod
    def _fmu_state_to_bytes(state: Mapping[str, Any]) -> bytes:
        return json.dumps(state).encode("utf-8")

    @classmethod
    def _fmu_state_from_bytes(cls, state: bytes) -> dict[str, Any]:
        """Read a serialized state; bytes that are none of this FMU give a refused state.

        pythonfmu calls this on the class and turns an exception into Fatal: it never
        raises. What it returns is checked again, and a refusal logged, by SetFMUState.
        """
        name = cls.interface().name
        where = (f"{cls._fmi_names['DeserializeFMUState']}: {len(state)} bytes are not a "
                 f"serialized state of {name}")
        try:
            parsed = json.loads(bytes(state).decode("utf-8"))
        except Exception as exc:  # not UTF-8, not JSON, nested too deep, ...
            return {slave_state.REFUSED: f"{where}: not UTF-8 JSON ({shown(exc)})"}
        return cls._checked_state(parsed, where)

    @classmethod
    def _checked_state(cls, parsed: Any, where: str) -> dict[str, Any]:
        """Return ``parsed`` if its form is a state of this FMU, else a refused state."""
        try:
            problem = cls._form_problem(parsed)
        except Exception as exc:  # never out of here under pythonfmu: it would be Fatal
            problem = f"the state cannot be checked: {shown(exc)}"
        if problem is not None:
            return {slave_state.REFUSED: f"{where}: {problem}"}
        return parsed
