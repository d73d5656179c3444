"""The FMI 2.0 binding of the twodof slave: the base class of every FMI 2.0 pythonfmu FMU.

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

Everything else is done once for all FMUs, by the version-neutral core
(:class:`twodof.fmu.slave_core.SlaveCore`) and this binding: pythonfmu variables, clipping
of actuating inputs to parameter limits (the applied value is an output), quantization of measured
outputs by a resolution parameter (the exact value is a local), parameter checks, NaN/inf
input checks with a log message naming the input, checks of value references, saving and
restoring *all* internal state (variables and the model's own state, checked whole before
it is taken), and a complete ``modelDescription.xml``: units, ``initial="exact"`` outputs
with start values, ``InitialUnknowns`` and empty output ``dependencies`` (outputs change
only in ``fmi2DoStep``; nothing feeds through). The FMI 3.0 binding on pythonfmu3,
:class:`twodof.fmu.slave3.TwodofSlave3`, runs the same scripts' hooks (the builder points
a script at it).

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

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar
from xml.etree.ElementTree import Element

from pythonfmu import Boolean, Fmi2Slave, Integer, Real
from pythonfmu import __version__ as pythonfmu_version
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability

# Relative imports only: the builder embeds this package in each FMU under a unique name.
from .. import __version__ as twodof_version
from ..models.interface import Derived, Input, Local, Output, Parameter, VariableSpec
from .model_description import model_description
from .slave_core import SlaveCore, Value, _Var

__all__ = [
    "Derived",
    "Input",
    "Local",
    "Output",
    "Parameter",
    "TwodofSlave",
    "VariableSpec",
]

_KINDS = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
_CAUSALITY = {"parameter": Fmi2Causality.parameter,
              "calculatedParameter": Fmi2Causality.calculatedParameter,
              "input": Fmi2Causality.input, "output": Fmi2Causality.output,
              "local": Fmi2Causality.local}
_INITIAL = {"exact": Fmi2Initial.exact, "calculated": Fmi2Initial.calculated, None: None}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
                "discrete": Fmi2Variability.discrete,
                "continuous": Fmi2Variability.continuous}


class TwodofSlave(SlaveCore, Fmi2Slave):
    """Base class of all twodof FMI 2.0 FMUs: declarative variables, saturation, quantization.

    Subclasses set the class attributes ``parameters``, ``derived``, ``inputs``,
    ``outputs`` and ``local_variables`` (tuples of specs), optionally ``description`` and
    ``default_step`` [s], and implement :meth:`create_model` and :meth:`advance`.
    """

    _fmi_names: ClassVar[Mapping[str, str]] = {
        "DoStep": "fmi2DoStep", "SetFMUState": "fmi2SetFMUstate",
        "DeserializeFMUState": "fmi2DeSerializeFMUstate"}
    _type_names: ClassVar[Mapping[str, str]] = {
        "Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}
    _statuses: ClassVar[Mapping[str, Any]] = {
        "warning": Fmi2Status.warning, "discard": Fmi2Status.discard,
        "error": Fmi2Status.error}

    def _register(self, var: _Var, getter: Callable[[], Value],
                  setter: Callable[[Value], None] | None) -> None:
        """Declare ``var`` as a pythonfmu variable (it writes no XML: :meth:`to_xml` does)."""
        variable, spec = var.variable, var.spec
        self.register_variable(
            _KINDS[var.type](
                spec.name,
                causality=_CAUSALITY[variable.causality],
                description=spec.description,
                variability=_VARIABILITY[variable.variability],
                initial=_INITIAL[variable.initial],
                getter=getter,
                setter=setter,
            ),
            nested=False,
        )

    # -- fmi2GetXXX / fmi2SetXXX -----------------------------------------------------------

    def get_real(self, vrs: Sequence[int]) -> list[float]:
        """Return the Real variables ``vrs`` (NaN and a logged error for a bad reference)."""
        return self._get("fmi2GetReal", "Real", vrs, float, math.nan)

    def get_integer(self, vrs: Sequence[int]) -> list[int]:
        """Return the Integer variables ``vrs`` (0 and a logged error for a bad reference)."""
        return self._get("fmi2GetInteger", "Integer", vrs, int, 0)

    def get_boolean(self, vrs: Sequence[int]) -> list[bool]:
        """Return the Boolean variables ``vrs`` (False and a logged error for a bad one)."""
        return self._get("fmi2GetBoolean", "Boolean", vrs, bool, False)

    def get_string(self, vrs: Sequence[int]) -> list[str]:
        """Return "" for each of ``vrs``: there are no String variables (a logged error)."""
        if vrs:
            self._refuse(self._reference_problem("fmi2GetString", vrs[0], None, False) or "")
        return ["" for _ in vrs]

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        """Set Real parameters or inputs; a bad reference sets none (a logged error)."""
        self._put("fmi2SetReal", "Real", vrs, values)

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        """Set Integer parameters or inputs; a bad reference sets none (a logged error)."""
        self._put("fmi2SetInteger", "Integer", vrs, values)

    def set_boolean(self, vrs: Sequence[int], values: Sequence[bool]) -> None:
        """Set Boolean parameters or inputs; a bad reference sets none (a logged error)."""
        self._put("fmi2SetBoolean", "Boolean", vrs, values)

    def set_string(self, vrs: Sequence[int], values: Sequence[str]) -> None:
        """Set nothing: there are no String variables (a logged error)."""
        if vrs:
            self._put("fmi2SetString", None, vrs[:1], values)

    # -- FMI life cycle ------------------------------------------------------------------

    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        """Remember the start time: a signal source's first output is its value there."""
        self.start_time = float(start_time)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Sample the inputs, clip actuating ones, advance the model, quantize outputs.

        A step the slave cannot take (a non-finite input among them) changes nothing:
        under pythonfmu it returns False (fmi2Discard) with the reason logged; in-process
        it raises the reason. A failing model raises (pythonfmu: fmi2Fatal).
        """
        return self._do_step(current_time, step_size, "discard")

    # -- model description ---------------------------------------------------------------

    def to_xml(self, model_options: Mapping[str, Any] | None = None) -> Element:
        """Write the complete ``modelDescription.xml`` tree from the interface table."""
        return model_description(
            self.interface(),
            generation_tool=f"twodof {twodof_version} (pythonfmu {pythonfmu_version})",
            log_categories=self.log_categories)
