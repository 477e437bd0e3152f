"""The re-run's other claims (docs/rerun.md, "The other claims"): the paper's Fig. 3a trend (§7), its
robustness claim (§8) and offline against on-line evolution (§7), from the re-run's own runs, under
its collision rule, in its evolution fidelity.

The conclusive claims are tested again by :mod:`studies.conclusive` with the variant
:data:`studies.rerun_plan.RERUN`; this module adds the paper's three other claim groups, each judged at
every budget the re-run has (``scale``: 10 seeds at 200 GE; ``paper``: 3 seeds of their own at the
paper's 1000 GE), on the finished runs of the paper layout's GP (``gp_paper_ga``) and, for robustness,
of every layout arm:

* ``exploration/<budget>/``: the best's area and collisions per generation equivalent over the seeds
  (``exploration.csv``, ``exploration.png``) and each seed's first and last value (``trend.csv``), from
  the runs' ``history.csv`` (no simulation; :mod:`studies.gp_exploration`'s tables);
* ``robustness/<budget>/``: every best and the reference tables of its layout in the training maze
  with new episodes and changed obstacles, two other mazes, the box and the complex arena
  (:func:`studies.gp_robustness.scenarios`), ``episodes.csv`` and ``robustness.csv`` and
  ``robustness.png``;
* ``offline_vs_online/<budget>/``: 60-minute lives in the complex arena (docs/decisions.md D10), per
  seed from the same start and noise: the run's best (``offline``), the hand-written rule
  (``hand_reactive``), on-line evolution (``online``) and its final best (``online_best``),
  ``lives.csv``, ``minutes.csv`` and ``collisions_per_minute.png``.

Every episode and life counts collisions by the re-run's rule (the runs' scene,
:data:`studies.rerun_plan.RULE`). Each folder's ``config.json`` names the study whose claims it repeats
(``gp_exploration``, ``gp_robustness``, ``offline_vs_online``), so the report finds it as that study's
variant under this rule; the claims themselves are ``rerun_<key>_<budget>`` of the re-run
(:func:`studies.claims_rerun.rerun_other_claims`). A folder whose ``config.json`` records the same plan
(seeds, sizes, rule) is reused, not simulated again; delete it to recompute.
"""

from __future__ import annotations

import json
import multiprocessing
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.controllers.reference import reference_tables
from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evaluate.unseen import unseen_seeds
from mkalpha_mj.evolve.controllers.config import BUDGETS
from mkalpha_mj.evolve.design.ceiling import CeilingSettings, ceiling_search
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.online.evolution import run_online
from mkalpha_mj.evolve.online.life import LifeResult, fixed_life
from mkalpha_mj.util.lifecycle import die_with_parent
from mkalpha_mj.util.safe_io import atomic_write_text
from mkalpha_mj.world.seeding import child_rng
from studies.claims import CLAIMS, claims_of, evaluate_claim
from studies.claims_rerun import ceiling_claims, rerun_other_claims
from studies.common.contract import claim_folder
from studies.common.output import (
    collision_rule_of,
    md_table,
    provenance_md,
    save_figure,
    say,
    write_study_config,
)
from studies.common.runs import RunRecord
from studies.conclusive_plan import RUN_ARMS, Variant, run_jobs
from studies.gp_exploration import write_trend
from studies.gp_robustness import aggregate, controllers_to_test, evaluate_scenarios, scenarios
from studies.gp_robustness import figure as robustness_figure
from studies.offline_vs_online_summary import figure as lives_figure
from studies.offline_vs_online_summary import life_row

__all__ = ["PARTS", "other_claims", "section_lines"]

