"""The co-design study's work (docs/decisions.md D13): its journal, the layouts, and the evaluations it
journals.

:mod:`studies.codesign_landscape` runs the study; this module holds what it
runs on: :class:`Journal` (finished work, one JSON line each, surviving a
kill), the layout sets (every genome of N sensors on the 15 slots of §3,
formula (1) under each sensor-GA variant) and :class:`Landscape`, which
screens, refines and scores layouts through one evaluator whose worker pool
is kept across layouts.

Episode sets (all seeded from ``--seed`` / ``--eval-seed``, shared by every
layout: common random numbers):

* training: ``episode_seeds(seed, "fitness", 0, runs)``, the only episodes a
  climb sees;
* screening held-out: ``unseen_seeds(eval_seed, heldout_runs)``;
* refinement held-out: ``unseen_seeds(eval_seed, refine_heldout_runs)`` (the
  same seeds first, more of them), used by every score after screening: the
  refined layouts, the wheeled re-scores, the comparison runs' bests;
* confirmation: ``episode_seeds(eval_seed, "evaluate", 1, confirm_runs)``,
  epoch 1, disjoint from the held-out sets: the layouts chosen as best on the
  refinement held-out set are scored again here, so a reported loss is not
  inflated by having picked the best on the episodes that measure it.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.controllers.table import reactive_table, table_text
from mkalpha_mj.evaluate.cache import FitnessCache
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evaluate.unseen import UNSEEN_PURPOSE, unseen_seeds
from mkalpha_mj.evolve.climb.search import hill_climb
from mkalpha_mj.evolve.sensors.config import DEFAULT_REGION_WEIGHTS
from mkalpha_mj.evolve.sensors.fitness import VARIANTS, FitnessModel, slot_regions
from mkalpha_mj.util.safe_io import atomic_write_text
from mkalpha_mj.world.config import Scene, TaskConfig
from mkalpha_mj.world.layout import SIMULATED_MAX_SENSORS, parse_layout
from mkalpha_mj.world.seeding import episode_seeds

N_SLOTS = 15
N_SENSORS = 4
CLIMB_BATCH = 10
CONFIRM_EPOCH = 1
"""Seed epoch of the confirmation episodes (the held-out sets are epoch 0)."""
ROBUSTNESS: dict[str, tuple[float, ...]] = {
    "robot.sensor_cutoff_m": (0.06, 0.08, 0.10, 0.12, 0.15),
    "task.sensor_error_prob": (0.0, 0.02, 0.05, 0.10),
    "robot.floor_friction": (0.1, 0.3, 1.0, 2.0),
    "robot.motor_gain": (0.8, 0.9, 1.0, 1.1, 1.2),
    "robot.decision_jitter": (0.0, 0.1, 0.2, 0.4),
}
"""The robustness sweep (docs/decisions.md D13.4; domain randomisation one factor at a time, in the
wheeled fidelity): sensor range (the 10 cm cutoff of §2), sensor noise (a percept bit's flip
probability, 0.02 by default), the wheels' floor friction (1 as calibrated), the motor gain
(wheel rotation per commanded rotation) and the decision jitter (each decision's length varied
uniformly by up to that share of the 0.25 s period: at the 25 ms step, up to 1, 2 or 4 steps).
Each list holds the default."""
ANALOG_RANGE_M = 0.15
"""Range of the analog variant's sensors (a reading up to 15 cm; the digital sensor's is 10 cm)."""
DIGITAL_THRESHOLD_M = 0.10
"""The digital sensor's detection distance (§2), every analog threshold's start."""
ANALOG_THRESHOLDS_M: tuple[float, ...] = (0.04, 0.06, 0.08, 0.10, 0.12, 0.15)
"""The detection distances an analog sensor's threshold gene takes (docs/decisions.md D13.3)."""
MOTION_STEPS_M: tuple[float, ...] = (0.01, 0.02, 0.03, 0.04)
"""Step lengths of the evolved-motion variant (docs/decisions.md D13.3; 2 cm is this project's default)."""
MOTION_TURNS_DEG: tuple[tuple[float, float], ...] = ((5.0, 10.0), (10.0, 20.0), (20.0, 40.0))
"""Turn-angle ranges of the evolved-motion variant (§7: 10 to 20 degrees)."""


