"""Interface tables: every variable of a component, as plain data.

A component (a plant or a controller) declares its parameters, calculated parameters,
inputs, outputs and locals once, as an :class:`Interface`. Everything else reads it: the
pythonfmu slave, the native FMU (its C header and ``modelDescription.xml`` are generated
from it), the designs and the analyses. The order of :meth:`Interface.variables` fixes
the value references, identically for both backends.

This module is pure data (standard library only): it is embedded in every FMU.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

__all__ = ["FMI3_TYPES", "Derived", "Fmi3Variable", "Input", "Interface", "InterfaceVariable",
           "Local", "Output",
           "Parameter", "VariableSpec", "fmi3_time_variable", "fmi3_variables", "fmi_type",
           "xml_number"]

Value = float | int | bool


@dataclass(frozen=True)
class VariableSpec:
    """Common fields of a declared variable.

    Parameters
    ----------
    name : str
        FMI variable name (structured names such as ``K.num[1]`` are allowed).
    unit : str
        Unit name: one of :data:`twodof.fmu.unit_definitions.UNITS` or a product of SI units such as
        ``rad/V`` (:func:`twodof.fmu.unit_definitions.unit_definition`); ``"1"`` for dimensionless,
        ``""``
        for a signal of any unit (no unit declared: a pass-through block).
    description : str
        One line shown by FMI tools.
    start : float, int or bool
        Start value; its Python type fixes the FMI type (bool → Boolean, int → Integer,
        float → Real).
    equation : str
        Where it comes from in the paper (e.g. ``"seed 002, Table I"``), empty if nowhere.
    """

    name: str
    unit: str = "1"
    description: str = ""
    start: Value = 0.0
    equation: str = ""


@dataclass(frozen=True)
class Parameter(VariableSpec):
    """A parameter, settable until ``fmi2ExitInitializationMode`` (and after it if tunable).

    ``minimum`` / ``maximum`` are the declared range, written as ``min``/``max`` and
    enforced at initialization. Real parameters must be finite unless ``allow_infinite``.
    ``tunable`` makes it ``variability="tunable"``: a host may also set it between steps
    (FMI 2.0 stepComplete, FMI 3.0 Step Mode); the value is checked as at initialization
    (finite, in range; else refused, nothing changed) and the model told (its ``retune``).
    A limit of an actuating input or a resolution cannot be tunable (they are read once,
    at initialization).
    """

    minimum: float | None = None
    maximum: float | None = None
    allow_infinite: bool = False
    tunable: bool = False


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


def fmi_type(value: Value) -> str:
    """Return the FMI 2.0 type of a start value: ``Boolean``, ``Integer`` or ``Real``."""
    if isinstance(value, bool):
        return "Boolean"
    if isinstance(value, int):
        return "Integer"
    return "Real"


@dataclass(frozen=True)
class InterfaceVariable:
    """One variable as an FMU declares it.

    Attributes
    ----------
    vr : int
        Value reference (position in :meth:`Interface.variables`).
    spec : VariableSpec
        The declaration (for generated variables: the applied value of an actuating
        input, the exact value of a quantized output, a synthesized spec).
    causality : str
        ``parameter``, ``calculatedParameter``, ``input``, ``output`` or ``local``.
    initial : str or None
        ``exact``, ``calculated`` or None (inputs).
    discrete : bool
        Changes only at communication points (controller outputs).
    depends : tuple of str
        Names a calculated parameter depends on.
    """

    vr: int
    spec: VariableSpec
    causality: str
    initial: str | None
    discrete: bool = False
    depends: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        """The variable's FMI name."""
        return self.spec.name

    @property
    def type(self) -> str:
        """``Real``, ``Integer`` or ``Boolean``."""
        return fmi_type(self.spec.start)

    @property
    def variability(self) -> str:
        """``fixed`` or ``tunable`` (parameters), ``discrete`` or ``continuous``."""
        if self.causality == "parameter" and getattr(self.spec, "tunable", False):
            return "tunable"
        if self.causality in ("parameter", "calculatedParameter"):
            return "fixed"
        if self.discrete or self.type != "Real":
            return "discrete"
        return "continuous"


