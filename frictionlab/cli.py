"""The ``frictionlab`` command line (also ``python -m frictionlab``).

::

    frictionlab simulate --config FILE.toml --out DIR   # result.npz, metrics.json, result.png
    frictionlab reproduce paper --out DIR [--quick]     # the seed paper, scenarios A-H
    frictionlab reproduce canudas1995 --out DIR         # the classic LuGre experiments
    frictionlab bench [--json FILE] [--quick]           # the benchmark suite
    frictionlab montecarlo --config FILE.toml --n N --out DIR   # a Monte-Carlo study
    frictionlab info                                    # backend and versions
    frictionlab course DIR [--force] [--instructor SRC] [--book HTML]  # the course

A bad argument or config, or a run that diverges, exits with status 2 and one
line on stderr, ``frictionlab: error: ...``, naming the option or config key and
what is wrong; Ctrl-C exits with status 130 (docs/errors.md). ``simulate`` checks
its config and output directory before it runs and writes its files only after
the run has succeeded; ``reproduce`` and ``identify`` check theirs before they run,
write into a temporary sibling folder moved into place at the end, and replace only
an empty folder or an earlier set of their own (its files listed in the folder's
``.frictionlab-output-set``). Every ``metrics.json`` carries a ``manifest``. Long runs
show a tqdm progress bar on stderr; ``--no-progress`` turns it off. The config
format is described in :mod:`frictionlab.config`.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import inspect
import io
import json
import pathlib
import shlex
import signal
import sys
import threading
import time

from . import _output
from ._version import __version__
from .experiments.figures import FORMATS

__all__ = ["main", "REPRODUCE_TARGETS"]

#: ``reproduce`` targets: name → (module, description). The module provides
#: ``reproduce(out_dir, progress=True) -> dict`` (and ``quick=`` where it has a quick
#: mode) and writes into ``out_dir``.
REPRODUCE_TARGETS = {
    "canudas1995": ("frictionlab.experiments.canudas1995",
                    "the classic LuGre experiments E1-E8 (Canudas de Wit et al. 1995)"),
    "paper": ("frictionlab.experiments.paper",
              "the seed paper's SMC / SMC_OB / SMC_RFNS comparison, scenarios A-H"),
}


class _Parser(argparse.ArgumentParser):
    """``ArgumentParser`` whose usage errors are one line (status 2, as argparse's)."""

    def error(self, message):
        self.exit(2, f"frictionlab: error: {message} (see '{self.prog} --help')\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer >= 1")
    return value


_EXAMPLES = """examples:
  frictionlab simulate --config examples/scenario_m1_smc_ob.toml --out runs/m1
  frictionlab reproduce paper --out runs/paper
  frictionlab reproduce canudas1995 --out runs/canudas1995
  frictionlab bench --quick --json bench.json
"""


_OUT_HELP = "output directory (created if needed)"


def _required_path(parser, option: str, metavar: str, help: str) -> None:
    """Add the required path option ``option`` (``--config FILE.toml``, ``--out DIR``)."""
    parser.add_argument(option, required=True, type=pathlib.Path, metavar=metavar, help=help)


def _formatter(prog: str) -> argparse.HelpFormatter:
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=28)


