"""The conclusive study's figure and ``summary.md`` (docs/decisions.md D12.9: each claim with its primary
metric, test, interval, effect size and verdict; every secondary table; how long it took)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.comparisons import Comparison, holm
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from studies.claims import behaviour_text
from studies.common.output import (
    PAPER_AREA,
    md_table,
    open_settings,
    provenance_md,
    save_figure,
)
from studies.conclusive_plan import FIDELITY, PROTOCOL, RESCORE, RUN_ARMS, SEARCH, Seeds, seed_list
from studies.conclusive_tables import MIN_PAIRS, START_METHODS, metric_text, study_claims


def figure(
    final: pd.DataFrame,
    sweep: pd.DataFrame,
    budget: str,
    out: Path,
    fmt: str,
    evolved: str = FIDELITY,
    stem: str = "conclusive",
) -> Path:
    """Test fitness of every seed's best per arm (seeds joined across arms), and the weight sweep
    (``<out>/<stem>.<fmt>``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    sub = final[final["budget"] == budget]
    arms = [a for a in RUN_ARMS if a in set(sub["arm"])]
    wide = sub.pivot_table(index="seed", columns="arm", values="test_fitness")
    for _, row in wide.iterrows():
        ax.plot(range(len(arms)), [row.get(a, np.nan) for a in arms], color="0.8", lw=0.8, zorder=1)
    for i, a in enumerate(arms):
        v = sub[sub["arm"] == a]["test_fitness"]
        ax.scatter(np.full(len(v), i), v, s=18, zorder=2)
        ax.errorbar(
            i + 0.15, v.mean(), yerr=v.std(ddof=1) if len(v) > 1 else 0, fmt="k_", capsize=4, zorder=3
        )
    ax.set_xticks(range(len(arms)), arms, rotation=15)
    ax.set_ylabel(f"fitness on {int(sub['n_test'].iloc[0]) if len(sub) else 0} unseen episodes ({evolved})")
    ax.set_title(f"each seed's best at budget {budget} (grey: one seed)")
    for claim, g in sweep.groupby("claim", sort=False):
        bx.errorbar(
            g["collision_weight"],
            g["difference"],
            yerr=[g["difference"] - g["ci_low"], g["ci_high"] - g["difference"]],
            marker="o",
            capsize=3,
            label=claim,
        )
    bx.axhline(0, color="k", lw=0.8)
    bx.set_xscale("log", base=2)
    bx.set_xlabel("collision weight in the re-scored fitness (evolved at 10)")
    bx.set_ylabel("mean difference a - b, 95% CI")
    bx.legend(fontsize=8)
    bx.set_title("the claims re-scored by collision weight")
    fig.tight_layout()
    path = save_figure(fig, out, stem, fmt)
    plt.close(fig)
    return path


TITLE = "# Study: the conclusive runs (docs/decisions.md D12; paper §5, §6, §7)"
"""The first line of the conclusive study's ``summary.md``."""


def _f(v: Any, d: int = 1) -> str:
    return stats.fmt(None if v is None or (isinstance(v, float) and not math.isfinite(v)) else float(v), d)


def _comp_cells(c: Comparison) -> list[str]:
    ci = f"[{_f(c.ci.low)}, {_f(c.ci.high)}]" if c.ci.defined else "n/a"
    if c.verdict_from == "t" and c.t_ci is not None:  # small n: the verdict's wider t interval too
        ci += f" (t [{_f(c.t_ci.low)}, {_f(c.t_ci.high)}])"
    return [
        f"{_f(c.mean_a)} vs {_f(c.mean_b)} (n = {c.n_a})",
        f"{_f(c.difference)} {ci}",
        stats.fmt_p(c.test.pvalue),
        stats.fmt_p(c.rank_test.pvalue),
        _f(c.effect, 2),
        _f(c.a12, 2),
        f"**{c.verdict}**",
    ]


def _behaviour_cell(behaviour: pd.DataFrame, budget: str, c: Comparison) -> str:
    """Both arms' bests' labels and mean contact share on the training maze (``behaviour.csv``)."""
    sub = behaviour[(behaviour["budget"] == budget) & (behaviour["test_set"] == "training_maze")]
    return f"`{c.a}` {behaviour_text(sub, c.a)}; `{c.b}` {behaviour_text(sub, c.b)}"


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
                _f(g["test_fitness"].mean()),
                _f(g[col].mean()),
                _f(g["test_collisions"].mean()),
                _f(g[f"{other}_collisions"].mean()),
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
                f"- `{key}` (`{b}`): `{rule}` **{first.verdict}** ({_f(first.difference)}), `{other}` "
                f"**{c.verdict}** ({_f(c.difference)} [{_f(c.ci.low)}, {_f(c.ci.high)}]): the `{rule}` "
                f"verdict {same}."
            )
    return [*lines, ""]


