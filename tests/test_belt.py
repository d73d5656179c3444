"""Seed 000 components in every tier: numerics, slaves in-process, FMUs and the master."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import cont2discrete, dlsim, tf2ss

from model_calls import sample
from slave_helpers import get_reals, make_slave, set_reals
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import SCurve, Step
from twodof.fmu.slaves import twodof_belt_servo_plant as belt_slave
from twodof.fmu.slaves import twodof_switching2dof_controller as switching_slave
from twodof.models.belt import BeltParameters, BeltServoPlant, belt_variant
from twodof.models.filters import TustinFilter, proper_coefficients
from twodof.models.saturation import quantize, saturate
from twodof.models.switching import STRUCTURES, Switching2DOFController, SwitchingGains

H = 1e-4  # the 10 kHz default rate
COUNTS = 2**20
CTRL = switching_slave.Switching2DOFController.parameters
DEFAULT_GAINS = SwitchingGains(
    K_num=tuple(p.start for p in CTRL if p.name.startswith("K.num")),
    K_den=tuple(p.start for p in CTRL if p.name.startswith("K.den")),
    C_P=next(p.start for p in CTRL if p.name == "C_P"),
    C_I=next(p.start for p in CTRL if p.name == "C_I"),
)


# -- tier 1: numerics --------------------------------------------------------------------

@pytest.mark.parametrize("order", [0, 1, 2, 3, 4])
def test_tustin_filter_equals_scipy_bilinear_discretization(order: int) -> None:
    rng = np.random.default_rng(order)
    den = np.poly(-rng.uniform(0.1, 2000.0, order)) if order else np.array([1.0])
    num = rng.normal(size=order + 1) * np.abs(den).max()
    f = TustinFilter(num, den)
    u = rng.normal(size=500)
    y = np.array([f.update(v, H) for v in u])
    if order == 0:
        expected = num[0] / den[0] * u
    else:
        A, B, C, D = tf2ss(num, den)
        Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, D), H, method="bilinear")
        expected = dlsim((Ad, Bd, Cd, Dd, H), u)[1].ravel()
    # an independent implementation of the same rule: equal up to rounding of the
    # different realizations (relative to the output scale)
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-10 * np.abs(expected).max())


def test_proper_coefficients_strip_padding_and_reject_bad_input() -> None:
    num, den = proper_coefficients([0.0, 0.0, 2.0, 4.0], [0.0, 2.0, 1.0, 0.0])
    # order 2 after stripping: both of length 3, denominator monic
    np.testing.assert_array_equal(num, [0.0, 1.0, 2.0])
    np.testing.assert_array_equal(den, [1.0, 0.5, 0.0])
    with pytest.raises(ValueError, match="improper"):
        proper_coefficients([1.0, 0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="denominator is zero"):
        proper_coefficients([1.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        proper_coefficients([math.nan], [1.0])


def test_rigid_belt_matches_the_closed_form_first_order_response() -> None:
    p = BeltParameters()
    plant = BeltServoPlant(p)
    i, d, t_end = 2.0, 0.3, 0.5
    n = 500
    for _ in range(n):
        plant.step(i, d, t_end / n)
    tau = p.J / p.B
    omega_inf = (p.K_t * i - d) / p.B
    expected = omega_inf * (1 - math.exp(-t_end / tau))
    assert plant.omega == pytest.approx(expected, rel=1e-12)  # exact ZOH: rounding only
    theta = omega_inf * (t_end - tau * (1 - math.exp(-t_end / tau)))
    assert plant.theta == pytest.approx(theta, rel=1e-12)


@pytest.mark.parametrize("name, hz", [("tight", 100.0), ("loose", 60.0)])
def test_two_mass_belt_resonates_where_documented(name: str, hz: float) -> None:
    p = belt_variant(name)
    A, _, _ = p.state_space()
    poles = np.linalg.eigvals(A)
    oscillatory = poles[np.abs(poles.imag) > 1.0]
    # undamped resonance sqrt(k J / (J_m J_l)) within 0.5 % of the documented frequency
    # (the stiffness is rounded to 3 digits), and |pole| equals it for a viscous belt
    assert p.resonance / (2 * math.pi) == pytest.approx(hz, rel=5e-3)
    assert np.abs(oscillatory[0]) == pytest.approx(p.resonance, rel=0.02)
    # constant current: both masses end at the same speed K_t i / (B_m + B_l)
    plant = BeltServoPlant(p)
    for _ in range(200):
        plant.step(1.0, 0.0, 0.5)  # 100 s = 26 time constants J/B
    # 1e-7: the 0.5 s steps need ~17 squarings of exp(A h) with |A h| ~ 1e5 (stiff belt),
    # whose rounding grows to ~1e-8 relative; the transient itself is below 1e-11
    assert plant.omega == pytest.approx(p.K_t / p.B, rel=1e-7)
    assert plant.omega_load == pytest.approx(p.K_t / p.B, rel=1e-7)


def _nominal_loop(structure: int, n: int = 3000) -> np.ndarray:
    """Discrete loop with P = Pn, no quantization: motor speed samples."""
    ctrl = Switching2DOFController(SwitchingGains(**{**DEFAULT_GAINS.__dict__,
                                                   "structure": structure}))
    plant = BeltServoPlant(BeltParameters())
    r = SCurve(100.0, 0.2)(H * np.arange(n))
    y = np.empty(n)
    for k in range(n):
        y[k] = plant.omega
        plant.step(sample(ctrl, float(r[k]), y[k], H), 0.0, H)
    return y


def test_tdof_structures_coincide_when_the_plant_equals_the_nominal_model() -> None:
    ys = {name: _nominal_loop(code) for name, code in STRUCTURES.items()}
    # with P = Pn the internal loop sees y = y_ref at every sample, so u_ref drives all
    # three TDOF structures identically; only rounding separates them (1e-9 of 100 rad/s)
    for name in ("reference_feedforward", "dynamic_switching"):
        np.testing.assert_allclose(ys[name], ys["double_loop"], rtol=0, atol=1e-7)
    assert np.abs(ys["sdof"] - ys["double_loop"]).max() > 1.0  # SDOF tracks differently


def test_switching_state_round_trip_reproduces_the_run() -> None:
    ctrl = Switching2DOFController(DEFAULT_GAINS)
    for k in range(50):
        sample(ctrl, 1.0, 0.1 * k, H)
    saved = ctrl.get_state()
    tail = [sample(ctrl, 1.0, 0.3, H) for _ in range(20)]
    other = Switching2DOFController(DEFAULT_GAINS)
    other.set_state(saved)
    assert [sample(other, 1.0, 0.3, H) for _ in range(20)] == tail


def test_switching_gains_reject_bad_values() -> None:
    base = DEFAULT_GAINS.__dict__
    with pytest.raises(ValueError, match="omega_psi"):
        SwitchingGains(**{**base, "omega_psi": 0.0})
    with pytest.raises(ValueError, match="structure"):
        SwitchingGains(**{**base, "structure": 7})
    with pytest.raises(ValueError, match="finite"):
        SwitchingGains(**{**base, "C_P": math.nan})


# -- tier 2: slaves in-process -----------------------------------------------------------

def test_belt_plant_slave_saturates_current_and_derives_speed_from_the_encoder() -> None:
    slave = make_slave(belt_slave.BeltServoPlant, belt=1)
    q = 2 * math.pi / COUNTS
    set_reals(slave, i=100.0, tau_load=0.0)
    model = BeltServoPlant(belt_variant("tight"))
    previous = 0.0
    for k in range(50):
        slave.do_step(k * H, H)
        model.step(37.94, 0.0, H)
        i_applied, theta, omega, exact = get_reals(slave, "i_applied", "theta", "omega",
                                              "omega_exact")
        assert i_applied == 37.94
        assert exact == model.omega  # same model code: identical
        assert theta == quantize(model.theta, q)
        assert omega == pytest.approx((theta - previous) / H, rel=0, abs=1e-9)
        previous = theta


def test_belt_plant_slave_custom_belt_and_exact_encoder() -> None:
    slave = make_slave(belt_slave.BeltServoPlant, belt=3, k_belt=300.0, c_belt=0.1,
                       encoder_counts=0)
    model = BeltServoPlant(BeltParameters(k_belt=300.0, c_belt=0.1))
    set_reals(slave, i=1.0, tau_load=0.2)
    for k in range(20):
        slave.do_step(k * H, H)
        model.step(1.0, 0.2, H)
    assert get_reals(slave, "omega", "theta", "omega_load") == [model.omega, model.theta,
                                                          model.omega_load]


def test_controller_slave_runs_the_model_law() -> None:
    slave = make_slave(switching_slave.Switching2DOFController, structure=1)
    model = Switching2DOFController(SwitchingGains(**{**DEFAULT_GAINS.__dict__,
                                                    "structure": 1}))
    for k in range(30):
        set_reals(slave, r=10.0, y=0.2 * k)
        slave.do_step(k * H, H)
        u = sample(model, 10.0, 0.2 * k, H)
        assert get_reals(slave, "u", "u_ref", "y_ref", "u_fb") == [u, model.u_ref, model.y_ref,
                                                             model.u_fb]


def test_controller_slave_rejects_an_improper_k_at_initialization() -> None:
    slave = belt_slave.BeltServoPlant(instance_name="bad", resources=".")
    slave.set_integer([slave._by_name["belt"].vr], [4])
    slave.enter_initialization_mode()
    with pytest.raises(ValueError, match=r"belt = 4 is outside its range \[0, 3\]"):
        slave.exit_initialization_mode()
    ctrl = switching_slave.Switching2DOFController(instance_name="bad", resources=".")
    ctrl.set_real([ctrl._by_name["K.den[1]"].vr, ctrl._by_name["K.den[2]"].vr], [0.0, 0.0])
    ctrl.enter_initialization_mode()
    with pytest.raises(ValueError, match="improper"):
        ctrl.exit_initialization_mode()


# -- tier 3 and 4: built FMUs in the master ----------------------------------------------

def _belt_loop(fmu_dir: Path, structure: int, *, stop: float = 0.25, belt: int = 1,
               order: str = "gauss-seidel", counts: int = COUNTS) -> Loop:
    return Loop(
        components=[
            Component("controller", fmu_dir / "Switching2DOFController.fmu", "controller", H,
                      {"structure": structure}),
            Component("plant", fmu_dir / "BeltServoPlant.fmu", "plant", H,
                      {"belt": belt, "encoder_counts": counts}),
        ],
        connections=[Connection("r", "controller.r"), Connection("d", "plant.tau_load"),
                     Connection("plant.omega", "controller.y"),
                     Connection("controller.u", "plant.i")],
        step=H, stop_time=stop,
        sources={"r": SCurve(104.71975511965977, 0.1), "d": Step(1.6, time=0.15)},
        order=order, record=("plant.omega_exact",),
    )


def _monolithic(structure: int, n: int, belt: str = "tight", counts: int = COUNTS,
                delay: int = 0) -> dict[str, np.ndarray]:
    """Run the same laws without FMI, in the master's order and recording convention."""
    ctrl = Switching2DOFController(SwitchingGains(**{**DEFAULT_GAINS.__dict__,
                                                   "structure": structure}))
    plant = BeltServoPlant(belt_variant(belt))
    t = H * np.arange(n + 1)
    r = SCurve(104.71975511965977, 0.1)(t)
    d = Step(1.6, time=0.15)(t)
    q = 2 * math.pi / counts if counts else 0.0
    out = {k: np.zeros(n + 1) for k in ("omega", "omega_exact", "u", "applied")}
    omega = 0.0
    pending = [0.0] * delay
    for k in range(n + 1):
        out["omega"][k], out["omega_exact"][k] = omega, plant.omega
        if k == n:
            break
        u = sample(ctrl, float(r[k]), omega, H)
        pending.append(u)
        applied = saturate(pending.pop(0), -37.94, 37.94)
        before = plant.theta
        plant.step(applied, float(d[k]), H)
        omega = (quantize(plant.theta, q) - quantize(before, q)) / H if q else plant.omega
        out["u"][k + 1], out["applied"][k + 1] = u, applied
    return out