PARTS = {
    "exploration": "gp_exploration",
    "robustness": "gp_robustness",
    "offline_vs_online": "offline_vs_online",
    "ceiling": "rerun",
}
"""Each part's folder under the re-run's output and the study whose claims it repeats (the ceiling is
the re-run's own: docs/rerun.md, "The layouts at their ceiling")."""
_FILES = {
    "exploration": ["trend.csv"],
    "robustness": ["episodes.csv", "robustness.csv"],
    "offline_vs_online": ["lives.csv", "minutes.csv"],
    "ceiling": ["episodes.csv", "ceiling.csv"],
}
CEILING_BUDGETS = ("scale", "smoke")
"""The budgets whose bests the ceiling is set beside: a layout's ceiling does not depend on the GP's
budget, so it runs once, against the 10 seeds at 200 GE."""
CEILING = CeilingSettings(evaluations=1000, runs=10, validation_runs=10)
"""Each ceiling search (docs/ceiling-and-design.md, "The ceiling search"): 1000 training evaluations
of 10 resampled episodes (a tenth of a 200-GE run's 10,000 counted evaluations, about twice the
episodes it simulates at its 95% cache hits), the choice on 10 validation episodes."""
CEILING_SMOKE = CeilingSettings(evaluations=20, runs=2, validation_runs=2)
CEILING_SEEDS = (0, 1)
"""Two independent ceiling searches per layout, so their agreement can be seen."""
GP_ARM = "gp_paper_ga"
"""The arm whose bests the trend and the lives use: the paper's GP on the paper's GA layout (§7)."""
LAYOUT_ARMS = ("gp_paper_ga", "gp_uniform", "gp_our_ga")
"""The arms whose bests go into the robustness scenarios, as in ``studies/gp_robustness.py``."""
LIFE_METHODS = ("offline", "hand_reactive", "online", "online_best")
"""The lives per seed; the committed study's sensitivity variants of the on-line method
(``online_slice25``, ``online_pop50``) and ``always_forward`` are left out here (docs/rerun.md)."""
SMOKE_MINUTES = 2
"""Minutes of a life at ``--budget smoke`` (60 otherwise, the paper's hour)."""


def _finished(
    variant: Variant, runs: Path, fidelity: str, budget: str, arms: Sequence[str], smoke: bool
) -> list[RunRecord]:
    """The finished runs of ``arms`` at ``budget`` (none is started: the deadline has passed)."""
    jobs = [j for j in variant.plan(smoke) if j.budget == budget and j.arm in arms]
    return run_jobs(jobs, runs, fidelity=fidelity, deadline=0.0, rule=variant.rule, name=variant.study)


def _reusable(folder: Path, plan: dict[str, Any], files: Sequence[str]) -> bool:
    """Whether ``folder`` holds this plan's results already (its ``config.json`` records ``plan``)."""
    path = folder / "config.json"
    if not path.is_file() or not all((folder / f).is_file() for f in files):
        return False
    return json.loads(path.read_text(encoding="utf-8")).get("plan") == plan


def _finish(
    folder: Path,
    part: str,
    budget: str,
    seeds: Sequence[int],
    rule: str | None,
    plan: dict[str, Any],
    lines: list[str],
    argv: Sequence[str] | None,
    seconds: float,
) -> None:
    """A part's ``config.json`` (naming the study it repeats, the rule and fidelity of its episodes, the
    plan and the claims) and ``summary.md``."""
    study = PARTS[part]
    evolved = str(plan["fidelity"])
    lives = part == "offline_vs_online"  # the lives are wheeled whatever the runs evolved in
    write_study_config(
        folder,
        study,
        budget,
        len(seeds),
        collision_rule=rule,
        fidelity="wheeled" if lives else evolved,
        **({"offline_fidelity": evolved} if lives else {}),
        seed_list=list(seeds),
        plan=plan,
        variant_of="rerun",
        claims=[c.to_json() for c in claims_of(study)],
        wall_s=round(seconds, 1),
    )
    text = "\n".join(lines) + "\n" + provenance_md("rerun", argv, seconds, script="studies/rerun_blocked.py")
    atomic_write_text(folder / "summary.md", text)


def _exploration(records: list[RunRecord], folder: Path, budget: str, fmt: str) -> list[str]:
    scene = records[0].config.scene
    _, trend = write_trend(
        records,
        folder,
        f"GP best on the paper's layout, re-run ({scene.task.collision_rule} rule, {scene.fidelity}): "
        f"mean of {len(records)} seeds, band = min..max ({budget})",
        fmt,
    )
    rows = [
        [f"{col}", f"{trend[f'{col}_first'].mean():.2f}", f"{trend[f'{col}_last'].mean():.2f}"]
        for col in ("area", "collisions", "collisions_per_100_cells")
    ]
    return [
        f"The best's means over its training episodes at the first and the last generation equivalent, "
        f"mean over {len(trend)} seeds (`trend.csv`; per generation equivalent in `exploration.csv`):",
        "",
        *md_table(["quantity", "first GE", "last GE"], rows),
        "",
    ]


