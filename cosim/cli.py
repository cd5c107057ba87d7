"""The ``cosim`` command line: build the FMUs and the SSP, run experiments.

Every user mistake and FMU failure ends in one line on stderr and exit
status 2; results already written stay in place.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CosimError


def _component_steps(texts):
    steps = {}
    for text in texts or ():
        name, separator, value = text.partition("=")
        try:
            steps[name] = float(value)
        except ValueError:
            separator = ""
        if not separator:
            raise CosimError(f"--component-step {text!r}: expected component=seconds")
    return steps


def run(arguments) -> None:
    from . import build, pointing, simulation
    from .plots import fine_pointing_figure
    from .recorder import write_csv

    if arguments.ssp is None:
        _, ssp_path = build.build_all()
    else:
        ssp_path = Path(arguments.ssp)
    result = simulation.simulate(ssp_path, parameter_set=arguments.params, overrides=arguments.set,
                                 stop_time=arguments.stop_time, step_size=arguments.step,
                                 algorithm=arguments.algorithm,
                                 component_steps=_component_steps(arguments.component_step))
    name = arguments.params or "fine_pointing"
    out = Path(arguments.out)
    csv_path = write_csv(result.data, out / f"{name}.csv")
    sample_period = float(result.parameters.get("controller.sample_period", 0.5))
    simulated = result.data["time"][-1]
    print(f"{name}: {simulated:g} s simulated in {result.wall_time:.2f} s wall "
          f"(step {result.step_size:g} s, {result.algorithm}); results in {csv_path}")
    for record in result.log:
        if record.status in ("WARNING", "ERROR", "FATAL"):
            print(f"  [{record.status}] {record.component}: {record.message}")
    if simulated >= 200.0:
        metrics = pointing.fine_pointing_metrics(result.data, sample_period)
        print()
        print(pointing.comparison_table(metrics))
        figure = fine_pointing_figure(result.data, out / f"{name}.png", sample_period, title=name)
        print(f"\nfigure: {figure}")


def build_command(arguments) -> None:
    from . import build

    build.main()


def parser() -> argparse.ArgumentParser:
    main_parser = argparse.ArgumentParser(prog="cosim", description=__doc__.splitlines()[0])
    commands = main_parser.add_subparsers(dest="command", required=True)
    run_parser = commands.add_parser("run", help="co-simulate an SSP and compare with the paper")
    run_parser.add_argument("ssp", nargs="?", help="the .ssp to run (default: build and run ssp/tethered_pointing.ssp)")
    run_parser.add_argument("--params", help="parameter set (.ssv in the SSP) to use instead of the default")
    run_parser.add_argument("--set", action="append", default=[], metavar="COMPONENT.VARIABLE=VALUE",
                            help="override one parameter (SI units); may be repeated")
    run_parser.add_argument("--stop-time", type=float, help="simulated duration [s] (default: the SSD's)")
    run_parser.add_argument("--step", type=float, help="communication step [s] (default: the SSD's)")
    run_parser.add_argument("--algorithm", default="gauss-seidel", choices=("gauss-seidel", "jacobi"))
    run_parser.add_argument("--component-step", action="append", metavar="COMPONENT=SECONDS",
                            help="a component's own step, a whole multiple of --step")
    run_parser.add_argument("--out", default="results", help="output folder (default: results)")
    run_parser.set_defaults(action=run)
    build_parser = commands.add_parser("build", help="build fmus/*.fmu and ssp/tethered_pointing.ssp")
    build_parser.set_defaults(action=build_command)
    return main_parser


def main(argv=None) -> int:
    arguments = parser().parse_args(argv)
    try:
        arguments.action(arguments)
    except CosimError as error:
        print(f"cosim: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
