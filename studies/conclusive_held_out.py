"""The conclusive study on mazes never trained in, and the behaviour of its bests (docs/collision-rule.md,
"Held-out mazes" and "Behaviour descriptors").

Every best evolves in the training maze (arena seed 0) and its unseen test episodes (``test.csv``) are
new starts in that maze. Here each final best (the runs of ``final.csv``) is also tested in
``n_mazes`` held-out mazes (arena seeds :func:`mkalpha_mj.world.seeding.held_out_arena_seeds` of the
study's ``eval_seed``), ``n_episodes`` episodes in each (:func:`mkalpha_mj.evaluate.unseen.held_out_seeds`:
purpose ``evaluate``, epoch ``1 + maze``), in the evolution fidelity: the episodes
:func:`mkalpha_mj.evaluate.unseen.score_held_out` runs, many controllers per maze at once.

* ``held_out.csv``: one row per best and held-out maze (means over its episodes, the behaviour
  descriptors and their label);
* ``behaviour.csv``: one row per best and test set, ``training_maze`` (the same unseen episodes as
  ``test.csv``, scored again with every behaviour descriptor, which ``test.csv`` does not hold) and
  ``held_out_mazes`` (all its held-out episodes), with the label of
  :func:`mkalpha_mj.sim.behaviour.label`;
* ``comparisons_held_out.csv``: each claim's paired comparison of its primary metric (fitness) and of
  the bumper-contact share on each test set, by :func:`mkalpha_mj.analysis.comparisons.compare` as
  ``comparisons.csv``.

``held_out.csv`` and ``behaviour.csv`` are also the caches: a row whose best (arm, budget, seed, table),
maze and episode count are unchanged is reused, not simulated again.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.comparisons import Comparison, compare
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evaluate.rollout import evaluate
from mkalpha_mj.evaluate.unseen import UNSEEN_PURPOSE, held_out_scenes
from mkalpha_mj.sim.behaviour import DESCRIPTOR_COLUMNS, controller_descriptors, label
from mkalpha_mj.world.config import Scene
from studies.claims import paired_by
from studies.common.output import md_table, say
from studies.common.runs import RunRecord
from studies.conclusive_comparisons import MIN_PAIRS, comparison_row, study_claims

__all__ = [
    "TEST_SETS",
    "behaviour_frame",
    "comparisons_held_out",
    "comparisons_held_out_frame",
    "held_out_frame",
    "held_out_part",
]

TEST_SETS = ("training_maze", "held_out_mazes")
"""The test sets of ``behaviour.csv`` and ``comparisons_held_out.csv``."""
MEANS = (
    "fitness",
    "area_cells",
    "collisions",
    "critical_decisions",
    "encountered_cases",
    *DESCRIPTOR_COLUMNS,
)
"""The episode metrics averaged per best and maze."""
HELD_OUT_METRICS: tuple[tuple[str, str, stats.Direction | None], ...] = (
    ("fitness", "primary", None),
    ("contact_share", "secondary", "less"),
)
"""The metrics compared on each test set: (column, role, direction; ``None``: the claim's own)."""
BEST_KEY = ["arm", "budget", "seed", "table"]


def _best_label(r: RunRecord) -> dict[str, Any]:
    return {
        "arm": r.arm,
        "budget": str(r.config.budget),
        "seed": r.seed,
        "table": "".join(map(str, r.controller.table)),
    }


def _summary_of(g: pd.DataFrame) -> dict[str, Any]:
    """One controller's episodes: their count, the means of :data:`MEANS`, failures and the label."""
    row: dict[str, Any] = {"episodes": len(g)}
    row.update({c: float(g[c].mean()) for c in MEANS})
    row["failed"] = int(g["failed"].astype(bool).sum())
    row["label"] = label(controller_descriptors(g))
    return row


def _score(
    jobs: Sequence[tuple[dict[str, Any], Scene, tuple[int, ...], int]],
    episodes: int,
    eval_seed: int,
    backend: str,
    workers: int | None,
) -> list[dict[str, Any]]:
    """Each (label, scene, table, epoch) job on ``episodes`` episodes ``episode_seed(eval_seed,
    "evaluate", epoch, r)``; the jobs of one scene and epoch run in one evaluator."""
    groups: dict[tuple[str, int], list[int]] = {}
    for i, (_, scene, _, epoch) in enumerate(jobs):
        groups.setdefault((scene.key, epoch), []).append(i)
    rows: list[dict[str, Any]] = [{} for _ in jobs]
    for (_, epoch), idx in groups.items():
        scene = jobs[idx[0]][1]
        with Evaluator(scene, backend=backend, workers=workers) as ev:
            frame = evaluate(
                [jobs[i][2] for i in idx],
                scene,
                episodes,
                seed=eval_seed,
                purpose=UNSEEN_PURPOSE,
                epoch=epoch,
                evaluator=ev,
            )
        for c, g in frame.groupby("controller"):
            rows[idx[int(c)]] = {**jobs[idx[int(c)]][0], **_summary_of(g)}
    return rows


def _cached(path: Path, key: list[str], wanted: pd.DataFrame) -> pd.DataFrame:
    """The rows of ``path`` whose ``key`` is in ``wanted`` (an empty frame when there is no file)."""
    if not path.is_file():
        return pd.DataFrame(columns=key)
    old = pd.read_csv(path, dtype={"budget": str, "table": str})
    return old.merge(wanted[key], on=key, how="inner")


def held_out_frame(
    records: Sequence[RunRecord],
    out: Path,
    n_mazes: int,
    n_episodes: int,
    eval_seed: int,
    backend: str,
    workers: int | None,
) -> pd.DataFrame:
    """Every best on ``n_episodes`` episodes in each of ``n_mazes`` held-out mazes, one row per best
    and maze (``held_out.csv``, rows already there reused)."""
    labels, jobs = [], []
    for r in records:
        for i, maze in enumerate(held_out_scenes(r.config.scene, eval_seed, n_mazes)):
            lab = {**_best_label(r), "maze": i, "arena_seed": maze.arena_seed, "episodes": n_episodes}
            labels.append(lab)
            jobs.append((lab, maze, tuple(r.controller.table), 1 + i))
    key = [*BEST_KEY, "maze", "arena_seed", "episodes"]
    wanted = pd.DataFrame(labels, columns=key)
    keep = _cached(out / "held_out.csv", key, wanted)
    have = set(keep[key].astype(str).itertuples(index=False, name=None))
    todo = [j for j, lab in zip(jobs, labels, strict=True) if tuple(str(lab[k]) for k in key) not in have]
    if todo:
        say(f"conclusive: {len({tuple(j[0][k] for k in BEST_KEY) for j in todo})} bests on held-out mazes")
    new = pd.DataFrame(_score(todo, n_episodes, eval_seed, backend, workers))
    frame = pd.concat([f for f in (keep, new) if len(f)], ignore_index=True) if len(keep) or len(new) else new
    frame = wanted.merge(frame, on=key, how="left")  # the records' order, maze by maze
    frame.to_csv(out / "held_out.csv", index=False)
    return frame


def behaviour_frame(
    records: Sequence[RunRecord],
    held: pd.DataFrame | None,
    out: Path,
    n_test: int,
    eval_seed: int,
    backend: str,
    workers: int | None,
    final: pd.DataFrame,
) -> pd.DataFrame:
    """Each best's metrics, descriptors and label per test set (``behaviour.csv``): ``training_maze``
    on the ``n_test`` unseen episodes of ``test.csv`` (scored again for the descriptors ``test.csv``
    lacks; its fitness must equal ``final.csv``'s ``test_fitness``), ``held_out_mazes`` the mean of
    ``held``'s mazes (equal episodes each).

    Raises:
        ValueError: When the training-maze fitness of a best differs from ``final.csv``'s.
    """
    labels = [
        {**_best_label(r), "test_set": "training_maze", "mazes": 1, "episodes": n_test} for r in records
    ]
    key = [*BEST_KEY, "test_set", "mazes", "episodes"]
    wanted = pd.DataFrame(labels, columns=key)
    keep = _cached(out / "behaviour.csv", key, wanted)
    have = set(keep[key].astype(str).itertuples(index=False, name=None))
    todo = [
        (lab, r.config.scene, tuple(r.controller.table), 0)
        for r, lab in zip(records, labels, strict=True)
        if tuple(str(lab[k]) for k in key) not in have
    ]
    if todo:
        say(f"conclusive: {len(todo)} bests' behaviour on {n_test} unseen episodes")
    new = pd.DataFrame(_score(todo, n_test, eval_seed, backend, workers))
    parts = [f for f in (keep, new) if len(f)]
    train = wanted.merge(pd.concat(parts, ignore_index=True), on=key, how="left")
    check = train.merge(final[["arm", "budget", "seed", "test_fitness"]], on=["arm", "budget", "seed"])
    gap = (check["fitness"] - check["test_fitness"]).abs().max() if len(check) else 0.0
    if not gap <= 1e-6:
        raise ValueError(f"training-maze fitness differs from final.csv's test_fitness by up to {gap}")
    frames = [train]
    if held is not None and len(held):
        agg = {c: "mean" for c in MEANS} | {"episodes": "sum", "failed": "sum", "maze": "count"}
        h = held.groupby(BEST_KEY, sort=False).agg(agg).reset_index().rename(columns={"maze": "mazes"})
        h["test_set"] = "held_out_mazes"
        h["label"] = [label(row) for row in h[list(DESCRIPTOR_COLUMNS)].to_dict(orient="records")]
        frames.append(h)
    frame = pd.concat(frames, ignore_index=True)[[*key, *MEANS, "failed", "label"]]
    frame.to_csv(out / "behaviour.csv", index=False)
    return frame


Row = tuple[str, str, str, str, str, Comparison]
"""A held-out comparison: (budget, claim, test set, metric, role, comparison)."""


def comparisons_held_out(
    behaviour: pd.DataFrame, budgets: Sequence[str], study: str = "conclusive"
) -> list[Row]:
    """Each claim of ``study``'s paired comparison on each test set of ``behaviour``: (budget, claim,
    test set, metric, role, comparison) for :data:`HELD_OUT_METRICS`; a claim short of pairs is
    skipped."""
    rows: list[Row] = []
    for b in budgets:
        sub = behaviour[behaviour["budget"] == b]
        for c in study_claims(b, study):
            a, bb = paired_by(sub[sub["test_set"] == "training_maze"], "fitness", "arm", c.a, c.b)
            if int(np.sum(np.isfinite(a) & np.isfinite(bb))) < MIN_PAIRS:
                continue
            for test_set in TEST_SETS:
                part = sub[sub["test_set"] == test_set]
                if not len(part):
                    continue
                for col, role, direction in HELD_OUT_METRICS:
                    x, y = paired_by(part, col, "arm", c.a, c.b)
                    comp = compare(
                        x, y, paired=True, direction=direction or c.direction, names=(c.a, c.b), metric=col
                    )
                    rows.append((b, c.key, test_set, col, role, comp))
    return rows


def comparisons_held_out_frame(rows: Sequence[Row]) -> pd.DataFrame:
    """``comparisons_held_out.csv``: the columns of ``comparisons.csv`` with ``test_set`` after ``role``."""
    return pd.DataFrame(
        [
            {"budget": b, "claim": k, "metric": m, "role": role, "test_set": t, **comparison_row(c)}
            for b, k, t, m, role, c in rows
        ]
    )


def _f(v: float | None) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:+.1f}"


