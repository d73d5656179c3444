"""Identify a second-order model of any plant FMU by running a test through the master.

The plant runs alone: from its own initial state (a plant exported with a non-zero initial
position gives a free response) with a step of the chosen input at ``step_time``. The
recorded response is fitted by :func:`twodof.design.second_order.fit_second_order`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from twodof.cosim.master import Component, Connection, Loop, Master
from twodof.cosim.signals import Step
from twodof.design.second_order import SecondOrderModel, fit_second_order
from twodof.errors import ConfigError, did_you_mean

__all__ = ["identify_plant"]


def identify_plant(fmu: Path | str, input_name: str, output_name: str, *, amplitude: float,
                   step_time: float, duration: float, period: float,
                   parameters: Mapping[str, Any] | None = None) -> SecondOrderModel:
    """Run a step test on ``fmu`` and fit ``y'' = a1 y' + a0 (y − y_eq) + b u``.

    Parameters
    ----------
    fmu : Path or str
        Any FMI 2.0 co-simulation FMU.
    input_name, output_name : str
        Its input and output variables.
    amplitude : float
        Height of the input step, in the input's unit.
    step_time, duration, period : float
        [s] When the step comes, how long the test runs, and the communication step.
    parameters : mapping, optional
        Parameters or start values for the FMU.

    Returns
    -------
    SecondOrderModel
        The fitted model.

    Raises
    ------
    ConfigError
        Before anything runs, for a name the FMU does not have (input or output, with "did
        you mean"), as the master checks every name of a loop.
    """
    loop = Loop(
        components=[Component("plant", Path(fmu), "plant", period, dict(parameters or {}),
                              key="identify.plant")],
        connections=[Connection("u", f"plant.{input_name}", key="identify.input")],
        step=period, stop_time=duration, sources={"u": Step(amplitude, time=step_time)},
    )
    master = Master(loop)  # checks the input and the parameters
    column = f"plant.{output_name}"
    if column not in master.record_columns:
        outputs = [c.partition(".")[2] for c in master.record_columns if c.startswith("plant.")]
        raise ConfigError(f"FMU {Path(fmu).name} has no output {output_name!r} (outputs: "
                          f"{', '.join(outputs) or 'none'}){did_you_mean(output_name, outputs)}",
                          key="--output",
                          value=output_name)
    frame = master.run()
    # row k holds u(t_k), which is the input applied over [t_k, t_k+1); the fit expects the
    # value of the step that ended at t_k in row k, i.e. u shifted by one
    u = frame["u"].to_numpy()
    u_applied = [0.0, *u[:-1]]
    return fit_second_order(frame["time"].to_numpy(), u_applied,
                            frame[f"plant.{output_name}"].to_numpy())
