"""Seed 001 components in every tier: numerics, slaves in-process, FMUs and the master."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from model_calls import sample
from slave_helpers import get_reals, make_slave, set_reals
from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Sines
from twodof.errors import ConfigError
from twodof.fmu.slaves import twodof_arm_robot_plant as arm_slave
from twodof.fmu.slaves import twodof_preview_controller as preview_slave
from twodof.models.arm import ArmParameters, ArmRobotPlant, encoder_resolution
from twodof.models.preview import N_DEN, N_TAPS, PreviewController, PreviewGains
from twodof.models.saturation import dead_zone, quantize, saturate

TAU = 0.01
W = 2 * math.pi / 2.41
START = {p.name: p.start for p in preview_slave.PreviewController.parameters}


def _gains(**changes) -> PreviewGains:
    def vec(name: str, n: int) -> tuple[float, ...]:
        return tuple(float(START[f"{name}[{i + 1}]"]) for i in range(n))

    base = dict(phi=vec("phi", 4), K2_A=START["K2.A"], K2_B=vec("K2.B", 5), K2_C=START["K2.C"],
                K2_D=vec("K2.D", 5), ff_num=vec("ff.num", N_TAPS), ff_den=vec("ff.den", N_DEN),
                q=START["q"])
    return PreviewGains(**{**base, **changes})


# -- tier 1: numerics --------------------------------------------------------------------

def test_arm_step_response_matches_the_closed_form_second_order_system() -> None:
    a, b = 6.25, 52.1
    arm = ArmRobotPlant(ArmParameters(a, b))
    t_end, n = 1.0, 100
    for _ in range(n):
        arm.step(1.0, t_end / n)
    wn, zeta = math.sqrt(b), a / (2 * math.sqrt(b))
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - math.exp(-zeta * wn * t_end) * (math.cos(wd * t_end)
                                            + zeta / math.sqrt(1 - zeta**2) * math.sin(wd * t_end))
    assert arm.y == pytest.approx(y, rel=1e-12)  # exact ZOH: rounding only


def test_dead_zone_and_encoder_resolution() -> None:
    assert [dead_zone(x, 0.3) for x in (-1.0, -0.3, 0.1, 0.3, 2.0)] == [-0.7, 0.0, 0.0, 0.0, 1.7]
    assert encoder_resolution(16, 64.8, 1) == pytest.approx(2 * math.pi / 1036.8, rel=1e-15)
    assert encoder_resolution(16, 64.8, 4) == pytest.approx(2 * math.pi / 4147.2, rel=1e-15)
    assert encoder_resolution(16, 64.8, 0) == 0.0
    with pytest.raises(ValueError, match="decoding"):
        encoder_resolution(16, 64.8, 3)
    arm = ArmRobotPlant(ArmParameters(dead_zone=0.5))
    arm.step(0.4, TAU)
    assert arm.y == 0.0 and arm.u_effective == 0.0  # below the dead zone nothing moves


def test_preview_feedforward_is_a_causal_filter_on_the_previewed_reference() -> None:
    # K2 = 0 and no internal model: u = F(lambda) r_q, an IIR filter checked by hand
    g = PreviewGains(phi=(), K2_A=0.0, K2_B=(0.0,), K2_C=0.0, K2_D=(0.0,),
                     ff_num=(2.0, -1.0, 0.5), ff_den=(0.5,), q=2)
    law = PreviewController(g)
    r = [1.0, 2.0, 3.0, 4.0]
    v, expected = [], []
    prev = 0.0
    for i, ri in enumerate(r):
        v.append(sample(law, ri, 0.0, TAU))
        num = 2.0 * ri - (r[i - 1] if i >= 1 else 0.0) + 0.5 * (r[i - 2] if i >= 2 else 0.0)
        prev = num - 0.5 * prev
        expected.append(prev)
    assert v == pytest.approx(expected, rel=1e-15)
    # the internal-model error uses r[i] = r_q[i - q]: here the third sample, 1.0 - 0
    assert law.e_R == 2.0


def test_internal_model_is_the_companion_form_of_phi() -> None:
    law = PreviewController(_gains())
    phi = np.array(_gains().phi)
    # drive e_R with an impulse: x_R then follows the recursion of 1/phi_R(lambda)
    sample(law, 0.0, -1.0, TAU)  # e_R = r - y = 1
    seq = []
    for _ in range(8):
        seq.append(law.x_R[-1])
        sample(law, 0.0, 0.0, TAU)
    h = [1.0]
    for k in range(1, 8):
        h.append(-sum(phi[j - 1] * h[k - j] for j in range(1, min(k, 4) + 1)))
    assert seq == pytest.approx(h, rel=1e-12, abs=1e-12)


def test_preview_state_round_trip_reproduces_the_run() -> None:
    law = PreviewController(_gains())
    for i in range(30):
        sample(law, math.sin(0.1 * i), 0.01 * i, TAU)
    saved = law.get_state()
    tail = [sample(law, 0.3, 0.2, TAU) for _ in range(10)]
    other = PreviewController(_gains())
    other.set_state(saved)
    assert [sample(other, 0.3, 0.2, TAU) for _ in range(10)] == tail


# -- tier 2: slaves in-process -----------------------------------------------------------

def test_arm_slave_saturates_applies_the_dead_zone_and_quantizes() -> None:
    slave = make_slave(arm_slave.ArmRobotPlant, dead_zone=0.5, decoding=1)
    model = ArmRobotPlant(ArmParameters(dead_zone=0.5))
    q = encoder_resolution(16, 64.8, 1)
    set_reals(slave, u=12.0)
    for k in range(40):
        slave.do_step(k * TAU, TAU)
        model.step(5.0, TAU)
        applied, eff, y, y_exact = get_reals(slave, "u_applied", "u_effective", "y", "y_exact")
        assert (applied, eff) == (5.0, 4.5)
        assert y_exact == model.y
        assert y == quantize(model.y, q)


def test_preview_slave_runs_the_model_law_and_refuses_another_step_size() -> None:
    slave = make_slave(preview_slave.PreviewController)
    law = PreviewController(_gains())
    for i in range(20):
        set_reals(slave, r=math.sin(W * TAU * i), y=0.01 * i)
        slave.do_step(i * TAU, TAU)
        u = sample(law, math.sin(W * TAU * i), 0.01 * i, TAU)
        assert get_reals(slave, "u", "u_fb", "u_ff", "e_R") == [u, law.u_fb, law.v, law.e_R]
    with pytest.raises(ValueError, match=r"designed for tau = 0\.01 s"):
        slave.do_step(20 * TAU, 0.002)


# -- tier 3 and 4: built FMUs in the master ----------------------------------------------

def _arm_loop(fmu_dir: Path, *, order: str = "gauss-seidel", u_limit: float = 1e6,
              decoding: int = 4, stop: float = 3.0, limits: dict | None = None) -> Loop:
    q = START["q"]
    reference = Sines((1.0, 1.0), (1 / 2.41, 2 / 2.41))
    return Loop(
        components=[
            Component("controller", fmu_dir / "PreviewController.fmu", "controller", TAU),
            Component("plant", fmu_dir / "ArmRobotPlant.fmu", "plant", TAU,
                      {"alpha": 4.17, "beta": 34.7, "decoding": decoding,
                       "u_min": -u_limit, "u_max": u_limit}),
        ],
        connections=[Connection("r_q", "controller.r"), Connection("plant.y", "controller.y"),
                     Connection("controller.u", "plant.u")],
        step=TAU, start_time=-q * TAU, stop_time=stop,
        sources={"r_q": Sines((1.0, 1.0), (1 / 2.41, 2 / 2.41), lead=q * TAU),
                 "r": reference},
        order=order, record=("plant.y_exact",), limits=limits or {},
    )


def _monolithic(n: int, *, u_limit: float = 1e6, decoding: int = 4, delay: int = 0
                ) -> dict[str, np.ndarray]:
    """Run the same laws without FMI, in the master's order and recording convention."""
    q = START["q"]
    law = PreviewController(_gains())
    arm = ArmRobotPlant(ArmParameters(4.17, 34.7))
    res = encoder_resolution(16, 64.8, decoding)
    t = -q * TAU + TAU * np.arange(n + 1)
    r_q = Sines((1.0, 1.0), (1 / 2.41, 2 / 2.41), lead=q * TAU)(t)
    out = {k: np.zeros(n + 1) for k in ("y", "y_exact", "u", "applied")}
    pending = [0.0] * delay
    for k in range(n + 1):
        out["y_exact"][k] = arm.y
        out["y"][k] = quantize(arm.y, res)
        if k == n:
            break
        u = sample(law, float(r_q[k]), out["y"][k], TAU)
        pending.append(u)
        applied = saturate(pending.pop(0), -u_limit, u_limit)
        arm.step(applied, TAU)
        out["u"][k + 1], out["applied"][k + 1] = u, applied
    return out


