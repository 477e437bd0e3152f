"""The ``mkalpha`` command line (README.md, "Command line"): argument parsing only.

Every command takes ``--seed``, writes only where ``--out``/``-o`` says
(default under ``logs/``), shows progress on long work (on stderr), and exits
non-zero with a one-line error and no traceback on bad input. Each command is
a small ``_add_<name>`` function that registers its sub-parser and a handler
that calls the library.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

from mkalpha_mj.layout import PAPER_GENOME
from mkalpha_mj.safe_io import MAZE_SEED_MAX, SEED_MAX, bounded_int, check_writable_output, one_line

if TYPE_CHECKING:
    from mkalpha_mj.recording import RunRecording

__all__ = ["main"]

T = TypeVar("T")
EXIT_BAD_INPUT = 2
EXIT_TERMINATED = 143
WORKERS = bounded_int(1, 256)
ARENA_SEED = bounded_int(0, MAZE_SEED_MAX)


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {one_line(message)}\n")


def _add_live_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--connect",
        nargs="?",
        const="rerun+http://127.0.0.1:9876/proxy",
        default=None,
        metavar="URL",
        help="also stream the recording to a running rerun viewer while the file is written "
        "(default URL rerun+http://127.0.0.1:9876/proxy, the port `rerun` listens on; a port alone works)",
    )
    p.add_argument(
        "--spawn",
        action="store_true",
        help="start a rerun viewer (bound to 127.0.0.1) and stream the recording to it too",
    )


def _live(args: argparse.Namespace, record: str | None) -> str | None:
    """The viewer url of --connect/--spawn (None without them); they need a recording file."""
    if args.connect is None and not args.spawn:
        return None
    if record is None:
        raise CliError("--connect and --spawn stream a recording: give --record FILE.rrd too")
    from mkalpha_mj import recording

    return recording.live_url(args.connect, args.spawn)


def _recorders(args: argparse.Namespace, name: str) -> list[RunRecording]:
    """The run's ``--record`` subscriber (none without it), its path checked, titled ``name``,
    streaming to the viewer of ``--connect``/``--spawn`` too."""
    live = _live(args, args.record)
    if args.record is None:
        return []
    from mkalpha_mj import recording

    return [recording.RunRecording(args.record, name=name, live=live)]


class _GivenStore(argparse._StoreAction):
    """A store action that also notes its option in ``namespace.given_options``."""

    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: Any = None) -> None:
        super().__call__(parser, namespace, values, option_string)
        namespace.given_options = {*getattr(namespace, "given_options", ()), self.dest}


class _GivenStoreTrue(argparse._StoreTrueAction):
    def __call__(self, parser: Any, namespace: Any, values: Any, option_string: Any = None) -> None:
        super().__call__(parser, namespace, values, option_string)
        namespace.given_options = {*getattr(namespace, "given_options", ()), self.dest}


def _track_given(p: argparse.ArgumentParser) -> None:
    """Options added to ``p`` after this note, when given, their dest in ``args.given_options``."""
    p.register("action", None, _GivenStore)
    p.register("action", "store", _GivenStore)
    p.register("action", "store_true", _GivenStoreTrue)


def _arena(text: str) -> str:
    from mkalpha_mj.arenas import ARENA_NAMES

    if text not in ARENA_NAMES:
        choose = ", ".join(ARENA_NAMES)
        raise argparse.ArgumentTypeError(f"unknown arena {text[:40]!r}; choose one of {choose}")
    return text


def _common(p: argparse.ArgumentParser, *, out: str | None = None, seed_max: int = SEED_MAX) -> None:
    p.add_argument(
        "--seed",
        type=bounded_int(0, seed_max),
        default=0,
        help=f"root random seed, 0..{seed_max} (default 0)",
    )
    if out is not None:
        p.add_argument("--out", "-o", default=out, help=f"output path (default {out})")


# ------------------------------------------------------------- option groups
def _add_layout(
    p: argparse.ArgumentParser,
    *,
    default: str | None = PAPER_GENOME,
    help: str = "genome string, 'uniform' or 'angles:A,B,..' (default the paper's)",
) -> None:
    """``--layout``: the sensor layout as text (:func:`mkalpha_mj.layout.parse_layout`)."""
    p.add_argument("--layout", default=default, help=help)


def _add_arena(p: argparse.ArgumentParser, *, default: str = "maze", arena_seed: bool = True) -> None:
    """``--arena`` and (unless the command's ``--seed`` picks the maze) ``--arena-seed``."""
    p.add_argument("--arena", type=_arena, default=default, help=f"maze, box or complex (default {default})")
    if arena_seed:
        p.add_argument("--arena-seed", type=ARENA_SEED, default=0, help="arena seed (the maze; default 0)")


def _add_backend(p: argparse.ArgumentParser) -> None:
    """``--backend``, ``--workers``, ``--address``: where episodes run (results do not depend on it)."""
    p.add_argument("--backend", default="process", help="serial, process, ray or batch (default process)")
    p.add_argument("--workers", type=WORKERS, default=None, help="worker processes (default: all cores)")
    p.add_argument("--address", default=None, help="Ray cluster address (ray backend)")


def _add_config_options(p: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE``: the run's config tree from a file, and dotted
    overrides (:mod:`mkalpha_mj.config_override`); applied after the command's own options."""
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="the run's settings from a TOML or JSON file: a (partial) tree of its config, or a "
        "run's own config.json (whose seed it also takes unless --seed is given); unknown keys "
        "are an error",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting by its dotted key in that tree, e.g. task.collision_penalty=20 "
        "or evaluations=2000 (repeatable). Order: the command's options and --budget preset, "
        "then --config, then each --set",
    )


def _overridden(args: argparse.Namespace, config: T, seed: int) -> tuple[T, int]:
    """``config`` with ``--config`` then ``--set`` applied, and the run's seed: a run's
    ``config.json`` gives its own seed unless ``--seed`` was given."""
    from mkalpha_mj.config_override import apply_options

    seed_given = "seed" in getattr(args, "given_options", set())
    return apply_options(config, seed, args.config, args.overrides, seed_given=seed_given)


def _check_resume_overrides(
    args: argparse.Namespace, out: Path, load: Callable[[Path], tuple[Any, int]]
) -> None:
    """Refuse ``--config``/``--set`` on ``--resume`` that change the saved config or seed (one
    line); ones that restate it are accepted (the saved config is what runs)."""
    from mkalpha_mj.config_override import check_restated
    from mkalpha_mj.safe_io import short

    if args.config is None and not args.overrides:
        return
    saved, saved_seed = load(out)
    check_restated(
        saved,
        saved_seed,
        args.config,
        args.overrides,
        seed_given="seed" in getattr(args, "given_options", set()),
        where=f"--resume {short(str(out), 80)}",
    )


_PRINTERS: list[Any] = []


def _progress(enabled: bool) -> Callable[[str], None]:
    """A progress printer on stderr (:class:`mkalpha_mj.progress.ProgressPrinter`: a tqdm
    bar with rate and time left on a terminal, a line every few seconds when piped)."""
    from mkalpha_mj.progress import ProgressPrinter

    printer = ProgressPrinter(enabled)
    _PRINTERS.append(printer)
    return printer


# ----------------------------------------------------------------- registration
# Each _add_* function registers one command. Keep handlers thin: parse, call
# the library, print or write.
_REGISTRY: list[Callable[[Any], None]] = []


def _register(fn: Callable[[Any], None]) -> Callable[[Any], None]:
    _REGISTRY.append(fn)
    return fn


def build_parser() -> argparse.ArgumentParser:
    """The full ``mkalpha`` parser."""
    parser = _Parser(
        prog="mkalpha",
        description="MKalpha in MuJoCo: evolve sensor layouts and obstacle-avoidance controllers "
        "(Chandrasekaran, Nadig, Rasheed), evaluate and record them, export them as C.",
        epilog="Run 'mkalpha COMMAND --help' for a command's options; README.md ('Command line') "
        "has the table of commands.",
    )
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for add in _REGISTRY:
        add(sub)
    return parser


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """The parser, built once per process (parsing does not change it; building costs ms)."""
    return build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mkalpha`` console script."""
    from mkalpha_mj.lifecycle import Terminated, sigterm_as_interrupt

    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a bad option (one line, exit 2) or --help (exit 0)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        with sigterm_as_interrupt():  # SIGTERM cleans up like Ctrl-C: pools, viewers, temp files
            return int(args.handler(args) or 0)
    except (CliError, ValueError, OSError, RecursionError) as exc:
        text = str(exc).strip()
        if isinstance(exc, RecursionError):
            text = "the input is nested too deeply"
        _close_printers()
        message = one_line(text.splitlines()[0]) if text else type(exc).__name__
        print(f"mkalpha {args.command}: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated:
        print(f"mkalpha {args.command}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        _close_printers()
        print(f"mkalpha {args.command}: interrupted", file=sys.stderr)
        return 130
    finally:
        _close_printers()


def _close_printers() -> None:
    while _PRINTERS:
        _PRINTERS.pop().close()


def _out_path(value: str) -> Path:
    """An output directory, tested by creating a file in it (or its nearest existing parent)."""
    return check_writable_output(value, directory=True)


def _out_file(value: str, suffix: str | None = None) -> Path:
    """An output file, tested by creating a file beside it."""
    return check_writable_output(value, suffix=suffix)


# ------------------------------------------------------------------------- gp
@_register
def _add_gp(sub: Any) -> None:
    p = sub.add_parser("gp", help="GP equation trees (paper §4): inspect expressions")
    gp_sub = p.add_subparsers(dest="gp_command", metavar="GP_COMMAND", parser_class=_Parser)
    gp_sub.required = True
    t = gp_sub.add_parser(
        "table",
        help="print each expression's 2^N commands, one line each",
        description="For each expression, one line of 2^N digits: the commands (0 forward, "
        "1 right, 2 left, 3 backward) for percepts 0..2^N-1, where bit k of the percept is "
        "[k]. Put '--' before an expression that starts with '-'.",
    )
    t.add_argument("expr", nargs="+", metavar="EXPR", help="expression, e.g. '(([0] ^ [1]) + 1)'")
    t.add_argument("--sensors", type=int, default=4, help="number of inputs N (default 4)")
    _common(t)
    t.set_defaults(handler=_cmd_gp_table)


def _cmd_gp_table(args: argparse.Namespace) -> int:
    from mkalpha_mj.controllers import gp

    lines = []
    for i, text in enumerate(args.expr, start=1):
        try:
            tree = gp.parse(text, args.sensors)
        except ValueError as exc:
            where = f"expression {i}: " if len(args.expr) > 1 else ""
            raise ValueError(f"{where}{exc}") from None
        lines.append("".join(str(c) for c in gp.table(tree, args.sensors)))
    print("\n".join(lines))
    return 0


# ------------------------------------------------------------------- export-c
@_register
def _add_export_c(sub: Any) -> None:
    p = sub.add_parser(
        "export-c",
        help="write DIR/mkalpha_controller.h: the controller as C for the ATmega328P",
        description="Export a controller (a controller file of kind gp, nn or table, or an "
        "expression) as a self-contained C99 header with uint8_t mkalpha_decide(uint8_t "
        "percepts): the 2^N-entry table (PROGMEM on AVR) and, for GP trees, the expression "
        "in int16-safe C (#define MKALPHA_USE_EXPRESSION). Put '--expr=EXPR' for an "
        "expression that starts with '-'.",
    )
    _common(p, out="logs/export-c")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("controller", nargs="?", metavar="CONTROLLER.json", help="controller file")
    src.add_argument("--expr", metavar="EXPR", help="a GP expression, e.g. '(([0] ^ [1]) + 1)'")
    _add_layout(
        p,
        default=None,
        help="sensor layout of --expr (genome, 'uniform' or 'angles:...'; "
        f"default the paper's {PAPER_GENOME})",
    )
    p.set_defaults(handler=_cmd_export_c)


def _cmd_export_c(args: argparse.Namespace) -> int:
    from mkalpha_mj import __version__, export_c

    out = _out_path(args.out)
    if args.expr is not None:
        provenance = f"mkalpha export-c --expr (mkalpha_mj {__version__})"
        ctl = export_c.from_expression(args.expr, args.layout, provenance)
    else:
        if args.layout is not None:
            raise CliError("--layout goes with --expr; a controller file names its own layout")
        ctl = export_c.controller_from_file(args.controller)
    path = export_c.write_header(ctl, out)
    print(path)
    return 0


# ------------------------------------------------------------------------- ga
@_register
def _add_ga(sub: Any) -> None:
    from mkalpha_mj.evolve.sensor_fitness import VARIANTS

    p = sub.add_parser(
        "ga",
        help="run the sensor-placement GA (paper §3, Table 1) for each fitness variant",
        description="Evolve the sensor layout with the steady-state GA of Table 1, once per "
        "fitness variant, compare each best with the exact optimum by enumeration, and write "
        "config.json, history.csv, best_layout.json, summary.md and figures under --out.",
    )
    _track_given(p)  # a config.json's seed applies unless --seed is given
    _common(p, out="logs/ga")
    p.add_argument(
        "--budget",
        choices=["smoke", "quick", "paper"],
        default="quick",
        help="evaluations per variant: smoke 4,000, quick 20,000, paper 200,000",
    )
    p.add_argument(
        "--variant",
        action="append",
        choices=list(VARIANTS),
        default=None,
        help="run only this variant (repeatable; default all)",
    )
    p.add_argument(
        "--weights",
        default=None,
        metavar="W0,...,W7",
        help="the 8 region weights, forward first, counter-clockwise "
        "(default 0.7,0.55,0.4,0.25,0.1,0.25,0.4,0.55)",
    )
    p.add_argument(
        "--max-sensors", type=bounded_int(1, 15), default=None, help="sensors available, 1..15 (default 4)"
    )
    p.add_argument(
        "--population", type=bounded_int(2, 100_000), default=None, help="population size (default 200)"
    )
    p.add_argument(
        "--evaluations",
        type=bounded_int(1, 10**8),
        default=None,
        help="evaluations per variant (overrides --budget)",
    )
    p.add_argument(
        "--record",
        default=None,
        metavar="FILE.rrd",
        help="log each variant's best and mean fitness curves for rerun (a layout GA has no episode)",
    )
    _add_config_options(p)
    _add_live_options(p)
    p.set_defaults(handler=_cmd_ga)


def _cmd_ga(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve import sensors_config, sensors_ga

    config = sensors_config.SensorGAConfig.preset(
        args.budget,
        region_weights=sensors_config.parse_region_weights(args.weights) if args.weights else None,
        max_sensors=args.max_sensors,
        population_size=args.population,
        evaluations=args.evaluations,
        variants=tuple(args.variant) if args.variant else None,
    )
    config, seed = _overridden(args, config, args.seed)
    out = _out_path(args.out)
    observers = _recorders(args, "sensor GA")
    result = sensors_ga.run_ga(config, seed, out, progress=_progress(not args.quiet), observers=observers)
    _close_printers()
    for v in result.variants:
        print(f"{v.variant}: {v.genome} fitness {v.fitness:.4f} (exact optimum {v.optimum.fitness:.4f})")
    print(out)
    return 0


# ------------------------------------------------------------ mjcf / evaluate / bench
@_register
def _add_mjcf(sub: Any) -> None:
    p = sub.add_parser(
        "mjcf",
        help="write a standalone MJCF scene for a sensor layout",
        description="Write one self-contained MJCF file: the robot with its rangefinders at the "
        "layout's slots and the arena (--seed picks the maze), its bodies at the home placement "
        "(qpos0 is the home pose) and a 'home' keyframe. python -m mujoco.viewer --mjcf FILE.xml "
        "opens it. --robot-only writes the robot alone, to attach to other models.",
    )
    _common(p, seed_max=MAZE_SEED_MAX)
    _add_layout(p)
    _add_arena(p, arena_seed=False)  # --seed picks the maze
    p.add_argument(
        "--robot-only",
        action="store_true",
        help="write the robot alone, without a free joint, to attach to other models (as robot.xml)",
    )
    _add_fidelity(p)
    p.add_argument("--out", "-o", required=True, help="output .xml file")
    p.set_defaults(handler=_cmd_mjcf)


def _cmd_mjcf(args: argparse.Namespace) -> int:
    from mkalpha_mj import mjcf
    from mkalpha_mj.arenas import build_arena
    from mkalpha_mj.layout import parse_layout
    from mkalpha_mj.planar import PlanarConfig

    out = _out_file(args.out)
    layout = parse_layout(args.layout)
    planar = PlanarConfig() if args.fidelity == "planar" else None
    if args.robot_only:
        spec = mjcf.robot_spec(layout, planar=planar)
    else:
        spec = mjcf.scene_spec(layout, build_arena(args.arena, args.seed), planar=planar)
    xml = spec.to_xml()
    from mkalpha_mj.safe_io import atomic_write_text

    atomic_write_text(out, xml)
    print(out)
    return 0


def _add_scene_options(p: argparse.ArgumentParser) -> None:
    _add_arena(p)
    _add_fidelity(p)


def _add_fidelity(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--fidelity",
        choices=["wheeled", "planar"],
        default="wheeled",
        help="physics model: wheeled (the reference) or planar (about 3x faster; default wheeled)",
    )


@_register
def _add_evaluate(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help="metrics of a controller file over episodes",
        description="Run a controller file for --runs episodes (episode seeds derived from --seed) "
        "in an arena and print the §4 metrics per episode and their means: area covered, "
        "collisions, critical decisions, encountered cases, fitness. --json prints one object, "
        "with every timing figure under 'timing' only; serial, process and ray backends give "
        "identical results.",
    )
    _common(p)
    p.add_argument("controller", help="controller JSON file")
    _add_scene_options(p)
    p.add_argument("--runs", type=bounded_int(1, 10_000), default=10, help="episodes, 1..10000 (default 10)")
    p.add_argument(
        "--steps", type=bounded_int(1, 100_000), default=600, help="decisions per episode (default 600)"
    )
    _add_backend(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.rollout import evaluate_report

    controller = load_controller(args.controller)
    report = evaluate_report(
        controller,
        arena=args.arena,
        arena_seed=args.arena_seed,
        runs=args.runs,
        steps=args.steps,
        seed=args.seed,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        fidelity=args.fidelity,
    )
    if args.json:
        print(json.dumps(report, sort_keys=True))
    else:
        mean = report["mean"]
        print(
            f"{report['controller']['kind']} controller {args.controller} in {args.arena} "
            f"(arena seed {args.arena_seed}), {args.runs} runs x {args.steps} decisions, seed {args.seed}, "
            f"{args.fidelity} fidelity"
        )
        for key in (
            "fitness",
            "area_cells",
            "area_m2",
            "collisions",
            "critical_decisions",
            "encountered_cases",
        ):
            print(f"  {key:20s} {mean[key]:.4g}")
        print(f"  failed episodes      {report['failed_episodes']}")
    return 0


@_register
def _add_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="the performance benchmark (ratios measured in one run)",
        description="Measure the performance figures of README.md ('Performance') interleaved in "
        "rounds: raw and closed-loop physics steps per second, dm-control over raw, evaluations "
        "per second with one and all workers, the fitness cache's hit rate, peak memory per "
        "worker, and the sensor GA against DEAP (skipped, with a note, without deap). Prints "
        "the figures as JSON.",
    )
    _common(p)
    p.add_argument("--json", dest="json_out", default=None, help="also write the figures here")
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke run)")
    p.set_defaults(handler=_cmd_bench)


def _cmd_bench(args: argparse.Namespace) -> int:
    from mkalpha_mj import bench

    json_out = _out_file(args.json_out) if args.json_out else None
    figures = bench.run(seed=args.seed, quick=args.quick, progress=_progress(not args.quiet))
    _close_printers()
    text = json.dumps(figures, indent=2, sort_keys=True)
    print(text)
    if json_out is not None:
        from mkalpha_mj.safe_io import atomic_write_text

        atomic_write_text(json_out, text + "\n")
    return 0


# --------------------------------------------------------------------- evolve
@_register
def _add_evolve(sub: Any) -> None:
    p = sub.add_parser("evolve", help="evolve a GP or neural controller (paper §4, §5)")
    _track_given(p)  # a resumed run refuses run options that differ from its saved ones
    p.add_argument(
        "kind",
        choices=["gp", "nn", "climb", "codesign"],
        help="gp (equation trees), nn (hybrid network), climb (hill climbing over tables, issue 13) "
        "or codesign (layout and controller in one genome, issue 14)",
    )
    _common(p)
    p.add_argument("--out", "-o", default=None, help="run directory (default logs/evolve_<kind>)")
    _add_layout(p)
    p.add_argument(
        "--budget",
        choices=["smoke", "quick", "scale", "paper"],
        default="quick",
        help="smoke (seconds), quick (minutes), paper (50,000 evaluations)",
    )
    p.add_argument(
        "--evaluations", type=bounded_int(1, 10**8), default=None, help="override the budget's evaluations"
    )
    p.add_argument(
        "--checkpoint-every",
        type=bounded_int(1, 10**8),
        default=None,
        help="evaluations between checkpoints",
    )
    p.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR")
    _add_backend(p)
    p.add_argument(
        "--no-relational", action="store_true", help="GP without LT..NEQ (the paper's first function set)"
    )
    _add_fidelity(p)
    p.add_argument(
        "--protocol",
        choices=["paper", "resampled"],
        default="paper",
        help="training episodes: paper (10 fixed) or resampled (fresh every GE, best chosen on validation)",
    )
    p.add_argument(
        "--search",
        choices=["paper", "strong"],
        default="paper",
        help="paper (Table 3) or strong (ours: population 100, reseeding after 200, unique tables)",
    )
    p.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="CONTROLLER.json",
        help="climb: also climb from this controller's table (repeatable)",
    )
    p.add_argument("--no-hand", action="store_true", help="climb: do not start from the hand-written rule")
    p.add_argument(
        "--controller", choices=["table", "gp"], default="table", help="codesign: the controller genome"
    )
    p.add_argument("--sensors", default="4", help="codesign: sensor count N or range MIN-MAX within 1..4")
    p.add_argument(
        "--no-random-starts", action="store_true", help="climb: stop once the given starts are climbed"
    )
    p.add_argument(
        "--record",
        default=None,
        metavar="FILE.rrd",
        help="log fitness curves (each generation as it ends) and the best's episode for rerun",
    )
    _add_config_options(p)
    _add_live_options(p)
    p.set_defaults(handler=_cmd_evolve)


def _cmd_evolve(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from mkalpha_mj.evolve.controller_run import EvolutionConfig, load_config, run_evolution

    if args.kind == "climb":
        return _cmd_climb(args)
    if args.kind == "codesign":
        return _cmd_codesign(args)
    out = _out_path(args.resume or args.out or f"logs/evolve_{args.kind}")
    if args.resume is not None:
        _check_resume(args, out)
        _check_resume_overrides(args, out, load_config)
    config = EvolutionConfig.preset(
        args.kind,
        args.budget,
        search=args.search,
        layout=args.layout,
        evaluations=args.evaluations,
        checkpoint_every=args.checkpoint_every,
        fidelity=args.fidelity,
        protocol=args.protocol,
    )
    if args.no_relational:
        config = replace(config, gp=replace(config.gp, relational=False))
    seed = args.seed
    if args.resume is None:  # a resumed run keeps its saved config (checked above)
        config, seed = _overridden(args, config, seed)
        if config.kind != args.kind:
            raise CliError(
                f"--config/--set: kind {config.kind} conflicts with the command's evolve {args.kind}"
            )
    observers = _recorders(args, f"evolve {args.kind}")
    result = run_evolution(
        config,
        seed,
        out,
        resume=args.resume is not None,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=_progress(not args.quiet),
        observers=observers,
    )
    _close_printers()
    print(
        f"best fitness {result.fitness:.3f} after {result.evaluations} evaluations "
        f"(cache hit rate {result.cache_hit_rate:.0%}, {result.wall_s:.1f} s)"
    )
    if result.controller.expr:
        print(f"expr: {result.controller.expr}")
    print(f"table: {''.join(map(str, result.controller.table))}")
    print(out / "best_controller.json")
    return 0


def _cmd_climb(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve.hill_climb import ClimbConfig, load_climb, run_climb

    out = _out_path(args.resume or args.out or "logs/evolve_climb")
    config = ClimbConfig.preset(
        args.budget,
        layout=args.layout,
        evaluations=args.evaluations,
        random_starts=not args.no_random_starts,
        checkpoint_every=args.checkpoint_every,
        fidelity=args.fidelity,
    )
    seed = args.seed
    if args.resume is not None:
        _check_resume_overrides(args, out, lambda d: load_climb(d)[:2])
    else:
        config, seed = _overridden(args, config, seed)
    result = run_climb(
        config,
        seed,
        out,
        start_files=args.start,
        hand=not args.no_hand,
        resume=args.resume is not None,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=_progress(not args.quiet),
    )
    if not args.quiet and sys.stderr.isatty():
        sys.stderr.write("\n")
    optimum = "a local optimum" if result.local_optimum else "not verified as a local optimum"
    print(
        f"best fitness {result.fitness:.3f} after {result.evaluations} evaluations "
        f"({len(result.climbs)} climbs; {optimum})"
    )
    print(f"table: {''.join(map(str, result.table))}")
    print(out / "best_controller.json")
    return 0


def _cmd_codesign(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve.codesign import (
        CodesignConfig,
        check_resume_options,
        load_codesign,
        parse_sensors,
        run_codesign,
    )

    out = _out_path(args.resume or args.out or "logs/evolve_codesign")
    given: set[str] = getattr(args, "given_options", set())
    foreign = sorted(given & {"layout", "protocol", "search", "no_relational", "start", "no_hand", "record"})
    if foreign:
        name = "--" + foreign[0].replace("_", "-")
        raise CliError(f"{name} is not an option of evolve codesign (it evolves the layout itself)")
    if args.resume is not None:
        check_resume_options(out, {k: getattr(args, k) for k in sorted(given) if k in _CODESIGN_RUN_OPTIONS})
        if "out" in given and Path(args.out) != Path(args.resume):
            raise CliError("--out and --resume name different directories; --resume DIR continues DIR")
        _check_resume_overrides(args, out, load_codesign)
        config = None
        seed = args.seed
    else:
        low, high = parse_sensors(args.sensors)
        config = CodesignConfig.preset(
            args.budget,
            controller=args.controller,
            min_sensors=low,
            max_sensors=high,
            evaluations=args.evaluations,
            checkpoint_every=args.checkpoint_every,
            fidelity=args.fidelity,
        )
        config, seed = _overridden(args, config, args.seed)
    result = run_codesign(
        config or CodesignConfig(),
        seed,
        out,
        resume=args.resume is not None,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=_progress(not args.quiet),
    )
    _close_printers()
    print(
        f"best fitness {result.fitness:.3f} after {result.evaluations} evaluations "
        f"(cache hit rate {result.cache_hit_rate:.0%}, {result.wall_s:.1f} s)"
    )
    print(f"layout: {result.controller.layout.spec}")
    print(f"table: {''.join(map(str, result.controller.table))}")
    print(out / "best_controller.json")
    return 0


_CODESIGN_RUN_OPTIONS = (
    "seed",
    "budget",
    "evaluations",
    "checkpoint_every",
    "fidelity",
    "controller",
    "sensors",
)


def _check_resume(args: argparse.Namespace, out: Path) -> None:
    """Refuse run options given with --resume that differ from the saved run's (one line)."""
    from mkalpha_mj.evolve.controller_run import check_resume_options

    given: set[str] = getattr(args, "given_options", set())
    values = {
        "seed": args.seed,
        "layout": args.layout,
        "budget": args.budget,
        "evaluations": args.evaluations,
        "checkpoint_every": args.checkpoint_every,
        "relational": not args.no_relational,
        "fidelity": args.fidelity,
        "protocol": args.protocol,
        "search": args.search,
    }
    dest = {"no_relational": "relational"}
    chosen = {"kind": args.kind}
    for name in sorted(given):
        key = dest.get(name, name)
        if key in values:
            chosen[key] = values[key]
    check_resume_options(out, chosen)
    if "out" in given and Path(args.out) != Path(args.resume):
        raise CliError("--out and --resume name different directories; --resume DIR continues DIR")


# --------------------------------------------------------------------- online
@_register
def _add_online(sub: Any) -> None:
    p = sub.add_parser(
        "online",
        help="on-line GP evolution on one living robot (Nordin-Banzhaf baseline, paper §6, §7)",
        description="One long dm-control episode: a GP population takes turns driving the robot "
        "in time slices, scored by pleasure (forward commands) minus pain (triggered sensors, "
        "bumper contact, collisions); in each tournament of 4 the 2 better breed and their "
        "children replace the 2 worse. One decision lasts the task's decision period, as offline. "
        "Writes config.json, collisions_per_minute.csv, best_controller.json, population.json "
        "and result.json under --out.",
    )
    _track_given(p)  # a config.json's seed applies unless --seed is given
    _common(p, out="logs/online")
    _add_arena(p, default="complex")
    p.add_argument(
        "--minutes", type=bounded_int(1, 10_000), default=60, help="simulated minutes, 1..10000 (default 60)"
    )
    p.add_argument(
        "--population", type=bounded_int(2, 10_000), default=30, help="GP individuals, 4..10000 (default 30)"
    )
    p.add_argument(
        "--slice", type=bounded_int(1, 10_000), default=5, help="decisions per time slice (default 5)"
    )
    _add_layout(p)
    p.add_argument(
        "--record",
        default=None,
        metavar="FILE.rrd",
        help="log the per-minute curves and, at the end, an episode of the final best for rerun",
    )
    _add_config_options(p)
    _add_live_options(p)
    p.set_defaults(handler=_cmd_online)


def _cmd_online(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve.online import OnlineConfig, run_online

    config = OnlineConfig(
        minutes=args.minutes,
        arena=args.arena,
        arena_seed=args.arena_seed,
        layout=args.layout,
        population=args.population,
        slice_decisions=args.slice,
    )
    config, seed = _overridden(args, config, args.seed)
    out = _out_path(args.out)
    observers = _recorders(args, "on-line evolution")
    result = run_online(config, seed, out, progress=_progress(not args.quiet), observers=observers)
    _close_printers()
    rate = result.minutes["collisions"]
    print(
        f"{result.metrics.decisions} decisions ({config.minutes} min), {result.metrics.collisions} "
        f"collisions, last 10 min {rate.tail(10).mean():.2f}/min, {result.tournaments} tournaments"
        f"{' (physics failed early)' if result.failed else ''}, {result.wall_s:.1f} s"
    )
    if result.controller is not None:
        print(f"best: {result.controller.expr}")
    print(out)
    return 0


# ---- record / view
@_register
def _add_record(sub: Any) -> None:
    p = sub.add_parser(
        "record",
        help="record one episode of a controller as a rerun .rrd file",
        description="Run one episode of a controller file (episode seed derived from --seed, "
        "purpose 'record') and write it for rerun: arena, robot pose, sensor rays, "
        "trajectory, collisions and the §4 metrics on the 'step' and 'sim_time' timelines, "
        "with a default layout. --screenshot also writes a PNG of the last step, taken with "
        "the headless viewer (needs a Vulkan driver, e.g. Debian's mesa-vulkan-drivers).",
    )
    _common(p)
    p.add_argument("controller", metavar="CONTROLLER.json", help="controller file")
    _add_arena(p)
    p.add_argument(
        "--steps", type=bounded_int(1, 20_000), default=600, help="decisions, 1..20000 (default 600)"
    )
    _add_fidelity(p)
    p.add_argument("--out", "-o", required=True, metavar="FILE.rrd", help="output .rrd file")
    p.add_argument(
        "--screenshot",
        metavar="FILE.png",
        default=None,
        help="also write a PNG of the recording at its last step",
    )
    _add_live_options(p)
    p.set_defaults(handler=_cmd_record)


def _cmd_record(args: argparse.Namespace) -> int:
    from mkalpha_mj import recording, trace
    from mkalpha_mj.controllers.files import load_controller

    out = recording.check_output(args.out, ".rrd")
    shot = recording.check_output(args.screenshot, ".png") if args.screenshot else None
    controller = load_controller(args.controller)
    show = _progress(not args.quiet)
    show(f"record: {args.steps} decisions in {args.arena} (arena seed {args.arena_seed})")
    tr = trace.trace_recorded_episode(
        controller.table,
        controller.layout,
        args.arena,
        arena_seed=args.arena_seed,
        seed=args.seed,
        steps=args.steps,
        fidelity=args.fidelity,
    )
    recording.write_episode(tr, out, live=_live(args, str(out)))
    m = tr.metrics
    show(f"record: area {m.area_cells} cells, {m.collisions} collisions, fitness {m.fitness:g}")
    print(out)
    if shot is not None:
        show("record: screenshot with the headless rerun viewer")
        result = recording.screenshot(out, shot)
        if result.view_errors:
            raise CliError(f"the viewer reported errors: {'; '.join(result.view_errors)}")
        show(f"record: screenshot in {result.seconds:.1f} s")
        print(result.path)
    return 0


@_register
def _add_view(sub: Any) -> None:
    p = sub.add_parser(
        "view",
        help="open a rerun recording in the rerun viewer",
        description="Check the .rrd file (rerun rrd verify), then open it in the rerun viewer; "
        "its servers bind 127.0.0.1 only. --web serves the web viewer on "
        "http://127.0.0.1:9090 instead of opening a window.",
    )
    # Viewing draws nothing at random: --seed is accepted (every command takes it) but hidden
    # from the help and has no effect.
    p.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    p.add_argument("recording", metavar="FILE.rrd", help="the recording")
    p.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1")
    p.set_defaults(handler=_cmd_view)


def _cmd_view(args: argparse.Namespace) -> int:
    from mkalpha_mj import recording

    return recording.view(args.recording, web=args.web)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
