"""Shared pieces of the GP studies (paper §6-§8, issue 5 part 7): runs, spreads, references.

The three GP studies (``studies/gp_layout_vs_uniform.py``,
``studies/gp_exploration.py``, ``studies/gp_robustness.py``) share one set of
evolution runs, ``<runs>/<budget>/<arm>/seed_<n>/``, each an ordinary
``mkalpha evolve gp`` directory (:mod:`mkalpha_mj.evolve.controller_run`).
This module holds what they have in common, so that each script stays a thin
reader of the library:

* :func:`ensure_run`: reuse a finished run whose ``config.json`` is the one
  asked for, resume an interrupted one, or run it; never overwrite a run made
  with other settings;
* :func:`spread`: means and spread across seeds per generation equivalent;
* :func:`reference_tables`: simple controllers that give the numbers a scale
  (always forward, random tables, a hand-written reactive rule);
* :func:`open_settings`: the settings the paper leaves open, with the values
  a run used, for each study's ``summary.md``.

No module of the library imports this one.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.controllers.files import Controller, load_controller
from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evolve.controller_config import EvolutionConfig, config_from_json
from mkalpha_mj.evolve.controller_run import run_evolution
from mkalpha_mj.layout import SensorLayout, parse_layout
from mkalpha_mj.seeding import tagged_rng

__all__ = [
    "ARMS",
    "ARM_TITLES",
    "BUDGET_ORDER",
    "FIGURE_DPI",
    "FIGURE_FORMATS",
    "PAPER_AREA",
    "RunRecord",
    "ensure_run",
    "history_frame",
    "hit_rate",
    "load_run",
    "long_history",
    "md_table",
    "open_settings",
    "paper_run_status",
    "plot_band",
    "pm",
    "provenance_md",
    "reference_tables",
    "run_dir",
    "save_figure",
    "spread",
    "study_out",
    "study_runs",
    "write_study_config",
]

ARMS: dict[str, str] = {
    "paper_ga": "101000010000010",
    "uniform": "uniform",
    "our_ga": "110000000000011",
}
"""The layouts compared: the paper's GA layout (§3), the uniform one (§6), our sensor GA's best."""

ARM_TITLES: dict[str, str] = {
    "paper_ga": "paper's GA layout 101000010000010 (0, 48, 168, 312 deg)",
    "uniform": "uniform layout (0, 90, 180, 270 deg)",
    "our_ga": "our GA's fixed_count best 110000000000011 (0, 24, 312, 336 deg)",
}

RANDOM_TABLES_TAG = 0x5EED
"""The stream tag of :func:`reference_tables`' random tables (:func:`mkalpha_mj.seeding.tagged_rng`)."""

PAPER_AREA = 254
"""The best GP individual's area in 600 decisions (§7); the paper gives no unit."""

FIGURE_DPI = 100
"""Resolution of every study figure."""

FIGURE_FORMATS = ("png", "svg", "pdf")
"""Formats a study can write its figures in (``--format``; png by default)."""

BUDGET_ORDER = ("smoke", "quick", "scale", "paper")
"""Budget presets from the smallest to the largest."""


@dataclass
class RunRecord:
    """One finished evolution run, as read back from its directory.

    Attributes:
        arm: Which layout arm (a key of :data:`ARMS`, or ``paper_run``).
        seed: The run's root seed.
        out_dir: Its directory.
        config: Its config.
        controller: The best controller.
        history: ``history.csv`` as numbers.
        wall_s: Measured wall time, if this project measured it (``run_info.json``).
        cache_hit_rate: Share of episodes served by the fitness cache (from ``history.csv``).
        reused: Whether the run was found finished rather than run now.
    """

    arm: str
    seed: int
    out_dir: Path
    config: EvolutionConfig
    controller: Controller
    history: pd.DataFrame
    wall_s: float | None
    cache_hit_rate: float
    reused: bool

    @property
    def final(self) -> pd.Series:
        """The last history row (the end of the run)."""
        return self.history.iloc[-1]


