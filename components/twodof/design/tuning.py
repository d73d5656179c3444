"""Tune a PD, linear 2DOF or CNF controller for an identified plant model to time-domain specs.

The specs are a 2 % settling time, an overshoot and an input limit for a reference step of
a given size. The designs are the pole placements of :mod:`twodof.design.second_order`
(PD with set-point weight) and :mod:`twodof.design.cnf_design` (state feedback with reduced-order
observer and, for the CNF, the nonlinear damping ρ(e) = −β exp(−α α₀ |e|)). Their free
parameters — the placed pair ``(ω_n, ζ)`` and, for the CNF, ``β`` and ``α`` — are searched
on a grid, and each candidate is judged by simulating the *sampled* loop with the models
the FMUs run (:class:`twodof.models.pd.PDController`,
:class:`twodof.models.cnf.CNFController`) against the identified plant, discretized exactly
for the held input, with its dead time rounded to whole controller periods
(:func:`twodof.models.monolithic_loop.simulate_loop`). Of the candidates that meet the specs with a
margin (settling within :data:`SETTLING_MARGIN` of the request, overshoot
:data:`OVERSHOOT_MARGIN` below it, ``|u|`` within the limit so the actuator never
saturates), the gentlest — smallest peak input — is kept: the margin absorbs the model's
error on the real plant, which :mod:`twodof.app.autodesign` then measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from twodof.choices import CONTROLLERS
from twodof.design.identification import PlantModel
from twodof.design.second_order import SecondOrderModel, pd_pole_placement
from twodof.models.linear import ZOHStepper
from twodof.models.monolithic_loop import Controller, simulate_loop
from twodof.results.metrics import step_metrics

__all__ = [
    "CONTROLLERS",
    "OVERSHOOT_MARGIN",
    "SETTLING_MARGIN",
    "Spec",
    "TunedController",
    "TuningError",
    "predict",
    "tune_controller",
]

#: a candidate must settle within this fraction of the requested settling time
SETTLING_MARGIN = 0.8
#: ... and overshoot at most this fraction of the requested overshoot
OVERSHOOT_MARGIN = 0.8


class TuningError(ValueError):
    """No controller of the kind meets the specs (one line with the closest candidate)."""


@dataclass(frozen=True)
class Spec:
    """What the closed loop must do, in SI units of the plant model.

    Attributes
    ----------
    settling : float
        [s] 2 % settling time of the reference step.
    overshoot : float
        [%] Largest overshoot of the step.
    limit : float
        Input limit ``|u| <= limit`` [SI unit of u]; ``inf`` for none.
    step : float
        Reference step from where the plant starts [SI unit of y], non-zero.
    rate : float
        [Hz] Controller sample rate.
    """

    settling: float
    overshoot: float
    limit: float
    step: float
    rate: float

    def __post_init__(self) -> None:
        checks = {"settling": self.settling > 0, "overshoot": self.overshoot >= 0,
                  "limit": self.limit > 0, "step": self.step != 0, "rate": self.rate > 0}
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and (math.isfinite(value) or (name == "limit" and value > 0))):
                raise TuningError(f"spec {name} = {value!r} must be finite and "
                                  f"{'non-zero' if name == 'step' else '> 0'}"
                                  f"{' or 0' if name == 'overshoot' else ''}")


@dataclass(frozen=True)
class Prediction:
    """Closed-loop figures of one candidate on the model."""

    settling_time: float  #: [s]
    overshoot: float  #: [%]
    peak_effort: float  #: [SI unit of u]

    def meets(self, spec: Spec, settling_factor: float = 1.0,
              overshoot_factor: float = 1.0) -> bool:
        """Whether the figures meet ``spec`` (tightened by the factors)."""
        return (math.isfinite(self.settling_time)
                and self.settling_time <= settling_factor * spec.settling
                and self.overshoot <= overshoot_factor * spec.overshoot + 1e-9
                and self.peak_effort <= spec.limit)


@dataclass(frozen=True)
class TunedController:
    """A tuned controller: its FMU, the values to bake in, and what the model predicts.

    Attributes
    ----------
    kind : str
        ``pd``, ``linear`` or ``cnf``.
    fmu : str
        The FMU the values belong to (``PDController``, ``CNFController``).
    options : dict of str to float
        The design's free parameters (``omega_n``, ``zeta``, ``omega_f`` / ``L_R``,
        ``beta``, ``alpha``).
    parameters : dict of str to float
        FMU parameter name → value.
    prediction : Prediction
        Settling time, overshoot and peak input on the model.
    candidates : int
        How many designs were simulated.
    """

    kind: str
    fmu: str
    options: dict[str, float]
    parameters: dict[str, float]
    prediction: Prediction
    candidates: int


class _ModelPlant:
    """The identified model as a plant of :func:`simulate_loop` (``theta`` = y − y_eq)."""

    def __init__(self, model: PlantModel, y0: float):
        A, B, C = model.state_space()
        x0 = np.array([y0 - model.y_eq] + ([model.v0] if model.order == 2 else []))
        self._stepper = ZOHStepper(A, B, C, x0=x0)

    def step(self, u: float, h: float) -> None:
        self._stepper.step(u, h)

    @property
    def theta(self) -> float:
        return float(self._stepper.state[0])


def _pd_gains(model: PlantModel, omega_n: float, zeta: float, omega_f: float) -> dict[str, float]:
    if model.order == 1:  # u = Kp (b r - y): pole a0 - b Kp placed at -omega_n
        kp = (omega_n + model.a0) / model.b
        if kp * model.b <= 0:
            raise ValueError("pole below the plant's own")
        return {"Kp": kp, "Kd": 0.0, "omega_f": omega_f, "b": omega_n / (model.b * kp),
                "c": 0.0}
    return pd_pole_placement(SecondOrderModel(model.a0, model.a1, model.b), omega_n, zeta,
                             omega_f)


def _controller(kind: str, model: PlantModel, options: dict[str, float],
                limit: float) -> tuple[Controller, dict[str, float]]:
    """Build the controller model and its FMU parameters for one candidate."""
    if kind == "pd":
        from twodof.models.pd import PDController, PDGains

        values = _pd_gains(model, options["omega_n"], options["zeta"], options["omega_f"])
        return PDController(PDGains(**values)), values
    from twodof.design.cnf_design import cnf_gains, design_cnf_model
    from twodof.design.named_designs import _pair
    from twodof.models.cnf import STRUCTURED_NAMES, CNFController

    A, B, C = SecondOrderModel(model.a0, model.a1, model.b).state_space()
    design = design_cnf_model(A, B, C, poles=_pair(options["omega_n"], options["zeta"]),
                              L_R=options["L_R"], filter_zero_tc=1e-3, filter_pole_tc=1e-3)
    gains = cnf_gains(design, beta=options.get("beta", 0.0), alpha=options.get("alpha", 1.0),
                      u_limit=limit)
    values = {STRUCTURED_NAMES[f.name]: float(getattr(gains, f.name)) for f in fields(gains)}
    return CNFController(gains), values


def predict(kind: str, model: PlantModel, options: dict[str, float], spec: Spec,
            y0: float) -> tuple[Prediction, dict[str, float]]:
    """Simulate one candidate on the model: its figures and FMU parameters.

    Parameters
    ----------
    kind : str
        ``pd``, ``linear`` or ``cnf``.
    model : PlantModel
        The plant (SI units).
    options : dict
        The design's free parameters.
    spec : Spec
        The specs (step size, rate, limit).
    y0 : float
        Output where the loop starts [SI unit of y] (the test's initial output).
    """
    T = 1.0 / spec.rate
    horizon = 2.5 * spec.settling
    n = max(10, math.ceil(horizon / T))
    controller, values = _controller(kind, model, options, spec.limit)
    r = np.full(n + 1, y0 - model.y_eq + spec.step)
    trace = simulate_loop(_ModelPlant(model, y0), controller, r, T,
                          u_min=-spec.limit, u_max=spec.limit, resolution=0.0,
                          delay=round(model.delay / T))
    if not (np.isfinite(trace.y).all() and np.isfinite(trace.u).all()):
        return Prediction(math.inf, math.inf, math.inf), values
    m = step_metrics(T * np.arange(n + 1), trace.y, r, trace.u)
    settling = m.settling_time if math.isfinite(m.settling_time) else math.inf
    return Prediction(settling, 100.0 * m.overshoot, m.peak_effort), values


def _damping_for(overshoot: float) -> float:
    """ζ of a second-order pair with the given overshoot [%] (1 for none)."""
    if overshoot <= 0:
        return 1.0
    x = math.log(overshoot / 100.0)
    return min(1.0, -x / math.sqrt(math.pi**2 + x**2))


def _candidates(kind: str, model: PlantModel, spec: Spec) -> list[dict[str, float]]:
    nyquist = math.pi * spec.rate
    w_max = min(40.0 / spec.settling, nyquist / 4)
    w_min = 1.0 / spec.settling
    if w_max <= w_min:
        raise TuningError(f"the rate {spec.rate:g} Hz is too slow for a {spec.settling:g} s "
                          f"settling time")
    omegas = np.geomspace(w_min, w_max, 28)
    z_spec = _damping_for(OVERSHOOT_MARGIN * spec.overshoot)
    if kind == "pd":
        zetas = sorted({round(z, 3) for z in (z_spec, 0.7, 0.8, 0.9, 1.0, 1.2) if z >= 0.5})
        return [{"omega_n": float(w), "zeta": z, "omega_f": float(min(10 * w, nyquist / 2))}
                for z in zetas for w in omegas]
    zetas = sorted({round(min(z, 0.95), 3) for z in (z_spec, 0.7, 0.8, 0.9, 0.95)
                    if z >= 0.5})
    linear = [{"omega_n": float(w), "zeta": z, "L_R": float(model.a1 + 5 * w)}
              for z in zetas for w in omegas]
    if kind == "linear":
        return linear
    # CNF: a lightly damped linear part (fast rise) whose damping the nonlinear part raises
    # as the output nears the target; beta and alpha on logarithmic grids
    return [{"omega_n": float(w), "zeta": z, "L_R": float(model.a1 + 5 * w), "beta": b,
             "alpha": a}
            for z in (0.3, 0.45, 0.6, 0.75) for w in omegas[::3]
            for b in (0.005, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0) for a in (1.0, 4.0, 16.0)]


def tune_controller(model: PlantModel, kind: str, spec: Spec, y0: float) -> TunedController:
    """Search the design of ``kind`` that meets ``spec`` on ``model`` with the gentlest input.

    Parameters
    ----------
    model : PlantModel
        The identified plant in SI units (:meth:`PlantModel.to_si`).
    kind : str
        ``pd``, ``linear`` or ``cnf`` (the last two need a second-order structure).
    spec : Spec
        Settling time, overshoot, input limit, step size and rate.
    y0 : float
        Output where the loop starts [SI unit of y].

    Returns
    -------
    TunedController
        The design, its FMU parameters and its predicted figures.

    Raises
    ------
    TuningError
        An unknown kind, a structure the kind cannot control, or no candidate meeting the
        specs with margin (the message gives the closest one and what to relax).
    """
    if kind not in CONTROLLERS:
        raise TuningError(f"unknown controller {kind!r} (known: {', '.join(CONTROLLERS)})")
    if kind != "pd" and model.order != 2:
        raise TuningError(f"the {kind} controller needs a second-order model; the plant was "
                          f"identified as {model.structure} (use --controller pd)")
    best: tuple[float, Prediction, dict[str, float], dict[str, float]] | None = None
    closest: tuple[float, Prediction] | None = None
    candidates = _candidates(kind, model, spec)
    for options in candidates:
        try:
            prediction, values = predict(kind, model, options, spec, y0)
        except ValueError:  # a pole placement this plant cannot take (K_p <= 0, ...)
            continue
        if prediction.meets(spec, SETTLING_MARGIN, OVERSHOOT_MARGIN):
            if best is None or prediction.peak_effort < best[0]:
                best = (prediction.peak_effort, prediction, options, values)
        else:
            miss = max(prediction.settling_time / spec.settling,
                       prediction.peak_effort / spec.limit)
            if closest is None or miss < closest[0]:
                closest = (miss, prediction)
    if best is None:
        near = (f"; the closest settles in {closest[1].settling_time:.4g} s with "
                f"{closest[1].overshoot:.3g} % overshoot and |u| up to "
                f"{closest[1].peak_effort:.4g}" if closest else "")
        raise TuningError(
            f"no {kind} controller meets settling <= {spec.settling:g} s, overshoot <= "
            f"{spec.overshoot:g} % and |u| <= {spec.limit:g} for a step of {spec.step:g} at "
            f"{spec.rate:g} Hz ({len(candidates)} designs tried{near}): relax --settling, "
            f"raise --limit or --rate, or take a smaller --reference")
    _, prediction, options, values = best
    return TunedController(kind, CONTROLLERS[kind], dict(options), values, prediction,
                           len(candidates))
