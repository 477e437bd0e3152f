"""The report's claims and budgets (:mod:`studies.report`): each study's budget read from its
committed files, the table of claims (:data:`studies.claims.CLAIMS`) with Holm's correction,
followed by the conclusive claims in each physics model and the planar model on evolved bests
(:mod:`studies.report_models`; docs/studies.md: committed files only).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from studies.common.committed import CommittedFiles, read_json_object
from studies.registry import STUDIES
from studies.report_models import evolved_fidelity_lines, models_table

__all__ = [
    "budgets",
    "check_budgets",
    "claims_full_table",
    "claims_table",
    "computed_claims",
    "reported",
    "study_budget",
    "superseded_table",
]



_BUDGET_IN_SUMMARY = re.compile(r"--budget (smoke|quick|paper)\b|budget `(smoke|quick|paper)`")


def study_budget(src: Path, files: CommittedFiles | None = None) -> tuple[str | None, str]:
    """A study folder's budget and where it was read: its ``config.json``, else its summary's command
    (committed files only)."""
    files = files or CommittedFiles(src)
    data = read_json_object(src / "config.json") if files.has(src / "config.json") else None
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
    """A warning (markdown lines) when the studies ran at different budgets; with ``required``, any
    other budget is an error.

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
    if len(kinds) < 2:
        return []
    return [
        f"**The studies ran at different budgets ({', '.join(kinds)})**: claims from different studies "
        "are not at the same scale (each claim's budget is in its row; each study's, and where it was "
        "read, in the provenance table). The sensor GA's `paper` budget is the GA's own preset; the GP "
        "studies' `quick` is 20 generation equivalents, 2% of the paper's 1000.",
        "",
    ]


def reported(study: str, logs: Path, files: CommittedFiles) -> bool:
    """Whether the report shows ``study`` and its claims: always, unless its spec waits for
    committed results (:attr:`studies.registry.Study.once_committed`) and its ``summary.md`` is not
    committed yet."""
    from studies.registry import SPECS

    spec = SPECS.get(study)
    return spec is None or not spec.once_committed or files.has(logs / study / "summary.md")


ClaimResult = tuple[Any, Any]
"""A claim (:class:`studies.claims.Claim`) and its comparison, ``None`` when it is not computed."""


def computed_claims(logs: Path, files: CommittedFiles | None = None) -> list[ClaimResult]:
    """Every claim (:data:`studies.claims.CLAIMS`, in order) with its comparison from the study's
    committed CSV, Holm-adjusted across the claims computed; ``None`` where the CSV is missing or an
    arm has fewer than :data:`studies.claims.MIN_VALUES` values. The claims of a study the report
    does not show yet (:func:`reported`) are left out."""
    from mkalpha_mj.analysis import comparisons
    from studies.claims import CLAIMS, MIN_VALUES, evaluate_claim

    files = files or CommittedFiles(logs)
    done = [
        (c, evaluate_claim(c, logs / c.study) if files.has(logs / c.study / c.source) else None)
        for c in CLAIMS
        if reported(c.study, logs, files)
    ]
    done = [(c, r if r is not None and min(r.n_a, r.n_b) >= MIN_VALUES else None) for c, r in done]
    have = [(c, r) for c, r in done if r is not None]
    adjusted = comparisons.holm_family([r for _, r in have])
    by_key = {c.key: r for (c, _), r in zip(have, adjusted, strict=True)}
    return [(c, by_key.get(c.key)) for c, _ in done]


def _ours(claim: Any, r: Any, holm: bool = True) -> str:
    """``a - b = +1.00 [-2.00, +4.00], n = 10 (paired by seed; Holm p = 0.5): **inconclusive**``."""
    t = f"; {r.t_text(2)}" if r.verdict_from == "t" else ""
    pairing = f"paired by {claim.pairing}" if claim.pairing else "unpaired"
    from mkalpha_mj.analysis.stats import fmt_p

    held = fmt_p(r.p_holm) if holm and r.p_holm is not None else ""
    p = f"; Holm p {held if held.startswith('<') else '= ' + held}" if held else ""
    return f"{claim.a} - {claim.b} = {r.ci_text(2)}{t}, n = {r.n_a} ({pairing}{p}): **{r.verdict}**"


