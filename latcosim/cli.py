"""Command line: ``latcosim run`` and ``latcosim plot``.

Errors in the user's input print one line and exit with status 2; an interrupted run keeps
what it recorded (``meta.json`` says ``"complete": false``) and exits with status 130.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from latcosim.exceptions import LatcosimError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (the usage text stays behind ``--help``)."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"latcosim: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="latcosim",
        description="SUMO co-simulation of platoon lateral control and lateral string stability.",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = commands.add_parser(
        "run", help="run a co-simulation",
        description="Run from a config file, or without one from --net/--route/--strategy.")
    run.add_argument("config", nargs="?", type=Path, help="TOML config file")
    run.add_argument("--net", type=Path, help="SUMO .net.xml (quick run without a config)")
    run.add_argument("--route", help='edges of the desired path, e.g. "E1 E2 E3"')
    run.add_argument("--lane", type=int, default=0, help="lane index on the route (default 0)")
    run.add_argument("--strategy", help="control law: ff or lfp")
    run.add_argument("--vehicles", type=int, help="platoon size, leader included")
    run.add_argument("--speed", type=float, help="platoon speed [m/s]")
    run.add_argument("--gap", type=float, help="spacing between vehicles' C.G.s [m] (default 20)")
    run.add_argument("--out", type=Path, help="results folder (overrides output.directory)")
    run.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE", help="override a config key, e.g. platoon.vehicles=12")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    plot = commands.add_parser("plot", help="write the figures of a results folder")
    plot.add_argument("results", type=Path, help="results folder of a run")
    plot.add_argument("--out", type=Path, help="figure folder (default RESULTS/figures)")
    return parser


def _quick_config(args) -> dict:
    """Raw config of a run given by options instead of a file."""
    missing = [f"--{name}" for name in ("net", "route", "strategy", "vehicles", "speed")
               if getattr(args, name) is None]
    if missing:
        raise LatcosimError(f"give a config file, or all of {', '.join(missing)}")
    data = {
        "road": {"net": str(args.net), "route": args.route.split(), "lane": args.lane},
        "platoon": {"vehicles": args.vehicles, "speed": args.speed},
        "controller": {"strategy": args.strategy},
        "output": {"directory": "results/run"},
    }
    if args.gap is not None:
        data["platoon"]["spacing"] = args.gap
    return data


def _run(args) -> int:
    from latcosim import config as configuration
    from latcosim import cosim

    overrides = list(args.overrides)
    if args.out is not None:
        overrides.append(f"output.directory={str(args.out.resolve())!r}")
    if args.config is not None:
        if args.net is not None or args.route is not None:
            raise LatcosimError("give either a config file or --net/--route, not both")
        config = configuration.load_file(args.config, overrides)
    else:
        config = configuration.load(_quick_config(args), Path.cwd(), overrides)
    results = cosim.run(config, progress=not args.quiet)
    out = results.export(Path(config.output.directory))
    if not args.quiet:
        print(results.report())
    print(f"results: {out}")
    if not results.complete:
        interrupted = results.meta.get("message", "").startswith("interrupted")
        print(f"latcosim: run incomplete: {results.meta.get('message')}", file=sys.stderr)
        return EXIT_INTERRUPTED if interrupted else EXIT_USAGE
    return 0


def _plot(args) -> int:
    from latcosim.plots import plot_results

    if not args.results.is_dir():
        raise LatcosimError(f"results folder not found: {args.results}")
    try:
        written = plot_results(args.results, args.out)
    except (FileNotFoundError, ValueError) as exc:
        raise LatcosimError(str(exc)) from None
    for path in written:
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``latcosim`` console script."""
    args = _parser().parse_args(argv)
    try:
        return _run(args) if args.command == "run" else _plot(args)
    except LatcosimError as exc:
        print(f"latcosim: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("latcosim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