def _robustness(
    records: list[RunRecord],
    folder: Path,
    smoke: bool,
    eval_seed: int,
    backend: str,
    workers: int | None,
    fmt: str,
) -> list[str]:
    layout = [replace(r, arm=RUN_ARMS[r.arm][1]) for r in records]  # the study's arm names: layouts
    arms = [a for a in ("paper_ga", "uniform", "our_ga") if any(r.arm == a for r in layout)]
    config = records[0].config
    cases = scenarios(config.scene.arena_config)
    preset = BUDGETS["smoke" if smoke else "scale"]
    episodes = preset["runs"]  # 10 (2 at smoke), as studies/gp_robustness.py
    tests = controllers_to_test(layout, None, arms, eval_seed)
    frame = evaluate_scenarios(
        tests, cases, config, episodes, preset["steps"], eval_seed, backend, workers, say
    )
    frame.to_csv(folder / "episodes.csv", index=False)
    agg = aggregate(frame)
    agg.to_csv(folder / "robustness.csv", index=False)
    robustness_figure(agg, "paper_ga", cases, folder, fmt)
    paper = agg[agg["arm"] == "paper_ga"].set_index(["scenario", "group"])
    rows = [
        [
            c.name,
            *(
                f"{paper.loc[(c.name, g), 'fitness_mean']:.1f}" if (c.name, g) in paper.index else "-"
                for g in ("gp_paper_ga", "hand_reactive", "always_forward")
            ),
        ]
        for c in cases
    ]
    return [
        f"Mean fitness per episode of the paper layout's {sum(r.arm == 'paper_ga' for r in layout)} bests, "
        f"the hand-written rule and always-forward, {episodes} episodes of {preset['steps']} decisions per "
        "scenario (`robustness.csv`, all layouts and groups; `episodes.csv`):",
        "",
        *md_table(["scenario", "GP bests", "hand_reactive", "always_forward"], rows),
        "",
    ]


def _map_lives(
    tasks: list[tuple[str, int, tuple[int, ...] | None, OnlineConfig, Path]], workers: int | None
) -> list[tuple[str, int, LifeResult]]:
    """Every life of ``tasks``, in their order, on ``workers`` spawned processes (here when one)."""
    n = max(1, min(workers or 1, len(tasks)))
    if n == 1:
        return [_life(t) for t in tasks]
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(n, mp_context=ctx, initializer=die_with_parent) as pool:
        return list(pool.map(_life, tasks))


def _life(task: tuple[str, int, tuple[int, ...] | None, OnlineConfig, Path]) -> tuple[str, int, LifeResult]:
    """One life (a process-pool task): a fixed table's, or on-line evolution's written to its folder."""
    method, seed, table, config, folder = task
    if method == "online":
        return method, seed, run_online(config, seed, folder / method / f"seed_{seed}")
    assert table is not None
    return method, seed, fixed_life(table, config, seed)


