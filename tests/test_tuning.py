"""Tier 1: tuning PD, linear 2DOF and CNF controllers to time-domain specs on a model.

The prediction is checked against an independent closed-form result where one exists
(a pole placement's closed loop), and the chosen designs against the specs they were tuned
for; infeasible specs must be refused in one line with the closest candidate.
"""

from __future__ import annotations

import numpy as np
import pytest

from twodof.design.identification import PlantModel
from twodof.design.tuning import (
    OVERSHOOT_MARGIN,
    SETTLING_MARGIN,
    Spec,
    TuningError,
    predict,
    tune_controller,
)

MOTOR = PlantModel("integrator_lag", 0.0, -20.0, 300.0, 0.218)  # rad/V, tau = 50 ms
MASS = PlantModel("second_order", -10004.5, -9.0, 1.0, -0.5)  # starts 0.5 m from rest


@pytest.mark.parametrize("kind", ["pd", "linear", "cnf"])
def test_the_tuned_design_meets_the_specs_with_margin_on_the_model(kind: str) -> None:
    spec = Spec(settling=0.3, overshoot=2.0, limit=10.0, step=0.5, rate=1000.0)
    tuned = tune_controller(MOTOR, kind, spec, y0=0.218)
    p = tuned.prediction
    assert p.settling_time <= SETTLING_MARGIN * 0.3
    assert p.overshoot <= OVERSHOOT_MARGIN * 2.0 + 1e-9
    assert p.peak_effort <= 10.0
    assert tuned.fmu == ("PDController" if kind == "pd" else "CNFController")
    if kind == "linear":
        assert tuned.parameters["beta"] == 0.0
    if kind == "cnf":
        assert tuned.parameters["beta"] > 0.0  # the nonlinear part is used
    # re-predicting the chosen options reproduces the figures exactly (deterministic)
    again, values = predict(kind, MOTOR, tuned.options, spec, 0.218)
    assert again == p and values == tuned.parameters


def test_the_pd_prediction_matches_the_placed_poles() -> None:
    # a slow, well-sampled loop behaves as the continuous pole placement: the 2 % settling
    # time of s^2 + 2 zeta w s + w^2 with zeta = 1 (no overshoot) solves
    # (1 + w t) exp(-w t) = 0.02, i.e. w t = 5.8335
    spec = Spec(settling=1.0, overshoot=0.0, limit=np.inf, step=1.0, rate=10000.0)
    options = {"omega_n": 10.0, "zeta": 1.0, "omega_f": 1e4}
    prediction, values = predict("pd", MOTOR, options, spec, MOTOR.y_eq)
    # the set-point weight b places a zero-free loop; the sampling (0.1 ms) and the
    # derivative filter (1e4 rad/s) shift the response by well under 1 %
    assert prediction.settling_time == pytest.approx(0.58335, rel=0.01)
    assert prediction.overshoot < 0.01
    assert values["Kp"] == pytest.approx(100.0 / 300.0, rel=1e-12)


def test_a_stiff_plant_starting_off_its_rest_position() -> None:
    spec = Spec(settling=0.1, overshoot=5.0, limit=5000.0, step=-0.4, rate=1000.0)
    tuned = tune_controller(MASS, "pd", spec, y0=0.0)
    assert tuned.prediction.settling_time <= 0.08
    # holding 0.1 m off rest takes 0.1 * 10004.5 N; the transient more, within the limit
    assert 1000.0 < tuned.prediction.peak_effort <= 5000.0


def test_infeasible_specs_are_refused_with_the_closest_candidate() -> None:
    spec = Spec(settling=0.005, overshoot=1.0, limit=1.0, step=0.5, rate=1000.0)
    with pytest.raises(TuningError) as info:
        tune_controller(MOTOR, "pd", spec, y0=0.218)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("no pd controller meets settling <= 0.005 s, overshoot <= 1 % "
                              "and |u| <= 1 for a step of 0.5 at 1000 Hz")
    assert "relax --settling, raise --limit or --rate" in message


def test_wrong_kinds_structures_and_specs_are_refused() -> None:
    spec = Spec(settling=0.3, overshoot=2.0, limit=10.0, step=0.5, rate=1000.0)
    with pytest.raises(TuningError, match="unknown controller 'pid'"):
        tune_controller(MOTOR, "pid", spec, y0=0.0)
    lag = PlantModel("first_order", -5.0, 0.0, 3.0, 0.0)
    with pytest.raises(TuningError, match="the cnf controller needs a second-order model"):
        tune_controller(lag, "cnf", spec, y0=0.0)
    pd = tune_controller(lag, "pd", spec, y0=0.0)  # a first-order plant: P with weight
    assert pd.parameters["Kd"] == 0.0 and pd.prediction.overshoot == 0.0
    for bad in (dict(settling=0.0), dict(overshoot=-1.0), dict(step=0.0),
                dict(rate=float("nan"))):
        with pytest.raises(TuningError, match="must be finite"):
            Spec(**{**dict(settling=0.3, overshoot=2.0, limit=10.0, step=0.5, rate=1000.0),
                    **bad})
