"""The ``twodof`` command line: one function per command, one parser that lists them all.

``run`` and ``check`` also take an SSP archive (``.ssp``) in place of a scenario
(:mod:`twodof.ssp.importer`).

Errors print one line, ``twodof: error: ...``, and exit with status 2 for bad input
(scenario, FMU files) or 1 for a failed run; ``--debug`` (anywhere on the line) shows the
traceback instead.
"""

from __future__ import annotations

import argparse
import errno
import logging
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twodof import __version__
from twodof.choices import (
    BACKENDS,
    CONTROLLERS,
    ENGINES,
    FIGURE_FORMATS,
    FMI_VERSIONS,
    STRUCTURES,
    TESTS,
)
from twodof.errors import ConfigError, FMUCallError, FMULoadError, RunTimeoutError, TwodofError
from twodof.locations import SSP_INPUTS, default_fmu_dir, find_scenario, shipped_scenarios_dir

if TYPE_CHECKING:
    from typing import TypeAlias

    from twodof.scenario.loading import Scenario

    #: The commands of the twodof parser (what ``add_subparsers`` returns).
    _Commands: TypeAlias = argparse._SubParsersAction[argparse.ArgumentParser]

#: What runs a command: the parsed options in, the exit status out.
_Handler = Callable[[argparse.Namespace], int]

__all__ = ["PROGRESS_LOGGER", "main", "parse_settings"]

_DESCRIPTION = ("FMI co-simulation of two-degree-of-freedom servo loops: run the shipped "
                "studies' scenarios or your own, check, sweep, design and export them.")

_EXAMPLES = """\
examples:
  (NAME: a scenario file, or a shipped scenario's name from `twodof list`; CASE: one of
  its cases; COMPONENT.PARAMETER: a parameter of one of its FMUs)
  twodof list                                   the studies and the shipped scenarios
  twodof run NAME                               run one into runs/NAME
  twodof run NAME --case CASE --out runs/CASE --format svg
  twodof run NAME --set COMPONENT.PARAMETER=7.5 --set simulation.stop_time=0.5
  twodof check NAME                             check a scenario, offline (nothing built)
  twodof check NAME --resolve                   ... against its built FMUs and designs
  twodof info QubeServo2                        a built-in FMU's variables and checks
  twodof sweep NAME --case CASE --vary "COMPONENT.PARAMETER=0.02:0.08:11"
  twodof export --tf 1,2 1,10 --rate 100 --name LeadLag
                                                an FMU of a python-control system
  twodof export-ssp NAME --case CASE -o loop.ssp
  twodof run loop.ssp                           run an SSP archive made by any tool
  twodof import-ssp loop.ssp -o loop.toml       turn it into a scenario (FMUs beside it)
  twodof report --out runs/report               every shipped scenario in one HTML file
  twodof claims --study STUDY                   one study's documented claims, checked

Built-in FMUs, for every command: a current one in the FMU directory (--fmus DIR, else
$TWODOF_FMU_DIR, else the user cache), else the one the wheel carries, else one built
into the FMU directory for this machine (needs pip install 'twodof[build]').
"""

#: The help of every --fmus option: the one resolution order (twodof.fmu.builder.ensure_fmu).
_FMUS_HELP = ("directory of built-in FMUs; a current FMU there is used, else the wheel's "
              "own, else one is built there (default: $TWODOF_FMU_DIR, else the user cache)")
#: The help of --backend where it chooses the built-in FMUs of a scenario.
_BACKEND_HELP = ("implementation of the built-in FMUs: native (C99, the default) or python "
                 "(the pythonfmu reference); overrides the scenario's simulation.backend")


def _scenario(args: argparse.Namespace) -> Scenario:
    from twodof.scenario.loading import load_scenario

    overrides = {**parse_settings(getattr(args, "set", None) or [])}
    if getattr(args, "engine", None):
        overrides["simulation.engine"] = args.engine
    step = getattr(args, "step", None)  # run and check read SSP archives too
    path = find_scenario(args.scenario, ssp=hasattr(args, "step"))
    if path.suffix.lower() in SSP_INPUTS:
        from twodof.ssp.importer import load_ssp

        return load_ssp(path, args.fmus, overrides, backend=args.backend, step=step)
    if step is not None:
        raise ConfigError("only for an SSP archive (a scenario states simulation.step)",
                          key="--step", value=step)
    return load_scenario(path, args.fmus, overrides, backend=args.backend,
                         fmi=getattr(args, "fmi", None))


def _setting_value(text: str) -> Any:
    """Read a ``--set`` value as TOML reads it (``7.5``, ``true``, ``[1, 2]``), else the text."""
    import tomllib

    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: python, gauss-seidel


def parse_settings(items: Sequence[str]) -> dict[str, Any]:
    """Turn ``--set NAME=VALUE`` options into overrides.

    The names are those of :func:`twodof.scenario.loading.override_path`.

    Parameters
    ----------
    items : sequence of str
        ``controller.Kp=7.5``, ``simulation.stop_time=0.5``, ``simulation.engine=python``.

    Returns
    -------
    dict
        Name → value, the value read as a TOML value where it is one, else as text.

    Raises
    ------
    ConfigError
        An item without ``=`` or without a name.
    """
    settings: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip() or not text.strip():
            raise ConfigError("must be NAME=VALUE, e.g. controller.Kp=7.5 or "
                              "simulation.stop_time=0.5", key="--set", value=item)
        settings[name.strip()] = _setting_value(text.strip())
    return settings


def _order_text(order: str | Sequence[str]) -> str:
    """Return ``gauss-seidel``, ``jacobi``, or ``controller → junction → plant``."""
    return order if isinstance(order, str) else " → ".join(order)


def _build(args: argparse.Namespace) -> int:
    import time

    from twodof.fmu.builder import build_all, fmu_names
    from twodof.fmu.native_builder import NativeBuildError, targets_of
    from twodof.results.safe_files import make_directory

    try:
        targets = targets_of(args.platforms)
    except ValueError as exc:
        raise ConfigError(str(exc), key="--platforms", value=args.platforms) from None
    dest = Path(args.dest) if args.dest else default_fmu_dir()
    files = _model_files(args)  # twodof build path/to/model.py: those components only
    make_directory(dest, "--dest", what="the FMU directory")
    names = [c.name for c in files] if files else fmu_names()  # built-in, then registered
    backends = BACKENDS if args.backend == "all" else (args.backend,)
    versions = (2, 3) if args.fmi == "all" else (int(args.fmi),)
    if files and any(c.native is None for c in files) and args.backend == "native":
        missing = next(c for c in files if c.native is None)
        raise ConfigError(f"{missing.model} has no C file beside it ({missing.model.stem}.c): "
                          f"the native FMU needs one (or give --native FILE.c)",
                          key="--backend", value="native")
    total = len(versions) * sum(1 for name in names for b in backends
                                if b == "python" or not files or next(c for c in files
                                                                      if c.name == name).native)
    done: dict[str, str] = {}
    start = [time.perf_counter()]

    def say(path: str, how: str) -> None:
        done[path] = how
        if not args.quiet:
            now = time.perf_counter()
            _progress_line(f"[{len(done)}/{total}] {Path(path).relative_to(dest)}: {how} "
                           f"({now - start[0]:.1f} s)")
            start[0] = now

    try:
        if files:
            paths = []
            for item in files:
                chosen = "python" if item.native is None else args.backend
                paths += build_all(dest, chosen, targets, force=args.force, progress=say,
                                   names=[item.name], fmi=versions)
        else:
            paths = build_all(dest, args.backend, targets, force=args.force, progress=say,
                              names=names, fmi=versions)
    except NativeBuildError as exc:
        raise TwodofError(str(exc)) from None
    except OSError as exc:
        raise ConfigError(f"cannot build into this directory: {exc.strerror or exc}",
                          key="--dest", value=str(dest)) from None
    for path in paths:
        how = done[str(path)].split(" from ")[0]
        print(f"{path}  ({path.stat().st_size / 1024:.0f} KiB, {how})")
    for item in files:
        _compare_backends(item, dest, args.backend, versions)
    return 0


def _model_files(args: argparse.Namespace) -> list[Any]:
    """Register the model files ``twodof build`` names (none: build every component)."""
    from twodof.fmu.registry import model_file_component

    if args.native and len(args.models) != 1:
        raise ConfigError("--native names the C file of one model file: give exactly one "
                          "model file with it", key="--native", value=args.native)
    found = [model_file_component(path, args.native) for path in args.models]
    names = [c.name for c in found]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"two model files define {twice[0]!r}: give each component once")
    return found


def _compare_backends(item: Any, dest: Path, backend: str, versions: Sequence[int]) -> None:
    """Check that a model file's two FMUs agree step by step, per FMI version built."""
    from twodof.fmu.backend_check import BackendMismatchError, compare_fmus, input_ranges
    from twodof.fmu.builder import fmu_file
    from twodof.fmu.component_model import interface

    if item.native is None:
        print(f"{item.name}: no C file beside {item.model.name}: the pythonfmu FMU only")
        return
    if backend != "all":
        return
    for version in versions:
        python = fmu_file(item.name, dest, "python", version)
        native = fmu_file(item.name, dest, "native", version)
        which = "" if versions == (2,) else f" (FMI {version}.0)"
        try:
            comparison = compare_fmus(python, native, ranges=input_ranges(interface(item)))
        except BackendMismatchError as exc:
            raise TwodofError(f"{item.name}: the pythonfmu and the native FMU{which} disagree: "
                              f"{exc} (the C file must compute what the model file does)"
                              ) from None
        print(f"{item.name}: the pythonfmu and the native FMU{which} {comparison}")