def _lives(records: list[RunRecord], folder: Path, smoke: bool, workers: int | None, fmt: str) -> list[str]:
    base = OnlineConfig(minutes=SMOKE_MINUTES if smoke else 60)
    rule = records[0].config.scene.task.collision_rule
    base = replace(base, scene=replace(base.scene, task=replace(base.scene.task, collision_rule=rule)))
    hand = reference_tables(base.scene.layout)["hand_reactive"][0]
    tasks: list[tuple[str, int, tuple[int, ...] | None, OnlineConfig, Path]] = []
    for r in records:
        tasks.append(("offline", r.seed, r.controller.table, base, folder))
        tasks.append(("hand_reactive", r.seed, hand, base, folder))
        tasks.append(("online", r.seed, None, base, folder))
    results = {(m, s): life for m, s, life in _map_lives(tasks, workers)}
    best_tasks = []
    for r in records:
        online = results[("online", r.seed)]
        ctl = getattr(online, "controller", None)
        if ctl is not None:
            best_tasks.append(("online_best", r.seed, ctl.table, base, folder))
    results.update({(m, s): life for m, s, life in _map_lives(best_tasks, workers)})
    rows, frames = [], []
    for r in records:
        for method in LIFE_METHODS:
            life = results.get((method, r.seed))
            if life is None:
                continue
            f = life.minutes.copy()
            f.insert(0, "seed", r.seed)
            f.insert(0, "method", method)
            frames.append(f)
            rows.append(life_row(method, r.seed, life, {"wall_s": round(life.wall_s, 1)}))
    minutes = pd.concat(frames, ignore_index=True)
    minutes.to_csv(folder / "minutes.csv", index=False, float_format="%.6g")
    table = pd.DataFrame(rows)
    table.to_csv(folder / "lives.csv", index=False, float_format="%.6g")
    lives_figure(minutes, folder, fmt)
    per_cell = 100 * table["collisions"] / table["area_cells"].where(table["area_cells"] > 0)
    table = table.assign(per_cell=per_cell)
    cols = ["first10_rate", "converged_rate", "per_cell", "area_cells"]
    means = table.groupby("method", sort=False)[cols].mean()
    out = [
        [
            m,
            f"{means.loc[m, 'first10_rate']:.2f}",
            f"{means.loc[m, 'converged_rate']:.2f}",
            f"{means.loc[m, 'per_cell']:.1f}",
            f"{means.loc[m, 'area_cells']:.0f}",
        ]
        for m in LIFE_METHODS
        if m in means.index
    ]
    return [
        f"{base.minutes}-minute lives in the complex arena, collisions counted by the `{rule}` rule, "
        f"mean over {len(records)} seeds (`lives.csv`; per minute in `minutes.csv`):",
        "",
        *md_table(
            [
                "life",
                "collisions/min, first 10 min",
                "collisions/min, last 10 min",
                "collisions per 100 cells",
                "area (cells)",
            ],
            out,
        ),
        "",
    ]


def _ceiling(
    records: list[RunRecord], folder: Path, smoke: bool, eval_seed: int, n_test: int, workers: int | None
) -> list[str]:
    """Each layout arm's ceiling (:data:`CEILING`, :data:`CEILING_SEEDS`; from the hand rule and random
    tables, never from a GP best) in the runs' own scene, then the ceilings, every GP best and the
    hand rule on the study's test episodes (``unseen_seeds(eval_seed, n_test)``, those of ``test.csv``)."""
    settings = CEILING_SMOKE if smoke else CEILING
    episodes = list(unseen_seeds(eval_seed, n_test))
    rows: list[dict[str, Any]] = []
    searches: list[dict[str, Any]] = []
    for arm in LAYOUT_ARMS:
        mine = [r for r in records if r.arm == arm]
        if not mine:
            continue
        scene = mine[0].config.scene
        hand = reactive_table(scene.sensor_layout.angles_deg)
        with Evaluator(scene, backend="process", workers=workers) as ev:
            tables: list[tuple[str, int, tuple[int, ...]]] = [
                ("gp", r.seed, tuple(r.controller.table)) for r in mine
            ]
            tables.append(("hand_reactive", 0, tuple(hand)))
            for seed in CEILING_SEEDS:
                t0 = time.perf_counter()
                res = ceiling_search(ev, [("hand", hand)], settings, 1000 + seed, child_rng(seed, 29, 1))
                searches.append(
                    {
                        "arm": arm,
                        "layout": scene.layout,
                        "ceiling_seed": seed,
                        "table": "".join(map(str, res.table)),
                        "validation_fitness": res.score,
                        "train_fitness": res.train_fitness,
                        "local_optimum": res.local_optimum,
                        "evaluations": res.evaluations,
                        "validation_evaluations": res.validation_evaluations,
                        "climbs": len(res.climbs),
                        "wall_s": round(time.perf_counter() - t0, 1),
                    }
                )
                tables.append(("ceiling", seed, tuple(res.table)))
                say(
                    f"ceiling: {arm} seed {seed}: validation {res.score:.1f}, "
                    f"{time.perf_counter() - t0:.0f} s"
                )
            scored = ev.fitness([t for _, _, t in tables], episodes)
        for (who, seed, _), (_, eps) in zip(tables, scored, strict=True):
            rows += [
                {
                    "arm": arm,
                    "layout_arm": RUN_ARMS[arm][1],
                    "who": who,
                    "seed": seed,
                    "run": i,
                    "episode_seed": s,
                    "fitness": e.fitness,
                }
                for i, (s, e) in enumerate(zip(episodes, eps, strict=True))
            ]
    frame = pd.DataFrame(rows)
    frame.to_csv(folder / "episodes.csv", index=False, float_format="%.6g")
    table = _ceiling_table(frame, pd.DataFrame(searches))
    table.to_csv(folder / "ceiling.csv", index=False, float_format="%.6g")
    return _ceiling_lines(table, settings, len(episodes))


