"""The study report: ``logs/REPORT.md`` from what is under ``logs/`` (docs/decisions.md D14).

Reads only the committed files under the logs (those git tracks; every file outside a
git work tree: :mod:`studies.common.committed`, docs/studies.md), never re-runs an
experiment, and writes one section per
study of the paper, each with the paper's claim in a short header and the
study's own ``summary.md`` (which puts our numbers beside the paper's) with its
figures embedded by relative path; then the benchmark (``bench.json``), the
demo (``--demo DIR``'s ``demo_summary.md``: the demo's own report; ``logs/demo/`` is
never committed), every committed controller-evolution run under the
logs, and the settings the paper leaves open with the values the runs used
(from their ``config.json`` files). A study whose outputs are missing gets one
line: ``not run yet: `python studies/<study>.py` ``.

At the top, the table of claims (:data:`studies.claims.CLAIMS`, :mod:`studies.report_claims`): per claim
the paper's figure, ours with its bootstrap 95% interval, the paired test with
its Holm-adjusted p-value across all the claims, the effect size and the
computed verdict, each read from the study's CSV (nothing is simulated).
Budgets are never mixed silently: each study's budget is read from its
``config.json`` (else from its ``summary.md``'s command line) and shown beside
its claims; when they differ, the report says so above the table, and
``--budget B`` makes any study at another budget an error.

Run: ``python studies/report.py [--logs logs] [--out logs/REPORT.md] [--demo logs/demo] [--budget B]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script from anywhere: the library beside it
    sys.path.insert(0, str(REPO))

from studies.common.committed import CommittedFiles  # noqa: E402  (after the path set-up above)
from studies.report_catalogue import (  # noqa: E402
    BENCH_CLAIM,
    DEMO_CLAIM,
    EVOLUTION_SETTINGS,
    GA_SETTINGS,
    STUDIES,
    Study,
)
from studies.report_claims import (  # noqa: E402
    MODEL_VIEWS,
    _read_json,
    budgets,
    check_budgets,
    claims_table,
    models_table,
    study_budget,
)

__all__ = [
    "MODEL_VIEWS",
    "STUDIES",
    "bench_section",
    "budgets",
    "check_budgets",
    "claims_table",
    "demo_section",
    "main",
    "models_table",
    "real_budget",
    "rebase_markdown",
    "render_report",
    "runs_section",
    "settings_section",
    "study_budget",
    "study_section",
    "write_report",
]

MAX_LINKED_FIGURES = 12
DEMO_NOT_COMMITTED = (
    "Not committed: `make demo` writes its outputs, and a report of its own, to `logs/demo/`, "
    "which git ignores (`python studies/report.py --demo logs/demo --out logs/demo/REPORT.md` "
    "renders them)."
)

_LINK = re.compile(r"(!?\[[^\]]*\])\(([^)\s]+)\)")


# ------------------------------------------------------------------ markdown
def _rel(path: Path, base: Path) -> str:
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
        return f"{m.group(1)}({_rel(path, report_dir)})"

    for line in lines:
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"^#{1,6} ", line):
            line = "#" * demote + line
        out.append(line if fenced else _LINK.sub(relink, line))
    while out and not out[0].strip():
        out.pop(0)
    return out, linked


def _figures(
    src: Path, globs: Iterable[str], report_dir: Path, skip: set[Path], files: CommittedFiles
) -> list[str]:
    """Embedded figures matching ``globs``, then links to the study's other (committed) figures."""
    shown: list[Path] = []
    for pattern in globs:
        for p in files.glob(src, pattern):
            if p.resolve() not in skip and p not in shown:
                shown.append(p)
    lines = [f"![{p.relative_to(src).as_posix()}]({_rel(p, report_dir)})" for p in shown]
    others = [p for p in files.rglob(src, "*.png") if p not in shown and p.resolve() not in skip]
    if others:
        links = ", ".join(
            f"[{p.relative_to(src).as_posix()}]({_rel(p, report_dir)})" for p in others[:MAX_LINKED_FIGURES]
        )
        more = f" and {len(others) - MAX_LINKED_FIGURES} more" if len(others) > MAX_LINKED_FIGURES else ""
        lines.append(f"Other figures: {links}{more}.")
    return [x for line in lines for x in (line, "")]


def _not_run(command: str, detail: str = "") -> list[str]:
    script = command.split()[1] if command.startswith("python ") else ""
    missing = " (the script is not in this checkout yet)" if script and not (REPO / script).is_file() else ""
    return [f"not run yet: `{command}`{missing}{detail}", ""]