def _export(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from twodof.app.export import (
        coefficients,
        export_fmu,
        load_system,
        parse_describe,
        signal_from_text,
        tf_system,
    )
    from twodof.fmu.native_builder import targets_of

    try:
        targets = targets_of(args.platforms)
    except ValueError as exc:
        raise ConfigError(str(exc), key="--platforms", value=args.platforms) from None
    system = None
    if args.tf is not None:
        system = tf_system(coefficients(args.tf[0]), coefficients(args.tf[1]))
    elif args.ss is not None:
        system = load_system(args.ss)
    elif args.system is not None:
        system = load_system(args.system)
    texts = dict(parse_describe(args.describe or []))
    signals = {}
    for kind in ("input", "output"):
        given = getattr(args, kind)
        if given is not None:
            signals[kind] = [signal_from_text(text, kind) for text in given]
            signals[kind] = [replace(s, description=texts.pop(s.name, ""))
                             for s in signals[kind]]
    if texts:
        raise ConfigError("names no --input or --output", key="--describe",
                          value=next(iter(texts)))
    if args.pid is None and (args.filter is not None or args.tracking_time is not None):
        raise ConfigError("--filter and --tracking-time go with --pid", key="--pid")
    b, c = args.setpoint_weights
    out = export_fmu(system, pid=args.pid, pid_filter=args.filter, form=args.form, b=b, c=c,
                     rate=args.rate, method=args.method, prewarp=args.prewarp,
                     inputs=signals.get("input"), outputs=signals.get("output"),
                     anti_windup=args.anti_windup, tracking_time=args.tracking_time,
                     tracking_gain=args.tracking_gain, x0=args.x0,
                     steady_state=args.steady_state, name=args.name,
                     description=args.description, dest=args.dest, backend=args.backend,
                     fmi=args.fmi, targets=targets)
    for path in out.fmus.values():
        print(path)
    return 0


def _run(args: argparse.Namespace) -> int:
    from twodof.scenario.runner import run_scenario

    scenario = _scenario(args)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    try:
        result = run_scenario(scenario, out, args.case, timeout=args.timeout,
                              progress=None if not args.quiet else False,
                              formats=args.format or ["png"], isolate=args.isolate)
    except (FMUCallError, RunTimeoutError) as exc:
        if args.debug:
            raise
        # one line: what failed, where and why, and what was kept
        kept = "" if exc.results is None else \
            f" [results up to t = {exc.results['time'].iloc[-1]:.9g} s written to {out}]"
        print(f"twodof: error: {exc}{kept}", file=sys.stderr)
        return 1
    for path in result.files:
        print(path)
    units = result.metric_units
    for key, value in result.metric_values.items():
        shown = "n/a" if value is None else value if isinstance(value, str) else f"{value:.6g}"
        unit = units.get(key.removesuffix(".paper")) or ""
        print(f"  {key:<32} {shown} {'' if unit == '1' else unit}".rstrip())
    return 0


def _report(args: argparse.Namespace) -> int:
    from twodof.app.report import write_report

    out = Path(args.out) if args.out else Path("runs") / "report"
    fmus = Path(args.fmus) if args.fmus else None
    command = " ".join(["twodof", *sys.argv[1:]]) if sys.argv[1:2] == ["report"] \
        else "twodof report"
    scenarios = [find_scenario(name) for name in args.scenario] if args.scenario else None
    path = write_report(out, scenarios, fmu_dir=fmus, command=command,
                        overrides=parse_settings(args.set or []),
                        progress=None if args.quiet else _progress_line)
    print(path)
    return 0


#: Progress of long commands goes through this logger, shown only on a terminal.
PROGRESS_LOGGER = "twodof.progress"


def _on_terminal() -> bool:
    """Whether stderr is a terminal: progress lines are for a person watching."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # a replaced or closed stream
        return False


def _progress_line(text: str) -> None:
    """Print one progress line of a long command on stderr, on a terminal only."""
    if _on_terminal():
        print(f"twodof: {text}", file=sys.stderr, flush=True)


def _claims(args: argparse.Namespace) -> int:
    from twodof.claims import all_claims, claims_of, evaluate, shipped_runs
    from twodof.results.safe_files import make_directory
    from twodof.studies.discovery import find_study

    fmus = make_directory(args.fmus, "--fmus", what="the FMU directory") if args.fmus else None
    if args.study is not None:
        try:
            find_study(args.study)
        except KeyError as exc:
            raise ConfigError(str(exc.args[0]), key="--study", value=args.study) from None
    claims = all_claims() if args.study is None else claims_of(args.study)
    runs = shipped_runs(fmus, progress=None if args.quiet else _progress_line)
    results = evaluate(claims, runs)
    key_width = max(len(r.claim.key) for r in results) + 2
    verdict_width = max(len(r.claim.verdict) for r in results) + 2
    for r in results:
        print(f"{r.claim.key:<{key_width}}{r.claim.verdict:<{verdict_width}}{r.status}")
        if not args.quiet:
            print(f"    the paper: {r.paper}\n    twodof:    {r.finding}\n"
                  f"    criterion: {r.criterion}\n    test:      {r.claim.test}")
    failed = [r.claim.key for r in results if not r.holds]
    print(f"{len(results) - len(failed)} of {len(results)} claims hold"
          + (f"; not: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0


def _check(args: argparse.Namespace) -> int:
    scenario = _scenario(args)
    if args.resolve:  # build, fetch and design, then check against the real FMUs
        from twodof.scenario.resolve import resolve_scenario
        from twodof.scenario.runner import check_scenario

        scenario = resolve_scenario(scenario)
        for case, master in zip(scenario.cases, check_scenario(scenario), strict=True):
            _checked_line(scenario, case, master)
        return 0
    from twodof.scenario.offline_check import check_offline

    for found in check_offline(scenario):
        if found.checked is None:
            print(f"{scenario.name}.{found.case.name}: read, not checked against its FMUs "
                  f"({'; '.join(found.missing)}: not fetched; twodof check --resolve "
                  f"fetches and checks it)")
        else:
            _checked_line(scenario, found.case, found.checked)
    return 0


def _checked_line(scenario: Scenario, case: Any, checked: Any) -> None:
    """Print ``NAME.CASE: ok (N FMUs, T steps of H s, ORDER)`` for a checked case."""
    print(f"{scenario.name}.{case.name}: ok ({len(case.loop.components)} FMUs, "
          f"{checked.n_ticks} steps of {checked.step:g} s, {_order_text(case.loop.order)})")


def _export_ssp(args: argparse.Namespace) -> int:
    from twodof.ssp.export import export_ssp

    scenario = _scenario(args)
    done = export_ssp(scenario, args.case, args.out)
    print(done.path)
    print(f"  case {done.case}: {len(done.components)} FMUs ({', '.join(done.components)}), "
          f"{done.connections} connections, step {done.step:g} s, "
          f"t = {done.start_time:g} .. {done.stop_time:g} s")
    if done.sources:
        print(f"  sources as SignalSource FMUs: {', '.join(done.sources)}")
    for target, value in done.held_inputs.items():
        print(f"  input {target} driven by nothing: a constant source of {value:g}")
    if done.order != "jacobi":
        print(f'  note: SSP tools step all FMUs in parallel, as order = "jacobi" does here '
              f"(this case runs {_order_text(done.order)})")
    if done.multirate and done.order != "jacobi":
        print("  note: multi-rate loop: SSP tools publish a slow controller's output when its "
              "step ends, this case's Gauss-Seidel order at once")
    return 0


def _import_ssp(args: argparse.Namespace) -> int:
    from twodof.ssp.importer import convert_ssp

    done = convert_ssp(find_scenario(args.ssp, ssp=True), args.out, args.resources,
                       args.step)
    print(args.out)
    folders = sorted({str(Path(p).parent) for p in done.fmus.values()})
    print(f"  {len(done.components)} FMUs ({', '.join(done.components)}) in "
          f"{', '.join(folders)}, {done.connections} connections, step {done.step:g} s "
          f"({done.step_from}), t = {done.start_time:g} .. {done.stop_time:g} s")
    if done.case is None:
        print('  order = "jacobi" (SSP tools step all FMUs in parallel); no metrics, base case '
              'only: add them to the scenario')
        return 0
    sources = f"; sources again: {', '.join(done.sources)}" if done.sources else ""
    print(f'  order = "jacobi" (SSP tools step all FMUs in parallel); case {done.case} with '
          f"its metrics and figure from twodof's annotation{sources}")
    return 0


def _nominal(scenario: Path, case: str | None, names: list[str], fmu_dir: str | None
             ) -> dict[str, float]:
    """Value of each varied parameter in the case as written (or the FMU's start value)."""
    from twodof.cosim.master import Master
    from twodof.scenario.loading import load_case
    from twodof.scenario.resolve import resolve_case

    loaded = resolve_case(load_case(scenario, case, {}, fmu_dir), scenario)
    master = Master(loaded.loop)  # checks only, runs nothing
    nominal: dict[str, float] = {}
    for name in names:
        comp, _, var = name.partition(".")
        if comp in master.descriptions and "." not in var:
            value = master.parameter_values(comp).get(master.real_name(comp, var))
            if isinstance(value, int | float):
                nominal[name] = float(value)
    return nominal


def _sweep(args: argparse.Namespace) -> int:
    from twodof.app.sweep import parse_vary, run_sweep
    from twodof.plotting.sweep_figures import plot_sweep

    variations = [parse_vary(v) for v in args.vary]
    scenario = find_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("runs") / f"sweep_{scenario.stem}"
    result = run_sweep(scenario, variations, case=args.case, samples=args.samples,
                       seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                       out_dir=out, resume=args.resume, fmu_dir=args.fmus,
                       backend=args.backend, fmi=args.fmi, engine=args.engine,
                       progress=not args.quiet, timeout=args.timeout,
                       isolate=args.isolate)
    names = [v.name for v in variations]
    metric = args.metric
    if metric not in result.table:
        candidates = [c for c in result.table.columns if c not in (*names, "run", "status",
                                                                    "error")]
        metric = candidates[0] if candidates else "status"
    files = [*result.files]
    if metric != "status":
        files.append(plot_sweep(
            result.table, names, metric, out / f"sweep_{scenario.stem}.png",
            monte_carlo=variations[0].kind != "grid",
            nominal=_nominal(scenario, args.case, names, args.fmus),
            pass_below=args.pass_below, title=f"{scenario.stem} ({args.case or 'base'})",
            units=result.units))
    for path in files:
        print(path)
    done = len(result.table)
    print(f"  {done} runs ({result.skipped} resumed), {result.failed} failed or diverged")
    if metric in result.table and metric != "status":
        column = result.table[metric]
        unit = result.units.get(metric) or ""
        print(f"  {metric}: min {column.min():.6g}, median {column.median():.6g}, "
              f"max {column.max():.6g} {'' if unit == '1' else unit}".rstrip())
    return 0


def _identify(args: argparse.Namespace) -> int:
    from twodof.app.identify import identify_model
    from twodof.design.identification import IdentificationError

    structures = args.structure or None
    try:
        found = identify_model(_fmu_argument(args.fmu, args.fmus), args.input, args.output,
                               test=args.test, amplitude=args.amplitude,
                               duration=args.duration, period=args.period,
                               step_time=args.step_time, max_delay=args.max_delay,
                               min_fit=args.min_fit,
                               **({"structures": structures} if structures else {}))
    except IdentificationError as exc:
        raise TwodofError(f"cannot identify {args.fmu}: {exc}") from None
    from twodof.app.autodesign import describe_model

    for line in describe_model(found, f"{args.fmu} ({args.output} from {args.input})"):
        print(line)
    return 0


def _design(args: argparse.Namespace) -> int:
    from twodof.app.autodesign import (
        DESIGN_ERRORS,
        DesignOutput,
        DesignSpec,
        IdentificationTest,
        describe,
        design_controller,
    )

    spec = DesignSpec(settling=args.settling, overshoot=args.overshoot, limit=args.limit,
                      reference=args.reference, rate=args.rate)
    test = IdentificationTest(test=args.test, amplitude=args.amplitude,
                              duration=args.duration, period=args.period,
                              max_delay=args.max_delay, min_fit=args.min_fit,
                              **({"structures": args.structure} if args.structure else {}))
    output = DesignOutput(name=args.name, out=args.out, backend=args.backend,
                          fmi=args.fmi, fmu_dir=args.fmus)
    try:
        result = design_controller(args.fmu, args.input, args.output, args.controller, spec,
                                   test=test, output=output)
    except DESIGN_ERRORS as exc:
        raise TwodofError(f"cannot design for {args.fmu}: {exc}") from None
    for line in describe(result):
        print(line)
    return 0 if result.met else 1


def _cache(args: argparse.Namespace) -> int:
    from twodof.design import cache

    if args.action == "clear":
        removed = cache.clear()
        print(f"{cache.cache_dir()}: {removed} cached result{'s' * (removed != 1)} removed")
        return 0
    found = cache.info()
    state = "" if cache.enabled() else f" (off: ${cache.CACHE_ENV})"
    print(f"designs and analyses: {found.directory}{state}")
    print(f"  {found.files} files, {found.size / 1024:.0f} KiB; {found.current} computed by "
          f"the code installed now, {found.files - found.current} by other code (never read)")
    return 0


def _fetch(args: argparse.Namespace) -> int:
    from twodof.scenario.thirdparty import fetch_thirdparty

    try:
        paths = fetch_thirdparty(args.dest)
    except RuntimeError as exc:
        raise TwodofError(str(exc)) from None
    for path in paths:
        print(path)
    return 0


def _scenario_directory(text: str) -> Path:
    """Return the directory ``list`` was given, or say in one line why it is none."""
    directory = Path(text)
    try:
        if not directory.resolve(strict=True).is_dir():
            raise ConfigError("not a directory (give the directory of the scenario files)",
                              file=text)
        if not any(directory.glob("*.toml")):  # (and readable)
            raise ConfigError("no scenario files (*.toml) here", file=text)
    except RuntimeError:  # Python < 3.13 reports a symlink loop so
        raise ConfigError("a symbolic link loop", file=text) from None
    except OSError as exc:
        reason = {errno.ENOENT: "no such directory",
                  errno.ELOOP: "a symbolic link loop"}.get(exc.errno or 0)
        raise ConfigError(reason or f"cannot read it: {exc.strerror or exc}",
                          file=text) from None
    return directory


def _list_directory(directory: Path, heading: str) -> None:
    from twodof.scenario.toml_file import read_toml

    files = sorted(directory.glob("*.toml"))
    if not files:
        raise ConfigError("no scenario files (*.toml) here", file=str(directory))
    print(heading)
    width = max(len(f.stem) for f in files)
    for f in files:
        try:
            data = read_toml(f)
            cases = data.get("cases", {})
            names = ", ".join(cases) if isinstance(cases, dict) else "?"
            print(f"  {f.stem:<{width}}  {data.get('title', '')}  [cases: {names or 'base'}]")
        except ConfigError as exc:
            print(f"  {f.stem:<{width}}  (unreadable: {exc.reason})")


def _list(args: argparse.Namespace) -> int:
    # the directory is checked before anything is printed: a mistake is the only output
    directory = None if args.directory is None else _scenario_directory(args.directory)
    from twodof.locations import study_scenarios
    from twodof.studies.discovery import study_names

    shipped = shipped_scenarios_dir()
    print(f"studies: {', '.join(study_names()) or 'none'} (a scenario NAME_* is study NAME's)")
    _list_directory(shipped, f"shipped ({shipped}; run one by name: twodof run NAME):")
    for own in sorted({p.parent for p in study_scenarios()}):
        _list_directory(own, f"of studies ({own}; run one by name):")
    if directory is not None and directory.resolve() != shipped.resolve():
        _list_directory(directory, f"in {directory}:")
    return 0


def _info(args: argparse.Namespace) -> int:
    from twodof.app.info import describe_fmu, format_report

    print(format_report(describe_fmu(_fmu_argument(args.fmu, args.fmus, args.backend))))
    return 0


def _fmu_argument(value: str, fmu_dir: str | None, backend: str | None = None) -> Path:
    """Resolve an FMU path, a component's name (built on demand) or ``thirdparty:NAME``."""
    from twodof.fmu.builder import BUILTIN_FMUS, DEFAULT_BACKEND, ensure_fmu, fmu_names
    from twodof.fmu.native_builder import NativeBuildError
    from twodof.scenario.thirdparty import fmu_path

    directory = Path(fmu_dir) if fmu_dir else default_fmu_dir()
    if value in BUILTIN_FMUS or value in fmu_names():  # a registered one (how to add one)
        try:
            return ensure_fmu(value, directory, backend or DEFAULT_BACKEND)
        except NativeBuildError as exc:  # a registered component's C file, say
            raise TwodofError(str(exc)) from None
    return fmu_path(value, directory)


def _parser() -> argparse.ArgumentParser:
    """Build the ``twodof`` parser: the shared options, then each command in help order."""
    common = _common_options()
    parser = argparse.ArgumentParser(
        prog="twodof", description=_DESCRIPTION, epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter, parents=[common])
    parser.add_argument("--version", action="version", version=f"twodof {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (_add_build, _add_export, _add_run, _add_report, _add_claims, _add_check,
                _add_sweep, _add_export_ssp, _add_import_ssp, _add_info, _add_identify, _add_design,
                _add_cache, _add_fetch, _add_list):
        add(sub, common)
    return parser


# -- the parts of the parser: options shared by several commands ---------------------------

def _common_options() -> argparse.ArgumentParser:
    """Return the parent parser of the options every command takes (``--debug``).

    ``--debug`` is accepted before and after the subcommand: every subparser inherits it
    with ``SUPPRESS`` as its default, so a value given at the top is not reset by the
    subcommand's default.

    Returns
    -------
    argparse.ArgumentParser
        A parser without help, to pass as ``parents=[...]``.
    """
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show tracebacks on errors")
    return common


def _command(sub: _Commands, common: argparse.ArgumentParser, name: str, func: _Handler,
             text: str, example: str) -> argparse.ArgumentParser:
    """Add the parser of one command, which runs ``func``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The commands of the ``twodof`` parser.
    common : argparse.ArgumentParser
        The options every command takes (:func:`_common_options`).
    name : str
        The command (``run``).
    func : callable
        Runs the command on the parsed options and returns the exit status.
    text : str
        What the command does: its line in ``twodof --help`` and its description.
    example : str
        One command line, shown at the end of the command's help.

    Returns
    -------
    argparse.ArgumentParser
        The command's parser, for its arguments.
    """
    p = sub.add_parser(name, help=text, description=text, parents=[common],
                       epilog=f"example:\n  {example}",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=func)
    return p


def _fmi_argument(p: argparse.ArgumentParser) -> None:
    """Add ``--fmi 2|3``, the FMI version of the built-in FMUs a scenario does not fix."""
    p.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=None,
                   help="FMI version of the built-in FMUs whose [fmus.NAME] table has no "
                        "fmi key (default 2)")


def _fmus_argument(p: argparse.ArgumentParser) -> None:
    """Add ``--fmus DIR``, the directory of the built-in FMUs."""
    p.add_argument("--fmus", default=None, help=_FMUS_HELP)


def _backend_argument(p: argparse.ArgumentParser, text: str = _BACKEND_HELP) -> None:
    """Add ``--backend``, one of the implementations of the built-in FMUs.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    text : str, optional
        The help: what the backend is chosen for (default: the built-in FMUs of a
        scenario).
    """
    p.add_argument("--backend", choices=BACKENDS, default=None, help=text)


def _scenario_arguments(p: argparse.ArgumentParser, ssp: bool = False) -> None:
    """Add the scenario (a file or a shipped name), then ``--fmus`` and ``--backend``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    ssp : bool, optional
        Whether the command also takes an SSP archive in place of a scenario (and so
        ``--step`` for one whose SSD states no step).
    """
    p.add_argument("scenario", help="scenario file (.toml), a shipped scenario's name"
                   + (", or an SSP archive (.ssp, .ssd)" if ssp else ""))
    if ssp:
        _step_argument(p)
    _fmus_argument(p)
    _backend_argument(p)


def _set_argument(p: argparse.ArgumentParser, report: bool = False) -> None:
    """Add ``--set NAME=VALUE`` (repeatable), read by :func:`parse_settings`.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    report : bool, optional
        Whether the command runs several scenarios (``report``), so that a setting can
        name the one it is for.
    """
    p.add_argument("--set", action="append", metavar="NAME=VALUE", default=None,
                   help="override a component parameter (controller.Kp=7.5) or a "
                        "scenario key (simulation.stop_time=0.5), checked as the "
                        "scenario file's; repeatable"
                        + ("; SCENARIO:NAME=VALUE sets it in one scenario only"
                           if report else ""))


def _step_argument(p: argparse.ArgumentParser) -> None:
    """Add ``--step``, the base step of an SSP archive whose SSD states none."""
    p.add_argument("--step", type=float, default=None,
                   help="base step [s] of an SSP whose SSD states none (OSP "
                        "baseStepSize, OMSimulator stepSize); overrides the SSD's")


def _engine_argument(p: argparse.ArgumentParser) -> None:
    """Add ``--engine``, who steps the ticks (:data:`twodof.choices.ENGINES`)."""
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help="who steps the ticks: the compiled loop (auto: where it can be "
                        "built) or the Python reference loop, with the same results; "
                        "overrides the scenario's simulation.engine")


def _test_arguments(p: argparse.ArgumentParser, required: bool) -> None:
    """Add the plant FMU and the test that identifies it (``identify`` and ``design``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    required : bool
        Whether the test's amplitude and period must be given (``identify``; ``design``
        chooses them from the plant and the specs, and its test's duration too).
    """
    p.add_argument("fmu", help="the plant FMU: any FMI 2.0 co-simulation FMU file, a "
                               "built-in FMU name or thirdparty:NAME")
    p.add_argument("--input", required=True, help="the plant's input (actuator)")
    p.add_argument("--output", required=True, help="the plant's measured output")
    p.add_argument("--test", choices=TESTS, default="step",
                   help="test signal (pulse: up at 10 %%, back at 50 %% of the test)")
    p.add_argument("--amplitude", type=float, required=required, default=None,
                   help="test signal height, in the input's unit")
    p.add_argument("--duration", type=float, default=2.0 if required else None,
                   help="test length [s]")
    p.add_argument("--period", type=float, required=required, default=None,
                   help="communication step of the test [s]")
    p.add_argument("--structure", action="append", default=None, choices=STRUCTURES,
                   help="model structure to consider (repeatable; default all, the "
                        "simplest that explains the response is chosen)")
    p.add_argument("--max-delay", type=float, default=0.0,
                   help="largest input dead time searched [s] (default 0: none)")
    p.add_argument("--min-fit", type=float, default=95.0,
                   help="smallest acceptable fit [%%] (default 95)")
    _fmus_argument(p)


