"""Identify a low-order model of any plant FMU by running a test through the master.

The plant runs alone, from its own initial state, with a test signal on the chosen input:
a ``step`` at 10 % of the test, a ``pulse`` (up at 10 %, back to zero at 50 %: an
integrating plant comes to rest again) or a ``chirp`` (a sine sweeping from 1/duration to
1/(20 period) Hz, held over each period). :func:`identify_model` fits the structures of
:mod:`twodof.design.identification` to the recorded response and converts the chosen model
to SI units with the FMU's own unit definitions. :func:`identify_plant` keeps the earlier
second-order fit (:func:`twodof.design.second_order.fit_second_order`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twodof.choices import TESTS
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Source, Step, Table
from twodof.cosim.unit_conversion import UnitDefinition
from twodof.design.identification import STRUCTURES, PlantModel, identify_structure
from twodof.design.second_order import SecondOrderModel, fit_second_order
from twodof.errors import ConfigError, did_you_mean

__all__ = ["MAX_SAMPLES", "MIN_SAMPLES", "TESTS", "Identified", "TestResponse",
           "check_test_settings", "identify_model", "identify_plant", "run_test"]


@dataclass(frozen=True)
class TestResponse:
    """One test of a plant FMU: the samples and the units its ports declare.

    Attributes
    ----------
    t, u, y : ndarray, shape (N,)
        [s] times; input held over ``[t_k, t_k+1)``; output at ``t_k`` (plant units).
    input_unit, output_unit : UnitDefinition or None
        The ports' units as the FMU defines them (None: no unit or no definition).
    input_unit_name, output_unit_name : str or None
        The names the ports declare.
    input_range : (float or None, float or None)
        The input's declared ``min``, ``max``.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    input_unit: UnitDefinition | None
    output_unit: UnitDefinition | None
    input_unit_name: str | None
    output_unit_name: str | None
    input_range: tuple[float | None, float | None]


#: Fewest samples a test must have for a fit, and most (the fit holds a few copies of them).
MIN_SAMPLES, MAX_SAMPLES = 10, 10_000_000


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) \
        and math.isfinite(value)


def check_test_settings(test: str, amplitude: float, duration: float, period: float,
                        step_time: float | None = None, max_delay: float = 0.0,
                        min_fit: float = 95.0) -> None:
    """Check an identification test's settings before anything runs; one line each.

    Parameters
    ----------
    test, amplitude, duration, period, step_time
        As for :func:`run_test`.
    max_delay, min_fit
        As for :func:`identify_model`.

    Raises
    ------
    ConfigError
        Naming the command-line option: a non-finite or zero amplitude, a duration that is
        not a whole number (from :data:`MIN_SAMPLES` to :data:`MAX_SAMPLES`) of periods, a
        step time outside the test, a negative or too long dead time, a fit outside
        (0, 100] %.
    """
    if test not in TESTS:
        raise ConfigError(f"unknown test (known: {', '.join(TESTS)})"
                          f"{did_you_mean(str(test), TESTS)}", key="--test", value=test)
    if not (_finite(amplitude) and amplitude != 0):
        raise ConfigError("must be a finite number, not 0", key="--amplitude", value=amplitude)
    for key, value in (("--period", period), ("--duration", duration)):
        if not (_finite(value) and value > 0):
            raise ConfigError("must be a finite number > 0", key=key, value=value)
    samples = duration / period
    if not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise ConfigError(f"is {samples:.3g} periods of {period:g} s; a test needs "
                          f"{MIN_SAMPLES} to {MAX_SAMPLES:.0e} samples", key="--duration",
                          value=duration)
    if abs(samples - round(samples)) > 1e-9 * samples:
        raise ConfigError(f"must be a whole number of periods ({period:g} s): {samples:.9g} "
                          f"is not", key="--duration", value=duration)
    if step_time is not None:
        if test != "step":
            raise ConfigError(f"is for the step test, not {test!r}", key="--step-time",
                              value=step_time)
        if not (_finite(step_time) and 0 <= step_time < duration - period):
            raise ConfigError(f"must be inside the test: 0 <= t < {duration - period:g} s "
                              "(the duration less one period)", key="--step-time",
                              value=step_time)
    if not (_finite(max_delay) and 0 <= max_delay <= 0.5 * duration):
        raise ConfigError(f"must be from 0 to half the test ({0.5 * duration:g} s)",
                          key="--max-delay", value=max_delay)
    if not (_finite(min_fit) and 0 < min_fit <= 100):
        raise ConfigError("must be a percentage in (0, 100]", key="--min-fit", value=min_fit)


