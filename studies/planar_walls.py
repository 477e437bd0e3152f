"""Why planar-evolved controllers lose fitness in the wheeled model: walls (docs/decisions.md D12.7; paper
§2, §4).

The planar fidelity (``logs/fidelity/``) ranks random, reference and committed
controllers as the wheeled model does (maze fitness Spearman 0.91), yet the
bests that the conclusive study evolved in it lose, on the same 100 unseen
episodes, 44 fitness (paper layout) and 54 (NN) in the wheeled model, and the
layout verdict does not survive the re-score (``logs/conclusive/summary.md``).
Those bests spend about 70% of their decisions in bumper contact: they follow
walls by pushing into them. This study measures where the two fidelities part
there, in three parts:

1. **The wall-slide primitive** (:func:`mkalpha_mj.mjcf.planar_calibration.wall_slide`):
   12 forward steps into a wall at 10-75 degrees from its normal, wheeled
   against planar at a grid of ``PlanarConfig.lateral_damping`` values (the
   wheels' sideways grip, absent from the default planar chassis). The damping
   whose slide along the wall is nearest to wheeled (least squares over the
   angles) is chosen from this primitive alone, never from part 2.
2. **Evolved controllers**: every best found under ``--runs`` (planar-evolved),
   on the same unseen episodes in the wheeled model, in the default planar
   model and in the planar model with the chosen damping: the rank correlation
   and the per-arm bias, and the layout difference (paper minus uniform,
   paired by seed) in each.
3. **Motion in contact**: for the same bests, the mean forward and sideways
   displacement and heading change of a decision, split by command and by
   whether the bumper was in contact when it began, per fidelity.

Output ``logs/planar_walls/``: ``wall_slide.csv``, ``evolved.csv``,
``contact_motion.csv``, ``walls.png``, ``summary.md``, ``config.json``.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.cli.options import WORKERS
from mkalpha_mj.controllers.files import Controller, load_controller
from mkalpha_mj.evaluate.motion_scores import score_motion
from mkalpha_mj.evaluate.unseen import unseen_episodes, unseen_seeds
from mkalpha_mj.mjcf.planar_calibration import WALL_ANGLES_DEG, wall_slide
from mkalpha_mj.sim.episode import COMMANDS
from mkalpha_mj.world.config import PlanarConfig, Scene
from studies.common.contract import SEED, add_out, claim_folder, study_arguments
from studies.common.options import add_figure_format, study_out
from studies.common.output import collision_rule_of, finish_study, md_table, save_figure, say
from studies.registry import SPECS

OUT = Path("logs/planar_walls")
RUNS = Path("logs/conclusive/runs")
RUN_BUDGETS = ("scale",)
"""The evolution budgets whose bests are scored (the conclusive study's ``scale`` runs)."""
DAMPINGS: tuple[float, ...] = (0.0, 25.0, 50.0, 100.0, 150.0, 200.0, 300.0)
"""Lateral damping grid (N s/m) of the wall-slide primitive; 0 is the default planar chassis."""
SIZES: dict[str, dict[str, Any]] = {
    "smoke": {"episodes": 3, "motion_episodes": 2, "angles": (10.0, 45.0), "dampings": (0.0, 150.0)},
    "scale": {"episodes": 100, "motion_episodes": 10, "angles": WALL_ANGLES_DEG, "dampings": DAMPINGS},
}
COMMITTED = SPECS["planar_walls"].committed_budget
LAYOUT_ARMS = ("gp_paper_ga", "gp_uniform")
"""The layout claim's arms (paper layout minus uniform, paired by seed)."""


def slide_table(angles: Sequence[float], dampings: Sequence[float]) -> pd.DataFrame:
    """Part 1: the wall-slide primitive, wheeled and planar at each lateral damping."""
    rows = []
    variants: list[tuple[str, float, Scene]] = [("wheeled", math.nan, Scene())]
    variants += [
        ("planar", d, Scene(fidelity="planar", planar=PlanarConfig(lateral_damping=d))) for d in dampings
    ]
    for fidelity, damping, scene in variants:
        for a in angles:
            w = wall_slide(scene, a)
            rows.append({"fidelity": fidelity, "lateral_damping": damping, "angle_deg": a, **asdict(w)})
    return pd.DataFrame(rows)


def calibrate(slides: pd.DataFrame) -> tuple[float, pd.DataFrame]:
    """The damping whose slide along the wall is nearest the wheeled one (RMS over angles), and the
    RMS errors of slide and heading change for every damping."""
    ref = slides[slides["fidelity"] == "wheeled"].set_index("angle_deg")
    rows = []
    for d, g in slides[slides["fidelity"] == "planar"].groupby("lateral_damping"):
        g = g.set_index("angle_deg")
        rows.append(
            {
                "lateral_damping": d,
                "slide_rms_mm": float(np.sqrt(((g["slide_mm"] - ref["slide_mm"]) ** 2).mean())),
                "yaw_rms_deg": float(np.sqrt(((g["yaw_deg"] - ref["yaw_deg"]) ** 2).mean())),
            }
        )
    err = pd.DataFrame(rows)
    return float(err.loc[err["slide_rms_mm"].idxmin(), "lateral_damping"]), err


def find_bests(runs: Path, budgets: Sequence[str] = RUN_BUDGETS) -> list[tuple[dict[str, Any], Controller]]:
    """Every ``<budget>/<arm>/seed_<s>/best_controller.json`` under ``runs`` at one of ``budgets`` (the
    evolution budgets: the ceiling climbs' ``climb_*`` folders beside them are not evolved bests), with
    its labels."""
    out = []
    paths = [p for b in budgets for p in sorted((runs / b).glob("*/seed_*/best_controller.json"))]
    for path in paths:
        seed_dir = path.parent
        labels = {
            "budget": seed_dir.parent.parent.name,
            "arm": seed_dir.parent.name,
            "seed": int(seed_dir.name[5:]),
        }
        out.append((labels, load_controller(path)))
    if not out:
        raise SystemExit(
            f"planar_walls: error: no <budget>/<arm>/seed_<s>/best_controller.json under {runs} at "
            f"budget {', '.join(budgets)}"
        )
    return out


def variants(damping: float) -> list[tuple[str, str, PlanarConfig | None]]:
    """(label, fidelity, planar settings) of the models the bests are scored in."""
    out: list[tuple[str, str, PlanarConfig | None]] = [
        ("wheeled", "wheeled", None),
        ("planar", "planar", PlanarConfig()),
    ]
    if damping > 0:
        out.append((f"planar_grip{damping:g}", "planar", PlanarConfig(lateral_damping=damping)))
    return out


def _scene(c: Controller, fidelity: str, planar: PlanarConfig | None) -> Scene:
    scene = Scene(layout=c.layout.spec, fidelity=fidelity)
    return replace(scene, planar=planar) if planar is not None else scene


def evolved_table(
    bests: Sequence[tuple[dict[str, Any], Controller]],
    models: Sequence[tuple[str, str, PlanarConfig | None]],
    episodes: int,
    seed: int,
    workers: int,
) -> pd.DataFrame:
    """Part 2: each best's mean metrics on ``episodes`` unseen episodes in each model (one row per best)."""
    jobs = [(_scene(c, fid, p), c.table) for _, c in bests for _, fid, p in models]
    scores = score_motion(jobs, episodes, seed, workers=workers)
    cols = ["fitness", "area_cells", "collisions", "contact_share", "path_m"]
    means = scores.groupby("job")[cols].mean()
    rows = []
    for i, (labels, _) in enumerate(bests):
        row = dict(labels)
        for j, (name, _, _) in enumerate(models):
            for col in cols:
                row[f"{name}_{col}"] = float(means.loc[i * len(models) + j, col])
        rows.append(row)
    return pd.DataFrame(rows)


def contact_motion(
    bests: Sequence[tuple[dict[str, Any], Controller]],
    models: Sequence[tuple[str, str, PlanarConfig | None]],
    episodes: int,
    seed: int,
) -> pd.DataFrame:
    """Part 3: a decision's mean |forward|, |sideways| displacement (mm) and |heading change| (deg),
    by arm, model, command and whether the bumper was in contact as the decision began."""
    seeds = unseen_seeds(seed, episodes)
    acc: dict[tuple[str, str, int, bool], list[float]] = {}
    for labels, c in bests:
        for name, fid, p in models:
            for m in unseen_episodes(_scene(c, fid, p), c.table, seeds):
                tr = m.trajectory
                dxy = np.diff(tr[:, :2], axis=0)
                h = tr[:-1, 2]
                fwd = np.abs(dxy[:, 0] * np.cos(h) + dxy[:, 1] * np.sin(h))
                lat = np.abs(-dxy[:, 0] * np.sin(h) + dxy[:, 1] * np.cos(h))
                yaw = np.abs(np.diff(np.unwrap(tr[:, 2])))
                began = np.concatenate([[False], m.in_contact[:-1]])
                for cmd in range(len(COMMANDS)):
                    for ct in (False, True):
                        sel = (m.commands == cmd) & (began == ct)
                        e = acc.setdefault((labels["arm"], name, cmd, ct), [0.0, 0.0, 0.0, 0.0])
                        e[0] += float(sel.sum())
                        e[1] += float(fwd[sel].sum())
                        e[2] += float(lat[sel].sum())
                        e[3] += float(yaw[sel].sum())
    rows = []
    for (arm, name, cmd, ct), (n, f, sd, y) in sorted(acc.items()):
        if n:
            rows.append(
                {
                    "arm": arm,
                    "model": name,
                    "command": COMMANDS[cmd],
                    "in_contact": ct,
                    "decisions": int(n),
                    "forward_mm": 1000 * f / n,
                    "sideways_mm": 1000 * sd / n,
                    "heading_deg": math.degrees(y / n),
                }
            )
    return pd.DataFrame(rows)


def layout_difference(evolved: pd.DataFrame, model: str) -> tuple[float, int]:
    """Mean of paper-layout minus uniform fitness over the seeds both arms have (one budget)."""
    col = f"{model}_fitness"
    a = evolved[evolved["arm"] == LAYOUT_ARMS[0]].set_index(["budget", "seed"])[col]
    b = evolved[evolved["arm"] == LAYOUT_ARMS[1]].set_index(["budget", "seed"])[col]
    both = a.index.intersection(b.index)
    return (float((a[both] - b[both]).mean()) if len(both) else math.nan), len(both)


def _figure(slides: pd.DataFrame, chosen: float, out: Path, fmt: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for (fid, d), g in slides.groupby(["fidelity", "lateral_damping"], dropna=False):
        if fid == "wheeled":
            style: dict[str, Any] = {"color": "black", "lw": 2.5, "label": "wheeled"}
        else:
            style = {"lw": 2.0 if d in (0.0, chosen) else 0.8, "label": f"planar, grip {d:g} N s/m"}
        for ax, col in zip(axes, ("slide_mm", "yaw_deg"), strict=True):
            ax.plot(g["angle_deg"], g[col], marker="o", ms=3, **style)
    axes[0].set_ylabel("slide along the wall (mm), 12 steps")
    axes[1].set_ylabel("heading change (deg), 12 steps")
    for ax in axes:
        ax.set_xlabel("heading from the wall's normal (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Driving forward into a wall: wheeled against planar")
    fig.tight_layout()
    path = save_figure(fig, out, "walls", fmt)
    plt.close(fig)
    return path


def _f(x: float, digits: int = 1) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def summary(
    slides: pd.DataFrame,
    err: pd.DataFrame,
    chosen: float,
    evolved: pd.DataFrame,
    motion: pd.DataFrame,
    models: Sequence[tuple[str, str, PlanarConfig | None]],
    size: dict[str, Any],
) -> str:
    names = [m[0] for m in models]
    lines = [
        "# Planar against wheeled at walls (docs/decisions.md D12)",
        "",
        "Why bests evolved in the planar fidelity score lower in the wheeled one (`logs/conclusive/`). "
        f"{len(evolved)} planar-evolved bests, {size['episodes']} unseen maze episodes each "
        "(seed purpose `evaluate`, root 0: the conclusive study's test episodes) in every model.",
        "",
        "## 1. The wall-slide primitive",
        "",
        "12 forward steps into the box's wall from a 1 cm gap, heading at the given angle from the "
        "wall's normal (`planar_calibration.wall_slide`). Slide along the wall (mm) / heading change (deg):",
        "",
    ]
    angles = sorted(set(slides["angle_deg"]))
    rows = []
    for (fid, d), g in slides.groupby(["fidelity", "lateral_damping"], dropna=False, sort=False):
        g = g.set_index("angle_deg")
        label = "wheeled" if fid == "wheeled" else f"planar, grip {d:g}"
        rows.append([label] + [f"{g.loc[a, 'slide_mm']:.1f} / {g.loc[a, 'yaw_deg']:.1f}" for a in angles])
    lines += md_table(["model"] + [f"{a:g} deg" for a in angles], rows)
    lines += ["", "RMS error against wheeled over the angles:", ""]
    lines += md_table(
        ["lateral damping (N s/m)", "slide RMS (mm)", "heading RMS (deg)"],
        [
            [f"{r.lateral_damping:g}", f"{r.slide_rms_mm:.1f}", f"{r.yaw_rms_deg:.1f}"]
            for r in err.itertuples()
        ],
    )
    wheeled0 = slides[(slides["fidelity"] == "wheeled")].set_index("angle_deg")
    planar0 = slides[(slides["fidelity"] == "planar") & (slides["lateral_damping"] == 0)].set_index(
        "angle_deg"
    )
    ratio = (planar0["slide_mm"] / wheeled0["slide_mm"]).reindex(angles)
    e0 = err.set_index("lateral_damping")
    lines += [
        "",
        f"- The default planar chassis (no grip) slides {ratio.min():.1f}-{ratio.max():.1f} times as "
        "far along a wall as the wheeled robot: nothing in it resists sideways motion, while the wheeled "
        "robot must overcome its tyres' grip to slip sideways.",
        f"- The grip that best matches the slide (chosen from this primitive alone): **{chosen:g} N s/m** "
        f"(slide RMS {e0.loc[chosen, 'slide_rms_mm']:.1f} mm against "
        f"{e0.loc[0.0, 'slide_rms_mm']:.1f} without); heading RMS {e0.loc[chosen, 'yaw_rms_deg']:.1f} deg "
        f"against {e0.loc[0.0, 'yaw_rms_deg']:.1f} without.",
    ]
    if e0.loc[chosen, "yaw_rms_deg"] > e0.loc[0.0, "yaw_rms_deg"]:
        lines.append(
            "- The grip that fixes the slide spoils the heading: the wheeled robot pivots on the wall as it "
            "slides, the damped chassis does not, so no one damping matches both; a planar chassis that is "
            "right at walls needs a model of the wheels' sideways slip, not a damper."
        )
    lines += [
        "",
        "## 2. Evolved controllers in each model",
        "",
    ]
    ref = evolved["wheeled_fitness"]
    rows = []
    for n in names:
        rho = (
            float(spearmanr(evolved[f"{n}_fitness"], ref)[0])
            if n != "wheeled" and len(evolved) > 2
            else math.nan
        )
        bias = float((evolved[f"{n}_fitness"] - ref).mean())
        diff, pairs = layout_difference(evolved, n)
        rows.append(
            [n, _f(float(evolved[f"{n}_fitness"].mean())), _f(bias), _f(rho, 2), f"{_f(diff)} (n = {pairs})"]
        )
    lines += md_table(
        ["model", "mean fitness", "bias vs wheeled", "Spearman vs wheeled", "paper - uniform layout"], rows
    )
    lines += ["", "Mean fitness per arm and model:", ""]
    per_arm = evolved.groupby("arm")[[f"{n}_fitness" for n in names]].mean()
    contact = evolved.groupby("arm")["planar_contact_share"].mean()
    lines += md_table(
        ["arm", "bests", *names, "bumper contact (planar)"],
        [
            [
                arm,
                int((evolved["arm"] == arm).sum()),
                *(_f(per_arm.loc[arm, f"{n}_fitness"]) for n in names),
                f"{contact[arm]:.2f}",
            ]
            for arm in per_arm.index
        ],
    )
    lines += [""]
    grip = names[-1]
    if grip != "planar":
        rho0 = float(spearmanr(evolved["planar_fitness"], ref)[0]) if len(evolved) > 2 else math.nan
        rho1 = float(spearmanr(evolved[f"{grip}_fitness"], ref)[0]) if len(evolved) > 2 else math.nan
        bias0 = float((evolved["planar_fitness"] - ref).abs().mean())
        bias1 = float((evolved[f"{grip}_fitness"] - ref).abs().mean())
        lines.append(
            f"- With the grip, the mean absolute gap to wheeled goes from {bias0:.1f} to {bias1:.1f} fitness "
            f"and the rank correlation from {_f(rho0, 2)} to {_f(rho1, 2)}. "
            + (
                "The planar chassis' free sideways motion at walls is part of what the wall-following bests "
                "exploit."
                if bias1 < bias0
                else "Free sideways motion at walls does not explain the gap on these bests."
            )
        )
    lines += [
        "- The grip is a diagnosis, not a new default: these bests were evolved in the default planar model, "
        "and a fidelity is validated before runs use it.",
        "",
        "## 3. A decision's motion, in contact or not",
        "",
        f"Mean over {size['motion_episodes']} episodes per best; forward and sideways in the robot's "
        "frame at the decision's start; `contact` = the bumper was in contact as the decision began.",
        "",
    ]
    fwd = motion[motion["command"] == "forward"]
    rows = []
    for (arm, ct), g in fwd.groupby(["arm", "in_contact"]):
        g = g.set_index("model")
        cells = []
        for n in names:
            if n in g.index:
                r = g.loc[n]
                cells.append(f"{r.forward_mm:.1f} / {r.sideways_mm:.1f} / {r.heading_deg:.1f}")
            else:
                cells.append("-")
        count = int(g.loc["wheeled", "decisions"]) if "wheeled" in g.index else 0
        rows.append([arm, "contact" if ct else "free", str(count), *cells])
    lines += md_table(
        ["arm", "forward steps", "decisions (wheeled)", *(f"{n}: fwd / side mm / deg" for n in names)], rows
    )
    lines += [
        "",
        "Full table, every command: `contact_motion.csv`; per best: `evolved.csv`; "
        "primitive: `wall_slide.csv`.",
    ]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    ap = study_arguments("planar_walls.py", __doc__)
    ap.add_argument("--budget", default=COMMITTED, choices=list(SIZES), help="study size")
    ap.add_argument("--runs", type=Path, default=RUNS, help="folder of <budget>/<arm>/seed_<s>/ runs (read)")
    add_out(ap, OUT, COMMITTED)
    ap.add_argument(
        "--run-budgets", nargs="+", default=list(RUN_BUDGETS), help="evolution budgets whose bests are scored"
    )
    ap.add_argument("--eval-seed", type=SEED, default=0, help="root seed of the unseen episodes")
    ap.add_argument("--workers", type=WORKERS, default=2, help="worker processes of the episode scoring")
    add_figure_format(ap)
    args = ap.parse_args(argv)
    out = study_out(OUT, COMMITTED, args.budget, args.out)
    claim_folder(out, "planar_walls")
    size = SIZES[args.budget]
    t0 = time.perf_counter()
    bests = find_bests(args.runs, args.run_budgets)
    say(f"planar_walls: wall-slide primitive, {len(size['dampings'])} dampings")
    slides = slide_table(size["angles"], size["dampings"])
    chosen, err = calibrate(slides)
    models = variants(chosen)
    say(f"planar_walls: {len(bests)} bests x {len(models)} models x {size['episodes']} episodes")
    evolved = evolved_table(bests, models, size["episodes"], args.eval_seed, args.workers)
    motion = contact_motion(bests, models, size["motion_episodes"], args.eval_seed)
    slides.to_csv(out / "wall_slide.csv", index=False, float_format="%.6g")
    evolved.to_csv(out / "evolved.csv", index=False, float_format="%.6g")
    motion.to_csv(out / "contact_motion.csv", index=False, float_format="%.6g")
    _figure(slides, chosen, out, args.format)
    wall = time.perf_counter() - t0
    text = summary(slides, err, chosen, evolved, motion, models, size)
    scored = [_scene(c, fid, p) for _, c in bests for _, fid, p in models]  # evolved_table, contact_motion
    finish_study(
        out,
        "planar_walls",
        text,
        argv,
        wall,
        args.budget,
        1,
        collision_rule=collision_rule_of(*scored),
        episodes=size["episodes"],
        motion_episodes=size["motion_episodes"],
        angles_deg=list(size["angles"]),
        dampings=list(size["dampings"]),
        chosen_lateral_damping=chosen,
        calibration_rule="least-squares slide along the wall over the angles (wall-slide primitive only)",
        runs=str(args.runs),
        run_budgets=list(args.run_budgets),
        bests=len(bests),
        primary_metric="Spearman rank correlation of planar-evolved bests' fitness, planar vs wheeled",
    )
    print(out / "summary.md")
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("planar_walls", main))
