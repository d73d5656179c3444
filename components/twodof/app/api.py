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
(:func:`twodof.scenario.resolve.resolve_scenario`): built-in FMUs located, or built on first use
into the FMU directory (see :mod:`twodof.locations`), third-party ones fetched, designs
computed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twodof.app.export import export_fmu
from twodof.locations import find_scenario
from twodof.results.run_result import Result
from twodof.scenario.loading import Scenario, load_scenario

if TYPE_CHECKING:
    from twodof.app.autodesign import DesignOutput, DesignResult, DesignSpec, IdentificationTest

__all__ = ["design_controller", "export_fmu", "load", "run"]


def load(scenario: str | Path, fmus: str | Path | None = None,
         overrides: Mapping[str, Any] | None = None, backend: str | None = None,
         fmi: int | None = None) -> Scenario:
    """Load and check a scenario, to inspect or modify its cases before running.

    Nothing is built, fetched or computed: the FMUs stay references and the designs
    specifications until the scenario is resolved (:func:`twodof.scenario.resolve.resolve_scenario`,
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
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs whose ``[fmus.NAME]`` table has no ``fmi`` key
        (default 2).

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
    return load_scenario(find_scenario(scenario), fmus, overrides, backend, fmi)


def run(scenario: str | Path | Scenario, cases: Sequence[str] | None = None,
        overrides: Mapping[str, Any] | None = None, out: str | Path | None = None,
        progress: bool | None = None, *, fmus: str | Path | None = None,
        timeout: float | None = None, formats: Sequence[str] = ("png",),
        backend: str | None = None, isolate: bool = False, fmi: int | None = None) -> Result:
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
    fmi : {2, 3}, optional
        FMI version of the built-in FMUs without an ``fmi`` key (see :func:`load`).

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
    from twodof.scenario.runner import run_scenario

    if not isinstance(scenario, Scenario):
        scenario = load(scenario, fmus, overrides, backend, fmi)
    elif ((backend is not None and backend != scenario.backend)
          or (fmi is not None and fmi != scenario.fmi)):
        scenario = load_scenario(scenario.path, scenario.fmu_dir,
                                 {**scenario.overrides, **(overrides or {})},
                                 backend if backend is not None else scenario.backend,
                                 fmi if fmi is not None else scenario.fmi)
    elif overrides:
        scenario = scenario.with_overrides(overrides)
    return run_scenario(scenario, Path(out) if out is not None else None, cases,
                        timeout=timeout, progress=progress, formats=formats, isolate=isolate)


def design_controller(plant: str | Path, input_name: str, output_name: str,
                      controller: str = "pd", **options: Any) -> DesignResult:
    """Tune a controller FMU for a plant FMU: ``twodof design`` from Python.

    >>> result = twodof.design_controller("plant.fmu", "V", "angle", "cnf", settling=0.3,
    ...                                   overshoot=2.0, limit=10.0, reference=30.0,
    ...                                   out="tuned")  # doctest: +SKIP
    >>> result.met, result.measured["settling_time"], result.controller_fmu  # doctest: +SKIP

    Parameters
    ----------
    plant : str or Path
        The plant FMU (any FMI 2.0 co-simulation FMU, ``thirdparty:NAME`` or a built-in
        FMU's name).
    input_name, output_name : str
        The plant's actuating input and controlled output.
    controller : {"pd", "linear", "cnf"}
        The controller to tune (default pd).
    **options
        Keyword arguments, each a field of one of the groups that
        :func:`twodof.app.autodesign.design_controller` takes:

        * the specification (:class:`~twodof.app.autodesign.DesignSpec`): ``settling`` [s]
          (required), ``overshoot`` [%], ``limit`` (plant input unit), ``reference``
          (plant output unit), ``rate`` [Hz];
        * the identification test (:class:`~twodof.app.autodesign.IdentificationTest`):
          ``test``, ``amplitude``, ``duration`` [s], ``period`` [s], ``structures``,
          ``max_delay`` [s], ``min_fit`` [%];
        * the output (:class:`~twodof.app.autodesign.DesignOutput`): ``name``, ``out``,
          ``backend``, ``targets``, ``fmu_dir``, ``run``;
        * ``parameters``: parameters of the plant FMU.

    Returns
    -------
    DesignResult
        The identified model in plant and SI units, the design, the written FMU and
        scenario, and the figures requested and measured on the plant FMU
        (:class:`twodof.app.autodesign.DesignResult`).

    Raises
    ------
    TypeError
        An unknown keyword argument, or no ``settling``.
    ConfigError, TwodofError
        As :func:`twodof.app.autodesign.design_controller`.
    """
    from twodof.app.autodesign import design_controller as design

    spec, test, output, parameters = _design_arguments(options)
    return design(plant, input_name, output_name, controller, spec, test=test,
                  output=output, parameters=parameters)


def _design_arguments(options: Mapping[str, Any]
                      ) -> tuple[DesignSpec, IdentificationTest, DesignOutput,
                                 Mapping[str, Any] | None]:
    """Sort :func:`design_controller`'s keyword arguments into the groups of a design.

    Returns
    -------
    spec : DesignSpec
    test : IdentificationTest
    output : DesignOutput
    parameters : mapping or None
        The plant FMU's parameters.

    Raises
    ------
    TypeError
        A keyword that no group has, or no ``settling`` (as Python says it for a function's
        own arguments).
    """
    from twodof.app.autodesign import DesignOutput, DesignSpec, IdentificationTest

    groups = (DesignSpec, IdentificationTest, DesignOutput)
    names: dict[type, set[str]] = {g: {f.name for f in dataclasses.fields(g)} for g in groups}
    known = set().union(*names.values(), {"parameters"})
    unknown = [k for k in options if k not in known]
    if unknown:
        raise TypeError(f"design_controller() got an unexpected keyword argument "
                        f"{unknown[0]!r}")
    if "settling" not in options:
        raise TypeError("design_controller() missing 1 required keyword-only argument: "
                        "'settling'")

    def fields_of(group: type) -> dict[str, Any]:
        return {k: v for k, v in options.items() if k in names[group]}

    return (DesignSpec(**fields_of(DesignSpec)),
            IdentificationTest(**fields_of(IdentificationTest)),
            DesignOutput(**fields_of(DesignOutput)), options.get("parameters"))

