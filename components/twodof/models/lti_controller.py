r"""A sampled linear time-invariant system with saturation, dead zone, quantization and anti-windup.

The model of every FMU ``twodof export`` writes (:mod:`twodof.app.export`). Its system is
discrete, at the period ``T`` of the FMU,

.. math::  v_k = C x_k + D w_k, \qquad y_k = \mathrm{sat}(v_k), \qquad
           x_{k+1} = A x_k + B w_k \; [+\ \text{anti-windup}],

with ``n`` states, ``m`` inputs and ``p`` outputs. At each sample, in this order:

1. each input ``u_j`` is clipped to ``[<u_j>_min, <u_j>_max]`` (the FMU's shared layer,
   as for every actuating input) and a dead zone of half-width ``<u_j>_dead_zone`` is
   removed (:func:`twodof.models.saturation.dead_zone`): ``w_j``;
2. ``v = C x + D w``; each output is clipped, ``y_i = sat(v_i, <y_i>_min, <y_i>_max)``;
3. ``x⁺ = A x + B w``, then the anti-windup the FMU was exported with:

   * ``back-calculation``: ``x⁺ += L (y − v)``, ``L`` the ``n × p`` tracking matrix (zero
     in the linear range, so the system is then exactly the linear one);
   * ``conditional``: while any output saturates (``y ≠ v``), the states marked integrating
     keep their value (``x⁺_i = x_i``): conditional integration, or clamping;

4. the output held over ``[t, t + T)`` is ``y`` (quantized by the shared layer to a multiple
   of ``<y_i>_resolution`` if that is not 0; the exact value is the local ``<y_i>_exact``);
   the locals ``x[i]`` are the state ``x_{k+1}``.

Each sum runs in index order (:func:`twodof.models.linear.ordered_dot`), so the native FMU
(``twodof/native/lti_system.c``) gives the same bits. The FMU steps only at its period: a
step of another size is refused (``ValueError``), since ``A``, ``B``, ``C``, ``D`` are a
discretization at ``T``.

What is fixed at export (dimensions, names, units, the anti-windup and which states
integrate) is the *configuration*, a JSON-able mapping (:func:`check_config`); the numbers a
host may change before initialization are the parameters of :func:`lti_interface`, and the
matrices ``A``, ``B``, ``C``, ``D``, ``L`` also between steps (tunable:
:meth:`LTIController.retune`). This
module imports only the standard library: it is embedded in every exported FMU.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from .interface import Input, Interface, Local, Output, Parameter
from .linear import ordered_dot
from .saturation import dead_zone, saturate

__all__ = ["ANTI_WINDUP", "RESERVED_NAMES", "LTIController", "check_config", "lti_interface",
           "matrix_names"]

#: The anti-windup schemes an exported FMU can have.
ANTI_WINDUP = ("none", "back-calculation", "conditional")

#: Names of the FMU's own variables: no input or output may take one.
RESERVED_NAMES = frozenset({"T", "A", "B", "C", "D", "x0", "L", "x"})

#: The relative tolerance of the step-size check (as math.isclose's rel_tol).
STEP_TOLERANCE = 1e-9

Config = Mapping[str, Any]


def matrix_names(prefix: str, rows: int, columns: int | None = None) -> list[str]:
    """Return ``P[1,1]``, ``P[1,2]``, … row-major (``P[1]``, … for a vector), 1-based."""
    if columns is None:
        return [f"{prefix}[{i + 1}]" for i in range(rows)]
    return [f"{prefix}[{i + 1},{j + 1}]" for i in range(rows) for j in range(columns)]


def _dimensions(config: Config) -> tuple[int, int, int]:
    return len(config["x0"]), len(config["inputs"]), len(config["outputs"])


def check_config(config: Config) -> None:
    """Raise ``ValueError`` (one line) unless ``config`` describes an exportable system.

    Parameters
    ----------
    config : mapping
        ``name``, ``description``, ``period`` [s] (> 0), ``A`` (n × n), ``B`` (n × m), ``C``
        (p × n), ``D`` (p × m), ``x0`` (n) as nested lists of finite floats; ``inputs``
        (m ≥ 1 mappings with ``name``, ``unit``, ``description``, ``start``, ``min``,
        ``max``, ``dead_zone``), ``outputs`` (p ≥ 1 mappings with ``name``, ``unit``,
        ``description``, ``min``, ``max``, ``resolution``); ``anti_windup`` (one of
        :data:`ANTI_WINDUP`), ``L`` (n × p, back-calculation) and ``hold`` (n flags 0/1,
        conditional).
    """
    n, m, p = _dimensions(config)
    if m < 1 or p < 1:
        raise ValueError(f"the system needs at least one input and one output, has {m} and {p}")
    T = config["period"]
    if not (isinstance(T, float) and math.isfinite(T) and T > 0.0):
        raise ValueError(f"the period must be a finite number > 0 s, got {T!r}")
    shapes = {"A": (n, n), "B": (n, m), "C": (p, n), "D": (p, m)}
    if config["anti_windup"] == "back-calculation":
        shapes["L"] = (n, p)
    elif config["anti_windup"] not in ANTI_WINDUP:
        raise ValueError(f"anti-windup {config['anti_windup']!r} is none of "
                         f"{', '.join(ANTI_WINDUP)}")
    for key, (rows, columns) in shapes.items():
        matrix = config[key]
        if len(matrix) != rows or any(len(row) != columns for row in matrix):
            raise ValueError(f"{key} must be {rows} x {columns}")
        for row in matrix:
            for value in row:
                if not math.isfinite(value):
                    raise ValueError(f"{key} has a non-finite entry {value!r}")
    if not all(math.isfinite(v) for v in config["x0"]):
        raise ValueError("the initial state x0 has a non-finite entry")
    if config["anti_windup"] == "conditional" and (
            len(config["hold"]) != n or any(h not in (0, 1) for h in config["hold"])):
        raise ValueError(f"hold must be {n} flags 0 or 1 (the integrating states)")
    seen: set[str] = set()
    for kind, signals in (("input", config["inputs"]), ("output", config["outputs"])):
        for signal in signals:
            name = signal["name"]
            if not (isinstance(name, str) and name.isidentifier() and name.isascii()):
                raise ValueError(f"{kind} name {name!r} must be an ASCII identifier")
            if name in RESERVED_NAMES or name in seen:
                raise ValueError(f"{kind} name {name!r} is taken (by "
                                 f"{'the FMU' if name in RESERVED_NAMES else 'another signal'}"
                                 f"; reserved: {', '.join(sorted(RESERVED_NAMES))})")
            seen.add(name)
            if math.isnan(signal["min"]) or math.isnan(signal["max"]) \
                    or signal["min"] > signal["max"]:
                raise ValueError(f"{kind} {name}: limits [{signal['min']}, {signal['max']}] "
                                 f"are not an interval")
    for signal in config["inputs"]:
        if not (math.isfinite(signal["dead_zone"]) and signal["dead_zone"] >= 0.0):
            raise ValueError(f"input {signal['name']}: dead zone {signal['dead_zone']} must "
                             f"be finite and >= 0")
    for signal in config["outputs"]:
        if not (math.isfinite(signal["resolution"]) and signal["resolution"] >= 0.0):
            raise ValueError(f"output {signal['name']}: resolution {signal['resolution']} must "
                             f"be finite and >= 0")


def _parameters(config: Config) -> tuple[Parameter, ...]:
    n, m, p = _dimensions(config)
    T = config["period"]
    params = [Parameter("T", "s", "sample period: the FMU steps only by it (the matrices are "
                        "its discretization at T)", T, minimum=T, maximum=T)]

    def block(prefix: str, rows: int, columns: int, text: str) -> None:
        # tunable: a host may set the system's matrices between steps (the model's retune)
        values = [v for row in config[prefix] for v in row]
        params.extend(Parameter(name, "", f"{text}, row-major", float(value), tunable=True)
                      for name, value in zip(matrix_names(prefix, rows, columns), values,
                                             strict=True))

    block("A", n, n, "state matrix of the discrete system")
    block("B", n, m, "input matrix of the discrete system")
    block("C", p, n, "output matrix of the discrete system")
    block("D", p, m, "feedthrough matrix of the discrete system")
    params.extend(Parameter(name, "", "initial state", float(value))
                  for name, value in zip(matrix_names("x0", n), config["x0"], strict=True))
    if config["anti_windup"] == "back-calculation":
        block("L", n, p, "anti-windup tracking matrix (x += L (y - v))")
    for signal in config["inputs"]:
        name, unit = signal["name"], signal["unit"]
        params += [
            Parameter(f"{name}_min", unit, f"lower saturation of {name}", float(signal["min"]),
                      allow_infinite=True),
            Parameter(f"{name}_max", unit, f"upper saturation of {name}", float(signal["max"]),
                      allow_infinite=True),
            Parameter(f"{name}_dead_zone", unit, f"half-width of the dead zone of {name} "
                      f"(0: none)", float(signal["dead_zone"]), minimum=0.0),
        ]
    for signal in config["outputs"]:
        name, unit = signal["name"], signal["unit"]
        params += [
            Parameter(f"{name}_min", unit, f"lower limit of {name}", float(signal["min"]),
                      allow_infinite=True),
            Parameter(f"{name}_max", unit, f"upper limit of {name}", float(signal["max"]),
                      allow_infinite=True),
            Parameter(f"{name}_resolution", unit, f"quantization step of {name} (0: none)",
                      float(signal["resolution"]), minimum=0.0),
        ]
    return tuple(params)


def lti_interface(config: Config) -> Interface:
    """Return the interface table of the FMU of ``config`` (checked: :func:`check_config`).

    Parameters, in value-reference order: ``T``; ``A[i,j]``, ``B[i,j]``, ``C[i,j]``,
    ``D[i,j]``, ``x0[i]`` (1-based, row-major); ``L[i,j]`` (back-calculation only); per
    input ``<u>_min``, ``<u>_max``, ``<u>_dead_zone``; per output ``<y>_min``, ``<y>_max``,
    ``<y>_resolution``. Then the inputs, the outputs (their start: the output at ``x0`` and
    the inputs' starts), the exact outputs ``<y>_exact`` and the states ``x[i]``.
    """
    check_config(config)
    n = len(config["x0"])
    inputs = tuple(Input(s["name"], s["unit"], s["description"], float(s["start"]),
                         limits=(f"{s['name']}_min", f"{s['name']}_max"))
                   for s in config["inputs"])
    model = LTIController.from_config(config)
    y0 = model.outputs
    outputs = tuple(Output(s["name"], s["unit"], s["description"], y0[i],
                           resolution=f"{s['name']}_resolution", discrete=True)
                    for i, s in enumerate(config["outputs"]))
    states = tuple(Local(name, "", "state x[k+1] after the last sample", float(value))
                   for name, value in zip(matrix_names("x", n), config["x0"], strict=True))
    table = Interface(name=config["name"], description=config["description"],
                      parameters=_parameters(config), inputs=inputs, outputs=outputs,
                      local_variables=states, default_step=config["period"],
                      variable_step=False)
    table.variables()  # names unique (ValueError naming the one declared twice)
    return table


def _rows(values: Sequence[float], rows: int, columns: int) -> list[list[float]]:
    return [[float(values[i * columns + j]) for j in range(columns)] for i in range(rows)]


class LTIController:
    """The sampled system of the module notes; :meth:`step` once per period.

    Parameters
    ----------
    config : mapping
        The export configuration (:func:`check_config`): dimensions, names, anti-windup.
    p : mapping of str to float
        The parameter values by name (:func:`lti_interface`), checked by the FMU.

    Attributes
    ----------
    outputs : list of float, length p
        The exact output ``y_k`` held since the last sample (after setup: at ``x0`` and
        the inputs' start values).
    """

    def __init__(self, config: Config, p: Mapping[str, float]):
        n, m, q = _dimensions(config)
        self.n, self.m, self.p = n, m, q
        self.names = [s["name"] for s in config["outputs"]]
        self.period = float(p["T"])
        self.A = _rows([p[k] for k in matrix_names("A", n, n)], n, n)
        self.B = _rows([p[k] for k in matrix_names("B", n, m)], n, m)
        self.C = _rows([p[k] for k in matrix_names("C", q, n)], q, n)
        self.D = _rows([p[k] for k in matrix_names("D", q, m)], q, m)
        self.x0 = [float(p[k]) for k in matrix_names("x0", n)]
        self.anti_windup = config["anti_windup"]
        self.L = (_rows([p[k] for k in matrix_names("L", n, q)], n, q)
                  if self.anti_windup == "back-calculation" else [])
        self.hold = ([bool(h) for h in config["hold"]] if self.anti_windup == "conditional"
                     else [False] * n)
        names = [s["name"] for s in config["inputs"]]
        self.input_limits = [(float(p[f"{u}_min"]), float(p[f"{u}_max"])) for u in names]
        self.dead_zones = [float(p[f"{u}_dead_zone"]) for u in names]
        self.output_limits = [(float(p[f"{y}_min"]), float(p[f"{y}_max"])) for y in self.names]
        self.x = list(self.x0)
        starts = [saturate(float(s["start"]), *self.input_limits[j])
                  for j, s in enumerate(config["inputs"])]
        self.outputs = self._output(self._inputs(starts))[1]

    @classmethod
    def from_config(cls, config: Config) -> LTIController:
        """Build the model from the configuration's own numbers (the FMU's start values)."""
        n, m, q = _dimensions(config)
        p: dict[str, float] = {"T": config["period"]}
        for key, rows, columns in (("A", n, n), ("B", n, m), ("C", q, n), ("D", q, m)):
            values = [v for row in config[key] for v in row]
            p.update(zip(matrix_names(key, rows, columns), values, strict=True))
        if config["anti_windup"] == "back-calculation":
            p.update(zip(matrix_names("L", n, q), [v for row in config["L"] for v in row],
                         strict=True))
        p.update(zip(matrix_names("x0", n), config["x0"], strict=True))
        for s in config["inputs"]:
            p.update({f"{s['name']}_min": s["min"], f"{s['name']}_max": s["max"],
                      f"{s['name']}_dead_zone": s["dead_zone"]})
        for s in config["outputs"]:
            p.update({f"{s['name']}_min": s["min"], f"{s['name']}_max": s["max"]})
        return cls(config, p)

    def _matrices(self, p: Mapping[str, float]) -> dict[str, list[list[float]]]:
        """Return the tunable matrices ``A``, ``B``, ``C``, ``D`` (and ``L``) of ``p``."""
        n, m, q = self.n, self.m, self.p
        shapes = {"A": (n, n), "B": (n, m), "C": (q, n), "D": (q, m)}
        if self.anti_windup == "back-calculation":
            shapes["L"] = (n, q)
        return {key: _rows([p[k] for k in matrix_names(key, rows, columns)], rows, columns)
                for key, (rows, columns) in shapes.items()}

    def retune(self, p: Mapping[str, float]) -> None:
        """Take new matrices ``A``, ``B``, ``C``, ``D`` (and ``L``) from the parameters ``p``.

        Called between samples (the FMU's tunable parameters, checked by it): the next
        :meth:`step` uses them; the state ``x`` and the held output stay. ``T`` and ``x0`` are
        fixed (the period the FMU steps at, the start), so they are not read.
        """
        for key, matrix in self._matrices(p).items():  # built whole first: nothing half-set
            setattr(self, key, matrix)

    def _inputs(self, u: Sequence[float]) -> list[float]:
        """Return the inputs after the dead zones (``u`` already clipped to its limits)."""
        return [dead_zone(float(u[j]), self.dead_zones[j]) for j in range(self.m)]

    def _output(self, w: Sequence[float]) -> tuple[list[float], list[float]]:
        """Return ``(v, y)``: ``v = C x + D w`` and ``y`` clipped to the output limits."""
        x = self.x
        v = [ordered_dot(self.C[i], x) + ordered_dot(self.D[i], w) for i in range(self.p)]
        y = [saturate(v[i], *self.output_limits[i]) for i in range(self.p)]
        return v, y

    def step(self, u: Sequence[float], h: float) -> None:
        """Take one sample: inputs ``u`` (length m, clipped), held over ``[t, t + h)``.

        Raises
        ------
        ValueError
            ``h`` is not the period ``T`` (relative tolerance :data:`STEP_TOLERANCE`);
            nothing changes.
        """
        if not math.isclose(h, self.period, rel_tol=STEP_TOLERANCE):
            raise ValueError(f"this FMU steps only at its period T = {self.period} s, "
                             f"not by {h} s")
        w = self._inputs(u)
        v, y = self._output(w)
        x = self.x
        new = [ordered_dot(self.A[i], x) + ordered_dot(self.B[i], w) for i in range(self.n)]
        if self.anti_windup == "back-calculation":
            excess = [y[i] - v[i] for i in range(self.p)]
            new = [new[i] + ordered_dot(self.L[i], excess) for i in range(self.n)]
        elif self.anti_windup == "conditional" and any(y[i] != v[i] for i in range(self.p)):
            new = [x[i] if self.hold[i] else new[i] for i in range(self.n)]
        self.x = new
        self.outputs = y

    def values(self) -> dict[str, float]:
        """Return the exact outputs by name and the states ``x[i]``: what the FMU shows."""
        shown = dict(zip(self.names, self.outputs, strict=True))
        shown.update(zip(matrix_names("x", self.n), self.x, strict=True))
        return shown

    def get_state(self) -> list[float]:
        """Return the state ``[x_1, …, x_n]`` (the held outputs are the FMU's variables)."""
        return list(self.x)

    def set_state(self, state: Sequence[float]) -> None:
        """Restore a state of :meth:`get_state` (ValueError for the wrong length)."""
        if len(state) != self.n:
            raise ValueError(f"a state of {len(state)} numbers, the model has {self.n}")
        self.x = [float(v) for v in state]
