"""On-line evolution in the style of Nordin and Banzhaf: one robot, one long life (paper §6, §7, ref. [5]).

The baseline the paper compares its offline GP with: a GP population that
lives on the robot and evolves while the robot drives. Only part of the
original method is confirmed (``docs/paper.md``, "Nordin and Banzhaf's on-line GP"), so every number below is
an
:class:`~mkalpha_mj.evolve.online.config.OnlineConfig` field with a stated default.

* **One life.** The whole run is a single dm-control explore episode
  (:func:`mkalpha_mj.tasks.load`) of ``minutes`` simulated minutes in the
  ``complex`` arena (140 x 180 cm, irregular border, pillars, loose objects).
  The environment is reset once, at the start; the robot is never re-placed
  between individuals, so each one inherits the situation its predecessor
  left (Nordin and Banzhaf's robot was never reset either).
* **Time.** A decision lasts ``TaskConfig.decision_period_s`` of simulated
  time, as offline (one percept read, one command, one motion primitive), so a
  minute is ``60 / decision_period_s`` decisions (240 at 0.25 s: 14,400 in 60
  minutes); the period must divide a minute into whole decisions.
* **Population and slices.** ``population`` (30) GP equation trees, the same
  representation, random initialisation and variation as the offline GP
  (:mod:`mkalpha_mj.controllers.gp`, Table 3). A tournament draws
  ``tournament_size`` (4) distinct individuals; each drives the robot for
  ``slice_decisions`` (5) decisions in turn, in the order drawn.
* **Fitness from the robot's own senses** (Nordin and Banzhaf: pleasure minus
  pain). Per decision: ``forward_pleasure`` when the controller commands
  forward (``backward_pleasure`` for backward; turns earn nothing); minus
  ``sensor_pain`` per triggered IR sensor in the percept it read; minus
  ``contact_pain`` while the bumper touches something; minus
  ``collision_pain`` at each collision onset. A slice's fitness is the mean
  over its decisions. The robot knows what it commanded and what its
  sensors and bumper report; it never sees its position or the area it has
  covered, so the fitness uses none of that.
* **Selection.** The better half of a tournament (the 2 best, ties to the one
  drawn first) breed: each child is ``gp.breed`` of the winners (one as
  receiver, the other as donor, then the other way round) with the
  tournament's fitness as the population's; the children replace the worse
  half. A child is first scored when a later tournament draws it.
* **The final best.** The individual of the final population with the highest
  mean slice fitness over its life, among those scored at least
  ``best_min_evaluations`` times (ties: more slices, then the older). It is
  what a robot running this method would keep; its 60-minute life as a fixed
  controller is measured by
  :func:`mkalpha_mj.evolve.online.life.fixed_life`.

Collisions are counted as offline (onsets of bumper contact,
:class:`mkalpha_mj.sim.episode.CollisionTracker`) and logged per simulated
minute. A physics blow-up (dm-control's ``PhysicsError``) ends the life early;
the result then says ``failed`` and where.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mkalpha_mj import __version__
from mkalpha_mj.controllers import gp
from mkalpha_mj.controllers.files import Controller, save_controller
from mkalpha_mj.evolve.loop.observers import EvolutionObserver, Observers
from mkalpha_mj.evolve.online.config import OnlineConfig
from mkalpha_mj.evolve.online.life import LifeResult, _Life, life_seed
from mkalpha_mj.util.safe_io import atomic_write_text
from mkalpha_mj.world.seeding import split_streams

if TYPE_CHECKING:
    from mkalpha_mj.sim.trace import EpisodeTrace

__all__ = [
    "Member",
    "OnlineResult",
    "best_episode",
    "run_online",
]


@dataclass
class Member:
    """One individual living on the robot.

    Attributes:
        tree: Its equation tree.
        table: Its percept table (compiled once).
        born: Its birth number (0 .. population - 1 for the initial ones).
        evaluations: Slices it has driven.
        fitness_sum: Sum of its slice fitnesses.
    """

    tree: gp.Tree
    table: tuple[int, ...]
    born: int
    evaluations: int = 0
    fitness_sum: float = 0.0

    @property
    def mean_fitness(self) -> float:
        """Mean slice fitness (NaN before its first slice)."""
        return self.fitness_sum / self.evaluations if self.evaluations else math.nan

    def to_json(self) -> dict[str, Any]:
        """JSON-ready summary."""
        mean = self.mean_fitness
        return {
            "expr": gp.to_text(self.tree),
            "born": self.born,
            "evaluations": self.evaluations,
            "mean_slice_fitness": None if math.isnan(mean) else mean,
        }


@dataclass
class OnlineResult(LifeResult):
    """The outcome of :func:`run_online`.

    Attributes:
        best: The final best individual.
        population: The final population.
        slice_starts: Decision index at which each slice began.
        tournaments: Tournaments completed (each bred children).
        children: Children bred.
        controller: The best as a controller file.
    """

    best: Member | None = None
    population: list[Member] = field(default_factory=list)
    slice_starts: list[int] = field(default_factory=list)
    tournaments: int = 0
    children: int = 0
    controller: Controller | None = None


def _choose_best(population: Sequence[Member], min_evaluations: int) -> Member | None:
    for need in (min_evaluations, 1):
        scored = [m for m in population if m.evaluations >= need]
        if scored:
            return max(scored, key=lambda m: (m.mean_fitness, m.evaluations, -m.born))
    return None


def run_online(
    config: OnlineConfig,
    seed: int,
    out_dir: str | os.PathLike[str] | None = None,
    *,
    progress: Callable[[str], None] | None = None,
    observers: Sequence[EvolutionObserver] = (),
) -> OnlineResult:
    """Live one on-line evolution and (with ``out_dir``) write its files.

    Files: ``config.json`` (config, seed, life seed), ``collisions_per_minute.csv``
    (:data:`~mkalpha_mj.evolve.online.life.MINUTE_COLUMNS` plus ``slices`` and ``tournaments``, cumulative),
    ``best_controller.json`` (kind ``gp``), ``population.json`` (the final
    population, best first) and ``result.json`` (totals and wall-clock time).

    Args:
        config: The run's settings.
        seed: Root seed.
        out_dir: Where the files go; ``None`` writes nothing.
        progress: Called with a line of text every simulated minute (a subscriber of the
            progress lines only).
        observers: Subscribers of the run (:mod:`mkalpha_mj.evolve.loop.observers`): the progress
            lines, then, once the life is over and the files are written, one row per
            simulated minute (the columns of ``collisions_per_minute.csv``) and the final
            best with its recorded episode (:func:`best_episode`); ``--record`` subscribes a
            :class:`mkalpha_mj.recording.RunRecording`.
    """
    report = Observers(observers, progress)
    report.on_start([])
    try:
        result = _live_online(config, seed, report)
        if out_dir is not None:
            _write(result, config, seed, Path(out_dir))
        for row in result.minutes.to_dict(orient="records") if report.observers else ():
            report.on_generation(row)
        controller = result.controller
        report.on_finish(
            controller, None if controller is None else lambda: best_episode(controller, config, seed)
        )
    finally:
        report.close()
    return result


RECORDED_DECISIONS = 600
"""Decisions of the recorded episode of an on-line run's best (§4's episode length)."""


def best_episode(controller: Controller, config: OnlineConfig, seed: int) -> EpisodeTrace:
    """The recorded episode of an on-line run's final best (``mkalpha online --record``):
    ``trace.trace_recorded_episode`` in the life's scene (its arena, task, robot and arena
    settings, ``--set`` overrides included) with the best's layout and root seed ``seed``, 600
    decisions (an offline episode's length, not the life's)."""
    from mkalpha_mj.sim import trace

    scene = replace(config.scene, layout=controller.layout.spec).with_decisions(RECORDED_DECISIONS)
    return trace.trace_recorded_episode(controller.table, scene, seed)


def _live_online(config: OnlineConfig, seed: int, report: Observers) -> OnlineResult:
    """The life of :func:`run_online`, its status lines to ``report``."""
    init_rng, breed_rng, select_rng = split_streams(seed, 3)
    n = config.scene.sensor_layout.n_sensors
    gcfg = config.gp

    def member(tree: gp.Tree, born: int) -> Member:
        return Member(tree, gp.table(tree, n), born)

    population = [member(gp.random_individual(init_rng, gcfg, n, i), i) for i in range(config.population)]
    births = config.population
    start = time.perf_counter()
    life = _Life(config, seed)
    per = config.decisions_per_minute
    slices = np.zeros(config.minutes, dtype=np.int64)
    done_by_minute = np.zeros(config.minutes, dtype=np.int64)
    slice_starts: list[int] = []
    tournaments = 0
    half = config.tournament_size // 2
    last_minute = 0
    # the bar from the start
    report.on_progress(f"online: minute 0/{config.minutes}, collisions 0, tournaments 0")
    while not life.done:
        drawn = [int(i) for i in select_rng.choice(config.population, config.tournament_size, replace=False)]
        scores: list[float] = []
        for i in drawn:
            if life.done:
                break
            ind = population[i]
            slice_starts.append(life.t)
            slices[life.t // per] += 1
            total, steps = 0.0, 0
            while steps < config.slice_decisions and not life.done:
                total += life.step(ind.table)
                steps += 1
            score = total / steps
            ind.evaluations += 1
            ind.fitness_sum += score
            scores.append(score)
        if len(scores) == len(drawn):
            order = sorted(range(len(drawn)), key=lambda j: -scores[j])  # stable: ties to the first drawn
            winners = [drawn[j] for j in order[:half]]
            losers = [drawn[j] for j in order[half:]][::-1]  # the worst is replaced first
            win_fit = [scores[j] for j in order[:half]]
            fitness = np.asarray(scores)
            children = []
            for j in range(half):
                a, b = j, (j + 1) % half
                parents = [population[winners[a]].tree] + ([population[winners[b]].tree] if half > 1 else [])
                pfit = [win_fit[a]] + ([win_fit[b]] if half > 1 else [])
                children.append(gp.breed(parents, pfit, fitness, breed_rng, gcfg, n))
            for slot, child in zip(losers, children, strict=True):
                population[slot] = member(child, births)
                births += 1
            tournaments += 1
            done_by_minute[(life.t - 1) // per] += 1
        minute = life.t // per
        if minute > last_minute:
            last_minute = minute
            report.on_progress(
                f"online: minute {minute}/{config.minutes}, collisions {int(life.collisions.sum())}, "
                f"tournaments {tournaments}"
            )
    base = life.finish(time.perf_counter() - start)
    frame = base.minutes
    frame["slices"] = slices[: len(frame)]
    frame["tournaments"] = np.cumsum(done_by_minute)[: len(frame)]
    best = _choose_best(population, config.best_min_evaluations)
    result = OnlineResult(
        frame,
        base.metrics,
        base.resets,
        base.failed,
        base.wall_s,
        base.sim_time_s,
        best=best,
        population=population,
        slice_starts=slice_starts,
        tournaments=tournaments,
        children=births - config.population,
    )
    if best is not None:
        result.controller = Controller.from_tree(
            best.tree,
            config.scene.layout,
            {
                "seed": int(seed),
                "budget": "online",
                "method": "on-line GP (Nordin-Banzhaf style)",
                "arena": config.scene.arena,
                "arena_seed": config.scene.arena_seed,
                "minutes": config.minutes,
                "life_seed": life_seed(seed),
                "born": best.born,
                "slices": best.evaluations,
                "mean_slice_fitness": best.mean_fitness,
            },
            robot=config.scene.robot,
        )
    return result


def _write(result: OnlineResult, config: OnlineConfig, seed: int, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(
        out / "config.json",
        json.dumps(
            {
                "config": config.to_json(),
                "seed": int(seed),
                "life_seed": life_seed(seed),
                "decisions_per_minute": config.decisions_per_minute,
                "version": __version__,
            },
            indent=2,
            sort_keys=True,
        )
        + "\n",
    )
    atomic_write_text(
        out / "collisions_per_minute.csv", result.minutes.to_csv(index=False, float_format="%.6g")
    )
    ranked = sorted(
        result.population,
        key=lambda m: (m is not result.best, -(m.mean_fitness if m.evaluations else -math.inf), m.born),
    )
    atomic_write_text(out / "population.json", json.dumps([m.to_json() for m in ranked], indent=2) + "\n")
    if result.controller is not None:
        save_controller(result.controller.with_scene(config.scene), out / "best_controller.json")
    m = result.metrics
    summary = {
        "seed": int(seed),
        "minutes": config.minutes,
        "decisions": m.decisions,
        "collisions": m.collisions,
        "area_cells": m.area_cells,
        "tournaments": result.tournaments,
        "children": result.children,
        "resets": result.resets,
        "failed": result.failed,
        "wall_s": result.wall_s,
        "sim_time_s": result.sim_time_s,
        "best": result.best.to_json() if result.best is not None else None,
    }
    atomic_write_text(out / "result.json", json.dumps(summary, indent=2, sort_keys=True) + "\n")