def run_dir(runs: Path, budget: str, arm: str, seed: int) -> Path:
    """Where a study run lives: ``<runs>/<budget>/<arm>/seed_<n>``."""
    return Path(runs) / budget / arm / f"seed_{seed}"


def _same_config(out_dir: Path, config: EvolutionConfig, seed: int) -> bool:
    """Whether the run's ``config.json`` (nested, or the flat form of runs made before the scene
    was nested) holds ``config`` and ``seed``: the parsed configs are compared."""
    data = json.loads((out_dir / "config.json").read_text(encoding="utf-8"))
    try:
        saved = config_from_json(data.get("config"))
    except ValueError:
        return False
    return bool(saved == config and int(data.get("seed", -1)) == seed)


def history_frame(out_dir: Path) -> pd.DataFrame:
    """A run's ``history.csv`` as a numeric frame."""
    frame = pd.read_csv(Path(out_dir) / "history.csv")
    return frame.apply(pd.to_numeric, errors="coerce")


def hit_rate(history: pd.DataFrame) -> float:
    """Share of a run's episodes served by the fitness cache."""
    total = float(history["count_episodes"].sum())
    return float(history["count_cache_hits"].sum()) / total if total else math.nan


def load_run(out_dir: Path, arm: str, reused: bool = True) -> RunRecord:
    """Read a finished run directory (``config.json``, ``history.csv``, ``best_controller.json``)."""
    from mkalpha_mj.evolve.controller_run import load_config

    out = Path(out_dir)
    config, seed = load_config(out)
    history = history_frame(out)
    info_path = out / "run_info.json"
    wall = None
    if info_path.is_file():
        wall = json.loads(info_path.read_text(encoding="utf-8")).get("wall_s")
    return RunRecord(
        arm,
        seed,
        out,
        config,
        load_controller(out / "best_controller.json"),
        history,
        wall,
        hit_rate(history),
        reused,
    )