def _atol(fmu_dir: Path, expected: np.ndarray) -> float:
    """Bound: 1e-9, and for the native FMUs at least 1e-12 of the signal's range.

    The pythonfmu FMUs run models/ itself. The native controller differs from numpy by a
    few ulps per step in its dot products (tests/test_backends.py, the same bound); this
    loop grows to ~4e4 V when it leaves
    ±5 V, where an ulp is ~1e-11.
    """
    return max(1e-9, 1e-12 * float(np.ptp(expected))) if fmu_dir.name == "native" else 1e-9


@pytest.mark.fmu
@pytest.mark.parametrize("u_limit", [1e6, 5.0])
def test_cosimulation_equals_monolithic_simulation(backend_dir: Path, u_limit: float) -> None:
    frame = Master(_arm_loop(backend_dir, u_limit=u_limit)).run()
    mono = _monolithic(len(frame) - 1, u_limit=u_limit)
    # same models/ code in the same order: 1e-9 required, exact in practice (the x4
    # encoder would turn any difference into a whole count); see _rtol for the native FMUs
    for column, key in (("plant.y", "y"), ("plant.y_exact", "y_exact"),
                        ("controller.u", "u"), ("plant.u_applied", "applied")):
        np.testing.assert_allclose(frame[column], mono[key], rtol=0,
                                   atol=_atol(backend_dir, mono[key]))


