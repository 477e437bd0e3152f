"""The sections of the conclusive study's ``summary.md`` on its bests and runs (docs/decisions.md D12.9;
module split: D24.2): the re-score in the other fidelity and under another collision rule, the
scale budget against the paper's, how the bests move, and the runs. Each part is a list of
markdown lines; :func:`studies.conclusive_summary.summary` joins them."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.comparisons import Comparison
from studies.common.output import md_table, provenance_md
from studies.conclusive_plan import RESCORE


def num(v: Any, d: int = 1) -> str:
    """``v`` with ``d`` decimals (:func:`mkalpha_mj.analysis.stats.fmt`): ``n/a (undefined)`` when it is
    ``None`` or not finite."""
    return stats.fmt(None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v), d)


def _models_part(evolved: str, study: str = "conclusive") -> list[str]:
    """What the re-score means, for runs evolved in ``evolved`` (the conclusive study's wheeled
    analysis also points to its planar one)."""
    if evolved == "planar":
        return [
            "Where the two models part is measured in `logs/planar_walls/` "
            "(`python studies/planar_walls.py`): the planar chassis, free in the plane, slides further "
            "along a wall it pushes against than the robot on two wheels, and the bests evolved in it push "
            "into walls for most of their decisions. The primary verdicts above stay as declared (planar "
            "test fitness); where the wheeled re-score does not confirm one, that verdict is a property of "
            "the planar model, not evidence about the robot."
        ]
    text = (
        "These runs evolve in the wheeled reference model itself, so their primary verdicts need no "
        "re-score to stand; the planar column shows how the planar model would rank the same "
        "wheeled-evolved bests."
    )
    if study == "conclusive":
        text += " The planar-evolved runs of the same plan are analysed in `logs/conclusive/summary.md`."
    return [text]


def rescore_part(
    final: pd.DataFrame,
    comps: Mapping[str, Sequence[tuple[str, str, str, Comparison]]],
    budget: str,
    evolved: str,
    study: str,
) -> list[str]:
    """The section on the bests at ``budget`` re-scored in the other fidelity (``final.csv``'s
    ``<other>_*`` columns): the two fidelities' correlation and means per arm, and whether each
    claim's verdict holds there; none with fewer than 3 runs or a run not re-scored."""
    other = RESCORE[evolved]
    sub = final[final["budget"] == budget]
    rescored = f"{other}_fitness"
    if not (len(sub) > 2 and sub[rescored].notna().all()):
        return []
    rho = float(sub[["test_fitness", rescored]].corr(method="spearman").iloc[0, 1])
    lines = [
        f"## {evolved.capitalize()} training, {other} re-scoring",
        "",
        f"Across the {len(sub)} runs at `{budget}`, Spearman correlation of the bests' {evolved} and "
        f"{other} "
        f"test fitness: {rho:.2f}. Mean test fitness per arm, {evolved} / {other}:",
        "",
    ]
    lines += md_table(
        ["arm", evolved, other, f"{other} - {evolved}"],
        [
            [
                a,
                num(g["test_fitness"].mean()),
                num(g[rescored].mean()),
                num((g[rescored] - g["test_fitness"]).mean()),
            ]
            for a, g in sub.groupby("arm", sort=False)
        ],
    )
    lines += [
        "",
        f"Does each claim's verdict hold when its bests are re-scored in the {other} model?",
        "",
    ]
    for key, col, _, c in comps.get(budget, []):
        if col != rescored:
            continue
        first = next(x for k, m, _, x in comps[budget] if k == key and m == "test_fitness")
        same = "holds" if first.verdict == c.verdict else "does **not** hold"
        lines.append(
            f"- `{key}`: {evolved} **{first.verdict}** ({num(first.difference)}), {other} "
            f"**{c.verdict}** ({num(c.difference)} [{num(c.ci.low)}, {num(c.ci.high)}]): the {evolved} "
            f"verdict {same}."
        )
    return [*lines, "", *_models_part(evolved, study), ""]


