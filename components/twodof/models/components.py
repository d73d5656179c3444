"""The built-in components, and the one naming scheme every file of a component follows.

A component has one name, its FMU's model identifier (``ArmRobotPlant``). The same name is

* the model class, in ``twodof.models.<module>`` (``twodof.models.arm.ArmRobotPlant``),
  beside the component's interface table ``INTERFACE`` (whose ``name`` it is);
* the pythonfmu slave class, in ``twodof/fmu/slaves/twodof_<snake>.py``
  (``twodof_arm_robot_plant.py``; the ``twodof_`` prefix keeps the module name unique
  among all FMUs a Python host may load);
* the native FMU's C file ``twodof/native/<snake>.c`` (``arm_robot_plant.c``) and its
  generated header ``<snake>_interface.h``;
* the FMU files ``<Name>.fmu`` (pythonfmu) and ``native/<Name>.fmu``.

Every model follows one calling convention: ``step(<inputs in interface order>, h)``
advances it over ``[t, t + h)`` and returns nothing; its outputs are attributes named as in
its interface table (a plant's the state at ``t + h``, a controller's ``u`` the command held
over the step).

A component of one's own is registered from outside the package instead
(:mod:`twodof.fmu.registry`: a folder with its model file, its C file and a
``component.toml``; docs, "How to add a component"). Its model class has, beyond this
convention, ``from_parameters(p)``, ``get_state()`` and ``set_state(state)``, so that its
pythonfmu FMU needs no slave script of its own (:mod:`twodof.fmu.component_model`).

This module imports nothing heavy: it is part of the FMU run time.
"""

from __future__ import annotations

import importlib
import re

from .interface import Interface

__all__ = ["COMPONENTS", "interface", "native_source", "slave_script", "snake_name"]

#: Built-in components: FMU name → the module of ``twodof.models`` that holds its model and
#: interface table, in the order ``twodof build`` builds them.
COMPONENTS: dict[str, str] = {
    "QubeServo2": "qube",
    "PDController": "pd",
    "CNFController": "cnf",
    "BeltServoPlant": "belt",
    "Switching2DOFController": "switching",
    "ArmRobotPlant": "arm",
    "PreviewController": "preview",
    "FaultInjector": "fault",
    "SignalSource": "signal_source",
}

_LOWER_UPPER = re.compile(r"(?<=[a-z])(?=[A-Z])")
_ACRONYM_WORD = re.compile(r"(?<=[A-Z])(?=[A-Z][a-z])")


def snake_name(name: str) -> str:
    """Return the file stem of component ``name``: ``ArmRobotPlant`` → ``arm_robot_plant``.

    A word starts at a capital after a lower-case letter, or at the last capital of an
    acronym followed by a lower-case letter; digits stay with the word before them
    (``Switching2DOFController`` → ``switching2dof_controller``, ``PDController`` →
    ``pd_controller``).
    """
    return _ACRONYM_WORD.sub("_", _LOWER_UPPER.sub("_", name)).lower()


def slave_script(name: str) -> str:
    """Return the file name of the pythonfmu slave script of component ``name``."""
    return f"twodof_{snake_name(name)}.py"


def native_source(name: str) -> str:
    """Return the file name of the C file with the model equations of component ``name``."""
    return f"{snake_name(name)}.c"


def interface(name: str) -> Interface:
    """Return the interface table of the built-in component ``name``.

    Raises
    ------
    KeyError
        If ``name`` is not a built-in component (the message lists them).
    """
    if name not in COMPONENTS:
        raise KeyError(f"no built-in component {name!r} (built-in: {', '.join(COMPONENTS)})")
    table = importlib.import_module(f"twodof.models.{COMPONENTS[name]}").INTERFACE
    if not isinstance(table, Interface) or table.name != name:
        raise TypeError(f"twodof.models.{COMPONENTS[name]}.INTERFACE is not {name}'s table")
    return table