@pytest.mark.fmu
def test_jacobi_order_adds_one_sample_of_delay(backend_dir: Path) -> None:
    frame = Master(_arm_loop(backend_dir, order="jacobi", decoding=0, stop=1.0)).run()
    mono = _monolithic(len(frame) - 1, decoding=0, delay=1)
    np.testing.assert_allclose(frame["plant.y"], mono["y"], rtol=0,
                               atol=_atol(backend_dir, mono["y"]))


@pytest.mark.fmu
def test_a_diverging_loop_stops_at_its_bound_and_says_where(fmu_dir: Path) -> None:
    master = Master(_arm_loop(fmu_dir, u_limit=5.0, stop=10.0,
                              limits={"controller.u": 1000.0}))
    frame = master.run()
    d = master.divergence
    assert d is not None and d.signal == "controller.u" and d.limit == 1000.0
    # the frame ends at the first row outside the bound, every row before is inside it
    assert abs(frame["controller.u"].iloc[-1]) > 1000.0
    assert (frame["controller.u"].iloc[:-1].abs() <= 1000.0).all()
    assert frame["time"].iloc[-1] == pytest.approx(d.time, abs=1e-12)
    assert str(d).startswith("diverged: |controller.u| = ")
    with pytest.raises(ConfigError, match="not a recorded signal"):
        Master(_arm_loop(fmu_dir, limits={"controller.x": 1.0}))
    with pytest.raises(ConfigError, match="divergence bound"):
        Master(_arm_loop(fmu_dir, limits={"controller.u": -1.0}))


@pytest.mark.fmu
def test_arm_fmus_validate(fmu_dir: Path) -> None:
    from fmpy.validation import validate_fmu

    for name in ("ArmRobotPlant", "PreviewController"):
        assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []
