"""Study: ground truth of layout x controller, and co-evolution against the sequential design (issue 14).

The paper designs in two stages: the sensor GA picks the layout by formula (1)
(§3), then the GP evolves a controller for it (§4). This study measures that
choice against the whole design space of four sensors on 15 slots,
C(15, 4) = 1,365 layouts, in the planar fidelity (validated in ``logs/fidelity/``):

1. **screen** every layout: the best table that ``screen_evals`` evaluations of
   the table optimiser find (:func:`mkalpha_mj.evolve.hill_climb.hill_climb`:
   first-improvement hill climbing from the hand-written reactive rule, then
   from random tables), on the training episodes of seed ``--seed``
   (``episode_seeds(seed, "fitness", 0, runs)``, shared by every layout:
   common random numbers), evaluations counted as the GP counts them;
2. **refine** the top ``top_k`` layouts by screened fitness, a random sample of
   ``sample`` others, and the paper's, the uniform and each GA variant's layout,
   with ``refine_evals`` evaluations (a fresh climb, the screened best among its
   starts); Spearman's rho of screened against refined fitness on the random
   sample says how well screening ranks;
3. **held out**: every table is scored on ``heldout_runs`` episodes no search saw
   (``unseen_seeds(eval_seed, heldout_runs)``); the layouts are
   ranked on that score (refined where refined, else screened); the top
   ``wheeled_top`` are re-scored in the wheeled fidelity on the same episodes;
4. **formula (1)**: every layout's expected score under each sensor-GA variant
   (:mod:`mkalpha_mj.evolve.sensor_fitness`, the region weights' expectation),
   and Spearman's rho against the held-out fitness;
5. **compare** at equal evaluation budgets (``compare_evals`` per run,
   ``compare_seeds`` seeds): the sequential design (our sensor GA's
   ``fixed_count`` layout, then ``mkalpha evolve gp`` on it), co-evolution
   (``mkalpha evolve codesign --controller gp``: trees, as the GP), and the
   ground truth (the landscape's best layout and table, found with far more
   evaluations), every best scored on the held-out episodes.

Future-work variants of the paper (§8), as options:

* ``--failures``: the top ``wheeled_top`` layouts' best tables (and the paper's and
  our GA's) with each sensor stuck at 0 and at 1 at every decision, noise
  included (the table looked up with that bit forced), on the held-out
  episodes: ``failures.csv`` and which layouts degrade gracefully;
* ``--sensor-counts 1,2,3,4``: the layouts of each other count screened as the
  4-sensor ones (all C(15, N) at ``full``): ``counts.csv``, what each extra
  sensor buys. 5 and 6 sensors need the scene's 4-sensor limit
  (``layout.ROBOT_SENSORS`` through ``Scene``) lifted: not done;
* evolved motion (step length and turn range as genes): not done, since the
  planar fidelity was calibrated at the 2 cm step and 10-20 degree turns only.

Outputs under ``logs/codesign/`` (or ``--out``): ``layouts.csv`` (one row per
layout: genome, angles, formula (1) per variant, screened and refined fitness,
held-out fitness, area, collisions, wheeled re-score), ``compare.csv``,
``ranked.png`` (every layout ranked, the paper's, uniform and each GA
variant's best marked), ``slots_polar.png`` (each slot's marginal effect: mean
held-out fitness of the layouts with a sensor there minus of those without),
``screen_vs_refined.png``, ``summary.md`` and ``config.json``.

**Resumable.** Each layout's screening, refinement and scores are appended to a
JSON-lines journal under ``<out>/work/`` as soon as they are done (one line,
flushed and fsynced); a killed study continues at the first layout not in it,
and the comparison runs resume from their own checkpoints
(``<out>/work/runs/<arm>/seed_<n>``). ``work/`` is not committed.

**Budgets** (``--budget``; :data:`BUDGETS`): ``smoke`` (a handful of layouts
at toy sizes, a minute: tests), ``quick`` (60 layouts at full episode size) and
``full`` (all 1,365; the committed size). **Wall time**, measured on this
2-core machine (December 2026, while another study loaded it: load average
about 5): screening one layout at ``full`` size (100 evaluations of 10 planar
episodes of 600 decisions, then its 20 held-out episodes; 588 and 901 episodes
simulated, the rest served by the cache) took 112 s of wall time on the
2-worker process pool, for the paper's layout and for our GA's alike. So the
full study needs about 1,365 x 112 s = 42 h of screening; about 105
refinements of 1,000 evaluations at roughly 10 min each = 18 h and 20
comparison runs of 1,000 evaluations at about 5 min each = 2 h (both
extrapolated from the screening rate, not measured): about 62 h (2.6 days)
in all on this machine, less on an idle one. ``summary.md``
restates the screening cost from the run's own timings.

Run: ``python studies/codesign_landscape.py --budget full`` (resumable: run it
again after an interruption).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # `python studies/X.py`: the repo beside it

from mkalpha_mj.config import Scene, TaskConfig
from mkalpha_mj.controllers.files import load_controller
from mkalpha_mj.controllers.table import reactive_table, table_text
from mkalpha_mj.evaluator import Evaluator
from mkalpha_mj.evolve.codesign import run_codesign
from mkalpha_mj.evolve.codesign_config import CodesignConfig
from mkalpha_mj.evolve.controller_config import EvolutionConfig
from mkalpha_mj.evolve.controller_run import run_evolution
from mkalpha_mj.evolve.hill_climb import hill_climb
from mkalpha_mj.evolve.sensor_fitness import VARIANTS, FitnessModel, slot_regions
from mkalpha_mj.evolve.sensors_config import DEFAULT_REGION_WEIGHTS, SensorGAConfig
from mkalpha_mj.evolve.sensors_ga import run_ga
from mkalpha_mj.fitness_cache import FitnessCache
from mkalpha_mj.layout import PAPER_GENOME, parse_layout
from mkalpha_mj.safe_io import atomic_write_text
from mkalpha_mj.seeding import episode_seeds
from mkalpha_mj.unseen import unseen_seeds
from studies.common.options import HelpFormatter, add_figure_format, study_out
from studies.common.output import md_table, provenance_md, save_figure, say, write_study_config
from studies.common.runs import ARMS

STUDY = "codesign_landscape"
OUT = Path("logs/codesign")
N_SLOTS = 15
N_SENSORS = 4
UNIFORM = "uniform"
BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {
        "layouts": 8,
        "screen_evals": 12,
        "refine_evals": 24,
        "top_k": 2,
        "sample": 3,
        "runs": 2,
        "steps": 30,
        "heldout_runs": 2,
        "wheeled_top": 2,
        "compare_seeds": 1,
        "compare_evals": 50,
        "compare_budget": "smoke",
        "ga_budget": "smoke",
    },
    "quick": {
        "layouts": 60,
        "screen_evals": 50,
        "refine_evals": 200,
        "top_k": 8,
        "sample": 8,
        "runs": 10,
        "steps": 600,
        "heldout_runs": 10,
        "wheeled_top": 5,
        "compare_seeds": 2,
        "compare_evals": 200,
        "compare_budget": "quick",
        "ga_budget": "paper",
    },
    "full": {
        "layouts": 1365,
        "screen_evals": 100,
        "refine_evals": 1000,
        "top_k": 50,
        "sample": 50,
        "runs": 10,
        "steps": 600,
        "heldout_runs": 20,
        "wheeled_top": 20,
        "compare_seeds": 10,
        "compare_evals": 1000,
        "compare_budget": "quick",
        "ga_budget": "paper",
    },
}
"""Study sizes. ``layouts``: how many of the 1,365 (a seeded sample always holding the
paper's and the GA variants' layouts, all of them at ``full``); ``*_evals``: evaluations
per climb or run; ``runs`` x ``steps``: a training evaluation; ``compare_budget``: the
preset the comparison runs take their episode sizes from."""
RESULTS_BUDGET = {"smoke": "smoke", "quick": "quick", "full": "paper"}
"""The study budget as :func:`~studies.common.options.study_out` orders budgets
(``full`` is the committed one, ``logs/codesign/``)."""
CLIMB_BATCH = 10
FULL_ESTIMATE = (
    "Full size, measured on this 2-core machine under a concurrent study's load: screening one layout "
    "(100 evaluations of 10 x 600 planar decisions and 20 held-out episodes) took 112 s on the 2-worker "
    "pool, so 1,365 layouts take about 42 h; with about 18 h of refinement and 2 h of comparison runs "
    "(both extrapolated), the whole study about 62 h (2.6 days)."
)
"""The full-size wall-time estimate (module docstring), restated in every summary."""
ARM_OUR_GA = ARMS["our_ga"]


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


# ------------------------------------------------------------------------- the work
class Landscape:
    """Screens, refines and scores layouts through one evaluator (pool kept across layouts)."""

    def __init__(self, args: argparse.Namespace, size: dict[str, Any], journal: Journal) -> None:
        self.args = args
        self.size = size
        self.journal = journal
        self.train = episode_seeds(args.seed, "fitness", 0, size["runs"])
        self.heldout = unseen_seeds(args.eval_seed, size["heldout_runs"])
        self.task = TaskConfig(decisions=size["steps"])
        self.ev = Evaluator(self.scene(PAPER_GENOME), backend=args.backend, workers=args.workers)

    def scene(self, layout: str, fidelity: str = "planar") -> Scene:
        return Scene(layout, "maze", 0, self.task, fidelity=fidelity)

    def close(self) -> None:
        self.ev.close()

    def _use(self, layout: str, fidelity: str = "planar") -> None:
        self.ev.use_scene(self.scene(layout, fidelity))
        self.ev.cache = FitnessCache()  # one layout at a time: a cache per layout keeps memory flat

    def _score(self, table: Sequence[int]) -> dict[str, float]:
        ((fit, episodes),) = self.ev.fitness([tuple(table)], self.heldout)
        return {
            "fitness": float(fit),
            "area": float(np.mean([e.area_cells for e in episodes])),
            "collisions": float(np.mean([e.collisions for e in episodes])),
        }

    def climb(
        self, phase: str, layout: str, evals: int, extra: Sequence[tuple[str, Sequence[int]]] = ()
    ) -> dict[str, Any]:
        """One layout's climb of ``evals`` evaluations and its held-out score (journalled)."""
        done = self.journal.get(phase, layout)
        if done is not None:
            return done
        t0 = time.perf_counter()
        self._use(layout)
        lay = parse_layout(layout)
        starts = [("hand_reactive", reactive_table(lay.angles_deg)), *[(a, tuple(t)) for a, t in extra]]
        result = hill_climb(self.ev, self.train, starts, evals, self.args.seed, batch_size=CLIMB_BATCH)
        held = self._score(result.table)
        entry = {
            "phase": phase,
            "layout": layout,
            "table": table_text(result.table),
            "train": result.fitness,
            "evaluations": result.evaluations,
            "local_optimum": result.local_optimum,
            "heldout": held["fitness"],
            "area": held["area"],
            "collisions": held["collisions"],
            "episodes_simulated": result.episodes_simulated,
            "wall_s": time.perf_counter() - t0,
        }
        return self.journal.add(entry)

    def wheeled(self, layout: str, table: str) -> dict[str, Any]:
        """The held-out score of a table in the wheeled fidelity (journalled)."""
        done = self.journal.get("wheeled", layout)
        if done is not None:
            return done
        self._use(layout, "wheeled")
        held = self._score([int(c) for c in table])
        return self.journal.add({"phase": "wheeled", "layout": layout, "heldout": held["fitness"]})

    def failures(self, layout: str, table: str) -> dict[str, Any]:
        """Held-out fitness with each sensor stuck at 0 and at 1 (journalled)."""
        done = self.journal.get("failure", layout)
        if done is not None:
            return done
        self._use(layout)
        base = tuple(int(c) for c in table)
        scores = {}
        for k in range(len(layout.replace("0", ""))):
            for v in (0, 1):
                scores[f"{k}_{v}"] = self._score(stuck_table(base, k, v))["fitness"]
        return self.journal.add({"phase": "failure", "layout": layout, "scores": scores})

    def score_file(self, key: str, path: Path) -> dict[str, Any]:
        """The held-out score of a run's best controller (journalled under ``key``)."""
        done = self.journal.get("compare", key)
        if done is not None:
            return done
        ctl = load_controller(path)
        self._use(ctl.layout.spec)
        held = self._score(ctl.table)
        entry = {"phase": "compare", "layout": key, "design": ctl.layout.spec, **held}
        entry["train"] = float(ctl.provenance.get("fitness", math.nan))
        return self.journal.add(entry)


