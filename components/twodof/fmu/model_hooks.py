"""The hooks of a registered component's slave: its model class, called by convention.

A built-in component has a slave script of its own (``twodof/fmu/slaves``); a component
registered from outside twodof (:mod:`twodof.fmu.registry`) has none to write. Its FMU's
script, generated at build time, names the component's interface table and model class on
a class with :class:`ModelHooks` before a binding -- :class:`twodof.fmu.model_slave.ModelSlave`
(FMI 2.0) or ``ModelHooks, TwodofSlave3`` (FMI 3.0, :mod:`twodof.fmu.slave3`); the three
hooks of a slave are then the model's calling convention
(:mod:`twodof.fmu.component_model`):

``create_model(p)``
    ``model_class.from_parameters(p)``;
``initial_values()``
    the model's output and local attributes once built;
``advance(t, h, u)``
    ``model.step(<inputs in table order>, h)``, then those attributes again.

Clipping, quantization, checks and the FMU state stay the core's
(:class:`~twodof.fmu.slave_core.SlaveCore`). Nothing of pythonfmu or pythonfmu3: part of both
FMU run times, relative imports only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, ClassVar

from ..models.interface import fmi_type
from .slave_core import SlaveCore

__all__ = ["ModelHooks"]

_CONVERT: dict[str, Callable[[Any], float | int | bool]] = {
    "Real": float, "Integer": int, "Boolean": bool}


class ModelHooks(SlaveCore):
    """Generic hooks: ``table`` and ``model_class`` (set by the generated script) are all.

    Subclasses (with a binding after this class among their bases) set ``table`` (the
    component's :class:`~twodof.models.interface.Interface`) and ``model_class`` (its model
    class, with ``from_parameters``, ``step``, ``get_state``, ``set_state`` and an attribute
    per output and local).
    """

    model_class: ClassVar[Any] = None

    def create_model(self, p: Mapping[str, float | int | bool]) -> Any:
        """Build the model: ``model_class.from_parameters(p)``."""
        return type(self).model_class.from_parameters(p)

    def initial_values(self) -> dict[str, float | int | bool]:
        """Return the outputs and locals of the model as built."""
        return self._exact_values()

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float | int | bool]:
        """Step the model over ``[t, t + h)`` with the applied inputs, in table order."""
        self.model.step(*(u[spec.name] for spec in self.inputs), h)
        return self._exact_values()

    def _exact_values(self) -> dict[str, float | int | bool]:
        model = self.model
        return {spec.name: _CONVERT[fmi_type(spec.start)](getattr(model, spec.name))
                for spec in (*self.outputs, *self.local_variables)}