# ------------------------------------------------------------------ sections
def study_section(
    number: int, study: Study, logs: Path, report_dir: Path, files: CommittedFiles | None = None
) -> tuple[list[str], bool]:
    """One study's section, and whether its (committed) results were found."""
    files = files or CommittedFiles(logs)
    src = logs / study.key
    head = [f"## {number}. {study.title}", "", f"**The paper's claim.** {study.claim}", ""]
    summary = src / "summary.md"
    if not files.has(summary):
        detail = f" (`{study.key}/` exists but has no `summary.md` yet)" if src.is_dir() else ""
        return head + _not_run(study.command, detail), False
    text = summary.read_text(encoding="utf-8")
    body, linked = rebase_markdown(text, src, report_dir)
    source = f"**Our results** (`{_rel(summary, report_dir)}`, from `{study.command}`):"
    budget, where = study_budget(src, files)
    head.append(f"**Budget:** {budget or 'unknown'} (from {where}).")
    head.append("")
    from studies.claims import claims_of

    for c in claims_of(study.key):
        head += [f"**Primary metric of claim `{c.key}`:** {c.metric} (`{c.source}`).", ""]
    if claims_of(study.key) and "verdict (interval rule" not in text.lower():
        head += [
            "*This `summary.md` was written before the computed verdict rule; where its own verdict "
            "words differ from the table of claims at the top, the table (computed from the same "
            "CSV files) is the current verdict.*",
            "",
        ]
    return [*head, source, "", *body, "", *_figures(src, study.figures, report_dir, linked, files)], True


def bench_section(number: int, logs: Path, files: CommittedFiles | None = None) -> tuple[list[str], bool]:
    """The performance benchmark's figures (``bench.json``, when committed)."""
    files = files or CommittedFiles(logs)
    head = [f"## {number}. Performance benchmark (`mkalpha bench`)", "", f"**The paper.** {BENCH_CLAIM}", ""]
    path = logs / "bench.json"
    if not files.has(path):
        return head + _not_run("make bench", " (writes `logs/bench.json`)"), False
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        return [*head, f"`bench.json` is not valid JSON ({exc}); rerun `make bench`.", ""], False
    rows = ["| figure | value |", "| --- | --- |"]
    rows += [f"| `{k}` | {_fmt(v)} |" for k, v in _flatten(data)]
    note = "Definitions: the docstring of `mkalpha_mj/benchmarks/bench.py`."
    return [*head, "**Our figures** (`bench.json`):", "", *rows, "", note, ""], True


def demo_section(
    number: int, demo_dir: Path, report_dir: Path, files: CommittedFiles | None = None
) -> tuple[list[str], bool]:
    """The demo's summary (``demo_summary.md``): read from ``demo_dir`` when that folder was named
    (the demo's own report), else only if committed (``logs/demo/`` is ignored: never, in git)."""
    head = [f"## {number}. The demo (`make demo`)", "", f"**The paper.** {DEMO_CLAIM}", ""]
    summary = demo_dir / "demo_summary.md"
    if files is not None and files.in_git and not files.has(summary):
        return [*head, DEMO_NOT_COMMITTED, ""], False
    if not summary.is_file():
        return head + _not_run("make demo", f" (writes `{_rel(demo_dir, report_dir)}/`)"), False
    body, _ = rebase_markdown(summary.read_text(encoding="utf-8"), demo_dir, report_dir)
    return [*head, f"**Last run** (`{_rel(summary, report_dir)}`):", "", *body, ""], True


def _configs(
    logs: Path, is_kind: Callable[[dict[str, Any]], bool], files: CommittedFiles
) -> list[tuple[Path, dict[str, Any]]]:
    found = []
    for path in files.rglob(logs, "config.json"):
        if "checkpoint" in path.parts:
            continue
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        cfg = data.get("config") if isinstance(data, dict) else None
        if isinstance(cfg, dict) and isinstance(cfg.get("scene"), dict):  # read the scene's keys flat
            cfg = {**{k: v for k, v in cfg.items() if k != "scene"}, **cfg["scene"]}
            data = {**data, "config": cfg}
        if isinstance(cfg, dict) and is_kind(cfg):
            found.append((path, data))
    return found


def _is_evolution(cfg: dict[str, Any]) -> bool:
    return isinstance(cfg.get("task"), dict) and cfg.get("kind") in ("gp", "nn")


def _is_ga(cfg: dict[str, Any]) -> bool:
    return "region_weights" in cfg