# --------------------------------------------------------------------------- journal
class Journal:
    """A JSON-lines file of finished work, keyed by ``(phase, layout)``; survives SIGKILL."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.done: dict[tuple[str, str], dict[str, Any]] = {}
        if path.is_file():
            with path.open("rb") as fh:
                for raw in fh:
                    if not raw.endswith(b"\n"):
                        break  # a line cut by a kill: redone
                    entry = json.loads(raw)
                    self.done[(entry["phase"], entry["layout"])] = entry
        path.parent.mkdir(parents=True, exist_ok=True)
        # drop a cut last line (atomically: a kill now loses nothing), then append
        lines = [json.dumps(e, sort_keys=True) + "\n" for e in self.done.values()]
        atomic_write_text(path, "".join(lines))
        self._fh = path.open("a", encoding="utf-8")

    def get(self, phase: str, layout: str) -> dict[str, Any] | None:
        return self.done.get((phase, layout))

    def add(self, entry: dict[str, Any]) -> dict[str, Any]:
        self._fh.write(json.dumps(entry, sort_keys=True) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.done[(entry["phase"], entry["layout"])] = entry
        return entry

    def walls(self, phase: str) -> list[float]:
        """Wall times of the entries of ``phase`` that recorded one."""
        return [float(e["wall_s"]) for (p, _), e in self.done.items() if p == phase and "wall_s" in e]

    def close(self) -> None:
        self._fh.close()


# ---------------------------------------------------------------------------- layouts
def all_layouts(n_sensors: int = N_SENSORS) -> list[str]:
    """Every genome of ``n_sensors`` sensors on 15 slots, in lexicographic order of their slots."""
    out = []
    for slots in itertools.combinations(range(N_SLOTS), n_sensors):
        out.append("".join("1" if i in slots else "0" for i in range(N_SLOTS)))
    return out


def chosen_layouts(n: int, must: Sequence[str], seed: int, n_sensors: int = N_SENSORS) -> list[str]:
    """``n`` layouts: those in ``must`` (of ``n_sensors`` sensors) and a seeded sample of the rest."""
    every = all_layouts(n_sensors)
    if n >= len(every):
        return every
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(14, 0, n_sensors)))
    keep = [g for g in dict.fromkeys(must) if g in every]
    rest = [g for g in every if g not in keep]
    picked = rng.choice(len(rest), size=max(0, n - len(keep)), replace=False)
    return sorted(keep + [rest[int(i)] for i in picked])


def formula_scores(genomes: Sequence[str]) -> pd.DataFrame:
    """Formula (1) of each genome under every variant: its expectation under the region weights."""
    regions = slot_regions(N_SLOTS)
    g = np.array([[int(c) for c in x] for x in genomes], dtype=float)
    out = {}
    for variant in VARIANTS:
        model = FitnessModel.from_rates(variant, DEFAULT_REGION_WEIGHTS, regions, N_SENSORS)
        out[f"formula_{variant}"] = model.fitness(g)
    return pd.DataFrame(out, index=list(genomes))


def stuck_table(table: Sequence[int], sensor: int, value: int) -> tuple[int, ...]:
    """The table of a robot whose sensor ``sensor`` reads ``value`` at every decision (noise included):
    every percept is looked up with bit ``sensor`` forced to ``value``."""
    mask = 1 << sensor
    return tuple(int(table[(p & ~mask) | (mask if value else 0)]) for p in range(len(table)))


# ------------------------------------------------------------------------- the work
class Landscape:
    """Screens, refines and scores layouts through one evaluator (pool kept across layouts)."""

    def __init__(self, args: argparse.Namespace, size: dict[str, Any], journal: Journal) -> None:
        self.args = args
        self.size = size
        self.journal = journal
        self.train = episode_seeds(args.seed, "fitness", 0, size["runs"])
        self.heldout = unseen_seeds(args.eval_seed, size["heldout_runs"])
        self.refine_heldout = unseen_seeds(args.eval_seed, size["refine_heldout_runs"])
        self.confirm_seeds = episode_seeds(
            args.eval_seed, UNSEEN_PURPOSE, CONFIRM_EPOCH, size["confirm_runs"]
        )
        self.task = TaskConfig(decisions=size["steps"])
        self.ev = Evaluator(self.scene("uniform"), backend=args.backend, workers=args.workers)

    def scene(self, layout: str, fidelity: str = "planar") -> Scene:
        return Scene(layout, "maze", 0, self.task, fidelity=fidelity)

    def close(self) -> None:
        self.ev.close()

    def _use(self, layout: str | Scene, fidelity: str = "planar") -> None:
        """Point the evaluator at a layout (in ``fidelity``) or at a whole scene."""
        self.ev.use_scene(layout if isinstance(layout, Scene) else self.scene(layout, fidelity))
        self.ev.cache = FitnessCache()  # one scene at a time: a cache per scene keeps memory flat

    def _score(self, table: Sequence[int], seeds: Sequence[int], episodes: bool = False) -> dict[str, Any]:
        ((fit, results),) = self.ev.fitness([tuple(table)], seeds)
        out: dict[str, Any] = {
            "fitness": float(fit),
            "area": float(np.mean([e.area_cells for e in results])),
            "collisions": float(np.mean([e.collisions for e in results])),
        }
        if episodes:  # per episode, in seed order: paired comparisons across layouts
            out["episode_fitness"] = [float(e.fitness) for e in results]
        return out

    def _journalled(self, phase: str, layout: str, work: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        """The journal's entry for ``(phase, layout)``, or ``work()``'s, timed and journalled."""
        done = self.journal.get(phase, layout)
        if done is not None:
            return done
        t0 = time.perf_counter()
        entry = {"phase": phase, "layout": layout, **work()}
        entry["wall_s"] = time.perf_counter() - t0
        return self.journal.add(entry)

    def climb(
        self, phase: str, layout: str, evals: int, extra: Sequence[tuple[str, Sequence[int]]] = ()
    ) -> dict[str, Any]:
        """One layout's climb of ``evals`` evaluations and its held-out score (journalled).

        ``screen`` is scored on the screening held-out set, ``refine`` on the refinement one
        (with each episode's fitness kept)."""

        def work() -> dict[str, Any]:
            self._use(layout)
            lay = parse_layout(layout, SIMULATED_MAX_SENSORS)
            starts = [("hand_reactive", reactive_table(lay.angles_deg)), *[(a, tuple(t)) for a, t in extra]]
            result = hill_climb(self.ev, self.train, starts, evals, self.args.seed, batch_size=CLIMB_BATCH)
            refined = phase != "screen"
            held = self._score(
                result.table, self.refine_heldout if refined else self.heldout, episodes=refined
            )
            return {
                "table": table_text(result.table),
                "train": result.fitness,
                "evaluations": result.evaluations,
                "local_optimum": result.local_optimum,
                "heldout": held.pop("fitness"),
                **held,
                "episodes_simulated": result.episodes_simulated,
            }

        return self._journalled(phase, layout, work)

    def wheeled(self, layout: str, table: str) -> dict[str, Any]:
        """A table's score on the refinement held-out set in the wheeled fidelity (journalled)."""

        def work() -> dict[str, Any]:
            self._use(layout, "wheeled")
            held = self._score([int(c) for c in table], self.refine_heldout, episodes=True)
            return {"table": table, "heldout": held.pop("fitness"), **held}

        return self._journalled("wheeled", layout, work)

    def confirm(self, layout: str, table: str, fidelity: str) -> dict[str, Any]:
        """A table's score on the confirmation episodes in ``fidelity`` (journalled)."""

        def work() -> dict[str, Any]:
            self._use(layout, fidelity)
            return {"table": table, **self._score([int(c) for c in table], self.confirm_seeds, episodes=True)}

        return self._journalled(f"confirm_{fidelity}", layout, work)

    def robust(self, layout: str, table: str, setting: str, value: float) -> dict[str, Any]:
        """A table's wheeled score with one setting of :data:`ROBUSTNESS` changed, on the first
        ``robust_runs`` confirmation episodes (journalled under ``robust <setting>=<value>``, the
        default point once, under ``robust default``)."""
        group, name = setting.split(".")
        base = self.scene(layout, "wheeled")
        default = getattr(getattr(base, group), name) == value
        phase = "robust default" if default else f"robust {setting}={value:g}"  # the default once

        def work() -> dict[str, Any]:
            part = dataclasses.replace(getattr(base, group), **{name: value})
            self._use(dataclasses.replace(base, **{group: part}))
            held = self._score([int(c) for c in table], self.confirm_seeds[: self.size["robust_runs"]])
            return {"setting": setting, "value": value, **held}

        return self._journalled(phase, layout, work)

    def motion(self, layout: str, table: str, step_m: float, turns: tuple[float, float]) -> dict[str, Any]:
        """The motion genes' variant at one point: the table climbed again (``motion_evals``
        evaluations from ``table`` and the hand rule, wheeled fidelity, the training episodes) with
        step length ``step_m`` and turns drawn in ``turns`` degrees, scored on the first
        ``robust_runs`` confirmation episodes (journalled)."""

        def work() -> dict[str, Any]:
            task = dataclasses.replace(self.task, step_m=step_m, turn_deg_min=turns[0], turn_deg_max=turns[1])
            self._use(dataclasses.replace(self.scene(layout, "wheeled"), task=task))
            lay = parse_layout(layout, SIMULATED_MAX_SENSORS)
            starts = [
                ("refined", tuple(int(c) for c in table)),
                ("hand_reactive", reactive_table(lay.angles_deg)),
            ]
            evals = self.size["motion_evals"]
            result = hill_climb(self.ev, self.train, starts, evals, self.args.seed, batch_size=CLIMB_BATCH)
            held = self._score(result.table, self.confirm_seeds[: self.size["robust_runs"]])
            return {
                "step_m": step_m,
                "turn_deg_min": turns[0],
                "turn_deg_max": turns[1],
                "table": table_text(result.table),
                "train": result.fitness,
                **held,
            }

        return self._journalled(f"motion step={step_m:g} turn={turns[0]:g}-{turns[1]:g}", layout, work)

    def analog_scene(self, layout: str, thresholds: Sequence[float], fidelity: str = "planar") -> Scene:
        """``layout``'s scene with analog sensors: readings up to :data:`ANALOG_RANGE_M`, sensor ``k``
        triggering below ``thresholds[k]``."""
        robot = dataclasses.replace(
            self.scene(layout).robot, sensor_cutoff_m=ANALOG_RANGE_M, sensor_thresholds_m=tuple(thresholds)
        )
        return dataclasses.replace(self.scene(layout, fidelity), robot=robot)

    def analog(self, layout: str, table: str, arm: str) -> dict[str, Any]:
        """The analog-sensor variant (§8's future work, docs/decisions.md D13.3): thresholds evolved with the
        table.

        Both arms start from ``table`` with every threshold at the digital sensor's 10 cm and
        spend the same evaluations on the training episodes (planar fidelity):

        * ``analog``: ``analog_rounds`` rounds of a first-improvement pass over each sensor's
          threshold in :data:`ANALOG_THRESHOLDS_M` (one sensor changed at a time), then
          ``analog_evals`` evaluations of the table climb under the thresholds found;
        * ``digital`` (the control): the thresholds stay at 10 cm, and the table climb gets all
          the evaluations the analog arm spent.

        The result is scored on the confirmation episodes in both fidelities (journalled under
        ``analog <arm>``)."""
        if arm not in ("analog", "digital"):
            raise ValueError(f"unknown analog arm {arm!r}")

        def work() -> dict[str, Any]:
            n = parse_layout(layout, SIMULATED_MAX_SENSORS).n_sensors
            best_table = tuple(int(c) for c in table)
            thresholds = [DIGITAL_THRESHOLD_M] * n
            spent = 0
            if arm == "analog":
                best = self._train(layout, best_table, thresholds)
                spent += 1
                for _ in range(self.size["analog_rounds"]):
                    for k in range(n):
                        current = thresholds[k]
                        for v in ANALOG_THRESHOLDS_M:
                            if v == current:  # each other value once: the pass costs the same every time
                                continue
                            trial = [*thresholds[:k], v, *thresholds[k + 1 :]]
                            fit = self._train(layout, best_table, trial)
                            spent += 1
                            if fit > best:
                                best, thresholds = fit, trial
                    self._use(self.analog_scene(layout, thresholds))
                    climbed = hill_climb(
                        self.ev,
                        self.train,
                        [("current", best_table)],
                        self.size["analog_evals"],
                        self.args.seed,
                        batch_size=CLIMB_BATCH,
                    )
                    spent += climbed.evaluations
                    best_table, best = climbed.table, climbed.fitness
            else:
                self._use(self.analog_scene(layout, thresholds))
                evals = self.analog_budget(n)
                climbed = hill_climb(
                    self.ev,
                    self.train,
                    [("current", best_table)],
                    evals,
                    self.args.seed,
                    batch_size=CLIMB_BATCH,
                )
                spent, best_table, best = climbed.evaluations, climbed.table, climbed.fitness
            entry: dict[str, Any] = {
                "arm": arm,
                "thresholds_m": thresholds,
                "table": table_text(best_table),
                "train": best,
                "evaluations": spent,
            }
            for fidelity in ("planar", "wheeled"):
                self._use(self.analog_scene(layout, thresholds, fidelity))
                held = self._score(best_table, self.confirm_seeds, episodes=True)
                entry[fidelity] = held
            return entry

        return self._journalled(f"analog {arm}", layout, work)

    def analog_budget(self, n_sensors: int) -> int:
        """Evaluations of either analog arm: the start, each round's threshold pass and table climb."""
        per_pass = n_sensors * (len(ANALOG_THRESHOLDS_M) - 1)
        return 1 + self.size["analog_rounds"] * (per_pass + self.size["analog_evals"])

    def _train(self, layout: str, table: Sequence[int], thresholds: Sequence[float]) -> float:
        """Training fitness of ``table`` under analog ``thresholds`` (planar fidelity)."""
        self._use(self.analog_scene(layout, thresholds))
        ((fit, _),) = self.ev.fitness([tuple(table)], self.train)
        return float(fit)

    def failures(self, layout: str, table: str) -> dict[str, Any]:
        """Held-out fitness (refinement set) with each sensor stuck at 0 and at 1 (journalled)."""

        def work() -> dict[str, Any]:
            self._use(layout)
            base = tuple(int(c) for c in table)
            scores = {}
            for k in range(len(layout.replace("0", ""))):
                for v in (0, 1):
                    scores[f"{k}_{v}"] = self._score(stuck_table(base, k, v), self.refine_heldout)["fitness"]
            return {"scores": scores}

        return self._journalled("failure", layout, work)

    def score_file(self, key: str, path: Path) -> dict[str, Any]:
        """The refinement held-out score of a run's best controller (journalled under ``key``)."""
        done = self.journal.get("compare", key)
        if done is not None:
            return done
        ctl = load_controller(path)
        self._use(ctl.layout.spec)
        held = self._score(ctl.table, self.refine_heldout)
        entry = {"phase": "compare", "layout": key, "design": ctl.layout.spec, **held}
        entry["train"] = float(ctl.provenance.get("fitness", math.nan))
        return self.journal.add(entry)
