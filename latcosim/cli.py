"""Command line: ``latcosim run``, ``plot``, ``analyze``, ``design``, ``check``, ``config``,
``sweep`` and ``bench``.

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
    """argparse with one-line errors (the usage text stays behind ``--help``) and an epilog
    computed only when the help is shown (``lazy_epilog``)."""

    lazy_epilog = None

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"latcosim: error: {message} (see {self.prog} --help)\n")

    def format_help(self) -> str:
        if self.lazy_epilog is not None:
            self.epilog = self.lazy_epilog()
        return super().format_help()


def _bench_cases() -> str:
    from latcosim.studies.bench import cases

    suite = cases()
    width = max(len(c.name) for c in suite)
    return "cases (--case NAME):\n" + "\n".join(
        f"  {c.name:<{width}}  {c.description}" for c in suite)


class _Strategies:
    """The registry's control-law names, read only when argparse needs them (so the CLI
    starts without importing the controllers)."""

    def _names(self):
        from latcosim.controllers.registry import STRATEGIES

        return list(STRATEGIES)

    def __iter__(self):
        return iter(self._names())

    def __contains__(self, name) -> bool:
        return name in self._names()


FORMATS = ("png", "pdf", "svg")
"""Figure file formats of ``latcosim plot --format``."""


def _parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    parser = _Parser(
        prog="latcosim",
        description="SUMO co-simulation of platoon lateral control and lateral string "
                    "stability. Bad input prints one line and exits with status 2.",
        epilog="config keys: docs/config.md (latcosim config prints a resolved config)",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                     metavar="COMMAND")
    run = commands.add_parser(
        "run", help="run a co-simulation",
        description="Run a co-simulation from a config file (keys: docs/config.md), or "
                    "without one from --net/--route/--strategy/--vehicles/--speed. Writes "
                    "the results folder (errors.csv, trajectory.csv, path.csv, summary.csv, "
                    "events.csv, meta.json, config.toml) and prints the L2 norms and the "
                    "verdict. Exit status 0; 2 for bad input or an incomplete run; 130 on "
                    "Ctrl-C (what was recorded is kept).")
    run.add_argument("config", nargs="?", type=Path, help="TOML config file")
    run.add_argument("--net", type=Path, help="SUMO .net.xml (quick run without a config)")
    run.add_argument("--route", help='edges of the desired path, e.g. "E1 E2 E3"')
    run.add_argument("--route-file", type=Path,
                     help="a SUMO route file (.rou.xml) holding the route (with --route-id)")
    run.add_argument("--route-id", help="id of a route, vehicle, flow or trip in --route-file")
    run.add_argument("--from", dest="from_edge", metavar="EDGE",
                     help="first edge: SUMO's router finds the route to --to")
    run.add_argument("--to", dest="to_edge", metavar="EDGE", help="last edge (with --from)")
    run.add_argument("--lane", type=_lane, default=0,
                     help="preferred lane: index (0 = rightmost, the default), right or left")
    run.add_argument("--strategy", choices=_Strategies(), metavar="STRATEGY",
                     help="control law: %(choices)s")
    run.add_argument("--vehicles", type=int, help="platoon size, leader included")
    run.add_argument("--speed", type=float, help="platoon speed [m/s]")
    run.add_argument("--gap", type=float,
                     help="spacing between vehicles' C.G.s [m] (platoon.spacing; default: "
                          "20 m or a 1.6 s time gap at --speed, whichever is larger)")
    run.add_argument("--out", type=Path, help="results folder (overrides output.directory)")
    run.add_argument("--overwrite", action="store_true",
                     help="write into a folder that is not a latcosim result: only latcosim's "
                          "own files are replaced (a config.toml it did not write stays)")
    run.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE", help="override a config key, e.g. platoon.vehicles=12")
    run.add_argument("--gui", action="store_true",
                     help="watch in sumo-gui (TraCI; needs a display)")
    run.add_argument("--no-traffic-lights", action="store_true",
                     help="switch every traffic light off (simulation.traffic_lights = \"off\")")
    run.add_argument("--sumocfg", type=Path,
                     help="a SUMO scenario (.sumocfg) to run around the platoon (quick run)")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    plot = commands.add_parser(
        "plot", help="write the figures of a results folder",
        description="Draw a run's figures: travelled paths with zooms where the errors are "
                    "largest, e_lat and e_heading along the path, and the L2 norms per "
                    "vehicle with the verdicts (one set per platoon); for a sweep folder, "
                    "the verdict maps.")
    plot.add_argument("results", type=Path, help="results folder of a run (or of a sweep)")
    plot.add_argument("--out", type=Path, help="figure folder (default RESULTS/figures)")
    plot.add_argument("--format", choices=FORMATS, default="png",
                      help="file format of the figures (default png)")

    analyze = commands.add_parser(
        "analyze", help="closed loop, k_ff and the four string-stability cases of a config",
        description="The paper's Section III for a config's vehicle, speed and gains (no "
                    "SUMO): closed-loop poles, k_ff, and for ff/lfp x e_lat/e the "
                    "predecessor-to-follower relation, its Hinf norm (certified by the "
                    "Hamiltonian method; unbounded where it has no finite norm), the peak "
                    "frequency and the verdict.")
    analyze.add_argument("config", nargs="?", type=Path, help="TOML config (default: Table I/II)")
    analyze.add_argument("--set", dest="overrides", action="append", default=[],
                         metavar="KEY=VALUE", help="override a config key")
    analyze.add_argument("--strategy",
                         help="control law: ff or lfp (the paper's four cases), pure_pursuit, "
                              "stanley or look_ahead (default: the config's)")
    analyze.add_argument("--json", action="store_true", help="write the result as JSON to stdout")
    analyze.add_argument("--bode", type=Path, metavar="OUT.png", help="write the Bode magnitudes")

    design = commands.add_parser(
        "design", help="LFP learning-gain map and speed sweep (Hinf of the lateral map)",
        description="Map the LFP lateral map |1 + G (K_LP + K_LD s)| over a grid of learning "
                    "gains (string stable or not, peak, attenuation) and, with --speeds, the "
                    "configured and the best gains over speed; writes CSV and PNG.")
    design.add_argument("config", nargs="?", type=Path, help="TOML config (default: Table I/II)")
    design.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a config key")
    design.add_argument("--grid", default="KLP=-0.2:0:81,KLD=-1:0:81",
                        help='learning-gain grid, default "KLP=-0.2:0:81,KLD=-1:0:81"')
    design.add_argument("--speeds", help="speed sweep start:stop:count [m/s], e.g. 5:35:31")
    design.add_argument("--out", type=Path, default=Path("results/design"),
                        help="output folder (default results/design)")

    check = commands.add_parser(
        "check", help="compare a results folder with the theory and the linear model",
        description="Compare a run with the theory: its measured L2 ratios against the Hinf "
                    "bound of its strategy/output (none for an unbounded relation such as "
                    "ff/e_lat), and its L2 norms against the linear arc-length platoon model "
                    "driven by the same curvature (followers of members that left re-linked "
                    "as in the run). Writes theory_check.csv and theory_check.json into the "
                    "folder.")
    check.add_argument("results", type=Path, help="results folder of a run")

    config = commands.add_parser(
        "config", help="print a resolved config (TOML), defaults included",
        description="Load a config file with its --set overrides, check it as run does "
                    "(unknown keys, types, ranges: one line, exit status 2) and print it "
                    "resolved: every key with its value or default, paths absolute. Without "
                    "CONFIG, the defaults. Every key is described in docs/config.md.")
    config.add_argument("config", nargs="?", type=Path, help="TOML config file")
    config.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a config key")

    sweep = commands.add_parser(
        "sweep", help="run every point of a sweep file (resumable; here or on Dask)",
        description="Run a grid of configs, each point in its own subprocess; points done "
                    "before are skipped. Exit status 1 if a point failed or is incomplete.")
    sweep.add_argument("sweep", type=Path, help="sweep file (TOML: base, out, [grid], ...)")
    sweep.add_argument("--workers", type=int,
                       help="simultaneous runs on this machine (default: number of CPUs)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on a Dask cluster, e.g. tcp://10.0.0.1:8786 (same filesystem)")
    sweep.add_argument("--out", type=Path, help="sweep folder (overrides the file's out)")
    sweep.add_argument("--dry-run", action="store_true",
                       help="check every point and list them; run nothing")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")

    bench = commands.add_parser(
        "bench", help="time latcosim's step against plain SUMO's (the floor)",
        formatter_class=raw,
        description="Time latcosim's whole step against the floor (plain libsumo stepping\n"
                    "the same scenario with the same reads and pose writes). Each case and\n"
                    "its floor run in fresh processes; prints microseconds per step, the\n"
                    "ratio, the real-time factor and peak memory, and writes JSON.")
    bench.lazy_epilog = _bench_cases
    bench.add_argument("--quick", action="store_true",
                       help="short runs of the 12- and 200-vehicle cases (about two minutes)")
    bench.add_argument("--json", dest="json_file", type=Path, metavar="FILE",
                       default=Path("benchmarks/results/bench.json"),
                       help="where the figures go (default benchmarks/results/bench.json)")
    bench.add_argument("--case", dest="cases", action="append", metavar="NAME",
                       help="run only this case (repeatable; the cases are listed below)")
    return parser


def _lane(text: str) -> int | str:
    """``--lane``: an index or right/left."""
    if text in ("right", "left"):
        return text
    try:
        index = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a lane index, right or left, got '{text}'")
    if index < 0:
        raise argparse.ArgumentTypeError(f"a lane index is not negative, got {index}")
    return index


ROUTE_OPTIONS = ("route", "route_file", "route_id", "from_edge", "to_edge")


def _quick_config(args) -> dict:
    """Raw config of a run given by options instead of a file."""
    needed = ("strategy", "vehicles", "speed") + (() if args.sumocfg else ("net",))
    missing = [f"--{name}" for name in needed if getattr(args, name) is None]
    forms = {"--route": args.route is not None,
             "--route-file/--route-id": args.route_file is not None or args.route_id is not None,
             "--from/--to": args.from_edge is not None or args.to_edge is not None}
    if sum(forms.values()) > 1:
        raise LatcosimError(f"give one of {', '.join(k for k, v in forms.items() if v)}")
    if not any(forms.values()):
        missing.insert(0, "--route (or --route-file/--route-id, or --from/--to)")
    if missing:
        raise LatcosimError(f"give a config file, or all of {', '.join(missing)}")
    if forms["--route-file/--route-id"] and (args.route_file is None or args.route_id is None):
        raise LatcosimError("--route-file and --route-id go together: give both")
    if forms["--from/--to"] and (args.from_edge is None or args.to_edge is None):
        raise LatcosimError("--from and --to go together: give both")
    road: dict = {"lane": args.lane}
    if args.route is not None:
        road["route"] = args.route.split()
    if args.route_file is not None:
        road["route_file"] = str(args.route_file.resolve())
        road["route_id"] = args.route_id
    if args.from_edge is not None:
        road["from_edge"], road["to_edge"] = args.from_edge, args.to_edge
    if args.net is not None:
        road["net"] = str(args.net)
    if args.sumocfg is not None:
        road["sumocfg"] = str(args.sumocfg)
    data = {
        "road": road,
        "platoon": {"vehicles": args.vehicles, "speed": args.speed},
        "controller": {"strategy": args.strategy},
        "output": {"directory": "results/run"},
    }
    if args.gap is not None:
        data["platoon"]["spacing"] = args.gap
    return data


def _run(args) -> int:
    from latcosim.config import run_config as configuration
    from latcosim.cosim import loop as cosim
    from latcosim.cosim.interrupts import die_with_parent

    die_with_parent()

    overrides = list(args.overrides)
    if args.gui:
        overrides.append("simulation.gui=true")
    if args.no_traffic_lights:
        overrides.append('simulation.traffic_lights="off"')
    if args.out is not None:
        overrides.append(f"output.directory={str(args.out.resolve())!r}")
    if args.config is not None:
        if args.net is not None or any(getattr(args, k) is not None for k in ROUTE_OPTIONS):
            raise LatcosimError("give either a config file or --net and a route, not both")
        config = configuration.load_file(args.config, overrides)
    else:
        config = configuration.load(_quick_config(args), Path.cwd(), overrides)
    from latcosim.cosim import interrupts
    from latcosim.results.folder import claim, read_meta

    with claim(Path(config.output.directory), args.overwrite) as held:
        log = held.folder / "sumo.log"
        if log.is_file() and read_meta(held.folder) is not None:
            log.unlink()  # an earlier run's
        results = cosim.run(config, progress=not args.quiet, sumo_log=log)
        interrupts.defer()
        out = results.export(held.folder, held, interrupted=interrupts.received)
        if log.is_file() and log.stat().st_size == 0:
            log.unlink()
    if not args.quiet:
        print(results.report())
    print(f"results: {out}")
    if results.meta.get("sumo_log"):
        print(f"latcosim: {results.meta['sumo_log']}", file=sys.stderr)
    if config.output.figures and len(results.summary):
        from latcosim.results.plots import plot_results

        print(f"figures: {plot_results(out)[0].parent}")
    if not results.complete:
        message = results.meta.get("message", "")
        interrupted = message.startswith(("interrupted", "terminated"))
        print(f"latcosim: run incomplete: {message}", file=sys.stderr)
        return EXIT_INTERRUPTED if interrupted else EXIT_USAGE
    return 0


def _plot(args) -> int:
    from latcosim.results.plots import plot_results

    if not args.results.is_dir():
        raise LatcosimError(f"results folder not found: {args.results}")
    if (args.results / "sweep_summary.csv").is_file():
        from latcosim.studies.sweep_plots import plot_sweep

        try:
            written = plot_sweep(args.results, args.out)
        except (KeyError, ValueError) as exc:
            raise LatcosimError(f"cannot read {args.results / 'sweep_summary.csv'}: "
                                f"{type(exc).__name__} {exc}") from None
        if not written:
            raise LatcosimError(f"nothing to plot in {args.results}: no point has results")
        for path in written:
            print(path)
        return 0
    try:
        written = plot_results(args.results, args.out, file_format=args.format)
    except (FileNotFoundError, ValueError) as exc:
        raise LatcosimError(str(exc)) from None
    for path in written:
        print(path)
    return 0


def _theory_config(args):
    from latcosim.config import run_config as configuration

    if args.config is None:
        return configuration.load({}, Path.cwd(), args.overrides, require_road=False)
    return configuration.load_file(args.config, args.overrides, require_road=False)


def _analyze(args) -> int:
    import json

    from latcosim.theory.analysis import analyze, report

    if args.strategy is not None:
        args.overrides = [*args.overrides, f"controller.strategy={args.strategy!r}"]
    config = _theory_config(args)
    strategy = config.controller.strategy
    if strategy not in ("ff", "lfp"):
        from latcosim.theory.baselines import analyze_baseline, report_baseline

        if args.bode is not None:
            raise LatcosimError(f"--bode draws the ff and lfp maps; drop it for '{strategy}'")
        result = analyze_baseline(strategy, config.vehicle, config.platoon.speed,
                                  config.controller,
                                  config.platoon.initial_spacing(config.vehicle.length),
                                  config.platoon.vehicles)
        if args.json and _non_finite(result):
            raise LatcosimError(f"the analysis of this config is not finite "
                                f"({_non_finite(result)}): check the vehicle parameters and "
                                "gains")
        print(json.dumps(result, indent=2, allow_nan=False) if args.json
              else report_baseline(result))
        return 0
    result = analyze(config.vehicle, config.platoon.speed, config.controller)
    if args.bode is not None:
        from latcosim.theory.plots import bode

        bode(config.vehicle, config.platoon.speed, config.controller, args.bode)
    bad = _non_finite(result)
    if bad:
        raise LatcosimError(f"the analysis of this config is not finite ({bad}): check the "
                            "vehicle parameters and gains")
    if args.json:
        print(json.dumps(result, indent=2, allow_nan=False))
    else:
        print(report(result))
        if args.bode is not None:
            print(f"bode: {args.bode}")
    return 0


def _non_finite(value, where: str = "") -> str:
    """The first key path in ``value`` holding nan or inf ('' if none)."""
    import math

    if isinstance(value, dict):
        for key, item in value.items():
            found = _non_finite(item, f"{where}.{key}" if where else str(key))
            if found:
                return found
    elif isinstance(value, list | tuple):
        for k, item in enumerate(value):
            found = _non_finite(item, f"{where}[{k}]")
            if found:
                return found
    elif isinstance(value, float) and not math.isfinite(value):
        return f"{where} = {value}"
    return ""


def _design(args) -> int:
    import numpy as np

    from latcosim.theory import design
    from latcosim.theory.plots import gain_map_figure, speed_sweep_figure

    config = _theory_config(args)
    grid = design.parse_grid(args.grid)
    gains, vx = config.controller, config.platoon.speed
    args.out.mkdir(parents=True, exist_ok=True)
    table = design.gain_map(config.vehicle, vx, gains, grid["KLP"], grid["KLD"])
    top = design.best(table)
    table.to_csv(args.out / "gain_map.csv", index=False)
    chosen = (gains.k_lp[0], gains.k_ld[0])
    gain_map_figure(table, chosen, top, args.out / "gain_map.png")
    print(f"gain map at {vx:g} m/s: {table['string_stable'].mean():.0%} of the grid string "
          f"stable; written {args.out / 'gain_map.csv'} and gain_map.png")
    if top is None:
        print("no string-stable learning gains on the grid")
    else:
        edge = (top["k_lp"] in (grid["KLP"].min(), grid["KLP"].max())
                or top["k_ld"] in (grid["KLD"].min(), grid["KLD"].max()))
        print(f"best gains: K_LP = {top['k_lp']:.4g}, K_LD = {top['k_ld']:.4g} (attenuation "
              f"{top['attenuation']:.4f} for omega <= {design.BAND:g} rad/m"
              f"{'; on the edge of the grid: widen it' if edge else ''})")
    if args.speeds:
        speeds = design.parse_range(args.speeds)
        if not np.all(np.isfinite(speeds)) or np.any(speeds <= 0.0):
            raise LatcosimError(f"--speeds must be positive [m/s], got '{args.speeds}'")
        sweep = design.speed_sweep(config.vehicle, gains, speeds, grid["KLP"][::2],
                                   grid["KLD"][::2])
        sweep.to_csv(args.out / "speed_sweep.csv", index=False)
        speed_sweep_figure(sweep, args.out / "speed_sweep.png")
        stable = sweep[sweep["string_stable"]]["speed"]
        scheduled = sweep[sweep["best_attenuation"] < 1.0]["speed"]
        print(f"configured gains string stable at {_spans(stable)} m/s; with gains scheduled "
              f"per speed at {_spans(scheduled)} m/s; written speed_sweep.csv and .png")
    return 0


def _spans(speeds) -> str:
    """'5-25' style summary of a set of speeds (contiguous runs)."""
    values = sorted(float(v) for v in speeds)
    if not values:
        return "no speed"
    runs, start, last = [], values[0], values[0]
    for v in values[1:]:
        if v - last > 1.0 + 1e-9:
            runs.append((start, last))
            start = v
        last = v
    runs.append((start, last))
    return ", ".join(f"{a:g}-{b:g}" if a != b else f"{a:g}" for a, b in runs)


def _check(args) -> int:
    from latcosim.theory.check import check, report_text

    print(report_text(check(args.results)))
    return 0


def _config(args) -> int:
    import tomli_w

    from latcosim.config import run_config as configuration

    config = _theory_config(args)
    print(tomli_w.dumps(configuration.to_dict(config)), end="")
    return 0


def _sweep(args) -> int:
    from latcosim.studies.sweep_run import run_sweep

    outcome = run_sweep(args.sweep, args.out, args.workers, args.scheduler, args.quiet,
                        args.dry_run)
    if args.dry_run:
        for point in outcome.points:
            params = ", ".join(f"{k}={v!r}" for k, v in point.params)
            print(f"{point.hash}  seed {point.seed}  {params}")
        print(f"sweep: {len(outcome.points)} points, all valid; nothing run (--dry-run)")
        return 0
    print(outcome.report())
    print(f"summary: {outcome.summary}")
    if outcome.interrupted:
        print(f"latcosim: sweep interrupted: {len(outcome.records)} of {len(outcome.points)} "
              "points finished; run it again to resume", file=sys.stderr)
    return outcome.exit_status


def _bench(args) -> int:
    from latcosim.studies.bench import cases, run_suite

    known = [c.name for c in cases()]
    unknown = [c for c in args.cases or [] if c not in known]
    if unknown:
        raise LatcosimError(f"unknown bench case '{unknown[0]}' (cases: {', '.join(known)})")
    figures = run_suite(args.quick, args.json_file, args.cases)
    return 1 if any("error" in case for case in figures["cases"]) else 0


COMMANDS = {"run": _run, "plot": _plot, "analyze": _analyze, "design": _design, "check": _check,
            "config": _config, "sweep": _sweep, "bench": _bench}


EXIT_INTERNAL = 1


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``latcosim`` console script.

    Every failure is one line on standard error: the user's input (exit status 2), an
    interrupt (130), a file the system refuses (2), or an internal error (1; its traceback
    goes to a file named in the line).
    """
    import warnings

    from latcosim.cosim import interrupts

    interrupts.install(raising=False)  # the parser already imports the controllers (numpy)
    try:
        args = _parser().parse_args(argv)
    except SystemExit:
        interrupts.restore()
        raise
    with warnings.catch_warnings():
        # numpy's floating-point warnings are not the user's business; results that are
        # not finite are reported as such.
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            _preload(args.command)
            interrupts.arm()
            return COMMANDS[args.command](args)
        except LatcosimError as exc:
            print(f"latcosim: error: {exc}".splitlines()[0], file=sys.stderr)
            return EXIT_USAGE
        except KeyboardInterrupt:
            print("latcosim: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"latcosim: error: {where}{exc.strerror or exc}", file=sys.stderr)
            return EXIT_USAGE
        except MemoryError:
            print("latcosim: error: out of memory: use a smaller run (fewer vehicles, laps or "
                  "grid points)", file=sys.stderr)
            return EXIT_USAGE
        except Exception as exc:  # noqa: BLE001 - one line, the traceback kept in a file
            if interrupts.received():  # e.g. an ImportError made of a KeyboardInterrupt
                print("latcosim: interrupted", file=sys.stderr)
                return EXIT_INTERRUPTED
            import tempfile
            import traceback

            with tempfile.NamedTemporaryFile("w", prefix="latcosim-traceback-", suffix=".txt",
                                             delete=False) as file:
                traceback.print_exc(file=file)
            print(f"latcosim: internal error: {type(exc).__name__}: {exc}".splitlines()[0]
                  + f" (traceback in {file.name}; please report it)", file=sys.stderr)
            return EXIT_INTERNAL
        finally:
            interrupts.restore()


def _preload(command: str) -> None:
    """Import the heavy modules of ``command`` while a signal is only noted (see
    :func:`latcosim.cosim.interrupts.install`)."""
    import numpy  # noqa: F401
    import pandas  # noqa: F401

    if command == "run":
        import pyarrow.csv  # noqa: F401

        from latcosim.cosim import loop as cosim  # noqa: F401
        try:
            import libsumo  # noqa: F401
        except ImportError:
            pass


if __name__ == "__main__":
    sys.exit(main())
