"""The episode commands: ``evaluate`` (a controller's metrics), ``record`` and ``view``."""

from __future__ import annotations

import argparse
import json
from typing import Any

from mkalpha_mj.cli.options import (
    CliError,
    add_arena,
    add_backend,
    add_fidelity,
    add_live_options,
    common,
    progress_printer,
    viewer_url,
)
from mkalpha_mj.safe_io import bounded_int

__all__ = ["add_evaluate", "add_record", "add_view"]


def add_evaluate(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help="metrics of a controller file over episodes",
        description="Run a controller file for --runs episodes (episode seeds derived from --seed) "
        "in an arena and print the §4 metrics per episode and their means: area covered, "
        "collisions, critical decisions, encountered cases, fitness. --json prints one object, "
        "with every timing figure under 'timing' only; serial, process and ray backends give "
        "identical results.",
    )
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
        default="onset",
        help="what one collision is (docs/collision-rule.md): onset of bumper contact, or a "
        "forward or backward move stopped by contact (default onset)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from mkalpha_mj.config import Scene, TaskConfig
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.rollout import evaluate_report

    controller = load_controller(args.controller)
    task = TaskConfig(collision_rule=args.collision_rule)
    scene = Scene(
        controller.layout.spec,
        args.arena,
        args.arena_seed,
        task=task,
        robot=controller.robot,
        fidelity=args.fidelity,
    )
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
            f"{report['controller']['kind']} controller {args.controller} in {args.arena} "
            f"(arena seed {args.arena_seed}), {args.runs} runs x {args.steps} decisions, seed {args.seed}, "
            f"{args.fidelity} fidelity, collision rule {args.collision_rule}"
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
        "the headless viewer (needs a Vulkan driver, e.g. Debian's mesa-vulkan-drivers).",
    )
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
        help="also write a PNG of the recording at its last step",
    )
    add_live_options(p)
    p.set_defaults(handler=_cmd_record)


def _cmd_record(args: argparse.Namespace) -> int:
    from mkalpha_mj import recording, trace
    from mkalpha_mj.config import Scene
    from mkalpha_mj.controllers.files import load_controller

    out = recording.check_output(args.out, ".rrd")
    shot = recording.check_output(args.screenshot, ".png") if args.screenshot else None
    controller = load_controller(args.controller)
    show = progress_printer(not args.quiet)
    show(f"record: {args.steps} decisions in {args.arena} (arena seed {args.arena_seed})")
    scene = Scene(
        controller.layout.spec, args.arena, args.arena_seed, robot=controller.robot, fidelity=args.fidelity
    )
    tr = trace.trace_recorded_episode(controller.table, scene.with_decisions(args.steps), args.seed)
    recording.write_episode(tr, out, live=viewer_url(args, str(out)))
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


def add_view(sub: Any) -> None:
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
