"""Helpers shared by the test files: slaves stepped in-process, doctored FMU files."""

from __future__ import annotations

import re
import zipfile
from importlib import import_module
from pathlib import Path
from typing import Any

from twodof.models.components import slave_script


def start_slave(cls: type | str, instance_name: str = "inst", **values: float) -> Any:
    """Instantiate a slave in-process, set ``values`` and enter initialization mode.

    ``cls`` is a slave class or a built-in component's name (its pythonfmu slave class);
    ``values`` are set as Integer when ``int``, else as Real.
    """
    if isinstance(cls, str):
        module = import_module(f"twodof.fmu.slaves.{Path(slave_script(cls)).stem}")
        cls = getattr(module, cls)
    slave = cls(instance_name=instance_name, resources=".")
    for name, value in values.items():
        var = slave._by_name[name]
        setter = slave.set_integer if isinstance(value, int) else slave.set_real
        setter([var.vr], [value])
    slave.enter_initialization_mode()
    return slave


def make_slave(cls: type | str, **values: float) -> Any:
    """Instantiate ``cls``, set ``values`` (int → Integer, else Real) and initialize it."""
    slave = start_slave(cls, "test", **values)
    slave.exit_initialization_mode()
    return slave


def get_reals(slave: object, *names: str) -> list[float]:
    """Read Real variables by name."""
    return slave.get_real([slave._by_name[n].vr for n in names])


def set_reals(slave: object, **values: float) -> None:
    """Set Real variables by name."""
    slave.set_real([slave._by_name[n].vr for n in values], list(values.values()))


def write_model_exchange_only(source: Path, target: Path) -> Path:
    """Copy the FMU ``source`` to ``target`` without its ``CoSimulation`` element."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<CoSimulation[^>]*?(/>|>.*?</CoSimulation>)", b"", data,
                              flags=re.DOTALL)
            dst.writestr(item, data)
    return target