def rules_part(
    comps: Mapping[str, Sequence[tuple[str, str, str, Comparison]]],
    final: pd.DataFrame,
    budgets: Sequence[str],
    rule: str,
    other: str,
    evolved: str,
) -> list[str]:
    """The section on the same bests with collisions counted by the ``other`` rule, on the same test
    episodes (``final.csv``'s ``<other>_*`` columns; docs/collision-rule.md): per budget and arm the
    mean fitness and collisions under both rules, and whether each claim's verdict under ``rule``
    (the runs' own) holds under ``other``."""
    col = f"{other}_fitness"
    if col not in final or not final[col].notna().any():
        return []
    lines = [
        f"## The `{rule}` rule against the `{other}` rule",
        "",
        f"The runs count collisions by the `{rule}` rule; every best is re-scored with the `{other}` rule "
        f"on the same unseen episodes in the {evolved} fidelity (`test_{other}.csv`; `final.csv` columns "
        f"`{other}_*`): the same moves, only the count differs (docs/collision-rule.md). Mean per arm:",
        "",
    ]
    lines += md_table(
        [
            "budget",
            "arm",
            f"fitness, `{rule}`",
            f"fitness, `{other}`",
            f"collisions, `{rule}`",
            f"collisions, `{other}`",
        ],
        [
            [
                b,
                a,
                num(g["test_fitness"].mean()),
                num(g[col].mean()),
                num(g["test_collisions"].mean()),
                num(g[f"{other}_collisions"].mean()),
            ]
            for (b, a), g in final.groupby(["budget", "arm"], sort=False)
        ],
    )
    lines += [
        "",
        f"Does each claim's verdict hold when its collisions are counted by the `{other}` rule?",
        "",
    ]
    for b in budgets:
        rows = comps.get(b, [])
        for key, metric, _, c in rows:
            if metric != col:
                continue
            first = next(x for k, m, _, x in rows if k == key and m == "test_fitness")
            same = "holds" if first.verdict == c.verdict else "does **not** hold"
            lines.append(
                f"- `{key}` (`{b}`): `{rule}` **{first.verdict}** ({num(first.difference)}), `{other}` "
                f"**{c.verdict}** ({num(c.difference)} [{num(c.ci.low)}, {num(c.ci.high)}]): the `{rule}` "
                f"verdict {same}."
            )
    return [*lines, ""]


def budgets_part(final: pd.DataFrame, short: str = "scale", long: str = "paper") -> list[str]:
    """The same seeds at 200 GE and at the paper's 1000 GE (docs/decisions.md D12.7): does the longer search
    change the best? Per arm and seed, training and test fitness at both budgets (a paper-budget run
    repeats its scale run's first 10,000 evaluations, so the difference is what the last 800 GE add)."""
    per = final.set_index(["arm", "seed", "budget"])
    rows = []
    for (arm, seed), _ in final[final["budget"] == long].groupby(["arm", "seed"], sort=False):
        if (arm, seed, short) not in per.index:
            continue
        s, p = per.loc[(arm, seed, short)], per.loc[(arm, seed, long)]
        same = "yes" if str(s.get("table", "")) == str(p.get("table", "")) != "" else "no"
        rows.append(
            [
                arm,
                seed,
                num(s["train_fitness"]),
                num(p["train_fitness"]),
                num(s["test_fitness"]),
                num(p["test_fitness"]),
                num(p["test_fitness"] - s["test_fitness"]),
                same,
            ]
        )
    if not rows:
        return []
    return [
        f"## `{short}` (200 GE) against `{long}` (the paper's 1000 GE), same seeds",
        "",
        f"Each `{long}` run starts as its seed's `{short}` run and searches 800 GE more; its best is "
        "tested on the same unseen episodes.",
        "",
        *md_table(
            [
                "arm",
                "seed",
                f"training, {short}",
                f"training, {long}",
                f"test, {short}",
                f"test, {long}",
                f"test, {long} - {short}",
                "same best table",
            ],
            rows,
        ),
        "",
    ]