# -- the parts of the parser: one function per command, in the order of twodof --help ------
# Each adds its command to ``sub``, the commands of the twodof parser, with ``common``, the
# options every command takes, as a parent (:func:`_command`).

def _add_build(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof build``: every FMU, built in or registered, current, into an FMU directory."""
    p = _command(sub, common, "build", _build, "put every FMU (the built-in ones and those of "
                 "components registered on $TWODOF_COMPONENT_PATH or by entry points), "
                 "current, into an FMU directory: kept if current, copied from the wheel "
                 "where it carries them, else compiled (pip install 'twodof[build]')",
                 "twodof build --dest fmus --platforms all")
    p.add_argument("models", nargs="*", metavar="MODEL.py",
                   help="model files of your own (the model class and its INTERFACE; its C "
                        "file beside it, same stem): build only these, and check that their "
                        "two FMUs agree bit for bit (default: every component)")
    p.add_argument("--native", default=None, metavar="FILE.c",
                   help="the C file of the one model file given (default: MODEL.c beside it)")
    p.add_argument("--dest", default=None,
                   help="output directory (default: $TWODOF_FMU_DIR or the user cache); "
                        "native FMUs go to its native/ folder, FMI 3.0 ones to its fmi3/ "
                        "folder")
    p.add_argument("--backend", choices=("all", *BACKENDS), default="all",
                   help="which implementations to build (default: all)")
    p.add_argument("--platforms", default="host",
                   help="binaries of the native FMUs: host (this machine's, the default), "
                        "all, or FMI platforms linux64,win64,darwin64")
    p.add_argument("--fmi", choices=("2", "3", "all"), default="2",
                   help="FMI version of the FMUs: 2 (the default), 3 (FMI 3.0, in the fmi3/ "
                        "folder) or all (both)")
    p.add_argument("--force", action="store_true",
                   help="compile every FMU, even where a current one exists")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _add_export(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof export``: an FMU of a python-control LTI system or a PID law."""
    p = _command(sub, common, "export", _export, "export a python-control LTI system (tf, "
                 "ss, zpk; continuous or discrete; SISO or MIMO) or a PID law as FMUs: "
                 "sampled at a stated rate, with saturation, dead zone, output limits, "
                 "quantization and anti-windup (docs: export)",
                 "twodof export --tf 1,2 1,10 --rate 100 --name LeadLag "
                 "--input e:rad --output u:V:-5:5")
    form = p.add_mutually_exclusive_group(required=True)
    form.add_argument("system", nargs="?", default=None,
                      help="MODULE.py:NAME, a Python file defining a python-control system "
                           "object, or FILE.npz with arrays A, B, C, D[, dt]")
    form.add_argument("--tf", nargs=2, metavar=("NUM", "DEN"),
                      help="transfer function: numerator and denominator coefficients, "
                           "highest power first, each a list: 1,2 1,10 (a leading minus: "
                           "\"[-1, 2]\")")
    form.add_argument("--ss", metavar="FILE.npz",
                      help="state space from arrays A, B, C, D and optionally dt (0 or "
                           "absent: continuous)")
    form.add_argument("--pid", nargs=3, type=float, metavar=("KP", "KI", "KD"),
                      help="a PID law with inputs r, y and output u (see --form, --filter, "
                           "--setpoint-weights)")
    p.add_argument("--filter", type=float, default=None, metavar="N",
                   help="PID derivative filter N [rad/s]: Kd N s/(s + N)")
    p.add_argument("--form", default="parallel", help="PID form: parallel (Kp + Ki/s + "
                   "Kd N s/(s+N)) or ideal (Kp (1 + Ki/s + Kd N s/(s+N)))")
    p.add_argument("--setpoint-weights", nargs=2, type=float, default=(1.0, 1.0),
                   metavar=("B", "C"), help="PID set-point weights of the proportional and "
                   "derivative terms (default 1 1)")
    p.add_argument("--rate", type=float, default=None,
                   help="sample rate [Hz]: the FMU's period is 1/RATE (default: a discrete "
                        "system's own dt)")
    p.add_argument("--method", default=None,
                   help="discretization of a continuous system: zoh (default), tustin, matched")
    p.add_argument("--prewarp", type=float, default=None,
                   help="Tustin prewarp frequency [rad/s]")
    p.add_argument("--input", action="append", default=None,
                   metavar="NAME[:UNIT[:MIN:MAX[:DEAD_ZONE]]]",
                   help="one per input, in order: name, unit, saturation limits, dead-zone "
                        "half-width (empty fields: none)")
    p.add_argument("--output", action="append", default=None,
                   metavar="NAME[:UNIT[:MIN:MAX[:RESOLUTION]]]",
                   help="one per output, in order: name, unit, output limits, quantization "
                        "step (empty fields: none)")
    p.add_argument("--describe", action="append", default=None, metavar="NAME=TEXT",
                   help="description of an input or output (repeatable)")
    p.add_argument("--anti-windup", default="none",
                   help="none (default), back-calculation or conditional (needs output "
                        "limits and an integrating mode)")
    p.add_argument("--tracking-time", type=float, default=None,
                   help="PID back-calculation tracking time Tt [s]")
    p.add_argument("--tracking-gain", type=float, default=None,
                   help="back-calculation gain kt of another system: L = kt B D^+ "
                        "(default 1)")
    start = p.add_mutually_exclusive_group()
    start.add_argument("--x0", nargs="+", type=float, default=None,
                       help="initial state (default zeros)")
    start.add_argument("--steady-state", nargs="+", type=float, default=None,
                       metavar="U", help="start at the steady state of these inputs")
    p.add_argument("--name", default="LTISystem", help="model identifier (default LTISystem)")
    p.add_argument("--description", default="", help="one line for the FMU's description")
    p.add_argument("--dest", default="fmus", help="FMU directory (default fmus): "
                   "DEST/NAME.fmu and DEST/native/NAME.fmu; FMI 3.0 under DEST/fmi3/")
    p.add_argument("--backend", choices=("all", *BACKENDS), default="all",
                   help="which FMUs (default: all)")
    p.add_argument("--fmi", choices=("2", "3", "all"), default="2",
                   help="FMI version: 2 (default), 3, or all (both)")
    p.add_argument("--platforms", default="host",
                   help="binaries of the native FMU: host (default), all, or "
                        "linux64,win64,darwin64")


def _add_run(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof run``: run a scenario (or an SSP archive) and write its results."""
    p = _command(sub, common, "run", _run, "run a scenario and write its results",
                 "twodof run NAME --case CASE --out runs/CASE")
    _scenario_arguments(p, ssp=True)
    _engine_argument(p)
    _fmi_argument(p)
    _set_argument(p)
    p.add_argument("--out", default=None, help="output directory (default: runs/NAME); a "
                   "previous run there is replaced whole")
    p.add_argument("--case", action="append", help="run only this case (repeatable)")
    p.add_argument("--timeout", type=float, default=None,
                   help="wall-clock limit per case [s]; a case over it is stopped "
                        "and recorded as timeout")
    p.add_argument("--format", action="append", choices=FIGURE_FORMATS,
                   help="figure format (repeatable; default png)")
    p.add_argument("--isolate", action="store_true",
                   help="run each case in a child process: --timeout then also stops an "
                        "FMU call that never returns, and an FMU crash ends only its case")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _add_report(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof report``: every shipped scenario (or those named) in one HTML file."""
    p = _command(sub, common, "report", _report, "run every shipped scenario and write one "
                 "self-contained HTML report (figures inline, paper values beside ours)",
                 "twodof report --out runs/report")
    p.add_argument("--out", default=None, help="output directory (default: runs/report); "
                   "its report.html is replaced")
    p.add_argument("--scenario", action="append", default=None, metavar="NAME",
                   help="report only this scenario (a shipped name or a file; repeatable; "
                        "default every shipped scenario)")
    _fmus_argument(p)
    _set_argument(p, report=True)
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def _add_claims(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof claims``: the studies' documented claims, checked."""
    p = _command(sub, common, "claims", _claims, "compute every claim of the studies' "
                 "documentation and check its criterion (exit 1 when one does not hold)",
                 "twodof claims --study NAME")
    p.add_argument("--study", default=None, metavar="NAME",
                   help="only this study's claims (`twodof list` names the studies)")
    _fmus_argument(p)
    p.add_argument("--quiet", action="store_true",
                   help="one line per claim, no progress lines")


def _add_check(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof check``: check a scenario (or an SSP archive) without running it."""
    p = _command(sub, common, "check", _check, "check a scenario without running it: "
                 "fast and offline, built-in FMUs checked by their interface tables "
                 "(nothing built, fetched or designed); --resolve checks the real FMUs",
                 "twodof check NAME")
    _scenario_arguments(p, ssp=True)
    _engine_argument(p)
    _set_argument(p)
    p.add_argument("--resolve", action="store_true",
                   help="first build or locate the built-in FMUs, fetch the third-party "
                        "ones and compute the designs (as a run does), then check the "
                        "scenario against those FMUs and the designs' values")


def _add_sweep(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof sweep``: one case over a grid or a Monte Carlo sample."""
    p = _command(sub, common, "sweep", _sweep, "run a case over a grid or Monte Carlo sample",
                 'twodof sweep NAME --case CASE --vary "COMPONENT.PARAMETER=0.02:0.08:11"')
    p.add_argument("scenario", help="scenario file (.toml) or a shipped scenario's name")
    p.add_argument("--vary", action="append", required=True, metavar="NAME=SPEC",
                   help="COMPONENT.PARAMETER (or a dotted key) = lo:hi:n | a,b,c | "
                        "uniform(lo,hi) | normal(mean,std[,lo,hi]); repeatable")
    p.add_argument("--case", default=None, help="the case to vary")
    p.add_argument("--samples", type=int, default=None, help="Monte Carlo draws")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: cores; 1 = this process)")
    p.add_argument("--scheduler", default=None, help="dask.distributed scheduler address "
                   "(needs the cluster extra: pip install 'twodof[cluster]')")
    p.add_argument("--out", default=None, help="output directory (default: runs/sweep_NAME)")
    p.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    p.add_argument("--metric", default="settling_time", help="metric to plot")
    p.add_argument("--pass-below", type=float, default=None,
                   help="pass/fail threshold of the metric (two-parameter map)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--timeout", type=float, default=None,
                   help="wall-clock limit per run [s]; a run over it is recorded as timeout")
    p.add_argument("--isolate", action="store_true",
                   help="run each run in a child process: --timeout then also stops an FMU "
                        "call that never returns, and an FMU crash fails only its run")
    _fmus_argument(p)
    _backend_argument(p)
    _fmi_argument(p)
    _engine_argument(p)


def _add_export_ssp(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof export-ssp``: one case of a scenario as an SSP 1.0 archive."""
    p = _command(sub, common, "export-ssp", _export_ssp, "write one case of a scenario as "
                 "an SSP 1.0 archive", "twodof export-ssp NAME --case CASE -o loop.ssp")
    _scenario_arguments(p)
    _set_argument(p)
    p.add_argument("--case", default=None,
                   help="the case to export (required when the scenario has several)")
    p.add_argument("-o", "--out", required=True, help="the archive to write (.ssp)")


def _add_import_ssp(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof import-ssp``: an SSP 1.0 archive of any tool as a scenario."""
    p = _command(sub, common, "import-ssp", _import_ssp, "turn an SSP 1.0 archive of any "
                 "tool into a scenario, its FMUs extracted beside it",
                 "twodof import-ssp loop.ssp -o loop.toml")
    p.add_argument("ssp", help="the SSP archive (.ssp), or a .ssd file beside its resources")
    p.add_argument("-o", "--out", required=True, help="the scenario file to write (.toml)")
    p.add_argument("--resources", default=None, help="directory for the FMUs (default: "
                   "NAME_resources beside the scenario)")
    _step_argument(p)


def _add_info(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof info``: an FMU's variables, capabilities and contract checks."""
    p = _command(sub, common, "info", _info, "describe an FMU: variables, units, ranges, "
                 "platforms, capabilities, and our contract checks", "twodof info QubeServo2")
    p.add_argument("fmu", help="an .fmu file, a built-in FMU name or thirdparty:NAME")
    _fmus_argument(p)
    _backend_argument(p, "for a built-in FMU name: which implementation to describe, "
                         "native (C99, the default) or python (the pythonfmu reference)")


def _add_identify(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof identify``: a low-order model fitted to a plant FMU's test response."""
    p = _command(sub, common, "identify", _identify, "fit a low-order model to a plant "
                 "FMU's test response, in the plant's and in SI units",
                 "twodof identify thirdparty:Mass_Damper --input f --output y "
                 "--amplitude 100 --period 1e-4")
    _test_arguments(p, required=True)
    p.add_argument("--step-time", type=float, default=None,
                   help="when the step comes [s] (default 10 %% of the test)")


def _add_design(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof design``: identify a plant FMU, tune a controller, write and check it."""
    p = _command(sub, common, "design", _design, "identify a plant FMU, tune a PD, linear "
                 "or CNF controller for settling time and overshoot, write the controller "
                 "FMU and a scenario, and check them on the plant",
                 "twodof design plant.fmu --input V --output angle --controller cnf "
                 "--settling 0.3 --overshoot 2 --limit 10 --reference 30")
    _test_arguments(p, required=False)
    p.add_argument("--controller", choices=tuple(CONTROLLERS), default="pd",
                   help="controller to tune (default pd)")
    p.add_argument("--settling", type=float, required=True,
                   help="2 %% settling time of the reference step [s]")
    p.add_argument("--overshoot", type=float, default=5.0,
                   help="largest overshoot [%%] (default 5)")
    p.add_argument("--rate", type=float, default=1000.0,
                   help="controller sample rate [Hz] (default 1000)")
    p.add_argument("--limit", type=float, default=None,
                   help="input limit |u| <= LIMIT in the input's unit (default: its "
                        "declared range)")
    p.add_argument("--reference", type=float, default=None,
                   help="reference step from where the plant starts, in the output's unit")
    p.add_argument("--name", default=None, help="model identifier of the controller FMU")
    p.add_argument("--out", default=".", help="directory for the FMU, the scenario and "
                                              "the closed-loop run (default .)")
    _backend_argument(p, "controller FMU implementation: native C99 (the default where "
                         "twodof[build] is installed) or python (pythonfmu, else)")
    p.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2,
                   help="FMI version of the controller FMU (default 2)")


def _add_cache(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof cache``: show or empty the cache of computed designs and analyses."""
    p = _command(sub, common, "cache", _cache, "show or empty the cache of computed designs "
                 "and loop analyses (each is computed once per machine for its inputs)",
                 "twodof cache info")
    p.add_argument("action", choices=("info", "clear"),
                   help="info: where the cache is and what it holds; clear: empty it")


def _add_fetch(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof fetch``: the pinned third-party FMUs."""
    p = _command(sub, common, "fetch", _fetch, "fetch the pinned third-party FMUs",
                 "twodof fetch --dest fmus/thirdparty")
    p.add_argument("--dest", default=None,
                   help="target directory (default: thirdparty/ in the FMU directory)")


def _add_list(sub: _Commands, common: argparse.ArgumentParser) -> None:
    """Add ``twodof list``: the shipped scenarios, and those of a directory."""
    p = _command(sub, common, "list", _list, "list the shipped scenarios (and those of a "
                 "directory)", "twodof list scenarios")
    p.add_argument("directory", nargs="?", default=None,
                   help="also list the scenario files (*.toml) of this directory")


class _StderrHandler(logging.StreamHandler):
    """A log handler writing to ``sys.stderr`` as it is at each message.

    Not the stream of the first call: a notebook, a test or a host that replaces
    ``sys.stderr`` between calls of :func:`main` gets the notes where it now looks.
    """

    @property
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, value: Any) -> None:  # StreamHandler.__init__ sets it; ignored
        pass


def _log_to_stderr() -> None:
    """Show twodof's notes (e.g. an FMU being built) on stderr, once per process."""
    log = logging.getLogger("twodof")
    if not any(isinstance(h, _StderrHandler) for h in log.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("twodof: %(message)s"))
        handler.addFilter(lambda record: record.name != PROGRESS_LOGGER or _on_terminal())
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False


#: command-line numbers that must be positive (None: not given)
_POSITIVE_OPTIONS = {"timeout": "--timeout", "step": "--step", "settling": "--settling",
                     "rate": "--rate", "limit": "--limit", "duration": "--duration",
                     "period": "--period"}


def _check_options(args: argparse.Namespace) -> None:
    """Refuse option values argparse lets through: a NaN or negative timeout, no workers."""
    for attr, flag in _POSITIVE_OPTIONS.items():
        value = getattr(args, attr, None)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError("must be a finite number > 0", key=flag, value=value)
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise ConfigError("must be >= 1 (leave it out for one worker per core)",
                          key="--workers", value=workers)
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < 2**63:
        raise ConfigError("must be an integer in [0, 2**63)", key="--seed", value=seed)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``twodof`` command; returns the exit status."""
    # figures are written to files here; a GUI backend would only cost time and windows.
    # The setting is taken back afterwards: a host calling main() (a test, a notebook)
    # keeps its environment, and the kernels or tools it starts later theirs.
    chosen = "MPLBACKEND" not in os.environ
    if chosen:
        os.environ["MPLBACKEND"] = "Agg"
    try:
        return _main(argv)
    finally:
        if chosen:
            os.environ.pop("MPLBACKEND", None)


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    args.debug = getattr(args, "debug", False)
    _log_to_stderr()
    try:
        _check_options(args)
        return args.func(args)
    except (ConfigError, FMULoadError) as exc:
        if args.debug:
            raise
        print(f"twodof: error: {exc}", file=sys.stderr)
        return 2
    except TwodofError as exc:
        if args.debug:
            raise
        print(f"twodof: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("twodof: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `twodof list | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
