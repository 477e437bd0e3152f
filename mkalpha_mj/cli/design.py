"""``mkalpha design``: the best layout of a robot and its controller (docs/ceiling-and-design.md)."""

from __future__ import annotations

import argparse
from typing import Any

from mkalpha_mj.cli.options import (
    WORKERS,
    CliError,
    add_backend,
    check_resume_overrides,
    close_printers,
    common,
    given,
    output_dir,
    overridden,
    progress_printer,
    track_given,
)

__all__ = ["add_design"]


def _minutes(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--minutes must be a number, got {text[:40]!r}") from None
    if not (value > 0 and value < 1e7):
        raise argparse.ArgumentTypeError(f"--minutes must be a positive number of minutes, got {text[:40]!r}")
    return value


def add_design(sub: Any) -> None:
    p = sub.add_parser(
        "design",
        help="the best sensor layout of a robot and its controller (successive halving of ceiling searches)",
    )
    track_given(p)
    common(p)
    p.add_argument("--out", "-o", default=None, help="run directory (default logs/design)")
    p.add_argument(
        "--budget",
        choices=["smoke", "quick", "study"],
        default="quick",
        help="smoke (seconds at 1-2 sensors), quick (minutes), study (the co-design study's)",
    )
    p.add_argument(
        "--minutes",
        type=_minutes,
        default=None,
        help="scale the budget's evaluations to this many minutes at the config's fixed "
        "decisions_per_second (recorded, so reruns and resumes do the same work)",
    )
    p.add_argument(
        "--sensors", type=int, default=None, help="sensors per layout (default: the scene layout's)"
    )
    p.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="CONTROLLER.json",
        help="also start the searches of this controller's layout from its table (repeatable; a directory: "
        "every best_controller.json under it)",
    )
    p.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR")
    add_backend(p)
    p.add_argument(
        "--layout-workers",
        type=WORKERS,
        default=1,
        help="processes that run the rounds' layout searches side by side, each on a serial "
        "evaluator (default 1: one by one on --backend; the finalists always run on --backend); "
        "results do not depend on it",
    )
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE",
        help="the run's settings from a TOML or JSON file (a partial tree of its config, "
        "or a run's config.json)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting by its dotted key, e.g. robot.diameter_m=0.12 or "
        "halving.final=2 (repeatable)",
    )
    p.set_defaults(handler=_cmd_design)


def _cmd_design(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve.design.config import DesignConfig
    from mkalpha_mj.evolve.design.run import load_design, run_design

    out = output_dir(args.resume or args.out or "logs/design")
    seed = args.seed
    if args.resume is not None:
        foreign = sorted(given(args) & {"budget", "minutes", "sensors", "start", "seed"})
        if foreign:
            name = "--" + foreign[0].replace("_", "-")
            raise CliError(f"{name} cannot be given with --resume (the saved run's settings are used)")
        if "out" in given(args) and out != output_dir(args.out):
            raise CliError("--out and --resume name different directories; --resume DIR continues DIR")
        check_resume_overrides(args, out, load_design)
        config = DesignConfig()
    else:
        if args.sensors is not None and args.sensors < 1:
            raise CliError(f"--sensors must be at least 1, got {args.sensors}")
        config = DesignConfig.preset(args.budget, sensors=args.sensors)
        config, seed = overridden(args, config, seed)
        if args.minutes is not None:
            from dataclasses import replace

            config = replace(config, minutes=args.minutes)
    result = run_design(
        config,
        seed,
        out,
        start_files=args.start,
        resume=args.resume is not None,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=progress_printer(not args.quiet),
        layout_workers=args.layout_workers,
    )
    close_printers()
    print(f"best layout {result.layout}, validation score {result.score:.3f}")
    print(f"table: {''.join(map(str, result.table))}")
    print(out / "best_controller.json")
    return 0
