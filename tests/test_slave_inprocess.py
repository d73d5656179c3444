"""Tier 2: the slave classes stepped in-process, without building an FMU."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from slave_helpers import get_reals, make_slave, set_reals
from twodof.fmu.slaves.twodof_pd_controller import PDController
from twodof.fmu.slaves.twodof_qube_servo2 import QubeServo2
from twodof.models.qube import QubeServo2 as QubeModel


def test_plant_clips_the_input_and_reports_the_applied_value() -> None:
    slave = make_slave(QubeServo2)
    set_reals(slave, v_m=40.0)
    slave.do_step(0.0, 0.002)
    assert get_reals(slave, "v_applied") == [15.0]
    reference = QubeModel()
    reference.step(15.0, 0.002)
    # the slave runs the same model code: identical to the last bit
    assert get_reals(slave, "theta_exact") == [reference.theta]


def test_plant_quantizes_theta_to_encoder_counts() -> None:
    slave = make_slave(QubeServo2)
    q = 2 * math.pi / 2048
    set_reals(slave, v_m=6.0)
    for k in range(100):
        slave.do_step(k * 0.002, 0.002)
        theta, exact = get_reals(slave, "theta", "theta_exact")
        assert theta / q == pytest.approx(round(theta / q), abs=1e-9)
        assert abs(theta - exact) <= q / 2 + 1e-15
    ideal = make_slave(QubeServo2, encoder_counts=0)
    set_reals(ideal, v_m=6.0)
    ideal.do_step(0.0, 0.002)
    assert get_reals(ideal, "theta") == get_reals(ideal, "theta_exact")


def test_derived_parameter_is_computed_at_initialization() -> None:
    slave = make_slave(QubeServo2, m_d=0.053 * 1.3)
    (j_eq,) = get_reals(slave, "J_eq")
    assert j_eq == pytest.approx(4.6e-6 + 0.5 * 0.053 * 1.3 * 0.0248**2, rel=1e-14)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"v_min": 20.0}, "inverted"),
        ({"R_m": -1.0}, "outside its range"),
        ({"k_t": float("nan")}, "not finite"),
        ({"encoder_counts": -5}, "outside its range"),
    ],
)
def test_bad_parameters_are_rejected_at_initialization(values: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make_slave(QubeServo2, **values)


def test_parameters_are_fixed_after_initialization() -> None:
    slave = make_slave(QubeServo2)
    with pytest.raises(ValueError, match="fixed"):
        set_reals(slave, R_m=1.0)


def test_non_finite_input_is_an_error_naming_the_input() -> None:
    slave = make_slave(QubeServo2)
    set_reals(slave, v_m=float("nan"))
    with pytest.raises(ValueError, match="input v_m = nan"):
        slave.do_step(0.0, 0.002)
    assert any("v_m" in m.msg for m in slave.log_queue)


def test_pd_controller_holds_u_k_computed_from_inputs_at_t() -> None:
    slave = make_slave(PDController)
    set_reals(slave, r=2.0, y=0.0)
    slave.do_step(0.0, 0.002)
    assert get_reals(slave, "u") == [pytest.approx(12.2, rel=1e-15)]


def test_state_save_restore_reproduces_the_trajectory() -> None:
    slave = make_slave(QubeServo2)
    set_reals(slave, v_m=5.0)
    for k in range(10):
        slave.do_step(k * 0.002, 0.002)
    state = slave._get_fmu_state()
    serialized = slave._fmu_state_to_bytes(state)
    first = []
    for k in range(10, 30):
        set_reals(slave, v_m=5.0 - k * 0.1)
        slave.do_step(k * 0.002, 0.002)
        first.append(get_reals(slave, "theta_exact", "omega"))
    for restored in (state, slave._fmu_state_from_bytes(serialized)):
        slave._set_fmu_state(restored)
        again = []
        for k in range(10, 30):
            set_reals(slave, v_m=5.0 - k * 0.1)
            slave.do_step(k * 0.002, 0.002)
            again.append(get_reals(slave, "theta_exact", "omega"))
        assert again == first  # bit-exact: the whole state is restored


def test_state_is_json_and_a_copy() -> None:
    slave = make_slave(PDController)
    set_reals(slave, r=1.0, y=0.1)
    slave.do_step(0.0, 0.002)
    state = slave._get_fmu_state()
    json.dumps(state)
    set_reals(slave, y=0.3)
    slave.do_step(0.002, 0.002)
    assert state["model"] != slave._get_fmu_state()["model"]


def test_model_description_is_complete() -> None:
    root = QubeServo2(instance_name="x", resources=".").to_xml()
    variables = root.find("ModelVariables")
    by_name = {v.get("name"): (i + 1, v) for i, v in enumerate(variables)}
    for _, var in by_name.values():
        assert var.get("description"), var.get("name")
        real = var.find("Real")
        if real is not None:
            assert real.get("unit"), var.get("name")
    outputs = root.find("ModelStructure/Outputs")
    declared = {int(u.get("index")) for u in outputs}
    expected = {i for i, v in by_name.values() if v.get("causality") == "output"}
    assert declared == expected
    for unknown in outputs:
        assert unknown.get("dependencies") == ""
        var = variables[int(unknown.get("index")) - 1]
        assert var.get("initial") == "exact"
        assert var.find("Real").get("start") is not None
    initial = root.find("ModelStructure/InitialUnknowns")
    (j_eq,) = list(initial)
    assert variables[int(j_eq.get("index")) - 1].get("name") == "J_eq"
    deps = {variables[int(i) - 1].get("name") for i in j_eq.get("dependencies").split()}
    assert deps == {"J_m", "J_h", "m_d", "r_d"}
    assert root.get("version")
    guid_a = root.get("guid")
    guid_b = QubeServo2(instance_name="y", resources=".").to_xml().get("guid")
    assert guid_a == guid_b  # derived from content, not from time
    assert "generationDateAndTime" not in root.attrib
    ET.tostring(root)


def test_two_slaves_are_independent() -> None:
    light = make_slave(QubeServo2, m_d=0.01)
    heavy = make_slave(QubeServo2, m_d=0.2)
    for slave in (light, heavy):
        set_reals(slave, v_m=5.0)
    for k in range(50):
        light.do_step(k * 0.002, 0.002)
        heavy.do_step(k * 0.002, 0.002)
    a, b = QubeModel(light.model.params), QubeModel(heavy.model.params)
    for _ in range(50):
        a.step(5.0, 0.002)
        b.step(5.0, 0.002)
    assert get_reals(light, "theta_exact") == [a.theta]
    assert get_reals(heavy, "theta_exact") == [b.theta]
    assert not np.isclose(a.theta, b.theta)