def _ci(c: Comparison) -> str:
    """Difference, bootstrap interval (and the t interval where the small-n verdict takes it), verdict."""
    text = f"{_f(c.difference)} [{_f(c.ci.low)}, {_f(c.ci.high)}]"
    if c.verdict_from == "t" and c.t_ci is not None:
        text += f" (t [{_f(c.t_ci.low)}, {_f(c.t_ci.high)}])"
    return f"{text} **{c.verdict}**"


def held_out_part(
    behaviour: pd.DataFrame,
    rows: Sequence[Row],
    held: pd.DataFrame,
    n_mazes: int,
    n_episodes: int,
    evolved: str,
) -> list[str]:
    """The summary's "Held-out mazes" section: the arena seeds, each arm's fitness on each test set,
    and each claim's primary comparison on both, with a computed sentence per claim."""
    if not n_mazes or not len(held):
        return []
    seeds = ", ".join(str(int(s)) for s in dict.fromkeys(held["arena_seed"]))
    lines = [
        "## Held-out mazes",
        "",
        f"Each best is also tested in {n_mazes} mazes it never trained in (arena seeds {seeds}: "
        "`held_out_arena_seeds` of the episodes' root seed, every one at least 2^20, so never a training "
        f"maze), {n_episodes} episodes each, in the {evolved} fidelity (`held_out.csv`, one row per best "
        "and maze; per best and test set in `behaviour.csv`; comparisons in `comparisons_held_out.csv`). "
        "The training maze's column is the same unseen episodes as above.",
        "",
    ]
    train = behaviour[behaviour["test_set"] == "training_maze"]
    per = behaviour.pivot_table(index=["budget", "arm"], columns="test_set", values="fitness", sort=False)
    lines += md_table(
        ["budget", "arm", "bests", "training maze", "held-out mazes", "held-out - training"],
        [
            [
                b,
                a,
                int(((train["budget"] == b) & (train["arm"] == a)).sum()),
                f"{r['training_maze']:.1f}",
                f"{r['held_out_mazes']:.1f}",
                _f(r["held_out_mazes"] - r["training_maze"]),
            ]
            for (b, a), r in per.iterrows()
        ],
    )
    lines += ["", "Each claim's primary metric on both test sets (difference a - b [95% CI], verdict):", ""]
    prim = {(b, k, t): c for b, k, t, m, role, c in rows if role == "primary"}
    table, sentences = [], []
    for b, k, t in prim:
        if t != "training_maze" or (b, k, "held_out_mazes") not in prim:
            continue
        tr, ho = prim[(b, k, t)], prim[(b, k, "held_out_mazes")]
        table.append(
            [
                f"`{k}`",
                f"n = {tr.n_a}",
                _ci(tr),
                _ci(ho),
            ]
        )
        same = "the same verdict" if tr.verdict == ho.verdict else "the verdict **differs**"
        sentences.append(
            f"- `{k}`: training maze **{tr.verdict}**, held-out mazes **{ho.verdict}**: {same} in mazes "
            "never trained in."
        )
    lines += md_table(["claim", "pairs", "training maze", "held-out mazes"], table)
    return [*lines, "", *sentences, ""]
