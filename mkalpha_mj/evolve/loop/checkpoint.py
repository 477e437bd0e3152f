"""A steady-state run's state in a checkpoint, and back (paper §4: runs that can be resumed).

:func:`maybe_checkpoint` writes the whole :class:`~mkalpha_mj.evolve.loop.state.LoopState`
(generator states and the selection block's position included) when one is due;
:func:`load_checkpoint` reads it back as strictly as fresh input. The file format,
its digests and field checks are :mod:`mkalpha_mj.evolve.loop.files`'.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from mkalpha_mj.evolve.loop.contract import Problem, StatefulProblem, SteadyStateConfig
from mkalpha_mj.evolve.loop.files import (
    CHECKPOINT_FORMAT,
    DECODE_ERRORS,
    CheckpointError,
    count_field,
    fingerprint_digest,
    fitness_value,
    json_float,
    read_checkpoint,
    write_checkpoint,
)
from mkalpha_mj.evolve.loop.state import Contestants, LoopState
from mkalpha_mj.util.safe_io import short

__all__ = ["load_checkpoint", "maybe_checkpoint", "run_digest"]

G = TypeVar("G")


def run_digest(config: SteadyStateConfig, seed: int, fingerprint: Mapping[str, Any] | None) -> str:
    """The digest of what defines a run: the loop settings (but ``checkpoint_every``), seed, problem."""
    loop = asdict(config)
    # checkpoint_every does not change results, so a run may resume with another value
    loop.pop("checkpoint_every", None)
    if not loop.get("unique_phenotypes"):  # a setting added later: absent = off, old digests hold
        loop.pop("unique_phenotypes", None)
    return fingerprint_digest({"loop": loop, "seed": int(seed), "problem": fingerprint or {}})


def maybe_checkpoint(
    state: LoopState[G],
    config: SteadyStateConfig,
    path: Path | None,
    digest: str,
    problem: Problem[G],
    *,
    force: bool,
    last: int,
) -> bool:
    """Write a checkpoint when one is due (or ``force``); say whether one was written."""
    if path is None:
        return False
    every = config.checkpoint_every
    if not force and (every is None or state.evaluations // every <= last // every):
        return False
    _write_checkpoint(path, state, digest, problem)
    return True


def _write_checkpoint(path: Path, state: LoopState[G], digest: str, problem: Problem[G]) -> None:
    payload: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "fingerprint": digest,
        "evaluations": state.evaluations,
        "population": [problem.encode(g) for g in state.population],
        "fitness": [json_float(float(f)) for f in state.fitness],
        "extras": state.extras,
        "best": problem.encode(state.best),
        "best_fitness": json_float(state.best_fitness),
        "best_extras": state.best_extras,
        "since_improvement": state.since_improvement,
        "reseeds": state.reseeds,
        "history": state.history,
        "row_counts": state.row_counts,
        "init_rng": state.init_rng.bit_generator.state,
        "breed_rng": state.breed_rng.bit_generator.state,
        "select": state.contestants.to_json(),
    }
    if isinstance(problem, StatefulProblem):  # e.g. the fitness cache's journal length
        payload["problem_state"] = problem.checkpoint_state(path.parent)
    write_checkpoint(path, payload)


def load_checkpoint(
    path: Path, problem: Problem[G], digest: str, config: SteadyStateConfig
) -> LoopState[G]:
    """Read and validate a checkpoint as strictly as fresh input: its format, the run's
    fingerprint, the content digest, then every count and length against ``config``.
    The problem's own state (the fitness cache's journal) is restored last, once all
    else is known good, so a refused checkpoint changes no file."""
    payload = read_checkpoint(path, digest)
    try:
        n = config.population_size
        evaluations = count_field(payload, "evaluations", n, config.evaluations)
        since_improvement = count_field(payload, "since_improvement", 0, evaluations)
        reseeds = count_field(payload, "reseeds", 0, evaluations)
        for key in ("population", "fitness", "extras", "history"):
            if not isinstance(payload[key], list):
                raise ValueError(f"{key} is not a list")
        if not len(payload["population"]) == len(payload["fitness"]) == len(payload["extras"]) == n:
            raise ValueError(f"population, fitness and extras must each hold {n} entries")
        if len(payload["history"]) > evaluations // config.log_every + 1:
            raise ValueError(f"{len(payload['history'])} history rows for {evaluations} evaluations")
        init_rng = np.random.default_rng()
        init_rng.bit_generator.state = payload["init_rng"]
        breed_rng = np.random.default_rng()
        breed_rng.bit_generator.state = payload["breed_rng"]
        population = [problem.decode(g) for g in payload["population"]]
        fitness = np.array([fitness_value(f, "fitness") for f in payload["fitness"]], dtype=float)
        best_fitness = fitness_value(payload["best_fitness"], "best_fitness")
        if best_fitness < float(fitness.max()):
            raise ValueError(f"best_fitness {best_fitness!r} is below the population's best")
        contestants = Contestants.from_json(payload["select"], len(population))
        state = LoopState(
            population=population,
            fitness=fitness,
            extras=[dict(e) for e in payload["extras"]],
            evaluations=evaluations,
            best=problem.decode(payload["best"]),
            best_fitness=best_fitness,
            best_extras=dict(payload["best_extras"]),
            since_improvement=since_improvement,
            reseeds=reseeds,
            history=[dict(r) for r in payload["history"]],
            row_counts=dict(payload["row_counts"]),
            init_rng=init_rng,
            breed_rng=breed_rng,
            contestants=contestants,
        )
    except DECODE_ERRORS as exc:  # whatever the decoders raise on hostile data
        raise CheckpointError(f"checkpoint {path} is corrupt: {short(str(exc), 160)}") from None
    if isinstance(problem, StatefulProblem):
        try:
            problem.restore_state(path.parent, payload.get("problem_state"))
        except DECODE_ERRORS as exc:  # the journal names itself and its bad line
            raise CheckpointError(str(exc)) from None
    return state
