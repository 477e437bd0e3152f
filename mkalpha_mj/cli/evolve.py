"""``mkalpha evolve``: controller evolution (``gp``, ``nn``), the hill-climbing ceiling
(``climb``) and co-design (``codesign``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from mkalpha_mj.cli.options import (
    CliError,
    Parser,
    add_arena,
    add_backend,
    add_fidelity,
    add_layout,
    add_run_options,
    check_resume_overrides,
    close_printers,
    common,
    given,
    layout_sets,
    output_dir,
    overridden,
    progress_printer,
    recorders,
    track_given,
)
from mkalpha_mj.util.safe_io import bounded_int

__all__ = ["add_evolve"]


KIND_HELP = {
    "gp": "evolve a GP equation tree (paper §4, Table 3)",
    "nn": "evolve the hybrid neural network (paper §5)",
    "climb": "hill-climb over 16-entry tables: the ceiling the other kinds are measured against",
    "codesign": "co-evolve the sensor layout and the controller in one genome",
}
"""``evolve`` kinds, each with its own options and help."""


def add_evolve(sub: Any) -> None:
    p = sub.add_parser(
        "evolve",
        help="evolve a controller: gp, nn, climb or codesign (paper §4, §5)",
        description="Evolve a controller, checkpointing as it goes. Run 'mkalpha evolve KIND --help' "
        "for a kind's options.",
    )
    kinds = p.add_subparsers(dest="kind", metavar="KIND", parser_class=Parser)
    kinds.required = True
    for kind, text in KIND_HELP.items():
        k = kinds.add_parser(kind, help=text, description=text[0].upper() + text[1:] + ".")
        track_given(k)  # a resumed run refuses run options that differ from its saved ones
        _add_kind_options(k, kind)
        k.set_defaults(handler=_cmd_evolve)


def _add_kind_options(p: argparse.ArgumentParser, kind: str) -> None:
    """The options of ``evolve KIND``: what every kind shares, then the kind's own."""
    common(p)
    p.add_argument("--out", "-o", default=None, help=f"run directory (default logs/evolve_{kind})")
    if kind != "codesign":
        add_layout(p)
    else:  # accepted only to say why not
        for name in ("--layout", "--protocol", "--search"):
            p.add_argument(name, default=None, help=argparse.SUPPRESS)
        for name in ("--no-relational", "--no-hand"):
            p.add_argument(name, action="store_true", help=argparse.SUPPRESS)
        p.add_argument("--start", action="append", default=[], help=argparse.SUPPRESS)
    if kind in ("gp", "nn"):
        add_arena(p)
    p.add_argument(
        "--budget",
        choices=["smoke", "quick", "scale", "paper"],
        default="quick",
        help="smoke (seconds), quick (minutes, 1,000 evaluations), scale (10,000: 200 generation "
        "equivalents), paper (50,000 evaluations); default quick",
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
    add_backend(p)
    add_fidelity(p)
    if kind == "gp":
        p.add_argument(
            "--no-relational", action="store_true", help="GP without LT..NEQ (the paper's first function set)"
        )
    elif kind == "nn":
        p.add_argument("--no-relational", action="store_true", help=argparse.SUPPRESS)  # no effect on nn
    if kind in ("gp", "nn"):
        p.add_argument(
            "--protocol",
            choices=["paper", "resampled"],
            default="paper",
            help="training episodes: paper (10 fixed) or resampled (fresh every GE, best chosen on "
            "validation)",
        )
        p.add_argument(
            "--search",
            choices=["paper", "strong"],
            default="paper",
            help="paper (Table 3) or strong (ours: population 100, reseeding after 200, unique tables)",
        )
    if kind == "climb":
        p.add_argument(
            "--start",
            action="append",
            default=[],
            metavar="CONTROLLER.json",
            help="also climb from this controller's table (repeatable)",
        )
        p.add_argument("--no-hand", action="store_true", help="do not start from the hand-written rule")
        p.add_argument(
            "--no-random-starts", action="store_true", help="stop once the given starts are climbed"
        )
    if kind == "codesign":
        p.add_argument(
            "--controller", choices=["table", "gp"], default="table", help="the controller genome"
        )
        p.add_argument("--sensors", default="4", help="sensor count N or range MIN-MAX within 1..4")
    add_run_options(
        p, record_help="log fitness curves (each generation as it ends) and the best's episode for rerun"
    )


def _cmd_evolve(args: argparse.Namespace) -> int:
    if args.kind == "climb":
        return _cmd_climb(args)
    if args.kind == "codesign":
        return _cmd_codesign(args)
    return _cmd_controller(args)


def _cmd_controller(args: argparse.Namespace) -> int:
    """``evolve gp`` and ``evolve nn``."""
    from dataclasses import replace

    from mkalpha_mj.evolve.controllers.config import EvolutionConfig
    from mkalpha_mj.evolve.controllers.run import load_config, run_evolution
    from mkalpha_mj.util.overrides import apply_sets

    out = output_dir(args.resume or args.out or f"logs/evolve_{args.kind}")
    # --arena/--arena-seed are the scene's settings, as --set arena=... (applied before --config)
    arena_sets = [f"{name}={getattr(args, name)}" for name in ("arena", "arena_seed") if name in given(args)]
    if args.resume is not None:
        _check_resume(args, out)
        args.overrides = [*arena_sets, *args.overrides]
        check_resume_overrides(args, out, load_config)
    config = EvolutionConfig.preset(
        args.kind,
        args.budget,
        search=args.search,
        layout=args.layout if args.resume is not None or not layout_sets(args) else None,
        evaluations=args.evaluations,
        checkpoint_every=args.checkpoint_every,
        fidelity=args.fidelity,
        protocol=args.protocol,
    )
    if args.no_relational:
        config = replace(config, gp=replace(config.gp, relational=False))
    seed = args.seed
    if args.resume is None:  # a resumed run keeps its saved config (checked above)
        config = apply_sets(config, arena_sets)
        config, seed = overridden(args, config, seed, *layout_sets(args))
        if config.kind != args.kind:
            raise CliError(
                f"--config/--set: kind {config.kind} conflicts with the command's evolve {args.kind}"
            )
    observers = recorders(args, f"evolve {args.kind}")
    result = run_evolution(
        config,
        seed,
        out,
        resume=args.resume is not None,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=progress_printer(not args.quiet),
        observers=observers,
    )
    _print_result(result, out, f"expr: {result.controller.expr}" if result.controller.expr else None)
    return 0


def _cmd_climb(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve.climb.config import ClimbConfig
    from mkalpha_mj.evolve.climb.run import check_resume_options, load_climb, run_climb

    out = output_dir(args.resume or args.out or "logs/evolve_climb")
    options = given(args)
    foreign = sorted(options & {"protocol", "search", "no_relational", "controller", "sensors", "record"})
    if foreign:
        name = "--" + foreign[0].replace("_", "-")
        raise CliError(f"{name} is not an option of evolve climb")
    if args.resume is not None:
        values = {
            "seed": args.seed,
            "layout": args.layout,
            "budget": args.budget,
            "evaluations": args.evaluations,
            "checkpoint_every": args.checkpoint_every,
            "fidelity": args.fidelity,
            "random_starts": not args.no_random_starts,
            "start": args.start,
            "hand": not args.no_hand,
        }
        dest = {"no_random_starts": "random_starts", "no_hand": "hand"}
        chosen = {dest.get(n, n): values[dest.get(n, n)] for n in sorted(options) if dest.get(n, n) in values}
        check_resume_options(out, chosen)
        _check_same_directory(args)
    config = ClimbConfig.preset(
        args.budget,
        layout=args.layout if args.resume is not None or not layout_sets(args) else None,
        evaluations=args.evaluations,
        random_starts=not args.no_random_starts,
        checkpoint_every=args.checkpoint_every,
        fidelity=args.fidelity,
    )
    seed = args.seed
    if args.resume is not None:
        check_resume_overrides(args, out, lambda d: load_climb(d)[:2])
    else:
        config, seed = overridden(args, config, seed, *layout_sets(args))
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
        progress=progress_printer(not args.quiet),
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
    from mkalpha_mj.evolve.codesign.config import CodesignConfig, parse_sensors
    from mkalpha_mj.evolve.codesign.run import check_resume_options, load_codesign, run_codesign

    out = output_dir(args.resume or args.out or "logs/evolve_codesign")
    options = given(args)
    foreign = sorted(
        options & {"layout", "protocol", "search", "no_relational", "start", "no_hand", "record"}
    )
    if foreign:
        name = "--" + foreign[0].replace("_", "-")
        raise CliError(f"{name} is not an option of evolve codesign (it evolves the layout itself)")
    if args.resume is not None:
        check_resume_options(
            out, {k: getattr(args, k) for k in sorted(options) if k in _CODESIGN_RUN_OPTIONS}
        )
        _check_same_directory(args)
        check_resume_overrides(args, out, load_codesign)
        config = None
        seed = args.seed
    else:
        low, high = parse_sensors(args.sensors)
        # a given --sensors goes with the --set's (robot.sensors=N may allow it)
        sensors = (f"min_sensors={low}", f"max_sensors={high}") if "sensors" in given(args) else ()
        config = CodesignConfig.preset(
            args.budget,
            controller=args.controller,
            min_sensors=None if sensors else low,
            max_sensors=None if sensors else high,
            evaluations=args.evaluations,
            checkpoint_every=args.checkpoint_every,
            fidelity=args.fidelity,
        )
        config, seed = overridden(args, config, args.seed, *sensors)
    result = run_codesign(
        config or CodesignConfig(),
        seed,
        out,
        resume=args.resume is not None,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=progress_printer(not args.quiet),
    )
    _print_result(result, out, f"layout: {result.controller.layout.spec}")
    return 0


def _print_result(result: Any, out: Path, line: str | None) -> None:
    """What ``evolve gp|nn|codesign`` print on stdout: the best's fitness, ``line`` (its
    expression or layout), its table and the controller file."""
    close_printers()
    print(
        f"best fitness {result.fitness:.3f} after {result.evaluations} evaluations "
        f"(cache hit rate {result.cache_hit_rate:.0%}, {result.wall_s:.1f} s)"
    )
    if line is not None:
        print(line)
    print(f"table: {''.join(map(str, result.controller.table))}")
    print(out / "best_controller.json")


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
    from mkalpha_mj.evolve.controllers.run import check_resume_options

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
    for name in sorted(given(args)):
        key = dest.get(name, name)
        if key in values:
            chosen[key] = values[key]
    check_resume_options(out, chosen)
    _check_same_directory(args)


def _check_same_directory(args: argparse.Namespace) -> None:
    """Refuse ``--out`` beside ``--resume`` naming another directory."""
    if "out" in given(args) and Path(args.out) != Path(args.resume):
        raise CliError("--out and --resume name different directories; --resume DIR continues DIR")
