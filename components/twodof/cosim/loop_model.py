"""The data model of a co-simulation: components, connections, the loop and its timing.

A :class:`Loop` says what runs; :class:`twodof.cosim.checks.CheckedLoop` checks it against
its FMUs and :class:`twodof.cosim.master.Master` runs it (see that module for the timing
contract).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twodof.cosim.signals import Source
from twodof.errors import ConfigError

__all__ = ["LIMIT_CHECK_TICKS", "ORDERS", "ROLES", "Component", "Connection", "DesignSpec",
           "Divergence", "FMUReference", "Loop"]

ROLES = ("controller", "plant", "other")
ORDERS = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class FMUReference:
    """An FMU a scenario names but that is not located yet: a resolve step makes it a file.

    Loading a scenario only reads it (:func:`twodof.scenario.loading.load_scenario`);
    :func:`twodof.scenario.resolve.resolve_scenario` then finds, builds or fetches the file. A
    master refuses a component whose ``fmu`` is still a reference.

    Parameters
    ----------
    name : str
        As the scenario writes it: a built-in FMU name (``QubeServo2``) or
        ``thirdparty:NAME``.
    backend : str
        Implementation of a built-in FMU (``native`` or ``python``).
    fmu_dir : Path
        The FMU directory it is looked up in, built into or fetched into.
    fmi : {2, 3}
        The FMI version of a built-in FMU (a third-party FMU runs as its model
        description says).
    """

    name: str
    backend: str
    fmu_dir: Path
    fmi: int = 2

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class DesignSpec:
    """A named parameter design not computed yet: a resolve step applies it.

    Parameters
    ----------
    name : str
        The design (:func:`twodof.design.named_designs.design_names`).
    options : mapping
        Its keyword options, as the scenario gives them.
    key : str
        Where it was declared (``fmus.controller.design``), for error messages.
    """

    name: str
    options: Mapping[str, Any] = field(default_factory=dict)
    key: str = ""


@dataclass(frozen=True)
class Component:
    """One FMU instance in a loop.

    Parameters
    ----------
    name : str
        Instance name, used as the prefix of its signals (``plant.theta``).
    fmu : Path or FMUReference
        The ``.fmu`` file, or (a loaded, not yet resolved scenario) the FMU it names.
    role : str
        ``controller``, ``plant`` or ``other``; fixes the Gauss–Seidel order.
    period : float or None
        Communication period [s], an integer multiple of the base step; ``None`` = base step.
    parameters : mapping
        Parameter and start values by variable name (or port name), applied in
        initialization mode.
    key : str
        Where the component was declared (e.g. ``fmus.plant``), for error messages.
    ports : mapping of str to str
        Port name → the FMU's variable name, for FMUs whose names differ from the loop's
        (``{"theta": "y"}`` lets connections say ``plant.theta`` for the FMU's ``y``; an
        output's column is named by its port).
    design : DesignSpec or None
        A design whose values are still to be computed and put under ``parameters``
        (which win where both set a variable); ``None`` once resolved, or without one.
    """

    name: str
    fmu: Path | FMUReference
    role: str = "plant"
    period: float | None = None
    parameters: Mapping[str, Any] = field(default_factory=dict)
    key: str = ""
    ports: Mapping[str, str] = field(default_factory=dict)
    design: DesignSpec | None = None

    @property
    def resolved(self) -> bool:
        """Whether the component is ready to run: an FMU file, and no design pending."""
        return not isinstance(self.fmu, FMUReference) and self.design is None

    @property
    def file(self) -> Path:
        """The FMU file of a resolved component (ConfigError naming the key if unresolved)."""
        if isinstance(self.fmu, FMUReference):
            raise ConfigError(f"FMU {self.fmu.name!r} is not located yet: resolve the "
                              f"scenario first (twodof.scenario.resolve.resolve_scenario)",
                              key=f"{self.key or self.name}.fmu", value=self.fmu.name)
        return Path(self.fmu)


@dataclass(frozen=True)
class Connection:
    """A signal from ``source`` (a source name or ``component.output``) to ``target``.

    The target receives ``scale · source + offset``. ``scale = None`` means 1 *and* that no
    conversion was stated: then the two ends' declared units must agree. Giving ``scale``
    (even 1.0) or ``offset`` states the conversion and accepts differing units. ``key``
    says where it was declared (e.g. ``connections[2]``), for error messages.
    """

    source: str
    target: str
    key: str = ""
    scale: float | None = None
    offset: float = 0.0

    @property
    def factor(self) -> float:
        """The scale applied (1 when none was given)."""
        return 1.0 if self.scale is None else float(self.scale)


@dataclass(frozen=True)
class Loop:
    """A complete co-simulation: FMUs, sources, connections and timing.

    Parameters
    ----------
    components : sequence of Component
        The FMU instances.
    connections : sequence of Connection
        Signal connections; every FMU input is driven at most once.
    step : float
        Base step ``h`` [s].
    stop_time : float
        End time [s].
    sources : mapping of str to Source
        Time signals by name.
    start_time : float
        Start time ``t_0`` [s].
    order : str or sequence of str
        ``gauss-seidel`` (components in role order: controllers, plants, others),
        ``jacobi``, or the component names in the order to step them (Gauss–Seidel in that
        order; every component once).
    record : sequence of str
        Extra variables (``component.variable``) to record besides sources and outputs.
    limits : mapping of str to float
        Divergence bounds: recorded signal → largest allowed magnitude. The run stops at the
        first communication point where a bounded signal exceeds its bound or is not
        finite; :attr:`Master.divergence` then says where (checked every
        :data:`LIMIT_CHECK_TICKS` ticks and at the end, so at most that many extra ticks run).
    engine : str
        Who steps the ticks: ``auto``, ``compiled`` or ``python`` (see
        :class:`~twodof.cosim.master.Master`).
    key_prefix : str
        Prefix of the keys that errors about the timing, limits and engine name
        (``simulation.`` for a loop from a scenario, so they read ``simulation.stop_time``).
    """

    components: Sequence[Component]
    connections: Sequence[Connection]
    step: float
    stop_time: float
    sources: Mapping[str, Source] = field(default_factory=dict)
    start_time: float = 0.0
    order: str | Sequence[str] = "gauss-seidel"
    record: Sequence[str] = ()
    limits: Mapping[str, float] = field(default_factory=dict)
    engine: str = "auto"
    key_prefix: str = ""


#: How often [ticks] the master checks the divergence bounds of :attr:`Loop.limits`.
LIMIT_CHECK_TICKS = 256


@dataclass(frozen=True)
class Divergence:
    """Where a run left its bounds: the signal, its bound, the time [s] and the value."""

    signal: str
    limit: float
    time: float
    value: float

    def __str__(self) -> str:
        return (f"diverged: |{self.signal}| = {self.value:.6g} exceeds {self.limit:g} "
                f"at t = {self.time:.6g} s")
