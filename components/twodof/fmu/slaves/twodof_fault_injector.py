"""FMU: fault injection for tests — a pass-through that errs, outputs NaN or hangs on cue."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import Input, Output, Parameter, TwodofSlave
from twodof.models.fault import FaultPlan, FaultyPassThrough


class FaultInjector(TwodofSlave):
    """``y = u`` delayed by one step; fails at ``fail_at_step``, NaN at ``nan_at_step``."""

    description = ("Fault injection for tests: y follows u one step later; at fail_at_step "
                   "doStep fails, at nan_at_step y is NaN, at sleep_at_step doStep first "
                   "sleeps sleep_seconds (-1: never; steps count from 0)")
    default_step = 0.002
    parameters = (
        Parameter("fail_at_step", "1", "doStep that fails (-1: none)", -1, minimum=-1),
        Parameter("nan_at_step", "1", "doStep after which y is NaN (-1: none)", -1, minimum=-1),
        Parameter("sleep_at_step", "1", "doStep that sleeps first (-1: none)", -1, minimum=-1),
        Parameter("sleep_seconds", "s", "how long that doStep sleeps", 0.0, minimum=0.0),
    )
    inputs = (Input("u", "", "signal in (any unit)", 0.0),)
    outputs = (Output("y", "", "signal out: u of the previous step", 0.0),)

    def create_model(self, p: Mapping[str, float]) -> FaultyPassThrough:
        """Build the pass-through with its fault plan."""
        return FaultyPassThrough(FaultPlan(int(p["fail_at_step"]), int(p["nan_at_step"]),
                                           int(p["sleep_at_step"]), float(p["sleep_seconds"])))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Pass ``u`` through, or fail as planned."""
        return {"y": self.model.step(u["u"])}