def ceiling_figure(folder: Path, fmt: str = "png") -> Path:
    """``ceiling.<fmt>``: per layout arm, each GP best's, each ceiling search's and the hand rule's mean
    fitness on the test episodes (``episodes.csv``)."""
    from matplotlib.figure import Figure

    eps = pd.read_csv(folder / "episodes.csv")
    means = eps.groupby(["layout_arm", "who", "seed"], sort=False)["fitness"].mean().reset_index()
    arms = list(dict.fromkeys(means["layout_arm"]))
    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    ax = fig.subplots()
    styles = {
        "gp": ("o", "0.55", "GP bests (one per seed)"),
        "ceiling": ("D", "C3", "ceiling searches"),
        "hand_reactive": ("_", "k", "hand-written rule"),
    }
    for who, (marker, color, label) in styles.items():
        for i, arm in enumerate(arms):
            y = means[(means["layout_arm"] == arm) & (means["who"] == who)]["fitness"].to_numpy(dtype=float)
            shift = {"gp": -0.15, "ceiling": 0.15, "hand_reactive": 0.0}[who]
            ax.scatter(
                [i + shift] * len(y),
                y,
                marker=marker,
                color=color,
                s=60 if who != "gp" else 22,
                label=label if i == 0 else None,
                zorder=3,
            )
    shown = means[means["who"] != "hand_reactive"]["fitness"]
    low = float(shown.min()) - 0.15 * max(float(shown.max() - shown.min()), 1.0)
    for i, arm in enumerate(arms):  # a hand rule far below the rest: marked at the bottom, its value written
        hand = means[(means["layout_arm"] == arm) & (means["who"] == "hand_reactive")]["fitness"]
        if len(hand) and float(hand.iloc[0]) < low:
            ax.annotate(
                f"hand rule {float(hand.iloc[0]):.0f}",
                (i, low),
                xytext=(i, low),
                fontsize=7,
                ha="center",
                va="bottom",
            )
    ax.set_ylim(bottom=low)
    ax.set_xticks(range(len(arms)), arms)
    ax.set_ylabel(f"mean fitness on {eps['run'].nunique()} test episodes")
    ax.set_title("Each layout's ceiling searches beside its GP bests and the hand rule", fontsize=9)
    ax.legend(fontsize=7)
    return save_figure(fig, folder, "ceiling", fmt)


