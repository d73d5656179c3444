"""FMU: a reference signal ``y = r(t + lead)`` -- step, s-curve, sines, table or constant."""

from __future__ import annotations

from collections.abc import Mapping

from twodof.fmu.slave import TwodofSlave
from twodof.models import signal_source


class SignalSource(TwodofSlave):
    """The shapes of :mod:`twodof.models.signal_source`, evaluated at each step's end."""

    table = signal_source.INTERFACE

    def create_model(self, p: Mapping[str, float]) -> signal_source.SignalSource:
        """Build the source from its parameters (the first ``n_sines`` / ``n_points``)."""
        sines, points = int(p["n_sines"]), int(p["n_points"])

        def vector(name: str, n: int) -> list[float]:
            return [float(p[f"{name}[{i + 1}]"]) for i in range(n)]

        return signal_source.SignalSource(
            int(p["kind"]), float(p["lead"]), initial=float(p["initial"]),
            amplitude=float(p["amplitude"]), time=float(p["time"]),
            duration=float(p["duration"]), offset=float(p["offset"]),
            fade_in=float(p["fade_in"]), amplitudes=vector("amplitudes", sines),
            frequencies=vector("frequencies", sines), phases=vector("phases", sines),
            times=vector("times", points), values=vector("values", points),
            hold=bool(p["hold"]), value=float(p["value"]))

    def initial_values(self) -> dict[str, float]:
        """Return the signal at the start time of the experiment."""
        return {"y": self.model.output(self.start_time)}

    def advance(self, t: float, h: float, u: Mapping[str, float]) -> dict[str, float]:
        """Return the signal at the end of the step, ``t + h``."""
        return {"y": self.model.output(t + h)}