def real_budget(cfg: dict[str, Any]) -> str:
    """A run's budget by its real size: the preset whose evaluations, runs and steps it has, else
    ``custom (...)`` (a run whose ``budget`` field says ``quick`` but has smoke sizes is ``smoke``)."""
    from mkalpha_mj.evolve.controllers.config import BUDGETS

    size = {k: cfg.get(k) for k in ("evaluations", "runs", "steps")}
    named = cfg.get("budget")
    order = [named, *BUDGETS] if named in BUDGETS else list(BUDGETS)
    for name in order:
        if all(BUDGETS[name][k] == v for k, v in size.items()):
            return str(name) if name == named else f"{name} (labelled {named})"
    return f"custom ({size['evaluations']} evaluations of {size['runs']} x {size['steps']})"


def runs_section(number: int, logs: Path, report_dir: Path, files: CommittedFiles | None = None) -> list[str]:
    """Every committed controller-evolution run under the logs, one row each (config, history, best)."""
    files = files or CommittedFiles(logs)
    lines = [f"## {number}. Controller evolution runs under `logs/`", ""]
    rows = []
    for path, data in _configs(logs, _is_evolution, files):
        cfg, run = data["config"], path.parent
        best = _read_json(run / "best_controller.json") if files.has(run / "best_controller.json") else None
        hist = run / "history.csv"
        last = hist.read_text(encoding="utf-8").strip().splitlines()[-1].split(",") if files.has(hist) else []
        done = f"{int(last[0]):,}" if last and last[0].isdigit() else "unfinished"
        fit = (
            f"{float(best['provenance']['fitness']):.1f}"
            if best and "fitness" in best.get("provenance", {})
            else ""
        )
        what = f"`{best['expr']}`" if best and best.get("expr") else ""
        if len(what) > 80:
            what = what[:77] + "...`"
        what = what.replace("|", "\\|")  # a pipe ends a table cell even in a code span (GFM)
        rows.append(
            f"| `{_rel(run, report_dir)}` | {cfg['kind']} | {real_budget(cfg)} | `{cfg['layout']}` | "
            f"{data.get('seed', '')} | {done} of {int(cfg['evaluations']):,} | {fit} | {what} |"
        )
    if not rows:
        return [*lines, "none yet: `mkalpha evolve gp --budget quick`", ""]
    head = "| run | kind | budget | layout | seed | evaluations | best fitness | best expression |"
    return [*lines, head, "| --- | --- | --- | --- | --- | --- | --- | --- |", *rows, ""]


def settings_section(
    number: int, logs: Path, report_dir: Path, files: CommittedFiles | None = None
) -> list[str]:
    """The settings the paper leaves open and the values the committed runs under the logs used."""
    files = files or CommittedFiles(logs)
    lines = [
        f"## {number}. Settings the paper leaves open",
        "",
        "Each is a config field with a stated default; the values below are read from the runs' "
        "`config.json` files (where runs differ, each value is given with the number of runs using it).",
        "",
    ]
    for title, found, table in (
        ("Sensor GA", _configs(logs, _is_ga, files), GA_SETTINGS),
        ("Controller evolution (GP and NN runs)", _configs(logs, _is_evolution, files), EVOLUTION_SETTINGS),
    ):
        lines += [f"### {title}", ""]
        if not found:
            lines += ["no run under `logs/` yet.", ""]
            continue
        lines += [
            f"From {len(found)} `config.json` file{'s' * (len(found) != 1)}.",
            "",
            "| setting | value | the paper |",
            "| --- | --- | --- |",
        ]
        for label, keys, paper in table:
            lines.append(f"| {label} | {_values([d['config'] for _, d in found], keys)} | {paper} |")
        lines.append("")
    online = [
        p for p in files.rglob(logs / "offline_vs_online", "config.json") if "checkpoint" not in p.parts
    ]
    online = [p for p in online if not _is_evolution((_read_json(p) or {}).get("config") or {})]
    lines += ["### On-line evolution (Nordin-Banzhaf)", ""]
    if not online:
        lines += ["no run under `logs/offline_vs_online/` yet.", ""]
    else:
        data = _read_json(online[0]) or {}
        lines += [
            f"Only partly confirmed from public sources, so every number is a setting; from "
            f"`{_rel(online[0], report_dir)}`:",
            "",
            "| setting | value |",
            "| --- | --- |",
            *[f"| `{k}` | {_fmt(v)} |" for k, v in _flatten(data.get("config", data))][:60],
            "",
        ]
    return lines


