"""The serialized state of a pythonfmu slave: its form, and every check before it is taken.

A state is JSON: a header saying whose state it is (format tag, version, FMU, twodof
version, a digest of the interface table) and the entries ``values`` (one per variable, in
value-reference order), ``initialized``, ``resolutions`` and ``model`` (the model's own
``get_state()``). :class:`~twodof.fmu.slave.TwodofSlave` takes a state only once these
functions find nothing wrong with it; each returns the problem as one line, or None.

- :func:`form_problem`: the form alone (header, entries, types, 32-bit integers);
- :func:`uninitialized_problem`: a state before initialization (only parameters and
  inputs may differ from their start values);
- :func:`model_state_problem`: the model's part of an initialized state (its length,
  finite entries unless the model class says otherwise, and a ``set_state`` that gives
  it back unchanged).

Pure Python on the interface tables (:mod:`twodof.models.interface`): nothing of
pythonfmu, so the rules can be tested and read on their own. Relative imports only: this
module is embedded in every pythonfmu FMU with the rest of the run-time package.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

from ..models.interface import Interface, InterfaceVariable

__all__ = ["ENTRIES", "FORMAT", "REFUSED", "VERSION", "form_problem", "header",
           "interface_digest", "is_value", "model_state_problem", "same", "shown",
           "uninitialized_problem"]

#: The format tag and version of a serialized state.
FORMAT = "twodof-fmu-state"
VERSION = 2
#: The entries of a state beside its header.
ENTRIES = frozenset({"values", "initialized", "resolutions", "model"})
#: The key of a state that deserializing refused (it carries the reason).
REFUSED = "twodof_refused_state"
_INT32 = (-(2**31), 2**31 - 1)
_CAUSALITY_WORDS = {"calculatedParameter": "calculated parameter"}


def same(a: float, b: float) -> bool:
    """Whether two numbers are the same float: any NaN is NaN, but 0.0 is not -0.0."""
    x, y = float(a), float(b)
    if math.isnan(x) or math.isnan(y):
        return math.isnan(x) and math.isnan(y)
    return x == y and math.copysign(1.0, x) == math.copysign(1.0, y)


def shown(value: Any) -> str:
    """Show a value from a state in a one-line message (cut short: it may be anything)."""
    text = repr(value) if isinstance(value, str) else str(value)
    text = " ".join(text.split())
    return text if len(text) <= 60 else text[:57] + "..."


def is_value(kind: str, value: Any) -> bool:
    """Whether a value from a state fits a variable of ``kind`` (Real, Integer, Boolean)."""
    if kind == "Boolean":
        return isinstance(value, bool)
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    if kind == "Integer":
        return isinstance(value, int) and _INT32[0] <= value <= _INT32[1]
    return isinstance(value, float) or abs(value) < 2**1023  # an int that is a float


def interface_digest(table: Interface) -> str:
    """SHA-256 (16 hex digits) of everything a state's layout and values depend on."""
    import hashlib  # here: only the FMU state needs it, and every FMU start pays an import

    rows: list[Any] = [table.name, VERSION]
    for v in table.variables():
        spec = v.spec
        rows.append([v.vr, v.name, v.type, v.causality, v.variability, v.initial,
                     repr(spec.start), repr(getattr(spec, "minimum", None)),
                     repr(getattr(spec, "maximum", None)),
                     bool(getattr(spec, "allow_infinite", False))])
    return hashlib.sha256(json.dumps(rows).encode()).hexdigest()[:16]


def header(table: Interface, digest: str, twodof_version: str) -> dict[str, Any]:
    """Return the entries that say whose state it is: format, version, FMU, interface."""
    return {"format": FORMAT, "version": VERSION, "fmu": table.name, "interface": digest,
            "twodof": twodof_version}


