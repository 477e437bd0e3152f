"""``make demo``: the whole pipeline of the paper at a small budget, from a fresh clone (docs/decisions.md
D14).

Stages, each through the library (the GP stage through the ``mkalpha evolve``
command itself, in-process, because its ``--record`` is what is being shown):

1. **Sensor GA** (§3, Table 1): :func:`mkalpha_mj.evolve.sensors.ga.run_ga` at the
   GA budget of the same name; the layout handed on is the ``fixed_count``
   variant's best (formula (1) with the count held at the robot's 4 sensors: the
   literal formula divides by the count and always picks one sensor), or the
   paper's genome with ``--layout paper``.
2. **GP run** (§4, Table 3) for that layout: ``mkalpha evolve gp --budget B
   --layout G --record DIR/evolution.rrd`` (:func:`run_evolution`).
3. **Arenas it never saw** (§7): the best controller through
   :func:`mkalpha_mj.evaluate.rollout.evaluate_report` (what ``mkalpha evaluate --json``
   prints) in another maze, the box and the complex arena, beside the training
   maze with fresh episode seeds: ``unseen_arenas.csv`` and ``demo.png``.
4. **Recording** of its episode in the complex arena (``episode.rrd``) and a
   headless screenshot (``episode.png``); without a Vulkan driver the screenshot
   is skipped with one line.
5. **C export** (``firmware/mkalpha_controller.h``) and, when avr-gcc is present,
   both firmwares built with it (``make -C firmware CONTROLLER_H=... BUILD=...``),
   printing flash and SRAM.
6. **Report**: ``studies/report.py`` writes ``DIR/REPORT.md``: the committed logs' report with
   this demo's section (never ``logs/REPORT.md``).

Budgets: ``quick`` (GA quick, GP quick = 1000 evaluations of 10 x 600
decisions, evaluations and recording of 600 decisions: a few minutes on 2
cores) and ``smoke`` (seconds, for the tests). Re-running replaces ``DIR/ga``,
``DIR/gp`` and ``DIR/firmware``. One progress line per stage, with its wall
time, on stdout; ``DIR/demo_summary.md`` collects the results (it and ``demo.png``:
:mod:`studies.demo_summary`). ``DIR`` is
``logs/demo/`` by default (``logs/demo/budget_smoke/`` at smoke), which git ignores:
the demo writes nothing under version control (docs/studies.md).

Run: ``python studies/demo.py`` (``make demo``).
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

os.environ.setdefault("MUJOCO_GL", "egl")

from studies.demo_summary import figure, write_summary

REPO = Path(__file__).resolve().parents[1]
DEMO_BUDGETS: dict[str, dict[str, Any]] = {
    "quick": {"ga": "quick", "gp": "quick", "runs": 10, "steps": 600},
    "smoke": {"ga": "smoke", "gp": "smoke", "runs": 2, "steps": 60},
}
ARENAS: tuple[tuple[str, int, str], ...] = (
    ("maze", 0, "training maze, fresh episode seeds"),
    ("maze", 1, "unseen: another maze"),
    ("box", 0, "unseen: box 60 x 80 cm"),
    ("complex", 0, "unseen: complex 140 x 180 cm"),
)
"""(arena, arena seed, what it is) for stage 3; the GP trains in maze 0."""
RECORD_ARENA = ("complex", 0)
VULKAN_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d", "/usr/local/share/vulkan/icd.d")
STAGES = 6


@dataclass
class Demo:
    """What the stages found, for the progress lines and ``demo_summary.md``."""

    out: Path
    seed: int
    budget: str
    stages: list[tuple[str, float, str]] = field(default_factory=list)
    notes: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Decisions per episode at the demo's budget (the GP run's section of ``demo_summary.md``)."""
        return int(DEMO_BUDGETS[self.budget]["steps"])

    def stage(self, name: str, fn: Callable[[], str]) -> None:
        """Run one stage, print its line (number, name, wall time, result) and keep it."""
        t0 = time.perf_counter()
        line = fn()
        seconds = time.perf_counter() - t0
        self.stages.append((name, seconds, line))
        print(f"demo [{len(self.stages)}/{STAGES}] {name:<22s} {seconds:7.1f} s  {line}", flush=True)