def _get(cfg: dict[str, Any], dotted: str) -> Any:
    value: Any = cfg
    for part in dotted.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def _values(configs: Sequence[dict[str, Any]], keys: str) -> str:
    counts: dict[str, int] = {}
    for cfg in configs:
        vals = [_get(cfg, k) for k in keys.split(",")]
        text = "missing" if all(v is None for v in vals) else " / ".join(_fmt(v) for v in vals)
        counts[text] = counts.get(text, 0) + 1
    if len(counts) == 1:
        return next(iter(counts))
    return "; ".join(
        f"{v} ({n} run{'s' * (n != 1)})" for v, n in sorted(counts.items(), key=lambda kv: -kv[1])
    )


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def _flatten(data: Any, prefix: str = "") -> list[tuple[str, Any]]:
    if isinstance(data, dict):
        out: list[tuple[str, Any]] = []
        for k in sorted(data):
            out += _flatten(data[k], f"{prefix}{k}.")
        return out
    if isinstance(data, list) and any(isinstance(v, (dict, list)) for v in data):
        return [(prefix.rstrip("."), f"{len(data)} entries")]
    return [(prefix.rstrip("."), data)]


# ------------------------------------------------------------------- report
def render_report(
    logs: Path, report_dir: Path, demo_dir: Path | None = None, budget: str | None = None
) -> str:
    """The whole report as markdown, with links relative to ``report_dir``.

    Raises:
        ValueError: When ``budget`` is given and a study ran at another one.
    """
    files = CommittedFiles(logs)
    found = budgets(logs, files)
    budget_lines = check_budgets(found, budget)
    sections: list[tuple[str, list[str], bool]] = []
    for i, study in enumerate(STUDIES, start=1):
        body, ok = study_section(i, study, logs, report_dir, files)
        sections.append((study.title, body, ok))
    n = len(STUDIES)
    body, ok = bench_section(n + 1, logs, files)
    sections.append(("Performance benchmark", body, ok))
    if demo_dir is None:  # the committed logs only: the demo's folder is ignored
        body, ok = demo_section(n + 2, logs / "demo", report_dir, files)
    else:  # a demo's own report names its folder
        body, ok = demo_section(n + 2, demo_dir, report_dir)
    sections.append(("The demo", body, ok))
    lines = [
        "# mkalpha_mj: the study report",
        "",
        "The paper's claims beside our results, one section per experiment (Chandrasekaran, Nadig, "
        "Rasheed: *Evolving Efficient Sensor Arrangement and Obstacle Avoidance Control Logic for a "
        "Miniature Robot*). Generated by `python studies/report.py` from the files under `logs/` "
        "only; nothing is re-run here. Each section quotes the study's own `summary.md`.",
        "",
        *budget_lines,
        *claims_table(logs, found, files),
        "| section | status |",
        "| --- | --- |",
    ]
    for i, (title, body, ok) in enumerate(sections, start=1):
        status = "results below" if ok else "not committed" if DEMO_NOT_COMMITTED in body else "not run yet"
        lines.append(f"| {i}. {title} | {status} |")
    lines.append(f"| {len(sections) + 1}. Controller evolution runs | |")
    lines.append(f"| {len(sections) + 2}. Settings the paper leaves open | |")
    lines.append("")
    for _, body, _ in sections:
        lines += body
    lines += runs_section(len(sections) + 1, logs, report_dir, files)
    lines += settings_section(len(sections) + 2, logs, report_dir, files)
    text = "\n".join(lines)
    return re.sub(r"\n{3,}", "\n\n", text).rstrip() + "\n"


def write_report(
    logs: Path, out: Path | None = None, *, demo_dir: Path | None = None, budget: str | None = None
) -> Path:
    """Write the report (default ``logs/REPORT.md``) and return its path.

    Raises:
        ValueError: If ``logs`` is not a directory.
    """
    logs = Path(logs)
    if not logs.is_dir():
        raise ValueError(f"no logs directory at {logs}")
    out = Path(out) if out is not None else logs / "REPORT.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    text = render_report(logs, out.parent, demo_dir, budget)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, out)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Write the report; 0 on success, 2 with a one-line error on bad input."""
    from studies.common.options import HelpFormatter

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--logs", type=Path, default=Path("logs"), help="the logs to read (default logs)")
    ap.add_argument("--out", type=Path, default=None, help="report file (default LOGS/REPORT.md)")
    ap.add_argument("--demo", type=Path, default=None, help="the demo's directory (default LOGS/demo)")
    ap.add_argument(
        "--budget",
        default=None,
        choices=["smoke", "quick", "scale", "paper"],
        help="require every study at this budget (else the report states each one's)",
    )
    args = ap.parse_args(argv)
    try:
        path = write_report(args.logs, args.out, demo_dir=args.demo, budget=args.budget)
    except (ValueError, OSError) as exc:
        print(f"report: error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    from studies.common.contract import run_study

    raise SystemExit(run_study("report", main))
