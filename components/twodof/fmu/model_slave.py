"""The FMI 2.0 pythonfmu slave of a registered component: its model class, called by convention.

A built-in component has a slave script of its own (``twodof/fmu/slaves``); a component
registered from outside twodof (:mod:`twodof.fmu.registry`) has none to write. Its FMU's
script, generated at build time, is a subclass of :class:`ModelSlave` that names the
component's interface table and model class; the hooks are those of
:class:`~twodof.fmu.model_hooks.ModelHooks` (the model's calling convention), on the FMI 2.0
binding :class:`~twodof.fmu.slave.TwodofSlave`. Part of the FMU run time: relative imports
only.
"""

from __future__ import annotations

from .model_hooks import ModelHooks
from .slave import TwodofSlave

__all__ = ["ModelSlave"]


class ModelSlave(ModelHooks, TwodofSlave):
    """Generic FMI 2.0 slave: ``table`` and ``model_class`` (set by the generated script) are all.

    Subclasses set ``table`` (the component's :class:`~twodof.models.interface.Interface`)
    and ``model_class`` (its model class, with ``from_parameters``, ``step``,
    ``get_state``, ``set_state`` and an attribute per output and local).
    """
