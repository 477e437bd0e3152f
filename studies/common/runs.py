"""The evolution runs the GP studies share (paper §6-§8, docs/decisions.md D11): reuse, records, spreads.

The three GP studies (``studies/gp_layout_vs_uniform.py``,
``studies/gp_exploration.py``, ``studies/gp_robustness.py``), and the
baseline and conclusive studies, share one set of evolution runs,
``<runs>/<budget>/<arm>/seed_<n>/``, each an ordinary ``mkalpha evolve gp``
directory (:mod:`mkalpha_mj.evolve.controllers.run`):

* :func:`ensure_run`: reuse a finished run whose ``config.json`` is the one
  asked for, resume an interrupted one, or run it; never overwrite a run made
  with other settings;
* :func:`load_run`, :func:`paper_run_status`: a run read back from its folder;
* :func:`spread`: means and spread across seeds per generation equivalent.

The reference controllers that give the numbers a scale are the library's
(:mod:`mkalpha_mj.controllers.reference`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from mkalpha_mj.controllers.files import Controller, load_controller
from mkalpha_mj.evolve.controllers.config import EvolutionConfig, config_from_json
from mkalpha_mj.evolve.controllers.run import run_evolution
from mkalpha_mj.evolve.rundir import is_finished

__all__ = [
    "ARMS",
    "ARM_TITLES",
    "RunRecord",
    "ensure_run",
    "history_frame",
    "hit_rate",
    "load_run",
    "long_history",
    "paper_run_status",
    "run_dir",
    "run_finished",
    "run_plan",
    "spread",
    "study_runs",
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


def run_finished(out_dir: Path) -> bool:
    """Whether a run folder holds a finished run: its best controller and its history (the one
    finished-run test of the studies; a run with only a checkpoint is unfinished)."""
    return is_finished(out_dir)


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
    from mkalpha_mj.evolve.controllers.run import load_config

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
    A run done here writes ``run_info.json`` with its measured wall time and CPU time (``cpu_s``:
    this process and the worker processes it waited for; a resumed run counts its last leg only,
    from ``resumed_from`` evaluations).

    Raises:
        ValueError: When ``out_dir`` holds a different run.
    """
    out = Path(out_dir)
    has_config = (out / "config.json").is_file()
    if has_config and not _same_config(out, config, seed):
        raise ValueError(f"{out} holds a run with other settings; choose another --runs directory")
    if has_config and run_finished(out):
        return load_run(out, arm, reused=True)
    resume = has_config and (out / "checkpoint" / "checkpoint.json").is_file()
    cpu0 = _cpu_s()
    result = run_evolution(
        config, seed, out, resume=resume, backend=backend, workers=workers, progress=progress
    )
    info = {
        "wall_s": result.wall_s,
        "cpu_s": round(_cpu_s() - cpu0, 3),
        "cache_hit_rate": result.cache_hit_rate,
        "episodes_simulated": result.episodes_simulated,
        "evaluations": result.evaluations,
        "fitness": result.fitness,
        "resumed_from": result.resumed_from,
        "backend": backend,
        "workers": workers if workers is not None else os.cpu_count(),
        "source": "measured by studies.common.runs.ensure_run (run_evolution's wall_s)",
    }
    (out / "run_info.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return load_run(out, arm, reused=False)


def _cpu_s() -> float:
    """CPU seconds (user and system) of this process and of the worker processes it has waited for:
    unlike wall time, not inflated when the machine is shared or the run is paused."""
    t = os.times()
    return float(t.user + t.system + t.children_user + t.children_system)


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


def run_plan(
    configs: Mapping[str, EvolutionConfig],
    budget: str,
    seeds: Sequence[int],
    runs: Path,
    *,
    backend: str = "process",
    workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[RunRecord]:
    """The runs of each arm's config and each seed, seed-major, in ``<runs>/<budget>/<arm>/seed_<n>``
    (reused, resumed or run now by :func:`ensure_run`): the studies' one way to plan runs of one
    budget (the conclusive study's plan adds budgets and ceiling climbs on top of it)."""
    records = []
    for seed in seeds:
        for arm, config in configs.items():
            if progress is not None:
                progress(f"{arm} seed {seed} ({budget})")
            out = run_dir(runs, budget, arm, seed)
            records.append(ensure_run(arm, config, seed, out, backend=backend, workers=workers))
    return records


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
    """The GP runs of each layout arm (:data:`ARMS`) and seed at ``budget`` (:func:`run_plan`)."""
    for arm in arms:
        if arm not in ARMS:
            raise ValueError(f"unknown arm {arm!r}; choose from {', '.join(ARMS)}")
    configs = {arm: EvolutionConfig.preset("gp", budget, layout=ARMS[arm]) for arm in arms}
    say = None if progress is None else (lambda text: progress(f"GP run {text}"))
    return run_plan(configs, budget, seeds, runs, backend=backend, workers=workers, progress=say)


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
    if run_finished(out):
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
