"""The one steady-state evolutionary loop of the project (paper §3, §4, §5).

All three evolutionary searches of the paper are steady state: parents are
chosen by tournament, a child is bred, and the worst individual leaves the
population (Table 1 for the sensor GA, Table 3 for the GP and the hybrid
neural network). This module implements that loop once; a *problem* object
supplies what differs (how to make a random individual, how to breed, how to
evaluate a batch, how to encode an individual as JSON for checkpoints).

Details the paper leaves open, and what this loop does:

* **Replacement.** "The generated child was added to the population and then
  the individual with the worst fitness was removed" (§4): a child enters when
  its fitness is at least the current worst (ties admit the newcomer), and
  then the worst leaves. A child worse than everyone is discarded.
* **Tournament.** ``tournament_size`` contestants drawn uniformly *with*
  replacement; the fittest wins, ties go to the contestant drawn first.
  Contestants come from their own random stream, drawn in fixed blocks of
  :data:`~mkalpha_mj.evolve.loop.state.SELECT_BLOCK` indices (one numpy call per block rather than one per
  tournament: the loop's main cost for cheap problems such as the sensor GA);
  the block size is a constant, so results never depend on it changing.
* **Batches.** ``batch_size`` children are bred from the same population
  before any of them is inserted, so that a batch can be evaluated in
  parallel. ``batch_size=1`` is the textbook loop. The batch size is a config
  value, never the worker count, so results do not depend on the hardware.
* **Reseeding** (§4, "random seeding was done if no improvement in fitness was
  seen for a long time"): after ``reseed_after`` evaluations without a new best,
  the worst ``reseed_fraction`` of the population is replaced by random
  individuals. Reseeded individuals count against the budget.
* **Budget.** Evaluations are counted, including the initial population and
  reseeds; the run stops at exactly ``evaluations``.
* **Unique phenotypes** (off in the paper's configuration; docs/decisions.md D12.4): with
  ``unique_phenotypes`` the problem's ``phenotype(individual)`` (a controller's
  table) must differ from every member's: a bred child that repeats one is
  bred again (new tournaments), up to
  :data:`~mkalpha_mj.evolve.loop.state.UNIQUE_TRIES` times; one still a
  repeat is evaluated (it counts) but refused entry. Random individuals
  (initial population, reseeds) are redrawn up to ``UNIQUE_TRIES`` times and
  then accepted, so the population stays full.
* **Re-scoring** (a problem hook, for training episodes that change every
  generation equivalent, docs/decisions.md D12.2): a problem with a ``rescore(population,
  fitness, evaluations)`` method is asked at every ``log_every`` boundary; when
  it answers evaluations (not ``None``) they replace the stored fitnesses, and
  the best becomes the population's best on them. Re-scores do not count
  against the budget (the problem logs them with ``count_`` extras).

Randomness comes from one root seed split with :class:`numpy.random.SeedSequence`
into independent streams (initialisation and reseeding, breeding, tournament
selection); the problem derives its own evaluation seeds. This module holds the
loop's settings, what it exchanges with a problem and :func:`run`; the state and
the steps that change it are :mod:`mkalpha_mj.evolve.loop.state`. Checkpoints
hold the whole state, generator states included, so a resumed run continues
exactly as an uninterrupted one (:mod:`mkalpha_mj.evolve.loop.checkpoint`);
their file format and digests are :mod:`mkalpha_mj.evolve.loop.files`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from mkalpha_mj.evolve.loop.checkpoint import load_checkpoint, maybe_checkpoint, run_digest
from mkalpha_mj.evolve.loop.contract import Problem, Progress, RunResult, SteadyStateConfig
from mkalpha_mj.evolve.loop.files import CHECKPOINT_FILE, CheckpointError
from mkalpha_mj.evolve.loop.state import (
    WORST_FITNESS,
    breed_batch,
    emit_rows,
    initial_state,
    maybe_rescore,
    reseed,
)

__all__ = ["run"]

G = TypeVar("G")


def run(
    problem: Problem[G],
    config: SteadyStateConfig,
    seed: int,
    *,
    checkpoint_dir: str | os.PathLike[str] | None = None,
    resume: bool = False,
    fingerprint: Mapping[str, Any] | None = None,
    progress_fn: Callable[[Progress], None] | None = None,
    history_fn: Callable[[dict[str, Any]], None] | None = None,
) -> RunResult[G]:
    """Run the steady-state loop to its evaluation budget.

    Args:
        problem: The search's individuals, variation and fitness.
        config: Loop settings.
        seed: The run's root seed.
        checkpoint_dir: Where checkpoints go (atomic writes every
            ``config.checkpoint_every`` evaluations and at the end).
        resume: Continue from the checkpoint in ``checkpoint_dir``.
        fingerprint: JSON-ready description of everything that defines the run
            (config, problem settings); a checkpoint made under another
            fingerprint is refused.
        progress_fn: Called after every batch.
        history_fn: Called with each new history row.

    Returns:
        The best individual, the final population and the history rows.

    Raises:
        CheckpointError: When resuming from a missing, corrupt or foreign checkpoint.
    """
    digest = run_digest(config, seed, fingerprint)
    ckpt_path = Path(checkpoint_dir) / CHECKPOINT_FILE if checkpoint_dir is not None else None
    resumed_from: int | None = None
    if resume:
        if ckpt_path is None:
            raise CheckpointError("resume needs a checkpoint directory")
        state = load_checkpoint(ckpt_path, problem, digest, config)
        resumed_from = state.evaluations
    else:
        state = initial_state(problem, config, seed)
        emit_rows(state, config, history_fn, flush=False)
        maybe_rescore(problem, config, state)
        maybe_checkpoint(state, config, ckpt_path, digest, problem, force=False, last=0)

    last_ckpt = state.evaluations
    while state.evaluations < config.evaluations:
        # batches never cross a history row, so every row sits on a multiple of log_every
        room = min(
            config.evaluations - state.evaluations,
            config.log_every - state.evaluations % config.log_every,
        )
        if config.reseed_after is not None and state.since_improvement >= config.reseed_after:
            reseed(problem, config, state, room)
        else:
            breed_batch(problem, config, state, min(config.batch_size, room))
        finished = state.evaluations >= config.evaluations
        if finished or state.evaluations // config.log_every > len(state.history):
            emit_rows(state, config, history_fn, flush=finished)
            maybe_rescore(problem, config, state)
        if progress_fn is not None:
            finite = state.fitness[np.isfinite(state.fitness)]
            progress_fn(
                Progress(
                    evaluations=state.evaluations,
                    budget=config.evaluations,
                    best_fitness=state.best_fitness,
                    mean_fitness=float(finite.mean()) if finite.size else WORST_FITNESS,
                )
            )
        if ckpt_path is not None and maybe_checkpoint(
            state, config, ckpt_path, digest, problem, force=False, last=last_ckpt
        ):
            last_ckpt = state.evaluations
    maybe_checkpoint(state, config, ckpt_path, digest, problem, force=True, last=last_ckpt)
    return RunResult(
        best=state.best,
        best_fitness=state.best_fitness,
        best_extras=dict(state.best_extras),
        population=list(state.population),
        fitness=state.fitness.copy(),
        history=[dict(r) for r in state.history],
        evaluations=state.evaluations,
        reseeds=state.reseeds,
        resumed_from=resumed_from,
    )
