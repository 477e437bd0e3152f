"""The episode commands: ``evaluate`` (a controller's metrics), ``record`` and ``view``."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from typing import Any

from mkalpha_mj.cli.options import (
    CliError,
    add_arena,
    add_backend,
    add_fidelity,
    add_live_options,
    common,
    progress_printer,
    refuse_seed,
    viewer_url,
)
from mkalpha_mj.cli.scene_options import add_scene_options, resolve_scene, track_scene
from mkalpha_mj.util.safe_io import bounded_int

__all__ = ["add_evaluate", "add_record", "add_view"]


def add_evaluate(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help="metrics of a controller file over episodes",
        description="Run a controller file for --runs episodes (episode seeds derived from --seed) "
        "in an arena and print the §4 metrics per episode and their means: area covered, "
        "collisions, critical decisions, encountered cases, fitness. --json prints one object, "
        "with every timing figure under 'timing' only; serial, process and ray backends give "
        "identical results. The scene is the one the controller file records (arena, its seed, "
        "fidelity, robot and task settings), changed by the options, --config and --set.",
    )
    track_scene(p)
    common(p)
    p.add_argument("controller", help="controller JSON file")
    add_arena(p)
    add_fidelity(p)
    p.add_argument("--runs", type=bounded_int(1, 10_000), default=10, help="episodes, 1..10000 (default 10)")
    p.add_argument(
        "--steps", type=bounded_int(1, 100_000), default=600, help="decisions per episode (default 600)"
    )
    add_backend(p)
    p.add_argument(
        "--collision-rule",
        choices=["onset", "blocked"],
        default=None,
        help="what one collision is (docs/collision-rule.md): onset of bumper contact, or a "
        "forward or backward move stopped by contact (default: the controller's scene, else onset; "
        "the same as --set task.collision_rule=RULE)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_scene_options(p)
    p.set_defaults(handler=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.evaluate.rollout import evaluate_report

    controller = load_controller(args.controller)
    scene = resolve_scene(args, controller, controller.layout.spec)
    if args.collision_rule is not None and args.collision_rule != scene.task.collision_rule:
        scene = replace(scene, task=replace(scene.task, collision_rule=args.collision_rule))
    report = evaluate_report(
        controller,
        scene.with_decisions(args.steps),
        args.runs,
        args.backend,
        seed=args.seed,
        workers=args.workers,
        address=args.address,
    )
    if args.json:
        print(json.dumps(report, sort_keys=True))
    else:
        mean = report["mean"]
        print(
            f"{report['controller']['kind']} controller {args.controller} in {scene.arena} "
            f"(arena seed {scene.arena_seed}), {args.runs} runs x {args.steps} decisions, seed {args.seed}, "
            f"{scene.fidelity} fidelity, collision rule {scene.task.collision_rule}"
        )
        from mkalpha_mj.controllers.scene import scene_block, scene_text

        off = scene_text(scene_block(scene))
        if off:  # the robot or task it ran with, when not the defaults
            print(f"  scene off the defaults: {off}")
        for key in (
            "fitness",
            "area_cells",
            "area_m2",
            "collisions",
            "critical_decisions",
            "encountered_cases",
        ):
            print(f"  {key:20s} {mean[key]:.4g}")
        for key in (
            "contact_share",
            "blocked_share",
            "forward_share",
            "backward_share",
            "forward_area_cells",
        ):
            print(f"  {key:20s} {mean[key]:.4g}")
        print(f"  behaviour            {report['behaviour']}")
        print(f"  failed episodes      {report['failed_episodes']}")
    return 0


def add_record(sub: Any) -> None:
    p = sub.add_parser(
        "record",
        help="record one episode of a controller as a rerun .rrd file",
        description="Run one episode of a controller file (episode seed derived from --seed, "
        "purpose 'record') and write it for rerun: arena, robot pose, sensor rays, "
        "trajectory, collisions and the §4 metrics on the 'step' and 'sim_time' timelines, "
        "with a default layout. --screenshot also writes a PNG of the last step, taken with "
        "the headless viewer (needs a Vulkan driver, e.g. Debian's mesa-vulkan-drivers); --figure "
        "writes a figure of the episode without any viewer: arena, path and collisions. The "
        "scene is the controller file's, changed by the options, --config and --set.",
    )
    track_scene(p)
    common(p)
    p.add_argument("controller", metavar="CONTROLLER.json", help="controller file")
    add_arena(p)
    p.add_argument(
        "--steps", type=bounded_int(1, 20_000), default=600, help="decisions, 1..20000 (default 600)"
    )
    add_fidelity(p)
    p.add_argument("--out", "-o", required=True, metavar="FILE.rrd", help="output .rrd file")
    p.add_argument(
        "--screenshot",
        metavar="FILE.png",
        default=None,
        help="also write a PNG of the recording at its last step (the headless rerun viewer)",
    )
    p.add_argument(
        "--figure",
        metavar="FILE.png",
        default=None,
        help="also write a figure of the episode (matplotlib, no viewer): arena, path, collisions",
    )
    add_live_options(p)
    add_scene_options(p)
    p.set_defaults(handler=_cmd_record)


def _cmd_record(args: argparse.Namespace) -> int:
    from mkalpha_mj import recording
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.sim import trace

    out = recording.check_output(args.out, ".rrd")
    shot = recording.check_output(args.screenshot, ".png") if args.screenshot else None
    figure = recording.check_output(args.figure, ".png") if args.figure else None
    controller = load_controller(args.controller)
    scene = resolve_scene(args, controller, controller.layout.spec)
    show = progress_printer(not args.quiet)
    show(f"record: {args.steps} decisions in {scene.arena} (arena seed {scene.arena_seed})")
    tr = trace.trace_recorded_episode(controller.table, scene.with_decisions(args.steps), args.seed)
    recording.write_episode(tr, out, live=viewer_url(args, str(out)))
    m = tr.metrics
    show(f"record: area {m.area_cells} cells, {m.collisions} collisions, fitness {m.fitness:g}")
    print(out)
    if figure is not None:
        from mkalpha_mj.sim.episode_figure import write_episode_figure

        print(write_episode_figure(tr, figure))
    if shot is not None:
        show("record: screenshot with the headless rerun viewer")
        result = recording.screenshot(out, shot)
        if result.view_errors:
            raise CliError(f"the viewer reported errors: {'; '.join(result.view_errors)}")
        show(f"record: screenshot in {result.seconds:.1f} s")
        print(result.path)
    return 0


def add_view(sub: Any) -> None:
    p = sub.add_parser(
        "view",
        help="open a rerun recording in the rerun viewer",
        description="Check the .rrd file (rerun rrd verify), then open it in the rerun viewer; "
        "its servers bind 127.0.0.1 only. --web serves the web viewer on "
        "http://127.0.0.1:9090 instead of opening a window.",
    )
    p.add_argument("recording", metavar="FILE.rrd", help="the recording")
    refuse_seed(p)
    p.add_argument("--web", action="store_true", help="serve the web viewer on 127.0.0.1")
    p.set_defaults(handler=_cmd_view)


def _cmd_view(args: argparse.Namespace) -> int:
    from mkalpha_mj import recording

    return recording.view(args.recording, web=args.web)
