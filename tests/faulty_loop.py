"""The fault-injection loop of the reliability tests: PD + QUBE with a FaultInjector sensor.

The fault injector sits between the plant's angle and the controller's input and fails,
outputs NaN or hangs at a chosen step (``fail_at_step``, ``nan_at_step``, ``sleep_at_step``
with ``sleep_seconds``). As a :class:`~twodof.cosim.master.Loop` for in-process tests and as
a scenario file for the command line.
"""

from __future__ import annotations

from pathlib import Path

from twodof.cosim.master import Component, Connection, Loop
from twodof.cosim.signals import Step

#: Base step of the loop [s] (500 Hz, the QUBE's rate).
H = 0.002

#: The warning the fault injector's ports give: they declare no unit (they pass any signal).
UNITLESS_SENSOR = ("twodof: connected ports without a unit (no unit check or conversion): "
                   "sensor.u, sensor.y")


def error_lines(stderr: str) -> list[str]:
    """Return the lines of a run's stderr after the one unit warning of the fault injector.

    The warning must come first and exactly once (it is checked here); what follows is
    what a test of the error reporting looks at.
    """
    lines = stderr.strip().splitlines()
    assert lines and lines[0] == UNITLESS_SENSOR, stderr
    assert UNITLESS_SENSOR not in lines[1:], stderr
    return lines[1:]


def faulty_loop(fmu_dir: Path, sensor: Path | None = None, stop: float = 0.2,
                scale: float | None = None, offset: float = 0.0, **faults: float) -> Loop:
    """Return the loop, controller and plant from ``fmu_dir`` (and the sensor unless given).

    ``scale`` and ``offset`` go on the controller → plant connection, to exercise scaled
    links; ``faults`` are the injector's parameters.
    """
    return Loop(
        components=[
            Component("controller", fmu_dir / "PDController.fmu", "controller", H),
            Component("plant", fmu_dir / "QubeServo2.fmu", "plant", H),
            Component("sensor", sensor or fmu_dir / "FaultInjector.fmu", "other", H,
                      dict(faults)),
        ],
        connections=[Connection("r", "controller.r"), Connection("plant.theta", "sensor.u"),
                     Connection("sensor.y", "controller.y"),
                     Connection("controller.u", "plant.v_m", scale=scale, offset=offset)],
        step=H, stop_time=stop, sources={"r": Step(2.0)},
    )


def faulty_scenario_file(tmp_path: Path, fmu_dir: Path, faults: str, stop: float = 0.2,
                         sensor: Path | None = None, metrics: bool = False) -> Path:
    """Write the loop as ``tmp_path/faulty.toml`` (``faults``: TOML inline-table entries)."""
    text = f"""
[simulation]
step = {H}
stop_time = {stop}

[fmus.controller]
fmu = "{fmu_dir / 'PDController.fmu'}"
role = "controller"

[fmus.plant]
fmu = "{fmu_dir / 'QubeServo2.fmu'}"
role = "plant"

[fmus.sensor]
fmu = "{sensor or fmu_dir / 'FaultInjector.fmu'}"
role = "other"
parameters = {{ {faults} }}

[sources.r]
kind = "step"
amplitude = 2.0

[[connections]]
from = "r"
to = "controller.r"

[[connections]]
from = "plant.theta"
to = "sensor.u"

[[connections]]
from = "sensor.y"
to = "controller.y"

[[connections]]
from = "controller.u"
to = "plant.v_m"
"""
    if metrics:
        text += """
[metrics]
kind = "step"
output = "plant.theta"
reference = "r"
effort = "controller.u"
"""
    path = tmp_path / "faulty.toml"
    path.write_text(text)
    return path
