"""What each recorded signal and each metric is: its unit, its description, its axis label.

Signals take their unit and description from the FMUs' model descriptions (a source from
the input it drives, when the connection converts nothing). Metrics declare their unit
here, in terms of the signals they are computed from: ``peak_error`` is in the unit of the
case's output, ``iae`` in that unit times seconds, ``gain[i]`` in output per reference.
Units are written as the FMUs write them (``rad``, ``rad/s``, ``V``, ``N.m``); a
dimensionless quantity is ``1``; ``None`` means nobody declared one.
"""

from __future__ import annotations

import re
import textwrap
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Quantity", "metric_unit", "signal_quantities"]

_GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "epsilon": "ε",
          "zeta": "ζ", "theta": "θ", "lambda": "λ", "mu": "μ", "rho": "ρ", "sigma": "σ",
          "tau": "τ", "phi": "φ", "psi": "ψ", "omega": "ω"}


@dataclass(frozen=True)
class Quantity:
    """A recorded signal as a physical quantity.

    Attributes
    ----------
    name : str
        Column name (``plant.theta``, a source name, ``time``).
    unit : str or None
        Unit as declared (``rad``); None if undeclared.
    description : str
        What it is, from the model description (may be empty).
    """

    name: str
    unit: str | None
    description: str = ""

    @property
    def symbol(self) -> str:
        """Short symbol from the variable name: ``plant.theta`` → ``θ``, ``v_m`` → ``v_m``."""
        var = self.name.rpartition(".")[2]
        head, sep, rest = var.partition("_")
        return _GREEK.get(head.lower(), head) + sep + rest

    @property
    def unit_text(self) -> str:
        """``[unit]``, ``[-]`` for dimensionless, empty when undeclared."""
        if self.unit is None or self.unit == "":
            return ""
        return "[-]" if self.unit == "1" else f"[{self.unit}]"

    def label(self, width: int = 24) -> str:
        """Axis label: the description's first clause, wrapped, then symbol and unit.

        Parameters
        ----------
        width : int
            Characters per line of the description part.
        """
        clause = re.split(r"[;:(,]| measured | applied | actually ", self.description)[0]
        lines = textwrap.wrap(clause.strip(), width)[:2]
        return "\n".join([*lines, f"{self.symbol} {self.unit_text}".strip()])


def signal_quantities(master: Any) -> dict[str, Quantity]:
    """Describe the recorded columns of a checked loop as quantities, in record order.

    Parameters
    ----------
    master : twodof.cosim.master.Master
        A master whose loop has been checked (its FMU descriptions are read).

    Returns
    -------
    dict of str to Quantity
        ``time`` first, then one entry per column of ``master.record_columns``.
    """
    variables = {}
    for comp, desc in master.descriptions.items():
        for v in desc.model_description.modelVariables:
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            variables[(comp, v.name)] = (unit, v.description or "")
    quantities = {"time": Quantity("time", "s", "simulation time")}
    sources = master.loop.sources
    for name in master.record_columns:
        if name in sources:
            quantities[name] = _source_quantity(master, name, variables)
            continue
        comp, _, var = name.partition(".")
        unit, description = variables.get((comp, master.real_name(comp, var)), (None, ""))
        quantities[name] = Quantity(name, unit, description)
    return quantities


def _source_quantity(master: Any, name: str,
                     variables: Mapping[tuple[str, str], tuple[str | None, str]]) -> Quantity:
    """Give a source the unit of the inputs it drives unchanged (none if they differ)."""
    units, described = set(), []
    for conn in master.loop.connections:
        if conn.source != name:
            continue
        comp, _, var = conn.target.partition(".")
        unit, description = variables.get((comp, master.real_name(comp, var)), (None, ""))
        units.add(unit if conn.scale is None and conn.offset == 0.0 else None)
        described.append(description or conn.target)
    unit = units.pop() if len(units) == 1 else None
    kind = type(master.loop.sources[name]).__name__.lower()
    text = f"{kind} source: {described[0]}" if described else f"{kind} source"
    return Quantity(name, unit, text)


#: Unit of each metric by name (the longest matching prefix wins: ``gain_margin_rho0`` is a
#: ``gain_margin``, ``gain[3]`` a ``gain``). ``{output}``, ``{reference}``, ``{effort}``
#: stand for the units of the case's metric signals.
METRIC_UNITS: dict[str, str] = {
    # step and tracking metrics (twodof.results.metrics)
    "settling_time": "s", "rise_time": "s", "overshoot": "1",
    "peak_error": "{output}", "rms_error": "{output}", "final_error": "{output}",
    "max_abs_error": "{output}", "overall_max_abs_error": "{output}",
    "iae": "{output}.s", "peak_effort": "{effort}", "overall_peak_effort": "{effort}",
    # frequency-response metrics
    "frequency": "rad/s", "gain": "{output}/{reference}", "phase_deg": "deg",
    "gain_computed": "{output}/{reference}", "gain_sampled": "{output}/{reference}",
    # run status
    "diverged_at": "s",
    # loop analyses (twodof.analysis): margins and frequencies
    "gain_margin": "1", "phase_margin_deg": "deg", "stability_margin": "1",
    "crossover_frequency": "rad/s", "bandwidth": "rad/s",
    "gamma_opt": "1", "gamma": "1", "cost_K_inf": "1", "hinf_Wu_Omega": "1",
    "w_peak_Wu_Omega": "rad/s", "omega_bound_eq20": "rad/s", "omega_psi_max": "rad/s",
    "omega_R": "rad/s", "epsilon_at_155.8": "1", "max_pole_real": "1/s",
}


def _base_name(metric: str) -> str | None:
    best = None
    for base in METRIC_UNITS:
        matches = metric == base or (metric.startswith(base) and metric[len(base)] in "_[.")
        if matches and (best is None or len(base) > len(best)):
            best = base
    return best


def metric_unit(metric: str, signals: Mapping[str, str | None]) -> str | None:
    """Return the unit of a metric of a case.

    Parameters
    ----------
    metric : str
        The metric's name without the case (``settling_time``, ``gain[2]``,
        ``phase_margin_deg_rho0``).
    signals : mapping
        Units of the case's ``output``, ``reference`` and ``effort`` signals.

    Returns
    -------
    str or None
        The unit; a ratio of equal units is ``1``; None if the metric declares none or a
        signal it depends on has no unit.
    """
    base = _base_name(metric)
    if base is None:
        return None
    template = METRIC_UNITS[base]
    if template == "{output}/{reference}":
        out, ref = signals.get("output"), signals.get("reference")
        if out is None or ref is None:
            return None
        return "1" if out == ref else f"({out})/({ref})"
    needed = re.findall(r"\{(\w+)\}", template)
    if any(signals.get(name) is None for name in needed):
        return None
    return template.format(**{name: signals[name] for name in needed})