def ensure_run(
    arm: str,
    config: EvolutionConfig,
    seed: int,
    out_dir: Path,
    *,
    backend: str = "process",
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> RunRecord:
    """The finished run of ``config`` and ``seed`` in ``out_dir``: reused, resumed or run now.

    A run made with any other config or seed is an error (nothing is overwritten).
    A run done here writes ``run_info.json`` with its measured wall time.

    Raises:
        ValueError: When ``out_dir`` holds a different run.
    """
    out = Path(out_dir)
    has_config = (out / "config.json").is_file()
    if has_config and not _same_config(out, config, seed):
        raise ValueError(f"{out} holds a run with other settings; choose another --runs directory")
    if has_config and (out / "best_controller.json").is_file() and (out / "history.csv").is_file():
        return load_run(out, arm, reused=True)
    resume = has_config and (out / "checkpoint" / "checkpoint.json").is_file()
    result = run_evolution(
        config, seed, out, resume=resume, backend=backend, workers=workers, progress=progress
    )
    info = {
        "wall_s": result.wall_s,
        "cache_hit_rate": result.cache_hit_rate,
        "episodes_simulated": result.episodes_simulated,
        "evaluations": result.evaluations,
        "fitness": result.fitness,
        "resumed_from": result.resumed_from,
        "backend": backend,
        "workers": workers if workers is not None else os.cpu_count(),
        "source": "measured by mkalpha_mj.studies_common.ensure_run (run_evolution's wall_s)",
    }
    (out / "run_info.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return load_run(out, arm, reused=False)


def spread(frame: pd.DataFrame, columns: Sequence[str], by: Sequence[str]) -> pd.DataFrame:
    """Mean, standard deviation (ddof 1), min, max and count of ``columns`` grouped by ``by``.

    Returns:
        One row per group; columns ``<col>_mean``, ``<col>_std``, ``<col>_min``,
        ``<col>_max`` and ``n``.
    """
    grouped = frame.groupby(list(by))
    parts = []
    for c in columns:
        agg = grouped[c].agg(["mean", "std", "min", "max"])
        agg.columns = [f"{c}_{k}" for k in agg.columns]
        parts.append(agg)
    out = pd.concat(parts, axis=1)
    out["n"] = grouped.size()
    return out.reset_index()


def reference_tables(
    layout: SensorLayout | str, seed: int = 0, random_tables: int = 5
) -> dict[str, list[tuple[int, ...]]]:
    """Simple controllers as tables, to give the evolved ones a scale (§7, §8).

    * ``always_forward``: command 0 for every percept;
    * ``random_table``: ``random_tables`` tables of uniform random commands,
      drawn from ``SeedSequence([seed, 0x5EED])``;
    * ``hand_reactive``: forward unless a front-half sensor (cos(angle) > 0) is
      triggered; then turn away from the side with more triggered front sensors
      (left side: angles in (0, 180) deg), turning left when they balance.

    Returns:
        Name -> list of tables (one table, except for the random ones).
    """
    lay = parse_layout(layout)
    n = 1 << lay.n_sensors
    rng = tagged_rng(seed, RANDOM_TABLES_TAG)
    randoms = [tuple(int(c) for c in rng.integers(0, 4, size=n)) for _ in range(random_tables)]
    reactive = reactive_table(lay.angles_deg)
    return {"always_forward": [(0,) * n], "random_table": randoms, "hand_reactive": [reactive]}


def open_settings(config: EvolutionConfig) -> list[str]:
    """Markdown bullets: every setting the paper leaves open that matters, with the value used."""
    t, a, g = config.scene.task, config.scene.arena_config, config.gp
    return [
        f"- Fitness weights (§4 says only 'weighted multi-objective'): `TaskConfig.area_weight` = "
        f"{t.area_weight:g} per cell, `TaskConfig.collision_penalty` = {t.collision_penalty:g} per "
        "collision (an assumption: one collision costs 10 cells).",
        f"- Area unit (§7 gives '254' without one): `TaskConfig.cell_m` = {t.cell_m:g} m, a cell of "
        f"{t.cell_m * 100:g} cm = one forward step (`step_m` = {t.step_m:g} m); area = distinct cells "
        "holding the robot's centre at the end of a decision.",
        f"- Noise (§4 names it, gives no levels): `sensor_error_prob` = {t.sensor_error_prob:g}, "
        f"`faulty_trigger_prob` = {t.faulty_trigger_prob:g}, `actuator_error_prob` = "
        f"{t.actuator_error_prob:g}.",
        f"- Decision period (not in the paper): `TaskConfig.decision_period_s` = "
        f"{t.decision_period_s:g} s; turns {t.turn_deg_min:g}-{t.turn_deg_max:g} deg per decision (§7).",
        f"- Episodes per fitness: {config.runs} x {config.steps} decisions (§4); the same "
        f"{config.runs} episode seeds for every individual of a run (common random numbers), drawn "
        "from the run's seed.",
        f"- Training maze (the paper's is not given): labmaze {a.maze_rows} x {a.maze_cols} cells of "
        f"{a.maze_cell_m:g} m, arena seed {config.scene.arena_seed}, {a.fixed_obstacles} fixed and "
        f"{a.moving_obstacles} moving obstacles ({a.obstacle_speed_m_s:g} m/s over "
        f"{a.moving_path_m:g} m).",
        f"- Loop: population {g.population_size}, tournament {config.tournament_size}, crossover "
        f"{g.crossover_prob:g}, mutation {g.mutation_prob:g} (Table 3); reseeding after "
        f"{config.reseed_after} evaluations without a new best ('a long time' in §4); batch of "
        f"{config.batch_size} children bred per step.",
    ]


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
    """Where a study run writes (issue 13, item 8: results are safe); the one rule of every study.

    * ``out`` given: there;
    * else, at the committed budget (the one whose results are kept in git
      under ``default``): ``default`` itself;
    * else ``default / f"budget_{label}"`` (``logs/<study>/budget_smoke/``);
      ``label`` is the budget unless a study's run is smaller than its preset
      in another way (``quick_1min``: one-minute lives), and such a run is
      never at the committed budget.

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


def write_study_config(
    out: Path, study: str, budget: str, seeds: int, run_label: str | None = None, **extra: Any
) -> Path:
    """A study's own ``config.json``: its budget, seeds and whatever else it states (primary metrics),
    and the machine it ran on (CPU count, platform, Python).

    :func:`study_out` and ``studies/report.py`` read ``budget`` and ``seeds`` from it.
    """
    machine = _machine()
    data = {
        "study": study,
        "budget": budget,
        "run_label": run_label or budget,
        "seeds": int(seeds),
        **extra,
        "machine": machine,
    }
    path = Path(out) / "config.json"
    path.write_text(json.dumps(data, indent=2, sort_keys=False, default=str) + "\n", encoding="utf-8")
    return path


def _machine() -> dict[str, Any]:
    import platform

    return {
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
    }


def provenance_md(study: str, argv: Sequence[str] | None, seconds: float) -> str:
    """The closing lines of a study's ``summary.md``: how long it took, on what, and how to reproduce."""
    args = list(sys.argv[1:] if argv is None else argv)
    m = _machine()
    return "\n".join(
        [
            "",
            "## Provenance",
            "",
            f"This invocation took {seconds:.0f} s on {m['cpus']} CPUs ({m['processor']}, "
            f"{m['platform']}, Python {m['python']}); finished runs found on disk were reused, not "
            "re-timed. Reproduce:",
            "",
            "```",
            " ".join(["python", f"studies/{study}.py", *args]),
            "```",
            "",
        ]
    )


def add_figure_format(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The shared ``--format png|svg|pdf`` option of every study's figures."""
    ap.add_argument("--format", default="png", choices=FIGURE_FORMATS, help="figure file format")
    return ap


def save_figure(fig: Any, out: Path, stem: str, fmt: str = "png") -> Path:
    """Save a matplotlib figure as ``out/<stem>.<fmt>`` (dpi :data:`FIGURE_DPI`) and return the path."""
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; choose from {', '.join(FIGURE_FORMATS)}")
    path = Path(out) / f"{stem}.{fmt}"
    fig.savefig(path, dpi=FIGURE_DPI, format=fmt)
    return path


def study_parser(
    doc: str, out: Path, runs: Path | None, paper_run: Path, seeds_help: str, runs_help: str
) -> argparse.ArgumentParser:
    """The arguments every GP study script shares (budget, seeds, folders, unseen episodes, backend)."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument(
        "--budget",
        default="quick",
        choices=["smoke", "quick", "scale", "paper"],
        help="run sizes: smoke (seconds, for tests), quick (minutes), paper (the paper's)",
    )
    ap.add_argument("--seeds", type=int, default=3, help=seeds_help)
    ap.add_argument(
        "--out", type=Path, default=None, help=f"output folder (default {out} at the committed budget)"
    )
    ap.add_argument("--runs", type=Path, default=runs, help=runs_help)
    ap.add_argument("--eval-seed", type=int, default=0, help="root seed of the unseen episodes")
    ap.add_argument("--paper-run", type=Path, default=paper_run, help="the paper-budget run")
    ap.add_argument("--backend", default="process", help="serial, process, ray or batch")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    add_figure_format(ap)
    ap.set_defaults(default_out=out)
    return ap


COMMITTED_BUDGET = "quick"
"""The budget whose GP-study results are kept in git (``logs/<study>/``)."""


def parse_study_args(ap: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse, check ``--seeds``, choose the output folder (:func:`study_out`) and create it."""
    args = ap.parse_args(argv)
    if args.seeds < 1:
        raise SystemExit("--seeds must be at least 1")
    try:
        args.out = study_out(args.default_out, COMMITTED_BUDGET, args.budget, args.out, args.seeds)
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    args.out.mkdir(parents=True, exist_ok=True)
    return args


def say(text: str) -> None:
    """A progress line on stderr."""
    print(text, file=sys.stderr)


def md_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    """A markdown table as lines."""
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return lines


def pm(mean: float, std: float, digits: int = 1) -> str:
    """``mean ± std`` as text; ``n/a (1 seed)`` for a std that is not a number (one value), never nan."""
    if mean is None or not math.isfinite(mean):
        return "n/a (no data)"
    if std is None or not math.isfinite(std):
        return f"{mean:.{digits}f} ± n/a (1 seed)"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def plot_band(ax: Any, agg: pd.DataFrame, column: str, label: str, **style: Any) -> None:
    """Mean of ``column`` across seeds against generation equivalents, shaded from min to max."""
    x = agg["generation_equivalent"]
    line = ax.plot(x, agg[f"{column}_mean"], label=label, **style)[0]
    if int(agg["n"].max()) > 1:
        ax.fill_between(
            x, agg[f"{column}_min"], agg[f"{column}_max"], color=line.get_color(), alpha=0.15, lw=0
        )


def study_runs(
    arms: Sequence[str],
    budget: str,
    seeds: Sequence[int],
    runs: Path,
    *,
    backend: str = "process",
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[RunRecord]:
    """The GP runs of each arm and seed at ``budget`` (reused, resumed or run now), seed-major."""
    records = []
    for seed in seeds:
        for arm in arms:
            if arm not in ARMS:
                raise ValueError(f"unknown arm {arm!r}; choose from {', '.join(ARMS)}")
            config = EvolutionConfig.preset("gp", budget, layout=ARMS[arm])
            if progress is not None:
                progress(f"GP run {arm} seed {seed} ({budget})")
            records.append(
                ensure_run(
                    arm,
                    config,
                    seed,
                    run_dir(runs, budget, arm, seed),
                    backend=backend,
                    workers=workers,
                    progress=None,
                )
            )
    return records


def long_history(records: Sequence[RunRecord]) -> pd.DataFrame:
    """All runs' histories in one frame, with ``arm`` and ``seed`` columns first."""
    parts = []
    for r in records:
        h = r.history.copy()
        h.insert(0, "seed", r.seed)
        h.insert(0, "arm", r.arm)
        parts.append(h)
    return pd.concat(parts, ignore_index=True)


def paper_run_status(path: Path) -> dict[str, Any] | None:
    """What a paper-budget run reached: finished (``history.csv``) or still going (its checkpoint).

    Returns:
        ``None`` when ``path`` holds no run; else a dict with ``finished``,
        ``evaluations``, ``budget``, ``best_fitness``, ``history`` (a frame),
        ``cache_hit_rate``, ``wall_s`` (from ``run_info.json``, else ``None``)
        and ``controller`` (finished runs only).
    """
    out = Path(path)
    if not (out / "config.json").is_file():
        return None
    data = json.loads((out / "config.json").read_text(encoding="utf-8"))
    info = {}
    if (out / "run_info.json").is_file():
        info = json.loads((out / "run_info.json").read_text(encoding="utf-8"))
    budget = int(data["config"]["evaluations"])
    if (out / "history.csv").is_file() and (out / "best_controller.json").is_file():
        history = history_frame(out)
        return {
            "finished": True,
            "evaluations": int(history["evaluations"].iloc[-1]),
            "budget": budget,
            "best_fitness": float(history["best_fitness"].iloc[-1]),
            "history": history,
            "cache_hit_rate": hit_rate(history),
            "wall_s": info.get("wall_s"),
            "controller": load_controller(out / "best_controller.json"),
            "info": info,
        }
    ckpt = out / "checkpoint" / "checkpoint.json"
    if not ckpt.is_file():
        return None
    state = json.loads(ckpt.read_text(encoding="utf-8"))
    history = pd.DataFrame(state["history"]).apply(pd.to_numeric, errors="coerce")
    return {
        "finished": False,
        "evaluations": int(state["evaluations"]),
        "budget": budget,
        "best_fitness": float(state["best_fitness"]),
        "history": history,
        "cache_hit_rate": hit_rate(history) if len(history) else math.nan,
        "wall_s": info.get("wall_s"),
        "controller": None,
        "info": info,
    }
