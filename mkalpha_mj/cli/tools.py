"""The tool commands: ``gp table``, ``export-c``, ``mjcf``, ``bench``."""

from __future__ import annotations

import argparse
import json
from typing import Any

from mkalpha_mj.cli.options import (
    CliError,
    Parser,
    add_arena,
    add_fidelity,
    add_layout,
    close_printers,
    common,
    given,
    output_dir,
    output_file,
    progress_printer,
    refuse_seed,
)
from mkalpha_mj.cli.scene_options import add_scene_options, resolve_scene, track_scene
from mkalpha_mj.util.safe_io import MAZE_SEED_MAX
from mkalpha_mj.world.layout import PAPER_GENOME

__all__ = ["add_bench", "add_export_c", "add_gp", "add_mjcf"]


def add_gp(sub: Any) -> None:
    p = sub.add_parser("gp", help="GP equation trees (paper §4): inspect expressions")
    gp_sub = p.add_subparsers(dest="gp_command", metavar="GP_COMMAND", parser_class=Parser)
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
    refuse_seed(t)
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


def add_export_c(sub: Any) -> None:
    p = sub.add_parser(
        "export-c",
        help="write DIR/mkalpha_controller.h: the controller as C for the ATmega328P",
        description="Export a controller (a controller file of kind gp, nn or table, or an "
        "expression) as a self-contained C99 header with uint8_t mkalpha_decide(uint8_t "
        "percepts): the 2^N-entry table (PROGMEM on AVR) and, for GP trees, the expression "
        "in int16-safe C (#define MKALPHA_USE_EXPRESSION). Put '--expr=EXPR' for an "
        "expression that starts with '-'. A controller made in a scene off the defaults (a "
        "robot of other size or sensor range) says so in the header's comment; --config and "
        "--set change that scene as for evaluate.",
    )
    track_scene(p)
    p.add_argument("--out", "-o", default="logs/export-c", help="output directory (default logs/export-c)")
    refuse_seed(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("controller", nargs="?", metavar="CONTROLLER.json", help="controller file")
    src.add_argument("--expr", metavar="EXPR", help="a GP expression, e.g. '(([0] ^ [1]) + 1)'")
    add_layout(
        p,
        default=None,
        help="sensor layout of --expr (genome, 'uniform' or 'angles:...'; "
        f"default the paper's {PAPER_GENOME})",
    )
    add_scene_options(p)
    p.set_defaults(handler=_cmd_export_c)


def _cmd_export_c(args: argparse.Namespace) -> int:
    from mkalpha_mj.controllers.files import Controller, load_controller
    from mkalpha_mj.export import controller as export_c

    out = output_dir(args.out, files=(export_c.HEADER_NAME,))
    if args.expr is not None:
        layout = PAPER_GENOME if args.layout is None else args.layout
        source = {"source": "mkalpha export-c --expr"}
        if args.config is None and not args.overrides:
            ctl = Controller.from_tree(args.expr, layout, source)
        else:  # another robot's layout: --set robot.sensors=6 ... (docs/robots.md)
            scene = resolve_scene(args, None, layout, options={})
            ctl = Controller.from_tree(args.expr, scene.sensor_layout, source, robot=scene.robot)
    else:
        if args.layout is not None:
            raise CliError("--layout goes with --expr; a controller file names its own layout")
        ctl = load_controller(args.controller)
    if ctl.scene or args.config is not None or args.overrides:
        ctl = ctl.with_scene(resolve_scene(args, ctl, ctl.layout.spec, options={}))
    path = export_c.write_header(ctl, out)
    print(path)
    return 0


def add_mjcf(sub: Any) -> None:
    p = sub.add_parser(
        "mjcf",
        help="write a standalone MJCF scene for a sensor layout",
        description="Write one self-contained MJCF file: the robot with its rangefinders at the "
        "layout's slots and the arena (--seed picks the maze), its bodies at the home placement "
        "(qpos0 is the home pose) and a 'home' keyframe. python -m mujoco.viewer --mjcf FILE.xml "
        "opens it. --robot-only writes the robot alone, to attach to other models. --controller "
        "takes the layout and scene (arena, its seed, fidelity, robot settings) from a controller "
        "file; the options, --config and --set change it.",
    )
    track_scene(p)
    common(p, seed_max=MAZE_SEED_MAX)
    add_layout(p)
    p.add_argument(
        "--controller",
        default=None,
        metavar="CONTROLLER.json",
        help="the layout and scene of this controller file (its robot, arena and fidelity)",
    )
    add_arena(p, arena_seed=False)  # --seed picks the maze
    p.add_argument(
        "--robot-only",
        action="store_true",
        help="write the robot alone, without a free joint, to attach to other models (as robot.xml)",
    )
    add_fidelity(p)
    p.add_argument("--out", "-o", required=True, help="output .xml file")
    add_scene_options(p)
    p.set_defaults(handler=_cmd_mjcf)


def _cmd_mjcf(args: argparse.Namespace) -> int:
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.mjcf import builder as mjcf
    from mkalpha_mj.world.arenas import build_arena
    from mkalpha_mj.world.config import PlanarConfig, RobotConfig
    from mkalpha_mj.world.layout import MAX_SENSORS, parse_layout

    out = output_file(args.out)
    controller = None
    if args.controller is not None:
        controller = load_controller(args.controller)
        slots = controller.robot.n_slots
        if "layout" in given(args) and parse_layout(args.layout, 8, slots).spec != controller.layout.spec:
            raise CliError(
                f"--layout {args.layout} differs from the controller's {controller.layout.spec}; "
                "a controller file names its own layout"
            )
        text = controller.layout.spec
    else:
        text = args.layout
    if controller is None and args.config is None and not args.overrides:  # any layout, as before
        robot = RobotConfig()
        layout = parse_layout(text, MAX_SENSORS, robot.n_slots)
        if layout.n_sensors > robot.sensors:
            raise CliError(
                f"layout {layout.spec!r} has {layout.n_sensors} sensors; the robot carries at most "
                f"{robot.sensors} (robot.sensors)"
            )
        planar = PlanarConfig() if args.fidelity == "planar" else None
        arena = build_arena(args.arena, args.seed)
    else:  # the layout is read for the scene's robot (docs/robots.md)
        options = {"arena": "arena", "seed": "arena_seed", "fidelity": "fidelity"}
        scene = resolve_scene(args, controller, text, options=options)
        scene.check_robot_sensors("mjcf")
        layout, planar, robot = scene.sensor_layout, scene.planar_config, scene.robot
        arena = build_arena(scene.arena, scene.arena_seed, scene.arena_config)
    if args.robot_only:
        spec = mjcf.robot_spec(layout, robot, planar=planar)
    else:
        spec = mjcf.scene_spec(layout, arena, robot, planar=planar)
    xml = spec.to_xml()
    from mkalpha_mj.util.safe_io import atomic_write_text

    atomic_write_text(out, xml)
    print(out)
    return 0


def add_bench(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="the performance benchmark (ratios measured in one run)",
        description="Measure the performance figures of README.md ('Performance') interleaved in "
        "rounds: raw and closed-loop physics steps per second, dm-control over raw, evaluations "
        "per second with one and all workers, the fitness cache's hit rate, peak memory per "
        "worker, and the sensor GA against DEAP (skipped, with a note, without deap). Prints "
        "the figures as JSON.",
    )
    common(p)
    p.add_argument("--json", dest="json_out", default=None, help="also write the figures here")
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke run)")
    p.add_argument(
        "--wheeled-profile",
        type=output_file,
        default=None,
        metavar="FILE.md",
        help="instead: where a wheeled step goes and which options cut it, written to FILE.md "
        "(mkalpha_mj.benchmarks.wheeled_profile; the committed one is logs/bench_wheeled_profile.md)",
    )
    p.set_defaults(handler=_cmd_bench)


def _cmd_bench(args: argparse.Namespace) -> int:
    from mkalpha_mj.benchmarks import bench

    if args.wheeled_profile is not None:
        from mkalpha_mj.benchmarks import wheeled_profile

        profile = wheeled_profile.parser().parse_args(["--out", str(args.wheeled_profile)])
        profile.seed = args.seed
        if args.quick:
            profile.rounds, profile.decisions = 1, 30
        print(wheeled_profile.run(profile))
        return 0

    json_out = output_file(args.json_out) if args.json_out else None
    figures = bench.run(seed=args.seed, quick=args.quick, progress=progress_printer(not args.quiet))
    close_printers()
    text = json.dumps(figures, indent=2, sort_keys=True)
    print(text)
    if json_out is not None:
        from mkalpha_mj.util.safe_io import atomic_write_text

        atomic_write_text(json_out, text + "\n")
    return 0