def _test_source(test: str, amplitude: float, duration: float, period: float,
                 step_time: float | None = None) -> Source:
    if test == "step":
        return Step(amplitude, time=0.1 * duration if step_time is None else step_time)
    if test == "pulse":
        return Table((0.0, 0.1 * duration, 0.5 * duration), (0.0, amplitude, 0.0),
                     interpolation="hold")
    if test == "chirp":
        n = max(2, round(duration / period))
        t = period * np.arange(n)
        f0, f1 = 1.0 / duration, 1.0 / (20.0 * period)
        phase = 2 * math.pi * (f0 * t + 0.5 * (f1 - f0) / duration * t**2)
        return Table(tuple(float(v) for v in t), tuple(float(v) for v in amplitude
                                                       * np.sin(phase)), interpolation="hold")
    raise ConfigError(f"unknown test (known: {', '.join(TESTS)}){did_you_mean(test, TESTS)}",
                      key="--test", value=test)


def _test_master(fmu: Path | str, input_name: str, output_name: str, source: Source,
                 duration: float, period: float,
                 parameters: Mapping[str, Any] | None) -> tuple[Master, str]:
    """Check the loop of the plant alone driven by ``source``; return it and the column."""
    loop = Loop(
        components=[Component("plant", Path(fmu), "plant", period, dict(parameters or {}),
                              key="identify.plant")],
        connections=[Connection("u", f"plant.{input_name}", key="--input")],
        step=period, stop_time=duration, sources={"u": source},
    )
    try:
        master = Master(loop)  # checks the input and the parameters
    except ConfigError as exc:
        if exc.key != "--input.to":
            raise
        raise ConfigError(exc.reason, key="--input", value=input_name) from None
    column = f"plant.{output_name}"
    if column not in master.record_columns:
        outputs = [c.partition(".")[2] for c in master.record_columns if c.startswith("plant.")]
        raise ConfigError(f"FMU {Path(fmu).name} has no output {output_name!r} (outputs: "
                          f"{', '.join(outputs) or 'none'}){did_you_mean(output_name, outputs)}",
                          key="--output", value=output_name)
    return master, column


def run_test(fmu: Path | str, input_name: str, output_name: str, *, test: str = "step",
             amplitude: float, duration: float, period: float,
             parameters: Mapping[str, Any] | None = None,
             step_time: float | None = None) -> TestResponse:
    """Run one test of the plant FMU alone through the master.

    Parameters
    ----------
    fmu : Path or str
        Any FMI 2.0 co-simulation FMU.
    input_name, output_name : str
        Its input and output variables.
    test : {"step", "pulse", "chirp"}
        The test signal (see the module docstring).
    amplitude : float
        Height of the test signal, in the input's unit.
    duration, period : float
        [s] Length of the test and communication step.
    parameters : mapping, optional
        Parameters or start values for the FMU.
    step_time : float, optional
        [s] When a step test's step comes (default 10 % of the test).

    Returns
    -------
    TestResponse
        The samples and units.

    Raises
    ------
    ConfigError
        Before anything runs, for a name the FMU does not have (input or output, with "did
        you mean"), as the master checks every name of a loop, or a bad test setting.
    """
    check_test_settings(test, amplitude, duration, period, step_time)
    master, column = _test_master(fmu, input_name, output_name,
                                  _test_source(test, amplitude, duration, period, step_time),
                                  duration, period, parameters)
    desc = master.descriptions["plant"]
    u_var = desc.variables[master.real_name("plant", input_name)]
    y_var = desc.variables[master.real_name("plant", output_name)]
    limits = (u_var.minimum if math.isfinite(u_var.minimum) else None,
              u_var.maximum if math.isfinite(u_var.maximum) else None)
    frame = master.run()
    # row k holds u(t_k), the input applied over [t_k, t_k+1)
    return TestResponse(frame["time"].to_numpy(), frame["u"].to_numpy(),
                        frame[column].to_numpy(), desc.units.get(u_var.unit or ""),
                        desc.units.get(y_var.unit or ""), u_var.unit, y_var.unit, limits)


