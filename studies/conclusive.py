"""Study: the conclusive runs of issue 13 (paper §4, §5, §6 at 10 seeds and scale).

The layout claim (paper §6, experiment 1: the GA's layout against the uniform
one, and against our sensor GA's best) and the GP-against-NN claim (§5) at the
size a reviewer asks for: 10 seeds per arm at 200 generation equivalents (the
``scale`` budget, 10,000 evaluations), and 3 seeds per arm at the paper's 1000
(Table 3's 50,000 evaluations). Every run evolves in the validated planar
fidelity (``logs/fidelity/``) with the paper's search and training protocol
(Table 3, 10 fixed episodes); final bests are tested on unseen episodes in the
planar fidelity and re-scored in the wheeled one.

Arms: ``gp_paper_ga``, ``gp_uniform``, ``gp_our_ga`` (GP on each layout of
:data:`mkalpha_mj.studies_common.ARMS`) and ``nn_paper_ga`` (the GA-evolved
network on the paper's layout). Seeds pair across arms: seed ``s`` gives every
arm the same training episodes.

Runs live under ``<runs>/<budget>/<arm>/seed_<n>/`` (default
``logs/conclusive/runs``), are reused when finished with the same config,
resumed from their checkpoint when interrupted, and run now otherwise, in
seed-major order so that a partial set stays balanced across arms.

Run: ``python studies/conclusive.py --phase runs`` (the runs only, resumable),
then ``python studies/conclusive.py`` (the analysis; runs what is missing).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mkalpha_mj.evolve.controller_run import EvolutionConfig
from mkalpha_mj.studies_common import ARMS, RunRecord, ensure_run, run_dir

OUT = Path("logs/conclusive")
RUN_ARMS: dict[str, tuple[str, str]] = {
    "gp_paper_ga": ("gp", "paper_ga"),
    "gp_uniform": ("gp", "uniform"),
    "gp_our_ga": ("gp", "our_ga"),
    "nn_paper_ga": ("nn", "paper_ga"),
}
"""Each arm's controller kind and layout (a key of :data:`mkalpha_mj.studies_common.ARMS`)."""
PLAN: dict[str, int] = {"scale": 10, "paper": 3}
"""Seeds per arm at each budget (issue 13, item 7)."""
SMOKE_PLAN: dict[str, int] = {"smoke": 2}
FIDELITY = "planar"


@dataclass(frozen=True)
class Job:
    """One evolution run of the study."""

    arm: str
    budget: str
    seed: int

    def config(self, fidelity: str = FIDELITY) -> EvolutionConfig:
        """The run's config: the budget preset, the paper's search and protocol, the arm's layout."""
        kind, layout = RUN_ARMS[self.arm]
        return EvolutionConfig.preset(kind, self.budget, layout=ARMS[layout], fidelity=fidelity)


def plan(budgets: dict[str, int]) -> list[Job]:
    """Every job, budget by budget (smallest first), seed-major within a budget."""
    return [
        Job(arm, budget, seed)
        for budget, seeds in budgets.items()
        for seed in range(seeds)
        for arm in RUN_ARMS
    ]


def run_jobs(
    jobs: Sequence[Job],
    runs: Path,
    *,
    fidelity: str = FIDELITY,
    backend: str = "process",
    workers: int | None = None,
    deadline: float | None = None,
) -> list[RunRecord]:
    """Run (or reuse, or resume) each job; stop starting new ones after ``deadline`` (``time.time()``)."""
    records = []
    for job in jobs:
        if deadline is not None and time.time() > deadline:
            print(f"conclusive: deadline passed, {job} not started", file=sys.stderr)
            break
        t0 = time.perf_counter()
        rec = ensure_run(
            job.arm,
            job.config(fidelity),
            job.seed,
            run_dir(runs, job.budget, job.arm, job.seed),
            backend=backend,
            workers=workers,
        )
        state = "reused" if rec.reused else f"{time.perf_counter() - t0:.0f} s"
        print(
            f"conclusive: {job.arm} {job.budget} seed {job.seed}: "
            f"fitness {float(rec.final['best_fitness']):.1f} ({state})",
            file=sys.stderr,
            flush=True,
        )
        records.append(rec)
    return records


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phase", choices=["runs", "all"], default="all", help="runs only, or runs and analysis")
    ap.add_argument("--budget", choices=["smoke", "full"], default="full", help="smoke: 2 seeds, smoke size")
    ap.add_argument("--runs", type=Path, default=OUT / "runs", help="where the evolution runs live")
    ap.add_argument("--backend", default="process", help="serial, process, ray or batch")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    ap.add_argument("--hours", type=float, default=None, help="start no run after this many hours")
    args = ap.parse_args(argv)
    budgets = SMOKE_PLAN if args.budget == "smoke" else PLAN
    deadline = None if args.hours is None else time.time() + 3600 * args.hours
    run_jobs(plan(budgets), args.runs, backend=args.backend, workers=args.workers, deadline=deadline)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
