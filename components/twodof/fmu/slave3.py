"""The FMI 3.0 binding of the twodof slave, on ``pythonfmu3.Fmi3Slave`` (pythonfmu3 0.3.4).

:class:`TwodofSlave3` runs the hooks of a slave script (``create_model``, ``advance``,
``initial_values``; :mod:`twodof.fmu.slave`) with the logic of
:class:`~twodof.fmu.slave_core.SlaveCore`, and declares the FMI 3.0 layout of the table,
:func:`twodof.models.interface.fmi3_variables`: the FMI 2.0 names and value references,
``Float64``/``Int32``/``Boolean``, complete uniform parameter groups as arrays (an array is
read and set by the value reference of its first element, its values row-major), and the
independent variable ``time`` (:func:`~twodof.models.interface.fmi3_time_variable`), which
reads the instance's current time [s]. Its ``modelDescription.xml`` is the shared FMI 3.0
one (:func:`twodof.fmu.model_description3.fmi3_model_description`), not pythonfmu3's.

The builder makes an FMI 3.0 script from a slave script by pointing its one import of
``TwodofSlave`` at this class and naming the class once more for pythonfmu3's class finder
(:func:`twodof.fmu.builder.build_fmu`), so both FMUs of a component run one code.

Failures under pythonfmu3 0.3.4. Its C wrapper (``PySlaveInstance``) turns *every* Python
exception into ``fmi3Fatal`` and releases the Python instance (``handle_py_exception``
calls ``cleanPyObject``). Every other call returns ``fmi3OK``, except ``fmi3DoStep``: False
gives ``fmi3Discard`` and an object with a ``status`` gives that status. So, hosted:

* a step it cannot take (before initialization, a step size that is not > 0 and finite, a
  NaN or infinite input, or one the model refuses with ``ValueError``) returns
  ``Fmi3StepResult(status=error)``: **fmi3Error**, the reason logged with fmi3Error, the
  model rolled back and nothing changed (as the native FMUs; the FMI 2.0 pythonfmu FMU
  can only say fmi2Discard);
* an unknown value reference, one of another type, an element of an array (not a value
  reference in FMI 3.0), a variable that cannot be set, or a number of values that is not
  the arrays' sizes: the call returns **fmi3OK** (pythonfmu3 cannot return fmi3Error for
  it; an exception would be fmi3Fatal), sets nothing, logs the reason with fmi3Error and
  reads NaN, 0 or False for the bad reference -- exactly as the FMI 2.0 FMU;
* a state that is not one of this FMU (fmi3DeserializeFMUState, fmi3SetFMUState): the
  same, fmi3OK with the instance unchanged, the refusal logged by fmi3SetFMUState;
* bad parameters at fmi3ExitInitializationMode, or a failing model: an exception,
  fmi3Fatal (the wrapper can return nothing else there), the reason logged first.

pythonfmu3 0.3.4 does not pass ``fmi3EnterInitializationMode``'s ``startTime`` to Python:
the slave takes 0 s as the start time (a signal source's first output is its value there)
and logs a warning at the first step if that step starts elsewhere.

Created in-process (tests, tools) it raises ``ValueError`` instead, as a Python API does.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar
from xml.etree.ElementTree import Element

from pythonfmu3 import Fmi3Slave
from pythonfmu3._version import __version__ as pythonfmu3_version
from pythonfmu3.enums import Fmi3Status
from pythonfmu3.fmi3slave import Fmi3StepResult

# Relative imports only: the builder embeds this package in each FMU under a unique name.
from .. import __version__ as twodof_version
from ..models.interface import FMI3_TYPES, Fmi3Variable, fmi3_time_variable, fmi3_variables
from . import slave_state
from .model_description3 import fmi3_model_description
from .slave_core import SlaveCore, Value

__all__ = ["Fmi3Slave", "TwodofSlave3"]

_CONVERT: dict[str, Callable[[Any], Value]] = {"Real": float, "Integer": int, "Boolean": bool}
_OK = Fmi3StepResult()
_REFUSED = Fmi3StepResult(status=Fmi3Status.error)


class TwodofSlave3(SlaveCore, Fmi3Slave):
    """Base class of the twodof FMI 3.0 pythonfmu3 FMUs (module notes).

    A subclass is a slave script's class: ``table`` (or the spec tuples) and the hooks
    :meth:`create_model`, :meth:`advance` and optionally :meth:`initial_values`.
    """

    _fmi_names: ClassVar[Mapping[str, str]] = {
        "DoStep": "fmi3DoStep", "SetFMUState": "fmi3SetFMUState",
        "DeserializeFMUState": "fmi3DeserializeFMUState"}
    _type_names: ClassVar[Mapping[str, str]] = FMI3_TYPES
    _statuses: ClassVar[Mapping[str, Any]] = {
        "warning": Fmi3Status.warning, "discard": Fmi3Status.discard,
        "error": Fmi3Status.error}

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        table = self.interface()
        #: FMI 3.0 value reference → its variable (a scalar, or an array by its first vr)
        self._fmi3: dict[int, Fmi3Variable] = {v.vr: v for v in fmi3_variables(table)}
        self._time_name, self._time_vr = fmi3_time_variable(table)
        #: [s] the instance's current time (the end of the last step taken)
        self.time = self.start_time
        self._stepped = False

    # -- value references ------------------------------------------------------------------

    def _problem3(self, function: str, vr: int, kind: str | None, setting: bool) -> str | None:
        """Say why FMI 3.0 reference ``vr`` cannot be read (or set) as ``kind``; None if it can."""
        if vr == self._time_vr:
            if kind == "Real" and not setting:
                return None
            what = "set" if kind == "Real" else f"read as {FMI3_TYPES.get(kind or '', 'String')}"
            return (f"{function}: {self._time_name} (value reference {vr}) is the independent "
                    f"Float64 variable and cannot be {what}")
        if 0 <= vr < len(self._vars) and vr not in self._fmi3:
            array = next(v for v in self._fmi3.values() if v.vr < vr < v.vr + v.size)
            return (f"{function}: value reference {vr} is the element "
                    f"{self._vars[vr].spec.name} of the array {array.name}, not a variable "
                    f"(the array's value reference is {array.vr})")
        return self._reference_problem(function, vr, kind, setting)

    def _get3(self, function: str, kind: str, vrs: Sequence[int], missing: Value) -> list[Any]:
        convert, values, table = _CONVERT[kind], self._values, self._fmi3
        out: list[Any] = []
        problem = None
        for vr in vrs:
            var = table.get(vr)
            if var is not None and var.first.type == kind:
                out.extend(convert(values[i]) for i in range(vr, vr + var.size))
            elif vr == self._time_vr and kind == "Real":
                out.append(float(self.time))
            else:
                out.append(missing)
                problem = problem or self._problem3(function, vr, kind, False)
        if problem is not None:
            self._refuse(problem)
        return out

    def _put3(self, function: str, kind: str | None, vrs: Sequence[int],
              values: Sequence[Any]) -> None:
        table, size = self._fmi3, 0
        for vr in vrs:
            var = table.get(vr)
            if var is None or var.first.type != kind or not self._settable(self._vars[vr]):
                self._refuse(self._problem3(function, vr, kind, True) or "")
                return  # nothing is set
            size += var.size
        if size != len(values):
            self._refuse(f"{function}: {len(values)} values for value references "
                         f"{', '.join(map(str, vrs))}, which hold {size}")
            return
        assert kind is not None  # None never passes the checks above
        convert, pairs, k = _CONVERT[kind], [], 0
        for vr in vrs:
            for i in range(vr, vr + table[vr].size):
                pairs.append((i, convert(values[k])))
                k += 1
        self._commit(function, pairs)

    def _refused_all(self, function: str, vrs: Sequence[int], what: str) -> None:
        if vrs:
            self._refuse(f"{function}: no {what} variable with value reference "
                         f"{vrs[0] & 0xFFFFFFFF} (a twodof FMU has Float64, Int32 and "
                         f"Boolean variables)")

    def get_float64(self, vrs: Sequence[int]) -> list[float]:
        """Return the Float64 variables ``vrs``, arrays row-major (NaN for a bad reference)."""
        return self._get3("fmi3GetFloat64", "Real", vrs, math.nan)

    def get_int32(self, vrs: Sequence[int]) -> list[int]:
        """Return the Int32 variables ``vrs``, arrays row-major (0 for a bad reference)."""
        return self._get3("fmi3GetInt32", "Integer", vrs, 0)

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        """Return the Boolean variables ``vrs`` (False for a bad reference)."""
        return self._get3("fmi3GetBoolean", "Boolean", vrs, False)

    def get_int64(self, vrs: Sequence[int]) -> list[int]:
        """Return 0 for each of ``vrs``: there are no Int64 variables (a logged error)."""
        self._refused_all("fmi3GetInt64", vrs, "Int64")
        return [0 for _ in vrs]

    def get_uint64(self, vrs: Sequence[int]) -> list[int]:
        """Return 0 for each of ``vrs``: there are no UInt64 variables (a logged error)."""
        self._refused_all("fmi3GetUInt64", vrs, "UInt64")
        return [0 for _ in vrs]

    def get_string(self, vrs: Sequence[int]) -> list[str]:
        """Return "" for each of ``vrs``: there are no String variables (a logged error)."""
        self._refused_all("fmi3GetString", vrs, "String")
        return ["" for _ in vrs]

    def set_float64(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set Float64 parameters (arrays row-major) or inputs; a bad call sets none."""
        self._put3("fmi3SetFloat64", "Real", vrs, values)

    def set_int32(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set Int32 parameters or inputs; a bad call sets none (a logged error)."""
        self._put3("fmi3SetInt32", "Integer", vrs, values)

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """Set Boolean parameters or inputs; a bad call sets none (a logged error)."""
        self._put3("fmi3SetBoolean", "Boolean", vrs, values)

    def set_int64(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set nothing: there are no Int64 variables (a logged error)."""
        self._refused_all("fmi3SetInt64", vrs, "Int64")

    def set_uint64(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set nothing: there are no UInt64 variables (a logged error)."""
        self._refused_all("fmi3SetUInt64", vrs, "UInt64")

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        """Set nothing: there are no String variables (a logged error)."""
        self._refused_all("fmi3SetString", vrs, "String")

    # -- FMI life cycle ------------------------------------------------------------------

    def setup_experiment(self, start_time: float) -> None:
        """Remember the start time (pythonfmu3 0.3.4 never calls this: module notes)."""
        self.start_time = self.time = float(start_time)

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        """Take a step as the FMI 2.0 slave does; a refused one is fmi3Error (module notes)."""
        if not self._stepped and current_time != self.start_time and self._hosted:
            self.log(f"{self.instance_name}: the first step starts at t = {current_time} s; "
                     f"the outputs before it are those at {self.start_time} s (pythonfmu3 "
                     f"0.3.4 does not pass fmi3EnterInitializationMode's startTime)",
                     Fmi3Status.warning)
        self._stepped = True
        if not self._do_step(current_time, step_size, "error"):
            return _REFUSED
        self.time = current_time + step_size
        return _OK

    # -- FMU state -----------------------------------------------------------------------

    def _get_fmu_state(self) -> dict[str, Any]:
        """Return all internal state, the instance's time among it (``"time"``)."""
        return {**super()._get_fmu_state(), "time": self.time}

    def _set_fmu_state(self, state: Any) -> bool:
        """Restore a state of :meth:`_get_fmu_state` (a refused one changes nothing)."""
        time = self.time
        if isinstance(state, dict) and "time" in state:
            time = state["time"]
            state = {k: v for k, v in state.items() if k != "time"}
            if not (isinstance(time, float) and math.isfinite(time)):
                self._refuse(f"fmi3SetFMUState: state refused: time = {time!r} is not a "
                             f"finite float")
                return False
        if not super()._set_fmu_state(state):
            return False
        self.time, self._stepped = float(time), True
        return True

    @classmethod
    def _fmu_state_from_bytes(cls, state: bytes) -> dict[str, Any]:
        """Read a serialized state (its ``"time"`` beside the FMI 2.0 slave's entries)."""
        where = (f"fmi3DeserializeFMUState: {len(state)} bytes are not a serialized state "
                 f"of {cls.interface().name}")
        try:
            parsed = json.loads(bytes(state).decode("utf-8"))
        except Exception:  # not UTF-8, not JSON, ...: the core says why
            return super()._fmu_state_from_bytes(state)
        time = parsed.pop("time", None) if isinstance(parsed, dict) else None
        checked = cls._checked_state(parsed, where)
        if time is not None and slave_state.REFUSED not in checked:
            checked["time"] = time
        return checked

    # -- model description ---------------------------------------------------------------

    def to_xml(self, model_options: Mapping[str, Any] | None = None) -> Element:
        """Write the shared FMI 3.0 ``modelDescription.xml`` tree of the interface table.

        The instantiation token is left empty: the builder writes the GUID of the
        component's FMI 2.0 FMU there.
        """
        return fmi3_model_description(
            self.interface(),
            generation_tool=f"twodof {twodof_version} (pythonfmu3 {pythonfmu3_version})",
            instantiation_token="")
