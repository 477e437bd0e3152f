"""The conclusive study's figure and ``summary.md`` (docs/decisions.md D12.9: each claim with its primary
metric, test, interval, effect size and verdict; every secondary table; how long it took). This module
holds the figure, the opening and the claims; the secondary sections are in
:mod:`studies.conclusive_parts` and :mod:`studies.conclusive_check_parts` (module split:
docs/decisions.md D24.2)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from mkalpha_mj.analysis import stats
from mkalpha_mj.analysis.comparisons import Comparison, holm
from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from studies.claims_text import behaviour_text
from studies.common.output import md_table, open_settings, save_figure
from studies.conclusive_check_parts import ceiling_part, cells_part, ga_part, methods_part, sweep_part
from studies.conclusive_comparisons import MIN_PAIRS, metric_text, study_claims
from studies.conclusive_parts import budgets_part, moves_part, num, rescore_part, runs_part
from studies.conclusive_plan import FIDELITY, PROTOCOL, RESCORE, RUN_ARMS, SEARCH, Seeds, seed_list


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


def _comp_cells(c: Comparison) -> list[str]:
    ci = f"[{num(c.ci.low)}, {num(c.ci.high)}]" if c.ci.defined else "n/a"
    if c.verdict_from == "t" and c.t_ci is not None:  # small n: the verdict's wider t interval too
        ci += f" (t [{num(c.t_ci.low)}, {num(c.t_ci.high)}])"
    return [
        f"{num(c.mean_a)} vs {num(c.mean_b)} (n = {c.n_a})",
        f"{num(c.difference)} {ci}",
        stats.fmt_p(c.test.pvalue),
        stats.fmt_p(c.rank_test.pvalue),
        num(c.effect, 2),
        num(c.a12, 2),
        f"**{c.verdict}**",
    ]


def _behaviour_cell(behaviour: pd.DataFrame, budget: str, c: Comparison) -> str:
    """Both arms' bests' labels and mean contact share on the training maze (``behaviour.csv``)."""
    sub = behaviour[(behaviour["budget"] == budget) & (behaviour["test_set"] == "training_maze")]
    return f"`{c.a}` {behaviour_text(sub, c.a)}; `{c.b}` {behaviour_text(sub, c.b)}"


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


def _opening_part(
    final: pd.DataFrame,
    seeds: dict[str, dict[str, list[int]]],
    plan_seeds: Mapping[str, Seeds],
    config: EvolutionConfig,
    evolved: str,
    study: str,
    title: str,
    arms: Sequence[str],
    rule: str | None,
    notes: Sequence[str],
) -> list[str]:
    """The title, what was run and how (the finished runs, the search, the protocol, the test and the
    re-score), ``notes``, then each claim's primary metric and the settings the paper leaves open."""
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
    return lines


def claims_part(
    comps: Mapping[str, Sequence[tuple[str, str, str, Comparison]]],
    plan_seeds: Mapping[str, Seeds],
    behaviour: pd.DataFrame | None,
    study: str,
) -> list[str]:
    """Per budget the claims' table (primary metric, Holm-adjusted; with ``behaviour``, both arms'
    bests' labels), the secondary metrics and the claims not computed; then the verdict rule."""
    lines: list[str] = []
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
    return lines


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
    more: Sequence[str] = (),
) -> str:
    """``summary.md``: the claims with their statistics, then every secondary table (runs evolved in
    ``evolved``, re-scored in the other fidelity); ``behaviour`` (``behaviour.csv``) adds each arm's
    bests' labels to the claims' table, ``held_out`` is the held-out mazes' section.

    A variant of the study (``studies/rerun_blocked.py``) names its ``study`` (claims and provenance),
    ``title``, planned ``arms`` (the search and protocol clauses of the opening paragraph name only
    arms it runs), collision ``rule`` (named in the opening paragraph when given), ``notes`` (lines
    after it) and ``rule_part`` (its section on the re-score under another rule,
    :func:`studies.conclusive_parts.rules_part`, after the fidelity re-score) and ``more`` (its other
    claims' section, :func:`studies.rerun_other_claims.section_lines`, after the held-out mazes); a
    ``ga`` of ``None`` leaves the sensor GA's alignment out."""
    lines = _opening_part(final, seeds, plan_seeds, config, evolved, study, title, arms, rule, notes)
    lines += claims_part(comps, plan_seeds, behaviour, study)
    lines += rescore_part(final, comps, budget, evolved, study)
    lines += list(rule_part)
    lines += list(held_out)
    lines += list(more)
    lines += budgets_part(final)
    lines += moves_part(final, test, budget, evolved)
    lines += ceiling_part(ceiling)
    if len(methods):
        lines += methods_part(methods, config.evaluations)
    lines += sweep_part(sweep)
    lines += cells_part(cells)
    if ga is not None:
        lines += ga_part(ga)
    lines += runs_part(final, study, argv, seconds)
    return "\n".join(lines)
