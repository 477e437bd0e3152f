"""Which ceiling method: a measurement (docs/ceiling-and-design.md, "Choosing the method").

At one budget, on the same layouts and seeds, it runs the ceiling search
(:func:`mkalpha_mj.evolve.design.ceiling.ceiling_search`) with each method (``ils``:
kicks from the incumbent; ``restarts``: random tables) and today's climb
(:func:`mkalpha_mj.evolve.climb.search.hill_climb`: fixed training episodes, every
entry's changes, choice on training fitness), all from the hand rule, and scores
each one's table on held-out test episodes (seed purpose ``evaluate``)::

    python -m mkalpha_mj.benchmarks.ceiling_methods --json logs/ceiling_methods.json
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from typing import Any

from mkalpha_mj.controllers.table import reactive_table
from mkalpha_mj.evaluate.evaluator import Evaluator
from mkalpha_mj.evolve.climb.search import hill_climb
from mkalpha_mj.evolve.design.ceiling import CeilingSettings, ceiling_search
from mkalpha_mj.world.config import Scene
from mkalpha_mj.world.seeding import child_rng, episode_seeds

__all__ = ["measure"]

LAYOUTS = ("101000010000010", "110000000000011")


def measure(
    layouts: tuple[str, ...] = LAYOUTS,
    seeds: tuple[int, ...] = (0, 1, 2),
    evaluations: int = 150,
    runs: int = 2,
    validation_runs: int = 4,
    steps: int = 100,
    test_runs: int = 20,
    backend: str = "serial",
) -> dict[str, Any]:
    """Test fitness of each method's table per (layout, seed), and the mean per method."""
    settings = CeilingSettings(evaluations=evaluations, runs=runs, validation_runs=validation_runs)
    rows: list[dict[str, Any]] = []
    for layout in layouts:
        scene = Scene(layout=layout).with_decisions(steps)
        hand = reactive_table(scene.sensor_layout.angles_deg)
        with Evaluator(scene, backend=backend) as ev:
            for seed in seeds:
                tables: dict[str, tuple[int, ...]] = {}
                wall: dict[str, float] = {}
                for method in ("ils", "restarts"):
                    t0 = time.perf_counter()
                    s = CeilingSettings(**{**asdict(settings), "method": method})
                    res = ceiling_search(ev, [("hand", hand)], s, seed, child_rng(seed, 29, 0))
                    tables[method], wall[method] = res.table, time.perf_counter() - t0
                t0 = time.perf_counter()
                climb = hill_climb(
                    ev, episode_seeds(seed, "fitness", 0, runs), [("hand", hand)], evaluations, seed
                )
                tables["climb"], wall["climb"] = climb.table, time.perf_counter() - t0
                tables["hand"] = hand
                test = episode_seeds(seed, "evaluate", 0, test_runs)
                scored = ev.fitness(list(tables.values()), test)
                for (name, table), (fit, _) in zip(tables.items(), scored, strict=True):
                    rows.append(
                        {
                            "layout": layout,
                            "seed": seed,
                            "method": name,
                            "test_fitness": fit,
                            "table": "".join(map(str, table)),
                            "wall_s": wall.get(name, 0.0),
                        }
                    )
    means = {
        m: float(sum(r["test_fitness"] for r in rows if r["method"] == m) / (len(layouts) * len(seeds)))
        for m in ("ils", "restarts", "climb", "hand")
    }
    return {
        "settings": {**asdict(settings), "steps": steps, "test_runs": test_runs, "seeds": list(seeds)},
        "rows": rows,
        "mean_test_fitness": means,
    }


def main() -> None:
    """Print the measurement (and write it as JSON with ``--json``)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", default=None)
    p.add_argument("--evaluations", type=int, default=150)
    p.add_argument("--steps", type=int, default=100)
    args = p.parse_args()
    out = measure(evaluations=args.evaluations, steps=args.steps)
    text = json.dumps(out, indent=2)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    for r in out["rows"]:
        print(f"{r['layout']} seed {r['seed']} {r['method']:9s} test {r['test_fitness']:8.2f}  {r['table']}")
    print("mean test fitness:", {k: round(v, 2) for k, v in out["mean_test_fitness"].items()})


if __name__ == "__main__":
    main()