def _claim_cell(claim: Any, budget: str) -> str:
    sign = ">" if claim.direction == "greater" else "<"
    return f"`{claim.key}` (`{claim.study}`, {budget}): {claim.text}; claim: {claim.a} {sign} {claim.b}"


def _rescored_cell(
    claim: Any, cond: tuple[str, str], primary: tuple[str, str], logs: Path, files: CommittedFiles
) -> str:
    """The claim's own bests re-scored under ``cond`` (the other rule at the primary fidelity, or
    the other fidelity under the primary rule) on the same test episodes, from the secondary row
    ``<rule>_fitness`` or ``<fidelity>_fitness`` of its study's committed ``comparisons.csv``;
    ``""`` when the study has no such row (docs/rerun.md, "The analysis")."""
    import pandas as pd

    rule, fidelity = cond
    if rule != primary[0] and fidelity == primary[1]:
        metric = f"{rule}_fitness"
    elif fidelity != primary[1] and rule == primary[0]:
        metric = f"{fidelity}_fitness"
    else:
        return ""
    path = logs / claim.study / "comparisons.csv"
    if not files.has(path):
        return ""
    f = pd.read_csv(path, dtype={"budget": str})
    rows = f[(f["claim"] == claim.key) & (f["metric"] == metric)]
    if claim.budget and "budget" in rows:
        rows = rows[rows["budget"] == claim.budget]
    if rows.empty or int(rows.iloc[0]["n"]) < 2:
        return ""
    r = rows.iloc[0]
    return (
        f"`{rule}`, {fidelity}, the same bests re-scored on the same episodes "
        f"(`{claim.study}/comparisons.csv` `{metric}`): {claim.a} - {claim.b} = "
        f"{r['difference']:+.2f} [{r['ci_low']:+.2f}, {r['ci_high']:+.2f}], n = {int(r['n'])}: "
        f"**{r['verdict']}**"
    )


def _variant_cell(
    claim: Any,
    cond: tuple[str, str],
    variants: dict[Path, Any],
    logs: Path,
    files: CommittedFiles,
    primary: tuple[str, str] | None = None,
) -> str:
    """The claim under ``cond`` (rule, fidelity) in a committed variant of its study; else its own
    bests re-scored under ``cond`` where its study records that (:func:`_rescored_cell`, given the
    ``primary`` rule and fidelity); else ``not run``."""
    from studies.claims import MIN_VALUES, evaluate_claim

    rule, fidelity = cond
    head = f"`{rule}`, {fidelity}"
    match = [v for v, c in variants.items() if (c.rule, c.fidelity) == cond]
    if not match:
        rescored = _rescored_cell(claim, cond, primary, logs, files) if primary else ""
        return rescored or f"{head}: not run"
    cells = []
    for folder in match:
        where = f"`{folder.relative_to(logs).as_posix()}/`"
        r = evaluate_claim(claim, folder) if files.has(folder / claim.source) else None
        if r is None or min(r.n_a, r.n_b) < MIN_VALUES:
            cells.append(f"{head} ({where}): not run (fewer than {MIN_VALUES} values per arm)")
            continue
        cells.append(f"{head} ({where}): {_ours(claim, r, holm=False)}; {_behaviour(claim, folder, files)}")
    return "<br>".join(cells)


