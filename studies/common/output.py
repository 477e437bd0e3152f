"""What a study writes: its ``config.json``, markdown, figures and progress lines.

* :func:`write_study_config`: a study's own ``config.json`` (budget, seeds, collision rule, machine);
* :func:`collision_rule_of`: the one collision rule of the objects a study simulated with;
* :func:`open_settings`: the settings the paper leaves open, with the values
  a run used, for each study's ``summary.md``;
* :func:`provenance_md`, :func:`md_table`, :func:`pm`: the summary's markdown;
* :func:`save_figure`, :func:`plot_band`: figures (``--format``).
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.evolve.controllers.config import EvolutionConfig
from mkalpha_mj.world.config import COLLISION_RULES, Scene, TaskConfig

__all__ = [
    "FIGURE_DPI",
    "FIGURE_FORMATS",
    "PAPER_AREA",
    "collision_rule_of",
    "finish_study",
    "md_table",
    "open_settings",
    "plot_band",
    "pm",
    "provenance_md",
    "save_figure",
    "say",
    "write_study_config",
    "write_summary",
]

PAPER_AREA = 254
"""The best GP individual's area in 600 decisions (§7); the paper gives no unit."""

FIGURE_DPI = 100
"""Resolution of every study figure."""

FIGURE_FORMATS = ("png", "svg", "pdf")
"""Formats a study can write its figures in (``--format``; png by default)."""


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


def collision_rule_of(*used: Any) -> str:
    """The collision rule (docs/collision-rule.md) of the objects a study simulated with, for its
    ``config.json``: each a :class:`TaskConfig`, a :class:`Scene`, a config holding a ``scene``
    (``EvolutionConfig``, ``OnlineConfig``, ``CodesignConfig``) or a run record holding a ``config``.

    Raises:
        ValueError: (one line) when there is none, or when they name more than one rule: a
            ``config.json`` names the one rule its episodes counted collisions by.
    """
    rules = {_rule_of(u) for u in used}
    if len(rules) != 1:
        raise ValueError(
            f"a study's episodes must count collisions by one rule, got {', '.join(sorted(rules)) or 'none'}"
        )
    return rules.pop()


def _rule_of(used: Any) -> str:
    obj = used
    for _ in range(3):  # a run record's config's scene's task, at most
        if isinstance(obj, Scene):
            obj = obj.task
        if isinstance(obj, TaskConfig):
            return obj.collision_rule
        obj = getattr(obj, "config", None) or getattr(obj, "scene", None)
    raise ValueError(f"no collision rule in a {type(used).__name__}")


def write_study_config(
    out: Path,
    study: str,
    budget: str,
    seeds: int,
    run_label: str | None = None,
    *,
    collision_rule: str | None,
    **extra: Any,
) -> Path:
    """A study's own ``config.json``: its budget, seeds, the collision rule its episodes counted
    collisions by (``TaskConfig.collision_rule``, docs/collision-rule.md; ``None``, JSON null, only
    for a study that simulates no episode), whatever else it states (primary metrics), and the
    machine it ran on (CPU count, platform, Python).

    :func:`study_out` and ``studies/report.py`` read ``budget`` and ``seeds`` from it.

    Raises:
        ValueError: (one line) for a ``collision_rule`` that is neither ``None`` nor one of
            :data:`~mkalpha_mj.world.config.COLLISION_RULES`, before anything is written.
    """
    if collision_rule is not None and collision_rule not in COLLISION_RULES:
        raise ValueError(
            f"unknown collision_rule {collision_rule!r}; choose one of {', '.join(COLLISION_RULES)} "
            "(or None for a study that simulates no episode)"
        )
    machine = _machine()
    data = {
        "study": study,
        "budget": budget,
        "run_label": run_label or budget,
        "seeds": int(seeds),
        "collision_rule": collision_rule,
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


def provenance_md(study: str, argv: Sequence[str] | None, seconds: float, script: str = "") -> str:
    """The closing lines of a study's ``summary.md``: how long it took, on what, and how to reproduce
    (with ``script``, the study's command file, default ``studies/<study>.py``)."""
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
            " ".join(["python", script or f"studies/{study}.py", *args]),
            "```",
            "",
        ]
    )


def write_summary(out: Path, study: str, text: str, argv: Sequence[str] | None, seconds: float) -> Path:
    """A study's ``summary.md``: its text, then the provenance epilogue (:func:`provenance_md`),
    written atomically; the one place every study ends its summary."""
    from mkalpha_mj.util.safe_io import atomic_write_text

    path = Path(out) / "summary.md"
    atomic_write_text(path, text + provenance_md(study, argv, seconds))
    return path


def finish_study(
    out: Path,
    study: str,
    text: str,
    argv: Sequence[str] | None,
    seconds: float,
    budget: str,
    seeds: int,
    run_label: str | None = None,
    *,
    collision_rule: str | None,
    **extra: Any,
) -> Path:
    """The epilogue of every study, once: ``config.json`` (:func:`write_study_config`, with the
    ``collision_rule`` its episodes used, and ``wall_s`` last) and ``summary.md`` with its provenance
    (:func:`write_summary`).

    Returns:
        The ``summary.md`` written.
    """
    write_study_config(
        out, study, budget, seeds, run_label, collision_rule=collision_rule, **extra, wall_s=round(seconds, 1)
    )
    return write_summary(out, study, text, argv, seconds)


def save_figure(fig: Any, out: Path, stem: str, fmt: str = "png") -> Path:
    """Save a matplotlib figure as ``out/<stem>.<fmt>`` (dpi :data:`FIGURE_DPI`) and return the path."""
    if fmt not in FIGURE_FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; choose from {', '.join(FIGURE_FORMATS)}")
    path = Path(out) / f"{stem}.{fmt}"
    fig.savefig(path, dpi=FIGURE_DPI, format=fmt)
    return path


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