def form_problem(table: Interface, state: Any, own: Mapping[str, Any]) -> str | None:
    """Say what makes ``state`` no state of this FMU by its form alone (None: nothing).

    Parameters
    ----------
    table : Interface
        The FMU's interface table.
    state : object
        What was given (parsed JSON, or a dict from the slave).
    own : mapping
        This FMU's :func:`header`.
    """
    if not isinstance(state, dict):
        return f"a JSON {type(state).__name__}, not a state of {table.name}"
    if REFUSED in state:  # from deserializing (or crafted to look so)
        return " ".join(str(state[REFUSED]).split())[:400]
    if state.get("format") != FORMAT:
        return f"no twodof FMU state (format tag {shown(state.get('format'))})"
    if state.get("version") != VERSION:
        return (f"state format version {shown(state.get('version'))}; this "
                f"{table.name} reads version {VERSION}")
    if state.get("fmu") != table.name:
        return f"a state of {shown(state.get('fmu'))}; this FMU is {table.name}"
    if state.get("twodof") != own["twodof"]:
        return (f"a state of twodof {shown(state.get('twodof'))}; this {table.name} is "
                f"twodof {own['twodof']}")
    if state.get("interface") != own["interface"]:
        return (f"a state of another interface of {table.name} (digest "
                f"{shown(state.get('interface'))}, this one has {own['interface']})")
    if set(state) - set(own) != ENTRIES:
        return (f"state entries {shown(sorted(set(state) - set(own)))}, a state of "
                f"{table.name} has {sorted(ENTRIES)}")
    values, variables = state["values"], table.variables()
    if not isinstance(values, list) or len(values) != len(variables):
        count = len(values) if isinstance(values, list) else shown(values)
        return f"{count} values, a state of {table.name} has {len(variables)}"
    for var, value in zip(variables, values, strict=True):
        if not is_value(var.type, value):
            article = "an" if var.type == "Integer" else "a"
            return f"variable {var.name} = {shown(value)} is not {article} {var.type} value"
    initialized, resolutions, model = (state[k] for k in ("initialized", "resolutions",
                                                            "model"))
    if not isinstance(initialized, bool):
        return f"initialized = {shown(initialized)} is not a Boolean"
    quantized = {o.name for o in table.outputs if o.resolution}
    if not (isinstance(resolutions, dict) and set(resolutions) <= quantized
            and all(is_value("Real", r) for r in resolutions.values())):
        return f"resolutions {shown(resolutions)} are not those of {sorted(quantized)}"
    if initialized and not (isinstance(model, list)
                            and all(is_value("Real", x) for x in model)):
        return f"model state {shown(model)} is not a list of numbers"
    if not initialized and model is not None:
        return "a model state before initialization"
    return None


def uninitialized_problem(variables: Iterable[InterfaceVariable],
                          state: Mapping[str, Any]) -> str | None:
    """Say what is wrong with a state before initialization (None: nothing).

    Only parameters and inputs can differ from their start values then.
    """
    if state["resolutions"]:
        return f"resolutions {shown(state['resolutions'])} before initialization"
    for var, value in zip(variables, state["values"], strict=True):
        if var.causality in ("parameter", "input"):
            continue
        if not same(value, var.spec.start):
            word = _CAUSALITY_WORDS.get(var.causality, var.causality)
            return (f"{word} {var.spec.name} = {value} before initialization, where it has "
                    f"its start value {var.spec.start}")
    return None


def model_state_problem(model: Any, saved: list[float], fmu: str) -> str | None:
    """Restore ``saved`` into ``model`` if it is a state the model can hold; else say why.

    Every entry must be finite, except those the model's class lists in
    ``nonfinite_state`` (a tuple of indices: a fault injector's NaN output); the model's
    ``set_state`` may refuse the state itself (ValueError), and must give it back
    unchanged from ``get_state``.

    Parameters
    ----------
    model : object
        A freshly built model (its ``get_state``/``set_state``).
    saved : list of float
        The state's model entries (numbers: :func:`form_problem` checked them).
    fmu : str
        The FMU's name, for the message.

    Returns
    -------
    str or None
        The problem, or None with ``model`` holding ``saved``.
    """
    size = len(model.get_state())
    if len(saved) != size:
        return f"a model state of {len(saved)} numbers, {fmu} has {size}"
    free = frozenset(getattr(type(model), "nonfinite_state", ()))
    for i, x in enumerate(saved):
        if i not in free and not math.isfinite(x):
            return f"model state[{i}] = {x} is not finite"
    try:
        model.set_state(list(saved))
        again = model.get_state()
    except Exception as exc:  # the model's own checks
        return f"the model refuses its state: {exc}"
    for i, (x, y) in enumerate(zip(saved, again, strict=True)):
        if not same(x, y):
            return f"model state[{i}] = {x} is no value the model holds (it holds {y})"
    return None
