"""The study report: ``logs/REPORT.md`` from what is under ``logs/`` (docs/decisions.md D14).

Reads only the committed files under the logs (those git tracks; every file outside a
git work tree: :mod:`studies.common.committed`, docs/studies.md), never re-runs an
experiment. The layout (docs/studies.md, "The report's layout"), answer first:

1. the table of claims (:data:`studies.claims.CLAIMS`, :mod:`studies.report_claims`): per claim
   the paper's statement and figure, ours (a - b with its bootstrap 95% interval, n, the computed
   verdict), the collision rule and physics fidelity it was measured under (read from the
   committed ``config.json`` files, :mod:`studies.report_conditions`), the same claim under the
   other rule and in the other fidelity where a committed run has them (else ``not run``), and the
   bests' behaviour; beside it the conclusive claims in each physics model
   (:mod:`studies.report_models`);
2. one figure per claim, then one short section per study (what it ran and its verdicts, quoted
   or computed from its files, with a link to its full ``summary.md``), the demo (``--demo DIR``'s
   ``demo_summary.md``; ``logs/demo/`` is never committed), and every study's provenance in one
   table (:mod:`studies.report_body`);
3. appendices: superseded results (claims a larger study tests again, and the studies whose
   every claim is), the claims in full (tests, effect sizes), every committed controller-evolution
   run, the benchmark (``bench.json``) and, once, the settings the paper leaves open with the
   values the runs used (from their ``config.json`` files).

A study whose outputs are missing gets one line: ``not run yet: `python studies/<study>.py` ``; a
planned study whose spec waits for committed results (``Study.once_committed``: the re-run,
docs/rerun.md) is left out, with its claims, until its ``summary.md`` is committed.
Budgets are never mixed silently: each study's budget is read from its ``config.json`` (else from
its ``summary.md``'s command line) and shown beside its claims; when they differ, the report says
so below the table, and ``--budget B`` makes any study at another budget an error.

Run: ``python studies/report.py [--logs logs] [--out logs/REPORT.md] [--demo logs/demo] [--budget B]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script from anywhere: the library beside it
    sys.path.insert(0, str(REPO))

from studies.common.committed import CommittedFiles, read_json_object  # noqa: E402  (after the path set-up above)
from studies.report_body import (  # noqa: E402
    figures_section,
    not_run,
    provenance_section,
    rebase_markdown,
    rel,
    short_study_section,
    superseded_studies,
)
from studies.report_catalogue import (  # noqa: E402
    BENCH_CLAIM,
    DEMO_CLAIM,
    EVOLUTION_SETTINGS,
    GA_SETTINGS,
    STUDIES,
)
from studies.report_claims import (  # noqa: E402
    budgets,
    check_budgets,
    claims_full_table,
    claims_table,
    computed_claims,
    reported,
    study_budget,
    superseded_table,
)
from studies.report_models import MODEL_VIEWS, models_table  # noqa: E402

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
    "write_report",
]

APPENDIX = "## Appendix"
"""How each appendix heading starts: the report's body is everything before the first."""
SETTINGS_TITLE = "Settings the paper leaves open"
DEMO_NOT_COMMITTED = (
    "Not committed: `make demo` writes its outputs, and a report of its own, to `logs/demo/`, "
    "which git ignores (`python studies/report.py --demo logs/demo --out logs/demo/REPORT.md` "
    "renders them)."
)


def bench_section(label: str, logs: Path, files: CommittedFiles | None = None) -> tuple[list[str], bool]:
    """The performance benchmark's figures (``bench.json``, when committed), under heading ``label``."""
    files = files or CommittedFiles(logs)
    head = [f"## {label}. Performance benchmark (`mkalpha bench`)", "", f"**The paper.** {BENCH_CLAIM}", ""]
    path = logs / "bench.json"
    if not files.has(path):
        return head + not_run("make bench", REPO, " (writes `logs/bench.json`)"), False
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        return [*head, f"`bench.json` is not valid JSON ({exc}); rerun `make bench`.", ""], False
    rows = ["| figure | value |", "| --- | --- |"]
    rows += [f"| `{k}` | {_fmt(v)} |" for k, v in _flatten(data)]
    note = "Definitions: the docstring of `mkalpha_mj/benchmarks/bench.py`."
    return [*head, "**Our figures** (`bench.json`):", "", *rows, "", note, ""], True


def demo_section(
    demo_dir: Path, report_dir: Path, files: CommittedFiles | None = None
) -> tuple[list[str], bool]:
    """The demo's summary (``demo_summary.md``): read from ``demo_dir`` when that folder was named
    (the demo's own report), else only if committed (``logs/demo/`` is ignored: never, in git)."""
    head = ["## The demo (`make demo`)", "", f"**The paper.** {DEMO_CLAIM}", ""]
    summary = demo_dir / "demo_summary.md"
    if files is not None and files.in_git and not files.has(summary):
        return [*head, DEMO_NOT_COMMITTED, ""], False
    if not summary.is_file():
        return head + not_run("make demo", REPO, f" (writes `{rel(demo_dir, report_dir)}/`)"), False
    body, _ = rebase_markdown(summary.read_text(encoding="utf-8"), demo_dir, report_dir, demote=1)
    return [*head, f"**Last run** (`{rel(summary, report_dir)}`):", "", *body, ""], True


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