# ---------------------------------------------------------------------- stages
def vulkan_driver() -> bool:
    """Whether a Vulkan driver is installed for the headless viewer (an ICD file, or ``VK_ICD_FILENAMES``)."""
    return bool(os.environ.get("VK_ICD_FILENAMES")) or any(
        Path(d).is_dir() and any(Path(d).glob("*.json")) for d in VULKAN_ICD_DIRS
    )


def stage_layout(demo: Demo, layout_choice: str) -> str:
    """Stage 1: the sensor GA; hand on the fixed-count best (or the paper's genome)."""
    from mkalpha_mj.evolve.sensors.ga import SensorGAConfig, run_ga
    from mkalpha_mj.world.layout import PAPER_GENOME, parse_layout

    budget = DEMO_BUDGETS[demo.budget]["ga"]
    result = run_ga(SensorGAConfig.preset(budget), demo.seed, _fresh(demo.out / "ga"))
    v = result.by_variant("fixed_count")
    lit = result.by_variant("literal")
    if layout_choice == "paper":
        genome = PAPER_GENOME
        why = "the paper's genome (--layout paper), not the GA's"
    else:
        genome = v.genome
        why = (
            "the GA's fixed_count best: formula (1) with the count held at the robot's 4 sensors "
            f"(the literal formula divides by the count and picks {lit.layout.n_sensors} sensor: "
            f"`{lit.genome}`)"
        )
    layout = parse_layout(genome)
    demo.notes["layout"] = {
        "genome": genome,
        "angles": ", ".join(f"{a:g}" for a in layout.angles_deg),
        "why": why,
        "ga_budget": budget,
        "ga_best": v.genome,
        "ga_fitness": v.fitness,
        "optimum": v.optimum.fitness,
        "reached": v.reached_optimum,
        "paper_optimal": v.paper_optimal,
        "variants": [(r.variant, r.genome, r.fitness, r.optimum.fitness) for r in result.variants],
    }
    same = "= the paper's" if genome == PAPER_GENOME else f"paper's {PAPER_GENOME}"
    return f"layout {genome} ({demo.notes['layout']['angles']} deg; {same}); fixed_count best {v.genome}"


def stage_gp(demo: Demo, backend: str, workers: int | None) -> str:
    """Stage 2: ``mkalpha evolve gp`` for the layout, recording the evolution."""
    from mkalpha_mj import cli
    from mkalpha_mj.controllers.files import load_controller
    from mkalpha_mj.evolve.controllers.run import load_config, read_history

    genome = demo.notes["layout"]["genome"]
    run_dir = _fresh(demo.out / "gp", create=False)
    argv = [  # not --quiet: its progress lines keep the stage from a silent stretch (stderr)
        "evolve",
        "gp",
        "--budget",
        DEMO_BUDGETS[demo.budget]["gp"],
        "--layout",
        genome,
        "--seed",
        str(demo.seed),
        "--out",
        str(run_dir),
        "--record",
        str(demo.out / "evolution.rrd"),
        "--backend",
        backend,
    ]
    if workers is not None:
        argv += ["--workers", str(workers)]
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        status = cli.main(argv)
    if status != 0:
        raise RuntimeError(f"mkalpha {' '.join(argv)} exited with status {status}")
    controller = load_controller(run_dir / "best_controller.json")
    history = read_history(run_dir / "history.csv")
    config, _ = load_config(run_dir)
    last = history[-1]
    demo.notes["gp"] = {
        "command": "mkalpha " + " ".join(argv),
        "controller": controller,
        "history": history,
        "task": config.scene.task,
        "fitness": float(last["best_fitness"]),
        "evaluations": int(last["evaluations"]),
        "area": float(last["best_area_covered"]),
        "collisions": float(last["best_collisions"]),
        "printed": printed.getvalue().strip().splitlines(),
    }
    return (
        f"best fitness {float(last['best_fitness']):.1f} after {int(last['evaluations'])} evaluations; "
        f"table {''.join(map(str, controller.table))}"
    )