@dataclass(frozen=True)
class Interface:
    """Everything a component exposes: its FMU's variables and identity.

    Attributes
    ----------
    name : str
        Model identifier of the FMU (``QubeServo2``).
    description : str
        One line for the model description.
    parameters, derived, inputs, outputs, local_variables : tuples of specs
        The declarations, in the order their value references take.
    default_step : float or None
        Default communication step [s] (the paper's sample rate), if any.
    variable_step : bool
        Whether the FMU takes any communication step size (``False``: only its period,
        as an exported sampled system; ``canHandleVariableCommunicationStepSize``).
    """

    name: str
    description: str = ""
    parameters: tuple[Parameter, ...] = ()
    derived: tuple[Derived, ...] = ()
    inputs: tuple[Input, ...] = ()
    outputs: tuple[Output, ...] = ()
    local_variables: tuple[Local, ...] = ()
    default_step: float | None = None
    variable_step: bool = True

    def with_starts(self, name: str, values: Mapping[str, float],
                    description: str | None = None) -> Interface:
        """Return this component under another model identifier, with other parameter starts.

        A tuned controller is this: the component's code with its designed values as the
        FMU's start values (``twodof design``).

        Parameters
        ----------
        name : str
            Model identifier of the new FMU (a C identifier).
        values : mapping of str to float
            Parameter name → start value; each must be a parameter, finite (unless the
            parameter allows infinity) and within its range.
        description : str, optional
            One line for the model description (default: this one's).

        Raises
        ------
        ValueError
            An invalid identifier, an unknown parameter or a value out of range (one line).
        """
        if not name.isidentifier() or not name.isascii():
            raise ValueError(f"model identifier {name!r} must be an ASCII identifier "
                             f"(letters, digits, _; not starting with a digit)")
        by_name = {p.name: p for p in self.parameters}
        for key, value in values.items():
            spec = by_name.get(key)
            if spec is None:
                raise ValueError(f"{self.name} has no parameter {key!r}")
            number = float(value)
            if math.isnan(number) or (math.isinf(number) and not spec.allow_infinite):
                raise ValueError(f"{self.name}.{key} = {value!r} is not a finite number")
            if ((spec.minimum is not None and number < spec.minimum)
                    or (spec.maximum is not None and number > spec.maximum)):
                raise ValueError(f"{self.name}.{key} = {value!r} is outside "
                                 f"[{spec.minimum}, {spec.maximum}]")
        parameters = tuple(replace(p, start=float(values[p.name])) if p.name in values
                           else p for p in self.parameters)
        return replace(self, name=name, parameters=parameters,
                       description=self.description if description is None else description)

    def variables(self) -> tuple[InterfaceVariable, ...]:
        """All variables in value-reference order.

        Parameters, calculated parameters, inputs, outputs, the applied value of each
        actuating input (an output), the exact value of each quantized output (a local),
        then the locals. Names are unique, and no limit or resolution parameter is tunable
        (ValueError otherwise).
        """
        read_once = {name for i in self.inputs if i.limits for name in i.limits}
        read_once |= {o.resolution for o in self.outputs if o.resolution}
        for p in self.parameters:
            if p.tunable and p.name in read_once:
                raise ValueError(f"{self.name}: parameter {p.name!r} is a limit or a "
                                 f"resolution, read once at initialization: it cannot be "
                                 f"tunable")
        specs: list[tuple[VariableSpec, str, str | None, bool, tuple[str, ...]]] = []
        specs += [(p, "parameter", "exact", False, ()) for p in self.parameters]
        specs += [(d, "calculatedParameter", "calculated", False, d.depends_on)
                  for d in self.derived]
        specs += [(i, "input", None, False, ()) for i in self.inputs]
        specs += [(o, "output", "exact", o.discrete, ()) for o in self.outputs]
        specs += [(Output(i.applied, i.unit, i.applied_description
                          or f"{i.name} as applied after saturation", i.start),
                   "output", "exact", False, ()) for i in self.inputs if i.applied]
        specs += [(Local(o.exact or f"{o.name}_exact", o.unit,
                         f"{o.name} before quantization", o.start),
                   "local", "exact", False, ()) for o in self.outputs if o.resolution]
        specs += [(loc, "local", "exact", False, ()) for loc in self.local_variables]
        seen: set[str] = set()
        result = []
        for vr, (spec, causality, initial, discrete, depends) in enumerate(specs):
            if spec.name in seen:
                raise ValueError(f"{self.name}: variable {spec.name!r} declared twice")
            seen.add(spec.name)
            result.append(InterfaceVariable(vr, spec, causality, initial, discrete, depends))
        return tuple(result)

    def variable(self, name: str) -> InterfaceVariable:
        """Return the variable ``name`` (KeyError naming the component if there is none)."""
        for var in self.variables():
            if var.name == name:
                return var
        raise KeyError(f"{self.name} has no variable {name!r}")

    def start(self, name: str) -> Value:
        """Return the start (default) value of the variable ``name``."""
        return self.variable(name).spec.start

    def vector(self, prefix: str) -> tuple[VariableSpec, ...]:
        """Return the elements ``prefix[1]``, ``prefix[2]``, … of a vector, in index order."""
        found = {}
        for var in self.variables():
            head, bracket, rest = var.name.partition("[")
            if head == prefix and bracket and rest.endswith("]"):
                found[int(rest[:-1])] = var.spec
        if sorted(found) != list(range(1, len(found) + 1)):
            raise KeyError(f"{self.name}: {prefix}[i] is not a vector 1..n")
        return tuple(found[i] for i in sorted(found))


