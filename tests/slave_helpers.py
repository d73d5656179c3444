"""Helpers shared by the test files: slaves stepped in-process, doctored FMU files."""

from __future__ import annotations

import re
import zipfile
from pathlib import Path


def make_slave(cls: type, **values: float) -> object:
    """Instantiate ``cls``, set ``values`` (int → Integer, else Real) and initialize it."""
    slave = cls(instance_name="test", resources=".")
    for name, value in values.items():
        var = slave._by_name[name]
        setter = slave.set_integer if isinstance(value, int) else slave.set_real
        setter([var.vr], [value])
    slave.enter_initialization_mode()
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