def stuck_table(table: Sequence[int], sensor: int, value: int) -> tuple[int, ...]:
    """The table of a robot whose sensor ``sensor`` reads ``value`` at every decision (noise included):
    every percept is looked up with bit ``sensor`` forced to ``value``."""
    mask = 1 << sensor
    return tuple(int(table[(p & ~mask) | (mask if value else 0)]) for p in range(len(table)))


def spearman(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rho (NaN with fewer than 3 pairs or a constant side)."""
    from scipy.stats import spearmanr

    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan
    return float(spearmanr(x, y).statistic)


def _rho(value: float) -> str:
    return f"{value:.3f}" if math.isfinite(value) else "n/a (fewer than 3 pairs, or a constant side)"


def _angles(genome: str) -> str:
    return " ".join(f"{a:g}" for a in parse_layout(genome).angles_deg)


# --------------------------------------------------------------------------- figures
def figures(frame: pd.DataFrame, marks: dict[str, str], uniform: float, out: Path, fmt: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ranked = frame.sort_values("best_heldout", ascending=False).reset_index(drop=True)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(np.arange(1, len(ranked) + 1), ranked["best_heldout"], color="0.4", lw=1, label="every layout")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, genome) in enumerate(marks.items()):
        hit = ranked.index[ranked["genome"] == genome]
        if len(hit):
            i = int(hit[0])
            ax.plot(i + 1, ranked.loc[i, "best_heldout"], "o", color=colours[k % len(colours)], label=label)
    if math.isfinite(uniform):
        ax.axhline(uniform, ls="--", color="k", lw=1, label="uniform (0/90/180/270, not a slot genome)")
    ax.set_xlabel("rank (1 = best)")
    ax.set_ylabel("held-out fitness (cells - 10 x collisions)")
    ax.set_title("Every 4-sensor layout, its best table found")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out, "ranked", fmt)
    plt.close(fig)

    effect = np.nan_to_num(slot_effects(frame))  # a slot no sampled layout uses (or all do): no bar
    fig = plt.figure(figsize=(5, 5))
    pax = fig.add_subplot(projection="polar")
    theta = np.radians([i * 360 / N_SLOTS for i in range(N_SLOTS)])
    pax.bar(theta, effect, width=np.radians(20), bottom=0.0, color=["C0" if e >= 0 else "C3" for e in effect])
    pax.set_theta_zero_location("E")  # type: ignore[attr-defined]  # forward (+x) to the right, counter-clockwise as the robot's angles
    pax.set_title(
        "Marginal effect of a sensor on each slot\n"
        "(held-out fitness with minus without; the ring at 0 = no effect)",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out, "slots_polar", fmt)
    plt.close(fig)

    both = frame.dropna(subset=["refined_train"])
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(both["screened_train"], both["refined_train"], s=12)
    ax.set_xlabel("screened training fitness")
    ax.set_ylabel("refined training fitness")
    fig.tight_layout()
    save_figure(fig, out, "screen_vs_refined", fmt)
    plt.close(fig)


def slot_effects(frame: pd.DataFrame) -> np.ndarray:
    """Per slot: mean held-out fitness of layouts with a sensor there minus of those without."""
    out = []
    for s in range(N_SLOTS):
        has = frame["genome"].str[s] == "1"
        if has.all() or not has.any():
            out.append(math.nan)
        else:
            out.append(float(frame.loc[has, "best_heldout"].mean() - frame.loc[~has, "best_heldout"].mean()))
    return np.array(out)


# ----------------------------------------------------------------------------- main
def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], formatter_class=HelpFormatter)
    ap.add_argument("--budget", choices=list(BUDGETS), default="quick", help="smoke, quick or full")
    ap.add_argument("--seed", type=int, default=0, help="root seed of the training episodes and climbs")
    ap.add_argument("--eval-seed", type=int, default=0, help="root seed of the held-out episodes")
    ap.add_argument("--out", type=Path, default=None, help=f"output folder (default {OUT} at full)")
    ap.add_argument("--backend", default="process", help="serial, process, ray or batch")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument(
        "--failures",
        action="store_true",
        help="future work: score the top layouts' tables with each sensor stuck at 0 and at 1",
    )
    ap.add_argument(
        "--sensor-counts",
        default="4",
        help="future work: comma-separated sensor counts within 1..4 to screen (4 is the landscape)",
    )
    add_figure_format(ap)
    args = ap.parse_args(argv)
    try:
        args.counts = sorted({int(c) for c in args.sensor_counts.split(",")})
    except ValueError:
        raise SystemExit(f"error: --sensor-counts {args.sensor_counts!r} is not a list of integers") from None
    if not all(1 <= c <= N_SENSORS for c in args.counts):
        raise SystemExit(f"error: --sensor-counts must lie within 1..{N_SENSORS} (the scene's limit)")
    size = BUDGETS[args.budget]
    try:
        args.out = study_out(OUT, "paper", RESULTS_BUDGET[args.budget], args.out, size["compare_seeds"])
    except ValueError as exc:
        raise SystemExit(f"error: {exc}") from None
    args.out.mkdir(parents=True, exist_ok=True)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    size = BUDGETS[args.budget]
    t_start = time.perf_counter()
    out: Path = args.out
    work = out / "work"
    ga = run_ga(SensorGAConfig.preset(size["ga_budget"]), seed=args.seed)
    ga_best = {v.variant: v.genome for v in ga.variants}
    genomes = chosen_layouts(size["layouts"], [PAPER_GENOME, *ga_best.values()], args.seed)
    journal = Journal(work / "journal.jsonl")
    land = Landscape(args, size, journal)
    try:
        say(f"{STUDY}: screening {len(genomes)} layouts at {size['screen_evals']} evaluations each")
        for i, g in enumerate(genomes):
            e = land.climb("screen", g, size["screen_evals"])
            if i % 10 == 0 or i == len(genomes) - 1:
                say(f"  {i + 1}/{len(genomes)} {g}: train {e['train']:.1f}, held-out {e['heldout']:.1f}")
        screen = {g: land.journal.get("screen", g) for g in genomes}
        order = sorted(genomes, key=lambda g: (-screen[g]["train"], g))  # type: ignore[index]
        top = order[: size["top_k"]]
        rng = np.random.default_rng(np.random.SeedSequence(args.seed, spawn_key=(14, 1)))
        rest = [g for g in order if g not in top]
        sample = sorted(
            rest[int(i)] for i in rng.choice(len(rest), size=min(size["sample"], len(rest)), replace=False)
        )
        special = [g for g in [PAPER_GENOME, *ga_best.values()] if g in screen]
        to_refine = list(dict.fromkeys([*top, *sample, *special]))
        say(f"{STUDY}: refining {len(to_refine)} layouts at {size['refine_evals']} evaluations each")
        for g in to_refine:
            s = screen[g]
            land.climb("refine", g, size["refine_evals"], [("screened", [int(c) for c in s["table"]])])  # type: ignore[index]
        uni_screen = land.climb("screen", UNIFORM, size["screen_evals"])
        uni = land.climb(
            "refine", UNIFORM, size["refine_evals"], [("screened", [int(c) for c in uni_screen["table"]])]
        )
        frame = landscape_frame(genomes, journal)
        wheeled_top = frame.sort_values("best_heldout", ascending=False).head(size["wheeled_top"])
        for g, table in zip(wheeled_top["genome"], wheeled_top["best_table"], strict=True):
            land.wheeled(g, table)
        frame = landscape_frame(genomes, journal)
        compare = comparison(args, size, land, ga_best["fixed_count"], work / "runs")
        failures = failure_frame(args, size, land, frame) if args.failures else None
        counts = count_frame(args, size, land, frame) if args.counts != [N_SENSORS] else None
    finally:
        land.close()
        journal.close()
    frame.to_csv(out / "layouts.csv", index=False, float_format="%.6g")
    compare.to_csv(out / "compare.csv", index=False, float_format="%.6g")
    by_genome: dict[str, list[str]] = {PAPER_GENOME: ["paper's GA layout"]}
    for v, g in ga_best.items():
        if g.count("1") == N_SENSORS:
            by_genome.setdefault(g, []).append(f"GA best, {v}")
    marks = {" = ".join(labels): g for g, labels in by_genome.items()}  # one mark per layout
    figures(frame, marks, float(uni["heldout"]), out, args.format)
    seconds = time.perf_counter() - t_start
    write_study_config(
        out,
        STUDY,
        RESULTS_BUDGET[args.budget],
        size["compare_seeds"],
        study_budget=args.budget,
        sizes=size,
        seed=args.seed,
        eval_seed=args.eval_seed,
        fidelity="planar",
        ga_best=ga_best,
        failures=bool(args.failures),
        sensor_counts=args.counts,
    )
    text = summary(args, size, frame, compare, ga_best, uni, sample, journal, seconds)
    if failures is not None:
        failures.to_csv(out / "failures.csv", index=False, float_format="%.6g")
        text += failure_md(failures)
    if counts is not None:
        counts.to_csv(out / "counts.csv", index=False, float_format="%.6g")
        text += count_md(counts)
    (out / "summary.md").write_text(text + provenance_md(STUDY, argv, seconds), encoding="utf-8")
    say(f"{STUDY}: wrote {out / 'summary.md'}")
    return 0


def landscape_frame(genomes: Sequence[str], journal: Journal) -> pd.DataFrame:
    """``layouts.csv``: one row per layout."""
    rows = []
    formula = formula_scores(genomes)
    for g in genomes:
        s = journal.get("screen", g)
        r = journal.get("refine", g)
        w = journal.get("wheeled", g)
        assert s is not None
        best = r if r is not None else s
        rows.append(
            {
                "genome": g,
                "angles": _angles(g),
                **formula.loc[g].to_dict(),
                "screened_train": s["train"],
                "screened_heldout": s["heldout"],
                "screened_table": s["table"],
                "refined_train": r["train"] if r else math.nan,
                "refined_heldout": r["heldout"] if r else math.nan,
                "best_table": best["table"],
                "best_heldout": best["heldout"],
                "area": best["area"],
                "collisions": best["collisions"],
                "wheeled_heldout": w["heldout"] if w else math.nan,
                "screen_wall_s": s["wall_s"],
            }
        )
    frame = pd.DataFrame(rows)
    frame["rank"] = frame["best_heldout"].rank(ascending=False, method="min").astype(int)
    return frame


def comparison(
    args: argparse.Namespace, size: dict[str, Any], land: Landscape, ga_layout: str, runs: Path
) -> pd.DataFrame:
    """Sequential (GA layout, then GP) against co-evolution (GP trees) at equal budgets, per seed."""
    rows = []
    preset = size["compare_budget"]
    common = {"evaluations": size["compare_evals"], "steps": size["steps"], "fidelity": "planar"}
    if preset == "smoke":
        common["runs"] = size["runs"]
    for seed in range(size["compare_seeds"]):
        seq_dir = runs / "sequential" / f"seed_{seed}"
        co_dir = runs / "codesign" / f"seed_{seed}"
        if not (seq_dir / "best_controller.json").is_file():
            config = EvolutionConfig.preset("gp", preset, layout=ga_layout, **common)
            resume = (seq_dir / "checkpoint" / "checkpoint.json").is_file()
            run_evolution(config, seed, seq_dir, resume=resume, backend=args.backend, workers=args.workers)
        if not (co_dir / "best_controller.json").is_file():
            cconfig = CodesignConfig.preset(preset, controller="gp", **common)
            resume = (co_dir / "config.json").is_file()
            run_codesign(cconfig, seed, co_dir, resume=resume, backend=args.backend, workers=args.workers)
        for arm, d in (("sequential", seq_dir), ("codesign", co_dir)):
            e = land.score_file(f"{arm}/seed_{seed}", d / "best_controller.json")
            rows.append(
                {
                    "arm": arm,
                    "seed": seed,
                    "layout": e["design"],
                    "train": e["train"],
                    "heldout": e["fitness"],
                    "area": e["area"],
                    "collisions": e["collisions"],
                    "evaluations": size["compare_evals"],
                }
            )
    return pd.DataFrame(rows)


def failure_frame(
    args: argparse.Namespace, size: dict[str, Any], land: Landscape, frame: pd.DataFrame
) -> pd.DataFrame:
    """``failures.csv``: the top layouts (and the paper's and our GA's) with one sensor stuck."""
    chosen = frame.sort_values("best_heldout", ascending=False).head(size["wheeled_top"])
    extra = frame[frame["genome"].isin([PAPER_GENOME, ARM_OUR_GA])]
    rows = []
    for r in pd.concat([chosen, extra]).drop_duplicates("genome").itertuples():
        e = land.failures(r.genome, r.best_table)
        slots = [i for i, c in enumerate(r.genome) if c == "1"]
        for key, fit in e["scores"].items():
            k, v = (int(x) for x in key.split("_"))
            rows.append(
                {
                    "genome": r.genome,
                    "rank": r.rank,
                    "sensor": k,
                    "slot": slots[k],
                    "angle_deg": slots[k] * 360 / N_SLOTS,
                    "stuck_at": v,
                    "intact_heldout": r.best_heldout,
                    "heldout": fit,
                    "drop": r.best_heldout - fit,
                }
            )
    return pd.DataFrame(rows)


def failure_md(failures: pd.DataFrame) -> str:
    """The summary's section on a failed sensor: worst and mean drop per layout."""
    agg = (
        failures.groupby(["genome", "rank", "intact_heldout"])["drop"]
        .agg(["max", "mean"])
        .reset_index()
        .sort_values("max")
    )
    rows = [[g, int(k), f"{i:.1f}", f"{m:.1f}", f"{a:.1f}"] for g, k, i, m, a in agg.itertuples(index=False)]
    lines = [
        "",
        "## One sensor failing after evolution (future work)",
        "",
        "Each layout's best table with one sensor stuck at 0 or at 1 at every decision (noise "
        "included), on the held-out episodes; sorted by the worst drop (most graceful first).",
        "",
        *md_table(["layout", "rank", "intact", "worst drop", "mean drop"], rows),
        "",
    ]
    return "\n".join(lines)


def count_frame(
    args: argparse.Namespace, size: dict[str, Any], land: Landscape, frame: pd.DataFrame
) -> pd.DataFrame:
    """``counts.csv``: per sensor count, the screened layouts' best and mean held-out fitness."""
    rows = []
    for n in args.counts:
        if n == N_SENSORS:
            held = frame["screened_heldout"]
            best = frame.loc[held.idxmax(), "genome"]
            screened = len(frame)
        else:
            k = math.comb(N_SLOTS, n)
            genomes = chosen_layouts(min(size["layouts"], k), [], args.seed, n)
            entries = [land.climb("screen", g, size["screen_evals"]) for g in genomes]
            held = pd.Series([e["heldout"] for e in entries])
            best = genomes[int(held.idxmax())]
            screened = len(genomes)
        rows.append(
            {
                "sensors": n,
                "layouts": screened,
                "of": math.comb(N_SLOTS, n),
                "best_heldout": float(held.max()),
                "best_genome": best,
                "mean_heldout": float(held.mean()),
            }
        )
    out = pd.DataFrame(rows)
    out["gain_over_one_fewer"] = out["best_heldout"].diff()
    return out


def count_md(counts: pd.DataFrame) -> str:
    """The summary's section on what each extra sensor buys (screened fitness)."""
    rows = [
        [
            int(r.sensors),
            f"{int(r.layouts)} of {int(r.of)}",
            r.best_genome,
            f"{r.best_heldout:.1f}",
            f"{r.mean_heldout:.1f}",
            "-" if not math.isfinite(r.gain_over_one_fewer) else f"{r.gain_over_one_fewer:+.1f}",
        ]
        for r in counts.itertuples()
    ]
    lines = [
        "",
        "## What each extra sensor buys (future work)",
        "",
        "Screened layouts of each count (held-out fitness of the screened best table; 5 and 6 sensors "
        "need the scene's 4-sensor limit lifted, not done).",
        "",
        *md_table(["sensors", "layouts", "best layout", "best", "mean", "gain over one fewer listed"], rows),
        "",
    ]
    return "\n".join(lines)


def summary(
    args: argparse.Namespace,
    size: dict[str, Any],
    frame: pd.DataFrame,
    compare: pd.DataFrame,
    ga_best: dict[str, str],
    uni: dict[str, Any],
    sample: Sequence[str],
    journal: Journal,
    seconds: float,
) -> str:
    n = len(frame)
    best = frame.sort_values("best_heldout", ascending=False).iloc[0]

    def rank_of(genome: str) -> str:
        hit = frame[frame["genome"] == genome]
        if hit.empty:
            return (
                "not a 4-sensor genome"
                if genome.count("1") != N_SENSORS
                else "not among the layouts screened"
            )
        r = hit.iloc[0]
        return f"rank {int(r['rank'])} of {n} (held-out {r['best_heldout']:.1f})"

    lines = [
        f"# Sensor layout x controller: the ground truth, and co-evolution (issue 14; budget {args.budget})",
        "",
        f"{n} four-sensor layouts{' (all of them)' if n == 1365 else ' (a seeded sample, not all 1,365)'}, "
        f"planar fidelity, training episodes {size['runs']} x {size['steps']} decisions of seed {args.seed}; "
        f"screening {size['screen_evals']} evaluations of first-improvement hill climbing from the "
        f"hand-written rule (then random tables) per layout, refinement {size['refine_evals']} for the top "
        f"{size['top_k']}, a random sample of {len(sample)} and the paper's / GA layouts; every table scored "
        f"on {size['heldout_runs']} held-out episodes (eval seed {args.eval_seed}).",
        "",
        "## Where the paper's layout and our GA's rank",
        "",
        f"* best layout: {best['genome']} ({best['angles']} deg), held-out {best['best_heldout']:.1f}",
        f"* the paper's {PAPER_GENOME}: {rank_of(PAPER_GENOME)}",
    ]
    for v, g in ga_best.items():
        lines.append(f"* our sensor GA, `{v}`: {g}: {rank_of(g)}")
    uni_rank = int((frame["best_heldout"] > uni["heldout"]).sum()) + 1
    lines.append(
        f"* uniform (0/90/180/270, off the slot grid): held-out {uni['heldout']:.1f}, would rank {uni_rank}"
    )
    lines += ["", "## Formula (1) against the true fitness", ""]
    rows = [[v, _rho(spearman(frame[f"formula_{v}"], frame["best_heldout"]))] for v in VARIANTS]
    lines += md_table(["variant", "Spearman rho with held-out fitness"], rows)
    lines += [
        "",
        "With the count fixed at 4, `literal`, `fixed_count` and `sensor_cost` are each a rising function "
        "of the same mean points, so they order the layouts identically; `redundancy` also penalises "
        "neighbouring sensors. Scores are each variant's expectation under the region weights "
        f"{', '.join(f'{w:g}' for w in DEFAULT_REGION_WEIGHTS)} (forward first).",
    ]
    samp = frame[frame["genome"].isin(sample)]
    rho = spearman(samp["screened_train"], samp["refined_train"])
    lines += [
        "",
        "## Screening against refinement",
        "",
        f"Spearman rho of screened against refined training fitness on the random sample of {len(samp)}: "
        f"{_rho(rho)} (figure `screen_vs_refined.png`).",
        "",
        "## What the sequential design loses",
        "",
    ]
    seq = frame[frame["genome"] == ga_best["fixed_count"]]
    pap = frame[frame["genome"] == PAPER_GENOME]
    for label, row in (("our GA's fixed_count layout", seq), ("the paper's layout", pap)):
        if not row.empty:
            loss = best["best_heldout"] - row.iloc[0]["best_heldout"]
            lines.append(f"* {label}: {loss:.1f} held-out fitness below the best layout's")
    if frame["wheeled_heldout"].notna().any():
        w = frame.dropna(subset=["wheeled_heldout"])
        lines += [
            "",
            f"Top {len(w)} re-scored in the wheeled fidelity: Spearman rho planar vs wheeled "
            f"{_rho(spearman(w['best_heldout'], w['wheeled_heldout']))}; "
            f"wheeled best {w.sort_values('wheeled_heldout').iloc[-1]['genome']}.",
        ]
    lines += [
        "",
        f"## Co-evolution vs sequential vs ground truth ({size['compare_evals']} evaluations per run)",
        "",
    ]
    agg = compare.groupby("arm")["heldout"].agg(["mean", "std", "count"]).reset_index()
    rows = [
        [a, f"{m:.1f}", f"{s:.1f}" if math.isfinite(s) else "-", str(int(c))]
        for a, m, s, c in agg.itertuples(index=False)
    ]
    rows.append(["ground truth (landscape best)", f"{best['best_heldout']:.1f}", "-", "-"])
    lines += md_table(["design", "held-out fitness mean", "std", "seeds"], rows)
    lines += [
        "",
        "Layouts co-evolution settled on: "
        + ", ".join(
            f"{r.layout} ({rank_of(r.layout)})" for r in compare[compare["arm"] == "codesign"].itertuples()
        ),
        "",
    ]
    walls = [e["wall_s"] for (p, _), e in journal.done.items() if p == "screen"]
    per = float(np.median(walls)) if walls else math.nan
    lines += [
        "## Cost",
        "",
        f"Median screening wall time per layout in this run: {per:.1f} s; all 1,365 at this budget: "
        f"{1365 * per / 3600:.1f} h. {FULL_ESTIMATE}",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
