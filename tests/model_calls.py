"""One sample of a controller model, as an expression (the models' ``step`` returns nothing)."""

from __future__ import annotations

from twodof.models.monolithic_loop import Controller


def sample(controller: Controller, r: float, y: float, h: float) -> float:
    """Step ``controller`` once with ``r``, ``y`` over ``h`` [s] and return its command ``u``."""
    controller.step(r, y, h)
    return controller.u
