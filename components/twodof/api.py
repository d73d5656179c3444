"""The Python API for scripts and notebooks: ``load``, ``run``, ``design_controller``.

>>> import twodof
>>> scenario = twodof.load("qube_pd_step")          # a shipped scenario, or a .toml path
>>> scenario.case_names
['pd', 'pd_retuned']
>>> result = twodof.run(scenario, cases=["pd"], overrides={"controller.Kp": 7.0})
>>> result.metrics.set_index("metric").loc["settling_time", ["value", "unit"]].tolist()
... # doctest: +SKIP
>>> fig = result.plot()                             # axes with quantities and units

``load`` only reads and checks; ``run`` resolves the scenario first
(:func:`twodof.resolve.resolve_scenario`): built-in FMUs located, or built on first use
into the FMU directory (see :mod:`twodof.locations`), third-party ones fetched, designs
computed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from twodof.locations import find_scenario
from twodof.result import Result
from twodof.scenario import Scenario, load_scenario

__all__ = ["design_controller", "load", "run"]


def load(scenario: str | Path, fmus: str | Path | None = None,
         overrides: Mapping[str, Any] | None = None, backend: str | None = None) -> Scenario:
    """Load and check a scenario, to inspect or modify its cases before running.

    Nothing is built, fetched or computed: the FMUs stay references and the designs
    specifications until the scenario is resolved (:func:`twodof.resolve.resolve_scenario`,
    which :func:`run` calls).

    Parameters
    ----------
    scenario : str or Path
        A ``.toml`` file, or the name of a shipped scenario (``twodof list``).
    fmus : str or Path, optional
        Directory of built-in FMUs (default ``$TWODOF_FMU_DIR`` or the user cache).
    overrides : mapping, optional
        ``name → value`` applied to every case: ``COMPONENT.PARAMETER``
        (``"controller.Kp"``), ``COMPONENT.design.OPTION`` (``"controller.design.beta"``) or
        a dotted scenario key (``"simulation.stop_time"``).
    backend : {"native", "python"}, optional
        Implementation of the built-in FMUs: the C99 FMUs (the default) or the pythonfmu
        reference; default: each case's ``simulation.backend``.

    Returns
    -------
    Scenario
        Its ``cases`` (each with its ``loop``: components, parameters, connections,
        sources), ``case_names``, and ``with_overrides(...)`` for a modified copy.

    Raises
    ------
    ConfigError
        One line naming the file, the key and the value.
    """
    return load_scenario(find_scenario(scenario), fmus, overrides, backend)


def run(scenario: str | Path | Scenario, cases: Sequence[str] | None = None,
        overrides: Mapping[str, Any] | None = None, out: str | Path | None = None,
        progress: bool | None = None, *, fmus: str | Path | None = None,
        timeout: float | None = None, formats: Sequence[str] = ("png",),
        backend: str | None = None, isolate: bool = False) -> Result:
    """Run a scenario's cases and return their results.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A ``.toml`` file, a shipped scenario's name, or a loaded :class:`Scenario`.
    cases : sequence of str, optional
        The cases to run (default all).
    overrides : mapping, optional
        ``name → value`` applied to every case (see :func:`load`).
    out : str or Path, optional
        Also write the result files there (a previous run there is replaced whole).
    progress : bool, optional
        Progress bar on stderr; default: only when stderr is a terminal.
    fmus : str or Path, optional
        Directory of built-in FMUs (when ``scenario`` is not loaded yet).
    timeout : float, optional
        Wall-clock limit per case [s].
    formats : sequence of {"png", "svg", "pdf"}
        Figure formats written to ``out``.
    backend : {"native", "python"}, optional
        Implementation of the built-in FMUs (see :func:`load`).
    isolate : bool
        Run each case in a child process, so that ``timeout`` also stops an FMU call
        that never returns (:mod:`twodof.cosim.isolated`).

    Returns
    -------
    Result
        ``timeseries`` and ``metrics`` (DataFrames with units), ``plot()``, ``save(dir)``.

    Raises
    ------
    ConfigError
        Bad scenario input, before anything runs.
    FMUCallError, RunTimeoutError
        A case failed; ``exc.results`` holds the rows up to the failure (and ``out``
        holds everything computed so far).
    """
    from twodof.runner import run_scenario

    if not isinstance(scenario, Scenario):
        scenario = load(scenario, fmus, overrides, backend)
    elif backend is not None and backend != scenario.backend:
        scenario = load_scenario(scenario.path, scenario.fmu_dir,
                                 {**scenario.overrides, **(overrides or {})}, backend)
    elif overrides:
        scenario = scenario.with_overrides(overrides)
    return run_scenario(scenario, Path(out) if out is not None else None, cases,
                        timeout=timeout, progress=progress, formats=formats, isolate=isolate)


def design_controller(plant: str | Path, input_name: str, output_name: str,
                      controller: str = "pd", **options: Any) -> Any:
    """Tune a controller FMU for a plant FMU: ``twodof design`` from Python.

    >>> result = twodof.design_controller("plant.fmu", "V", "angle", "cnf", settling=0.3,
    ...                                   overshoot=2.0, limit=10.0, reference=30.0,
    ...                                   out="tuned")  # doctest: +SKIP
    >>> result.met, result.measured["settling_time"], result.controller_fmu  # doctest: +SKIP

    See :func:`twodof.autodesign.design_controller` for the options (``settling``,
    ``overshoot``, ``rate``, ``limit``, ``reference``, ``name``, ``out``, ``backend``, the
    identification test) and :class:`twodof.autodesign.DesignResult` for the result: the
    identified model in plant and SI units, the design, the written FMU and scenario, and
    the figures requested and measured on the plant FMU.
    """
    from twodof.autodesign import design_controller as design

    return design(plant, input_name, output_name, controller, **options)