def stage_unseen(demo: Demo, backend: str, workers: int | None) -> str:
    """Stage 3: the best controller in arenas it never saw (``unseen_arenas.csv``)."""
    from mkalpha_mj.evaluate.rollout import evaluate_report
    from mkalpha_mj.world.config import Scene

    controller = demo.notes["gp"]["controller"]
    runs, steps = DEMO_BUDGETS[demo.budget]["runs"], DEMO_BUDGETS[demo.budget]["steps"]
    rows: list[dict[str, Any]] = []
    means: list[dict[str, Any]] = []
    for arena, arena_seed, what in ARENAS:
        scene = Scene(controller.layout.spec, arena, arena_seed).with_decisions(steps)
        report = evaluate_report(controller, scene, runs, backend, seed=demo.seed, workers=workers)
        for r in report["runs"]:
            rows.append({"arena": arena, "arena_seed": arena_seed, **r})
        means.append({"arena": arena, "arena_seed": arena_seed, "what": what, **report["mean"]})
    columns = ["arena", "arena_seed", *[k for k in rows[0] if k not in ("arena", "arena_seed")]]
    with (demo.out / "unseen_arenas.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, columns, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    demo.notes["unseen"] = {"means": means, "runs": runs, "steps": steps}
    figure(demo)
    return "; ".join(
        f"{m['arena']} {m['arena_seed']}: {m['area_cells']:.0f} cells, {m['collisions']:.1f} coll."
        for m in means
    )


def stage_record(demo: Demo) -> str:
    """Stage 4: ``episode.rrd`` in the complex arena and its headless screenshot."""
    from mkalpha_mj import recording
    from mkalpha_mj.sim import trace
    from mkalpha_mj.world.config import Scene

    controller = demo.notes["gp"]["controller"]
    arena, arena_seed = RECORD_ARENA
    steps = DEMO_BUDGETS[demo.budget]["steps"]
    scene = Scene(controller.layout.spec, arena, arena_seed).with_decisions(steps)
    tr = trace.trace_recorded_episode(controller.table, scene, demo.seed)
    rrd = recording.write_episode(tr, demo.out / "episode.rrd")
    m = tr.metrics
    note = {
        "arena": f"{arena} {arena_seed}",
        "steps": steps,
        "area": m.area_cells,
        "collisions": m.collisions,
    }
    png = demo.out / "episode.png"
    png.unlink(missing_ok=True)
    if not vulkan_driver():
        note["screenshot"] = "skipped: no Vulkan driver (Debian: apt install mesa-vulkan-drivers)"
    else:
        try:
            shot = recording.screenshot(rrd, png)
        except (OSError, ValueError) as exc:
            note["screenshot"] = f"skipped: {str(exc).splitlines()[0]}"
        else:
            errors = "; ".join(shot.view_errors)
            note["screenshot"] = f"episode.png in {shot.seconds:.1f} s" + (
                f" (view errors: {errors})" if errors else ""
            )
    demo.notes["record"] = note
    return (
        f"episode.rrd ({rrd.stat().st_size / 1e6:.1f} MB, {arena}: {m.area_cells} cells, "
        f"{m.collisions} collisions); screenshot {note['screenshot']}"
    )


def stage_firmware(demo: Demo) -> str:
    """Stage 5: the C header and, with avr-gcc, both firmwares built with it."""
    from mkalpha_mj.export import controller as export_c

    fw = _fresh(demo.out / "firmware")
    header = export_c.export_c(demo.notes["gp"]["controller"], fw)
    note: dict[str, Any] = {"header": header.relative_to(demo.out).as_posix(), "sizes": []}
    demo.notes["firmware"] = note
    if shutil.which("avr-gcc") is None:
        note["build"] = (
            "skipped: avr-gcc is not installed (Debian: apt install gcc-avr binutils-avr avr-libc)"
        )
        return f"{note['header']}; build {note['build']}"
    cmd = [
        "make",
        "--no-print-directory",
        "-C",
        str(REPO / "firmware"),
        f"CONTROLLER_H={header.resolve()}",
        f"BUILD={(fw / 'build').resolve()}",
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        lines = [ln for ln in (res.stderr + res.stdout).splitlines() if ln.strip()]
        raise RuntimeError(f"firmware build failed: {(lines or ['no output'])[-1]}")
    for ln in res.stdout.splitlines():
        if ln.startswith("SIZE "):
            _, elf, flash, sram = ln.split()
            note["sizes"].append((Path(elf).name, flash.removeprefix("flash="), sram.removeprefix("sram=")))
    note["build"] = "make -C firmware CONTROLLER_H=<header> BUILD=<DIR>/firmware/build"
    sizes = "; ".join(f"{elf} flash {f} B, SRAM {s} B" for elf, f, s in note["sizes"])
    return f"{note['header']}; {sizes}"


def stage_report(demo: Demo, logs: Path, report_path: Path) -> str:
    """Stage 6: the study report of the committed logs with this demo's section, in the demo's
    folder (its line count is the file's, counted now)."""
    from studies import report

    path = report.write_report(logs, report_path, demo_dir=demo.out)
    return f"{path} ({len(path.read_text(encoding='utf-8').splitlines())} lines)"


# --------------------------------------------------------------------- outputs
def _fresh(path: Path, create: bool = True) -> Path:
    """A demo sub-directory emptied of an earlier demo's files."""
    if path.exists():
        shutil.rmtree(path)
    if create:
        path.mkdir(parents=True)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; 0 on success, 1 if a stage failed (its error in one line)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    from studies.common.committed import is_tracked
    from studies.common.contract import SEED, add_backend, add_out, claim_folder, study_arguments

    ap = study_arguments("demo.py", __doc__)
    add_out(ap, DEMO_OUT, DEMO_BUDGET)
    ap.add_argument("--seed", type=SEED, default=0, help="root seed")
    ap.add_argument(
        "--budget", choices=sorted(DEMO_BUDGETS), default=DEMO_BUDGET, help="quick (minutes) or smoke"
    )
    ap.add_argument(
        "--layout", choices=["ga", "paper"], default="ga", help="GA fixed_count best or the paper's"
    )
    ap.add_argument("--logs", type=Path, default=Path("logs"), help="logs the report reads (default logs)")
    ap.add_argument("--report", type=Path, default=None, help="report file (default OUT/REPORT.md)")
    add_backend(ap)
    args = ap.parse_args(args_list)
    from studies.common.options import study_out

    args.out = study_out(DEMO_OUT, DEMO_BUDGET, args.budget, args.out)
    args.report = args.report or args.out / "REPORT.md"
    if is_tracked(args.report):  # the demo writes nothing under version control
        ap.error(f"--report {args.report} is a committed file; the demo writes its own report")
    claim_folder(args.out, "demo")
    demo = Demo(args.out, args.seed, args.budget)
    try:
        demo.stage("sensor GA", lambda: stage_layout(demo, args.layout))
        demo.stage("GP run", lambda: stage_gp(demo, args.backend, args.workers))
        demo.stage("unseen arenas", lambda: stage_unseen(demo, args.backend, args.workers))
        demo.stage("recording", lambda: stage_record(demo))
        demo.stage("C export + firmware", lambda: stage_firmware(demo))
        write_summary(demo, args_list)
        demo.stage("REPORT.md", lambda: stage_report(demo, args.logs, args.report))
    except (RuntimeError, ValueError, OSError) as exc:
        write_summary(demo, args_list)
        print(f"demo: stage {len(demo.stages) + 1} failed: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 1
    path = write_summary(demo, args_list)
    print(f"demo: {sum(s for _, s, _ in demo.stages):.0f} s in all; {path}")
    return 0


DEMO_BUDGET = "quick"
"""The demo's own budget (``make demo``); its outputs are never committed."""
DEMO_OUT = Path("logs/demo")
"""The demo's folder at budget ``quick`` (ignored by git); other budgets: ``logs/demo/budget_<b>``."""


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("demo", main))