def _parser() -> _Parser:
    parser = _Parser(prog="frictionlab", formatter_class=_formatter, epilog=_EXAMPLES,
                     description="Friction compensation in servo systems: simulate, "
                     "reproduce the papers' experiments, benchmark.")
    parser.add_argument("--version", action="version", version=f"frictionlab {__version__}")
    commands = parser.add_subparsers(title="commands", dest="command", required=True)
    progress = _Parser(add_help=False)
    progress.add_argument("--no-progress", dest="progress", action="store_false",
                          help="do not show a progress bar")

    p = commands.add_parser("simulate", parents=[progress], help="run one simulation from a "
                            "TOML config", description="Run one simulation from a TOML config "
                            "(see examples/*.toml) and write result.npz, metrics.json and "
                            "result.png into the output directory.")
    _required_path(p, "--config", "FILE.toml", "the simulation config")
    _required_path(p, "--out", "DIR", _OUT_HELP)
    p.set_defaults(run=_simulate)

    targets = "; ".join(f"{name}: {desc}" for name, (_, desc) in REPRODUCE_TARGETS.items())
    p = commands.add_parser("reproduce", parents=[progress], help="reproduce a paper's "
                            "experiments", description=f"Reproduce a paper's experiments "
                            f"and write metrics.json and figures. Targets: {targets}.")
    p.add_argument("target", choices=sorted(REPRODUCE_TARGETS), help="what to reproduce")
    _required_path(p, "--out", "DIR", _OUT_HELP)
    p.add_argument("--quick", action="store_true",
                   help="a shorter run (fewer scenarios), where the target has one")
    p.add_argument("--format", dest="fmt", choices=FORMATS, default="png",
                   help="figure format (PNG at 300 dpi; default png)")
    p.add_argument("--full", action="store_true",
                   help="the heavier studies too, where the target has them")
    p.set_defaults(run=_reproduce)

    p = commands.add_parser("bench", parents=[progress], help="run the benchmark suite",
                            description="Run the benchmark suite (docs/benchmarks.md) "
                            "and print its table.")
    p.add_argument("--json", type=pathlib.Path, metavar="FILE",
                   help="also write the full results as JSON")
    p.add_argument("--rounds", type=_positive_int, metavar="N",
                   help="timing rounds per benchmark (default: the suite's)")
    p.add_argument("--quick", action="store_true", help="a short smoke run")
    p.set_defaults(run=_bench)

    p = commands.add_parser("montecarlo", parents=[progress], help="run a Monte-Carlo study "
                            "from a TOML config", description="Run every controller of the "
                            "study on N sampled plants (frictionlab.montecarlo.run_config) and "
                            "write table.csv, summary.json, rms_distribution.png and, with two "
                            "or more factors, heatmap.png.")
    _required_path(p, "--config", "FILE.toml", "the study: plant, seed, controllers, [factors]")
    p.add_argument("--n", required=True, type=_positive_int, metavar="N",
                   help="sampled plants per controller")
    _required_path(p, "--out", "DIR", _OUT_HELP)
    p.set_defaults(run=_montecarlo)

    p = commands.add_parser("course", help="write the course notebooks and labs to a folder",
                            description="Write the student copies of the course notebooks and "
                            "labs (no solutions) and the docs they cite into DIR, from the "
                            "installed package; or, with --instructor, the instructor versions "
                            "from a clone of the repository.")
    p.add_argument("dir", type=pathlib.Path, metavar="DIR", help="where to write (must be empty)")
    p.add_argument("--force", action="store_true", help="write into a non-empty DIR, "
                   "overwriting course files of the same name (never through a symbolic link)")
    p.add_argument("--instructor", type=pathlib.Path, metavar="SOURCE",
                   help="write the instructor versions (solutions, hidden tests, nbgrader "
                   "metadata) from SOURCE, a clone of the frictionlab repository")
    p.add_argument("--book", type=pathlib.Path, metavar="HTML",
                   help="copy a built book (the html folder of tools/build_book.py) into "
                   "DIR/book; the front page links to it")
    p.set_defaults(run=_course)

    p = commands.add_parser("identify", parents=[progress], help="identify the friction of a "
                            "rig", description="Run the friction identification procedure "
                            "(docs/identification.md) on a rig and write identified.toml, "
                            "identification.json and figures into the output directory.")
    p.add_argument("--rig", required=True, choices=("sim", "serial"),
                   help="sim: the emulator (noise_std 2e-4 rad); serial: the device on --port")
    p.add_argument("--port", help="serial port of the real rig (--rig serial)")
    p.add_argument("--plant", type=pathlib.Path, metavar="CONFIG.toml",
                   help="--rig sim: emulate the [plant] of this simulation config (the file "
                   "simulate --config reads) instead of Table 1")
    p.add_argument("--noise", type=float, metavar="STD",
                   help="--rig sim: the encoder's position noise, rad (default 2e-4)")
    _required_path(p, "--out", "DIR", "output directory (replaced as a whole)")
    p.add_argument("--quick", action="store_true", help="fewer and shorter runs")
    p.set_defaults(run=_identify)

    p = commands.add_parser("info", help="show the backend and versions",
                            description="Show which backend runs and the dependency versions.")
    p.set_defaults(run=_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 for a bad argument, config or output path or a
        diverged run, 130 when interrupted (Ctrl-C), 143 when terminated (SIGTERM).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already reported
        return int(exc.code or 0)
    try:
        with _output.invocation(shlex.join(["frictionlab", *argv])), _sigterm_interrupts():
            return args.run(args)
    except KeyboardInterrupt as exc:
        terminated = isinstance(exc, _Terminated)
        print(f"frictionlab: error: {'terminated' if terminated else 'interrupted'}; nothing "
              "was written", file=sys.stderr)
        return 143 if terminated else 130
    except OSError as exc:
        message = f"{exc.filename}: {exc.strerror}" if exc.filename else str(exc)
    except (ValueError, ImportError) as exc:
        message = str(exc)
    print("frictionlab: error: " + " ".join(message.split()), file=sys.stderr)
    return 2


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every clean-up (staged output folders) runs."""


@contextlib.contextmanager
def _sigterm_interrupts():
    """While a command runs, SIGTERM (``kill``, a job scheduler's stop) unwinds like Ctrl-C
    instead of ending the process on the spot (docs/errors.md); main thread only."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return

    def terminate(signum, frame):
        raise _Terminated

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


# -- output ------------------------------------------------------------------------------------

def _png(result) -> bytes:
    """``Result.plot()`` rendered off-screen as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    return _output.png_bytes(result.plot(), dpi=120)


# -- commands ----------------------------------------------------------------------------------

def _simulate(args) -> int:
    from . import config
    from .simulate import simulate

    cfg = config.load(args.config)
    _output.check_out(args.out, option="--out")
    result = simulate(**cfg.simulate_kwargs(), progress=args.progress)
    metrics = result.metrics(cfg.window)

    npz = io.BytesIO()
    result.save(npz)
    report = {"title": cfg.title, "config_file": str(args.config),
              "window": list(cfg.window) if cfg.window else None, "metrics": metrics,
              "config": cfg.source, "settings": result.meta, "frictionlab": __version__,
              "manifest": _output.manifest(
                  f"frictionlab simulate --config {args.config} --out {args.out}",
                  {"config": cfg.source}, {"sensor": cfg.sensor.seed})}
    files = {"result.npz": npz.getvalue(), "metrics.json": json.dumps(
        _output.jsonable(report), indent=2, default=str, allow_nan=False).encode() + b"\n",
        "result.png": _png(result)}
    _output.publish(args.out, files)

    unit, force = ("m", "N") if cfg.plant.kind == "translational" else ("rad", "N·m")
    span = f"[{cfg.window[0]:g}, {cfg.window[1]:g}] s" if cfg.window else "the whole run"
    print(f"simulate {args.config}: {cfg.source['controller']['type']}, "
          f"{result.n_samples} samples at T = {cfg.T * 1e3:g} ms ({result.n_samples * cfg.T:g} s)")
    print(f"  over {span}: rms error {metrics['rms_error']:.4g} {unit}, "
          f"max error {metrics['max_error']:.4g} {unit}, rms du {metrics['rms_du']:.4g} {force}")
    print(f"  wrote {', '.join(str(args.out / name) for name in files)}")
    return 0


def _montecarlo(args) -> int:
    from . import montecarlo

    _output.check_out(args.out, option="--out")
    report = montecarlo.run_config(args.config, args.n, args.out, progress=args.progress)
    for name, s in report["summary"].items():
        line = f"{name}: {s['ok']}/{s['rows']} ok"
        if s["ok"]:
            line += (f", rms error median {s['rms_error_median']:.4g} rad, 95 % "
                     f"{s['rms_error_p95']:.4g} rad")
        print(line)
    print(f"  wrote {', '.join(str(args.out / name) for name in report['files'])}")
    return 0


def _reproduce(args) -> int:
    module_name, _ = REPRODUCE_TARGETS[args.target]
    _output.check_out(args.out, replace="reproduce", option="--out")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ImportError(f"reproduce {args.target}: {module_name} is not available "
                          f"({exc})") from None
    options = {"progress": args.progress}
    if "fmt" in inspect.signature(module.reproduce).parameters:
        options["fmt"] = args.fmt
    elif args.fmt != "png":
        raise ValueError(f"reproduce {args.target} has no --format option")
    if args.full:
        if "full" not in inspect.signature(module.reproduce).parameters:
            raise ValueError(f"reproduce {args.target} has no --full mode")
        options["full"] = True
    if args.quick:
        if "quick" not in inspect.signature(module.reproduce).parameters:
            raise ValueError(f"reproduce {args.target} has no --quick mode")
        options["quick"] = True
    start = time.perf_counter()
    module.reproduce(args.out, **options)
    elapsed = time.perf_counter() - start
    written = ", ".join(sorted(p.name for p in args.out.iterdir() if not p.name.startswith(".")))
    print(f"reproduce {args.target}: wrote {args.out} in {elapsed:.1f} s: {written}")
    return 0


def _bench(args) -> int:
    if args.json is not None:
        if args.json.is_dir():
            raise ValueError(f"--json {args.json}: is a directory")
        _output.check_out(args.json.parent, option="--json")
    try:
        from . import benchmarks
    except ModuleNotFoundError as exc:
        raise ImportError(f"bench: frictionlab.benchmarks is not available ({exc})") from None
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
    benchmarks.run(json_path=args.json, rounds=args.rounds, quick=args.quick,
                   progress=args.progress)  # prints its own table
    if args.json is not None:
        print(f"bench: wrote {args.json}")
    return 0


def _course(args) -> int:
    from .course import describe, write_course

    written = write_course(args.dir, force=args.force, instructor=args.instructor,
                           book=args.book)
    print(describe(written, args.dir, instructor=args.instructor))
    return 0


def _identify(args) -> int:
    from . import config, identify
    from .identify.report import FILES, write
    from .lab import RigError, setup
    from .params import SensorParams

    if (args.rig == "serial") != (args.port is not None):
        raise ValueError("--port is needed with --rig serial, and only with it")
    if args.rig == "serial" and (args.plant is not None or args.noise is not None):
        raise ValueError("--plant and --noise are for the emulator (--rig sim), not --rig serial")
    noise = 2e-4 if args.noise is None else args.noise
    options = {}
    if args.rig == "sim":
        try:
            options["sensor"] = SensorParams(noise_std=noise, seed=1)
        except ValueError as exc:
            raise ValueError(f"--noise {args.noise!r}: {exc}") from None
        if args.plant is not None:
            options["plant"] = config.load(args.plant).plant     # simulate --config's reader
    _output.check_out(args.out, replace="identify", option="--out")    # before the runs
    try:
        with setup(connected=args.rig == "serial", port=args.port, **options) as rig:
            ident = identify.identify(rig, quick=args.quick, progress=args.progress)
    except RigError as exc:              # a safety trip or a device fault: one line, no trace
        raise ValueError(f"identify --rig {args.rig}: {exc}") from None
    write(ident, args.out, parameters={"rig": args.rig, "port": args.port, "quick": args.quick,
                                      "plant": None if args.plant is None else str(args.plant),
                                      "noise": None if args.rig == "serial" else noise})
    print(f"identify --rig {args.rig}: wrote {args.out} ({', '.join(FILES)})")
    errors = ident.rel_error or {}
    for name in identify.NAMES:
        lo, hi = ident.ci95[name]
        rel = f", error {errors[name]:+.2%}" if name in errors else ""
        print(f"  {name:7s} {ident.estimates[name]:.5g}  95% [{lo:.5g}, {hi:.5g}]{rel}")
    return 0


def _info(args) -> int:
    from . import show_config

    show_config()
    return 0