def _ceiling_table(frame: pd.DataFrame, searches: pd.DataFrame) -> pd.DataFrame:
    """Per arm and ceiling seed: the ceiling's test mean against the arm's best GP best (the seed with
    the highest test mean), paired over the test episodes (:func:`mkalpha_mj.analysis.comparisons.compare`),
    with the GP bests' mean and the hand rule beside it."""
    from mkalpha_mj.analysis.comparisons import compare

    out = []
    for row in searches.itertuples(index=False):
        sub = frame[frame["arm"] == row.arm]
        per = sub.groupby(["who", "seed"])["fitness"].mean()
        gp = per.loc["gp"]
        top = int(gp.idxmax())
        ceil = sub[(sub["who"] == "ceiling") & (sub["seed"] == row.ceiling_seed)].sort_values("run")
        best = sub[(sub["who"] == "gp") & (sub["seed"] == top)].sort_values("run")
        c = compare(
            ceil["fitness"].to_numpy(dtype=float),
            best["fitness"].to_numpy(dtype=float),
            paired=True,
            names=("ceiling", "best GP best"),
            metric="test fitness",
        )
        out.append(
            {
                **row._asdict(),
                "ceiling_test_fitness": float(ceil["fitness"].mean()),
                "best_gp_seed": top,
                "best_gp_test_fitness": float(gp.max()),
                "mean_gp_test_fitness": float(gp.mean()),
                "gp_bests_at_or_below": int((gp <= ceil["fitness"].mean()).sum()),
                "gp_bests": int(gp.size),
                "hand_test_fitness": float(per.loc[("hand_reactive", 0)]),
                "difference": c.difference,
                "ci_low": c.ci.low,
                "ci_high": c.ci.high,
                "verdict": c.verdict,
            }
        )
    return pd.DataFrame(out)


def _ceiling_lines(table: pd.DataFrame, settings: CeilingSettings, n_test: int) -> list[str]:
    rows = [
        [
            r.arm,
            r.ceiling_seed,
            f"`{r.table}`",
            f"{r.ceiling_test_fitness:.1f}",
            f"{r.best_gp_test_fitness:.1f} (seed {r.best_gp_seed})",
            f"{r.mean_gp_test_fitness:.1f}",
            f"{r.hand_test_fitness:.1f}",
            f"{r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}] **{r.verdict}**",
            f"{r.gp_bests_at_or_below}/{r.gp_bests}",
        ]
        for r in table.itertuples(index=False)
    ]
    pairs = []
    for arm, sub in table.groupby("arm", sort=False):
        if len(sub) == 2:
            a, b = sub["ceiling_test_fitness"].to_numpy(dtype=float)
            pairs.append(f"`{arm}` {a:.1f} and {b:.1f} (gap {abs(a - b):.1f})")
    return [
        f"Each layout's ceiling search ({settings.evaluations} training evaluations of {settings.runs} "
        f"resampled episodes, {settings.method}, the choice on {settings.validation_runs} validation "
        f"episodes; from the hand rule and random tables, never from a GP best), then the ceilings, the "
        f"GP bests and the hand rule on the same {n_test} test episodes (`episodes.csv`; `ceiling.csv`). "
        "The interval is the ceiling minus the arm's best GP best, paired by episode; **agrees**: the "
        "ceiling is above it.",
        "",
        *md_table(
            [
                "arm",
                "ceiling seed",
                "table",
                "ceiling",
                "best GP best",
                "GP bests' mean",
                "hand rule",
                "ceiling - best GP best [95% CI]",
                "GP bests at or below",
            ],
            rows,
        ),
        "",
        "Two independent ceiling searches per layout, on test: " + "; ".join(pairs) + ".",
        "",
    ]


