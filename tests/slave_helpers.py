"""Stepping slave classes in-process, without building an FMU (shared by the test files)."""

from __future__ import annotations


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
