"""The report's body after the claims (:mod:`studies.report`, docs/studies.md "The report's
layout"): one figure per claim, one short section per study, and the provenance of every study in
one table, each read from the committed files under the logs (never a re-run).

A study's short section quotes its own ``summary.md`` (the first paragraph: what it ran, and for a
study without claims of the paper the first finding under :attr:`studies.registry.Study.headline`),
gives the computed verdicts of its claims (:func:`studies.report_claims.computed_claims`) and links
its full ``summary.md``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from studies.common.committed import CommittedFiles, read_json_object
from studies.registry import SPECS, Study
from studies.report_claims import ClaimResult, study_budget
from studies.report_conditions import (
    DEFAULT_FIDELITY,
    DEFAULT_RULE,
    conditions,
    file_conditions,
    owned_files,
    study_variants,
)

__all__ = [
    "MAX_LINKED_FIGURES",
    "figures_section",
    "provenance_section",
    "rebase_markdown",
    "short_study_section",
    "summary_part",
    "superseded_studies",
]

MAX_LINKED_FIGURES = 12
_LINK = re.compile(r"(!?\[[^\]]*\])\(([^)\s]+)\)")


# ------------------------------------------------------------------ markdown
def rel(path: Path, base: Path) -> str:
    """``path`` relative to ``base``, with forward slashes."""
    return Path(os.path.relpath(path.resolve(), base.resolve())).as_posix()


def rebase_markdown(
    text: str, src_dir: Path, report_dir: Path, demote: int = 2
) -> tuple[list[str], set[Path]]:
    """A summary's lines for the report: its title dropped, headings demoted, links rebased.

    Returns:
        The lines, and the files its relative links point to (to avoid embedding twice).
    """
    lines = text.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    out: list[str] = []
    linked: set[Path] = set()
    fenced = False

    def relink(m: re.Match[str]) -> str:
        target = m.group(2)
        if re.match(r"^([a-z]+:|#|/)", target):
            return m.group(0)
        path = src_dir / target
        linked.add(path.resolve())
        return f"{m.group(1)}({rel(path, report_dir)})"

    for line in lines:
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"^#{1,6} ", line):
            line = "#" * demote + line
        out.append(line if fenced else _LINK.sub(relink, line))
    while out and not out[0].strip():
        out.pop(0)
    return out, linked


def _blocks(lines: list[str]) -> list[list[str]]:
    """Blank-line separated blocks; a fenced block is one block."""
    out: list[list[str]] = []
    cur: list[str] = []
    fenced = False
    for line in lines:
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if not line.strip() and not fenced:
            if cur:
                out.append(cur)
            cur = []
        else:
            cur.append(line)
    if cur:
        out.append(cur)
    return out


def _is_finding(block: list[str]) -> bool:
    """A paragraph or list of prose: not a heading, table, figure, code, nor a lead-in ending ':'."""
    first = block[0].lstrip()
    return not (
        first.startswith(("#", "|", "![", "```", "<"))
        or block[-1].rstrip().endswith(":")
        or (first.startswith("*") and first.endswith("*") and not first.startswith("* "))
    )


def summary_part(text: str, heading: str = "") -> list[str]:
    """The first finding of a ``summary.md``: with ``heading``, the first prose paragraph or list of
    the section whose heading starts with it (``[]`` without one); else the lead paragraph after its
    title."""
    lines = text.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    if heading:
        start = next(
            (i for i, ln in enumerate(lines) if re.match(rf"^#{{1,6}} {re.escape(heading)}", ln)), None
        )
        if start is None:
            return []
        level = len(lines[start]) - len(lines[start].lstrip("#"))
        end = next(
            (
                j
                for j in range(start + 1, len(lines))
                if re.match(r"^#{1,6} ", lines[j]) and len(lines[j]) - len(lines[j].lstrip("#")) <= level
            ),
            len(lines),
        )
        lines = lines[start + 1 : end]
    for block in _blocks(lines):
        if _is_finding(block):
            return block
        if block[0].startswith("#") and not heading:
            return []
    return []


def _quote(lines: Iterable[str]) -> list[str]:
    return [f"> {ln}" if ln.strip() else ">" for ln in lines]


# ------------------------------------------------------------------- figures
def claim_figure(claim: Any, logs: Path, files: CommittedFiles) -> Path | None:
    """The committed figure of a claim (:attr:`studies.claims.Claim.figure`, else the first of its
    study's figures), or ``None``."""
    src = logs / claim.study
    globs = (claim.figure,) if claim.figure else SPECS[claim.study].figures if claim.study in SPECS else ()
    for pattern in globs:
        found = files.glob(src, pattern)
        if found:
            return found[0]
    return None


def figures_section(
    logs: Path, report_dir: Path, files: CommittedFiles, results: list[ClaimResult], superseded: bool = False
) -> list[str]:
    """One figure per claim (each committed figure shown once, with the claims it shows, and linked
    where another committed variant of the study drew the same figure): the claims not superseded,
    or with ``superseded`` those a larger study tests again."""
    shown: dict[Path, tuple[str, list[str]]] = {}
    missing = []
    for c, _ in results:
        if bool(c.superseded_by) != superseded:
            continue
        fig = claim_figure(c, logs, files)
        if fig is None:
            missing.append(c.key)
        else:
            shown.setdefault(fig, (c.study, []))[1].append(c.key)
    lines: list[str] = []
    for fig, (study, keys) in shown.items():
        name = fig.relative_to(logs).as_posix()
        claims = ", ".join(f"`{k}`" for k in keys)
        lines += [f"**{claims}** (`{name}`):", "", f"![{name}]({rel(fig, report_dir)})", ""]
        spec = SPECS.get(study)
        for variant in study_variants(logs, spec.study if spec else study, files):
            other = variant / fig.relative_to(logs / study)
            if variant != logs / study and files.has(other):
                where = other.relative_to(logs).as_posix()
                folder = variant.relative_to(logs).as_posix()
                lines += [f"The same figure of `{folder}/`: [{where}]({rel(other, report_dir)}).", ""]
    if missing:
        lines += [f"No committed figure yet for {', '.join(f'`{k}`' for k in missing)}.", ""]
    return lines


# ------------------------------------------------------------------- studies
def superseded_studies(results: list[ClaimResult]) -> set[str]:
    """The studies whose every claim a larger study tests again (their sections go to Appendix A)."""
    by_study: dict[str, list[Any]] = {}
    for c, _ in results:
        by_study.setdefault(c.study, []).append(c)
    return {s for s, cs in by_study.items() if all(c.superseded_by for c in cs)}


def _figure_links(src: Path, report_dir: Path, files: CommittedFiles, skip: set[Path]) -> list[str]:
    others = [p for p in files.rglob(src, "*.png") if p not in skip]
    if not others:
        return []
    links = ", ".join(
        f"[{p.relative_to(src).as_posix()}]({rel(p, report_dir)})" for p in others[:MAX_LINKED_FIGURES]
    )
    more = f" and {len(others) - MAX_LINKED_FIGURES} more" if len(others) > MAX_LINKED_FIGURES else ""
    return [f"Figures: {links}{more}.", ""]


def not_run(command: str, repo: Path, detail: str = "") -> list[str]:
    """``not run yet: `command` `` (and whether its script is in the checkout)."""
    script = command.split()[1] if command.startswith("python ") else ""
    missing = " (the script is not in this checkout yet)" if script and not (repo / script).is_file() else ""
    return [f"not run yet: `{command}`{missing}{detail}", ""]


def short_study_section(
    label: str,
    study: Study,
    logs: Path,
    report_dir: Path,
    files: CommittedFiles,
    results: list[ClaimResult],
    repo: Path,
) -> tuple[list[str], bool]:
    """One study in a few lines: the paper's claim, what it ran (its summary's first paragraph), its
    claims' computed verdicts or, without claims, its first finding, and a link to its summary."""
    src = logs / study.key
    head = [f"### {label}. {study.title}", "", f"**The paper's claim.** {study.claim}", ""]
    summary = src / "summary.md"
    if not files.has(summary):
        detail = f" (`{study.key}/` exists but has no `summary.md` yet)" if src.is_dir() else ""
        return head + not_run(study.command, repo, detail), False
    text = summary.read_text(encoding="utf-8")
    lead, _ = rebase_markdown("\n".join(summary_part(text)), src, report_dir, demote=0)
    budget, where = study_budget(src, files)
    lines = [*head, f"**What it ran** (budget {budget or 'unknown'}, from {where}; its `summary.md`):", ""]
    lines += [*_quote(lead), ""]
    mine = [(c, r) for c, r in results if c.study == study.key]
    skip: set[Path] = set()
    if mine:
        runs = logs / study.runs_from if study.runs_from else None
        lines += [f"**Measured under:** {conditions(src, files, logs, runs).text()}.", ""]
        verdicts = []
        for c, r in mine:
            said = _summary_verdict(text, c.key)
            stale = (
                f" (its `summary.md`, written earlier, says **{said}**; recomputed here from the same "
                "CSV under the current rule)"
                if said and r is not None and said != r.verdict
                else ""
            )
            verdict = f"**{r.verdict}**" if r is not None else "not computed"
            later = f", superseded by `{c.superseded_by}`" if c.superseded_by else ""
            verdicts.append(f"`{c.key}` {verdict}{stale}{later}")
        lines += [f"**Verdicts** (the table of claims): {'; '.join(verdicts)}.", ""]
        for c, _ in mine:
            fig = claim_figure(c, logs, files)
            if fig is not None:
                skip.add(fig)
    else:
        heading = study.headline or "Verdict"
        finding = summary_part(text, heading)
        if finding:
            body, _ = rebase_markdown("\n".join(finding), src, report_dir, demote=0)
            lines += [f'**Its finding** (its `summary.md`, "{heading}"):', "", *_quote(body), ""]
        for pattern in study.figures:
            for p in files.glob(src, pattern):
                if p not in skip:
                    skip.add(p)
                    lines += [f"![{p.relative_to(src).as_posix()}]({rel(p, report_dir)})", ""]
    lines += [f"**Full results:** [`{study.key}/summary.md`]({rel(summary, report_dir)}).", ""]
    lines += _figure_links(src, report_dir, files, skip)
    return lines, True


def _summary_verdict(text: str, key: str) -> str:
    """The verdict a summary printed for claim ``key`` (:func:`studies.claims_text.claim_lines`), or
    ``""``."""
    m = re.search(
        rf"\*\*Claim `{re.escape(key)}`\*\*.*?verdict \(interval rule[^)]*\): \*\*(\w+)\*\*", text, re.S
    )
    return m.group(1) if m else ""


# ---------------------------------------------------------------- provenance

def _command(text: str) -> str:
    """The reproducing command of a summary's ``Provenance`` section (its first code block)."""
    part = text.split("\n## Provenance", 1)
    if len(part) < 2:
        return ""
    m = re.search(r"```\n(.*?)\n```", part[1], re.S)
    if not m:
        return ""
    return "; ".join(ln.strip() for ln in m.group(1).splitlines() if ln.strip() and not ln.startswith("#"))


def _attributed(
    top: Path, variants: list[Path], files: CommittedFiles, logs: Path
) -> dict[Path, tuple[int, list[float]]]:
    """Per variant folder: its committed ``config.json`` files and its runs' wall times
    (``run_info.json``). A file under a variant that is a study of its own is that variant's; a run
    elsewhere under ``top`` belongs to the variant whose rule and fidelity its ``config.json`` has."""
    conds = {v: conditions(v, files, logs) for v in variants}
    out: dict[Path, tuple[int, list[float]]] = {v: (0, []) for v in variants}
    for v in variants:
        for path in owned_files(v, files):
            owner = v
            if v == top:
                data = read_json_object(path) or {}
                got = file_conditions(data)
                if got:
                    key = (
                        got.get("rule", (DEFAULT_RULE, False))[0],
                        got.get("fidelity", (DEFAULT_FIDELITY, False))[0],
                    )
                    owner = next((w for w in variants if (conds[w].rule, conds[w].fidelity) == key), v)
            n, walls = out[owner]
            info_path = path.parent / "run_info.json"
            info = read_json_object(info_path) if files.has(info_path) else None
            wall = info.get("wall_s") if info else None
            out[owner] = (n + 1, [*walls, float(wall)] if isinstance(wall, (int, float)) else walls)
    return out


def _hours(seconds: float) -> str:
    return f"{seconds:,.0f} s" if seconds < 3600 else f"{seconds / 3600:.2f} h"


def provenance_section(
    logs: Path, report_dir: Path, files: CommittedFiles, studies: Iterable[Study]
) -> list[str]:
    """Every committed study (and each variant folder of one) in one table: its budget, the command
    that reproduces it, its wall time, its ``config.json`` files and the machine (from its own files;
    nothing that depends on the commit)."""
    rows = []
    for study in studies:
        top = logs / study.key
        if not files.has(top / "summary.md"):
            continue
        variants = [v for v in study_variants(logs, study.study, files) if v == top or top in v.parents]
        variants = [top, *[v for v in variants if v != top]]
        counted = _attributed(top, variants, files, logs)
        for v in variants:
            summary = v / "summary.md"
            text = summary.read_text(encoding="utf-8") if files.has(summary) else ""
            data = (read_json_object(v / "config.json") if files.has(v / "config.json") else None) or {}
            budget, where = study_budget(v, files)
            command = _command(text) or study.command
            wall = data.get("wall_s")
            if not isinstance(wall, (int, float)):
                m = re.search(r"This invocation took ([\d,.]+) s", text)
                wall = float(m.group(1).replace(",", "")) if m else None
            n_configs, walls = counted[v]
            parts = [f"invocation {_hours(float(wall))}"] if wall is not None else []
            if walls:
                parts.append(f"{len(walls)} runs {_hours(sum(walls))} (`run_info.json`)")
            found = data.get("machine")
            machine: dict[str, Any] = found if isinstance(found, dict) else {}
            host = ", ".join(
                str(x)
                for x in (
                    f"{machine['cpus']} CPUs" if "cpus" in machine else None,
                    machine.get("processor"),
                    f"Python {machine['python']}" if "python" in machine else None,
                )
                if x
            )
            name = f"`{study.key}`" if v == top else f"`{study.key}` (`{v.relative_to(logs).as_posix()}/`)"
            link = f"[{name}]({rel(summary, report_dir)})" if text else name
            rows.append(
                f"| {link} | {budget or 'unknown'} ({where}) | `{command}` | "
                f"{'; '.join(parts) or 'not recorded'} | {n_configs} | {host or 'not recorded'} |"
            )
    if not rows:
        return ["No study has committed results yet.", ""]
    return [
        "Each study as its own files record it: the budget (its `config.json`, else its `summary.md`), "
        "the command its `summary.md` gives to reproduce it, the wall time of that invocation (finished "
        "runs found on disk are reused, not re-timed) and of its committed runs (their `run_info.json`), "
        "the number of committed `config.json` files (checkpoints left out) and the machine.",
        "",
        "| study | budget | reproduce | wall time | `config.json` files | machine |",
        "| --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
    ]