def other_claims(
    variant: Variant,
    runs: Path,
    out: Path,
    budgets: Sequence[str],
    *,
    fidelity: str,
    smoke: bool,
    eval_seed: int,
    backend: str,
    workers: int | None,
    fmt: str,
    argv: Sequence[str] | None,
    n_test: int = 100,
) -> list[str]:
    """Every part at every budget with at least 2 finished seeds of :data:`GP_ARM`: written under
    ``out/<part>/<budget>/`` (reused where its plan is recorded already); returns the re-run summary's
    section on them (:func:`section_lines`)."""
    written: dict[str, dict[str, list[str]]] = {p: {} for p in PARTS}
    for budget in budgets:
        layouts = _finished(variant, runs, fidelity, budget, LAYOUT_ARMS, smoke)
        gp = [r for r in layouts if r.arm == GP_ARM]
        if len(gp) < 2:
            continue
        seeds = [r.seed for r in gp]
        rule = collision_rule_of(*gp)
        for part in PARTS:
            if part == "ceiling" and budget not in CEILING_BUDGETS:
                continue
            records = layouts if part in ("robustness", "ceiling") else gp
            bests = [f"{r.arm}:{r.seed}" for r in records] if part in ("robustness", "ceiling") else []
            folder = claim_folder(out / part / budget, PARTS[part])
            plan = {
                "seeds": seeds,
                "bests": bests,
                "rule": rule,
                "fidelity": fidelity,
                "smoke": smoke,
                "eval_seed": eval_seed,
            }
            if part == "ceiling":
                plan.update(n_test=n_test, settings=asdict(CEILING_SMOKE if smoke else CEILING))
            summary = folder / "summary.md"
            if part != "exploration" and _reusable(folder, plan, _FILES[part]) and summary.is_file():
                say(f"{variant.study}: {part} at {budget} reused ({folder})")
                body = summary.read_text(encoding="utf-8").split("\n## Provenance")[0].splitlines()
                written[part][budget] = body[2:]
                if part == "ceiling":
                    ceiling_figure(folder, fmt)  # drawn from the CSVs, so a reused part has it too
                continue
            t0 = time.perf_counter()
            say(f"{variant.study}: {part} at {budget}, {len(records)} bests")
            if part == "exploration":
                lines = _exploration(records, folder, budget, fmt)
            elif part == "robustness":
                lines = _robustness(records, folder, smoke, eval_seed, backend, workers, fmt)
            elif part == "ceiling":
                lines = _ceiling(records, folder, smoke, eval_seed, n_test, workers)
                ceiling_figure(folder, fmt)
            else:
                lines = _lives(records, folder, smoke, workers, fmt)
            title = f"# The re-run's {part.replace('_', ' ')} at budget `{budget}` (docs/rerun.md)"
            seconds = time.perf_counter() - t0
            _finish(folder, part, budget, seeds, rule, plan, [title, "", *lines], argv, seconds)
            written[part][budget] = lines
    return section_lines(out, written)


def section_lines(out: Path, written: dict[str, dict[str, list[str]]]) -> list[str]:
    """The re-run summary's section on its other claims (:func:`studies.claims_rerun.rerun_other_claims`
    at the budgets ``written`` has): each claim's verdict, then each part's table."""
    budgets = list(dict.fromkeys(b for by_budget in written.values() for b in by_budget))
    ceiling = [
        replace(
            c, key=f"{c.key}_{b}" if b != "scale" else c.key, source=c.source.replace("/scale/", f"/{b}/")
        )
        for b in written.get("ceiling", {})
        for c in ceiling_claims()
    ]
    claims = [*ceiling, *rerun_other_claims(CLAIMS, budgets)]
    lines = [
        "## The paper's other claims: Fig. 3a, robustness (§8), offline against on-line (§7)",
        "",
        "The same runs' bests (the paper layout's GP; every layout arm for robustness), under the same rule "
        'and fidelity (docs/rerun.md, "The other claims"; `studies/rerun_other_claims.py`). Each folder\'s '
        "`summary.md` has the details.",
        "",
    ]
    rows = []
    for c in claims:
        comp = evaluate_claim(c, out) if (out / c.source).is_file() else None
        if comp is None or min(comp.n_a, comp.n_b) < 2:
            rows.append([f"`{c.key}`", c.metric, "not computed (runs missing)", "-"])
            continue
        t = f"; {comp.t_text(1)}" if comp.verdict_from == "t" else ""
        rows.append([f"`{c.key}`", c.metric, f"{comp.ci_text()}{t}, n = {comp.n_a}", f"**{comp.verdict}**"])
    lines += [*md_table(["claim", "primary metric", "a - b [95% CI]", "verdict"], rows), ""]
    for part, by_budget in written.items():
        for budget, part_lines in by_budget.items():
            name = part.replace("_", " ").capitalize()
            lines += [f"**{name}, `{budget}`** (`{part}/{budget}/`).", "", *part_lines]
            if part == "ceiling":
                lines += dominance_lines(out, budget)
    return lines