def moves_part(final: pd.DataFrame, test: pd.DataFrame, budget: str, evolved: str) -> list[str]:
    """How the bests at ``budget`` and the reference tables move on the test episodes (in ``evolved``),
    mean over seeds: fitness, area, collisions, contact, path."""
    sub = final[final["budget"] == budget]
    lines = [f"## How the bests move (test episodes, {evolved}; mean over seeds)", ""]
    mcols = [
        "test_fitness",
        "test_area_cells",
        "test_forward_area_cells",
        "test_collisions",
        "test_contact_share",
        "test_collisions_per_100_cells",
        "test_collisions_per_m",
        "test_path_m",
    ]
    mrows = [
        [a, *[num(g[c].mean(), 2 if "share" in c or "per_m" in c else 1) for c in mcols]]
        for a, g in sub.groupby("arm", sort=False)
    ]
    ref = test[(test["name"] != "best") & (test["fidelity"] == evolved)]
    for (arm, name), g in ref.groupby(["arm", "name"], sort=False):
        vals = [
            g["fitness"].mean(),
            g["area_cells"].mean(),
            g["forward_area_cells"].mean(),
            g["collisions"].mean(),
            g["contact_share"].mean(),
            g["collisions_per_100_cells"].mean(),
            g["collisions_per_m"].mean(),
            g["path_m"].mean(),
        ]
        mrows.append(
            [
                f"{name} ({arm.removeprefix('ref_')})",
                *[num(v, 2 if i in (4, 6) else 1) for i, v in enumerate(vals)],
            ]
        )
    lines += md_table(
        [
            "controller",
            "fitness",
            "area",
            "forward area",
            "collisions",
            "bumper contact",
            "coll. / 100 cells",
            "coll. / m",
            "path (m)",
        ],
        mrows,
    )
    lines.append("")
    return lines


def runs_part(final: pd.DataFrame, study: str, argv: Sequence[str] | None, seconds: float) -> list[str]:
    """The runs' section: wall times, and per arm and budget training, validation and test fitness."""
    walls = final["wall_s"].dropna()
    lines = [
        "",
        "## Runs",
        "",
        f"{len(final)} finished runs; wall time per run {num(walls.mean(), 0)} s on average, "
        f"{num(walls.sum() / 3600, 2)} h in all on this 2-core machine, shared with other work (each "
        "run's backend and workers are in its run_info.json)."
        if len(walls)
        else f"{len(final)} finished runs.",
        "",
    ]
    if final["validation_fitness"].notna().any():
        lines += [
            "Training fitness is the final best on the run's training episodes: the 10 fixed ones of the "
            "paper's protocol, or, for a `_resampled` arm, the last generation equivalent's fresh ones; "
            "its reported best is the validation champion, whose fitness on the held-out validation "
            "episodes is the validation column (the figure that arm reports). Training minus test is "
            "how much the training episodes flatter a best.",
            "",
        ]
    lines += md_table(
        [
            "arm",
            "budget",
            "runs",
            "training fitness",
            "validation fitness",
            "test fitness",
            "training - test",
            "cache hit rate",
            "wall s (mean)",
        ],
        [
            [
                a,
                b,
                len(g),
                num(g["train_fitness"].mean()),
                num(g["validation_fitness"].mean()) if g["validation_fitness"].notna().any() else "-",
                num(g["test_fitness"].mean()),
                num((g["train_fitness"] - g["test_fitness"]).mean()),
                f"{g['cache_hit_rate'].mean():.0%}",
                num(g["wall_s"].mean(), 0),
            ]
            for (a, b), g in final.groupby(["arm", "budget"], sort=False)
        ],
    )
    from studies.registry import SPECS

    spec = SPECS.get(study)
    script = spec.command.split()[1] if spec is not None else ""  # its command file (rerun_blocked.py)
    lines.append(provenance_md(study, argv, seconds, script))
    return lines
