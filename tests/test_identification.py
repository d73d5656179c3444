"""Tier 1: structure identification and its SI conversion, against exact responses.

The responses come from :class:`twodof.models.linear.ZOHStepper` (exact discretization of
the continuous model for a held input, written independently of
:func:`twodof.design.identification.simulate_model`), so a correct fit recovers the
coefficients to the solver's tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twodof.cosim.unit_conversion import UnitDefinition
from twodof.design.identification import (
    IdentificationError,
    PlantModel,
    fit_structure,
    identify_structure,
    simulate_model,
)
from twodof.models.linear import ZOHStepper

H = 1e-3
N = 2000
T = H * np.arange(N)
U = np.where(T >= 0.1, 2.0, 0.0)  # a step at 0.1 s, held over each sample


def _response(model: PlantModel, y0: float, u: np.ndarray = U) -> np.ndarray:
    """Return the exact sampled output of ``model`` from ``y0`` (and v0), by ZOHStepper."""
    A, B, C = model.state_space()
    x0 = np.array([y0 - model.y_eq] + ([model.v0] if model.order == 2 else []))
    stepper = ZOHStepper(A, B, C, x0=x0)
    lag = round(model.delay / H)
    y = np.empty(u.size)
    for k in range(u.size):
        y[k] = stepper.state[0] + model.y_eq
        stepper.step(float(u[k - lag]) if k >= lag else 0.0, H)
    return y


CASES = [
    # a DC motor in degrees with a sensor offset: integrator + lag; the datum is y(0)
    (PlantModel("integrator_lag", 0.0, -20.0, 300.0, 12.5), 12.5),
    # OpenModelica's mass-damper: stiff, lightly damped, starts 0.5 from rest
    (PlantModel("second_order", -10000.0, -9.0, 1.0, -0.5), 0.0),
    (PlantModel("first_order", -5.0, 0.0, 3.0, 1.0), 1.0),
    (PlantModel("integrator", 0.0, 0.0, 3.0, 1.0), 1.0),
    # undamped, moving at the start
    (PlantModel("second_order", -2.0, 0.0, 1.0, 0.0, v0=1.0), 0.5),
]


def test_simulate_model_equals_an_independent_exact_discretization() -> None:
    model = PlantModel("second_order", -400.0, -6.0, 2.0, 0.3, v0=0.5, delay=0.004)
    # both are the exact ZOH solution; they differ by rounding (1e-13 of a response of ~1)
    assert simulate_model(model, U, H, 0.0) == pytest.approx(_response(model, 0.0),
                                                             abs=1e-12)


@pytest.mark.parametrize(("true", "y0"), CASES, ids=[c[0].structure for c in CASES])
def test_the_simplest_exact_structure_is_chosen_and_its_coefficients_recovered(
        true: PlantModel, y0: float) -> None:
    y = _response(true, y0)
    model, candidates = identify_structure(T, U, y)
    assert model.structure == true.structure
    assert [c.structure for c in candidates] == ["integrator", "first_order",
                                                 "integrator_lag", "second_order"]
    assert model.fit > 99.9999
    # output-error least squares on exact data: the coefficients to ~1e-8 relative (the
    # solver's tolerances are 1e-12 on a cost that is flat to that depth)
    for name in ("a0", "a1", "b", "y_eq", "v0"):
        assert getattr(model, name) == pytest.approx(getattr(true, name), rel=1e-7,
                                                     abs=1e-7), name
    if true.integrating:
        assert model.a0 == 0.0 and model.y_eq == y0  # the offset is the initial output


def test_a_dead_time_is_found_when_searched() -> None:
    true = PlantModel("integrator_lag", 0.0, -20.0, 300.0, 12.5, delay=0.005)
    y = _response(true, 12.5)
    model, _ = identify_structure(T, U, y, max_delay=0.02)
    assert model.structure == "integrator_lag" and model.delay == pytest.approx(0.005)
    assert model.b == pytest.approx(300.0, rel=1e-7)
    without, _ = identify_structure(T, U, y, structures=("integrator_lag",), min_fit=0.0)
    assert without.fit < model.fit  # not searched: a worse fit


def test_a_poor_fit_is_refused_in_one_line() -> None:
    # a relay-like plant: the output follows the sign of a sine input, no low-order model
    u = np.sin(2 * np.pi * 3 * T)
    y = np.cumsum(np.sign(u) * np.abs(u) ** 0.2) * H + 0.3 * np.sign(np.sin(2 * np.pi * 7 * T))
    with pytest.raises(IdentificationError) as info:
        identify_structure(T, u, y)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("poor fit: the best structure (")
    assert "95 % is needed" in message


def test_uninformative_tests_are_refused() -> None:
    with pytest.raises(IdentificationError, match="the input never changes"):
        fit_structure("second_order", T, np.zeros(N), np.ones(N))
    with pytest.raises(IdentificationError, match="the output never changes"):
        fit_structure("second_order", T, U, np.ones(N))
    with pytest.raises(IdentificationError, match="non-finite"):
        fit_structure("second_order", T, U, np.full(N, np.nan))
    with pytest.raises(IdentificationError, match="unknown structure 'third_order'"):
        identify_structure(T, U, np.ones(N), structures=("third_order",))


def test_si_conversion_uses_the_unit_factors() -> None:
    deg = UnitDefinition("deg", (0, 0, 0, 0, 0, 0, 0, 1), math.pi / 180)
    mv = UnitDefinition("mV", (1, 2, -3, -1, 0, 0, 0, 0), 1e-3)
    model = PlantModel("integrator_lag", 0.0, -20.0, 17188.733853924696, 12.5, v0=2.0,
                       y_unit="deg", u_unit="mV")
    si = model.to_si(deg, mv)
    # y_SI = (pi/180) y, u_SI = 1e-3 u: b_SI = b (pi/180) / 1e-3; poles unchanged
    assert si.b == pytest.approx(17188.733853924696 * math.pi / 180 / 1e-3, rel=1e-15)
    assert si.a1 == -20.0 and si.a0 == 0.0
    assert si.y_eq == pytest.approx(12.5 * math.pi / 180, rel=1e-15)
    assert si.v0 == pytest.approx(2.0 * math.pi / 180, rel=1e-15)
    assert (si.y_unit, si.u_unit) == ("rad", "V")
    # an input unit with an offset would need a bias: refused
    offset_unit = UnitDefinition("degC", (0, 0, 0, 0, 1, 0, 0, 0), 1.0, 273.15)
    with pytest.raises(IdentificationError, match="has an offset"):
        model.to_si(deg, offset_unit)


def test_derived_figures_only_where_they_mean_something() -> None:
    stable = PlantModel("second_order", -400.0, -6.0, 2.0, 0.0)
    assert stable.natural_frequency == 20.0 and stable.damping_ratio == pytest.approx(0.15)
    assert stable.static_gain == pytest.approx(2.0 / 400.0)
    motor = PlantModel("integrator_lag", 0.0, -20.0, 300.0, 0.0)
    assert math.isnan(motor.natural_frequency) and math.isnan(motor.static_gain)
    assert motor.time_constant == pytest.approx(0.05)
    unstable = PlantModel("second_order", 4.0, -1.0, 1.0, 0.0)
    assert math.isnan(unstable.natural_frequency) and math.isnan(unstable.static_gain)