def xml_number(value: Value) -> str:
    """Format a value as ``modelDescription.xml`` writes it (``INF`` for infinities)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value)) if math.isfinite(value) else ("INF" if value > 0 else "-INF")


#: FMI 3.0 type of each FMI 2.0 base type of an interface variable.
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

_ARRAY_CAUSALITIES = ("parameter", "calculatedParameter")


@dataclass(frozen=True)
class Fmi3Variable:
    """One variable of an FMU's FMI 3.0 interface: a scalar or an array of interface variables.

    The FMI 3.0 interface of a component is its :meth:`Interface.variables` with one change:
    the elements ``P[1]`` … ``P[n]`` (or ``P[1,1]`` … ``P[m,n]``, row-major) of a complete
    vector or matrix of parameters (or calculated parameters) of one type are one array
    variable ``P``. Signals (inputs, outputs, locals) stay scalars, so a host reads and writes
    each per step by its own value reference.

    Attributes
    ----------
    name : str
        FMI 3.0 name (``P`` for an array).
    vr : int
        Value reference: the FMI 2.0 one of a scalar, that of the first element of an array.
    elements : tuple of InterfaceVariable
        The interface variables it holds, in row-major order (one for a scalar).
    dimensions : tuple of int
        Array extents (``()`` for a scalar, ``(n,)`` for a vector, ``(m, n)`` for a matrix).
    """

    name: str
    vr: int
    elements: tuple[InterfaceVariable, ...]
    dimensions: tuple[int, ...] = ()

    @property
    def first(self) -> InterfaceVariable:
        """The first (or only) element: its causality, unit and description hold for all."""
        return self.elements[0]

    @property
    def fmi3_type(self) -> str:
        """``Float64``, ``Int32`` or ``Boolean`` (the FMI 3.0 element name of its type)."""
        return FMI3_TYPES[self.first.type]

    @property
    def causality(self) -> str:
        """The FMI causality (as in FMI 2.0)."""
        return self.first.causality

    @property
    def size(self) -> int:
        """Number of scalar values (1 for a scalar)."""
        return len(self.elements)


def _array_index(name: str) -> tuple[str, tuple[int, ...]] | None:
    """Split ``P[2]`` → ``("P", (2,))`` and ``P[1,3]`` → ``("P", (1, 3))``; None if not indexed."""
    head, bracket, rest = name.partition("[")
    if not bracket or not head or not rest.endswith("]") or "[" in rest:
        return None
    parts = rest[:-1].split(",")
    if not all(p.strip().isdigit() for p in parts):
        return None
    return head, tuple(int(p) for p in parts)


def _array_kind(var: InterfaceVariable) -> tuple[object, ...]:
    """Return what the elements of one FMI 3.0 array must share (one declaration holds all)."""
    spec = var.spec
    return (var.type, var.causality, spec.unit, getattr(spec, "minimum", None),
            getattr(spec, "maximum", None), getattr(spec, "allow_infinite", False),
            getattr(spec, "tunable", False))


def fmi3_variables(interface: Interface) -> tuple[Fmi3Variable, ...]:
    """Return the FMI 3.0 variables of ``interface`` in value-reference order.

    A group of parameters (or calculated parameters) ``P[...]`` becomes one array only if it
    is complete (every index 1..extent in each dimension), its elements have one type,
    causality, unit and declared range, and consecutive value references in row-major
    order; otherwise each element stays a scalar of its FMI 2.0 name.

    Parameters
    ----------
    interface : Interface
        The component's table.

    Returns
    -------
    tuple of Fmi3Variable
        Scalars and arrays, ordered by value reference.
    """
    variables = interface.variables()
    groups: dict[str, list[tuple[tuple[int, ...], InterfaceVariable]]] = {}
    for var in variables:
        split = _array_index(var.name) if var.causality in _ARRAY_CAUSALITIES else None
        if split is not None:
            groups.setdefault(split[0], []).append((split[1], var))
    arrays: dict[int, Fmi3Variable] = {}
    taken: set[int] = set()
    names = {v.name for v in variables}
    for head, members in groups.items():
        ranks = {len(index) for index, _ in members}
        if len(ranks) != 1 or head in names:
            continue
        extents = tuple(max(index[d] for index, _ in members) for d in range(ranks.pop()))
        expected: list[tuple[int, ...]] = [()]  # every index tuple of the extents, row-major
        for extent in extents:
            expected = [(*prefix, i) for prefix in expected for i in range(1, extent + 1)]
        ordered = sorted(members, key=lambda m: m[1].vr)
        vrs = [var.vr for _, var in ordered]
        if ([index for index, _ in ordered] != expected
                or vrs != list(range(vrs[0], vrs[0] + len(vrs)))
                or len({_array_kind(var) for _, var in ordered}) != 1):
            continue
        arrays[vrs[0]] = Fmi3Variable(head, vrs[0], tuple(var for _, var in ordered), extents)
        taken.update(vrs)
    result = []
    for var in variables:
        if var.vr in arrays:
            result.append(arrays[var.vr])
        elif var.vr not in taken:
            result.append(Fmi3Variable(var.name, var.vr, (var,)))
    return tuple(result)


def fmi3_time_variable(interface: Interface) -> tuple[str, int]:
    """Return the name and value reference of FMI 3.0's independent variable.

    FMI 3.0 requires one independent variable. It is named ``time`` (``independent_time`` if
    the component has a variable ``time`` of its own, as the signal source does) and takes
    the first value reference after the interface's variables (``len(interface.variables())``),
    so every other value reference is the FMI 2.0 one. Reading it gives the instance's
    current time [s]; it cannot be set.
    """
    variables = interface.variables()
    taken = {v.name for v in variables}
    return ("time" if "time" not in taken else "independent_time"), len(variables)
