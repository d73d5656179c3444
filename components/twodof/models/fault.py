"""A signal pass-through that fails on purpose: the model of the fault-injection test FMU.

``y`` after step k is the input sampled at step k, except at the chosen steps: step
``fail_at`` raises, step ``nan_at`` outputs NaN, step ``sleep_at`` sleeps ``sleep_seconds``
first (a hanging model). Steps count from 0; ``-1`` disables a fault.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from .interface import Input, Interface, Output, Parameter

__all__ = ["INTERFACE", "FaultInjector", "FaultPlan", "InjectedFaultError"]


class InjectedFaultError(RuntimeError):
    """The failure a :class:`FaultInjector` raises on purpose."""


@dataclass(frozen=True)
class FaultPlan:
    """Which step does what (``-1``: never)."""

    fail_at: int = -1
    nan_at: int = -1
    sleep_at: int = -1
    sleep_seconds: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sleep_seconds) and self.sleep_seconds >= 0):
            raise ValueError(f"sleep_seconds must be finite and >= 0, got {self.sleep_seconds}")


class FaultInjector:
    """``y[k+1] = u[k]`` with the faults of a :class:`FaultPlan`."""

    #: entries of :meth:`get_state` that may be non-finite: ``y`` is NaN after the NaN step
    nonfinite_state = (1,)

    def __init__(self, plan: FaultPlan):
        self.plan = plan
        self.step_index = 0
        self.y = 0.0

    def step(self, u: float, h: float) -> None:
        """Advance one step of ``h`` [s] (any length); :attr:`y` is the output at its end."""
        k, plan = self.step_index, self.plan
        if k == plan.sleep_at:
            time.sleep(plan.sleep_seconds)
        if k == plan.fail_at:
            raise InjectedFaultError(f"injected failure at step {k}")
        self.y = math.nan if k == plan.nan_at else u
        self.step_index += 1

    def get_state(self) -> list[float]:
        """Return ``[step_index, y]``."""
        return [float(self.step_index), self.y]

    def set_state(self, state: list[float]) -> None:
        """Restore a state from :meth:`get_state`.

        Raises
        ------
        ValueError
            The step index is not a count of steps (a whole number >= 0).
        """
        k = float(state[0])
        if not (math.isfinite(k) and k >= 0 and k.is_integer()):
            raise ValueError(f"model state step_index = {k!r} is not a number of steps")
        self.step_index, self.y = int(k), float(state[1])


# -- interface table of the FMU ----------------------------------------------------------

INTERFACE = Interface(
    name="FaultInjector",
    description="Fault injection for tests: y follows u one step later; at fail_at_step "
                "doStep fails, at nan_at_step y is NaN, at sleep_at_step doStep first "
                "sleeps sleep_seconds (-1: never; steps count from 0)",
    default_step=0.002,
    parameters=(
        Parameter("fail_at_step", "1", "doStep that fails (-1: none)", -1, minimum=-1),
        Parameter("nan_at_step", "1", "doStep after which y is NaN (-1: none)", -1, minimum=-1),
        Parameter("sleep_at_step", "1", "doStep that sleeps first (-1: none)", -1, minimum=-1),
        Parameter("sleep_seconds", "s", "how long that doStep sleeps", 0.0, minimum=0.0),
    ),
    inputs=(Input("u", "", "signal in (any unit)", 0.0),),
    outputs=(Output("y", "", "signal out: u of the previous step", 0.0),),
)
