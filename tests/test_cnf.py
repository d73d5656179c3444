"""Seed 002 CNF controller: the discrete law, its FMU, and the co-simulated loop."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from model_calls import sample
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Step
from twodof.design.cnf_design import cnf_gains
from twodof.fmu.slaves import twodof_cnf_controller as cnf_slave
from twodof.models.cnf import STRUCTURED_NAMES, CNFController, CNFGains
from twodof.models.monolithic_loop import simulate_loop
from twodof.models.qube import QubeServo2
from twodof.studies.qube.designs import qube_cnf

Q = 2 * np.pi / 2048


def test_fmu_start_values_are_the_computed_design() -> None:
    starts = {p.name: p.start for p in cnf_slave.CNFController.parameters}
    design = qube_cnf()
    assert set(starts) == set(design) == set(STRUCTURED_NAMES.values())
    for name, value in design.items():
        # the literals in the slave are repr() of the computed design: equal to the bit
        assert starts[name] == pytest.approx(value, rel=1e-15, abs=1e-15), name


def test_observer_coefficients_are_the_exact_zoh_foh_integrals() -> None:
    g = cnf_gains()
    law = CNFController(g)
    for T in (0.002, 0.001, 1e-7):
        phi, gamma0, gamma1, a_f = law.coefficients(T)
        F = g.F
        assert phi == pytest.approx(math.exp(F * T), rel=1e-15)
        # quad integrates e^{F(T - s)} and e^{F(T - s)} s to ~1e-14 relative
        assert gamma0 == pytest.approx(quad(lambda s, T=T, F=F: math.exp(F * (T - s)), 0, T)[0],
                                       rel=1e-12)
        assert gamma1 == pytest.approx(
            quad(lambda s, T=T, F=F: math.exp(F * (T - s)) * s, 0, T)[0], rel=1e-9)
        assert a_f == pytest.approx(math.exp(-T / g.Tp), rel=1e-15)


def test_observer_tracks_a_ramp_exactly() -> None:
    # Hold u at the voltage that keeps the disc at constant speed w (w' = -a w + b u = 0):
    # y = w t is then an exact plant trajectory, and with y interpolated linearly the
    # discrete observer is exact on it, so the estimate converges to w to rounding.
    a, b = QubeServo2().params.pole, QubeServo2().params.gain
    w, T = 3.0, 0.002
    g = dataclasses.replace(cnf_gains(), K1=0.0, K2=0.0, beta=0.0, Rs=1.0, Tz=0.01, Tp=0.01)
    law = CNFController(g)
    for k in range(400):
        u = sample(law, a * w / b, w * k * T, T)
    assert u == pytest.approx(a * w / b, rel=1e-15)
    # the observer error decays as exp(F t): after 0.8 s it is ~1e-56, rounding only remains
    assert law.omega_hat == pytest.approx(w, rel=1e-9)


def test_gains_are_validated() -> None:
    g = cnf_gains()
    with pytest.raises(ValueError, match=r"F = 1\.0"):
        dataclasses.replace(g, F=1.0)
    with pytest.raises(ValueError, match="beta"):
        dataclasses.replace(g, beta=-0.1)
    with pytest.raises(ValueError, match="finite"):
        dataclasses.replace(g, Kn1=math.nan)
    with pytest.raises(ValueError, match="inverted"):
        dataclasses.replace(g, u_min=1.0, u_max=-1.0)


def test_alpha0_is_re_evaluated_at_each_new_step_command() -> None:
    law = CNFController(cnf_gains())
    sample(law, 2.0, 0.0, 0.002)
    assert law.alpha0 == pytest.approx(0.5)  # 1/|r - y(0)|
    sample(law, 2.0, 0.3, 0.002)
    assert law.alpha0 == pytest.approx(0.5)  # same command: kept
    sample(law, 3.0, 1.0, 0.002)
    assert law.alpha0 == pytest.approx(0.5)  # new command 3 from y = 1
    sample(law, 1.0, 1.0, 0.002)
    assert law.alpha0 == 1.0  # new command equal to y: alpha0 = 1 (eq. 11)


def test_state_round_trip() -> None:
    law = CNFController(cnf_gains())
    for k in range(5):
        sample(law, 2.0, 0.01 * k, 0.002)
    saved = law.get_state()
    first = [sample(law, 2.0, 0.1 + 0.01 * k, 0.002) for k in range(10)]
    law.set_state(saved)
    assert [sample(law, 2.0, 0.1 + 0.01 * k, 0.002) for k in range(10)] == first


def _cnf_loop(fmu_dir: Path, h: float, beta: float) -> Loop:
    params = qube_cnf(beta=beta)
    return Loop(
        components=[
            Component("controller", fmu_dir / "CNFController.fmu", "controller", h, params),
            Component("plant", fmu_dir / "QubeServo2.fmu", "plant", h),
        ],
        connections=[Connection("r", "controller.r"), Connection("plant.theta", "controller.y"),
                     Connection("controller.u", "plant.v_m")],
        step=h, stop_time=0.4, sources={"r": Step(2.0)}, record=("plant.theta_exact",),
    )


@pytest.mark.fmu
@pytest.mark.parametrize(("h", "beta"), [(0.002, 0.16), (0.001, 0.16), (0.002, 0.0)])
def test_cosimulation_equals_monolithic_cnf_loop(backend_dir: Path, h: float, beta: float) -> None:
    frame = Master(_cnf_loop(backend_dir, h, beta)).run()
    law = CNFController(dataclasses.replace(cnf_gains(), beta=beta))
    mono = simulate_loop(QubeServo2(), law, 2.0 * np.ones(len(frame)), h,
                         u_min=-15.0, u_max=15.0, resolution=Q)
    # same models/ code on both sides: 1e-9 is the bound, in practice it is exact
    np.testing.assert_allclose(frame["plant.theta_exact"], mono.y_exact, rtol=0, atol=1e-9)
    np.testing.assert_allclose(frame["controller.u"], mono.u, rtol=0, atol=1e-9)


def test_cnf_law_validates_through_the_slave() -> None:
    slave = cnf_slave.CNFController(instance_name="x", resources=".")
    slave.set_real([slave._by_name["observer.F"].vr], [5.0])
    with pytest.raises(ValueError, match="outside its range"):
        slave.exit_initialization_mode()


def test_gains_dataclass_fields_match_structured_names() -> None:
    assert [f.name for f in dataclasses.fields(CNFGains)] == list(STRUCTURED_NAMES)