@dataclass(frozen=True)
class Identified:
    """An identified plant: the chosen model in the plant's and in SI units.

    Attributes
    ----------
    model : PlantModel
        In the FMU's units.
    si : PlantModel
        In the SI units of the same dimensions (deg → rad, rpm → rad/s).
    candidates : list of PlantModel
        Every structure fitted (plant units).
    response : TestResponse
        The test it was fitted to.
    """

    model: PlantModel
    si: PlantModel
    candidates: list[PlantModel]
    response: TestResponse


def identify_model(fmu: Path | str, input_name: str, output_name: str, *,
                   test: str = "step", amplitude: float, duration: float, period: float,
                   structures: Sequence[str] = STRUCTURES, max_delay: float = 0.0,
                   min_fit: float = 95.0, parameters: Mapping[str, Any] | None = None,
                   step_time: float | None = None) -> Identified:
    """Test the plant FMU, choose a model structure, and express it in plant and SI units.

    Parameters
    ----------
    fmu, input_name, output_name, test, amplitude, duration, period, parameters, step_time
        As for :func:`run_test`.
    structures : sequence of str
        Candidate structures (:data:`twodof.choices.STRUCTURES`).
    max_delay : float
        [s] Largest input dead time searched.
    min_fit : float
        [%] Smallest acceptable fit.

    Returns
    -------
    Identified
        The model, its SI form, all candidates and the test.

    Raises
    ------
    ConfigError
        A bad name or setting (before anything runs).
    IdentificationError
        A poor fit or an uninformative test (one line).
    """
    check_test_settings(test, amplitude, duration, period, step_time, max_delay, min_fit)
    response = run_test(fmu, input_name, output_name, test=test, amplitude=amplitude,
                        duration=duration, period=period, parameters=parameters,
                        step_time=step_time)
    model, candidates = identify_structure(response.t, response.u, response.y,
                                           structures=structures, max_delay=max_delay,
                                           min_fit=min_fit)
    model = _named_units(model, response)
    si = model.to_si(response.output_unit, response.input_unit)
    return Identified(model, si, [_named_units(c, response) for c in candidates], response)


def _named_units(model: PlantModel, response: TestResponse) -> PlantModel:
    from dataclasses import replace

    return replace(model, y_unit=response.output_unit_name, u_unit=response.input_unit_name)


def identify_plant(fmu: Path | str, input_name: str, output_name: str, *, amplitude: float,
                   step_time: float, duration: float, period: float,
                   parameters: Mapping[str, Any] | None = None) -> SecondOrderModel:
    """Run a step test on ``fmu`` and fit ``y'' = a1 y' + a0 (y − y_eq) + b u``.

    The step comes at ``step_time`` [s]; otherwise as :func:`run_test`. Returns the
    :class:`~twodof.design.second_order.SecondOrderModel` (equation error, plant units).
    """
    master, column = _test_master(fmu, input_name, output_name,
                                  Step(amplitude, time=step_time), duration, period, parameters)
    frame = master.run()
    # row k holds u(t_k), applied over [t_k, t_k+1); the fit expects in row k the input of
    # the step that ended at t_k, i.e. u shifted by one
    u = frame["u"].to_numpy()
    return fit_second_order(frame["time"].to_numpy(), [0.0, *u[:-1]],
                            frame[column].to_numpy())