def runs_section(label: str, logs: Path, report_dir: Path, files: CommittedFiles | None = None) -> list[str]:
    """Every committed controller-evolution run under the logs, one row each (config, history, best)."""
    files = files or CommittedFiles(logs)
    lines = [f"## {label}. Controller evolution runs under `logs/`", ""]
    rows = []
    for path, data in _configs(logs, _is_evolution, files):
        cfg, run = data["config"], path.parent
        best_path = run / "best_controller.json"
        best = read_json_object(best_path) if files.has(best_path) else None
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
            f"| `{rel(run, report_dir)}` | {cfg['kind']} | {real_budget(cfg)} | `{cfg['layout']}` | "
            f"{data.get('seed', '')} | {done} of {int(cfg['evaluations']):,} | {fit} | {what} |"
        )
    if not rows:
        return [*lines, "none yet: `mkalpha evolve gp --budget quick`", ""]
    head = "| run | kind | budget | layout | seed | evaluations | best fitness | best expression |"
    return [*lines, head, "| --- | --- | --- | --- | --- | --- | --- | --- |", *rows, ""]


def settings_section(
    label: str, logs: Path, report_dir: Path, files: CommittedFiles | None = None
) -> list[str]:
    """The settings the paper leaves open and the values the committed runs under the logs used (the
    report's one list of them)."""
    files = files or CommittedFiles(logs)
    lines = [
        f"## {label}. {SETTINGS_TITLE}",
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
    online = [  # a life's own config.json (the study's beside them names no setting of the life)
        p
        for p in online
        if isinstance((read_json_object(p) or {}).get("config"), dict)
        and not _is_evolution((read_json_object(p) or {})["config"])
    ]
    lines += ["### On-line evolution (Nordin-Banzhaf)", ""]
    if not online:
        lines += ["no run under `logs/offline_vs_online/` yet.", ""]
    else:
        data = read_json_object(online[0]) or {}
        lines += [
            f"Only partly confirmed from public sources, so every number is a setting; from "
            f"`{rel(online[0], report_dir)}`:",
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
    results = computed_claims(logs, files)
    old = superseded_studies(results)
    shown = [s for s in STUDIES if reported(s.key, logs, files)]  # a planned study: once committed
    current = [s for s in shown if s.key not in old]
    later = [s for s in shown if s.key in old]
    if demo_dir is None:  # the committed logs only: the demo's folder is ignored
        demo, _ = demo_section(logs / "demo", report_dir, files)
    else:  # a demo's own report names its folder
        demo, _ = demo_section(demo_dir, report_dir)
    appendices = [
        ("A", "Superseded results"),
        ("B", "The claims in full"),
        ("C", "Controller evolution runs"),
        ("D", "Performance benchmark"),
        ("E", SETTINGS_TITLE),
    ]
    lines = [
        "# mkalpha_mj: the study report",
        "",
        "The paper's claims beside our results (Chandrasekaran, Nadig, Rasheed: *Evolving Efficient "
        "Sensor Arrangement and Obstacle Avoidance Control Logic for a Miniature Robot*). Generated "
        "by `python studies/report.py` from the committed files under `logs/` only; nothing is "
        "re-run here. The answer first: the table of claims; then one figure per claim, one short "
        "section per study (each links its full `summary.md`), the provenance of every study in one "
        "table, and the appendices ("
        + "; ".join(f"{k}: {t[0].lower()}{t[1:]}" for k, t in appendices)
        + ").",
        "",
        *claims_table(logs, found, files, results),
        *budget_lines,
        "## Figures: one per claim",
        "",
        *figures_section(logs, report_dir, files, results),
        "## The studies, one short section each",
        "",
    ]
    for i, study in enumerate(current, start=1):
        lines += short_study_section(str(i), study, logs, report_dir, files, results, REPO)[0]
    lines += demo
    lines += ["## Provenance", "", *provenance_section(logs, report_dir, files, shown)]
    lines += [
        f"{APPENDIX} A. Superseded results",
        "",
        "Claims a larger study tests again (more seeds, 10x the budget), each at its own budget beside "
        "the verdict of the claim that supersedes it, then the studies whose every claim is superseded.",
        "",
        *superseded_table(logs, found, files, results),
        *figures_section(logs, report_dir, files, results, superseded=True),
    ]
    for i, study in enumerate(later, start=1):
        lines += short_study_section(f"A.{i}", study, logs, report_dir, files, results, REPO)[0]
    lines += [
        f"{APPENDIX} B. The claims in full",
        "",
        "Every claim with its primary metric, both arms' means, the paired t-test (Holm-adjusted across "
        "the claims computed) and the rank test, and the effect sizes.",
        "",
        *claims_full_table(logs, found, files, results),
    ]
    lines += runs_section(f"{APPENDIX[3:]} C", logs, report_dir, files)
    lines += bench_section(f"{APPENDIX[3:]} D", logs, files)[0]
    lines += settings_section(f"{APPENDIX[3:]} E", logs, report_dir, files)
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
