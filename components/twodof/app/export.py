"""``twodof export``: an FMU of any python-control LTI system, or of a PID law.

A system (``ct.ss``, ``ct.tf``, a zpk's ``TransferFunction``; continuous or discrete; SISO or
MIMO) becomes the discrete state space the FMU runs (:mod:`twodof.models.lti_controller`):

* a continuous one is discretized at the stated rate: ``zoh``, ``tustin`` (optionally
  prewarped at a frequency [rad/s]) or ``matched`` (pole-zero matching, SISO);
* a discrete one keeps its own ``dt``, which must be the rate's period if a rate is given;
* a PID (:func:`pid_system`) is first the continuous two-input system of its law, then
  discretized as any other.

Per input and output a :class:`Signal` gives name, unit, description and limits (inputs:
saturation and dead zone; outputs: limits and quantization). The anti-windup, for a system
with an integrating (or unstable) mode whose output saturates, is back-calculation (tracking
matrix ``L``) or conditional integration (the integrating states held while an output
saturates). The FMU starts at a stated state ``x0`` or at the steady state of given inputs.

Everything bad is a :class:`twodof.errors.ConfigError` of one line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from twodof.errors import ConfigError
from twodof.models.components import COMPONENTS
from twodof.models.interface import Interface
from twodof.models.saturation import dead_zone, saturate

__all__ = [
    "DISCRETIZATIONS",
    "PID_FORMS",
    "ExportedFMU",
    "Signal",
    "coefficients",
    "discretize",
    "export_fmu",
    "load_system",
    "parse_describe",
    "pid_system",
    "signal_from_text",
    "tf_system",
]

#: How a continuous system is discretized.
DISCRETIZATIONS = ("zoh", "tustin", "matched")
#: The forms of the PID law (Simulink's names).
PID_FORMS = ("parallel", "ideal")
#: FMI versions ``fmi`` takes.
_FMI = {"2": (2,), "3": (3,), "all": (2, 3)}
_UNSTABLE = 1.0 - 1e-9  # |z| from which a discrete mode counts as integrating or unstable


def _fail(message: str, key: str | None = None, value: Any = None) -> ConfigError:
    """Return the one-line error of ``key`` (``value`` shown unless None: not given)."""
    if key is None:
        return ConfigError(message)
    return ConfigError(message, key=key) if value is None else \
        ConfigError(message, key=key, value=value)


@dataclass(frozen=True)
class Signal:
    """An input or output of the exported FMU.

    Attributes
    ----------
    name : str
        FMI name (an ASCII identifier).
    unit : str
        Unit (``"1"`` dimensionless; ``""`` any; else as :mod:`twodof.fmu.unit_definitions`).
    description : str
        One line.
    minimum, maximum : float
        Input: saturation limits; output: output limits (±inf: none), in ``unit``.
    dead_zone : float
        Input only: half-width of the dead zone removed after saturation (0: none).
    resolution : float
        Output only: quantization step (0: none).
    start : float
        Input only: start value (the steady-state input, with a steady-state start).
    """

    name: str
    unit: str = "1"
    description: str = ""
    minimum: float = -math.inf
    maximum: float = math.inf
    dead_zone: float = 0.0
    resolution: float = 0.0
    start: float = 0.0


@dataclass(frozen=True)
class ExportedFMU:
    """What :func:`export_fmu` wrote.

    Attributes
    ----------
    name : str
        Model identifier.
    fmus : dict of (str, int) to Path
        (backend, FMI version) → FMU file: ``("python", 2)``, ``("native", 3)``, …
    system : control.StateSpace
        The discrete system the FMU runs (its ``A``, ``B``, ``C``, ``D``, ``dt``).
    interface : Interface
        The FMU's interface table.
    config : dict
        The export configuration (:func:`twodof.models.lti_controller.check_config`).
    """

    name: str
    fmus: dict[tuple[str, int], Path]
    system: Any
    interface: Interface
    config: dict[str, Any] = field(repr=False)


def signal_from_text(text: str, kind: str) -> Signal:
    """Read ``--input NAME[:UNIT[:MIN:MAX[:DEAD_ZONE]]]`` or ``--output …[:RESOLUTION]]]``.

    Empty fields keep their defaults (``y:rad:::0.001``); ``inf``/``-inf`` are allowed.

    Raises
    ------
    ConfigError
        A field that is not a number, or too many fields (one line naming the option).
    """
    option = f"--{kind}"
    parts = text.split(":")
    last = "DEAD_ZONE" if kind == "input" else "RESOLUTION"
    if not parts[0] or len(parts) > 5 or len(parts) == 3:
        raise _fail(f"give NAME[:UNIT[:MIN:MAX[:{last}]]]", option, text)
    numbers: list[float | None] = []
    for part in parts[2:]:
        try:
            numbers.append(float(part) if part.strip() else None)
        except ValueError:
            raise _fail(f"{part!r} is not a number (NAME[:UNIT[:MIN:MAX[:{last}]]])",
                        option, text) from None
    numbers += [None] * (3 - len(numbers))
    lo, hi, extra = numbers
    unit = parts[1] if len(parts) > 1 else "1"
    values: dict[str, Any] = {"name": parts[0], "unit": unit}
    if lo is not None:
        values["minimum"] = lo
    if hi is not None:
        values["maximum"] = hi
    if extra is not None:
        values["dead_zone" if kind == "input" else "resolution"] = extra
    return Signal(**values)


# -- the system -------------------------------------------------------------------------------


def pid_system(Kp: float, Ki: float, Kd: float, N: float | None = None, *,
               form: str = "parallel", b: float = 1.0, c: float = 1.0) -> tuple[Any, int | None]:
    r"""Return the continuous PID law as a two-input state space, and its integrator's index.

    Parallel form ``u = Kp (b r − y) + Ki/s (r − y) + Kd N s/(s + N) (c r − y)``; the ideal
    form multiplies the integral and derivative terms by ``Kp`` (``Ki`` is then ``1/Ti``,
    ``Kd`` is ``Td``). States: the integral of ``r − y`` (if ``Ki ≠ 0``), then the derivative
    filter's (if ``Kd ≠ 0``). Inputs ``(r, y)``, output ``u``.

    Returns
    -------
    control.StateSpace, int or None
        The system (continuous) and the index of the integrating state (None if ``Ki = 0``).

    Raises
    ------
    ConfigError
        A gain that is not finite, ``Kd ≠ 0`` without a filter ``N > 0``, an unknown form.
    """
    import control as ct

    for key, value in (("Kp", Kp), ("Ki", Ki), ("Kd", Kd), ("b", b), ("c", c)):
        if not math.isfinite(value):
            raise _fail("must be a finite number", f"--pid {key}" if key[0] == "K" else
                        f"--setpoint-weights {key}", value)
    if form not in PID_FORMS:
        raise _fail(f"unknown PID form (forms: {', '.join(PID_FORMS)})", "--form", form)
    if Kd != 0.0 and (N is None or not (math.isfinite(N) and N > 0.0)):
        raise _fail("a derivative term needs a filter N > 0 [rad/s] (--filter N)",
                    "--filter", N)
    if Kp == Ki == Kd == 0.0:
        raise _fail("all three gains are zero", "--pid", (Kp, Ki, Kd))
    ki, kd = (Kp * Ki, Kp * Kd) if form == "ideal" else (Ki, Kd)
    A: list[list[float]] = []
    B: list[list[float]] = []
    C: list[float] = []
    D = [Kp * b, -Kp]
    integrator = None
    if ki != 0.0:
        integrator = 0
        A.append([0.0])
        B.append([1.0, -1.0])
        C.append(ki)
    if kd != 0.0:
        assert N is not None
        A.append([-N])
        B.append([c, -1.0])
        C.append(-kd * N * N)
        D = [D[0] + kd * N * c, D[1] - kd * N]
    n = len(A)
    Am = np.zeros((n, n))
    for i, row in enumerate(A):
        Am[i, i] = row[0]
    return ct.ss(Am, np.array(B).reshape(n, 2), np.array(C).reshape(1, n),
                 np.array(D).reshape(1, 2)), integrator


def _tf_checked(system: Any) -> None:
    """Refuse an improper transfer function, or one with non-finite coefficients."""
    for i, row in enumerate(system.num):
        for j, num in enumerate(row):
            num = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
            den = np.trim_zeros(np.atleast_1d(np.asarray(system.den[i][j], dtype=float)),
                                "f")
            if not (np.isfinite(num).all() and np.isfinite(den).all()):
                raise _fail("the transfer function has a NaN or infinite coefficient")
            if len(den) == 0:
                raise _fail("a transfer function's denominator is zero")
            if len(num) > len(den):
                raise _fail(f"the transfer function is improper (numerator degree "
                            f"{len(num) - 1} > denominator degree {len(den) - 1}): no "
                            f"state space, no FMU")


def discretize(system: Any, rate: float | None, method: str | None = None,
               prewarp: float | None = None) -> Any:
    """Return the discrete state space the FMU runs.

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction
        Continuous (``dt = 0``) or discrete (``dt > 0``, or ``True``: then ``rate`` gives it).
    rate : float or None
        Sample rate [Hz]; needed for a continuous system; for a discrete one, its ``1/dt``.
    method : {"zoh", "tustin", "matched"}, optional
        Discretization of a continuous system (default ``zoh``); refused for a discrete one.
    prewarp : float, optional
        Tustin's prewarp frequency [rad/s].

    Raises
    ------
    ConfigError
        One line: no system, NaN entries, an improper tf, a missing or contradicting rate,
        an unknown method, matched for a MIMO system.
    """
    import control as ct

    if not isinstance(system, ct.LTI):
        raise _fail(f"not a python-control LTI system: {type(system).__name__}")
    if isinstance(system, ct.TransferFunction):
        _tf_checked(system)
    elif isinstance(system, ct.StateSpace):
        for key in "ABCD":
            if not np.isfinite(getattr(system, key)).all():
                raise _fail(f"the state space's {key} has a NaN or infinite entry")
    else:
        raise _fail(f"not a state space or transfer function: {type(system).__name__}")
    if rate is not None and not (math.isfinite(rate) and rate > 0.0):
        raise _fail("the sample rate must be a finite number > 0 [Hz]", "--rate", rate)
    if method is not None and method not in DISCRETIZATIONS:
        raise _fail(f"unknown discretization (methods: {', '.join(DISCRETIZATIONS)})",
                    "--method", method)
    if prewarp is not None and (method != "tustin" or not (math.isfinite(prewarp)
                                                           and prewarp > 0.0)):
        raise _fail("a prewarp frequency > 0 [rad/s] goes with --method tustin only",
                    "--prewarp", prewarp)
    dt = system.dt
    if dt is True or (dt is not None and dt is not False and dt > 0):
        if method is not None:
            raise _fail(f"the system is discrete already (dt = {dt}): a discretization "
                        f"applies to continuous systems", "--method", method)
        if dt is True:
            if rate is None:
                raise _fail("the system is discrete with an unspecified dt: give its rate",
                            "--rate", None)
            dt = 1.0 / rate
        elif rate is not None and not math.isclose(float(dt), 1.0 / rate, rel_tol=1e-9):
            raise _fail(f"contradicts the discrete system's own dt = {dt} s "
                        f"({1.0 / float(dt)} Hz)", "--rate", rate)
        discrete = _as_ss(system)
        return ct.ss(discrete.A, discrete.B, discrete.C, discrete.D, float(dt))
    if rate is None:
        raise _fail("a continuous system needs a sample rate [Hz] to be discretized",
                    "--rate", None)
    T = 1.0 / rate
    method = method or "zoh"
    if method == "matched":
        if system.ninputs != 1 or system.noutputs != 1:
            raise _fail(f"matched pole-zero discretization is for SISO systems; this one has "
                        f"{system.ninputs} inputs and {system.noutputs} outputs", "--method",
                        method)
        return _as_ss(ct.tf(system).sample(T, method="matched"))
    sampled = system.sample(T, method=method, prewarp_frequency=prewarp)
    return _as_ss(sampled)


def _as_ss(system: Any) -> Any:
    import control as ct

    try:
        return ct.ss(system)
    except (ct.ControlMIMONotImplemented, ImportError) as exc:
        raise _fail(f"this MIMO transfer function has no state-space realization here "
                    f"(python-control needs slycot for it: {exc}); give it as ct.ss") from None


# -- the export -------------------------------------------------------------------------------


def _signals(given: Sequence[Signal | str] | None, count: int, default: Sequence[str],
             kind: str) -> list[Signal]:
    from twodof.fmu.unit_definitions import unit_definition

    if given is None:
        given = list(default)
    if len(given) != count:
        raise _fail(f"the system has {count} {kind}s, {len(given)} are named",
                    f"--{kind}", ", ".join(str(getattr(s, "name", s)) for s in given))
    signals = [Signal(s) if isinstance(s, str) else s for s in given]
    for s in signals:
        if s.unit:
            try:
                unit_definition(s.unit)
            except ValueError as exc:
                raise _fail(f"{s.name}: {exc}", f"--{kind}", s.unit) from None
    return signals


def _modes(Ad: np.ndarray) -> np.ndarray:
    return np.abs(np.linalg.eigvals(Ad)) if Ad.size else np.zeros(0)


def _tracking(kind: str, Ad: np.ndarray, Bd: np.ndarray, Dd: np.ndarray, T: float,
              integrator: int | None, pid_gain: float | None, tracking_time: float | None,
              tracking_gain: float | None, tracking: Any) -> list[list[float]]:
    """Return the back-calculation matrix L (n × p) of the module notes."""
    n, p = Ad.shape[0], Dd.shape[0]
    if tracking is not None:
        L = np.asarray(tracking, dtype=float)
        if L.shape != (n, p) or not np.isfinite(L).all():
            raise _fail(f"the tracking matrix L must be {n} x {p}, finite", "tracking",
                        np.shape(L))
        return L.tolist()
    if integrator is not None and pid_gain is not None:
        if tracking_time is None:
            raise _fail("back-calculation of a PID needs a tracking time Tt > 0 [s]",
                        "--tracking-time", None)
        if not (math.isfinite(tracking_time) and tracking_time > 0.0):
            raise _fail("the tracking time must be finite and > 0 [s]", "--tracking-time",
                        tracking_time)
        L = np.zeros((n, p))
        L[integrator, 0] = T / (tracking_time * pid_gain)
        return L.tolist()
    gain = 1.0 if tracking_gain is None else tracking_gain
    if not (math.isfinite(gain) and gain > 0.0):
        raise _fail("the tracking gain must be finite and > 0", "--tracking-gain", gain)
    if np.linalg.matrix_rank(Dd) < p:
        raise _fail(f"{kind}: back-calculation from the feedthrough (L = kt B D^+) needs D of "
                    f"full row rank; this system's D is {Dd.tolist()}: give the tracking "
                    f"matrix L (tracking=) or use conditional integration")
    return (gain * Bd @ np.linalg.pinv(Dd)).tolist()


def export_fmu(system: Any = None, *, pid: Sequence[float] | None = None,
               pid_filter: float | None = None, form: str = "parallel", b: float = 1.0,
               c: float = 1.0, rate: float | None = None, method: str | None = None,
               prewarp: float | None = None, inputs: Sequence[Signal | str] | None = None,
               outputs: Sequence[Signal | str] | None = None, anti_windup: str = "none",
               tracking_time: float | None = None, tracking_gain: float | None = None,
               tracking: Any = None, hold: Sequence[bool] | None = None,
               x0: Sequence[float] | None = None,
               steady_state: Sequence[float] | float | None = None,
               name: str = "LTISystem", description: str = "",
               dest: str | Path = "fmus", backend: str = "all", fmi: int | str = 2,
               targets: Sequence[str] | None = None) -> ExportedFMU:
    """Export a python-control LTI system, or a PID law, as FMI 2.0 co-simulation FMUs.

    Parameters
    ----------
    system : control.StateSpace or control.TransferFunction, optional
        The system (continuous or discrete, SISO or MIMO); or give ``pid``.
    pid : (Kp, Ki, Kd), optional
        A PID law instead (:func:`pid_system`), with ``pid_filter`` (N [rad/s], needed
        with Kd ≠ 0), ``form`` (``parallel`` or ``ideal``) and set-point weights ``b``,
        ``c``. Inputs ``r``, ``y``; output ``u``.
    rate : float, optional
        Sample rate [Hz] (the FMU's period is ``1/rate``); a discrete system's own if None.
    method : {"zoh", "tustin", "matched"}, optional
        Discretization of a continuous system (default zoh); ``prewarp`` [rad/s] for tustin.
    inputs, outputs : sequence of Signal or str, optional
        One per input and output of the system (default names ``u1``… / ``y1``…; a PID's
        ``r``, ``y`` and ``u``).
    anti_windup : {"none", "back-calculation", "conditional"}
        For a system with an integrating or unstable mode and finite output limits.
        Back-calculation's ``x += L (y − v)``: a PID's ``L`` feeds ``T/(Tt·Ki)`` to its
        integrator (``tracking_time`` Tt [s]); another system's is ``tracking`` (n × p)
        or ``tracking_gain · B · D⁺`` (Hanus' conditioning for ``tracking_gain = 1``).
        Conditional integration holds the states ``hold`` (default: a PID's integrator,
        every state of another system) while an output saturates.
    x0 : sequence of float, optional
        Initial state (default zeros).
    steady_state : sequence of float or float, optional
        Start at the steady state of these inputs instead (the inputs' start values; the
        system must be stable).
    name, description : str
        Model identifier (an ASCII identifier, not a built-in component's) and its one line
        (the method, rate and anti-windup are appended).
    dest : str or Path
        FMU directory: ``<dest>/<name>.fmu`` (python), ``<dest>/native/<name>.fmu``; the
        FMI 3.0 ones the same under ``<dest>/fmi3/``.
    backend : {"all", "python", "native"}
        Which FMUs to build.
    fmi : 2, 3 or "all"
        FMI version (``"all"``: both, FMI 2.0 first).
    targets : sequence of str, optional
        zig targets of the native FMU (default this machine's).

    Returns
    -------
    ExportedFMU
        The files, the discrete system they run, their interface and configuration.

    Raises
    ------
    ConfigError
        Every bad input, in one line.
    """
    versions = _FMI.get(str(fmi))
    if versions is None:
        raise _fail("the FMI version is 2, 3 or all", "--fmi", fmi)
    if backend not in ("all", "python", "native"):
        raise _fail("the backend is all, python or native", "--backend", backend)
    if not (isinstance(name, str) and name.isidentifier() and name.isascii()):
        raise _fail("the model identifier must be an ASCII identifier", "--name", name)
    if name in COMPONENTS:
        raise _fail("is a built-in component of twodof: give the export another name",
                    "--name", name)
    if (system is None) == (pid is None):
        raise _fail("give one system: a python-control LTI object or a PID (--pid Kp Ki Kd)")
    integrator: int | None = None
    pid_gain: float | None = None
    default_in: tuple[str, ...]
    default_out: tuple[str, ...]
    if pid is not None:
        if len(pid) != 3:
            raise _fail("give three gains Kp Ki Kd", "--pid", list(pid))
        Kp, Ki, Kd = (float(g) for g in pid)
        if method == "matched":
            raise _fail("matched pole-zero discretization is for SISO transfer functions; a "
                        "PID has two inputs (r, y)", "--method", method)
        system, integrator = pid_system(Kp, Ki, Kd, pid_filter, form=form, b=b, c=c)
        pid_gain = Kp * Ki if form == "ideal" else Ki
        default_in, default_out = ("r", "y"), ("u",)
        kind = (f"PID ({form}: Kp = {Kp}, Ki = {Ki}, Kd = {Kd}"
                + (f", N = {pid_filter} rad/s" if Kd else "") + f"; b = {b}, c = {c})")
    else:
        default_in = tuple(f"u{j + 1}" for j in range(getattr(system, "ninputs", 0)))
        default_out = tuple(f"y{i + 1}" for i in range(getattr(system, "noutputs", 0)))
        kind = "LTI system"
    continuous = getattr(system, "dt", None) == 0
    sysd = discretize(system, rate, method, prewarp)
    Ad, Bd, Cd, Dd = (np.asarray(getattr(sysd, k), dtype=float) for k in "ABCD")
    T = float(sysd.dt)
    n, m, p = Ad.shape[0], Bd.shape[1], Cd.shape[0]
    ins = _signals(inputs, m, default_in, "input")
    outs = _signals(outputs, p, default_out, "output")
    if anti_windup not in ("none", "back-calculation", "conditional"):
        raise _fail("unknown anti-windup (none, back-calculation, conditional)",
                    "--anti-windup", anti_windup)
    L: list[list[float]] = []
    held: list[int] = []
    if anti_windup != "none":
        if not any(math.isfinite(s.minimum) or math.isfinite(s.maximum) for s in outs):
            raise _fail("anti-windup acts when an output saturates: give output limits "
                        "(--output NAME:UNIT:MIN:MAX)", "--anti-windup", anti_windup)
        if not (_modes(Ad) >= _UNSTABLE).any():
            raise _fail("the system has no integrating or unstable mode (every |z| < 1): "
                        "nothing winds up", "--anti-windup", anti_windup)
        if anti_windup == "back-calculation":
            L = _tracking(kind, Ad, Bd, Dd, T, integrator, pid_gain, tracking_time,
                          tracking_gain, tracking)
        else:
            if hold is None:
                hold = [i == integrator for i in range(n)] if integrator is not None \
                    else [True] * n
            if len(hold) != n:
                raise _fail(f"hold names {len(hold)} states, the system has {n}", "hold",
                            list(hold))
            held = [int(bool(h)) for h in hold]
    start = [0.0] * n
    if x0 is not None and steady_state is not None:
        raise _fail("give x0 or a steady-state input, not both", "--x0", list(x0))
    if x0 is not None:
        start = [float(v) for v in x0]
        if len(start) != n or not all(math.isfinite(v) for v in start):
            raise _fail(f"the initial state must be {n} finite numbers", "--x0", list(x0))
    if steady_state is not None:
        levels = ([float(steady_state)] * m if isinstance(steady_state, int | float)
                  else [float(v) for v in steady_state])
        if len(levels) != m or not all(math.isfinite(v) for v in levels):
            raise _fail(f"the steady-state input must be {m} finite numbers",
                        "--steady-state", levels)
        worst = _modes(Ad)
        if (worst >= _UNSTABLE).any():
            raise _fail(f"a steady-state start needs a stable system; it has a mode with |z| "
                        f"= {float(worst.max())} >= 1", "--steady-state", levels)
        ins = [Signal(**{**s.__dict__, "start": v}) for s, v in zip(ins, levels, strict=True)]
        w = np.array([dead_zone(saturate(s.start, s.minimum, s.maximum), s.dead_zone)
                      for s in ins])
        start = np.linalg.solve(np.eye(n) - Ad, Bd @ w).tolist() if n else []
    how = (f"discretized by {method or 'zoh'}"
           + (f" (prewarp {prewarp} rad/s)" if prewarp else "") if continuous
           else "discrete as given")
    aw = {"none": "no anti-windup",
          "back-calculation": "anti-windup by back-calculation x += L (y - v) when an "
                              "output saturates",
          "conditional": "anti-windup by conditional integration: states "
                         f"{[i + 1 for i, h in enumerate(held) if h]} held while an "
                         "output saturates"}[anti_windup]
    text = (f"{description + ': ' if description else ''}{kind}, {n} states, {how} at "
            f"T = {T} s (steps only by T); {aw}")
    config: dict[str, Any] = {
        "name": name, "description": text, "period": T,
        "A": Ad.tolist(), "B": Bd.tolist(), "C": Cd.tolist(), "D": Dd.tolist(),
        "x0": start, "anti_windup": anti_windup,
        "inputs": [{"name": s.name, "unit": s.unit, "description": s.description or
                    f"input {j + 1}", "start": float(s.start), "min": float(s.minimum),
                    "max": float(s.maximum), "dead_zone": float(s.dead_zone)}
                   for j, s in enumerate(ins)],
        "outputs": [{"name": s.name, "unit": s.unit, "description": s.description or
                     f"output {i + 1}, held over the period", "min": float(s.minimum),
                     "max": float(s.maximum), "resolution": float(s.resolution)}
                    for i, s in enumerate(outs)],
    }
    if anti_windup == "back-calculation":
        config["L"] = L
    if anti_windup == "conditional":
        config["hold"] = held
    from twodof.models.lti_controller import lti_interface

    try:
        table = lti_interface(config)
    except ValueError as exc:
        raise _fail(str(exc)) from None
    from twodof.fmu.lti_fmu import build_lti_fmu
    from twodof.fmu.native_builder import NativeBuildError

    chosen = ("python", "native") if backend == "all" else (backend,)
    fmus: dict[tuple[str, int], Path] = {}
    for version in versions:  # FMI 2.0 first: an FMI 3.0 FMU's token is its twin's GUID
        for b_ in chosen:
            try:
                fmus[b_, version] = build_lti_fmu(config, dest, b_, targets, version)
            except NativeBuildError as exc:
                from twodof.errors import TwodofError

                raise TwodofError(str(exc)) from None
    return ExportedFMU(name, fmus, sysd, table, config)


def load_system(spec: str) -> Any:
    """Read ``FILE.npz`` (arrays A, B, C, D and optionally dt) or ``MODULE.py:NAME``.

    Raises
    ------
    ConfigError
        A missing file, a missing array or object, one that is no LTI system (one line).
    """
    import control as ct

    if ".py:" in spec:
        import runpy

        path, _, attr = spec.rpartition(":")
        if not Path(path).is_file():
            raise _fail("no such Python file", "system", path)
        try:
            namespace = runpy.run_path(path)
        except Exception as exc:  # the user's code: named in one line
            raise _fail(f"cannot run it: {type(exc).__name__}: {exc}", "system",
                        path) from None
        if attr not in namespace:
            raise _fail(f"{path} defines no {attr!r}", "system", spec)
        system = namespace[attr]
        if not isinstance(system, ct.LTI):
            raise _fail(f"{attr} is a {type(system).__name__}, not a python-control system",
                        "system", spec)
        return system
    if not spec.endswith(".npz"):
        raise _fail("give FILE.npz (arrays A, B, C, D[, dt]) or MODULE.py:NAME", "--ss", spec)
    try:
        with np.load(spec) as data:
            arrays = {k: np.array(data[k]) for k in data.files}
    except (OSError, ValueError) as exc:
        raise _fail(f"cannot read it: {exc}", "--ss", spec) from None
    missing = [k for k in "ABCD" if k not in arrays]
    if missing:
        raise _fail(f"has no array {', '.join(missing)} (needs A, B, C, D[, dt])", "--ss", spec)
    for k in "ABCD":
        if not np.isfinite(np.asarray(arrays[k], dtype=float)).all():
            raise _fail(f"array {k} has a NaN or infinite entry", "--ss", spec)
    dt = float(arrays["dt"]) if "dt" in arrays else 0
    try:
        return ct.ss(*(np.atleast_2d(np.asarray(arrays[k], dtype=float)) for k in "ABCD"), dt)
    except ValueError as exc:
        raise _fail(f"the shapes do not fit: {' '.join(str(exc).split())}", "--ss",
                    spec) from None


def coefficients(text: str) -> list[float]:
    """Read a coefficient list of ``--tf``: ``1,2``, ``"1 2"`` or ``"[-1, 2]"``.

    Raises
    ------
    ConfigError
        An entry that is not a number.
    """
    items = text.strip().strip("[]").replace(",", " ").split()
    try:
        return [float(item) for item in items]
    except ValueError:
        raise _fail("coefficients are numbers, highest power first: 1,2 or \"[-1, 2]\"",
                    "--tf", text) from None


def tf_system(num: Sequence[float], den: Sequence[float]) -> Any:
    """Return ``ct.tf(num, den)`` (continuous), checked (proper, finite; one line)."""
    import control as ct

    if not num or not den:
        raise _fail("give the numerator and denominator coefficients", "--tf", (num, den))
    if not all(math.isfinite(v) for v in (*num, *den)):
        raise _fail("a coefficient is NaN or infinite", "--tf", (list(num), list(den)))
    if not any(den):
        raise _fail("the denominator is zero", "--tf", list(den))
    system = ct.tf(list(num), list(den))
    _tf_checked(system)
    return system


def parse_describe(items: Sequence[str]) -> Mapping[str, str]:
    """Read ``--describe NAME=TEXT`` options (a signal's description)."""
    found = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key:
            raise _fail("give NAME=TEXT", "--describe", item)
        found[key] = text
    return found