FEW_PAIRS = 5
"""At this many pairs or fewer the summary says how often the interval rule fires with no effect."""


def _few_pairs_note(prim: Sequence[Comparison]) -> list[str]:
    """A caveat for claims with few pairs: the paired percentile bootstrap of n pairs excludes 0
    whenever all n differences share a sign, which with no effect (differences symmetric about 0)
    happens with probability 2 * 0.5**n = 1/2**(n-1) (n = 3: 1 in 4), a lower bound of the rule's
    false-verdict rate; below :data:`~mkalpha_mj.analysis.stats.SMALL_N` pairs the verdict therefore uses the
    wider of the bootstrap and t intervals (docs/collision-rule.md, "Small-n verdicts")."""
    ns = sorted({c.n_a for c in prim if 2 <= c.n_a <= FEW_PAIRS})
    if not ns:
        return []
    chances = ", ".join(f"n = {n}: 1 in {2 ** (n - 1)}" for n in ns)
    return [
        "",
        "Few pairs: with n pairs the paired percentile bootstrap interval excludes 0 whenever all n "
        "differences share a sign, so with no effect it gives a verdict at least 2^(1-n) of the time "
        f"({chances}); the verdict is therefore taken from the wider of that interval and the paired "
        "t interval, and the Holm-adjusted paired t p-value beside it is the test.",
    ]


def _budgets_part(final: pd.DataFrame, short: str = "scale", long: str = "paper") -> list[str]:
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
                _f(s["train_fitness"]),
                _f(p["train_fitness"]),
                _f(s["test_fitness"]),
                _f(p["test_fitness"]),
                _f(p["test_fitness"] - s["test_fitness"]),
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


def summary(
    out: Path,
    *,
    final: pd.DataFrame,
    test: pd.DataFrame,
    comps: dict[str, list[tuple[str, str, str, Comparison]]],
    sweep: pd.DataFrame,
    cells: pd.DataFrame,
    ceiling: pd.DataFrame,
    methods: pd.DataFrame,
    ga: pd.DataFrame | None,
    seeds: dict[str, dict[str, list[int]]],
    plan_seeds: Mapping[str, Seeds],
    budget: str,
    config: EvolutionConfig,
    argv: Sequence[str] | None,
    seconds: float,
    evolved: str = FIDELITY,
    behaviour: pd.DataFrame | None = None,
    held_out: Sequence[str] = (),
    study: str = "conclusive",
    title: str = TITLE,
    arms: Sequence[str] = tuple(RUN_ARMS),
    rule: str | None = None,
    notes: Sequence[str] = (),
    rule_part: Sequence[str] = (),
) -> str:
    """``summary.md``: the claims with their statistics, then every secondary table (runs evolved in
    ``evolved``, re-scored in the other fidelity); ``behaviour`` (``behaviour.csv``) adds each arm's
    bests' labels to the claims' table, ``held_out`` is the held-out mazes' section.

    A variant of the study (``studies/rerun.py``) names its ``study`` (claims and provenance),
    ``title``, planned ``arms`` (the search and protocol clauses of the opening paragraph name only
    arms it runs), collision ``rule`` (named in the opening paragraph when given), ``notes`` (lines
    after it) and ``rule_part`` (its section on the re-score under another rule, :func:`rules_part`,
    after the fidelity re-score); a ``ga`` of ``None`` leaves the sensor GA's alignment out."""
    other = RESCORE[evolved]
    model = {
        "planar": "the **planar** fidelity (validated in `logs/fidelity/`)",
        "wheeled": "the **wheeled** fidelity (the reference model: MuJoCo wheels on a floor)",
    }
    n_test = int(final["n_test"].max()) if len(final) else 0
    done = "; ".join(
        f"budget `{b}`: "
        + ", ".join(f"`{a}` {len(s)}" for a, s in per_arm.items())
        + f" of {len(seed_list(plan_seeds[b]))}"
        for b, per_arm in seeds.items()
    )
    strong = (
        "; the `_strong` arms instead run our stronger search, clearly "
        "not the paper's: population 100, reseeding after 200 evaluations without a new best, no two "
        "members with the same table"
        if any(a in SEARCH for a in arms)
        else ""
    )
    resampled = (
        "; the `_resampled` arm instead runs our protocol, also clearly not the "
        "paper's: 10 fresh training episodes every generation equivalent, and the reported best is the "
        "validation champion, chosen on held-out validation episodes, never on test ones"
        if any(a in PROTOCOL for a in arms)
        else ""
    )
    counted = f", collisions counted by the `{rule}` rule (docs/collision-rule.md)" if rule else ""
    lines = [
        title,
        "",
        f"Finished runs per arm: {done}. A claim pairs the seeds both its arms finished (its `n` below). "
        f"Every run evolves in {model[evolved]} with the paper's "
        "search (Table 3: population 50, tournaments, subtree crossover and mutation, reseeding after 1000 "
        f"evaluations without a new best{strong}) and the paper's training protocol (10 fixed "
        f"episodes of 600 decisions per evaluation{resampled}){counted}; "
        f"each seed's best is tested on **{n_test} unseen maze episodes** "
        f"(seed purpose `evaluate`, never trained on) in the {evolved} fidelity and **re-scored in the "
        f"{other}** fidelity on the same episodes. Seeds pair across arms: seed *s* gives every "
        "paper-protocol arm the same training episodes, and every arm the same test episodes.",
        "",
        *notes,
        "## Primary metrics (stated in `config.json` before any number)",
        "",
    ]
    for c in study_claims(None, study):
        lines.append(
            f"- **{c.key}**: {c.text}. Primary metric: {metric_text(c, evolved)}; claim: `{c.a}` "
            f"{'above' if c.direction == 'greater' else 'below'} `{c.b}`; paired by {c.pairing}."
        )
    lines += ["", "Settings the paper leaves open, with the values used:", "", *open_settings(config), ""]
    head = [
        "claim",
        "metric",
        "a vs b (means)",
        "difference [95% CI]",
        "p (paired t)",
        "p (Wilcoxon)",
        "dz",
        "A12",
        "verdict",
    ]
    for b in plan_seeds:
        rows = comps.get(b, [])
        prim = [r for r in rows if r[2] == "primary"]
        if prim:
            adjusted = holm([r[3].test.pvalue for r in prim])
            lines += [f"## Claims at budget `{b}`", ""]
            lines += md_table(
                [
                    *head[:-1],
                    f"p (Holm, {len(prim)} claim{'' if len(prim) == 1 else 's'})",
                    head[-1],
                    *(["bests' behaviour, training maze (a; b)"] if behaviour is not None else []),
                ],
                [
                    [
                        key,
                        col,
                        *_comp_cells(c)[:-1],
                        stats.fmt_p(p),
                        _comp_cells(c)[-1],
                        *([_behaviour_cell(behaviour, b, c)] if behaviour is not None else []),
                    ]
                    for (key, col, _, c), p in zip(prim, adjusted, strict=True)
                ],
            )
            lines += _few_pairs_note([c for _, _, _, c in prim])
            lines += [
                "",
                f"Secondary metrics at budget `{b}` (not in the Holm family; each row's verdict in the "
                "direction that favours `a`):",
                "",
            ]
            lines += md_table(
                head, [[key, col, *_comp_cells(c)] for key, col, kind, c in rows if kind == "secondary"]
            )
            lines.append("")
        missing = [c for c in study_claims(b, study) if c.key not in {r[0] for r in prim}]
        if missing:
            lines += [
                f"Not computed at budget `{b}` (fewer than {MIN_PAIRS} seeds with both arms finished): "
                + ", ".join(f"`{c.key}` (`{c.a}`, `{c.b}`)" for c in missing)
                + ".",
                "",
            ]
    lines += [
        "Verdict (interval rule, `mkalpha_mj.analysis.stats.verdict`): **agrees** when the paired "
        "bootstrap 95% "
        "interval of the mean difference (10,000 resamples) excludes 0 in the claimed direction, "
        "**disagrees** when it excludes 0 in the other, **inconclusive** otherwise; p-values are "
        "given beside it. Below 6 pairs the verdict is taken from the wider of that interval and the "
        "paired t 95% interval (shown as `t [...]` where it is the wider; docs/collision-rule.md, "
        '"Small-n verdicts").',
        "",
    ]
    sub = final[final["budget"] == budget]
    rescored = f"{other}_fitness"
    if len(sub) > 2 and sub[rescored].notna().all():
        rho = float(sub[["test_fitness", rescored]].corr(method="spearman").iloc[0, 1])
        lines += [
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
                    _f(g["test_fitness"].mean()),
                    _f(g[rescored].mean()),
                    _f((g[rescored] - g["test_fitness"]).mean()),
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
                f"- `{key}`: {evolved} **{first.verdict}** ({_f(first.difference)}), {other} **{c.verdict}** "
                f"({_f(c.difference)} [{_f(c.ci.low)}, {_f(c.ci.high)}]): the {evolved} verdict {same}."
            )
        lines += ["", *_models_part(evolved, study), ""]
    lines += list(rule_part)
    lines += list(held_out)
    lines += _budgets_part(final)
    lines += [f"## How the bests move (test episodes, {evolved}; mean over seeds)", ""]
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
        [a, *[_f(g[c].mean(), 2 if "share" in c or "per_m" in c else 1) for c in mcols]]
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
                *[_f(v, 2 if i in (4, 6) else 1) for i, v in enumerate(vals)],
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
    if len(ceiling):
        lines += [
            "## The ceiling: hill climbing from the GP's best (docs/decisions.md D12.1)",
            "",
            "First-improvement hill climbing over one-entry table changes (`mkalpha evolve climb`), on the "
            "GP run's own training episodes, from the hand rule, that seed's GP best (on the paper layout "
            "also its NN best) and random tables. A "
            "positive "
            "gap is fitness the GP left on the table.",
            "",
        ]
        lines += md_table(
            [
                "GP arm",
                "seeds",
                "GP train",
                "climb train",
                "train gap",
                "GP test",
                "climb test",
                "test gap",
                "climbs ending at a local optimum",
            ],
            [
                [
                    a,
                    len(g),
                    _f(g["gp_train_fitness"].mean()),
                    _f(g["climb_train_fitness"].mean()),
                    _f(g["train_gap"].mean()),
                    _f(g["gp_test_fitness"].mean()),
                    _f(g["climb_test_fitness"].mean()),
                    _f(g["test_gap"].mean()),
                    f"{int(g['climb_local_optimum'].sum())}/{len(g)}",
                ]
                for a, g in ceiling.groupby("gp_arm", sort=False)
            ],
        )
        lines.append("")
    if len(methods):
        lines += _methods_part(methods, config.evaluations)
    lines += [
        "## Sensitivity to the collision weight (docs/decisions.md D12.6)",
        "",
        "The same bests and test episodes, fitness re-scored as `area - w * collisions` (evolution used "
        "w = 10; "
        "this re-scores, it does not re-evolve):",
        "",
    ]
    lines += md_table(
        ["w", "claim", "a vs b", "difference [95% CI]", "dz", "verdict"],
        [
            [
                f"{r.collision_weight:g}",
                r.claim,
                f"{_f(r.mean_a)} vs {_f(r.mean_b)}",
                f"{_f(r.difference)} [{_f(r.ci_low)}, {_f(r.ci_high)}]",
                _f(r.dz, 2),
                f"**{r.verdict}**",
            ]
            for r in sweep.itertuples()
        ],
    )
    lines += [
        "",
        f"## Area at other cell sizes (docs/decisions.md D12.6; the paper's best covers {PAPER_AREA}, "
        "unit not given)",
        "",
    ]
    lines += md_table(
        ["arm", "cell (cm)", "mean area of the bests", "sd", "largest", "paper"],
        [[r.arm, r.cell_cm, _f(r.mean), _f(r.sd), _f(r.max), r.paper] for r in cells.itertuples()],
    )
    if ga is not None:
        lines += _ga_part(ga)
    lines += _runs_part(final, study, argv, seconds)
    return "\n".join(lines)


def _ga_part(ga: pd.DataFrame) -> list[str]:
    """The sensor GA's region alignment (docs/decisions.md D12.6): each variant's best and tied optima."""
    lines = [
        "",
        "## The sensor GA's region alignment (docs/decisions.md D12.6)",
        "",
        "Region 0 (forward, 45 degrees) starting at -22.5 degrees (centred on forward: our default) or "
        "at 0 (starting at forward). Every tied exact optimum is listed in `ga_alignment.csv`.",
        "",
    ]
    g1 = ga.drop_duplicates(["region_start_deg", "variant"])
    lines += md_table(
        [
            "region 0 starts at",
            "variant",
            "GA best",
            "reached the optimum",
            "tied optima",
            "first optima",
            "paper's genome optimal",
        ],
        [
            [
                f"{r.region_start_deg:g}",
                r.variant,
                f"`{r.ga_best}`",
                r.ga_reached_optimum,
                r.tied_optima,
                ", ".join(
                    f"`{x}`"
                    for x in ga[(ga.region_start_deg == r.region_start_deg) & (ga.variant == r.variant)][
                        "optimum"
                    ].head(3)
                ),
                r.paper_genome_optimal,
            ]
            for r in g1.itertuples()
        ],
    )
    return lines


def _runs_part(final: pd.DataFrame, study: str, argv: Sequence[str] | None, seconds: float) -> list[str]:
    """The runs' section: wall times, and per arm and budget training, validation and test fitness."""
    walls = final["wall_s"].dropna()
    lines = [
        "",
        "## Runs",
        "",
        f"{len(final)} finished runs; wall time per run {_f(walls.mean(), 0)} s on average, "
        f"{_f(walls.sum() / 3600, 2)} h in all on this 2-core machine, shared with other work (each "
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
                _f(g["train_fitness"].mean()),
                _f(g["validation_fitness"].mean()) if g["validation_fitness"].notna().any() else "-",
                _f(g["test_fitness"].mean()),
                _f((g["train_fitness"] - g["test_fitness"]).mean()),
                f"{g['cache_hit_rate'].mean():.0%}",
                _f(g["wall_s"].mean(), 0),
            ]
            for (a, b), g in final.groupby(["arm", "budget"], sort=False)
        ],
    )
    lines.append(provenance_md(study, argv, seconds))
    return lines


def _methods_part(methods: pd.DataFrame, gp_evaluations: int) -> list[str]:
    """Each method's gap to the best table its seed's climbs found (docs/decisions.md D12.1), mean over seeds
    (and over random starts), on training and on the test episodes."""
    per_seed = methods.groupby(["gp_arm", "seed"])["evaluations"].sum()
    spent = f"{int(per_seed.min()):,}"
    if per_seed.max() != per_seed.min():
        spent += f" to {int(per_seed.max()):,}"
    lines = [
        "Each method's gap to the best table found (`ceiling_methods.csv`): per layout, the mean over "
        "seeds of the best table of all that seed's climbs minus each start (a start's own climb may "
        "end below the best; random starts are first averaged within their seed). The climbs of one "
        f"seed spent {spent} evaluations in all, counted as the GP counts its {gp_evaluations:,} "
        "(one evaluation: one table on the run's 10 training episodes, cache hits included). Random "
        "starts are not tested.",
        "",
    ]
    cols = [
        "start_train_fitness",
        "climbed_train_fitness",
        "best_train_fitness",
        "train_gap",
        "start_test_fitness",
        "best_test_fitness",
        "test_gap",
    ]
    order = {m: i for i, m in enumerate(START_METHODS)}
    arms = list(dict.fromkeys(methods["gp_arm"]))
    rows = []
    for (arm, method), g in sorted(
        methods.groupby(["gp_arm", "method"], sort=False),
        key=lambda kv: (arms.index(kv[0][0]), order.get(kv[0][1], len(order))),
    ):
        m = g.groupby("seed")[cols].mean().mean()  # a seed's random starts count once
        rows.append([arm, method, len(g), *(_f(m[c]) if pd.notna(m[c]) else "-" for c in cols)])
    lines += md_table(
        [
            "layout (GP arm)",
            "start",
            "climbs",
            "start train",
            "its climb ends",
            "best found, train",
            "gap, train",
            "start test",
            "best found, test",
            "gap, test",
        ],
        rows,
    )
    lines.append("")
    return lines
