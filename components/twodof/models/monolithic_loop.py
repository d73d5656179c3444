"""Monolithic sampled-data simulation of one plant and one controller, without FMI.

It applies the same timing contract as the co-simulation master in Gauss–Seidel order
(controller samples ``y(t_k)``, computes ``u_k``, the plant integrates ``[t_k, t_{k+1})``
with ``sat(u_k)``) and the same boundary nonlinearities as the FMUs, so that a co-simulated
loop can be compared with it sample by sample. ``delay`` adds whole samples of transport
delay between controller and plant (``delay = 1`` reproduces Jacobi ordering).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .saturation import quantize, saturate

__all__ = ["Controller", "LoopTrace", "Plant", "simulate_loop"]


class Plant(Protocol):
    """What :func:`simulate_loop` needs from a plant model (any of ``twodof.models``).

    Every model follows one calling convention: ``step(<inputs in its interface order>, h)``
    advances it by ``h`` [s] and returns nothing; its outputs are attributes named as in
    its interface table, for a plant the state at the end of the step.
    """

    def step(self, u: float, h: float) -> None:
        """Advance over one period ``h`` [s] with input ``u`` held."""

    @property
    def theta(self) -> float:
        """Measured quantity before quantization."""


class Controller(Protocol):
    """What :func:`simulate_loop` needs from a controller model (same convention as plants).

    ``step(r, y, h)`` samples the reference and the measurement; afterwards ``u`` is the
    command held over the next ``h`` [s].
    """

    u: float

    def step(self, r: float, y: float, h: float) -> None:
        """Sample ``r``, ``y`` now and compute the command held over ``h`` [s]."""


@dataclass(frozen=True)
class LoopTrace:
    """Samples of a simulated loop at ``t_k = k·h``, ``k = 0 … N``.

    All arrays have shape ``(N + 1,)`` and use the co-simulation master's convention:
    entry ``k`` holds each signal as it stands at communication point ``t_k``, so ``u[k]``
    and ``applied[k]`` are the values held over ``[t_{k−1}, t_k)`` (``u[0] = 0``).
    """

    r: np.ndarray
    y: np.ndarray
    y_exact: np.ndarray
    u: np.ndarray
    applied: np.ndarray


def simulate_loop(
    plant: Plant,
    controller: Controller,
    r: np.ndarray,
    h: float,
    *,
    u_min: float,
    u_max: float,
    resolution: float,
    delay: int = 0,
) -> LoopTrace:
    """Run the sampled loop for ``len(r) − 1`` periods.

    Parameters
    ----------
    plant : Plant
        Plant model, stepped with the saturated input.
    controller : Controller
        Discrete law, stepped once per sample with ``r_k``, ``y_k``; its ``u`` is ``u_k``.
    r : ndarray, shape (N + 1,)
        Reference at ``t_0 … t_N``.
    h : float
        Sample period [s] of both controller and plant.
    u_min, u_max : float
        Actuator limits, in the unit of ``u``.
    resolution : float
        Sensor quantization step (0: ideal sensor).
    delay : int
        Samples of delay from controller output to plant input (0 or more).

    Returns
    -------
    LoopTrace
        The sampled signals.
    """
    n = len(r) - 1
    y = np.empty(n + 1)
    y_exact = np.empty(n + 1)
    u = np.zeros(n + 1)
    applied = np.zeros(n + 1)
    pipeline: deque[float] = deque([0.0] * delay)
    for k in range(n + 1):
        y_exact[k] = plant.theta
        y[k] = quantize(y_exact[k], resolution)
        if k == n:
            break
        controller.step(float(r[k]), float(y[k]), h)
        u_k = controller.u
        pipeline.append(u_k)
        a_k = saturate(pipeline.popleft(), u_min, u_max)
        plant.step(a_k, h)
        u[k + 1] = u_k
        applied[k + 1] = a_k
    return LoopTrace(r=np.asarray(r, dtype=float), y=y, y_exact=y_exact, u=u, applied=applied)
