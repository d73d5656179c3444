"""``twodof design``: tune a controller FMU for any plant FMU in one call.

1. **Identify** (:func:`twodof.app.identify.identify_model`): a step, pulse or chirp test of the
   plant alone through the master; the simplest of the structures of
   :mod:`twodof.design.identification` that explains the response (a poor fit is refused),
   converted to SI with the plant's own unit definitions (deg → rad, rpm → rad/s).
2. **Tune** (:func:`twodof.design.tuning.tune_controller`): the PD, linear 2DOF or CNF design
   that meets the settling time and overshoot within the input limit on the model, with
   margin, by simulating the sampled loop.
3. **Bake** the values into a controller FMU as its start values — the component's own
   code under the new model identifier (native C by default, or pythonfmu).
4. **Write** a scenario that closes the loop around the plant FMU: the reference in the
   plant's output unit, the datum (rest output or initial output of an integrating plant)
   taken off by connection offsets, unit conversions from the unit definitions where they
   exist and stated where they cannot be derived, step metrics.
5. **Run** it on the plant FMU itself and compare the measured settling time, overshoot and
   peak input with the request.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from twodof.app.identify import Identified, identify_model
from twodof.choices import FMI_VERSIONS
from twodof.cosim.fmu import FMUDescription
from twodof.cosim.unit_conversion import UnitDimensionError, convert_units
from twodof.design.identification import STRUCTURES, IdentificationError
from twodof.design.tuning import CONTROLLERS, Spec, TunedController, TuningError, tune_controller
from twodof.errors import ConfigError, TwodofError
from twodof.fmu.builder import BACKENDS, BUILTIN_FMUS, ensure_fmu, fmu_names
from twodof.locations import default_fmu_dir
from twodof.scenario.thirdparty import fmu_path
from twodof.scenario.toml_text import toml_value

_log = logging.getLogger("twodof")
#: The phases of a design, shown on a terminal (twodof.app.cli.PROGRESS_LOGGER).
_progress = logging.getLogger("twodof.progress")

__all__ = ["DesignOutput", "DesignResult", "DesignSpec", "IdentificationTest",
           "design_controller"]


@dataclass(frozen=True)
class DesignResult:
    """What :func:`design_controller` made and measured.

    Attributes
    ----------
    identified : Identified
        The plant model (plant and SI units) and the test.
    tuned : TunedController
        The design, the FMU parameters and the figures predicted on the model.
    controller_fmu, scenario : Path
        The written controller FMU and scenario file.
    requested : dict of str to float
        ``settling_time`` [s], ``overshoot`` [%], ``peak_effort`` (the limit, plant input
        unit), ``reference`` (the step, plant output unit).
    measured : dict of str to float
        The same figures measured on the plant FMU (empty when not run).
    """

    identified: Identified
    tuned: TunedController
    controller_fmu: Path
    scenario: Path
    requested: dict[str, float]
    measured: dict[str, float]

    @property
    def met(self) -> bool:
        """Whether every measured figure is within the request.

        The tuning already kept a margin for model error
        (:data:`~twodof.design.tuning.SETTLING_MARGIN`,
        :data:`~twodof.design.tuning.OVERSHOOT_MARGIN`): this is the plant FMU's verdict.
        """
        return bool(self.measured) and all(
            math.isfinite(self.measured[k]) and self.measured[k] <= self.requested[k]
            for k in ("settling_time", "overshoot", "peak_effort"))

    def margins(self) -> dict[str, float]:
        """Request minus measurement per figure (positive: met with that much to spare)."""
        return {k: self.requested[k] - self.measured[k]
                for k in ("settling_time", "overshoot", "peak_effort") if k in self.measured}


@dataclass(frozen=True)
class DesignSpec:
    """What the closed loop must do, in the plant's own units.

    Attributes
    ----------
    settling : float
        [s] Requested 2 % settling time of the reference step.
    overshoot : float
        [%] Largest overshoot allowed (default 5).
    limit : float, optional
        ``|u| <= limit`` in the plant's input unit (default: the input's declared range,
        else none).
    reference : float, optional
        Reference step from where the plant starts, in the plant's output unit (default:
        half the output excursion of the identification test).
    rate : float
        [Hz] Controller sample rate (default 1000).
    """

    settling: float
    overshoot: float = 5.0
    limit: float | None = None
    reference: float | None = None
    rate: float = 1000.0


@dataclass(frozen=True)
class IdentificationTest:
    """The test of the plant alone that identifies its model.

    Its fields go to :func:`twodof.app.identify.identify_model`; a None is given the default
    said here, chosen from the plant and the specification.

    Attributes
    ----------
    test : {"step", "pulse", "chirp"}
        The test signal (default step).
    amplitude : float, optional
        Height of the test signal in the plant's input unit (default 20 % of the limit,
        or 1 without one).
    duration : float, optional
        [s] Length of the test (default twice the settling time, at least 500 steps).
    period : float, optional
        [s] Communication step of the test (default the plant's default step size, or the
        controller period; shortened to divide the controller period).
    structures : sequence of str
        Model structures to consider (:data:`~twodof.choices.STRUCTURES`, default all):
        the simplest that explains the response is chosen.
    max_delay : float
        [s] Largest input dead time searched (default 0: none).
    min_fit : float
        [%] Smallest acceptable fit (default 95): a poorer one is refused.
    """

    test: str = "step"
    amplitude: float | None = None
    duration: float | None = None
    period: float | None = None
    structures: Sequence[str] = STRUCTURES
    max_delay: float = 0.0
    min_fit: float = 95.0


@dataclass(frozen=True)
class DesignOutput:
    """What a design writes, where, and whether it checks it on the plant FMU.

    Attributes
    ----------
    name : str, optional
        Model identifier of the controller FMU (default ``PD_for_<plant>``,
        ``Linear_for_<plant>``, ``Cnf_for_<plant>``).
    out : str or Path
        Directory for ``<name>.fmu``, ``<name>.toml`` and the closed-loop run ``<name>/``
        (default the current directory).
    backend : {"native", "python"}, optional
        The controller FMU's implementation (default native where ``twodof[build]``'s
        compiler is installed, else python, said in a log line).
    targets : sequence of str, optional
        zig targets of a native FMU (default all: linux64, win64, darwin64).
    fmu_dir : str or Path, optional
        FMU directory (for ``thirdparty:`` and built-in plants).
    run : bool
        Run the scenario on the plant FMU and measure (default True).
    fmi : {2, 3}
        FMI version of the controller FMU (default 2); the closed-loop check runs it.
    """

    name: str | None = None
    out: str | Path = "."
    backend: str | None = None
    targets: Sequence[str] | None = None
    fmu_dir: str | Path | None = None
    run: bool = True
    fmi: int = 2


def _positive(value: float | None, key: str, allow_zero: bool = False) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and (value >= 0 if allow_zero else value > 0)):
        raise ConfigError(f"must be a finite number {'>= 0' if allow_zero else '> 0'}",
                          key=key, value=value)
    return float(value)


def _default_name(kind: str, description: FMUDescription) -> str:
    stem = "".join(c if c.isalnum() else "_" for c in description.model_identifier)
    return f"{kind.upper() if kind == 'pd' else kind.capitalize()}_for_{stem}"


def _plant_period(description: FMUDescription, period: float | None, T: float) -> float:
    """Choose the plant's communication step: given, its default experiment's, or T; T divides."""
    if period is None:
        experiment = description.model_description.defaultExperiment
        step = getattr(experiment, "stepSize", None) if experiment else None
        period = float(step) if step not in (None, "") else T
    period = min(float(period), T)
    return T / math.ceil(T / period - 1e-9)


def design_controller(plant: str | Path, input_name: str, output_name: str, controller: str,
                      spec: DesignSpec, *, test: IdentificationTest | None = None,
                      output: DesignOutput | None = None,
                      parameters: Mapping[str, Any] | None = None) -> DesignResult:
    """Identify ``plant``, tune a controller, write its FMU and a scenario, and check it.

    Parameters
    ----------
    plant : str or Path
        The plant FMU (any FMI 2.0 co-simulation FMU, ``thirdparty:NAME`` or a built-in
        FMU's name).
    input_name, output_name : str
        The plant's actuating input and controlled output.
    controller : {"pd", "linear", "cnf"}
        PD with set-point weight (``PDController``), linear 2DOF state feedback with
        observer (``CNFController`` with β = 0) or CNF (β, α chosen for this plant).
    spec : DesignSpec
        Settling time [s], overshoot [%], input limit, reference step and sample rate [Hz].
    test : IdentificationTest, optional
        The identification test (default :class:`IdentificationTest`'s: a step of 20 % of
        the limit lasting twice the settling time).
    output : DesignOutput, optional
        The controller FMU's name and implementation, where the files go, and whether the
        loop is run on the plant FMU (default :class:`DesignOutput`'s).
    parameters : mapping, optional
        Parameters of the plant FMU (for the test and in the scenario).

    Returns
    -------
    DesignResult
        Model, design, files, requested and measured figures.

    Raises
    ------
    ConfigError
        A bad argument, name or plant (one line, before anything runs).
    TwodofError
        A poor fit, no design meeting the specs, or a build failure (one line).
    """
    test = test if test is not None else IdentificationTest()
    output = output if output is not None else DesignOutput()
    backend = _checked_backend(controller, output.backend)
    spec = _checked_spec(spec, test)
    fmu_dir = Path(output.fmu_dir) if output.fmu_dir is not None else None
    path = plant_fmu(str(plant), fmu_dir)
    description = FMUDescription(path)
    T = 1.0 / spec.rate
    h = _plant_period(description, _positive(test.period, "--period"), T)
    u_limit = spec.limit if spec.limit is not None else _declared_limit(description,
                                                                         input_name)
    identified = _identify(path, input_name, output_name, test, spec.settling, u_limit, h,
                           parameters)
    response = identified.response
    y0 = float(response.y[0])
    step = spec.reference if spec.reference is not None else 0.5 * float(response.y.max()
                                                                         - response.y.min())
    fy, oy, fu = _unit_factors(identified)
    tuning = Spec(settling=spec.settling, overshoot=spec.overshoot, limit=fu * u_limit,
                  step=fy * step, rate=spec.rate)
    _progress.info("tuning a %s controller on the identified %s model (fit %.2f %%)",
                   controller, identified.model.structure, identified.model.fit)
    tuned = tune_controller(identified.si, controller, tuning, fy * y0 + oy)
    fmu_name = output.name or _default_name(controller, description)
    _progress.info("writing the %s controller FMU %s.fmu", backend, fmu_name)
    out_dir = Path(output.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    controller_fmu = _bake(tuned, fmu_name, out_dir, backend, description, identified,
                           output.targets, output.fmi)
    scenario = _write_scenario(out_dir / f"{fmu_name}.toml", plant, path, input_name,
                               output_name, controller_fmu, description, identified, tuned,
                               tuning, y0 + step, h, T, parameters)
    requested = {"settling_time": spec.settling, "overshoot": spec.overshoot,
                 "peak_effort": u_limit, "reference": float(step)}
    measured: dict[str, float] = {}
    if output.run:
        _progress.info("checking the closed loop on the plant FMU: %s", scenario.name)
        measured = _measure(scenario, out_dir / fmu_name, fmu_dir, fu)
    return DesignResult(identified, tuned, controller_fmu, scenario, requested, measured)


def _checked_backend(controller: str, backend: str | None) -> str:
    """Check the controller kind, and return the controller FMU's backend (chosen if None).

    Raises
    ------
    ConfigError
        An unknown controller or backend.
    """
    if controller not in CONTROLLERS:
        raise ConfigError(f"unknown controller (known: {', '.join(CONTROLLERS)})",
                          key="--controller", value=controller)
    if backend is None:
        backend = _default_backend()
    if backend not in BACKENDS:
        raise ConfigError(f"unknown backend (known: {', '.join(BACKENDS)})",
                          key="--backend", value=backend)
    return backend


def _checked_spec(spec: DesignSpec, test: IdentificationTest) -> DesignSpec:
    """Return ``spec`` with its figures as floats, after checking them and the test's amplitude.

    Raises
    ------
    ConfigError
        Settling time or rate not > 0, overshoot not >= 0, limit given but not > 0, or an
        amplitude or reference that is given but zero or not finite (named as the options
        of ``twodof design``).
    """
    settling = _positive(spec.settling, "--settling")
    overshoot = _positive(spec.overshoot, "--overshoot", allow_zero=True)
    rate = _positive(spec.rate, "--rate")
    assert settling is not None and overshoot is not None and rate is not None
    limit = _positive(spec.limit, "--limit")
    for key, value in (("--amplitude", test.amplitude), ("--reference", spec.reference)):
        if value is not None and not (isinstance(value, int | float) and math.isfinite(value)
                                      and value != 0):
            raise ConfigError("must be a finite, non-zero number", key=key, value=value)
    return dataclasses.replace(spec, settling=settling, overshoot=overshoot, limit=limit,
                               rate=rate)


def _identify(path: Path, input_name: str, output_name: str, test: IdentificationTest,
              settling: float, u_limit: float, h: float,
              parameters: Mapping[str, Any] | None) -> Identified:
    """Run the identification test on the plant FMU at ``path`` and fit its model.

    The test's defaults: an amplitude of 20 % of ``u_limit`` (1 when it is infinite), a
    duration of twice the ``settling`` time [s] but at least 500 steps of ``h`` [s], the
    plant's communication step.
    """
    _progress.info("identifying %s: %s test of %s, measuring %s", path.name, test.test,
                   input_name, output_name)
    return identify_model(
        path, input_name, output_name, test=test.test,
        amplitude=test.amplitude if test.amplitude is not None else (
            0.2 * u_limit if math.isfinite(u_limit) else 1.0),
        duration=_positive(test.duration, "--duration") or max(2.0 * settling, 500 * h),
        period=h, structures=test.structures, max_delay=test.max_delay,
        min_fit=test.min_fit, parameters=parameters)


def _unit_factors(identified: Identified) -> tuple[float, float, float]:
    """Return ``(fy, oy, fu)``: y_SI = fy·y + oy and u_SI = fu·u (1, 0, 1 without units)."""
    response = identified.response
    fy = response.output_unit.factor if response.output_unit else 1.0
    oy = response.output_unit.offset if response.output_unit else 0.0
    fu = response.input_unit.factor if response.input_unit else 1.0
    return fy, oy, fu


def _default_backend() -> str:
    """Native where it can be compiled (``twodof[build]``), else pythonfmu, and say which."""
    from twodof.fmu.native_builder import compiler_installed

    if compiler_installed():
        return "native"
    _log.info(
        "writing a pythonfmu controller FMU: a native one needs the compiler of "
        "pip install 'twodof[build]' (or give --backend python to choose it)")
    return "python"


def plant_fmu(plant: str, fmu_dir: Path | None) -> Path:
    """Resolve the plant argument: a file, ``thirdparty:NAME`` or a component's name.

    A built-in or registered component's name takes the native FMU by the resolution order
    of every command (:func:`twodof.fmu.builder.ensure_fmu`).
    """
    if plant in BUILTIN_FMUS or plant in fmu_names():  # built in, or registered
        return ensure_fmu(plant, fmu_dir if fmu_dir is not None else default_fmu_dir())
    return fmu_path(plant, fmu_dir)


def _declared_limit(description: FMUDescription, input_name: str) -> float:
    """Return the input's limit: the smaller non-zero finite bound of its declared range.

    An input with no declared range whose saturation is set by parameters (a twodof
    component's ``limits``, e.g. QubeServo2's ``v_min``/``v_max`` of ±15 V) is limited by
    those parameters' start values.
    """
    var = description.variables.get(input_name)
    if var is None:
        return math.inf  # identify_model reports the bad name with "did you mean"
    bounds = [abs(b) for b in (var.minimum, var.maximum) if math.isfinite(b) and b != 0]
    if not bounds:
        bounds = [abs(b) for b in _limit_parameters(description, input_name)
                  if math.isfinite(b) and b != 0]
    return min(bounds) if bounds else math.inf


def _limit_parameters(description: FMUDescription, input_name: str) -> list[float]:
    """Start values of the parameters that saturate a twodof component's input (else none)."""
    from twodof.fmu.component_model import component_interface

    identifier = description.model_identifier
    if identifier not in BUILTIN_FMUS and identifier not in fmu_names():  # registered?
        return []
    table = component_interface(identifier)
    port = next((i for i in table.inputs if i.name == input_name), None)
    if port is None or port.limits is None:
        return []
    values = []
    for name in port.limits:  # the FMU's own start value (a tuned copy's), else the table's
        declared = description.variables.get(name)
        text = declared.start if declared is not None else table.start(name)
        try:
            values.append(float(text))
        except (TypeError, ValueError):
            continue
    return values


def _bake(tuned: TunedController, name: str, out_dir: Path, backend: str,
          plant: FMUDescription, identified: Identified,
          targets: Sequence[str] | None, fmi: int = 2) -> Path:
    """Write the controller FMU (FMI version ``fmi``) with the tuned values as start values."""
    if fmi not in FMI_VERSIONS:
        raise ConfigError(f"the FMI version is {' or '.join(map(str, FMI_VERSIONS))}",
                          key="--fmi", value=fmi)
    from twodof.models.components import interface as component_interface

    model = identified.model
    text = (f"{tuned.fmu} tuned by twodof design for {plant.model_identifier}: "
            f"{model.structure} model, fit {model.fit:.2f} %")
    try:
        table = component_interface(tuned.fmu).with_starts(name, tuned.parameters, text)
    except ValueError as exc:
        raise ConfigError(str(exc), key="--name", value=name) from None
    if backend == "native":
        from twodof.fmu.native_builder import DEFAULT_TARGETS, NativeBuildError, build_native_fmu

        try:
            return build_native_fmu(tuned.fmu, out_dir, tuple(targets or DEFAULT_TARGETS),
                                    interface=table, fmi_version=fmi)
        except NativeBuildError as exc:
            raise TwodofError(str(exc)) from None
    from twodof.fmu.builder import build_tuned_fmu

    return build_tuned_fmu(tuned.fmu, table, out_dir, fmi=fmi)


def _conversion_lines(source_unit: Any, target_unit: Any, scale: float, offset: float,
                      what: str) -> list[str]:
    """TOML lines of one connection's conversion, leaving to the units what they derive."""
    try:
        derived = convert_units(source_unit, target_unit)
    except UnitDimensionError:
        derived = None
    lines = []
    if derived is not None and math.isclose(derived[0], scale, rel_tol=1e-12) and (
            offset != 0.0 or derived[1] == 0.0):
        lines.append(f"# same unit ({source_unit.name})" if source_unit.name == target_unit.name
                     else f"# scale {derived[0]:.10g} from the unitDefinitions "
                          f"({source_unit.name} -> {target_unit.name})")
    else:
        lines.append(f"scale = {toml_value(float(scale))}   # {what}")
    if offset != 0.0:
        lines.append(f"offset = {toml_value(float(offset))}   # takes off the datum")
    return lines


def _write_scenario(path: Path, plant_ref: str | Path, plant_path: Path, input_name: str,
                    output_name: str, controller_fmu: Path, plant: FMUDescription,
                    identified: Identified, tuned: TunedController, spec: Spec,
                    target: float, h: float, T: float,
                    parameters: Mapping[str, Any] | None) -> Path:
    """Write the closed-loop scenario: controller FMU, plant FMU, reference, metrics."""
    controller = FMUDescription(controller_fmu)
    response, model, si = identified.response, identified.model, identified.si
    fy, oy, fu = _unit_factors(identified)
    datum_offset = oy - si.y_eq  # controller input = fy y + oy - y_eq(SI)
    ref = str(plant_ref)
    if not ref.startswith("thirdparty:") and ref not in BUILTIN_FMUS and ref not in fmu_names():
        try:
            ref = os.path.relpath(plant_path.resolve(), path.parent.resolve())
        except ValueError:  # another drive
            ref = str(plant_path.resolve())
    y_unit = response.output_unit_name or "(no unit)"
    u_unit = response.input_unit_name or "(no unit)"
    stop = T * math.ceil(2.5 * spec.settling / T)
    p = tuned.prediction
    options = ", ".join(f"{k} = {v:.6g}" for k, v in tuned.options.items())
    lines = [
        f'title = "{controller.model_identifier}: {tuned.kind} controller tuned by twodof '
        f'design for {plant.model_identifier}"',
        'description = """',
        f"Written by `twodof design` (twodof {_version()}). Plant {plant_path.name}: "
        f"{input_name} [{u_unit}] -> {output_name} [{y_unit}].",
        f"Identified ({response.t.size} samples, {response.t[1] - response.t[0]:g} s): "
        f"{_model_text(model)}; fit {model.fit:.3f} %.",
        f"In SI: {_model_text(si)}.",
        f"Design ({tuned.kind}, {tuned.candidates} candidates simulated): {options}.",
        f"Predicted on the model: settling {p.settling_time:.4g} s, overshoot "
        f"{p.overshoot:.3g} %, |u| <= {p.peak_effort / fu:.4g} {u_unit}.",
        f"Requested: settling <= {spec.settling:g} s, overshoot <= {spec.overshoot:g} %, "
        f"|u| <= {spec.limit / fu:g} {u_unit}, step {(spec.step / fy):g} {y_unit}.",
        '"""',
        "",
        "[simulation]",
        f"step = {toml_value(float(h))}",
        f"stop_time = {toml_value(float(stop))}",
        'order = "gauss-seidel"',
        "",
        "[fmus.controller]",
        f'fmu = "{controller_fmu.name}"',
        'role = "controller"',
        f"period = {toml_value(float(T))}",
        "",
        "[fmus.plant]",
        f'fmu = "{ref}"',
        'role = "plant"',
        f"period = {toml_value(float(h))}",
    ]
    if parameters:
        items = ", ".join(f'"{k}" = {toml_value(v)}' for k, v in parameters.items())
        lines.append(f"parameters = {{ {items} }}")
    y_var = plant.variables[output_name]
    u_var = plant.variables[input_name]
    lines += [
        "", "[sources.r]", 'kind = "constant"',
        f"value = {toml_value(float(target))}   # {y_unit}, absolute: a step from "
        f"{response.y[0]:.6g}",
        "", "[[connections]]", 'from = "r"', 'to = "controller.r"',
        f"scale = {toml_value(float(fy))}   # the reference is in the plant's {y_unit}",
    ]
    if datum_offset != 0.0:
        lines.append(f"offset = {toml_value(float(datum_offset))}   # takes off the datum")
    lines += ["", "[[connections]]", f'from = "plant.{output_name}"', 'to = "controller.y"']
    lines += _conversion_lines(plant.units.get(y_var.unit or ""),
                               controller.units.get(controller.variables["y"].unit or ""),
                               fy, datum_offset, f"{y_unit} as the controller's rad")
    lines += ["", "[[connections]]", 'from = "controller.u"', f'to = "plant.{input_name}"']
    lines += _conversion_lines(controller.units.get(controller.variables["u"].unit or ""),
                               plant.units.get(u_var.unit or ""), 1.0 / fu, 0.0,
                               f"the controller's V stand for the plant's {u_unit}")
    lines += ["", "[metrics]", 'reference = "r"', f'output = "plant.{output_name}"',
              'effort = "controller.u"', ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _model_text(model: Any) -> str:
    """``y'' = -20 y' + 300 u (y in rad, u in V), y_eq = 0.218`` for a model."""
    units = (f"y in {model.y_unit or 'no unit'}, u in {model.u_unit or 'no unit'}"
             if model.y_unit or model.u_unit else "no units declared")

    terms = {"integrator": [(model.b, "u")],
             "first_order": [(model.a0, "(y - y_eq)"), (model.b, "u")],
             "integrator_lag": [(model.a1, "y'"), (model.b, "u")],
             "second_order": [(model.a1, "y'"), (model.a0, "(y - y_eq)"), (model.b, "u")],
             }[model.structure]
    (first, what), rest = terms[0], terms[1:]
    rhs = f"{first:.6g} {what}" + "".join(f" {'-' if c < 0 else '+'} {abs(c):.6g} {w}"
                                          for c, w in rest)
    lhs = "y'" if model.order == 1 else "y''"
    delay = f", dead time {model.delay:g} s" if model.delay else ""
    return f"{lhs} = {rhs} ({units}), y_eq = {model.y_eq:.6g}{delay}"


def _version() -> str:
    from twodof import __version__

    return __version__


def _measure(scenario: Path, out: Path, fmu_dir: Path | None, fu: float) -> dict[str, float]:
    """Run the scenario on the plant FMU; its settling time, overshoot [%], peak input."""
    from twodof.scenario.loading import load_scenario
    from twodof.scenario.runner import run_scenario

    result = run_scenario(load_scenario(scenario, fmu_dir), out, progress=False)
    values = {row.metric: float(row.value) for row in result.metrics.itertuples()}
    return {"settling_time": values["settling_time"],
            "overshoot": 100.0 * values["overshoot"],
            "peak_effort": values["peak_effort"] / fu}


def describe_model(identified: Identified, what: str) -> list[str]:
    """Return the lines describing an identified model: plant units, SI, derived figures.

    Natural frequency, damping and static gain are printed only for a stable second-order
    model; a time constant only for a stable lag; nothing derived for an integrator.
    """
    m, si = identified.model, identified.si
    others = ", ".join(f"{c.structure} {c.fit:.2f} %" for c in identified.candidates
                       if c.structure != m.structure)
    lines = [f"{what}: {m.structure} model, fit {m.fit:.4f} % (others: {others or 'none'})",
             f"  in the plant's units: {_model_text(m)}", f"  in SI: {_model_text(si)}"]
    if math.isfinite(si.natural_frequency):
        lines.append(f"  natural frequency {si.natural_frequency:.6g} rad/s, damping ratio "
                     f"{si.damping_ratio:.4g}, static gain {si.static_gain:.6g}")
    elif math.isfinite(si.time_constant):
        lines.append(f"  time constant {si.time_constant:.6g} s")
    if m.integrating:
        lines.append(f"  integrating: no rest output; the datum y_eq = {m.y_eq:.6g} is the "
                     f"initial output")
    elif m.order == 2 and not m.a0 < 0:
        lines.append("  a0 >= 0: no stable equilibrium, so no natural frequency, damping "
                     "ratio or static gain")
    return lines


def describe(result: DesignResult) -> list[str]:
    """Return the lines ``twodof design`` prints: model, design, files, the spec check."""
    tuned, m = result.tuned, result.identified.model
    lines = describe_model(result.identified, "identified")
    options = ", ".join(f"{k} = {v:.6g}" for k, v in tuned.options.items())
    p = tuned.prediction
    lines += [f"design: {tuned.kind} ({tuned.fmu}), {options} ({tuned.candidates} designs "
              f"simulated on the model)",
              f"  predicted: settling {p.settling_time:.4g} s, overshoot {p.overshoot:.3g} %",
              f"wrote {result.controller_fmu}", f"wrote {result.scenario}"]
    if result.measured:
        req, got = result.requested, result.measured
        verdict = "met" if result.met else "NOT met"
        lines.append(f"on the plant FMU: specs {verdict}")
        for key, label, unit in (("settling_time", "settling time", "s"),
                                 ("overshoot", "overshoot", "%"),
                                 ("peak_effort", "peak input", m.u_unit or "")):
            ok = got[key] <= req[key]
            lines.append(f"  {label:<13} {got[key]:.4g} {unit} (requested <= {req[key]:.4g}; "
                         f"{'margin' if ok else 'MISSED by'} {abs(req[key] - got[key]):.3g})")
    return lines


# the errors a design can end with, reported in one line by the command
DESIGN_ERRORS = (IdentificationError, TuningError)