@pytest.mark.fmu
@pytest.mark.parametrize("structure", list(STRUCTURES))
def test_cosimulation_equals_monolithic_simulation(backend_dir: Path, structure: str) -> None:
    frame = Master(_belt_loop(backend_dir, STRUCTURES[structure])).run()
    mono = _monolithic(STRUCTURES[structure], len(frame) - 1)
    # the FMUs run the same models/ code in the same order: 1e-9 is required, and the
    # agreement is exact in practice (quantization would amplify any difference to a count)
    for column, key in (("plant.omega", "omega"), ("plant.omega_exact", "omega_exact"),
                        ("controller.u", "u"), ("plant.i_applied", "applied")):
        np.testing.assert_allclose(frame[column], mono[key], rtol=0, atol=1e-9)


@pytest.mark.fmu
def test_jacobi_order_adds_one_sample_of_delay(backend_dir: Path) -> None:
    frame = Master(_belt_loop(backend_dir, 3, order="jacobi", counts=0)).run()
    mono = _monolithic(3, len(frame) - 1, counts=0, delay=1)
    np.testing.assert_allclose(frame["plant.omega"], mono["omega"], rtol=0, atol=1e-9)


@pytest.mark.fmu
def test_belt_fmus_validate(fmu_dir: Path) -> None:
    from fmpy.validation import validate_fmu

    for name in ("BeltServoPlant", "Switching2DOFController"):
        assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []
