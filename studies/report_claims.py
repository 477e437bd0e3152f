"""The report's claims and budgets (:mod:`studies.report`): each study's budget read from its
committed files, the table of claims (:data:`studies.claims.CLAIMS`) with Holm's correction, and
the conclusive claims in each physics model (docs/studies.md: committed files only).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from studies.common.committed import CommittedFiles
from studies.registry import STUDIES

__all__ = ["MODEL_VIEWS", "budgets", "check_budgets", "claims_table", "models_table", "study_budget"]


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


_BUDGET_IN_SUMMARY = re.compile(r"--budget (smoke|quick|paper)\b|budget `(smoke|quick|paper)`")


def study_budget(src: Path, files: CommittedFiles | None = None) -> tuple[str | None, str]:
    """A study folder's budget and where it was read: its ``config.json``, else its summary's command
    (committed files only)."""
    files = files or CommittedFiles(src)
    data = _read_json(src / "config.json") if files.has(src / "config.json") else None
    if data is not None and isinstance(data.get("budget"), str):
        label = data.get("run_label") or data["budget"]
        return str(label), "config.json"
    summary = src / "summary.md"
    if files.has(summary):
        m = _BUDGET_IN_SUMMARY.search(summary.read_text(encoding="utf-8"))
        if m:
            return m.group(1) or m.group(2), "summary.md (no config.json)"
    return None, "not recorded"


def budgets(logs: Path, files: CommittedFiles | None = None) -> dict[str, tuple[str | None, str]]:
    """Each study's budget (see :func:`study_budget`), for the studies that have committed results."""
    files = files or CommittedFiles(logs)
    return {
        s.key: study_budget(logs / s.key, files) for s in STUDIES if files.has(logs / s.key / "summary.md")
    }


def check_budgets(found: dict[str, tuple[str | None, str]], required: str | None) -> list[str]:
    """Markdown lines on the budgets; with ``required``, any other budget is an error.

    Raises:
        ValueError: When ``required`` is given and a study ran at another (or an unknown) budget.
    """
    if required is not None:
        wrong = {k: b for k, (b, _) in found.items() if b != required}
        if wrong:
            raise ValueError(
                f"--budget {required}: "
                + ", ".join(f"{k} is at {b or 'an unknown budget'}" for k, b in sorted(wrong.items()))
            )
    kinds = sorted({b or "unknown" for b, _ in found.values()})
    lines = ["Budgets of the studies (read from each one's files): "]
    lines[0] += "; ".join(f"`{k}` {b or 'unknown'} (from {where})" for k, (b, where) in found.items()) + "."
    if len(kinds) > 1:
        lines += [
            "",
            f"**The studies ran at different budgets ({', '.join(kinds)})**: claims from different "
            "studies are not at the same scale. (The sensor GA's `paper` budget is the GA's own preset; "
            "the GP studies' `quick` is 20 generation equivalents, 2% of the paper's 1000.)",
        ]
    return [*lines, ""]


def claims_table(
    logs: Path, found: dict[str, tuple[str | None, str]], files: CommittedFiles | None = None
) -> list[str]:
    """The table of claims: paper, ours with CI, test, effect size, verdict (Holm across all), from
    the studies' committed CSV files."""
    from mkalpha_mj.analysis import comparisons, stats
    from studies.claims import CLAIMS, MIN_VALUES, evaluate_claim

    files = files or CommittedFiles(logs)
    done = [
        (c, evaluate_claim(c, logs / c.study) if files.has(logs / c.study / c.source) else None)
        for c in CLAIMS
    ]
    done = [(c, r if r is not None and min(r.n_a, r.n_b) >= MIN_VALUES else None) for c, r in done]
    have = [(c, r) for c, r in done if r is not None]
    adjusted = comparisons.holm_family([r for _, r in have])
    by_key = {c.key: r for (c, _), r in zip(have, adjusted, strict=True)}
    lines = [
        "## Claims at a glance",
        "",
        "Each claim is judged on one primary metric, named here and in its study's `config.json`. "
        "Ours: the two arms' means and the difference a - b with its bootstrap 95% interval "
        f"({stats.RESAMPLES:,} resamples, seed 0; paired when the values pair). Verdict, symmetric "
        "and computed (`studies.claims`): **agrees** when the interval excludes 0 in the claimed "
        "direction, **disagrees** when it excludes 0 in the other, **inconclusive** otherwise; the "
        f"paired t-test's p-value is Holm-adjusted across the {len(have)} claims computed here and "
        "shown beside it (the verdict does not require it). Below 6 pairs the percentile interval is "
        "narrower than a t interval (at 3 it excludes 0 whenever the three differences share a sign, "
        "1 time in 4 with no effect), so there the verdict is taken from the wider of the two, shown "
        'as `t [...] (verdict)` (docs/collision-rule.md, "Small-n verdicts").',
        "",
        "The last column gives each arm's bests' behaviour where the study records it (the labels of "
        'docs/collision-rule.md, "Behaviour descriptors", on the same test episodes, and the mean share '
        "of decisions in bumper contact; the study's `behaviour.csv`).",
        "",
        "| claim | study (budget) | the paper | primary metric | ours: a vs b; a - b [95% CI] | test "
        "(Holm p) | effect size | verdict | bests' behaviour (a; b) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c, _ in done:
        r = by_key.get(c.key)
        budget = c.budget or found.get(c.study, (None, ""))[0] or "unknown"
        head = f"| `{c.key}`: {c.text} | `{c.study}` ({budget}) | {c.paper} | {c.metric} |"
        if r is None:
            lines.append(
                f"{head} not computed: `{c.study}/{c.source}` missing, or fewer than "
                f"{MIN_VALUES} values per arm | | | n/a | - |"
            )
            continue
        sign = ">" if c.direction == "greater" else "<"
        pairing = f"paired by {c.pairing}" if c.pairing else "unpaired"
        lines.append(
            f"{head} {c.a} {stats.fmt(r.mean_a, 2)} vs {c.b} {stats.fmt(r.mean_b, 2)} (n = {r.n_a}, "
            f"{pairing}); {r.ci_text(2)} | {r.test_text()} | {r.effect_text()} | "
            f"**{r.verdict}** (claim: {c.a} {sign} {c.b})"
            + _superseded(c, by_key)
            + f" | {_behaviour(c, logs, files)} |"
        )
    return [*lines, "", *models_table(logs, files)]


def _behaviour(claim: Any, logs: Path, files: CommittedFiles) -> str:
    """Both arms' bests' behaviour (:func:`studies.claims.behaviour_text`) from the study's committed
    ``behaviour.csv`` (its ``training_maze`` rows at the claim's budget), or ``-`` without one."""
    import pandas as pd

    from studies.claims import behaviour_text

    path = logs / claim.study / "behaviour.csv"
    if not files.has(path):
        return "-"
    f = pd.read_csv(path, dtype={"budget": str})
    f = f[f["test_set"] == "training_maze"]
    if claim.budget:
        f = f[f["budget"] == claim.budget]
    return f"{claim.a}: {behaviour_text(f, claim.a)}; {claim.b}: {behaviour_text(f, claim.b)}"


def _superseded(claim: Any, by_key: dict[str, Any]) -> str:
    """`` superseded by ...`` when a larger study tests the same statement (:attr:`Claim.superseded_by`)."""
    key = claim.superseded_by
    if not key:
        return ""
    later = by_key.get(key)
    now = f": **{later.verdict}** there" if later is not None else " (not computed yet)"
    return f"; superseded by `{key}` (more seeds, 10x the budget){now}"


MODEL_VIEWS: tuple[tuple[str, str, str, str], ...] = (
    ("planar-evolved, planar test (primary)", "conclusive/comparisons.csv", "test_fitness", ""),
    ("planar-evolved, re-scored wheeled", "conclusive/comparisons.csv", "wheeled_fitness", ""),
    (
        "planar-evolved, planar test in held-out mazes",
        "conclusive/comparisons_held_out.csv",
        "fitness",
        "held_out_mazes",
    ),
    ("wheeled-evolved, wheeled test", "conclusive/wheeled_evolved/comparisons.csv", "test_fitness", ""),
    (
        "wheeled-evolved, wheeled test in held-out mazes",
        "conclusive/wheeled_evolved/comparisons_held_out.csv",
        "fitness",
        "held_out_mazes",
    ),
)
"""The conclusive claims seen five ways: (label, comparisons file under ``logs``, metric, test set:
``""`` for a file without a ``test_set`` column; docs/collision-rule.md, "Held-out mazes"); a view
whose file is not committed is left out."""


def models_table(logs: Path, files: CommittedFiles | None = None) -> list[str]:
    """The conclusive claims in each physics model (docs/decisions.md D12): the primary planar verdict beside
    the
    wheeled re-score of the same bests and, where those runs exist, bests evolved in the wheeled model."""
    import pandas as pd

    files = files or CommittedFiles(logs)
    frames = {}
    for label, rel, metric, test_set in MODEL_VIEWS:
        path = logs / rel
        if files.has(path):
            f = pd.read_csv(path, dtype={"budget": str})
            if test_set:
                f = f[f["test_set"] == test_set]
            frames[label] = f[(f["metric"] == metric) & f["budget"].isin(["scale", "paper"])].set_index(
                "claim"
            )
    if not frames:
        return []
    claims = list(next(iter(frames.values())).index)
    lines = [
        "The conclusive claims in each physics model (`_scale`: 200 GE, `_paper`: the paper's 1000 GE; "
        "difference a - b [bootstrap 95% CI], n paired seeds, verdict by the same rule, from the t "
        "interval where it is shown). The planar column is the declared primary metric; the "
        "wheeled columns say whether the robot model agrees (`logs/conclusive/`, "
        "`logs/conclusive/wheeled_evolved/`, `logs/planar_walls/`), the held-out columns whether the "
        "verdict holds in mazes never trained in (`comparisons_held_out.csv`):",
        "",
        "| claim | " + " | ".join(frames) + " |",
        "| --- |" + " --- |" * len(frames),
    ]
    for claim in claims:
        cells = []
        for f in frames.values():
            if claim not in f.index:
                cells.append("not run")
                continue
            r = f.loc[claim]
            used = (
                f"; t [{r['t_low']:+.1f}, {r['t_high']:+.1f}] (verdict)"
                if r.get("verdict_from") == "t" and pd.notna(r.get("t_low"))
                else ""
            )
            cells.append(
                f"{r['difference']:+.1f} [{r['ci_low']:+.1f}, {r['ci_high']:+.1f}]{used}, n = {int(r['n'])}: "
                f"**{r['verdict']}**"
                if int(r["n"]) >= 2
                else f"n = {int(r['n'])}: not enough seeds"
            )
        lines.append(f"| `{claim}` | " + " | ".join(cells) + " |")
    return [*lines, ""]
