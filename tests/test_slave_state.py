"""The rules of a pythonfmu slave's serialized state, on their own (no FMU, no pythonfmu).

``twodof.fmu.slave_state`` decides whether a state may be taken; the FMU-level tests
(tests/test_fmu_state_hardening.py) craft states through fmpy. Here the rules are checked
directly: float identity, value kinds and 32-bit integers, the header and entries, the
state before initialization, and the model part with a model's own exceptions.
"""

from __future__ import annotations

import math

import pytest

from twodof.fmu import slave_state
from twodof.models.fault import FaultInjector, FaultPlan
from twodof.models.pd import INTERFACE as PD


def test_same_tells_nan_and_signed_zeros_apart() -> None:
    assert slave_state.same(math.nan, float("nan"))
    assert not slave_state.same(0.0, -0.0)
    assert slave_state.same(2, 2.0)
    assert not slave_state.same(1.0, math.nan)


@pytest.mark.parametrize(("kind", "value", "ok"), [
    ("Integer", 2**31 - 1, True), ("Integer", 2**31, False), ("Integer", -(2**31), True),
    ("Integer", 2.0, False), ("Integer", True, False), ("Boolean", 1, False),
    ("Boolean", False, True), ("Real", 10**400, False), ("Real", 3, True),
    ("Real", math.nan, True), ("Real", "1.0", False),
])
def test_a_value_must_fit_its_kind(kind: str, value: object, ok: bool) -> None:
    assert slave_state.is_value(kind, value) is ok


def _state(**changes: object) -> dict[str, object]:
    """Return a state of the PD controller before initialization, with ``changes``."""
    state = {**_own(), "values": [v.spec.start for v in PD.variables()], "initialized": False,
             "resolutions": {}, "model": None}
    state.update(changes)
    return state


def _own() -> dict[str, object]:
    """Return the PD controller's header (of a twodof 9.9)."""
    return slave_state.header(PD, slave_state.interface_digest(PD), "9.9")


def test_a_state_of_this_fmu_has_no_problem() -> None:
    assert slave_state.form_problem(PD, _state(), _own()) is None
    assert slave_state.uninitialized_problem(PD.variables(), _state()) is None


@pytest.mark.parametrize(("changes", "words"), [
    ({"format": "x"}, "no twodof FMU state (format tag 'x')"),
    ({"version": 1}, "state format version 1; this PDController reads version 2"),
    ({"fmu": "QubeServo2"}, "a state of 'QubeServo2'; this FMU is PDController"),
    ({"twodof": "0.0"}, "a state of twodof '0.0'; this PDController is twodof 9.9"),
    ({"interface": "0" * 16}, "a state of another interface of PDController"),
    ({"extra": 1}, "state entries"),
    ({"values": [0.0]}, "1 values, a state of PDController has"),
    ({"initialized": 1}, "initialized = 1 is not a Boolean"),
    ({"model": [0.0]}, "a model state before initialization"),
    ({"initialized": True, "model": ["x"]}, "model state ['x'] is not a list of numbers"),
])
def test_a_wrong_form_is_named(changes: dict[str, object], words: str) -> None:
    problem = slave_state.form_problem(PD, _state(**changes), _own())
    assert problem is not None and words in problem and "\n" not in problem


def test_not_a_dict_and_a_refused_state() -> None:
    assert slave_state.form_problem(PD, [1, 2], _own()) == "a JSON list, not a state of " \
                                                            "PDController"
    refused = {slave_state.REFUSED: "12 bytes are\nnot a state"}
    assert slave_state.form_problem(PD, refused, _own()) == "12 bytes are not a state"


def test_before_initialization_only_parameters_and_inputs_may_differ() -> None:
    values = [v.spec.start for v in PD.variables()]
    names = [v.name for v in PD.variables()]
    values[names.index("Kp")] = 99.0  # a parameter: fine
    assert slave_state.uninitialized_problem(PD.variables(), _state(values=values)) is None
    values[names.index("u")] = 0.5  # an output: not before initialization
    problem = slave_state.uninitialized_problem(PD.variables(), _state(values=values))
    assert problem == "output u = 0.5 before initialization, where it has its start value 0.0"


def test_the_model_part_is_finite_unless_the_model_says_otherwise() -> None:
    model = FaultInjector(FaultPlan())
    # y (entry 1) may be NaN: the state after the injector's NaN step
    assert slave_state.model_state_problem(model, [3.0, math.nan], "FaultInjector") is None
    assert model.step_index == 3 and math.isnan(model.y)
    assert slave_state.model_state_problem(FaultInjector(FaultPlan()), [math.inf, 0.0],
                                           "FaultInjector") == "model state[0] = inf is " \
                                                               "not finite"
    # the model's own rule: a step count is a whole number >= 0
    problem = slave_state.model_state_problem(FaultInjector(FaultPlan()), [-2.0, 0.0],
                                              "FaultInjector")
    assert problem == "the model refuses its state: model state step_index = -2.0 is not " \
                      "a number of steps"
    assert slave_state.model_state_problem(FaultInjector(FaultPlan()), [1.0], "F") == \
        "a model state of 1 numbers, F has 2"


def test_a_state_the_model_does_not_hold_as_given_is_refused() -> None:
    class Rounding:
        """A model that keeps whole numbers only: 0.4 goes in, 0.0 comes back."""

        x = 0.0

        def get_state(self) -> list[float]:
            return [self.x]

        def set_state(self, state: list[float]) -> None:
            self.x = float(round(state[0]))

    model = Rounding()
    assert slave_state.model_state_problem(model, [0.4], "R") == \
        "model state[0] = 0.4 is no value the model holds (it holds 0.0)"
