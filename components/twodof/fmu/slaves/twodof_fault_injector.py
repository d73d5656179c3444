"""FMU: fault injection for tests — a pass-through that errs, outputs NaN or hangs on cue."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import fault


class FaultInjector(TwodofSlave):
    """``y = u`` delayed by one step; fails at ``fail_at_step``, NaN at ``nan_at_step``."""

    table = fault.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> fault.FaultInjector:
        """Build the pass-through with its fault plan."""
        return fault.FaultInjector(fault.FaultPlan(
            int(p["fail_at_step"]), int(p["nan_at_step"]), int(p["sleep_at_step"]),
            float(p["sleep_seconds"])))

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Pass ``u`` through, or fail as planned."""
        self.model.step(u["u"], h)
        return {"y": self.model.y}
