"""Command line: ``twodof build | run | check | list | sweep | export-ssp | identify | fetch``.

Errors print one line, ``twodof: error: ...``, and exit with status 2 for bad input
(scenario, FMU files) or 1 for a failed run; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path

from twodof import __version__
from twodof.errors import ConfigError, FMUCallError, FMULoadError, RunTimeoutError, TwodofError

__all__ = ["main"]


def _build(args: argparse.Namespace) -> int:
    from twodof.fmu.builder import build_all

    for path in build_all(args.dest):
        print(f"{path}  ({path.stat().st_size / 1024:.0f} KiB)")
    return 0


def _run(args: argparse.Namespace) -> int:
    from twodof.runner import run_scenario
    from twodof.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.fmus)
    out = Path(args.out) if args.out else Path("runs") / scenario.name
    try:
        result = run_scenario(scenario, out, args.case, timeout=args.timeout)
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
    for key, value in result.metrics.items():
        shown = "n/a" if value is None else value if isinstance(value, str) else f"{value:.6g}"
        print(f"  {key:<32} {shown}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from twodof.runner import check_scenario
    from twodof.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.fmus)
    for case, master in zip(scenario.cases, check_scenario(scenario), strict=True):
        print(f"{scenario.name}.{case.name}: ok ({len(case.loop.components)} FMUs, "
              f"{master.n_ticks} steps of {master.step:g} s, {case.loop.order})")
    return 0


def _export_ssp(args: argparse.Namespace) -> int:
    from twodof.scenario import load_scenario
    from twodof.ssp import export_ssp

    scenario = load_scenario(args.scenario, args.fmus)
    done = export_ssp(scenario, args.case, args.out)
    print(done.path)
    print(f"  case {done.case}: {len(done.components)} FMUs ({', '.join(done.components)}), "
          f"{done.connections} connections, step {done.step:g} s, "
          f"t = {done.start_time:g} .. {done.stop_time:g} s")
    for target, value in done.constants.items():
        print(f"  constant source -> start value {target} = {value:g}")
    if done.order != "jacobi":
        print(f'  note: SSP tools step all FMUs in parallel, as order = "jacobi" does here '
              f"(this case runs {done.order})")
    if done.multirate and done.order != "jacobi":
        print("  note: multi-rate loop: SSP tools publish a slow controller's output when its "
              "step ends, this case's Gauss-Seidel order at once")
    return 0


def _nominal(scenario: Path, case: str | None, names: list[str], fmu_dir: str | None
             ) -> dict[str, float]:
    """Value of each varied parameter in the case as written (or the FMU's start value)."""
    from twodof.cosim.master import Master
    from twodof.scenario import load_case

    master = Master(load_case(scenario, case, {}, fmu_dir).loop)  # checks only, runs nothing
    nominal: dict[str, float] = {}
    for name in names:
        comp, _, var = name.partition(".")
        if comp in master.descriptions and "." not in var:
            value = master.parameter_values(comp).get(master.real_name(comp, var))
            if isinstance(value, int | float):
                nominal[name] = float(value)
    return nominal


def _sweep(args: argparse.Namespace) -> int:
    from twodof.sweep import parse_vary, run_sweep
    from twodof.sweep_plots import plot_sweep

    variations = [parse_vary(v) for v in args.vary]
    scenario = Path(args.scenario)
    out = Path(args.out) if args.out else Path("runs") / f"sweep_{scenario.stem}"
    result = run_sweep(scenario, variations, case=args.case, samples=args.samples,
                       seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                       out_dir=out, resume=args.resume, fmu_dir=args.fmus,
                       progress=not args.quiet, timeout=args.timeout)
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
            pass_below=args.pass_below, title=f"{scenario.stem} ({args.case or 'base'})"))
    for path in files:
        print(path)
    done = len(result.table)
    print(f"  {done} runs ({result.skipped} resumed), {result.failed} failed or diverged")
    if metric in result.table and metric != "status":
        column = result.table[metric]
        print(f"  {metric}: min {column.min():.6g}, median {column.median():.6g}, "
              f"max {column.max():.6g}")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from twodof.identify import identify_plant

    try:
        model = identify_plant(args.fmu, args.input, args.output, amplitude=args.amplitude,
                               step_time=args.step_time, duration=args.duration,
                               period=args.period)
    except ValueError as exc:
        raise ConfigError(f"cannot identify {args.fmu}: {exc}") from None
    print(f"{args.fmu}: y'' = a1 y' + a0 (y - y_eq) + b u   ({args.output} from {args.input})")
    for name in ("a0", "a1", "b", "y_eq"):
        print(f"  {name:<6} {getattr(model, name):.6g}")
    print(f"  natural frequency {model.natural_frequency:.6g} rad/s, damping ratio "
          f"{model.damping_ratio:.4g}, static gain {model.static_gain:.6g}, fit residual "
          f"{model.residual:.3g}")
    print(f"  design = {{ name = \"cnf_model\", a0 = {model.a0:.6g}, a1 = {model.a1:.6g}, "
          f"b = {model.b:.6g}, omega_n = ..., zeta = ..., L_R = ... }}")
    return 0


def _fetch(args: argparse.Namespace) -> int:
    from twodof.thirdparty import fetch_thirdparty

    try:
        paths = fetch_thirdparty(args.dest)
    except RuntimeError as exc:
        raise TwodofError(str(exc)) from None
    for path in paths:
        print(path)
    return 0


def _list(args: argparse.Namespace) -> int:
    directory = Path(args.directory)
    files = sorted(directory.glob("*.toml"))
    if not files:
        raise ConfigError("no scenario files (*.toml) here", file=str(directory))
    width = max(len(f.stem) for f in files)
    for f in files:
        try:
            data = tomllib.loads(f.read_text(encoding="utf-8"))
            cases = ", ".join(data.get("cases", {})) or "base"
            print(f"{f.stem:<{width}}  {data.get('title', '')}  [cases: {cases}]")
        except (OSError, tomllib.TOMLDecodeError) as exc:
            print(f"{f.stem:<{width}}  (unreadable: {exc})")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="twodof", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"twodof {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build every FMU")
    p.add_argument("--dest", default="fmus", help="output directory (default: fmus)")
    p.set_defaults(func=_build)

    for name, func, text in (("run", _run, "run a scenario and write its results"),
                             ("check", _check, "check a scenario without running it")):
        p = sub.add_parser(name, help=text)
        p.add_argument("scenario", help="scenario file (.toml)")
        p.add_argument("--fmus", default=None,
                       help="directory of built-in FMUs (default: $TWODOF_FMU_DIR or fmus)")
        p.set_defaults(func=func)
        if name == "run":
            p.add_argument("--out", default=None, help="output directory (default: runs/NAME)")
            p.add_argument("--case", action="append", help="run only this case (repeatable)")
            p.add_argument("--timeout", type=float, default=None,
                           help="wall-clock limit per case [s]; a case over it is stopped "
                                "and recorded as timeout")

    p = sub.add_parser("sweep", help="run a case over a grid or Monte Carlo sample")
    p.add_argument("scenario", help="scenario file (.toml)")
    p.add_argument("--vary", action="append", required=True, metavar="NAME=SPEC",
                   help="COMPONENT.PARAMETER (or a dotted key) = lo:hi:n | a,b,c | "
                        "uniform(lo,hi) | normal(mean,std[,lo,hi]); repeatable")
    p.add_argument("--case", default=None, help="the case to vary")
    p.add_argument("--samples", type=int, default=None, help="Monte Carlo draws")
    p.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: cores; 1 = this process)")
    p.add_argument("--scheduler", default=None, help="dask.distributed scheduler address")
    p.add_argument("--out", default=None, help="output directory (default: runs/sweep_NAME)")
    p.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    p.add_argument("--metric", default="settling_time", help="metric to plot")
    p.add_argument("--pass-below", type=float, default=None,
                   help="pass/fail threshold of the metric (two-parameter map)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--timeout", type=float, default=None,
                   help="wall-clock limit per run [s]; a run over it is recorded as timeout")
    p.add_argument("--fmus", default=None,
                   help="directory of built-in FMUs (default: $TWODOF_FMU_DIR or fmus)")
    p.set_defaults(func=_sweep)

    p = sub.add_parser("export-ssp", help="write one case of a scenario as an SSP 1.0 archive")
    p.add_argument("scenario", help="scenario file (.toml)")
    p.add_argument("--case", default=None,
                   help="the case to export (required when the scenario has several)")
    p.add_argument("-o", "--out", required=True, help="the archive to write (.ssp)")
    p.add_argument("--fmus", default=None,
                   help="directory of built-in FMUs (default: $TWODOF_FMU_DIR or fmus)")
    p.set_defaults(func=_export_ssp)

    p = sub.add_parser("identify", help="fit a second-order model to a plant FMU's step test")
    p.add_argument("fmu", help="the plant FMU (any FMI 2.0 co-simulation FMU)")
    p.add_argument("--input", required=True, help="input variable stepped")
    p.add_argument("--output", required=True, help="output variable measured")
    p.add_argument("--amplitude", type=float, required=True, help="input step height")
    p.add_argument("--step-time", type=float, default=1.0, help="when the step comes [s]")
    p.add_argument("--duration", type=float, default=2.0, help="test length [s]")
    p.add_argument("--period", type=float, required=True, help="communication step [s]")
    p.set_defaults(func=_identify)

    p = sub.add_parser("fetch", help="fetch the pinned third-party FMUs into fmus/thirdparty")
    p.add_argument("--dest", default=None, help="target directory (default: fmus/thirdparty)")
    p.set_defaults(func=_fetch)

    p = sub.add_parser("list", help="list the scenarios of a directory")
    p.add_argument("directory", nargs="?", default="scenarios")
    p.set_defaults(func=_list)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``twodof`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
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


if __name__ == "__main__":
    sys.exit(main())