def dominance_frame(out: Path, budget: str) -> pd.DataFrame:
    """Per layout and ceiling search: the ceiling against every GP and NN best of that layout at any
    budget and the hand rule, all on the same test episodes (``ceiling/<budget>/episodes.csv`` and
    the study's ``test.csv``, in the ceiling's fidelity), each paired by episode: ceiling minus the
    top best, ceiling minus the hand rule, and the two searches against each other."""
    from mkalpha_mj.analysis.comparisons import compare

    folder = out / "ceiling" / budget
    fidelity = json.loads((folder / "config.json").read_text(encoding="utf-8"))["fidelity"]
    eps = pd.read_csv(folder / "episodes.csv")
    test = pd.read_csv(out / "test.csv")
    test = test[(test["name"] == "best") & (test["fidelity"] == fidelity)]
    test = test.assign(layout_arm=[RUN_ARMS[a][1] for a in test["arm"]])
    rows = []
    for layout, sub in eps.groupby("layout_arm", sort=False):
        bests = test[test["layout_arm"] == layout]
        means = bests.groupby(["arm", "budget", "seed"])["fitness"].mean()
        top = means.idxmax()
        top_eps = bests.set_index(["arm", "budget", "seed"]).loc[top].sort_values("run")["fitness"]
        hand = sub[sub["who"] == "hand_reactive"].sort_values("run")["fitness"]
        ceil = {s: g.sort_values("run")["fitness"] for s, g in sub[sub["who"] == "ceiling"].groupby("seed")}
        for seed, c in ceil.items():
            vs_top = compare(c.to_numpy(float), top_eps.to_numpy(float), paired=True)
            vs_hand = compare(c.to_numpy(float), hand.to_numpy(float), paired=True)
            rows.append(
                {
                    "layout_arm": layout,
                    "ceiling_seed": seed,
                    "ceiling": float(c.mean()),
                    "bests": int(means.size),
                    "bests_above": int((means > c.mean()).sum()),
                    "top_best": f"{top[0]} {top[1]} seed {top[2]}",
                    "top_best_fitness": float(means.max()),
                    "minus_top": vs_top.ci_text(),
                    "minus_top_verdict": vs_top.verdict,
                    "hand": float(hand.mean()),
                    "minus_hand": vs_hand.ci_text(),
                    "minus_hand_verdict": vs_hand.verdict,
                }
            )
        if len(ceil) == 2:
            a, b = (ceil[k].to_numpy(float) for k in sorted(ceil))
            pair = compare(a, b, paired=True)
            for r in rows[-2:]:
                r["searches_differ"] = f"{pair.ci_text()} {pair.verdict}"
    return pd.DataFrame(rows)


def dominance_lines(out: Path, budget: str) -> list[str]:
    """The ceiling's dominance table (:func:`dominance_frame`) for the re-run's summary."""
    if not (out / "test.csv").is_file() or not (out / "ceiling" / budget / "episodes.csv").is_file():
        return []
    frame = dominance_frame(out, budget)
    rows = [
        [
            r.layout_arm,
            r.ceiling_seed,
            f"{r.ceiling:.1f}",
            f"{r.bests_above} of {r.bests}",
            f"{r.top_best}: {r.top_best_fitness:.1f}",
            f"{r.minus_top} **{r.minus_top_verdict}**",
            f"{r.hand:.1f}",
            f"{r.minus_hand} **{r.minus_hand_verdict}**",
            getattr(r, "searches_differ", "-"),
        ]
        for r in frame.itertuples(index=False)
    ]
    met = bool(len(frame)) and bool(
        (frame["bests_above"] == 0).all() and (frame["ceiling"] >= frame["hand"]).all()
    )
    return [
        "Does the ceiling dominate? Each search against every GP and NN best of its layout at either "
        "budget (`test.csv`, the same test episodes) and the hand rule; `ceiling - top best` pairs the "
        "episodes with the best of those bests; the last column pairs the two searches (a - b, ceiling "
        "seed 0 minus 1; **inconclusive**: they agree within the interval):",
        "",
        *md_table(
            [
                "layout",
                "search",
                "ceiling",
                "bests above it",
                "top best",
                "ceiling - top best [95% CI]",
                "hand rule",
                "ceiling - hand [95% CI]",
                "search 0 - search 1",
            ],
            rows,
        ),
        "",
        'Target (docs/rerun.md, "The layouts at their ceiling"): every search at or above every best '
        f"and the hand rule on test: **{'met' if met else 'not met'}**.",
        "",
    ]
