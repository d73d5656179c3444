"""Every check of a :class:`~twodof.cosim.loop_model.Loop` before anything runs.

:class:`CheckedLoop` reads the FMUs' model descriptions and checks files, variable names
(with "did you mean"), causalities, types, units and conversions, periods, parameter values,
divergence bounds, the engine and the size of the record. Errors are :class:`ConfigError`
naming the key and value, or :class:`FMULoadError` for an unusable FMU file. A loop from a
scenario reports its keys as the scenario spells them (``simulation.stop_time``), through
:attr:`Loop.key_prefix`. The master (:mod:`twodof.cosim.master`) runs a checked loop.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from twodof.cosim.extraction import resolve_fmu_path
from twodof.cosim.fmu import FMUDescription, flat_values
from twodof.cosim.loop_model import ORDERS, ROLES, Component, Connection, FMUReference, Loop
from twodof.cosim.pool import InstancePool
from twodof.cosim.unit_conversion import UnitDimensionError, convert_units
from twodof.errors import ConfigError, FMULoadError, did_you_mean

__all__ = ["CheckedLoop", "available_memory"]

_PERIOD_RTOL = 1e-9
_log = logging.getLogger("twodof")
#: ports already reported as having no unit in this process (a sweep checks a loop per run)
_WARNED_UNITLESS: set[tuple[str, str]] = set()
#: inputs already reported as unconnected in this process, by FMU file and port
_WARNED_UNCONNECTED: set[tuple[str, str]] = set()


def available_memory() -> int | None:
    """Memory available to a new allocation [bytes] (Linux ``MemAvailable``), or None."""
    try:
        with Path("/proc/meminfo").open(encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def _size(n: int) -> str:
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if value < 1024 or unit == "PiB":
            return f"{value:.3g} {unit}"
        value /= 1024
    raise AssertionError("unreachable")


#: Most ticks a run may have: beyond 2**53 consecutive tick counts are no longer exact
#: doubles (and such a run would take centuries).
MAX_TICKS = 2**53
#: fmi2Integer is a 32-bit int
_INT32 = (-(2**31), 2**31 - 1)


def _finite(value: Any) -> bool:
    """Whether a number is finite as a double (a 400-digit integer is not)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _positive(value: Any, key: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not _finite(value) \
            or value <= 0:
        raise ConfigError(f"{what} must be a finite number > 0", key=key, value=_short(value))
    return float(value)


def _short(value: Any) -> Any:
    """Show a value in a message: a huge integer by its size, not its digits."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**20:
        return f"<an integer of {len(str(abs(value)))} digits>"
    return value


def _pending(comp: Component) -> str:
    """Say what a component still waits for: its FMU located, its design applied."""
    pending = []
    if isinstance(comp.fmu, FMUReference):
        pending.append(f"FMU {comp.fmu.name!r} not located")
    if comp.design is not None:
        pending.append(f"design {comp.design.name!r} not applied")
    return ", ".join(pending)


def _find_cycle(edges: dict[str, list[str]]) -> list[str] | None:
    """Return one cycle of the directed graph ``edges`` (iterative DFS), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in list(edges):
        if state.get(start):
            continue
        path: list[str] = []
        stack: list[tuple[str, int]] = [(start, 0)]
        while stack:
            node, i = stack.pop()
            if i == 0:
                state[node] = 1
                path.append(node)
            successors = edges.get(node, [])
            if i < len(successors):
                stack.append((node, i + 1))
                nxt = successors[i]
                if state.get(nxt) == 1:
                    return path[path.index(nxt):]
                if not state.get(nxt):
                    stack.append((nxt, 0))
            else:
                state[node] = 2
                path.pop()
    return None


class CheckedLoop:
    """A :class:`Loop` checked against its FMUs (every check in the constructor).

    Parameters
    ----------
    loop : Loop
        What to check.
    pool : InstancePool, optional
        Where FMU descriptions are read from (read once per file), if a sweep shares one.
    engine : str, optional
        Who will step the ticks (default: :attr:`Loop.engine`), checked here.
    described : mapping of str to FMUDescription, optional
        For a check without the FMUs (``twodof check`` offline): the descriptions of the
        components whose FMU is still a :class:`~twodof.cosim.loop_model.FMUReference`, by
        component name; designs not yet applied are let through (their values are not
        checked), and ``engine = "compiled"`` is not built to see that it loads. Without
        it every component must be resolved, as a run needs.

    Attributes
    ----------
    descriptions : dict of str to FMUDescription
        Each component's FMU.
    strides : dict of str to int
        Each component's period in base steps.
    n_ticks : int
        Base steps from start to stop.
    record_columns : list of str
        The recorded signals, in record order.
    """

    def __init__(self, loop: Loop, pool: InstancePool | None = None,
                 engine: str | None = None,
                 described: Mapping[str, FMUDescription] | None = None):
        self.loop = loop
        self.pool = pool
        self._described = described
        self.engine = self._check_engine(loop.engine if engine is None else engine)
        k = loop.key_prefix
        self.step = _positive(loop.step, f"{k}step", "base step")
        if isinstance(loop.start_time, bool) or not (
                isinstance(loop.start_time, int | float) and _finite(loop.start_time)):
            raise ConfigError("start time must be a finite number", key=f"{k}start_time",
                              value=_short(loop.start_time))
        stop = _positive(loop.stop_time, f"{k}stop_time", "stop time") if loop.start_time == 0 \
            else loop.stop_time
        if loop.start_time != 0 and not _finite(stop):
            raise ConfigError("stop time must be a finite number", key=f"{k}stop_time",
                              value=_short(stop))
        if stop <= loop.start_time:
            raise ConfigError(f"stop time must be after the start time "
                              f"({loop.start_time:g} s)", key=f"{k}stop_time", value=stop)
        duration = _positive(stop - loop.start_time, f"{k}stop_time",
                             "stop time - start time")
        ticks = duration / self.step
        if not ticks <= MAX_TICKS:  # also inf
            raise ConfigError(f"(stop time - start time) / step = {ticks:.3g} ticks, more "
                              f"than the {MAX_TICKS:.3g} a run can count exactly: use a larger "
                              f"step or a shorter run", key=f"{k}stop_time", value=loop.stop_time)
        self.n_ticks = round(ticks)
        if abs(self.n_ticks * self.step - duration) > _PERIOD_RTOL * duration:
            raise ConfigError(f"stop time is not a whole number of base steps "
                              f"({self.step:g} s)", key=f"{k}stop_time", value=loop.stop_time)
        if isinstance(loop.order, str) and loop.order not in ORDERS:
            raise ConfigError(f"unknown order (allowed: {', '.join(ORDERS)}, or a list of the "
                              f"component names){did_you_mean(str(loop.order), ORDERS)}",
                              key=f"{k}order", value=loop.order)
        self._ports: dict[str, dict[str, str]] = {}
        self._port_of: dict[str, dict[str, str]] = {}
        self.descriptions: dict[str, FMUDescription] = {}
        self.strides: dict[str, int] = {}
        self._check_components()
        self._check_order()
        self._inputs_driven: dict[str, str] = {}
        self._unitless: list[str] = []
        #: the loop's connections with the unit conversions applied (what the engines run)
        self.connections: list[Connection] = [
            self._check_connection(conn, conn.key or f"connections[{i}]")
            for i, conn in enumerate(loop.connections)]
        self._check_algebraic_loops()
        self.record_columns = self._record_columns()
        self.limit_columns = self._check_limits()
        # warnings last: a loop that fails a check gets its one error line and nothing else
        self._warn_unitless()
        self._warn_unconnected()

    def _check_order(self) -> None:
        """Check that an explicit order names every component exactly once."""
        order = self.loop.order
        if isinstance(order, str):
            return
        key = f"{self.loop.key_prefix}order"
        names = [c.name for c in self.loop.components]
        if not isinstance(order, list | tuple) or not all(isinstance(n, str) for n in order):
            raise ConfigError("must be gauss-seidel, jacobi or a list of component names",
                              key=key, value=order)
        for name in order:
            if name not in names:
                raise ConfigError(f"no component {name!r} (components: {', '.join(names)})"
                                  f"{did_you_mean(name, names)}", key=key, value=list(order))
        twice = sorted({n for n in order if list(order).count(n) > 1})
        missing = [n for n in names if n not in order]
        if twice or missing:
            what = (f"names {', '.join(twice)} twice" if twice
                    else f"leaves out {', '.join(missing)}")
            raise ConfigError(f"an explicit order lists every component once; this one {what}",
                              key=key, value=list(order))

    def _check_engine(self, engine: str) -> str:
        from twodof.cosim.kernel import ENGINES, KernelUnavailableError, load_kernel

        if engine not in ENGINES:
            raise ConfigError(f"unknown engine (allowed: {', '.join(ENGINES)})"
                              f"{did_you_mean(str(engine), ENGINES)}",
                              key=f"{self.loop.key_prefix}engine", value=engine)
        if engine == "compiled" and self._described is None:  # offline: compile nothing
            try:
                load_kernel()
            except KernelUnavailableError as exc:
                raise ConfigError(f"the compiled loop is unavailable: {exc}",
                                  key=f"{self.loop.key_prefix}engine", value=engine) from None
        return engine

    def _check_components(self) -> None:
        by_path: dict[Path, FMUDescription] = {}
        for comp in self.loop.components:
            key = comp.key or f"components.{comp.name}"
            if not comp.name or "." in comp.name:
                raise ConfigError("component names must be non-empty and contain no '.'",
                                  key=key, value=comp.name)
            if comp.name in self.descriptions or comp.name in self.loop.sources:
                raise ConfigError("name is used twice (components and sources share names)",
                                  key=key, value=comp.name)
            if not isinstance(comp.role, str) or comp.role not in ROLES:
                raise ConfigError(f"unknown role (allowed: {', '.join(ROLES)})"
                                  f"{did_you_mean(str(comp.role), ROLES)}", key=f"{key}.role",
                                  value=comp.role)
            desc = self._description(comp, key, by_path)
            self.descriptions[comp.name] = desc
            period = self.step if comp.period is None else _positive(
                comp.period, f"{key}.period", "period")
            stride = round(period / self.step)
            if stride < 1 or abs(stride * self.step - period) > _PERIOD_RTOL * period:
                raise ConfigError(f"period is not an integer multiple of the base step "
                                  f"{self.step:g} s", key=f"{key}.period", value=comp.period)
            self.strides[comp.name] = stride
            self._check_ports(comp, desc, key)
            for name, value in comp.parameters.items():
                self._check_value(comp, desc, name, value, f"{key}.parameters.{name}")

    def _description(self, comp: Component, key: str,
                     by_path: dict[Path, FMUDescription]) -> FMUDescription:
        """Read the component's FMU description (once per file), refusing an unresolved one."""
        fmu, described = comp.fmu, self._described
        if isinstance(fmu, FMUReference) and described is not None and comp.name in described:
            return described[comp.name]
        if isinstance(fmu, FMUReference) or (comp.design is not None and described is None):
            raise ConfigError(f"not resolved ({_pending(comp)}): resolve the scenario before "
                              f"running it (twodof.scenario.resolve.resolve_scenario)", key=key)
        try:
            path = resolve_fmu_path(fmu)  # a symlink loop is refused here
        except FMULoadError as exc:
            raise ConfigError(str(exc), key=f"{key}.fmu", value=str(fmu)) from None
        if path not in by_path:
            try:
                by_path[path] = (self.pool.description(path) if self.pool is not None
                                 else FMUDescription(path))
            except FMULoadError as exc:
                raise ConfigError(str(exc), key=f"{key}.fmu", value=str(fmu)) from None
        return by_path[path]

    def _check_ports(self, comp: Component, desc: FMUDescription, key: str) -> None:
        ports = dict(comp.ports)
        for port, real in ports.items():
            where = f"{key}.ports.{port}"
            if not isinstance(real, str) or real not in desc.variables:
                raise ConfigError(f"FMU {comp.name!r} ({desc.path.name}) has no variable "
                                  f"{real!r}{did_you_mean(str(real), list(desc.variables))}",
                                  key=where, value=real)
            if port in desc.variables and port != real:
                raise ConfigError(f"port name {port!r} is also a variable of FMU "
                                  f"{comp.name!r}: ambiguous", key=where, value=real)
        if len(set(ports.values())) != len(ports):
            raise ConfigError("two ports name the same variable", key=f"{key}.ports",
                              value=ports)
        self._ports[comp.name] = ports
        self._port_of[comp.name] = {real: port for port, real in ports.items()}

    def parameter_values(self, name: str) -> dict[str, Any]:
        """Return the values component ``name`` runs with, by the FMU's variable names.

        The FMU's parameter start values, with the loop's parameters and start values over
        them (port names resolved).
        """
        values: dict[str, Any] = {}
        variables = self.descriptions[name].variables
        for var in variables.values():
            if var.causality == "parameter" and var.start is not None and not var.shape:
                values[var.name] = (float(var.start) if var.type == "Real" else
                                    int(var.start) if var.type == "Integer" else var.start)
        component = next(c for c in self.loop.components if c.name == name)
        for key, value in component.parameters.items():
            real = self.real_name(name, key)
            given = variables.get(real)
            if given is not None and given.shape:  # an FMI 3.0 array's value: by its elements
                elements = [v.name for v in variables.values() if v.array == real]
                values.update(zip(elements, flat_values(value), strict=True))
            else:
                values[real] = value
        return values

    def check_parameter(self, component: str, name: str, value: Any, key: str) -> None:
        """Check a value for parameter or input ``name`` of ``component`` as the loop's own.

        Raises
        ------
        ConfigError
            As for a value in the loop: unknown name, wrong causality or type, NaN, out of
            the 32-bit or the declared range (``key`` names where it came from).
        """
        comp = next(c for c in self.loop.components if c.name == component)
        self._check_value(comp, self.descriptions[component], name, value, key)

    def real_name(self, comp: str, var: str) -> str:
        """Return the FMU's own name of ``var`` (a port or a variable name) in ``comp``."""
        return self._ports.get(comp, {}).get(var, var)

    def _variable(self, comp: str, var: str, key: str, value: Any) -> Any:
        desc = self.descriptions[comp]
        real = self.real_name(comp, var)
        if real not in desc.variables:
            names = [*desc.variables, *self._ports.get(comp, {})]
            raise ConfigError(f"FMU {comp!r} ({desc.path.name}) has no variable {var!r}"
                              f"{did_you_mean(var, names)}", key=key, value=value)
        return desc.variables[real]

    def _check_value(self, comp: Component, desc: FMUDescription, name: str, value: Any,
                     key: str) -> None:
        var = self._variable(comp.name, name, key, value)
        if var.causality not in ("parameter", "input"):
            raise ConfigError(f"{name!r} of FMU {comp.name!r} is {var.causality}, not a "
                              f"parameter or input", key=key, value=value)
        if var.shape or var.array is not None:
            self._check_array_value(comp, desc, name, var, value, key)
            if var.shape:
                return
        self._check_scalar(comp, desc, name, var, value, key)

    def _check_array_value(self, comp: Component, desc: FMUDescription, name: str, var: Any,
                           value: Any, key: str) -> None:
        """Check an FMI 3.0 array's value: all of it in a list, never the array and elements."""
        head = var.name if var.shape else var.array
        given = [self.real_name(comp.name, n) for n in comp.parameters]
        if head in given and any(desc.variables[g].array == head for g in given
                                 if g in desc.variables):
            raise ConfigError(f"{head!r} of FMU {comp.name!r} is an FMI 3.0 array: set it "
                              f"whole or by its elements ({head}[1] ...), not both", key=key,
                              value=_short(value))
        if not var.shape:
            return
        values = flat_values(value)
        if not isinstance(value, list | tuple) or len(values) != var.size:
            raise ConfigError(f"{name!r} of FMU {comp.name!r} is an FMI 3.0 array of shape "
                              f"{var.shape}: give {var.size} values (row-major), or set "
                              f"elements {head}[1] ... by name", key=key, value=_short(value))
        for i, item in enumerate(values):
            self._check_scalar(comp, desc, name, var, item, f"{key}[{i}]")

    def _check_scalar(self, comp: Component, desc: FMUDescription, name: str, var: Any,
                      value: Any, key: str) -> None:
        ok = {
            "Real": isinstance(value, int | float) and not isinstance(value, bool),
            "Integer": isinstance(value, int) and not isinstance(value, bool),
            "Enumeration": isinstance(value, int) and not isinstance(value, bool),
            "Boolean": isinstance(value, bool),
            "String": isinstance(value, str),
        }.get(var.type)
        if ok is None:
            raise ConfigError(f"{name!r} of FMU {comp.name!r} is an FMI 3.0 {var.type}; "
                              f"twodof sets Float64, Int32, Boolean, String and Enumeration "
                              f"values", key=key, value=_short(value))
        if not ok:
            raise ConfigError(f"{name!r} of FMU {comp.name!r} is {var.type}; got "
                              f"{type(value).__name__}", key=key, value=_short(value))
        if var.type == "Real" and isinstance(value, float) and math.isnan(value):
            raise ConfigError(f"{name!r} of FMU {comp.name!r} must not be NaN", key=key,
                              value=value)
        if var.type == "Real" and isinstance(value, int) and not _finite(value):
            raise ConfigError(f"{name!r} of FMU {comp.name!r} is too large for a double "
                              f"(beyond 1.8e308)", key=key, value=_short(value))
        if var.type in ("Integer", "Enumeration") and not _INT32[0] <= value <= _INT32[1]:
            raise ConfigError(f"{name!r} of FMU {comp.name!r} is a 32-bit fmi2Integer: "
                              f"{_INT32[0]} ... {_INT32[1]}", key=key, value=_short(value))
        self._check_declared_range(desc, var, value, key)

    @staticmethod
    def _check_declared_range(desc: FMUDescription, var: Any, value: Any, key: str) -> None:
        """Refuse a number outside the variable's declared ``min`` / ``max``."""
        if var.type not in ("Real", "Integer", "Enumeration"):
            return
        lo, hi = var.minimum, var.maximum
        if not lo <= value <= hi:
            raise ConfigError(f"{var.causality} {var.name} = {_short(value)} is outside its "
                              f"range [{lo:g}, {hi:g}] (declared by FMU {desc.path.name})",
                              key=key, value=_short(value))

    def _split(self, ref: str, key: str) -> tuple[str, str]:
        comp, sep, var = ref.partition(".")
        if not sep or comp not in self.descriptions:
            known = [*self.descriptions, *self.loop.sources]
            raise ConfigError(f"no component or source {comp!r} (known: "
                              f"{', '.join(known)}){did_you_mean(comp, known)}", key=key, value=ref)
        return comp, var

    def _check_connection(self, conn: Connection, key: str) -> Connection:
        if conn.source in self.loop.sources:
            source_type = "Real"
        else:
            comp, var = self._split(conn.source, f"{key}.from")
            info = self._variable(comp, var, f"{key}.from", conn.source)
            if info.causality != "output":
                raise ConfigError(f"{conn.source!r} is {info.causality}; a connection must "
                                  f"start at an output or a source", key=f"{key}.from",
                                  value=conn.source)
            source_type = info.type
        comp, var = self._split(conn.target, f"{key}.to")
        info = self._variable(comp, var, f"{key}.to", conn.target)
        if info.causality != "input":
            inputs = [v.name for v in self.descriptions[comp].variables.values()
                      if v.causality == "input"]
            raise ConfigError(f"{conn.target!r} is {info.causality}; a connection must end at "
                              f"an input (inputs of {comp!r}: {', '.join(inputs) or 'none'})",
                              key=f"{key}.to", value=conn.target)
        for ref, described in ((conn.target, info), (conn.source, None if conn.source in
                                                     self.loop.sources else
                                                     self._variable(*self._split(
                                                         conn.source, key), key, conn.source))):
            if described is not None and (described.shape or described.array is not None):
                raise ConfigError(f"{ref!r} is (an element of) an FMI 3.0 array; connections "
                                  f"carry scalar Float64 signals", key=key,
                                  value=f"{conn.source} -> {conn.target}")
        if info.type != "Real" or source_type != "Real":
            raise ConfigError(f"type mismatch: {conn.source!r} is {source_type} and "
                              f"{conn.target!r} is {info.type}; connections carry Real "
                              f"signals", key=key, value=f"{conn.source} -> {conn.target}")
        resolved = self._check_conversion(
            conn, key, None if conn.source in self.loop.sources
            else self._variable(*self._split(conn.source, key), key, conn.source), info)
        if conn.target in self._inputs_driven:
            raise ConfigError(f"input is already driven by {self._inputs_driven[conn.target]!r}",
                              key=f"{key}.to", value=conn.target)
        self._inputs_driven[conn.target] = conn.source
        return resolved

    def _check_limits(self) -> list[tuple[int, float]]:
        """Column index and bound of each divergence limit."""
        checked = []
        for name, bound in self.loop.limits.items():
            key = f"{self.loop.key_prefix}limits.{name}"
            if name not in self.record_columns:
                raise ConfigError(f"not a recorded signal (recorded: "
                                  f"{', '.join(self.record_columns)})"
                                  f"{did_you_mean(name, self.record_columns)}", key=key, value=name)
            checked.append((self.record_columns.index(name),
                            _positive(bound, key, "divergence bound")))
        return checked

    def record_bytes(self) -> int:
        """Memory a run allocates for its results [bytes]: rows × (signals + time + sources)."""
        rows = self.n_ticks + 1
        return rows * (len(self.record_columns) + 1 + len(self.loop.sources)) * 8

    def check_record_fits(self) -> None:
        """Refuse a run that keeps its rows (``Master.run()``) if they exceed the memory.

        Raises
        ------
        ConfigError
            One line: what the record needs, what is available, and what to change.
        """
        available = available_memory()
        need = self.record_bytes()
        if available is not None and need > available:
            raise ConfigError(
                f"the results ({self.n_ticks + 1} rows x {len(self.record_columns)} "
                f"signals) need {_size(need)} of memory, {_size(available)} is available: "
                f"shorten the run, record fewer signals, use a larger base step, or write "
                f"the results to a directory (twodof run --out), which streams them",
                key=f"{self.loop.key_prefix}stop_time", value=self.loop.stop_time)

    def _check_conversion(self, conn: Connection, key: str, source: Any,
                          target: Any) -> Connection:
        """Check a connection's conversion against the units; return it with the one applied.

        Between ports of two different units of one dimension, the scale and offset come
        from the FMUs' ``UnitDefinitions`` (deg → rad: π/180); a stated ``scale`` must agree
        with them, a stated (non-zero) ``offset`` replaces the units' own offset (a datum
        shift in the target's unit). Between different dimensions, or units an FMU does not
        define, the conversion must be stated. Between equal units a stated scale is a gain.
        A port without a unit is noted for one warning line (:meth:`_warn_unitless`).
        """
        for name in ("scale", "offset"):
            value = getattr(conn, name)
            if value is not None and (isinstance(value, bool) or not isinstance(
                    value, int | float) or not math.isfinite(value)):
                raise ConfigError("must be a finite number", key=f"{key}.{name}", value=value)
        if source is None:  # a time source: no unit
            return conn
        missing = [end for end, info in ((conn.source, source), (conn.target, target))
                   if not info.unit]
        if missing:
            self._unitless += [m for m in missing if m not in self._unitless]
            return conn
        if source.unit == target.unit:
            return conn
        stated = conn.scale is not None or conn.offset != 0.0
        source_comp, target_comp = conn.source.partition(".")[0], conn.target.partition(".")[0]
        source_def = self.descriptions[source_comp].units.get(source.unit)
        target_def = self.descriptions[target_comp].units.get(target.unit)
        where = f"{conn.source!r} is in {source.unit!r} and {conn.target!r} in {target.unit!r}"
        try:
            derived = convert_units(source_def, target_def)
        except UnitDimensionError as exc:
            if stated:  # an explicit conversion between dimensions (V of a controller = N)
                return conn
            raise ConfigError(f"unit mismatch: {where}, different dimensions ({exc}); state "
                              f"the conversion with scale (and offset)", key=key,
                              value=f"{conn.source} -> {conn.target}") from None
        if derived is None:
            if stated:
                return conn
            undefined = [u for u, d in ((source.unit, source_def), (target.unit, target_def))
                         if d is None]
            raise ConfigError(f"unit mismatch: {where}; the FMUs do not define "
                              f"{', '.join(map(repr, undefined))}, so state the conversion "
                              f"with scale (and offset)", key=key,
                              value=f"{conn.source} -> {conn.target}")
        scale, offset = derived
        if conn.scale is not None and not math.isclose(conn.scale, scale, rel_tol=1e-9):
            raise ConfigError(f"scale = {conn.scale!r} contradicts the units: {where}, which "
                              f"their unitDefinitions convert with scale {scale:.10g}; leave "
                              f"scale out (it is applied) or state {scale:.10g}",
                              key=f"{key}.scale", value=conn.scale)
        return dataclasses.replace(conn, scale=scale,
                                   offset=conn.offset if conn.offset != 0.0 else offset)

    def _warn_unconnected(self) -> None:
        """One warning line listing inputs no connection drives and no parameter sets."""
        unset = []
        for comp in self.loop.components:
            desc = self.descriptions[comp.name]
            given = {self.real_name(comp.name, n) for n in comp.parameters}
            port_of = self._port_of.get(comp.name, {})
            for var in desc.variables.values():
                shown = f"{comp.name}.{port_of.get(var.name, var.name)}"
                if (var.causality == "input" and shown not in self._inputs_driven
                        and f"{comp.name}.{var.name}" not in self._inputs_driven
                        and var.name not in given):
                    unset.append((str(desc.path), shown, var.start))
        fresh = [u for u in unset if u[:2] not in _WARNED_UNCONNECTED]
        if fresh:
            _WARNED_UNCONNECTED.update(u[:2] for u in fresh)
            _log.warning("inputs not connected, left at their start values: %s (connect "
                         "them or set them in parameters)",
                         ", ".join(f"{name} = {start}" for _, name, start in fresh))

    def _check_algebraic_loops(self) -> None:
        """Refuse a cycle of connections through outputs that declare direct feedthrough.

        An FMU's ``ModelStructure`` says which inputs each output depends on directly. A
        cycle of connections in which every FMU passes its input straight to its output is
        an algebraic loop: a co-simulation master without iteration breaks it with a
        communication step of delay, silently changing the loop. None of our FMUs has
        feedthrough; an output without the ``dependencies`` attribute (unknown) is taken
        as having none.
        """
        edges: dict[str, list[str]] = {}
        for conn in self.connections:
            if conn.source not in self.loop.sources:
                edges.setdefault(self._real_ref(conn.source), []).append(
                    self._real_ref(conn.target))
        for comp in self.loop.components:
            md = self.descriptions[comp.name].model_description
            for unknown in md.outputs:
                for dep in unknown.dependencies or ():
                    if dep.causality == "input":
                        edges.setdefault(f"{comp.name}.{dep.name}", []).append(
                            f"{comp.name}.{unknown.variable.name}")
        cycle = _find_cycle(edges)
        if cycle:
            raise ConfigError(f"algebraic loop: {' -> '.join([*cycle, cycle[0]])} (the FMUs "
                              f"declare direct feedthrough on it; co-simulation would add a "
                              f"step of delay silently): break the loop or use an FMU "
                              f"without feedthrough there", key=f"{self.loop.key_prefix}"
                              f"connections")

    def _real_ref(self, ref: str) -> str:
        comp, _, var = ref.partition(".")
        return f"{comp}.{self.real_name(comp, var)}"

    def _warn_unitless(self) -> None:
        """One warning line listing the connected ports that declare no unit (once each)."""
        keyed = {p: (str(self.descriptions[p.partition(".")[0]].path), p)
                 for p in self._unitless}
        fresh = [p for p in self._unitless if keyed[p] not in _WARNED_UNITLESS]
        if fresh:
            _WARNED_UNITLESS.update(keyed[p] for p in fresh)
            _log.warning("connected ports without a unit (no unit check or conversion): %s",
                         ", ".join(fresh))

    def _record_columns(self) -> list[str]:
        """List the recorded columns: sources, then per component its outputs and extras.

        Each component's columns are contiguous, so one ``fmi2GetReal`` per step reads them
        straight into the shared value array.
        """
        extras: dict[str, list[str]] = {c.name: [] for c in self.loop.components}
        for i, ref in enumerate(self.loop.record):
            comp, var = self._split(ref, f"record[{i}]")
            info = self._variable(comp, var, f"record[{i}]", ref)
            if info.type != "Real" or info.shape or info.array is not None:
                raise ConfigError("only scalar Real (Float64) variables can be recorded",
                                  key=f"record[{i}]", value=ref)
            if info.causality != "output" and ref not in extras[comp]:
                extras[comp].append(ref)
        columns = list(self.loop.sources)
        for component in self.loop.components:
            desc = self.descriptions[component.name]
            port_of = self._port_of.get(component.name, {})
            columns += [f"{component.name}.{port_of.get(v.name, v.name)}"
                        for v in desc.variables.values()
                        if v.causality == "output" and v.type == "Real" and not v.shape
                        and v.array is None]
            columns += extras[component.name]
        return columns

