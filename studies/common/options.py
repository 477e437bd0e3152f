"""The command line every study shares: help texts, budgets, ``--format``, the output folder.

* :func:`study_out`: where a study run writes (results are safe: a smaller
  run never overwrites committed results);
* :func:`study_parser`, :func:`parse_study_args`: the GP studies' arguments;
* :class:`HelpFormatter`, :func:`add_figure_format`: what every study's parser uses.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

from studies.common.committed import holds_committed
from studies.common.output import FIGURE_FORMATS

__all__ = [
    "BUDGET_ORDER",
    "COMMITTED_BUDGET",
    "HelpFormatter",
    "add_figure_format",
    "parse_study_args",
    "study_out",
    "study_parser",
]

BUDGET_ORDER = ("smoke", "quick", "scale", "paper")
"""Budget presets from the smallest to the largest."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``ArgumentDefaultsHelpFormatter`` that shows each option's default, except where the
    help already says it or there is none to show (None, False)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or any(action.default is v for v in (None, False, argparse.SUPPRESS)):
            return text
        return super()._get_help_string(action) or text


def study_out(
    default: Path,
    committed_budget: str,
    budget: str,
    out: Path | None,
    seeds: int | None = None,
    label: str | None = None,
) -> Path:
    """Where a study run writes (docs/decisions.md D12.8: results are safe); the one rule of every study.

    * ``out`` given: there;
    * else, at the committed budget (the one whose results are kept in git
      under ``default``): ``default`` itself;
    * else ``default / f"budget_{label}"`` (``logs/<study>/budget_smoke/``);
      ``label`` is the budget unless a study's run is smaller than its preset
      in another way (``quick_1min``: one-minute lives), and such a run is
      never at the committed budget.

    A folder holding files git tracks is refused unless it is ``default`` at the committed
    budget: a run at another budget, or pointed there by ``out``, never rewrites a committed file.
    The chosen folder is refused when it already holds a study's results
    (``summary.md``) of a larger budget, or of the same budget with more seeds
    (read from its ``config.json``, see :func:`write_study_config`), or of a
    budget that cannot be read (a ``summary.md`` without ``config.json``,
    taken to be ``committed_budget`` when the folder is ``default``): a smaller
    run never overwrites committed results.

    Raises:
        ValueError: When the folder holds results that the run would overwrite with a smaller one.
    """
    if budget not in BUDGET_ORDER:
        raise ValueError(f"unknown budget {budget!r}; choose from {', '.join(BUDGET_ORDER)}")
    default = Path(default)
    label = label or budget
    at_committed = budget == committed_budget and label == budget
    target = Path(out) if out is not None else default if at_committed else default / f"budget_{label}"
    if not (at_committed and target.resolve() == default.resolve()) and holds_committed(target):
        raise ValueError(
            f"{target} holds committed results; only a {committed_budget!r} run of its own study "
            f"rewrites them (a {label!r} run writes {default / f'budget_{label}'}): pass another --out"
        )
    if not (target / "summary.md").is_file():
        return target
    held_budget: str | None = None
    held_seeds: int | None = None
    held_label: str | None = None
    cfg_path = target / "config.json"
    if cfg_path.is_file():
        try:
            data = json.loads(cfg_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError:
            data = {}
        if isinstance(data, dict) and data.get("budget") in BUDGET_ORDER:
            held_budget = str(data["budget"])
            held_seeds = int(data["seeds"]) if isinstance(data.get("seeds"), int) else None
            held_label = str(data.get("run_label") or held_budget)
    elif target.resolve() == default.resolve():
        held_budget = held_label = committed_budget
    if held_budget is None:
        raise ValueError(
            f"{target} holds study results of unknown budget (no config.json); pass another --out"
        )
    smaller = (
        BUDGET_ORDER.index(budget) < BUDGET_ORDER.index(held_budget)
        or (budget == held_budget and seeds is not None and held_seeds is not None and seeds < held_seeds)
        or (budget == held_budget and label != held_label)
    )
    if smaller:
        held = f"budget {held_label!r}" + (f", {held_seeds} seeds" if held_seeds is not None else "")
        raise ValueError(
            f"{target} holds results of {held}; a {label!r} run"
            + (f" with {seeds} seeds" if seeds is not None else "")
            + " would overwrite them: pass another --out"
        )
    return target


def add_figure_format(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The shared ``--format png|svg|pdf`` option of every study's figures."""
    ap.add_argument("--format", default="png", choices=FIGURE_FORMATS, help="figure file format")
    return ap


def study_parser(
    doc: str,
    out: Path,
    runs: Path | None,
    paper_run: Path,
    seeds_help: str,
    runs_help: str,
    study: str | None = None,
) -> argparse.ArgumentParser:
    """The arguments every GP study script shares (budget, seeds, folders, unseen episodes, backend),
    each parsed as the CLI parses it (:mod:`studies.common.contract`)."""
    from studies.common.contract import SEED, SEED_COUNT, add_backend, add_out, study_arguments
    from studies.registry import SPECS

    study = study or Path(out).name
    committed = SPECS[study].committed_budget if study in SPECS else COMMITTED_BUDGET
    ap = study_arguments(f"{study}.py", doc)
    ap.add_argument(
        "--budget",
        default=committed,
        choices=["smoke", "quick", "scale", "paper"],
        help="run sizes: smoke (seconds, for tests), quick (minutes), paper (the paper's)",
    )
    ap.add_argument("--seeds", type=SEED_COUNT, default=3, help=seeds_help)
    add_out(ap, out, committed)
    ap.add_argument(
        "--runs",
        type=Path,
        default=None,
        help=f"{runs_help}; default {runs or 'OUT/runs'} at the committed output folder, else OUT/runs",
    )
    ap.add_argument("--eval-seed", type=SEED, default=0, help="root seed of the unseen episodes")
    ap.add_argument("--paper-run", type=Path, default=paper_run, help="the paper-budget run")
    add_backend(ap)
    add_figure_format(ap)
    ap.set_defaults(default_out=out, default_runs=runs, study=study, committed_budget=committed)
    return ap


COMMITTED_BUDGET = "quick"
"""The committed budget of a GP study missing from the registry (``studies.registry``, which
gives every registered study's)."""


def parse_study_args(ap: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse, choose the output folder (:func:`study_out`), claim it for the study
    (:func:`studies.common.contract.claim_folder`) and choose the runs folder: the shared one
    only when writing the committed folder, else ``OUT/runs`` (nothing under ``logs/`` when
    ``--out`` is elsewhere).

    Raises:
        ValueError: One line: a folder that holds larger results or another study's.
    """
    from studies.common.contract import check_owner, claim_folder

    args = ap.parse_args(argv)
    args.out = study_out(args.default_out, args.committed_budget, args.budget, args.out, args.seeds)
    check_owner(args.out, args.study)
    at_committed = args.out.resolve() == Path(args.default_out).resolve()
    if args.runs is None:
        args.runs = args.default_runs if at_committed and args.default_runs is not None else args.out / "runs"
    claim_folder(args.out, args.study)
    return args