def claims_table(
    logs: Path,
    found: dict[str, tuple[str | None, str]],
    files: CommittedFiles | None = None,
    results: list[ClaimResult] | None = None,
) -> list[str]:
    """The table of claims at a glance (every claim not superseded by a larger study): the paper's
    statement, ours (a - b, CI, n, verdict) with the rule and fidelity it was measured under (read
    from the committed ``config.json`` files, :mod:`studies.report_conditions`), the same claim
    under the other rule and in the other fidelity where committed results allow, and the bests'
    behaviour; then the conclusive claims in each physics model
    (:func:`studies.report_models.models_table`)."""
    from mkalpha_mj.analysis import stats
    from studies.registry import SPECS
    from studies.report_conditions import conditions, other_conditions, study_variants

    files = files or CommittedFiles(logs)
    results = results if results is not None else computed_claims(logs, files)
    n_done = sum(r is not None for _, r in results)
    current = [(c, r) for c, r in results if not c.superseded_by]
    superseded = [c for c, _ in results if c.superseded_by]
    lines = [
        "## Claims at a glance",
        "",
        "One row per claim of the paper (and of ours), judged on one primary metric (named in Appendix "
        "B and in the study's `config.json`). Ours: the difference a - b of the two arms' means with "
        f"its bootstrap 95% interval ({stats.RESAMPLES:,} resamples, seed 0; paired when the values "
        "pair), n, and the verdict, symmetric and computed (`studies.claims`): **agrees** when the "
        "interval excludes 0 in the claimed direction, **disagrees** when it excludes 0 in the other, "
        "**inconclusive** otherwise. Below 6 pairs the verdict is taken from the wider of that interval "
        'and the t interval, shown as `t [...] (verdict)` (docs/collision-rule.md, "Small-n verdicts"). '
        f"The paired t-test's p-value is Holm-adjusted across the {n_done} claims computed here; the "
        "verdict does not require it. Tests and effect sizes: Appendix B.",
        "",
        "*Measured under* gives the collision rule (docs/collision-rule.md) and physics fidelity of the "
        "numbers, read from the committed `config.json` files; the next two columns give the same "
        "claim under the other rule and in the other fidelity where a committed run of the study has "
        "them, else the same bests re-scored under it on the same test episodes where the study "
        "records that (said so in the cell), else *not run*. The last column gives each arm's bests' "
        'behaviour where the study records it (docs/collision-rule.md, "Behaviour descriptors": '
        "labels on the test episodes, and the mean share of decisions in bumper contact; "
        "`behaviour.csv`).",
        "",
    ]
    if superseded:
        lines += [
            f"{len(superseded)} claim{'s' * (len(superseded) != 1)} tested again by a larger study "
            f"({', '.join(f'`{c.key}` by `{c.superseded_by}`' for c in superseded)}): Appendix A.",
            "",
        ]
    lines += [
        "| claim | the paper | ours: a - b [95% CI], n: verdict | measured under | the other collision "
        "rule | the other fidelity | bests' behaviour (a; b) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    cache: dict[str, tuple[Any, dict[Path, Any]]] = {}
    for c, r in current:
        if c.study not in cache:
            spec = SPECS.get(c.study)
            runs = logs / spec.runs_from if spec is not None and spec.runs_from else None
            primary = conditions(logs / c.study, files, logs, runs)
            variants = {
                v: conditions(v, files, logs)
                for v in study_variants(logs, spec.study if spec else c.study, files)
                if v != logs / c.study
            }
            cache[c.study] = (primary, variants)
        primary, variants = cache[c.study]
        budget = c.budget or found.get(c.study, (None, ""))[0] or "unknown"
        head = f"| {_claim_cell(c, budget)} | {c.paper} |"
        if r is None:
            lines.append(
                f"{head} not computed: `{c.study}/{c.source}` missing, or fewer than 2 values per arm | "
                f"{primary.text()} | | | - |"
            )
            continue
        rules, fids = other_conditions(primary)
        own = (primary.rule, primary.fidelity)
        other_rule = "<br>".join(_variant_cell(c, x, variants, logs, files, own) for x in rules)
        other_fid = "<br>".join(_variant_cell(c, x, variants, logs, files, own) for x in fids)
        lines.append(
            f"{head} {_ours(c, r)} | {primary.text()} | {other_rule} | {other_fid} | "
            f"{_behaviour(c, logs / c.study, files)} |"
        )
    return [*lines, "", *models_table(logs, files), *evolved_fidelity_lines(logs, files)]


def claims_full_table(
    logs: Path,
    found: dict[str, tuple[str | None, str]],
    files: CommittedFiles | None = None,
    results: list[ClaimResult] | None = None,
) -> list[str]:
    """Every claim in full: its primary metric, both arms' means, the difference with its CI, the
    tests (Holm across all claims), the effect size and the verdict (Appendix B of the report)."""
    from mkalpha_mj.analysis import stats
    from studies.claims import MIN_VALUES

    files = files or CommittedFiles(logs)
    results = results if results is not None else computed_claims(logs, files)
    by_key = {c.key: r for c, r in results if r is not None}
    lines = [
        "| claim | study (budget) | primary metric | ours: a vs b; a - b [95% CI] | test (Holm p) | "
        "effect size | verdict | bests' behaviour (a; b) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for c, r in results:
        budget = c.budget or found.get(c.study, (None, ""))[0] or "unknown"
        head = f"| `{c.key}` | `{c.study}` ({budget}) | {c.metric} |"
        if r is None:
            lines.append(
                f"{head} not computed: `{c.study}/{c.source}` missing, or fewer than "
                f"{MIN_VALUES} values per arm | | | n/a | - |"
            )
            continue
        sign = ">" if c.direction == "greater" else "<"
        pairing = f"paired by {c.pairing}" if c.pairing else "unpaired"
        t = f"; {r.t_text(2)}" if r.verdict_from == "t" else ""
        lines.append(
            f"{head} {c.a} {stats.fmt(r.mean_a, 2)} vs {c.b} {stats.fmt(r.mean_b, 2)} (n = {r.n_a}, "
            f"{pairing}); {r.ci_text(2)}{t} | {r.test_text()} | {r.effect_text()} | "
            f"**{r.verdict}** (claim: {c.a} {sign} {c.b})"
            + _superseded(c, by_key)
            + f" | {_behaviour(c, logs / c.study, files)} |"
        )
    return [*lines, ""]


def superseded_table(
    logs: Path,
    found: dict[str, tuple[str | None, str]],
    files: CommittedFiles | None = None,
    results: list[ClaimResult] | None = None,
) -> list[str]:
    """The claims a larger study tests again (:attr:`studies.claims.Claim.superseded_by`): each one's
    result at its own budget beside the verdict of the claim that supersedes it."""
    files = files or CommittedFiles(logs)
    results = results if results is not None else computed_claims(logs, files)
    by_key = {c.key: r for c, r in results if r is not None}
    rows = [(c, r) for c, r in results if c.superseded_by]
    if not rows:
        return ["No claim is superseded.", ""]
    lines = [
        "| claim | the paper | ours: a - b [95% CI], n: verdict | the larger study |",
        "| --- | --- | --- | --- |",
    ]
    for c, r in rows:
        budget = c.budget or found.get(c.study, (None, ""))[0] or "unknown"
        ours = _ours(c, r) if r is not None else f"not computed: `{c.study}/{c.source}` missing"
        lines.append(f"| {_claim_cell(c, budget)} | {c.paper} | {ours} | {_superseded(c, by_key)[2:]} |")
    return [*lines, ""]


def _behaviour(claim: Any, folder: Path, files: CommittedFiles) -> str:
    """Both arms' bests' behaviour (:func:`studies.claims_text.behaviour_text`) from the study folder's
    committed ``behaviour.csv`` (its ``training_maze`` rows at the claim's budget), or ``-``."""
    import pandas as pd

    from studies.claims_text import behaviour_text

    path = folder / "behaviour.csv"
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
