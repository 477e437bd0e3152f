"""The report's physics-models lines (:mod:`studies.report`, docs/studies.md "The report's layout";
docs/decisions.md D12, D24): the conclusive claims in each physics model (:func:`models_table`, one
column per view of :data:`MODEL_VIEWS`) and the planar model validated on evolved bests
(:func:`evolved_fidelity_lines`, from :data:`EVOLVED_FIDELITY`), both below the table of claims
(:func:`studies.report_claims.claims_table`); committed files only.
"""

from __future__ import annotations

from pathlib import Path

from studies.common.committed import CommittedFiles, read_json_object

__all__ = ["EVOLVED_FIDELITY", "MODEL_VIEWS", "evolved_fidelity_lines", "models_table"]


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


EVOLVED_FIDELITY = Path("fidelity/evolved")
"""The fidelity validation on evolved bests (``studies/fidelity_evolved.py``; docs/collision-rule.md,
"The fast model on evolved controllers")."""


def evolved_fidelity_lines(logs: Path, files: CommittedFiles | None = None) -> list[str]:
    """Whether the planar model may stand in for the wheeled one on the bests evolved in each, from the
    committed ``agreement.csv`` and ``layout.csv`` of :data:`EVOLVED_FIDELITY` (``[]`` when not
    committed): per evolution fidelity the rank correlation and gaps, per cell the layout verdict."""
    import pandas as pd

    files = files or CommittedFiles(logs)
    folder = logs / EVOLVED_FIDELITY
    agreement, layout = folder / "agreement.csv", folder / "layout.csv"
    if not (files.has(agreement) and files.has(layout)):
        return []
    config = (read_json_object(folder / "config.json") if files.has(folder / "config.json") else None) or {}
    a = pd.read_csv(agreement)
    cells = pd.read_csv(layout)
    lines = [
        f"The planar model on evolved bests (`{EVOLVED_FIDELITY.as_posix()}/`, "
        "`studies/fidelity_evolved.py`: "
        f"GP runs of the paper's GA layout and of the uniform one, {config.get('seeds', '?')} seeds each, "
        f"evolved in each model under the `{config.get('collision_rule', '?')}` rule at budget "
        f"`{config.get('budget', '?')}`, every best scored in both models on the same "
        f"{config.get('episodes', '?')} unseen episodes):",
        "",
        "| evolved in | bests | Spearman (planar, wheeled) | mean relative gap | targets met |",
        "| --- | --- | --- | --- | --- |",
    ]
    for r in a.itertuples():
        lines.append(
            f"| {r.evolved} | {int(r.n_bests)} | {r.spearman:.2f} | {r.mean_rel_gap:.0%} | "
            f"{'yes' if bool(r.meets_targets) else 'no'} |"
        )
    verdicts = "; ".join(
        f"evolved {r.evolved}, scored {r.scored}: {r.difference:+.1f} [{r.ci_low:+.1f}, {r.ci_high:+.1f}], "
        f"n = {int(r.n)}: **{r.verdict}**"
        for r in cells.itertuples()
    )
    targets = config.get("targets", {})
    met = bool(a["meets_targets"].all()) and bool(cells["same_verdict"].all())
    lines += [
        "",
        f"Targets: Spearman >= {targets.get('spearman', '?')} and mean relative gap <= "
        f"{targets.get('relative_gap', 0):.0%} in both, and the same layout verdict (paper GA layout - "
        f"uniform) in every cell: {verdicts}. "
        + (
            "The planar model meets them."
            if met
            else "The planar model does not meet them, so the studies under the `blocked` rule evolve "
            "and test in the wheeled model (docs/decisions.md D25)."
        ),
        "",
    ]
    return lines
