"""The run commands besides ``evolve``: ``ga`` (the sensor GA) and ``online`` (on-line evolution)."""

from __future__ import annotations

import argparse
from typing import Any

from mkalpha_mj.cli.options import (
    add_arena,
    add_layout,
    add_run_options,
    close_printers,
    common,
    layout_sets,
    output_dir,
    overridden,
    progress_printer,
    recorders,
    track_given,
)
from mkalpha_mj.util.safe_io import bounded_int

GA_FILES = (
    "config.json",
    "history.csv",
    "best_layout.json",
    "summary.md",
    "convergence.png",
    "layouts_polar.png",
)
"""What ``mkalpha ga`` writes in its folder (checked at their final paths before the work)."""
ONLINE_FILES = (
    "config.json",
    "best_controller.json",
    "collisions_per_minute.csv",
    "population.json",
    "result.json",
)
"""What ``mkalpha online`` writes in its folder."""

__all__ = ["add_ga", "add_online"]


def add_ga(sub: Any) -> None:
    from mkalpha_mj.evolve.sensors.fitness import VARIANTS

    p = sub.add_parser(
        "ga",
        help="run the sensor-placement GA (paper §3, Table 1) for each fitness variant",
        description="Evolve the sensor layout with the steady-state GA of Table 1, once per "
        "fitness variant, compare each best with the exact optimum by enumeration, and write "
        "config.json, history.csv, best_layout.json, summary.md and figures under --out.",
    )
    track_given(p)  # a config.json's seed applies unless --seed is given
    common(p, out="logs/ga")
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
        "--max-sensors",
        type=bounded_int(1, 8),
        default=None,
        help="sensors available, 1..8 (default 4; the same as --set robot.sensors=N)",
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
    add_run_options(
        p,
        record_help="log each variant's best and mean fitness curves for rerun (a layout GA has no episode)",
    )
    p.set_defaults(handler=_cmd_ga)


def _cmd_ga(args: argparse.Namespace) -> int:
    from mkalpha_mj.evolve.sensors import config as sensors_config
    from mkalpha_mj.evolve.sensors import ga as sensors_ga

    config = sensors_config.SensorGAConfig.preset(
        args.budget,
        region_weights=sensors_config.parse_region_weights(args.weights) if args.weights else None,
        max_sensors=args.max_sensors,
        population_size=args.population,
        evaluations=args.evaluations,
        variants=tuple(args.variant) if args.variant else None,
    )
    config, seed = overridden(args, config, args.seed)
    out = output_dir(args.out, files=GA_FILES)
    observers = recorders(args, "sensor GA")
    result = sensors_ga.run_ga(
        config, seed, out, progress=progress_printer(not args.quiet), observers=observers
    )
    close_printers()
    for v in result.variants:
        print(f"{v.variant}: {v.genome} fitness {v.fitness:.4f} (exact optimum {v.optimum.fitness:.4f})")
    print(out)
    return 0


def add_online(sub: Any) -> None:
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
    track_given(p)  # a config.json's seed applies unless --seed is given
    common(p, out="logs/online")
    add_arena(p, default="complex")
    p.add_argument(
        "--minutes", type=bounded_int(1, 10_000), default=60, help="simulated minutes, 1..10000 (default 60)"
    )
    p.add_argument(
        "--population", type=bounded_int(2, 10_000), default=30, help="GP individuals, 4..10000 (default 30)"
    )
    p.add_argument(
        "--slice", type=bounded_int(1, 10_000), default=5, help="decisions per time slice (default 5)"
    )
    add_layout(p)
    add_run_options(
        p, record_help="log the per-minute curves and, at the end, an episode of the final best for rerun"
    )
    p.set_defaults(handler=_cmd_online)


def _cmd_online(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from mkalpha_mj.evolve.online.config import OnlineConfig
    from mkalpha_mj.evolve.online.evolution import run_online

    default = OnlineConfig()
    config = OnlineConfig(
        minutes=args.minutes,
        population=args.population,
        slice_decisions=args.slice,
        scene=replace(
            default.scene,
            arena=args.arena,
            arena_seed=args.arena_seed,
            layout=default.scene.layout if layout_sets(args) else args.layout,
        ),
    )
    config, seed = overridden(args, config, args.seed, *layout_sets(args))
    out = output_dir(args.out, files=ONLINE_FILES)
    observers = recorders(args, "on-line evolution")
    result = run_online(config, seed, out, progress=progress_printer(not args.quiet), observers=observers)
    close_printers()
    rate = result.minutes["collisions"]
    window = min(10, len(rate))  # the last ten minutes, or the whole life when shorter
    print(
        f"{result.metrics.decisions} decisions ({config.minutes} min), {result.metrics.collisions} "
        f"collisions, last {window} min {rate.tail(window).mean():.2f}/min, {result.tournaments} tournaments"
        f"{' (physics failed early)' if result.failed else ''}, {result.wall_s:.1f} s"
    )
    if result.controller is not None:
        print(f"best: {result.controller.expr}")
    print(out)
    return 0
